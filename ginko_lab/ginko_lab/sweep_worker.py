"""The worker side of ``ginko_lab.sweep``: one run on a Dask worker, and the runs' targets.

:func:`execute` is the task: it calls a target ``(spec, folder) -> result`` into the run's
folder (the client's path on a LocalCluster, ``$GINKO_WORKER_RUNS`` or
``GINKO_ROOT/runs/remote/...`` on a remote worker) and packs the folder into the result when
it is to be shipped back. The targets run the run in a child process of their own, as the
thread pool before Dask did (a fresh interpreter per run: its own rclpy, its own timeout, dead
with the worker):
:func:`command_run` is any project command (``scripts/ginko run`` for one seed), the
ablation's cell is ``ginko_lab.ablation_cells.cell_task``.
"""
from __future__ import annotations

import ctypes
import io
import json
import os
import signal
import shutil
import socket
import subprocess
import sys
import tarfile
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ['WORKER_RUNS', 'DieWithParent', 'command_run', 'die_with_parent', 'execute',
           'run_child']

RUN_TIMEOUT = 3600.0
WORKER_RUNS = 'GINKO_WORKER_RUNS'
"""Where a remote worker writes its runs (default ``GINKO_ROOT/runs/remote``)."""


class DieWithParent(WorkerPlugin):
    """Every worker process gets SIGTERM when the process that spawned it dies, even by
    SIGKILL: a LocalCluster's client, or the nanny of ``dask worker`` (no orphan workers)."""

    name = 'ginko-die-with-parent'

    def setup(self, worker: Any) -> None:
        die_with_parent()


def die_with_parent() -> None:
    """In this process (or a child before exec): SIGTERM when the parent dies, even by SIGKILL
    (Linux PR_SET_PDEATHSIG; as ``ginko_commander.session`` does for its nodes, without
    importing it: it imports rclpy)."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def execute(target: Callable[[dict, Path], dict], spec: dict, ship: bool, keep: bool,
            root: str) -> dict:
    """On a worker: one run into its folder; the folder packed into the result when shipped."""
    host = socket.gethostname()
    if not ship:
        folder = Path(spec['out'])
    else:  # the client's layout, under this machine's runs/remote/<the client's root>
        base = Path(os.environ.get(WORKER_RUNS) or Path(os.environ.get('GINKO_ROOT')
                                                        or Path.home()) / 'runs' / 'remote')
        rel = Path(spec['out']).relative_to(root)
        folder = base / root.strip('/').replace('/', '_') / rel
    folder.mkdir(parents=True, exist_ok=True)
    result = dict(target(spec, folder))
    result.setdefault('spec', spec)
    result['host'] = host
    if ship and keep:
        result['worker_out'] = f'{host}:{folder}'
    elif ship:
        buffer = io.BytesIO()
        with tarfile.open(fileobj=buffer, mode='w:gz', compresslevel=1) as tar:
            tar.add(folder, arcname='.')
        result['_folder'] = buffer.getvalue()
        result['_worker_folder'] = str(folder)
        shutil.rmtree(folder, ignore_errors=True)
    return result


def run_child(cmd: Sequence[str], folder: Path, log_name: str,
              timeout: float = RUN_TIMEOUT) -> Optional[int]:
    """``cmd`` in a child process that dies with this worker, output into ``folder/log_name``;
    its exit code (None: killed at ``timeout``)."""
    with open(folder / log_name, 'w') as log:
        try:
            return subprocess.run(list(cmd), stdout=log, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, timeout=timeout,
                                  preexec_fn=die_with_parent).returncode
        except subprocess.TimeoutExpired:
            return None


def command_run(spec: dict, folder: Path) -> dict:
    """``scripts/ginko ARGV --out FOLDER`` of this worker's project (``GINKO_ROOT``); ok when
    it wrote ``summary.json`` (its content is the result's ``summary``)."""
    root = os.environ.get('GINKO_ROOT')
    if not root:
        return {'spec': spec, 'ok': False,
                'error': 'the worker is not in the project\'s environment (GINKO_ROOT unset): '
                         'start it after eval "$(scripts/ginko env)"'}
    summary = folder / 'summary.json'
    if summary.exists():
        summary.unlink()
    cmd = [sys.executable, str(Path(root) / 'scripts' / 'ginko'), *spec['argv'],
           '--out', str(folder)]
    code = run_child(cmd, folder, 'run.log')
    result: dict[str, Any] = {'spec': spec, 'exit_code': code}
    try:
        result['summary'] = json.loads(summary.read_text())
        result['ok'] = True
    except (OSError, ValueError):
        result['ok'] = False
        result['error'] = (f'no summary.json (exit {code}); see {folder / "run.log"}: '
                           + _last_line(folder / 'run.log'))
    return result


def _last_line(path: Path) -> str:
    try:
        lines = [ln for ln in path.read_text(errors='replace').splitlines() if ln.strip()]
    except OSError:
        return ''
    return lines[-1][:300] if lines else ''
