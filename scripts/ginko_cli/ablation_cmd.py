"""`scripts/ginko ablation`: the 2 x 2 x 2 design the paper names but never compares.

Boundary placement (conservative / liberal) x repartitioning (complete / incremental) x
consistency checking (active / passive), ``--seeds`` seeds each, on each of ``--worlds``. Every
cell runs the real graph: a ``GinkoSession`` on its own ROS domain with the cell's learner
parameters, the explorer's seeded wander of ``--steps`` steps, then ``--tasks`` navigation
tasks through ``/ginko/navigate``. Cells run in parallel child processes (``--jobs``), each
writing its run folder and ``cell.json`` under ``--out``.

Per cell: the final misclassification rate (the last 5,000 wander steps, or the last quarter of
a shorter wander; from the learner's journal, learned again offline), the regions at the end,
the learning time (seconds to learn the whole journal again in-process with the cell's
strategy: the learner's own cost, without ROS), and navigation success. Then the quantitative
extension (issue 7, item 3): the default strategy with the planner's ``cost=expected_steps``
against ``cost=steps`` (the default strategy's cells), and in every cell both costs' plans for
each task on the same model: plan steps and expected action steps.

Writes ``ablation.md``, ``ablation.csv`` (one row per world and strategy, means over seeds),
``ablation_runs.csv`` (one row per cell) and ``cost.csv`` into ``--out``.
"""
from __future__ import annotations

import argparse
import csv
import fnmatch
import itertools
import json
import math
import queue
import statistics
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Optional, Sequence

from ginko_cli import CommandError

BOUNDARIES = ('conservative', 'liberal')
REPARTITIONINGS = ('complete', 'incremental')
CONSISTENCIES = ('active', 'passive')
DEFAULT_STRATEGY = 'conservative-incremental-active'
COSTS = ('steps', 'expected_steps')
# Dead band for the noisy world: sensor noise of sigma 0.01 on both readings of a step makes a
# change of sigma 0.014; with the default 1e-6 every constant sensor reads as changing at random
# and half of all steps are misclassified whatever the strategy.
NOISY_DEAD_BAND = 0.05
CELL_TIMEOUT = 3600.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--steps', type=int, default=5000, help='wander steps per cell')
    parser.add_argument('--seeds', type=int, default=3, help='seeds per cell')
    parser.add_argument('--first-seed', type=int, default=0)
    parser.add_argument('--jobs', type=int, default=2, help='cells run at once')
    parser.add_argument('--worlds', default='default,noisy',
                        help='comma-separated world names or paths')
    parser.add_argument('--cells', default='*',
                        help="comma-separated patterns of cell names "
                             "BOUNDARY-REPARTITIONING-CONSISTENCY, e.g. "
                             "'conservative-*-active'; default: all eight")
    parser.add_argument('--tasks', type=int, default=4,
                        help='navigation tasks after the wander (of scripts/ginko run\'s list)')
    parser.add_argument('--no-cost', action='store_true',
                        help='skip the cost=expected_steps cells')
    parser.add_argument('--noisy-dead-band', type=float, default=NOISY_DEAD_BAND,
                        help='learner dead_band on the noisy world (the default world keeps '
                             'the params file\'s)')
    parser.add_argument('--domain-base', type=int, default=None,
                        help='give job slot i ROS domain BASE+i (default: any free domain)')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder of the cells and tables (default runs/ablation-<time>)')
    parser.add_argument('--run-cell', type=Path, default=None, help=argparse.SUPPRESS)


# ------------------------------------------------------------------------------------ cells


def cell_name(boundary: str, repartitioning: str, consistency: str) -> str:
    return f'{boundary}-{repartitioning}-{consistency}'


