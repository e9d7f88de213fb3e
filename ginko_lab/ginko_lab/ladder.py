"""The ladder (issue 20, item 3): the paper's system, then each addition of ours alone, then all.

Beside the 2 x 2 x 2 strategy design (``ginko_lab.ablation``), every rung starts from the
``paper`` profile (``ginko_lab.profiles``) and turns on one addition:

* ``significance``: the Bonferroni-corrected ``t_alpha`` and the null-error ranking of splits;
* ``sweep``: swept OQBs; ``optimistic``: the optimistic reading of the model; ``clearance``: plans
  kept a few steps from obstructions; ``probes``: exploration probes toward the goal, a novelty
  bias and obstacle following (with their longer holds);
* ``all``: every addition (the ``default`` profile);

and the hybrid (item 5, the paper's open question): the paper's system learning incrementally
with a complete refit every ``HYBRID_INTERVAL`` experiences.

Each cell runs offline through the modules the graph runs (as ``bench/experiment.py`` does): the
explorer's seeded ``Wanderer`` in the pure simulator (``ginko_lab.offline``), the run learned
again (``ginko_lab.replay``), the tasks by the planner's loop (``Navigator``, learning on) from
the initial model and from the learned one with the rung's navigation parameters, and the plan
time of the rung's planner on the learned model. :func:`ladder_cells` yields the cells,
:func:`run_ladder_cell` runs one (in any process: it is pure), :func:`write_ladder` the tables.
"""
from __future__ import annotations

import csv
import math
import statistics
import time
from pathlib import Path
from typing import Any, Iterator, Mapping, Optional, Sequence

from ginko_lab.errors import LabError
from ginko_lab.jsonable import json_safe

__all__ = ['HYBRID_INTERVAL', 'RUNGS', 'ladder_cells', 'run_ladder', 'run_ladder_cell',
           'write_ladder']

HYBRID_INTERVAL = 1000
"""Experiences between the hybrid rung's complete refits (incremental in between)."""

RUNGS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    'paper': ({}, {}),
    'significance': ({'significance': 'bonferroni', 'split_ranking': 'null_error'}, {}),
    'sweep': ({}, {'oqb': 'sweep'}),
    'optimistic': ({}, {'optimistic': True}),
    'clearance': ({}, {'clearance': True}),
    'probes': ({}, {'probe_share': 0.5, 'novelty': 1.0, 'follow_obstacles': True,
                    'max_hold': 15}),
    'all': ({'significance': 'bonferroni', 'split_ranking': 'null_error', 'dead_band': -1.0},
            {'oqb': 'sweep', 'optimistic': True, 'probe_share': 0.5, 'novelty': 1.0,
             'follow_obstacles': True, 'max_hold': 15}),
    'hybrid': ({}, {}),
}
"""Each rung's learner and planner parameters over the paper profile's (``all`` is the default
profile's: its ``clearance`` is off too)."""

WORLDS = ('default', 'noisy', 'ranges', 'diffdrive')
NOISY_DEAD_BAND = 0.05  # as the ablation's: the noisy world's sensor noise reads as no change


def ladder_cells(out: Path, *, worlds: Sequence[str] = WORLDS, seeds: Sequence[int] = range(5),
                 steps: int = 5000, rungs: Sequence[str] = tuple(RUNGS)) -> Iterator[dict]:
    """Every (world, rung, seed) cell as a JSON-able spec."""
    unknown = [r for r in rungs if r not in RUNGS]
    if unknown:
        raise LabError(f'unknown rungs {unknown}; expected some of {list(RUNGS)}')
    for world in worlds:
        for rung in rungs:
            for seed in seeds:
                yield {'world': world, 'rung': rung, 'seed': int(seed), 'steps': int(steps),
                       'out': str(Path(out) / Path(world).stem / rung / f'seed{seed}')}


def _hybrid_learn(memory: Any, entries: Sequence[Any]) -> tuple[list, Any]:
    """Learn ``entries`` incrementally with a complete refit every HYBRID_INTERVAL."""
    import numpy as np
    observations = []
    counts = [[memory.n_regions(a) for a in memory.actions]]
    for k, e in enumerate(entries, start=1):
        observations.append(memory.observe(e.before, e.action, e.after))
        if k % HYBRID_INTERVAL == 0:
            memory.repartition(repartitioning='complete', all_regions=True)
        counts.append([memory.n_regions(a) for a in memory.actions])
    return observations, np.asarray(counts)


