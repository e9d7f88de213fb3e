"""What `ablation` and `run --seeds` share: the sweep's options and its progress bar.

The sweep itself is ``ginko_lab.sweep`` (Dask distributed); this module parses and prints.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any

from ginko_cli import CommandError


def add_sweep_arguments(parser: argparse.ArgumentParser, *, jobs: int, what: str) -> None:
    parser.add_argument('--jobs', type=int, default=jobs,
                        help=f'{what} at once on this machine: a Dask LocalCluster of this many '
                             f'workers (default {jobs}; unused with --scheduler)')
    parser.add_argument('--scheduler', default=None, metavar='tcp://HOST:PORT',
                        help='run on the Dask cluster of this scheduler instead: start it with '
                             '`dask scheduler`, and on each machine `eval "$(scripts/ginko '
                             'env)"` then `dask worker ADDRESS` (docs/scaling.md)')
    parser.add_argument('--keep-on-workers', action='store_true',
                        help='with --scheduler: leave the run folders on the workers (their '
                             'path is reported) instead of copying them back')


def make_sweep(args: argparse.Namespace):
    from ginko_lab.errors import LabError
    from ginko_lab.sweep import Sweep
    try:
        return Sweep(jobs=args.jobs, scheduler=args.scheduler,
                     keep_on_workers=args.keep_on_workers)
    except LabError as err:
        raise CommandError(str(err)) from err


class SweepBar:
    """The sweep's progress: a bar on a terminal (runs done, failed, running, time left) and
    a line per finished run; the lines only otherwise."""

    def __init__(self) -> None:
        self.bar: Any = None

    def __call__(self, state) -> None:
        from ginko_lab.sweep import sweep_say
        if self.bar is None:
            from tqdm import tqdm
            self.bar = tqdm(total=state.total, desc='runs', unit='run', file=sys.stdout,
                            disable=not sys.stdout.isatty(), dynamic_ncols=True)
        self.bar.set_postfix_str(f'failed {state.failed}, running {state.running}', refresh=False)
        if state.result is not None:
            line = f'  [{state.done}/{state.total}] {sweep_say(state.result)}'
            if self.bar.disable:
                print(line, flush=True)
            else:
                self.bar.write(line)
            self.bar.update(1)
        else:
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def argv_of(parser: argparse.ArgumentParser, args: argparse.Namespace,
            skip: set[str]) -> list[str]:
    """The options of ``args`` that differ from their defaults, as a command line again (for
    the same command run once per seed on a worker); ``skip``: dests left out."""
    argv: list[str] = []
    for action in parser._actions:
        if not action.option_strings or action.dest in skip | {'help'}:
            continue
        value = getattr(args, action.dest, action.default)
        if value == action.default:
            continue
        opt = next((o for o in action.option_strings if o.startswith('--')),
                   action.option_strings[0])
        if action.nargs == 0:  # store_true and the like
            argv.append(opt)
        elif isinstance(action, argparse._AppendAction):
            for item in value:
                argv += [opt, *_words(item)]
        else:
            argv += [opt, *_words(value)]
    return argv


def _words(value) -> list[str]:
    if isinstance(value, (list, tuple)):
        return [str(v) for v in value]
    return [str(value)]
