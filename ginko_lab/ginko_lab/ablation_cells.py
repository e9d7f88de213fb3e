"""The ablation's cells: what to run, one cell on a real graph, and the pool that runs them.

Boundary placement (conservative / liberal) x repartitioning (complete / incremental) x
consistency checking (active / passive), ``seeds`` seeds each, on each of ``worlds``. Every cell
runs the real graph: a ``GinkoSession`` on its own ROS domain with the cell's learner
parameters, the explorer's seeded wander of ``steps`` steps, then ``tasks`` navigation tasks
through ``/ginko/navigate`` (``ginko_commander.experiment``, imported only when a cell runs, so
this module never imports rclpy). With ``offline`` a cell is the same wander in the pure
simulator instead (``ginko_lab.offline``, no graph, no navigation): seconds instead of minutes.
Every cell is a task of a sweep on Dask distributed (``ginko_lab.sweep``: ``jobs`` local worker
processes, or the cluster behind ``scheduler``), run there in a child process of its own
(``python -m ginko_lab.ablation SPEC``, :func:`run_cell`) that writes the run folder and
``cell.json``.

Per cell: the final misclassification rate (the last 5,000 wander steps, or the last quarter of
a shorter wander; from the learner's journal, learned again offline), the regions at the end,
the learning time (seconds to learn the whole journal again in-process with the cell's
strategy: the learner's own cost, without ROS), and navigation success. Then the quantitative
extension (issue 7, item 3): the default strategy with the planner's ``cost=expected_steps``
against ``cost=steps``, and in every cell both costs' plans for each task on the same model.
The tables: ``ginko_lab.ablation_tables``; the whole ablation: ``ginko_lab.ablation``.
"""
from __future__ import annotations

import fnmatch
import itertools
import json
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from ginko_lab.errors import LabError
from ginko_lab.jsonable import json_safe
from ginko_lab.sweep import Sweep, SweepProgress, run_sweep
from ginko_lab.tasks import DEFAULT_TASKS
from ginko_learner.parameters import CONSISTENCIES, REPARTITIONINGS
from ginko_learner.pls import BOUNDARIES
from ginko_planner.oqb import COSTS

__all__ = ['DEFAULT_STRATEGY', 'NOISY_DEAD_BAND', 'Ablation', 'cell_name', 'cell_task',
           'plan_cells', 'run_cell', 'run_cells']

DEFAULT_STRATEGY = 'conservative-incremental-active'
# Dead band for the noisy world: sensor noise of sigma 0.01 on both readings of a step makes a
# change of sigma 0.014; with the default 1e-6 every constant sensor reads as changing at random
# and half of all steps are misclassified whatever the strategy.
NOISY_DEAD_BAND = 0.05
CELL_TIMEOUT = 3600.0
DOMAIN_BAND = 22  # --domain-base B: the cells' domains are B..B+21 (a test band's width)
WANDER_GRACE = 30.0  # s without a new acknowledgement, the explorer done: the cell goes on
TASK_TIMEOUT = 600.0


@dataclass(frozen=True)
class Ablation:
    """``scripts/ginko ablation``'s options."""

    out: Path
    steps: int = 5000
    seeds: int = 3
    first_seed: int = 0
    jobs: int = 2
    worlds: tuple[str, ...] = ('default', 'noisy')
    cells: tuple[str, ...] = ('*',)
    """Patterns of cell names ``BOUNDARY-REPARTITIONING-CONSISTENCY``."""
    tasks: int = 4
    cost: bool = True
    """Also the ``cost=expected_steps`` cells of the default strategy."""
    noisy_dead_band: float = NOISY_DEAD_BAND
    domain_base: Optional[int] = None
    """A cell runs on the first domain from ``domain_base`` up (of ``DOMAIN_BAND``) that no
    GINKO session on its machine holds (None: any free domain)."""
    offline: bool = False
    """Cells in the pure simulator, without a graph (no navigation tasks)."""
    scheduler: Optional[str] = None
    """``tcp://HOST:PORT`` of a Dask scheduler to run the cells on (None: ``jobs`` local
    worker processes)."""
    keep_on_workers: bool = False
    """With ``scheduler``: leave the cells' folders on the workers."""
    profile: str = 'default'
    """The profile every cell starts from (``ginko_lab.profiles``); the cell's strategy wins."""

    def __post_init__(self) -> None:
        for name in ('steps', 'seeds', 'jobs'):
            if getattr(self, name) < 1:
                raise LabError(f'--{name} must be >= 1, got {getattr(self, name)}')
        if self.tasks < 0:
            raise LabError(f'--tasks must be >= 0, got {self.tasks}')
        if self.domain_base is not None and not 0 <= self.domain_base <= 232 - DOMAIN_BAND + 1:
            raise LabError(f'--domain-base must be 0..{232 - DOMAIN_BAND + 1}, got '
                           f'{self.domain_base}')
        self.sweep()  # its own checks

    def sweep(self) -> Sweep:
        return Sweep(jobs=self.jobs, scheduler=self.scheduler,
                     keep_on_workers=self.keep_on_workers)


