"""`scripts/ginko test [pytest args]`: the linter, the type checker, then the test suite.

ruff (ruff.toml) and mypy (mypy.ini) run first, over the whole tree, and any finding fails the
command with their output; then pytest runs with the arguments given (docs/development.md).
"""
from __future__ import annotations

import os
import subprocess
import sys
import time

from ginko_cli import bootstrap

PASSTHROUGH = True  # every argument goes to pytest

# What runs before pytest; each must find nothing. mypy keeps its cache in .mypy_cache.
CHECKS = (('ruff', ['-m', 'ruff', 'check', '--quiet', '.']),
          ('mypy', ['-m', 'mypy']))


def run(argv: list[str]) -> int:
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.setdefault('MPLBACKEND', 'Agg')
    for name, args in CHECKS:
        started = time.monotonic()
        done = subprocess.run([sys.executable, *args], cwd=bootstrap.ROOT, env=env,
                              capture_output=True, text=True)
        if done.returncode != 0:
            sys.stdout.write(done.stdout)
            sys.stderr.write(done.stderr)
            print(f'ginko test: {name} has findings (above); fix them before the tests run',
                  file=sys.stderr)
            return 1
        print(f'ginko test: {name}: no findings ({time.monotonic() - started:.1f} s)',
              flush=True)
    cmd = [sys.executable, '-m', 'pytest', *argv]
    return subprocess.call(cmd, cwd=bootstrap.ROOT, env=env)