def plan_cells(args: argparse.Namespace, out: Path) -> list[dict]:
    """Every (world, strategy, cost, seed) cell to run, as JSON-able specs."""
    worlds = [w.strip() for w in args.worlds.split(',') if w.strip()]
    if not worlds:
        raise CommandError('--worlds names no world')
    patterns = [p.strip() for p in args.cells.split(',') if p.strip()] or ['*']
    strategies = [s for s in itertools.product(BOUNDARIES, REPARTITIONINGS, CONSISTENCIES)
                  if any(fnmatch.fnmatch(cell_name(*s), p) for p in patterns)]
    if not strategies:
        raise CommandError(f'--cells {args.cells!r} matches none of the eight cells, e.g. '
                           f'{DEFAULT_STRATEGY}')
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    specs = []
    for world in worlds:
        learner_extra = ({'dead_band': args.noisy_dead_band}
                         if Path(world).stem == 'noisy' else {})
        combos = [(s, 'steps') for s in strategies]
        if not args.no_cost:
            combos.append((tuple(DEFAULT_STRATEGY.split('-')), 'expected_steps'))
        for (boundary, repartitioning, consistency), cost in combos:
            name = cell_name(boundary, repartitioning, consistency)
            for seed in seeds:
                tag = f'{Path(world).stem}/{name}' + ('' if cost == 'steps' else '+' + cost)
                specs.append({
                    'world': world, 'strategy': name, 'cost': cost, 'seed': seed,
                    'steps': args.steps, 'tasks': args.tasks,
                    'learner': {'boundary': boundary, 'repartitioning': repartitioning,
                                'consistency': consistency, **learner_extra},
                    'out': str(out / f'{tag}/seed{seed}')})
    return specs


def _say(line: str) -> None:
    print(line, flush=True)


def run_cell(spec: dict, domain: Optional[int]) -> dict:
    """One cell on the real graph (called in its own process); returns and writes cell.json."""
    from ginko_commander import CommanderError, GinkoCommander
    from ginko_commander.session import GinkoSession, SessionError
    from ginko_cli.experiment import DEFAULT_TASKS, json_safe, load_run, replay
    from ginko_learner.analysis import early_late_steps, event_flags
    out = Path(spec['out'])
    out.mkdir(parents=True, exist_ok=True)
    overrides = {'ginko_learner': dict(spec['learner']),
                 'ginko_sim': {'world': spec['world'], 'seed': int(spec['seed'])},
                 'ginko_planner': {'cost': spec['cost']}}
    result: dict[str, Any] = {'spec': spec, 'ok': False}
    started = time.monotonic()
    try:
        session = GinkoSession(out=out, domain=domain, record=False, overrides=overrides)
        session.start()
    except SessionError as err:
        result['error'] = f'graph did not start: {err}'
        (out / 'cell.json').write_text(json.dumps(result, indent=2) + '\n')
        return result
    tasks: list[dict] = []
    try:
        with GinkoCommander(domain_id=session.domain) as commander:
            wander_start = time.monotonic()
            learned = _wander(session, commander, int(spec['steps']), int(spec['seed']))
            result['wander_seconds'] = round(time.monotonic() - wander_start, 2)
            result['experiences_lost'] = max(int(spec['steps']) - learned, 0)
            commander.reset()
            for lower, upper in DEFAULT_TASKS[:int(spec['tasks'])]:
                tasks.append(_task(commander, lower, upper))
            commander.spin(0.5)  # let the learner take the last steps from its topics
            model = commander.get_model().model
            result['learner_regions'] = len(model.regions)
            result['learner_experiences'] = int(model.experiences)
        result['ok'] = True
    except (CommanderError, CommandError) as err:
        result['error'] = str(err)
    finally:
        session.stop()
    result['tasks'] = tasks
    wandered = int(spec['steps']) - int(result.get('experiences_lost') or 0)
    summary = {'out': str(out), 'steps': wandered, 'seed': spec['seed'],
               'world': spec['world'], 'tasks': tasks}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    if result['ok']:
        try:
            run = load_run(out)
            rep = replay(run, snapshot_steps=())
            n = min(run.wander_steps or len(rep.observations), len(rep.observations))
            flags = event_flags(rep.observations, 'misclassified')[:n]
            _, last = early_late_steps(n)
            result.update({
                'experiences': len(rep.observations), 'wander_experiences': n,
                'last_steps': last,
                'misclassification_final': float(flags[n - last:].mean()) if n else None,
                'misclassifications': int(flags.sum()),
                'regions_final': int(rep.region_counts[-1].sum()),
                'learn_seconds': round(rep.learn_seconds, 3)})
        except CommandError as err:
            result['ok'] = False
            result['error'] = f'journal not readable: {err}'
    ok = [t for t in tasks if t['success']]
    result['nav_success'] = len(ok) / len(tasks) if tasks else None
    result['nav_steps_taken'] = (statistics.mean(t['steps_taken'] for t in ok) if ok
                                 else None)
    result['seconds'] = round(time.monotonic() - started, 1)
    result = json_safe(result)
    (out / 'cell.json').write_text(json.dumps(result, indent=2, allow_nan=False) + '\n')
    return result


