"""`scripts/ginko env`: shell lines that give a shell the environment scripts/ginko runs in.

`eval "$(scripts/ginko env)"` prepends the venv and the workspace install to PATH,
AMENT_PREFIX_PATH, PYTHONPATH, LD_LIBRARY_PATH and CMAKE_PREFIX_PATH, so that Python finds
ginko_msgs and ROS tools find it in the ament index.
"""
from __future__ import annotations

import argparse

from ginko_cli import bootstrap


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--domain', type=int, default=None,
                        help='also set ROS_DOMAIN_ID (0-232), e.g. the domain `up` printed')


def run(args: argparse.Namespace) -> int:
    if args.domain is not None and not 0 <= args.domain <= 232:
        from ginko_cli import CommandError
        raise CommandError(f'--domain must be 0..232 (Fast DDS limit), got {args.domain}')
    print(bootstrap.shell_lines(args.domain))
    return 0
