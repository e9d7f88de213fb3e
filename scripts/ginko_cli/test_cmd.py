"""`scripts/ginko test [pytest args]`: the whole test suite, with pytest, from the repo root."""
from __future__ import annotations

import os
import subprocess
import sys

from ginko_cli import bootstrap

PASSTHROUGH = True  # every argument goes to pytest


def run(argv: list[str]) -> int:
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('MPLBACKEND', 'Agg')
    cmd = [sys.executable, '-m', 'pytest', *argv]
    return subprocess.call(cmd, cwd=bootstrap.ROOT, env=env)