def _wander(session, commander, steps: int, seed: int, *, grace: float = 30.0) -> int:
    """The explorer's wander of ``steps`` steps; the experiences the learner acknowledged.

    Returns when the learner has learned every step, or when, the explorer done, the learner
    acknowledged nothing more for ``grace`` seconds (it dropped some: the cell goes on and
    says so).
    """
    log_path = session.out / 'logs' / 'ginko_explorer.log'
    base_status = commander.learner_status(timeout=5.0)
    base = base_status.experiences if base_status is not None else 0
    with open(log_path, 'a') as log:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'ginko_monitor.explorer_node', '--ros-args',
             '-p', f'steps:={steps}', '-p', f'seed:={seed}', '-p', 'max_hold:=10'],
            env=session.env, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        try:
            last, progress = -1, time.monotonic()
            while True:
                commander.spin(0.2)
                session.supervise()
                status = commander.learner_status()
                learned = (status.experiences - base) if status is not None else 0
                if learned != last:
                    last, progress = learned, time.monotonic()
                rc = proc.poll()
                if rc not in (None, 0):
                    raise CommandError(f'the explorer failed (exit {rc}); see {log_path}')
                if rc == 0 and (learned >= steps or time.monotonic() - progress > grace):
                    return learned
        finally:
            if proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=10)


def _plan_metrics(commander, lower, upper, cost: str) -> dict:
    response = commander.plan(lower, upper, (), cost=cost)
    if not response.success:
        return {'planned': False}
    return {'planned': True, 'plan_steps': len(response.steps),
            'expected_steps': float(sum(s.expected_steps for s in response.steps))}


def _task(commander, lower, upper) -> dict:
    task: dict[str, Any] = {'goal_lower': list(lower), 'goal_upper': list(upper)}
    for cost in COSTS:
        task[f'plan_cost_{cost}'] = _plan_metrics(commander, lower, upper, cost)
    start = time.monotonic()
    if not commander.navigate(lower, upper):
        task.update(success=False, message='goal rejected', steps_taken=0, patch_plans=0)
        return task
    result = commander.wait_for_task(timeout=600)
    task.update(success=bool(result.success), message=result.message,
                steps_taken=int(result.steps_taken), patch_plans=int(result.patch_plans),
                replans=int(result.replans), explore_steps=int(result.explore_steps),
                seconds=round(time.monotonic() - start, 2))
    return task


# ------------------------------------------------------------------------------------ driver


def run(args: argparse.Namespace) -> int:
    if args.run_cell is not None:
        spec = json.loads(args.run_cell.read_text())
        result = run_cell(spec, spec.get('domain'))
        return 0 if result.get('ok') else 1
    for name in ('steps', 'seeds', 'jobs'):
        if getattr(args, name) < 1:
            raise CommandError(f'--{name} must be >= 1, got {getattr(args, name)}')
    if args.tasks < 0:
        raise CommandError(f'--tasks must be >= 0, got {args.tasks}')
    from ginko_cli.bootstrap import ROOT
    out = (args.out or ROOT / 'runs' / time.strftime('ablation-%Y%m%d-%H%M%S')).resolve()
    out.mkdir(parents=True, exist_ok=True)
    specs = plan_cells(args, out)
    _say(f'ablation: {len(specs)} cells ({args.steps} steps each) with {args.jobs} jobs into '
         f'{out}')
    results = run_cells(specs, jobs=args.jobs, domain_base=args.domain_base)
    paths = write_tables(results, out, args)
    for p in paths:
        _say(f'wrote {p}')
    failed = [r for r in results if not r.get('ok')]
    for r in failed:
        _say(f'cell {r["spec"]["out"]} failed: {r.get("error", "unknown error")}')
    return 0 if not failed else 1


