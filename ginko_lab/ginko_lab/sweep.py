"""Sweeps on Dask distributed: every run of an ablation or a multi-seed experiment is a task.

One run (one cell and seed: a graph run on a private domain of the worker's machine, or an
offline run) is a call ``target(spec, folder) -> result`` on a Dask worker, the result a JSON-able
dict with ``ok`` (and ``error`` when not ok). By default the workers are a ``LocalCluster`` of
``jobs`` workers of one thread each in this process (every run is a child process of its own
already; worker processes only added interpreters: ``bench/sweep.py`` measured 68 s against
the old pool's 26 s with them, 34 s against 29 s without): they write the run folders where
the client wants them, as the thread pool before them did. With ``scheduler='tcp://HOST:PORT'`` the
workers are whatever machines joined that scheduler (``scripts/ginko env``, then ``dask worker
ADDRESS``; ``docs/scaling.md``): each writes its run under its own ``GINKO_ROOT/runs/remote``,
then sends the folder back packed (unpacked into the client's ``spec['out']``) or, with
``keep_on_workers``, leaves it there and says where (``worker_out``).

The engine is Dask's (the field's answer for Python sweeps across machines), not ours: a task
of a killed worker is rescheduled by the scheduler and nothing is lost; what is ours is the
policy on top: a run that fails (raises, or returns ``ok`` false) is run once more, then
reported failed with its error, never dropped. Domains never collide because a graph run picks
a free domain on its own machine with ``ginko_commander.session``'s lock files. Importing this
module imports neither Dask nor ROS (``distributed`` is imported when a sweep starts).
"""
from __future__ import annotations

import io
import json
import logging
import tarfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, NamedTuple, Optional, Sequence

from ginko_lab.errors import LabError

__all__ = ['Sweep', 'SweepProgress', 'run_sweep', 'sweep_say']

Target = Callable[[dict, Path], dict]


@dataclass(frozen=True)
class Sweep:
    """Where a sweep's runs go: ``jobs`` local workers, or the cluster behind ``scheduler``."""

    jobs: int = 2
    """Workers of the LocalCluster (one thread each); unused with ``scheduler``."""
    scheduler: Optional[str] = None
    """``tcp://HOST:PORT`` of a running ``dask scheduler``; None: a LocalCluster."""
    keep_on_workers: bool = False
    """With ``scheduler``: leave run folders on the workers (their path in ``worker_out``)."""
    retries: int = 1
    """Runs of a failed run again before it is reported failed."""

    def __post_init__(self) -> None:
        if self.jobs < 1:
            raise LabError(f'--jobs must be >= 1, got {self.jobs}')
        if self.retries < 0:
            raise LabError(f'retries must be >= 0, got {self.retries}')
        if self.scheduler is not None and not self.scheduler.startswith(('tcp://', 'tls://')):
            raise LabError(f'--scheduler needs tcp://HOST:PORT, got {self.scheduler!r}')
        if self.keep_on_workers and self.scheduler is None:
            raise LabError('--keep-on-workers needs --scheduler: LocalCluster runs are '
                           'written in place')

    def where(self) -> str:
        return (f'the Dask scheduler at {self.scheduler}' if self.scheduler
                else f'a LocalCluster of {self.jobs} worker(s)')


class SweepProgress(NamedTuple):
    """The sweep so far, for a progress bar: runs done (ok or failed), failed, running."""

    total: int
    done: int
    failed: int
    running: int
    retried: int
    result: Optional[dict]
    """The run that just finished (None: only the running count changed)."""


def sweep_say(result: dict) -> str:
    """One line for a finished run: its folder, ok or FAILED, and its headline numbers."""
    spec = result.get('spec') or {}
    mis = result.get('misclassification_final')
    line = f'{spec.get("out", "?")}: ' + ('ok' if result.get('ok') else 'FAILED')
    if isinstance(mis, float):
        line += f', final misclassification {mis:.4f}'
    if isinstance(result.get('nav_success'), float):
        line += f', nav {result["nav_success"]:.0%}'
    if result.get('tries', 1) > 1:
        line += f' ({result["tries"]} tries)'
    if not result.get('ok'):
        line += f': {result.get("error", "unknown error")}'
    return line


