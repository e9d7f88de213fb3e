"""The 2 x 2 x 2 strategy ablation the paper names but never compares, on real graphs.

Boundary placement (conservative / liberal) x repartitioning (complete / incremental) x
consistency checking (active / passive), each cell a real graph (``ginko_lab.ablation_cells``),
then the tables (``ginko_lab.ablation_tables``). ``scripts/ginko ablation`` is
:func:`run_ablation`; ``python -m ginko_lab.ablation SPEC`` runs one cell as a sweep's worker
does (``ginko_lab.ablation_cells.cell_task``).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Callable, Optional

from ginko_lab.ablation_cells import (DEFAULT_STRATEGY, NOISY_DEAD_BAND, Ablation, plan_cells,
                                      run_cell, run_cells)
from ginko_lab.ablation_tables import write_tables
from ginko_lab.sweep import SweepProgress

__all__ = ['DEFAULT_STRATEGY', 'NOISY_DEAD_BAND', 'Ablation', 'main', 'run_ablation',
           'run_cell', 'run_cell_file']


def run_ablation(ablation: Ablation, *, say: Callable[[str], None] = print,
                 progress: Optional[Callable[[SweepProgress], None]] = None
                 ) -> tuple[list[dict], list[Path]]:
    """Every cell, then the tables; (the cells' results, the paths written)."""
    ablation.out.mkdir(parents=True, exist_ok=True)
    specs = plan_cells(ablation)
    kind = 'offline' if ablation.offline else 'graph'
    say(f'ablation: {len(specs)} {kind} cells ({ablation.steps} steps each) on '
        f'{ablation.sweep().where()} into {ablation.out}')
    results = run_cells(specs, ablation, progress=progress)
    return results, write_tables(results, ablation)


def run_cell_file(path: Path) -> int:
    """One cell from its spec file, as a sweep's worker writes it; exit code 0: ok."""
    spec = json.loads(Path(path).read_text())
    folder = spec.pop('folder', None)
    domain = spec.pop('domain', None)
    return 0 if run_cell(spec, domain, Path(folder) if folder else None).get('ok') else 1


def main(argv: Optional[list[str]] = None) -> int:
    """``python -m ginko_lab.ablation SPEC``: one cell, as the pool runs it (exit 0: ok)."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print('usage: python -m ginko_lab.ablation CELL_SPEC.json', file=sys.stderr)
        return 2
    return run_cell_file(Path(args[0]))


if __name__ == '__main__':
    sys.exit(main())
