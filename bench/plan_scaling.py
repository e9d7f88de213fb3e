#!/usr/bin/env python3
"""OQB plan time against the number of characteristic regions and of sensors.

Synthetic grid models: for D sensors there are 2D actions (one per direction of each sensor);
each action's regions are the cells of a grid over [0, 10]^D (outer cells extend to infinity),
with the action's nominal behaviour except in a share of the cells (``--blocked``, seeded) where
it is blocked (all zero), as after learning obstacles. The task goes from near one corner,
(0.5, ..., 0.5), into the opposite corner box [8.5, 9.5]^D, so a plan changes every sensor.
Also the hand-written correct model of the default world (26 regions), the case /ginko/plan
serves most.

For every case, kept apart because they cost differently: the time to build the PlanningModel
(once per model version); a cold plan (the first plan of a goal on a fresh PlanningModel: the
first request after a model change); a new goal on a warm PlanningModel (its swept OQBs kept,
the goal's regression not); warm plans (repeated plans to one goal from random starts in the start
cell: swept OQBs and, for up to two sensors, the regression from the goal are kept per
PlanningModel); and plans that fail, cold and warm: the same model without the actions that
increase the first sensor, so no plan reaches the goal and the search runs until it is exhausted
(what a request for an unreachable goal costs). Medians over the runs; cold figures over 3
fresh models.
The last line is one JSON object with all figures; ``headline`` is the 500-region, 2-sensor
case: ``p50_ms`` of repeated plans must be <= 1 ms.

Usage (in the project environment, e.g. after ``eval "$(scripts/ginko env)"``):
    bench/plan_scaling.py [--regions 10 100 500 2000] [--dims 2 4 8] [--repeats 30]
        [--sensors 2 4 6 8] [--sensor-regions 500]

``--sensors`` adds a table of cold and warm plans for 2, 4, 6 and 8 sensors (``sensor_scaling``)
with the search each ran; the JSON line's ``sensors`` holds it.
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time

import numpy as np

from ginko_learner.box import Box
from ginko_learner.regions import CharacteristicRegion
from ginko_planner.errors import NoPlanError
from ginko_planner import oqb
from ginko_planner.oqb import native
from ginko_planner.oqb import PlanningModel, plan, validate_plan

INF = math.inf


def pieces_for(n: int, dim: int) -> list[int]:
    """Cells per sensor so that their product is as large as possible but at most n."""
    k = [1] * dim
    while True:
        d = int(np.argmin(k))
        if math.prod(k) // k[d] * (k[d] + 1) > n:
            return k
        k[d] += 1


def grid_model(n_regions: int, dim: int, *, blocked: float = 0.1,
               seed: int = 0) -> dict[str, list[CharacteristicRegion]]:
    """A synthetic learned model of about ``n_regions`` regions over ``dim`` sensors."""
    rng = np.random.default_rng(seed)
    actions = [(f's{d}_{"up" if sign > 0 else "down"}', d, sign)
               for d in range(dim) for sign in (1, -1)]
    k = pieces_for(max(1, n_regions // len(actions)), dim)
    edges = [np.linspace(0.0, 10.0, kk + 1) for kk in k]
    corner_lo = tuple(0 for _ in k)
    corner_hi = tuple(kk - 1 for kk in k)
    model = {}
    for name, d, sign in actions:
        regions = []
        for idx in itertools.product(*[range(kk) for kk in k]):
            lower = tuple(-INF if i == 0 else float(edges[j][i]) for j, i in enumerate(idx))
            upper = tuple(INF if i == k[j] - 1 else float(edges[j][i + 1])
                          for j, i in enumerate(idx))
            behaviour = [0] * dim
            if math.prod(k) == 1 or idx in (corner_lo, corner_hi) or rng.random() >= blocked:
                behaviour[d] = sign
            mean = tuple(0.2 * b for b in behaviour)
            regions.append(CharacteristicRegion(name, len(regions), Box(lower, upper),
                                                tuple(behaviour), data_count=10,
                                                change_mean=mean))
        model[name] = regions
    return model


def default_world_model() -> dict[str, list[CharacteristicRegion]]:
    """The correct model of the default world (as in test/helpers/planner_world.py)."""
    def b(xlo, xhi, ylo, yhi):
        return Box((xlo, ylo), (xhi, yhi))
    spec = {
        'move_right': ((1, 0), [(b(-INF, 2.75, -INF, INF), 1), (b(2.75, 4.25, -INF, 6.25), 0),
                                (b(2.75, 4.25, 6.25, INF), 1), (b(4.25, 5.75, -INF, INF), 1),
                                (b(5.75, 7.25, -INF, 3.75), 1), (b(5.75, 7.25, 3.75, INF), 0),
                                (b(7.25, 9.75, -INF, INF), 1), (b(9.75, INF, -INF, INF), 0)]),
        'move_left': ((-1, 0), [(b(-INF, 0.25, -INF, INF), 0), (b(0.25, 2.75, -INF, INF), 1),
                                (b(2.75, 4.25, -INF, 6.25), 0), (b(2.75, 4.25, 6.25, INF), 1),
                                (b(4.25, 5.75, -INF, INF), 1), (b(5.75, 7.25, -INF, 3.75), 1),
                                (b(5.75, 7.25, 3.75, INF), 0), (b(7.25, INF, -INF, INF), 1)]),
        'move_up': ((0, 1), [(b(-INF, 5.75, -INF, 9.75), 1), (b(5.75, 7.25, -INF, 3.75), 1),
                             (b(5.75, 7.25, 3.75, 9.75), 0), (b(7.25, INF, -INF, 9.75), 1),
                             (b(-INF, INF, 9.75, INF), 0)]),
        'move_down': ((0, -1), [(b(-INF, INF, -INF, 0.25), 0), (b(-INF, 2.75, 0.25, INF), 1),
                                (b(2.75, 4.25, 0.25, 6.25), 0), (b(2.75, 4.25, 6.25, INF), 1),
                                (b(4.25, INF, 0.25, INF), 1)]),
    }
    model = {}
    for action, (nominal, regions) in spec.items():
        model[action] = [
            CharacteristicRegion(action, i, box, nominal if free else (0, 0), data_count=10,
                                 change_mean=tuple(0.2 * v for v in nominal) if free
                                 else (0.0, 0.0))
            for i, (box, free) in enumerate(regions)]
    return model


def repeated(pm: PlanningModel, starts, goal: Box, repeats: int, budget_s: float) -> list:
    """Times (ms) of plans on one PlanningModel from the starts in turn."""
    times = []
    deadline = time.perf_counter() + budget_s
    for start in itertools.islice(itertools.cycle(starts), repeats):
        t = time.perf_counter()
        try:
            plan(pm, start, goal)
        except NoPlanError:
            pass
        times.append((time.perf_counter() - t) * 1e3)
        if time.perf_counter() > deadline and len(times) >= 3:
            break
    return times


def failing(model, starts, goal: Box, repeats: int, budget_s: float) -> dict:
    """Cold and warm times (ms) of plans that fail: no action of the model increases sensor 0."""
    first_sensor_up = [a for a, regions in model.items()
                       if regions and any(r.behaviour[0] > 0 for r in regions)]
    cut = {a: r for a, r in model.items() if a not in first_sensor_up}
    colds, reason = [], None
    for _ in range(3):
        fresh = PlanningModel(cut)
        t = time.perf_counter()
        try:
            plan(fresh, starts[0], goal)
            return {'fail_cold_ms': None, 'fail_warm_p50_ms': None, 'fail_reason': 'planned'}
        except NoPlanError as err:
            reason = err.reason
        colds.append((time.perf_counter() - t) * 1e3)
    warm = repeated(PlanningModel(cut), starts, goal, repeats, budget_s)
    return {'fail_cold_ms': float(np.median(colds)), 'fail_warm_p50_ms': float(np.median(warm)),
            'fail_reason': reason}


def measure(model, starts, goal: Box, repeats: int, budget_s: float) -> dict:
    """Build, cold, new-goal, warm and failing plan times (ms) and the plan found."""
    builds, colds = [], []
    for _ in range(3):  # a fresh PlanningModel: what every new model version costs
        t = time.perf_counter()
        fresh = PlanningModel(model)
        builds.append((time.perf_counter() - t) * 1e3)
        t = time.perf_counter()
        try:
            first = plan(fresh, starts[0], goal)
        except NoPlanError as err:
            return {'regions': len(fresh), 'build_ms': float(np.median(builds)), 'plan': None,
                    'reason': err.reason, 'nodes': err.nodes_expanded,
                    'cold_ms': (time.perf_counter() - t) * 1e3}
        colds.append((time.perf_counter() - t) * 1e3)
    warm_pm = PlanningModel(model)
    times = repeated(warm_pm, starts, goal, repeats, budget_s)
    shifted = Box(tuple(lo - 0.25 for lo in goal.lower), tuple(hi - 0.25 for hi in goal.upper))
    t = time.perf_counter()
    try:
        plan(warm_pm, starts[0], shifted)
    except NoPlanError:
        pass
    new_goal_ms = (time.perf_counter() - t) * 1e3
    python_p50 = None
    if oqb.COMPILED_SEARCH and fresh.dim == 2:  # the peer: the Python search it mirrors
        compiled = native._oqb_native
        native._oqb_native = None
        try:
            python_p50 = float(np.median(repeated(PlanningModel(model), starts, goal, repeats,
                                                  budget_s)))
        finally:
            native._oqb_native = compiled
    return {'regions': len(fresh), 'build_ms': float(np.median(builds)),
            'cold_ms': float(np.median(colds)), 'new_goal_ms': new_goal_ms,
            'p50_ms': float(np.median(times)), 'warm_p50_ms': float(np.median(times)),
            'python_p50_ms': python_p50,
            **failing(model, starts, goal, repeats, budget_s),
            'p90_ms': float(np.percentile(times, 90)), 'runs': len(times),
            'steps': len(first.steps), 'nodes': first.nodes_expanded,
            'valid': not validate_plan(model, first, starts[0], goal), 'plan': first.actions}


def sensor_scaling(sensors: list[int], n_regions: int, repeats: int, budget_s: float,
                   blocked: float, seed: int) -> list[dict]:
    """Cold and warm plans against the number of sensors (issue 19, item 7), one table.

    For each D in ``sensors`` the grid model of about ``n_regions`` regions: a cold plan on a
    fresh PlanningModel (the first request after a model change) and warm plans from the start
    cell on one PlanningModel, with the search ``plan`` says it ran (``Plan.search``: the
    compiled breadth-first one for two sensors, the Python A* one for more).
    """
    rng = np.random.default_rng(seed + 1)
    rows = []
    print(f'plans against sensors: grid models of about {n_regions} regions, cold (fresh '
          'PlanningModel) and warm (one PlanningModel, starts in the start cell)')
    header = (f'{"D":>2} {"regions":>7} {"build ms":>9} {"cold ms":>8} {"warm p50":>9} '
              f'{"warm p90":>9} {"steps":>5} {"nodes":>6} {"valid":>5}  search')
    print(header)
    print('-' * len(header), flush=True)
    for dim in sensors:
        model = grid_model(n_regions, dim, blocked=blocked, seed=seed)
        starts = [tuple(0.2 + 0.6 * rng.random() for _ in range(dim)) for _ in range(8)]
        goal = Box((8.5,) * dim, (9.5,) * dim)
        r = measure(model, starts, goal, repeats, budget_s)
        search = ''
        if r.get('plan') is not None:
            search = plan(PlanningModel(model), starts[0], goal).search
            print(f'{dim:>2} {r["regions"]:>7} {r["build_ms"]:>9.2f} {r["cold_ms"]:>8.2f} '
                  f'{r["p50_ms"]:>9.3f} {r["p90_ms"]:>9.3f} {r["steps"]:>5} {r["nodes"]:>6} '
                  f'{str(r["valid"]):>5}  {search}', flush=True)
        else:
            print(f'{dim:>2} {r["regions"]:>7} {r["build_ms"]:>9.2f} {r["cold_ms"]:>8.2f}  no '
                  f'plan: {r["reason"]}', flush=True)
        rows.append({'dim': dim, 'search': search, **{k: v for k, v in r.items() if k != 'plan'}})
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--regions', type=int, nargs='+', default=[10, 100, 500, 2000])
    parser.add_argument('--dims', type=int, nargs='+', default=[2, 4, 6, 8])
    parser.add_argument('--repeats', type=int, default=30)
    parser.add_argument('--budget', type=float, default=2.0,
                        help='seconds of repeated plans per case at most')
    parser.add_argument('--blocked', type=float, default=0.3,
                        help='share of grid cells where an action is blocked')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--sensors', type=int, nargs='*', default=[2, 4, 6, 8],
                        help='sensor counts of the cold/warm table (none: no table)')
    parser.add_argument('--sensor-regions', type=int, default=500,
                        help='regions of the models of the cold/warm table')
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)

    rows = []

    def report(name: str, dim: int, r: dict) -> None:
        rows.append((name, dim, r))
        if r.get('plan') is None:
            print(f'{name:>14} {dim:>2} {r["regions"]:>7} {r["build_ms"]:>9.2f} '
                  f'{r["cold_ms"]:>8.2f}  no plan: {r["reason"]}', flush=True)
            return
        python = '' if r['python_p50_ms'] is None else f'{r["python_p50_ms"]:.3f}'
        fail = ('' if r['fail_cold_ms'] is None
                else f'{r["fail_cold_ms"]:.2f} / {r["fail_warm_p50_ms"]:.2f}')
        print(f'{name:>14} {dim:>2} {r["regions"]:>7} {r["build_ms"]:>9.2f} {r["cold_ms"]:>8.2f} '
              f'{r["new_goal_ms"]:>8.2f} {r["p50_ms"]:>7.3f} {r["p90_ms"]:>7.3f} {python:>9} '
              f'{fail:>15} {r["steps"]:>5} {r["nodes"]:>6} {str(r["valid"]):>5}', flush=True)

    print(f'OQB plan time (sweep reading, cost steps); numpy {np.__version__}, '
          f'{args.blocked:.0%} of grid cells blocked, seed {args.seed}; compiled search '
          f'{"built" if oqb.COMPILED_SEARCH else "NOT BUILT"} (py p50: the same plans with the '
          'Python search, 2 sensors)')
    header = (f'{"model":>14} {"D":>2} {"regions":>7} {"build ms":>9} {"cold ms":>8} '
              f'{"new goal":>8} {"p50 ms":>7} {"p90 ms":>7} {"py p50 ms":>9} '
              f'{"fail cold/warm":>15} {"steps":>5} {"nodes":>6} {"valid":>5}')
    print(header)
    print('-' * len(header), flush=True)
    world = default_world_model()
    world_starts = [(1.0 + 0.5 * rng.random(), 1.0 + 0.5 * rng.random()) for _ in range(8)]
    report('default world', 2, measure(world, world_starts, Box((8.0, 8.0), (9.5, 9.5)),
                                       args.repeats, args.budget))
    for dim in args.dims:
        for n in args.regions:
            model = grid_model(n, dim, blocked=args.blocked, seed=args.seed)
            starts = [tuple(0.2 + 0.6 * rng.random() for _ in range(dim)) for _ in range(8)]
            goal = Box((8.5,) * dim, (9.5,) * dim)
            report(f'grid {n}', dim, measure(model, starts, goal, args.repeats, args.budget))
    headline = next((r for name, dim, r in rows if name == 'grid 500' and dim == 2), None)
    figures = {
        'headline': {'case': 'grid 500, D=2',
                     'p50_ms': headline.get('p50_ms') if headline else None,
                     'target_ms': 1.0,
                     'meets_target': bool(headline and headline.get('p50_ms') is not None
                                          and headline['p50_ms'] <= 1.0)},
        'default_world_p50_ms': rows[0][2].get('p50_ms'),
        'default_world_cold_ms': rows[0][2].get('cold_ms'),
        'default_world_fail_cold_ms': rows[0][2].get('fail_cold_ms'),
        'cases': [{'model': name, 'dim': dim,
                   **{k: v for k, v in r.items() if k != 'plan'}} for name, dim, r in rows],
    }
    if args.sensors:
        figures['sensors'] = sensor_scaling(args.sensors, args.sensor_regions, args.repeats,
                                            args.budget, args.blocked, args.seed)
    print(json.dumps(figures))
    return 0


if __name__ == '__main__':
    sys.exit(main())