def _plan_times(memory: Any, world_name: str, tasks: Sequence[tuple], options: Mapping) -> float:
    """Mean milliseconds of the rung's planner for each task on the learned model."""
    from ginko_learner.errors import GinkoError
    from ginko_lab.tasks import position_axes
    from ginko_planner.oqb import PlanningModel, goal_box, plan
    from ginko_sim.world import load_world
    world = load_world(world_name)
    pm = PlanningModel(memory.model())
    dim = pm.dim
    axes = position_axes(world)
    times = []
    for lower, upper in tasks:  # each from the world's start: the same question every rung
        lo, hi = [-math.inf] * dim, [math.inf] * dim
        for k, i in enumerate(axes):
            lo[i], hi[i] = lower[k], upper[k]
        t0 = time.perf_counter()
        try:
            plan(pm, tuple(world.start), goal_box(lo, hi), oqb=options['oqb'],
                 optimistic=options['optimistic'], clearance=options['clearance'])
        except GinkoError:
            pass
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.mean(times) if times else math.nan


def run_ladder_cell(spec: Mapping[str, Any]) -> dict[str, Any]:
    """One cell: wander, learn, navigate from the initial and the learned model, time plans."""
    from ginko_lab.analysis import early_late_steps, event_flags
    from ginko_lab.offline import write_offline_run
    from ginko_lab.profiles import profile_section
    from ginko_lab.replay import replay
    from ginko_lab.runs import load_run
    from ginko_lab.tasks import navigate_tasks, task_list
    from ginko_learner.errors import GinkoError
    from ginko_learner.replay import memory_from_parameters
    from ginko_planner.parameters import NavigationParameters

    learner_over, planner_over = RUNGS[spec['rung']]
    learner = dict(learner_over)
    if Path(spec['world']).stem == 'noisy':
        learner['dead_band'] = NOISY_DEAD_BAND
    planner = {**profile_section('paper', 'ginko_planner'), **planner_over}
    result: dict[str, Any] = {'spec': dict(spec), 'ok': False}
    try:
        out = write_offline_run(Path(spec['out']), world=spec['world'], seed=spec['seed'],
                                steps=spec['steps'], learner=learner, profile='paper')
        run = load_run(out)
        started = time.perf_counter()
        if spec['rung'] == 'hybrid':
            memory = memory_from_parameters(run.parameters)
            observations, counts = _hybrid_learn(memory, run.entries)
        else:
            rep = replay(run, snapshot_steps=())
            memory, observations, counts = rep.memory, rep.observations, rep.region_counts
        learn_seconds = time.perf_counter() - started
        n = len(observations)
        flags = event_flags(observations, 'misclassified')
        first, last = early_late_steps(n)
        tasks = task_list(run, detours=False)
        fresh = memory_from_parameters(run.parameters)
        options = NavigationParameters.from_mapping(planner).navigator_options()
        nav: dict[str, dict[str, Any]] = {}
        for key, model in (('initial', fresh), ('learned', memory)):
            started = time.perf_counter()
            checks = navigate_tasks(model, run.world, tasks, seed=run.sim_seed, planner=planner)
            ok = [c for c in checks or [] if c.success]
            nav[key] = {'success': len(ok) / len(checks) if checks else None,
                        'steps': statistics.mean(c.action_steps for c in checks)
                        if checks else None,
                        'seconds': time.perf_counter() - started}
        result.update({
            'ok': True, 'misclassification_first': float(flags[:first].mean()),
            'misclassification_last': float(flags[n - last:].mean()),
            'first_steps': first, 'last_steps': last,
            'regions_final': int(counts[-1].sum()), 'learn_seconds': round(learn_seconds, 3),
            'nav_success_initial': nav['initial']['success'],
            'nav_steps_initial': nav['initial']['steps'],
            'nav_success_learned': nav['learned']['success'],
            'nav_steps_learned': nav['learned']['steps'],
            'nav_seconds': round(nav['initial']['seconds'] + nav['learned']['seconds'], 2),
            'plan_ms': _plan_times(memory, run.world, tasks, options)})
    except (LabError, GinkoError) as err:
        result['error'] = str(err)
    return json_safe(result)


def _mean(values: Sequence[Any]) -> Optional[float]:
    v = [x for x in values if isinstance(x, (int, float)) and math.isfinite(x)]
    return statistics.mean(v) if v else None