def run_cells(specs: Sequence[dict], *, jobs: int, domain_base: Optional[int]) -> list[dict]:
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
            cmd = [sys.executable, str(Path(__file__).resolve().parents[1] / 'ginko'),
                   'ablation', '--run-cell', str(spec_path)]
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
            _say(f'  [{done[0]}/{len(specs)}] {spec["out"]}: '
                 + ('ok' if result.get('ok') else 'FAILED')
                 + (f', final misclassification {mis:.4f}' if isinstance(mis, float) else '')
                 + (f', nav {result["nav_success"]:.0%}'
                    if isinstance(result.get('nav_success'), float) else ''))
        return result

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(one, specs))


# ------------------------------------------------------------------------------------ tables


def _mean(values: Sequence[Optional[float]]) -> Optional[float]:
    v = [x for x in values if isinstance(x, (int, float)) and math.isfinite(x)]
    return statistics.mean(v) if v else None


def _sd(values: Sequence[Optional[float]]) -> Optional[float]:
    v = [x for x in values if isinstance(x, (int, float)) and math.isfinite(x)]
    return statistics.stdev(v) if len(v) > 1 else None


def _cell(m: Optional[float], s: Optional[float], spec: str) -> str:
    if m is None:
        return 'n/a'
    return format(m, spec) + ('' if s is None else f' ± {format(s, spec)}')


def _task_metric(results: Sequence[dict], key: str, field: str) -> list[float]:
    values = []
    for r in results:
        for t in r.get('tasks') or []:
            v = (t.get(key) or {}).get(field)
            if isinstance(v, (int, float)):
                values.append(float(v))
    return values


def aggregate(results: Sequence[dict]) -> list[dict]:
    """One row per (world, strategy, cost): means and standard deviations over seeds."""
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        s = r['spec']
        groups.setdefault((s['world'], s['strategy'], s['cost']), []).append(r)
    rows = []
    for (world, strategy, cost), rs in groups.items():
        ok = [r for r in rs if r.get('ok')]
        tasks = [t for r in ok for t in r.get('tasks') or []]
        reached = [t for t in tasks if t.get('success')]
        row = {'world': Path(world).stem, 'strategy': strategy, 'cost': cost,
               'seeds': len(rs), 'ok': len(ok)}
        for key in ('misclassification_final', 'regions_final', 'learn_seconds',
                    'wander_seconds', 'nav_success'):
            vals = [r.get(key) for r in ok]
            row[key] = _mean(vals)
            row[key + '_sd'] = _sd(vals)
        row['tasks'] = len(tasks)
        row['tasks_reached'] = len(reached)
        row['experiences_lost'] = sum(int(r.get('experiences_lost') or 0) for r in ok)
        row['nav_steps_taken'] = _mean([t['steps_taken'] for t in reached])
        row['patch_plans'] = sum(int(t.get('patch_plans', 0)) for t in tasks)
        for c in COSTS:
            key = f'plan_cost_{c}'
            row[f'plan_steps_{c}'] = _mean(_task_metric(ok, key, 'plan_steps'))
            row[f'expected_steps_{c}'] = _mean(_task_metric(ok, key, 'expected_steps'))
        rows.append(row)
    return rows


