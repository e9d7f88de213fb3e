"""`scripts/ginko report RUN [RUN ...]`: the paper's experiment as a report with pictures.

From each run's journal (or bag) the experiences are learned again in a fresh memory with the
run's learner parameters; several runs (seeds) are pooled. Writes ``report.md``,
``report.json`` and the figures into ``--out`` (default: the run folder). The library is
``ginko_lab.report.write_report``, which ``scripts/ginko run`` calls at its end too.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from ginko_cli import CommandError
from ginko_cli.graph import add_profile_argument


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('runs', nargs='+', type=Path, metavar='RUN_DIR_OR_BAG',
                        help='run folders (or bags); several are pooled as seeds')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder for report.md, report.json and the figures (default: the '
                             'run folder; for several runs their common parent)')
    parser.add_argument('--no-plans', action='store_true',
                        help='skip the offline plan checks (faster)')
    add_profile_argument(parser, 'the runs\' learning and planning (default: each run\'s '
                         'own)')


def write_report(runs: list[Path], out: Path | None = None, **kwargs) -> Path:
    """``ginko_lab.report.write_report`` with its errors as one-line command errors."""
    from ginko_bag.errors import BagError
    from ginko_lab.errors import LabError
    from ginko_lab.report import write_report as write
    from ginko_learner.errors import GinkoError
    from ginko_ros.errors import CdrError

    try:
        return write(runs, out, **kwargs)
    except (LabError, BagError) as err:
        raise CommandError(str(err)) from err
    except (GinkoError, CdrError) as err:
        raise CommandError(f'report: {err}') from err


def run(args: argparse.Namespace) -> int:
    path = write_report(args.runs, args.out, plans=not args.no_plans, profile=args.profile)
    print(f'wrote {path}')
    return 0
