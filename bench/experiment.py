#!/usr/bin/env python3
"""The paper's experiment offline: wander runs made in-process, then `scripts/ginko report`.

No ROS graph: ``ginko_lab.offline.write_offline_run`` wanders the pure simulator with the
explorer's ``Wanderer`` as ``explorer_node`` drives ``sim_node`` and writes run folders like a
graph run's; they are then reported together (``ginko_lab.report.write_report``, seeds pooled),
so the learning figures and the acceptance numbers of issue 7 can be checked in a minute.

Usage, in the project's environment (``eval "$(scripts/ginko env)"``)::

    python bench/experiment.py --steps 20000 --seeds 5 --world default --out runs/offline
    python bench/experiment.py --world noisy --set dead_band=0.05 --out runs/offline-noisy
    python bench/experiment.py --profile paper --out runs/offline-paper

Prints the report's acceptance lines; the last line is the report.json's headline numbers.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Optional

ROOT = Path(__file__).resolve().parents[1]


def _value(text: str) -> Any:
    import yaml
    return yaml.safe_load(text)


def main(argv: Optional[list[str]] = None) -> int:
    from ginko_lab.errors import LabError
    from ginko_learner.errors import GinkoError
    from ginko_lab.offline import write_offline_run
    from ginko_lab.report import write_report

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=int, default=20000)
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--first-seed', type=int, default=0)
    parser.add_argument('--world', default='default')
    parser.add_argument('--max-hold', type=int, default=10)
    parser.add_argument('--profile', choices=('default', 'paper'), default='default',
                        help='the profile the runs are made with (ginko_lab.profiles)')
    parser.add_argument('--set', action='append', default=[], metavar='PARAM=VALUE',
                        help='a learner parameter, e.g. dead_band=0.05 or boundary=liberal')
    parser.add_argument('--out', type=Path, default=ROOT / 'runs' / 'offline')
    parser.add_argument('--no-report', action='store_true')
    args = parser.parse_args(argv)
    learner = {}
    for item in args.set:
        key, sep, value = item.partition('=')
        if not sep:
            parser.error(f'--set needs PARAM=VALUE, got {item!r}')
        learner[key] = _value(value)
    start = time.monotonic()
    runs = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        runs.append(write_offline_run(args.out / f'seed{seed}', world=args.world, seed=seed,
                                      steps=args.steps, max_hold=args.max_hold,
                                      learner=learner, profile=args.profile))
    print(f'{len(runs)} offline runs of {args.steps} steps in {time.monotonic() - start:.1f} s')
    if args.no_report:
        return 0
    os.environ.setdefault('MPLBACKEND', 'Agg')
    try:
        path = write_report(runs, args.out)
    except (LabError, GinkoError) as err:
        print(f'experiment: {err}', file=sys.stderr)
        return 2
    print(f'wrote {path}')
    data = json.loads((args.out / 'report.json').read_text())
    keys = ('profile', 'seeds', 'first_split_delay_steps', 'misclassification_first_1000',
            'misclassification_last_5000',
            'decay_rate', 'decay_rate_ci95', 'decay_p_value', 'regions_final',
            'nav_success_learned', 'nav_success_initial', 'noise_floor')
    print(json.dumps({k: data.get(k) for k in keys}))
    return 0


if __name__ == '__main__':
    sys.exit(main())