def cell_name(boundary: str, repartitioning: str, consistency: str) -> str:
    return f'{boundary}-{repartitioning}-{consistency}'


def plan_cells(ablation: Ablation) -> list[dict]:
    """Every (world, strategy, cost, seed) cell to run, as JSON-able specs."""
    worlds = [w.strip() for w in ablation.worlds if w.strip()]
    if not worlds:
        raise LabError('--worlds names no world')
    patterns = [p.strip() for p in ablation.cells if p.strip()] or ['*']
    strategies = [s for s in itertools.product(BOUNDARIES, REPARTITIONINGS, CONSISTENCIES)
                  if any(fnmatch.fnmatch(cell_name(*s), p) for p in patterns)]
    if not strategies:
        raise LabError(f'--cells {",".join(ablation.cells)!r} matches none of the eight cells, '
                       f'e.g. {DEFAULT_STRATEGY}')
    seeds = range(ablation.first_seed, ablation.first_seed + ablation.seeds)
    specs = []
    for world in worlds:
        learner_extra = ({'dead_band': ablation.noisy_dead_band}
                         if Path(world).stem == 'noisy' else {})
        combos: list[tuple[tuple[str, ...], str]] = [(s, 'steps') for s in strategies]
        if ablation.cost and not ablation.offline:  # offline has no planner
            combos.append((tuple(DEFAULT_STRATEGY.split('-')), 'expected_steps'))
        for (boundary, repartitioning, consistency), cost in combos:
            name = cell_name(boundary, repartitioning, consistency)
            for seed in seeds:
                tag = f'{Path(world).stem}/{name}' + ('' if cost == 'steps' else '+' + cost)
                specs.append({
                    'world': world, 'strategy': name, 'cost': cost, 'seed': seed,
                    'steps': ablation.steps, 'tasks': 0 if ablation.offline else ablation.tasks,
                    'offline': ablation.offline, 'domain_base': ablation.domain_base,
                    'profile': ablation.profile,
                    'learner': {'boundary': boundary, 'repartitioning': repartitioning,
                                'consistency': consistency, **learner_extra},
                    'out': str(ablation.out / f'{tag}/seed{seed}')})
    return specs


def run_cell(spec: dict, domain: Optional[int], folder: Optional[Path] = None) -> dict:
    """One cell (called in its own process) into ``folder`` (default ``spec['out']``); returns
    and writes cell.json. ``domain`` None: the first free one from ``spec['domain_base']``."""
    out = Path(folder or spec['out'])
    out.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = {'spec': spec, 'ok': False}
    started = time.monotonic()
    steps = int(spec['steps'])
    if spec.get('offline'):
        from ginko_lab.offline import write_offline_run
        write_offline_run(out, world=spec['world'], seed=int(spec['seed']), steps=steps,
                          sim_seed=int(spec['seed']), learner=spec['learner'])
        result.update(ok=True, tasks=[], experiences_lost=0)
        tasks: list = []
    else:
        graph_tasks = _graph_cell(spec, domain, out, result)
        if graph_tasks is None:
            (out / 'cell.json').write_text(json.dumps(result, indent=2) + '\n')
            return result
        tasks = graph_tasks
    if result['ok']:
        _learning(out, result)
    ok = [t for t in tasks if t['success']]
    result['nav_success'] = len(ok) / len(tasks) if tasks else None
    result['nav_steps_taken'] = (statistics.mean(t['steps_taken'] for t in ok) if ok
                                 else None)
    result['seconds'] = round(time.monotonic() - started, 1)
    result = json_safe(result)
    (out / 'cell.json').write_text(json.dumps(result, indent=2, allow_nan=False) + '\n')
    return result


