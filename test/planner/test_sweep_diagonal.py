"""Swept OQBs of behaviours that change several sensors; the search the planner says it runs."""
from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ginko_learner.box import Box
from ginko_learner.regions import CharacteristicRegion as Region
from ginko_planner.oqb import backproject_sweep, plan, validate_plan
from ginko_planner.oqb import native as oqb_native
from ginko_planner.oqb.sweep import _MOST_DIAGONAL_PIECES

INF = math.inf


def _down_left_model():
    """'dl' moves down and left except in a blocked box [5, 6] x [4, 6]; 'l' moves left."""
    dl = [Region('dl', 0, Box((-INF, -INF), (INF, 4.0)), (-1, -1)),
          Region('dl', 1, Box((-INF, 4.0), (5.0, INF)), (-1, -1)),
          Region('dl', 2, Box((5.0, 4.0), (6.0, 6.0)), (0, 0)),
          Region('dl', 3, Box((6.0, 4.0), (INF, INF)), (-1, -1)),
          Region('dl', 4, Box((5.0, 6.0), (6.0, INF)), (-1, -1))]
    return {'dl': dl, 'l': [Region('l', 5, Box.everything(2), (-1, 0))]}


def test_diagonal_sweep_leaves_out_the_shadow_of_the_blocked_box():
    """From above-right of the blocked box a down-left move may run into it: only the points
    left of it (x <= 5) or below it (y <= 4) keep a clear way to the goal."""
    swept = backproject_sweep(Box((1.0, 1.0), (2.0, 2.0)), _down_left_model(), 'dl', (-1, -1))
    assert swept == [Box((1.0, 1.0), (5.0, INF)), Box((5.0, 1.0), (INF, 4.0))]


def test_diagonal_sweep_keeps_clearance_from_the_sides_only():
    swept = backproject_sweep(Box((1.0, 1.0), (2.0, 2.0)), _down_left_model(), 'dl', (-1, -1),
                              clearance=0.5)
    assert swept == [Box((1.0, 1.0), (5.0, INF)), Box((5.0, 1.0), (INF, 4.0))]


def test_a_plan_goes_around_the_shadow_and_validates():
    model = _down_left_model()
    goal = Box((1.0, 1.0), (2.0, 2.0))
    p = plan(model, (8.0, 8.0), goal)
    assert p.actions == ('l', 'dl')
    assert [s.oqb for s in p.steps] == [Box((1.0, 1.0), (INF, INF)), Box((1.0, 1.0), (5.0, INF))]
    assert validate_plan(model, p, (8.0, 8.0), goal) == []
    assert p.search.startswith('breadth-first (a behaviour changes several sensors')


def _way_meets(point, goal, behaviour, q_lo, q_hi):
    """Whether the box from ``point`` to the goal's nearest point meets the open box
    (q_lo, q_hi): written apart from the sweep, as the definition reads."""
    nearest = [min(max(p, gl), gh) for p, gl, gh in zip(point, goal.lower, goal.upper)]
    for p, n, b, ql, qh in zip(point, nearest, behaviour, q_lo, q_hi):
        lo, hi = (min(p, n), max(p, n)) if b else (p, p)
        if lo == hi:
            if not ql < lo < qh:
                return False
        elif not (lo < qh and hi > ql):
            return False
    return True


@st.composite
def diagonal_cases(draw):
    dim = draw(st.integers(2, 3))
    behaviour = tuple(draw(st.sampled_from((1, -1))) if i < 2 else draw(st.sampled_from((0, 1)))
                      for i in range(dim))
    obstructions = []
    for _ in range(draw(st.integers(0, 4))):
        lo = [float(draw(st.integers(0, 8))) for _ in range(dim)]
        hi = [a + float(draw(st.integers(1, 3))) for a in lo]
        obstructions.append((tuple(lo), tuple(hi)))
    g_lo = [float(draw(st.integers(0, 8))) for _ in range(dim)]
    goal = Box(tuple(g_lo), tuple(a + float(draw(st.integers(0, 2))) for a in g_lo))
    points = draw(st.lists(st.tuples(*[st.integers(-2, 24) for _ in range(dim)]), min_size=10,
                           max_size=20))
    return behaviour, obstructions, goal, [tuple(v / 2.0 for v in p) for p in points]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(diagonal_cases())