def write_tables(results: Sequence[dict], out: Path, args: argparse.Namespace) -> list[Path]:
    """ablation.md, ablation.csv, ablation_runs.csv and cost.csv."""
    rows = aggregate(results)
    main_rows = [r for r in rows if r['cost'] == 'steps']
    fields = ['world', 'strategy', 'seeds', 'ok', 'misclassification_final',
              'misclassification_final_sd', 'regions_final', 'regions_final_sd',
              'learn_seconds', 'learn_seconds_sd', 'wander_seconds', 'nav_success',
              'nav_success_sd', 'tasks', 'tasks_reached', 'nav_steps_taken', 'patch_plans',
              'experiences_lost']
    paths = []
    path = out / 'ablation.csv'
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction='ignore')
        w.writeheader()
        w.writerows(main_rows)
    paths.append(path)
    path = out / 'ablation_runs.csv'
    run_fields = ['world', 'strategy', 'cost', 'seed', 'ok', 'misclassification_final',
                  'last_steps', 'misclassifications', 'regions_final', 'learn_seconds',
                  'wander_seconds', 'experiences_lost', 'nav_success', 'nav_steps_taken',
                  'error', 'out']
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=run_fields, extrasaction='ignore')
        w.writeheader()
        for r in results:
            s = r['spec']
            w.writerow({**{k: r.get(k) for k in run_fields}, 'world': Path(s['world']).stem,
                        'strategy': s['strategy'], 'cost': s['cost'], 'seed': s['seed'],
                        'out': s['out']})
    paths.append(path)
    cost_fields = ['world', 'strategy', 'cost', 'seeds', 'plan_steps_steps',
                   'expected_steps_steps', 'plan_steps_expected_steps',
                   'expected_steps_expected_steps', 'nav_success', 'nav_steps_taken',
                   'tasks', 'tasks_reached']
    cost_rows = [r for r in rows if r['strategy'] == DEFAULT_STRATEGY]
    path = out / 'cost.csv'
    with open(path, 'w', newline='') as f:
        w = csv.DictWriter(f, fieldnames=cost_fields, extrasaction='ignore')
        w.writeheader()
        w.writerows(cost_rows)
    paths.append(path)

    lines = [f'# GINKO ablation: {args.steps} wander steps, {args.seeds} seed(s) per cell', '',
             'Each cell ran the real node graph on its own ROS domain: the explorer\'s seeded '
             f'wander, then {args.tasks} navigation task(s) of `scripts/ginko run`. Final '
             'misclassification: the rate over the last 5,000 wander steps (or the last '
             'quarter of a shorter wander), from the learner\'s journal learned again offline; '
             'learning time: seconds to learn the whole journal again in-process with the '
             'cell\'s strategy; navigation: tasks reached. Mean ± standard deviation over '
             f'seeds. Noisy world: learner dead band {args.noisy_dead_band}.', '',
             '| world | boundary | repartitioning | consistency | final misclassification | '
             'regions | learning time (s) | navigation success | steps per reached task |',
             '|---|---|---|---|---|---|---|---|---|']
    for r in sorted(main_rows, key=lambda r: (r['world'], r['strategy'])):
        b, rp, c = r['strategy'].split('-')
        failed = '' if r['ok'] == r['seeds'] else f' ({r["seeds"] - r["ok"]} failed)'
        if r.get('experiences_lost'):
            failed += f' ({r["experiences_lost"]} steps not learned)'
        lines.append(
            f'| {r["world"]} | {b} | {rp} | {c} | '
            f'{_cell(r["misclassification_final"], r["misclassification_final_sd"], ".4f")}'
            f'{failed} | {_cell(r["regions_final"], r["regions_final_sd"], ".1f")} | '
            f'{_cell(r["learn_seconds"], r["learn_seconds_sd"], ".2f")} | '
            f'{_cell(r["nav_success"], r["nav_success_sd"], ".2f")} '
            f'({r["tasks_reached"]}/{r["tasks"]}) | {_cell(r["nav_steps_taken"], None, ".1f")} |')
    lines += ['', '## Quantitative extension: the planner\'s cost', '',
              f'Strategy {DEFAULT_STRATEGY}. *Plans*: for every task both costs\' plans on '
              'the same model (just before the task): plan steps and expected action steps '
              '(from the regions\' mean change per step). *Navigation*: the planner node '
              'configured with that cost (`ginko_planner.cost`).', '',
              '| world | planner cost | plan steps (steps) | expected action steps (steps) | '
              'plan steps (expected_steps) | expected action steps (expected_steps) | '
              'navigation success | action steps per reached task |',
              '|---|---|---|---|---|---|---|---|']
    for r in sorted(cost_rows, key=lambda r: (r['world'], r['cost'])):
        lines.append(
            f'| {r["world"]} | {r["cost"]} | {_cell(r["plan_steps_steps"], None, ".2f")} | '
            f'{_cell(r["expected_steps_steps"], None, ".1f")} | '
            f'{_cell(r["plan_steps_expected_steps"], None, ".2f")} | '
            f'{_cell(r["expected_steps_expected_steps"], None, ".1f")} | '
            f'{_cell(r["nav_success"], None, ".2f")} ({r["tasks_reached"]}/{r["tasks"]}) | '
            f'{_cell(r["nav_steps_taken"], None, ".1f")} |')
    failed = [r for r in results if not r.get('ok')]
    if failed:
        lines += ['', '## Failed cells', '']
        lines += [f'- `{r["spec"]["out"]}`: {r.get("error", "unknown")}' for r in failed]
    path = out / 'ablation.md'
    path.write_text('\n'.join(lines) + '\n')
    paths.insert(0, path)
    return paths