COLUMNS = ('misclassification_first', 'misclassification_last', 'regions_final',
           'nav_success_initial', 'nav_steps_initial', 'nav_success_learned', 'nav_steps_learned',
           'plan_ms', 'learn_seconds')


def write_ladder(results: Sequence[Mapping[str, Any]], out: Path, *, steps: int) -> list[Path]:
    """ladder.csv (one row per world and rung, means over seeds) and ladder.md."""
    groups: dict[tuple[str, str], list] = {}
    for r in results:
        groups.setdefault((Path(r['spec']['world']).stem, r['spec']['rung']), []).append(r)
    rows: list[dict[str, Any]] = []
    for (world, rung), rs in groups.items():
        ok = [r for r in rs if r.get('ok')]
        rows.append({'world': world, 'rung': rung, 'seeds': len(rs), 'ok': len(ok),
                     **{c: _mean([r.get(c) for r in ok]) for c in COLUMNS}})
    order = list(RUNGS)
    rows.sort(key=lambda r: (r['world'], order.index(r['rung'])))
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / 'ladder.csv'
    with open(csv_path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=['world', 'rung', 'seeds', 'ok', *COLUMNS])
        w.writeheader()
        w.writerows(rows)

    def fmt(v: Optional[float], spec: str) -> str:
        return 'n/a' if v is None else format(v, spec)

    lines = [f'# The ladder: the paper\'s GINKO, then each addition alone ({steps} wander '
             'steps a cell, offline)', '',
             'Every rung is the `paper` profile with one addition of ours turned on; `all` is '
             'the `default` profile; `hybrid` is the paper\'s system learning incrementally with '
             f'a complete refit every {HYBRID_INTERVAL} experiences. Misclassification: the '
             'first 1,000 and the last 5,000 wander steps (a quarter each of a shorter wander); '
             'navigation: the tasks of `scripts/ginko run` by the planner\'s loop, learning on, '
             'from the initial and from the learned model with the rung\'s navigation '
             'parameters (success, action steps per task, failed tasks included); plan time: the '
             'rung\'s planner on the learned model, ms per task; learning: seconds to learn the '
             'wander. Means over seeds.', '',
             '| world | rung | seeds | misclassification first | last | regions | nav initial '
             '| steps | nav learned | steps | plan ms | learning s |',
             '|---|---|---|---|---|---|---|---|---|---|---|---|']
    for r in rows:
        failed = '' if r['ok'] == r['seeds'] else f' ({r["seeds"] - r["ok"]} failed)'
        lines.append(
            f'| {r["world"]} | {r["rung"]} | {r["seeds"]}{failed} | '
            f'{fmt(r["misclassification_first"], ".4f")} | '
            f'{fmt(r["misclassification_last"], ".4f")} | {fmt(r["regions_final"], ".1f")} | '
            f'{fmt(r["nav_success_initial"], ".2f")} | {fmt(r["nav_steps_initial"], ".0f")} | '
            f'{fmt(r["nav_success_learned"], ".2f")} | {fmt(r["nav_steps_learned"], ".0f")} | '
            f'{fmt(r["plan_ms"], ".2f")} | {fmt(r["learn_seconds"], ".2f")} |')
    failures = [r for r in results if not r.get('ok')]
    if failures:
        lines += ['', '## Failed cells', '']
        lines += [f'- `{r["spec"]["out"]}`: {r.get("error", "unknown")}' for r in failures]
    md_path = out / 'ladder.md'
    md_path.write_text('\n'.join(lines) + '\n')
    return [md_path, csv_path]


def run_ladder(out: Path, *, worlds: Sequence[str] = WORLDS, seeds: Sequence[int] = range(5),
               steps: int = 5000, rungs: Sequence[str] = tuple(RUNGS),
               say: Any = print) -> tuple[list[dict], list[Path]]:
    """Every cell in this process, in order, then the tables."""
    import json
    specs = list(ladder_cells(out, worlds=worlds, seeds=seeds, steps=steps, rungs=rungs))
    results = []
    for k, spec in enumerate(specs, start=1):
        result = run_ladder_cell(spec)
        Path(spec['out']).mkdir(parents=True, exist_ok=True)
        (Path(spec['out']) / 'cell.json').write_text(json.dumps(result, indent=2) + '\n')
        results.append(result)
        say(f'  [{k}/{len(specs)}] {spec["out"]}: '
            + ('ok' if result.get('ok') else f'FAILED ({result.get("error")})'))
    return results, write_ladder(results, out, steps=steps)
