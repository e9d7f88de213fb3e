"""`scripts/ginko setup`: the set-up itself ran before this process started (bootstrap)."""
from __future__ import annotations

import argparse

from ginko_cli import bootstrap


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--force', action='store_true',
                        help='reinstall the wheels and rebuild even if nothing changed')


def run(args: argparse.Namespace) -> int:
    print(f'GINKO is set up in {bootstrap.ROOT}')
    print(f'  venv:    {bootstrap.VENV}')
    print(f'  install: {bootstrap.INSTALL}')
    print('  use it from your shell: eval "$(scripts/ginko env)"')
    return 0
