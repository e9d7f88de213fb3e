"""`scripts/ginko relearn BAG`: learn a recorded run again offline, with its or another strategy.

Reads the bag with ginko_bag (no ROS process, no rclpy: a laptop with only Python will do),
rebuilds the experiences exactly as the live learner did and learns them with the learner
parameters the run recorded (`/ginko/learner/parameters`), or those of `--params`, or of the run
folder's session, with any strategy given on the command line instead. With the run's own
parameters the model is the one the learner had. Writes `memory.json`, `model.json`,
`summary.json` and `regions-<action>.png` into `--out` only (`ginko_lab.relearn_output`, which
is this command from Python).
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any, Mapping

from ginko_cli import CommandError
from ginko_cli.graph import add_profile_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', type=Path, metavar='BAG',
                        help='a bag folder, an .mcap file, or a run folder holding bag/')
    parser.add_argument('--out', type=Path, default=None, metavar='DIR',
                        help='output folder (default: <bag parent>/relearn-<strategy>)')
    parser.add_argument('--repartitioning', choices=('complete', 'incremental'), default=None,
                        help='instead of the recorded one')
    parser.add_argument('--consistency', choices=('active', 'passive'), default=None,
                        help='instead of the recorded one')
    parser.add_argument('--boundary', choices=('conservative', 'liberal'), default=None,
                        help='instead of the recorded one')
    parser.add_argument('--passive-interval', type=int, default=None, metavar='N',
                        help='experiences between repartitions in passive mode')
    parser.add_argument('--salvage', action='store_true',
                        help='relearn the readable part of a truncated bag (its complete '
                        'chunks) instead of refusing it')
    parser.add_argument('--params', type=Path, default=None, metavar='FILE',
                        help='learner parameters for a bag that records none: JSON as '
                        '/ginko/learner/parameters carries them, or a ROS params YAML')
    parser.add_argument('--no-pictures', action='store_true', help='skip the PNG pictures')
    add_profile_argument(parser, 'the learning (its PLS and strategy; the options above win)')


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ginko_bag.errors import BagError
    from ginko_lab.errors import LabError
    from ginko_lab.relearn_output import relearn_to_folder

    bar = tqdm(total=None, unit=' exp', desc='relearn', disable=None, leave=False)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        done = relearn_to_folder(
            args.bag, out=args.out, repartitioning=args.repartitioning,
            consistency=args.consistency, boundary=args.boundary,
            passive_interval=args.passive_interval, salvage=args.salvage, params=args.params,
            pictures=not args.no_pictures, progress=progress, profile=args.profile)
    except (BagError, LabError) as err:
        raise CommandError(str(err)) from err
    finally:
        bar.close()
    for note in done.notes:
        print(f'note: {note}')
    _report(done.bag, done.out, done.result, done.summary, len(done.pictures))
    return 0


def _report(bag: Path, out: Path, result: Any, summary: Mapping[str, Any], pictures: int) -> None:
    from ginko_lab.relearn_output import strategy_name

    memory = result.memory
    per_action = ', '.join(f'{a} {n}' for a, n in summary['regions'].items())
    print(f'relearned {result.experiences} experiences of {bag} in {result.seconds:.2f} s '
          f'({result.experiences_per_s:,.0f} experiences/s) with '
          f'{strategy_name(result.parameters)} ({result.parameters_source} parameters)')
    print(f'  {memory.n_regions()} regions ({per_action}); {memory.misclassifications} '
          f'misclassifications, {memory.repartitions} repartitions, '
          f'{result.relearns_applied} recorded relearn requests applied')
    notes = [f'{n} {what}' for n, what in (
        (result.relearns_skipped, 'relearn requests past the readable stream skipped'),
        (result.dropped, 'unpaired messages dropped'),
        (result.rejected, 'experiences refused (' + ', '.join(
            f'{k} {n}' for k, n in result.refusals.items()) + ')'),
        (result.ignored_configurations, 'configurations with other sensors ignored'),
        (result.failed_actions, 'failed actions skipped')) if n]
    if result.steps_unseen:
        notes.append(f'the bag has gaps: {result.steps_unseen} steps never recorded, in '
                     f'{result.gaps} gaps')
    if summary['corrupt_chunks']:
        notes.append(f"{summary['corrupt_chunks']} corrupt chunks skipped (their CRC did not "
                     'match; --salvage)')
    if summary['truncated']:
        notes.append('bag truncated: relearned its complete chunks only (--salvage)')
    online = result.online
    if online is not None and online.experiences != result.experiences and \
            not result.overrides:
        notes.append(f'the live learner last reported {online.experiences} experiences '
                     '(its status lags, or it and the recorder did not see the same stream)')
    if notes:
        print('  note: ' + '; '.join(notes))
    print(f'  wrote {out}: memory.json, model.json, summary.json'
          + (f' and {pictures} pictures' if pictures else ''))