def test_swept_points_are_exactly_those_with_a_clear_way(case):
    """Every point of a swept OQB has a way meeting no obstruction (sound); every point of the
    extension outside the goal with such a way is in one (nothing lost; points a quarter off
    the integer grid of the boxes, since a shadow's face left as a line is not kept)."""
    behaviour, obstructions, goal, points = case
    action = [Region('a', k, Box(lo, hi), tuple(0 for _ in behaviour))
              for k, (lo, hi) in enumerate(obstructions)]
    model = {'a': action + [Region('a', 99, Box.everything(len(behaviour)), behaviour)]}
    swept = backproject_sweep(goal, model, 'a', behaviour)
    assert len(swept) < _MOST_DIAGONAL_PIECES
    for point in points + [tuple(v + 0.25 for v in p) for p in points]:
        in_swept = any(b.contains(point) for b in swept)
        extension = all((p <= gh if b > 0 else p >= gl if b < 0 else gl <= p <= gh)
                        for p, b, gl, gh in zip(point, behaviour, goal.lower, goal.upper))
        clear = not any(_way_meets(point, goal, behaviour, lo, hi) for lo, hi in obstructions)
        if in_swept:
            assert extension and clear, point
        elif point[0] % 0.5:
            assert not (extension and clear and not goal.contains(point)), point


def test_the_planner_says_which_search_it_runs_and_why():
    right = [Region('r', 0, Box.everything(2), (1, 0), change_mean=(0.2, 0.0))]
    up = [Region('u', 1, Box.everything(2), (0, 1), change_mean=(0.0, 0.2))]
    goal = Box((5.0, 5.0), (6.0, 6.0))
    p = plan({'r': right, 'u': up}, (0.0, 0.0), goal)
    if oqb_native._oqb_native is not None:
        assert p.search == 'compiled breadth-first (swept OQBs of two sensors)'
    six = {'r': [Region('r', 0, Box.everything(6), (1, 0, -1, 1, 0, 0))],
           'u': [Region('u', 1, Box.everything(6), (0, 1, 0, 0, -1, 1))]}
    p6 = plan(six, (0.0,) * 6, Box((5.0, 5.0, -INF, -INF, -INF, -INF),
                                   (6.0, 6.0, INF, INF, INF, INF)))
    assert p6.actions in (('r', 'u'), ('u', 'r'))
    assert p6.search.startswith('A* (6 sensors')
    assert plan({'r': right, 'u': up}, (0.0, 0.0), goal, cost='expected_steps').search == \
        "label-correcting (cost 'expected_steps' has no compiled twin)"


def test_six_sensor_moves_that_change_three_sensors_are_swept_around_a_wall():
    """The ranges world's kind of model: moving right raises x and range_west and lowers
    range_east; by an east wall (range_east < 0.5) it is blocked."""
    free = (1, 0, -1, 1, 0, 0)
    right = [Region('r', 0, Box((-INF,) * 6, (INF, INF, 0.5, INF, INF, INF)), (0,) * 6),
             Region('r', 1, Box((-INF, -INF, 0.5, -INF, -INF, -INF), (INF,) * 6), free)]
    goal = Box((5.0, -INF, -INF, -INF, -INF, -INF), (6.0, INF, INF, INF, INF, INF))
    swept = backproject_sweep(goal, {'r': right}, 'r', free)
    assert swept == [Box((-INF, -INF, 0.5, -INF, -INF, -INF), (6.0, INF, INF, INF, INF, INF))]
    start = np.array([1.0, 2.0, 8.0, 1.0, 7.0, 2.0])
    assert plan({'r': right}, start, goal).actions == ('r',)
