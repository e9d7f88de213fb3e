"""`scripts/ginko bag info|check|repair PATH`: what `ros2 bag info` prints; CRC checks; mending
killed recordings.

Both work without ROS (ginko_bag reads MCAP with the `mcap` library). PATH is a bag folder, an
`.mcap` file, or a run folder of `scripts/ginko up`/`run` holding `bag/`. Every bad bag
(missing, empty, not MCAP, truncated...) is one line on stderr and exit code 2.
"""
from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from ginko_cli import CommandError

def resolve_bag(path: Path) -> tuple[Path, Path | None]:
    """The bag a PATH names, and its run folder (``ginko_lab.runs.resolve_bag``)."""
    from ginko_lab.errors import LabError
    from ginko_lab.runs import resolve_bag as resolve
    try:
        return resolve(path)
    except LabError as err:
        raise CommandError(str(err)) from err


def add_arguments(parser: argparse.ArgumentParser) -> None:
    verbs = parser.add_subparsers(dest='verb', metavar='VERB', required=True)
    info = verbs.add_parser('info', help='print what `ros2 bag info` would: files, size, '
                            'duration, start, end, messages, topics with types and counts')
    info.add_argument('path', type=Path, metavar='PATH',
                      help='a bag folder, an .mcap file or a run folder')
    check = verbs.add_parser('check', help='read every message and check every chunk\'s CRC '
                             '(and the data section\'s, where stored)')
    check.add_argument('path', type=Path, metavar='PATH',
                       help='a bag folder, an .mcap file or a run folder')
    check.add_argument('--salvage', action='store_true',
                       help='skip and count corrupt chunks (and read truncated files) '
                       'instead of failing at the first')
    repair = verbs.add_parser('repair', help='turn what a killed recorder left into a '
                              'complete bag (footer, summary, metadata.yaml)')
    repair.add_argument('path', type=Path, metavar='PATH',
                        help='a bag folder, its .mcap file or a run folder')
    repair.add_argument('--out', type=Path, default=None, metavar='DIR',
                        help='write the repaired bag to this new folder and leave PATH '
                        'untouched (default: repair in place)')
    repair.add_argument('--keep-original', action='store_true',
                        help='in place: keep the damaged file as <file>.damaged')


def run(args: argparse.Namespace) -> int:
    from ginko_bag.errors import BagError

    bag, _ = resolve_bag(args.path)
    try:
        if args.verb == 'info':
            from ginko_bag.info import bag_info, format_info
            print(format_info(bag_info(bag)), end='')
            return 0
        if args.verb == 'check':
            return _check(bag, args.salvage)
        return _repair(bag, args.out, args.keep_original)
    except BagError as err:
        raise CommandError(str(err)) from err
    except OSError as err:
        raise CommandError(f'{bag}: {err.strerror or err}') from err


def _check(bag: Path, salvage: bool) -> int:
    from ginko_bag.reader import BagReader

    reader = BagReader(bag, salvage=salvage)
    count = sum(1 for _ in reader.messages())
    print(f'{bag}: {count} messages read, every chunk CRC checked; '
          f'{reader.corrupt_chunks} corrupt chunks'
          + (f' skipped at {reader.corrupt_chunk_offsets}' if reader.corrupt_chunks else ''))
    return 0


def _repair(bag: Path, out: Path | None, keep_original: bool) -> int:
    from ginko_bag.files import bag_files
    from ginko_bag.repair import repair_bag

    if out is None:
        report = repair_bag(bag, keep_original=keep_original)
        print(report.summary())
        return 0
    files = bag_files(bag)
    if len(files) != 1:
        raise CommandError(f'{bag} holds {len(files)} .mcap files; repair handles one-file bags')
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CommandError(f'--out {out} exists and is not an empty folder: choose a new one')
    out.mkdir(parents=True, exist_ok=True)
    # A copy named as rosbag2 names data files (<folder>_0.mcap), repaired inside --out only.
    target = out / f'{out.name}_0.mcap'
    shutil.copyfile(files[0], target)
    report = repair_bag(out)
    print(report.summary())
    return 0
