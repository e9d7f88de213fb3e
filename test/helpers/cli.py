"""Run ``scripts/ginko`` as a user would, output captured."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
GINKO = REPO / 'scripts' / 'ginko'


def ginko(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None,
          timeout: float = 900.0) -> subprocess.CompletedProcess[str]:
    """``scripts/ginko ARGS`` in ``cwd`` (the repo root) with ``env`` (this process's), plots
    on the Agg backend."""
    env = dict(os.environ if env is None else env)
    env.setdefault('MPLBACKEND', 'Agg')
    return subprocess.run([str(GINKO), *args], capture_output=True, text=True, timeout=timeout,
                          cwd=cwd or REPO, env=env)
