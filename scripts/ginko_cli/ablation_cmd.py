"""`scripts/ginko ablation`: the 2 x 2 x 2 design the paper names but never compares.

Boundary placement x repartitioning x consistency checking, ``--seeds`` seeds each, on each of
``--worlds``, every cell on a real graph of its own (or ``--offline`` in the pure simulator),
then the planner's ``cost=expected_steps`` against ``cost=steps``. Cells are tasks on Dask
distributed: ``--jobs`` local workers, or ``--scheduler`` a cluster's (``ginko_lab.sweep``).
Writes ``ablation.md``, ``ablation.csv``, ``ablation_runs.csv`` and ``cost.csv`` into ``--out``.
The library is ``ginko_lab.ablation``.
``--ladder``: instead, offline, the paper profile and each addition of ours alone, then all, and
the hybrid (``ginko_lab.ladder``: ``ladder.md``, ``ladder.csv``).
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from ginko_cli import CommandError
from ginko_cli.graph import add_profile_argument
from ginko_cli.sweep_args import SweepBar, add_sweep_arguments


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ginko_lab.ablation import NOISY_DEAD_BAND
    parser.add_argument('--steps', type=int, default=5000, help='wander steps per cell')
    parser.add_argument('--seeds', type=int, default=3, help='seeds per cell')
    parser.add_argument('--first-seed', type=int, default=0)
    add_sweep_arguments(parser, jobs=2, what='cells')
    parser.add_argument('--offline', action='store_true',
                        help='cells in the pure simulator, without a graph: the learning '
                             'figures only (no navigation, no cost cells), in seconds')
    parser.add_argument('--worlds', default=None,
                        help='comma-separated world names or paths (default: default,noisy; '
                             'with --ladder every shipped world)')
    parser.add_argument('--ladder', action='store_true',
                        help='the ladder instead (offline): the paper profile, each of our '
                             'additions alone, all, and the hybrid (docs/paper-profile.md)')
    parser.add_argument('--rungs', default=None,
                        help='with --ladder: comma-separated rungs (default: all)')
    parser.add_argument('--cells', default='*',
                        help="comma-separated patterns of cell names "
                             "BOUNDARY-REPARTITIONING-CONSISTENCY, e.g. "
                             "'conservative-*-active'; default: all eight")
    parser.add_argument('--tasks', type=int, default=4,
                        help='navigation tasks after the wander (of scripts/ginko run\'s list)')
    parser.add_argument('--no-cost', action='store_true',
                        help='skip the cost=expected_steps cells')
    parser.add_argument('--noisy-dead-band', type=float, default=NOISY_DEAD_BAND,
                        help='learner dead_band on the noisy world (the default world keeps '
                             'the params file\'s)')
    parser.add_argument('--domain-base', type=int, default=None,
                        help='cells take the first free ROS domain of BASE..BASE+21 on their '
                             'machine (default: any free domain)')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder of the cells and tables (default runs/ablation-<time>)')
    add_profile_argument(parser, 'every cell\'s params file (its strategy wins)')
    parser.add_argument('--run-cell', type=Path, default=None, help=argparse.SUPPRESS)


def _say(line: str) -> None:
    print(line, flush=True)


def run(args: argparse.Namespace) -> int:
    from ginko_lab.ablation import Ablation, run_ablation, run_cell_file
    from ginko_lab.errors import LabError

    if args.run_cell is not None:  # one cell, as a worker runs it (python -m ginko_lab.ablation)
        return run_cell_file(args.run_cell)
    from ginko_cli.bootstrap import ROOT
    out = (args.out or ROOT / 'runs' / time.strftime('ablation-%Y%m%d-%H%M%S')).resolve()
    if args.ladder:
        return _ladder(args, out)
    args.worlds = args.worlds or 'default,noisy'
    try:
        ablation = Ablation(
            out=out, steps=args.steps, seeds=args.seeds, first_seed=args.first_seed,
            jobs=args.jobs, worlds=tuple(args.worlds.split(',')),
            cells=tuple(args.cells.split(',')), tasks=args.tasks, cost=not args.no_cost,
            noisy_dead_band=args.noisy_dead_band, domain_base=args.domain_base,
            profile=args.profile or 'default',
            offline=args.offline, scheduler=args.scheduler,
            keep_on_workers=args.keep_on_workers)
        bar = SweepBar()
        try:
            results, paths = run_ablation(ablation, say=_say, progress=bar)
        finally:
            bar.close()
    except LabError as err:
        raise CommandError(str(err)) from err
    for p in paths:
        _say(f'wrote {p}')
    failed = [r for r in results if not r.get('ok')]
    for r in failed:
        _say(f'cell {r["spec"]["out"]} failed: {r.get("error", "unknown error")}')
    return 0 if not failed else 1


def _ladder(args: argparse.Namespace, out: Path) -> int:
    from ginko_lab.errors import LabError
    from ginko_lab.ladder import RUNGS, WORLDS, run_ladder

    worlds = tuple(w for w in (args.worlds.split(',') if args.worlds else WORLDS) if w)
    rungs = tuple(r for r in (args.rungs.split(',') if args.rungs else RUNGS) if r)
    if args.steps < 1 or args.seeds < 1:
        raise CommandError('--steps and --seeds must be >= 1')
    try:
        results, paths = run_ladder(out, worlds=worlds, steps=args.steps, rungs=rungs,
                                    seeds=range(args.first_seed, args.first_seed + args.seeds),
                                    say=_say)
    except LabError as err:
        raise CommandError(str(err)) from err
    for p in paths:
        _say(f'wrote {p}')
    return 0 if all(r.get('ok') for r in results) else 1