def run_sweep(target: Target, specs: Sequence[dict], sweep: Sweep, *, root: Path,
              progress: Optional[Callable[[SweepProgress], None]] = None) -> list[dict]:
    """Run ``target(spec, folder)`` for every spec as Dask tasks; the results in spec order.

    Every spec has ``out`` (the run's folder on the client, under ``root``). Every result has
    ``spec``, ``ok``, ``tries`` and ``host`` (the worker machine), ``error`` when failed, and
    ``worker_out`` when the folder stayed on a worker.

    Raises:
        LabError: the scheduler cannot be reached.
    """
    logging.getLogger('distributed').setLevel(logging.ERROR)
    # the scheduler's HTTP routes (health, metrics) move to another port when 8787 is taken
    warnings.filterwarnings('ignore', message='Port .* is already in use', category=UserWarning)
    from distributed import Client, LocalCluster, as_completed

    from ginko_lab.sweep_worker import DieWithParent, execute

    root = Path(root).resolve()
    cluster = None
    try:
        if sweep.scheduler is None:
            # workers in this process: every run is a child process of its own already, so
            # worker processes would only add interpreters (bench/sweep.py: 2.6x slower here)
            cluster = LocalCluster(n_workers=sweep.jobs, threads_per_worker=1, processes=False,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(cluster)
        else:
            client = Client(sweep.scheduler, timeout='20s')
    except (OSError, TimeoutError) as err:
        if cluster is not None:
            cluster.close()
        raise LabError(f'no Dask scheduler at {sweep.scheduler or "LocalCluster"}: {err}') \
            from err
    ship = sweep.scheduler is not None
    try:
        if ship:  # worker processes of `dask worker`: dead with their nanny
            client.register_plugin(DieWithParent(), name='ginko-die-with-parent')
        results: list[Optional[dict]] = [None] * len(specs)
        tries = [0] * len(specs)
        owner: dict[Any, int] = {}

        def submit(i: int) -> Any:
            tries[i] += 1
            future = client.submit(execute, target, specs[i], ship, sweep.keep_on_workers,
                                   str(root), pure=False, key=f'ginko-run-{i}-try{tries[i]}')
            owner[future] = i
            return future

        pending = as_completed([submit(i) for i in range(len(specs))])
        done = failed = retried = 0
        running = -1
        asked = 0.0
        while not pending.is_empty():
            batch = pending.next_batch(block=False)
            for future in batch:
                i = owner.pop(future)
                result = _outcome(future, specs[i])
                if not result.get('ok') and tries[i] <= sweep.retries:
                    retried += 1
                    pending.add(submit(i))
                    continue
                result['tries'] = tries[i]
                if ship and '_folder' in result:
                    _unpack(result.pop('_folder'), Path(specs[i]['out']),
                            result.pop('_worker_folder'))
                results[i] = result
                done += 1
                failed += not result.get('ok')
                if progress is not None:
                    progress(SweepProgress(len(specs), done, failed, max(running, 0), retried,
                                           result))
            now = running
            if progress is not None and time.monotonic() - asked > 1.0:  # a scheduler call
                now, asked = _running(client), time.monotonic()
            if progress is not None and now != running and not pending.is_empty():
                progress(SweepProgress(len(specs), done, failed, now, retried, None))
            running = now
            if not batch:
                time.sleep(0.2)
        return [r for r in results if r is not None]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _running(client: Any) -> int:
    """Runs being worked on now: tasks on workers, at most one per worker thread."""
    try:
        info = client.scheduler_info(n_workers=-1)['workers']
        processing = client.processing()
    except (OSError, TimeoutError, KeyError):
        return 0
    return sum(min(len(processing.get(w, ())), int(v.get('nthreads', 1)))
               for w, v in info.items())


def _outcome(future: Any, spec: dict) -> dict:
    """A finished future as a result dict: its value, or its error (never raises)."""
    try:
        result = future.result()
    except Exception as err:  # the task raised, or its workers kept dying: a failed run
        return {'spec': spec, 'ok': False, 'error': f'{type(err).__name__}: {err}'}
    if not isinstance(result, dict):
        return {'spec': spec, 'ok': False, 'error': f'the run returned {type(result).__name__}'}
    return result


def _unpack(data: bytes, out: Path, worker_folder: str) -> None:
    """The shipped folder into ``out``; its top-level JSON files name ``out``, not the worker's
    folder (session.json's and summary.json's ``out``)."""
    out.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(data), mode='r:gz') as tar:
        tar.extractall(out, filter='data')
    old, new = json.dumps(worker_folder)[1:-1], json.dumps(str(out))[1:-1]
    for path in out.glob('*.json'):
        text = path.read_text()
        if old in text:
            path.write_text(text.replace(old, new))
