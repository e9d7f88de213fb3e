"""The ablation's cells: what to run, one cell on a real graph, and the pool that runs them.

Boundary placement (conservative / liberal) x repartitioning (complete / incremental) x
consistency checking (active / passive), ``seeds`` seeds each, on each of ``worlds``. Every cell
runs the real graph: a ``GinkoSession`` on its own ROS domain with the cell's learner
parameters, the explorer's seeded wander of ``steps`` steps, then ``tasks`` navigation tasks
through ``/ginko/navigate`` (``ginko_commander.experiment``, imported only when a cell runs, so
this module never imports rclpy). Cells run in parallel child processes (``jobs``:
``python -m ginko_lab.ablation SPEC``, :func:`run_cell`), each writing its run folder and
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
import queue
import statistics
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from ginko_lab.errors import LabError
from ginko_lab.jsonable import json_safe
from ginko_lab.tasks import DEFAULT_TASKS
from ginko_learner.parameters import CONSISTENCIES, REPARTITIONINGS
from ginko_learner.pls import BOUNDARIES
from ginko_planner.oqb import COSTS

__all__ = ['DEFAULT_STRATEGY', 'NOISY_DEAD_BAND', 'Ablation', 'cell_name', 'plan_cells',
           'run_cell', 'run_cells']

DEFAULT_STRATEGY = 'conservative-incremental-active'
# Dead band for the noisy world: sensor noise of sigma 0.01 on both readings of a step makes a
# change of sigma 0.014; with the default 1e-6 every constant sensor reads as changing at random
# and half of all steps are misclassified whatever the strategy.
NOISY_DEAD_BAND = 0.05
CELL_TIMEOUT = 3600.0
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
    """Job slot i runs on ROS domain ``domain_base + i`` (None: any free domain)."""
    profile: str = 'default'
    """The profile every cell starts from (``ginko_lab.profiles``); the cell's strategy wins."""

    def __post_init__(self) -> None:
        for name in ('steps', 'seeds', 'jobs'):
            if getattr(self, name) < 1:
                raise LabError(f'--{name} must be >= 1, got {getattr(self, name)}')
        if self.tasks < 0:
            raise LabError(f'--tasks must be >= 0, got {self.tasks}')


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
        if ablation.cost:
            combos.append((tuple(DEFAULT_STRATEGY.split('-')), 'expected_steps'))
        for (boundary, repartitioning, consistency), cost in combos:
            name = cell_name(boundary, repartitioning, consistency)
            for seed in seeds:
                tag = f'{Path(world).stem}/{name}' + ('' if cost == 'steps' else '+' + cost)
                specs.append({
                    'world': world, 'strategy': name, 'cost': cost, 'seed': seed,
                    'steps': ablation.steps, 'tasks': ablation.tasks,
                    'profile': ablation.profile,
                    'learner': {'boundary': boundary, 'repartitioning': repartitioning,
                                'consistency': consistency, **learner_extra},
                    'out': str(ablation.out / f'{tag}/seed{seed}')})
    return specs


def run_cell(spec: dict, domain: Optional[int]) -> dict:
    """One cell on the real graph (called in its own process); returns and writes cell.json."""
    from ginko_commander.errors import SessionError
    from ginko_commander.experiment import run_experiment
    from ginko_commander.session import GinkoSession

    out = Path(spec['out'])
    out.mkdir(parents=True, exist_ok=True)
    overrides = {'ginko_learner': dict(spec['learner']),
                 'ginko_sim': {'world': spec['world'], 'seed': int(spec['seed'])},
                 'ginko_planner': {'cost': spec['cost']}}
    result: dict[str, Any] = {'spec': spec, 'ok': False}
    started = time.monotonic()
    steps = int(spec['steps'])
    try:
        from ginko_lab.profiles import profile_file
        session = GinkoSession(out=out, domain=domain, record=False, overrides=overrides,
                               params=profile_file(spec.get('profile', 'default')))
        graph = run_experiment(session, steps=steps, seed=int(spec['seed']),
                               tasks=DEFAULT_TASKS[:int(spec['tasks'])], grace=WANDER_GRACE,
                               plan_costs=COSTS, task_timeout=TASK_TIMEOUT, settle=0.5)
    except SessionError as err:
        result['error'] = f'graph did not start: {err}'
        (out / 'cell.json').write_text(json.dumps(result, indent=2) + '\n')
        return result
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
    tasks = graph.tasks
    result['tasks'] = tasks
    wandered = steps - int(result.get('experiences_lost') or 0)
    summary = {'out': str(out), 'steps': wandered, 'seed': spec['seed'],
               'world': spec['world'], 'tasks': tasks}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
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


def run_cells(specs: Sequence[dict], *, jobs: int, domain_base: Optional[int],
              say: Callable[[str], None] = print) -> list[dict]:
    """Run every cell in a child process, ``jobs`` at once; their cell.json results in order."""
    slots: queue.Queue = queue.Queue()
    for i in range(jobs):
        slots.put(None if domain_base is None else domain_base + i)
    lock = threading.Lock()
    done = [0]

    def one(spec: dict) -> dict:
        domain = slots.get()
        try:
            out = Path(spec['out'])
            out.mkdir(parents=True, exist_ok=True)
            spec_path = out / 'cell_spec.json'
            spec_path.write_text(json.dumps({**spec, 'domain': domain}, indent=2) + '\n')
            cmd = [sys.executable, '-m', 'ginko_lab.ablation', str(spec_path)]
            with open(out / 'cell.log', 'w') as log:
                try:
                    subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT,
                                   stdin=subprocess.DEVNULL, timeout=CELL_TIMEOUT)
                except subprocess.TimeoutExpired:
                    pass
            try:
                result = json.loads((out / 'cell.json').read_text())
            except (OSError, ValueError):
                result = {'spec': spec, 'ok': False,
                          'error': f'no cell.json; see {out / "cell.log"}'}
        finally:
            slots.put(domain)
        with lock:
            done[0] += 1
            mis = result.get('misclassification_final')
            say(f'  [{done[0]}/{len(specs)}] {spec["out"]}: '
                + ('ok' if result.get('ok') else 'FAILED')
                + (f', final misclassification {mis:.4f}' if isinstance(mis, float) else '')
                + (f', nav {result["nav_success"]:.0%}'
                   if isinstance(result.get('nav_success'), float) else ''))
        return result

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(one, specs))
