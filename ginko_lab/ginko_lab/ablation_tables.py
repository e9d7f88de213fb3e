"""The ablation's tables: one row per world and strategy (means over seeds), one per cell.

``ablation.md`` (markdown), ``ablation.csv`` (one row per world and strategy),
``ablation_runs.csv`` (one row per cell) and ``cost.csv`` (the planner's two costs).
"""
from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path
from typing import Optional, Sequence

from ginko_lab.ablation_cells import DEFAULT_STRATEGY, Ablation
from ginko_planner.oqb import COSTS

__all__ = ['aggregate', 'write_tables']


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


def write_tables(results: Sequence[dict], ablation: Ablation) -> list[Path]:
    """ablation.md, ablation.csv, ablation_runs.csv and cost.csv into the ablation's folder."""
    out = ablation.out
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
                  'tries', 'host', 'error', 'out', 'worker_out']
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

    lines = [f'# GINKO ablation: {ablation.steps} wander steps, {ablation.seeds} seed(s) per '
             'cell', '',
             ('Each cell wandered the pure simulator offline (`--offline`: the explorer\'s '
              'seeded wander, no graph, no navigation). Final ' if ablation.offline else
              'Each cell ran the real node graph on its own ROS domain: the explorer\'s seeded '
              f'wander, then {ablation.tasks} navigation task(s) of `scripts/ginko run`. Final ')
             + 'misclassification: the rate over the last 5,000 wander steps (or the last '
             'quarter of a shorter wander), from the learner\'s journal learned again offline; '
             'learning time: seconds to learn the whole journal again in-process with the '
             'cell\'s strategy; navigation: tasks reached. Mean ± standard deviation over '
             f'seeds. Noisy world: learner dead band {ablation.noisy_dead_band}. Runs: the runs '
             'pooled in the row (ok) of those run.', '',
             '| world | boundary | repartitioning | consistency | runs | '
             'final misclassification | regions | learning time (s) | navigation success | '
             'steps per reached task |',
             '|---|---|---|---|---|---|---|---|---|---|']
    for r in sorted(main_rows, key=lambda r: (r['world'], r['strategy'])):
        b, rp, c = r['strategy'].split('-')
        failed = '' if r['ok'] == r['seeds'] else f' ({r["seeds"] - r["ok"]} failed)'
        if r.get('experiences_lost'):
            failed += f' ({r["experiences_lost"]} steps not learned)'
        lines.append(
            f'| {r["world"]} | {b} | {rp} | {c} | {r["ok"]} of {r["seeds"]} | '
            f'{_cell(r["misclassification_final"], r["misclassification_final_sd"], ".4f")}'
            f'{failed} | {_cell(r["regions_final"], r["regions_final_sd"], ".1f")} | '
            f'{_cell(r["learn_seconds"], r["learn_seconds_sd"], ".2f")} | '
            f'{_cell(r["nav_success"], r["nav_success_sd"], ".2f")} '
            f'({r["tasks_reached"]}/{r["tasks"]}) | {_cell(r["nav_steps_taken"], None, ".1f")} |')
    cost_lines = ['', '## Quantitative extension: the planner\'s cost', '',
                  f'Strategy {DEFAULT_STRATEGY}. *Plans*: for every task both costs\' plans '
                  'on the same model (just before the task): plan steps and expected action '
                  'steps (from the regions\' mean change per step). *Navigation*: the planner '
                  'node configured with that cost (`ginko_planner.cost`).', '',
                  '| world | planner cost | runs | plan steps (steps) | expected action steps '
                  '(steps) | plan steps (expected_steps) | expected action steps '
                  '(expected_steps) | navigation success | action steps per reached task |',
                  '|---|---|---|---|---|---|---|---|---|']
    for r in sorted(cost_rows, key=lambda r: (r['world'], r['cost'])):
        cost_lines.append(
            f'| {r["world"]} | {r["cost"]} | {r["ok"]} of {r["seeds"]} | '
            f'{_cell(r["plan_steps_steps"], None, ".2f")} | '
            f'{_cell(r["expected_steps_steps"], None, ".1f")} | '
            f'{_cell(r["plan_steps_expected_steps"], None, ".2f")} | '
            f'{_cell(r["expected_steps_expected_steps"], None, ".1f")} | '
            f'{_cell(r["nav_success"], None, ".2f")} ({r["tasks_reached"]}/{r["tasks"]}) | '
            f'{_cell(r["nav_steps_taken"], None, ".1f")} |')
    if not ablation.offline:  # offline cells have no planner
        lines += cost_lines
    failed_cells = [r for r in results if not r.get('ok')]
    if failed_cells:
        lines += ['', '## Failed cells', '']
        lines += [f'- `{r["spec"]["out"]}`: {r.get("error", "unknown")}' for r in failed_cells]
    path = out / 'ablation.md'
    path.write_text('\n'.join(lines) + '\n')
    paths.insert(0, path)
    return paths
