#!/usr/bin/env python3
"""The ablation's cells on one machine: the thread pool that ran them before Dask against the
Dask LocalCluster that runs them now, same cells, same ``--jobs``, in one run.

The old pool is the one ``ginko_lab.ablation_cells.run_cells`` had until issue 22: a
``ThreadPoolExecutor(max_workers=jobs)`` whose threads each start the cell's child process
(``ginko_lab.ablation_cells.cell_task``, the very target the Dask workers run) and wait for it.
The new one is ``ginko_lab.sweep.run_sweep`` on a LocalCluster of ``jobs`` worker processes
(its start and close are in its time). Rounds alternate old and new so that the machine's load
falls on both alike; the cells are offline (``--offline``: the pure simulator) unless
``--graph`` (real graphs: minutes per cell).

Usage, in the project's environment (``eval "$(scripts/ginko env)"``)::

    python bench/sweep.py --cells 8 --steps 2000 --jobs 2 --rounds 2
    python bench/sweep.py --graph --cells 2 --steps 300 --jobs 2 --rounds 1

The last line is JSON: per pool the wall seconds of every round and their median.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Optional

STRATEGIES = ('conservative-incremental-active', 'liberal-complete-passive',
              'conservative-complete-active', 'liberal-incremental-passive',
              'conservative-incremental-passive', 'liberal-complete-active',
              'conservative-complete-passive', 'liberal-incremental-active')


def _specs(out: Path, cells: int, steps: int, graph: bool) -> list[dict]:
    from ginko_lab.ablation_cells import Ablation, plan_cells
    seeds = -(-cells // len(STRATEGIES))
    ablation = Ablation(out=out, steps=steps, seeds=seeds, worlds=('default',),
                        cells=STRATEGIES, tasks=0, cost=False, offline=not graph)
    return plan_cells(ablation)[:cells]


def old_pool(specs: list[dict], jobs: int) -> list[dict]:
    """The pool before Dask: a thread per job slot, each running the cell's child process."""
    from ginko_lab.ablation_cells import cell_task

    def one(spec: dict) -> dict:
        folder = Path(spec['out'])
        folder.mkdir(parents=True, exist_ok=True)
        return cell_task(spec, folder)

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(one, specs))


def new_pool(specs: list[dict], jobs: int, root: Path) -> list[dict]:
    from ginko_lab.ablation_cells import cell_task
    from ginko_lab.sweep import Sweep, run_sweep
    return run_sweep(cell_task, specs, Sweep(jobs=jobs), root=root)


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--cells', type=int, default=8)
    parser.add_argument('--steps', type=int, default=2000)
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--graph', action='store_true', help='real graphs, not offline cells')
    args = parser.parse_args(argv)
    if min(args.cells, args.steps, args.jobs, args.rounds) < 1:
        parser.error('--cells, --steps, --jobs and --rounds must be >= 1')
    times: dict[str, list[float]] = {'old_pool': [], 'dask_local_cluster': []}
    with tempfile.TemporaryDirectory(prefix='ginko-bench-sweep-') as tmp:
        for r in range(args.rounds):
            for name in times:
                root = Path(tmp) / f'{name}-{r}'
                specs = _specs(root, args.cells, args.steps, args.graph)
                start = time.monotonic()
                results = (old_pool(specs, args.jobs) if name == 'old_pool'
                           else new_pool(specs, args.jobs, root))
                seconds = time.monotonic() - start
                bad = [x.get('error') for x in results if not x.get('ok')]
                if len(results) != len(specs) or bad:
                    print(f'{name}: {len(bad)} cell(s) failed: {bad[:2]}', file=sys.stderr)
                    return 1
                times[name].append(round(seconds, 2))
                print(f'round {r + 1}: {name}: {len(specs)} cells in {seconds:.2f} s',
                      flush=True)
    summary = {'cells': args.cells, 'steps': args.steps, 'jobs': args.jobs,
               'kind': 'graph' if args.graph else 'offline',
               **{k: {'seconds': v, 'median': statistics.median(v)} for k, v in times.items()}}
    print(json.dumps(summary))
    return 0


if __name__ == '__main__':
    sys.exit(main())