def _graph_cell(spec: dict, domain: Optional[int], out: Path,
                result: dict[str, Any]) -> Optional[list]:
    """The cell on a real graph; its tasks (None: the graph did not start)."""
    from ginko_commander.errors import SessionError
    from ginko_commander.experiment import run_experiment
    from ginko_commander.session import GinkoSession

    overrides = {'ginko_learner': dict(spec['learner']),
                 'ginko_sim': {'world': spec['world'], 'seed': int(spec['seed'])},
                 'ginko_planner': {'cost': spec['cost']}}
    steps = int(spec['steps'])
    if domain is None and spec.get('domain_base') is not None:
        domain = _free_domain(int(spec['domain_base']))
    try:
        from ginko_lab.profiles import profile_file
        session = GinkoSession(out=out, domain=domain, record=False, overrides=overrides,
                               params=profile_file(spec.get('profile', 'default')))
        graph = run_experiment(session, steps=steps, seed=int(spec['seed']),
                               tasks=DEFAULT_TASKS[:int(spec['tasks'])], grace=WANDER_GRACE,
                               plan_costs=COSTS, task_timeout=TASK_TIMEOUT, settle=0.5)
    except SessionError as err:
        result['error'] = f'graph did not start: {err}'
        return None
    if graph.wander is not None:
        result['wander_seconds'] = round(graph.wander.seconds, 2)
        result['experiences_lost'] = max(steps - graph.wander.learned, 0)
    if graph.final is not None:
        result['learner_regions'] = sum(graph.final['regions'].values())
        result['learner_experiences'] = int(graph.final['experiences'])
    if graph.error is None:
        result['ok'] = True
    else:
        result['error'] = graph.error
    result['tasks'] = graph.tasks
    wandered = steps - int(result.get('experiences_lost') or 0)
    summary = {'out': str(out), 'steps': wandered, 'seed': spec['seed'],
               'world': spec['world'], 'tasks': graph.tasks}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    return graph.tasks


def _free_domain(base: int) -> Optional[int]:
    """The first domain of ``base``..``base + DOMAIN_BAND - 1`` that no GINKO session on this
    machine holds now (the session's lock files; None: all held, any free one). A session
    that takes it between this look and its own start makes this cell's start fail: retried."""
    from ginko_commander.errors import SessionError
    from ginko_commander.session import acquire_domain
    for domain in range(base, base + DOMAIN_BAND):
        try:
            _, lock = acquire_domain(domain)
        except SessionError:
            continue
        lock.close()
        return domain
    return None


def _learning(out: Path, result: dict[str, Any]) -> None:
    """The cell's journal learned again offline: its misclassification and regions."""
    from ginko_lab.analysis import early_late_steps, event_flags
    from ginko_lab.replay import replay
    from ginko_lab.runs import load_run
    from ginko_learner.errors import GinkoError

    try:
        run = load_run(out)
        rep = replay(run, snapshot_steps=())
    except (LabError, GinkoError) as err:
        result['ok'] = False
        result['error'] = f'journal not readable: {err}'
        return
    n = min(run.wander_steps or len(rep.observations), len(rep.observations))
    flags = event_flags(rep.observations, 'misclassified')[:n]
    _, last = early_late_steps(n)
    result.update({
        'experiences': len(rep.observations), 'wander_experiences': n, 'last_steps': last,
        'misclassification_final': float(flags[n - last:].mean()) if n else None,
        'misclassifications': int(flags.sum()),
        'regions_final': int(rep.region_counts[-1].sum()),
        'learn_seconds': round(rep.learn_seconds, 3)})


def cell_task(spec: dict, folder: Path) -> dict:
    """A sweep's target: one cell in a child process (``python -m ginko_lab.ablation SPEC``)
    into ``folder``; its cell.json, or why there is none."""
    spec_path = folder / 'cell_spec.json'
    spec_path.write_text(json.dumps({**spec, 'folder': str(folder)}, indent=2) + '\n')
    from ginko_lab.sweep_worker import run_child
    code = run_child([sys.executable, '-m', 'ginko_lab.ablation', str(spec_path)], folder,
                     'cell.log', timeout=CELL_TIMEOUT)
    try:
        result = json.loads((folder / 'cell.json').read_text())
    except (OSError, ValueError):
        return {'spec': spec, 'ok': False,
                'error': f'no cell.json (exit {code}); see {folder / "cell.log"}'}
    result['spec'] = spec
    return result


def run_cells(specs: Sequence[dict], ablation: Ablation,
              progress: Optional[Callable[[SweepProgress], None]] = None) -> list[dict]:
    """Every cell as a task of a Dask sweep (``ablation.sweep()``); their results in order."""
    return run_sweep(cell_task, specs, ablation.sweep(), root=ablation.out, progress=progress)
