"""The compiled OQB search (ginko_planner/src/oqb_native.c) against the Python search it mirrors.

``plan`` runs the compiled breadth-first regression for swept OQBs of two sensors where it is
built, and the Python one everywhere else; both must give the same plans, the same reasons and
the same counts, on any model, including the limits and the rare branches.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ginko_learner.box import Box
from ginko_learner.regions import CharacteristicRegion
from ginko_planner import oqb as core
from ginko_planner.errors import NoPlanError
from ginko_planner.oqb import PlanningModel, plan
from ginko_planner.oqb import native as oqb_native
from ginko_planner.oqb import search as oqb_search
from ginko_planner.oqb import subgoals as oqb_subgoals

INF = math.inf
NATIVE = oqb_native._oqb_native

needs_native = pytest.mark.skipif(NATIVE is None, reason='the compiled OQB search is not built')


def test_the_compiled_search_is_built_here():
    """Set-up builds it (scripts/ginko setup, colcon build): a silent fallback would hide a
    broken build behind a 10x slower planner."""
    assert core.COMPILED_SEARCH is True


BEHAVIOURS = st.sampled_from(['nominal', 'zero', 'across', 'against'])
"""One-sensor behaviours: what the compiled search covers. A model with a behaviour changing
both sensors runs the Python search (``test_models_with_diagonal_behaviours_say_they_run_the_
python_search``), so drawing them here would compare the Python search with itself."""


def _behaviour(kind: str, axis: int, sign: int, turn: int) -> tuple[int, int]:
    b = [0, 0]
    if kind in ('nominal', 'diagonal'):
        b[axis] = sign
    if kind in ('diagonal', 'across'):
        b[1 - axis] = turn
    if kind == 'against':
        b[axis] = -sign
    return b[0], b[1]


@st.composite
def models_2d(draw, diagonal=False):
    """Two-sensor models: per action a grid partition whose cells move along the action's axis,
    not at all, across or against it (with ``diagonal`` also diagonally), with mean steps from
    tiny to larger than a cell (so that too-narrow subgoals occur) or unknown."""
    kinds = st.sampled_from(['nominal', 'zero', 'diagonal', 'across', 'against']) if diagonal \
        else BEHAVIOURS
    cuts = [sorted(set(draw(st.lists(st.integers(1, 9), max_size=4)))) for _ in range(2)]
    edges = [[-INF] + [float(c) for c in cut] + [INF] for cut in cuts]
    model = {}
    for axis in range(2):
        for sign in (1, -1):
            name = f'a{axis}{"+" if sign > 0 else "-"}'
            regions = []
            for x0, x1 in zip(edges[0][:-1], edges[0][1:]):
                for y0, y1 in zip(edges[1][:-1], edges[1][1:]):
                    kind = draw(kinds)
                    behaviour = _behaviour(kind, axis, sign, draw(st.sampled_from((1, -1))))
                    scale = draw(st.sampled_from((0.05, 0.5, 3.0, None)))
                    mean = () if scale is None else tuple(scale * b for b in behaviour)
                    regions.append(CharacteristicRegion(
                        name, len(regions), Box((x0, y0), (x1, y1)), behaviour,
                        change_mean=mean, data_count=draw(st.integers(0, 5))))
            model[name] = regions
    start = (draw(st.floats(-1, 11)), draw(st.floats(-1, 11)))
    lo = [float(draw(st.integers(0, 9))) for _ in range(2)]
    size = [float(draw(st.sampled_from((0, 1, 3)))) for _ in range(2)]
    goal = Box(tuple(lo), tuple(a + b for a, b in zip(lo, size)))
    return model, start, goal


def _outcome(model, start, goal, **kwargs):
    try:
        return plan(PlanningModel(model), start, goal, **kwargs)
    except NoPlanError as err:
        return ('no plan', err.reason, err.nodes_expanded)


def _both(monkeypatch, model, start, goal, **kwargs):
    native = _outcome(model, start, goal, **kwargs)
    with monkeypatch.context() as m:
        m.setattr(oqb_native, '_oqb_native', None)
        python = _outcome(model, start, goal, **kwargs)
    return native, python


SEARCH_SETTINGS = settings(max_examples=300, deadline=None,
                           suppress_health_check=[HealthCheck.too_slow,
                                                  HealthCheck.function_scoped_fixture])


@needs_native
@SEARCH_SETTINGS
@given(models_2d(), st.sampled_from((0.0, 0.25, 1.0)), st.integers(1, 8),
       st.sampled_from((2, 40, 20_000)), st.booleans())
def test_compiled_and_python_searches_give_the_same_plan(monkeypatch, case, clearance, depth,
                                                         nodes, optimistic):
    model, start, goal = case
    native, python = _both(monkeypatch, model, start, goal, clearance=clearance,
                           max_depth=depth, max_nodes=nodes, optimistic=optimistic)
    assert native == python


@needs_native
@SEARCH_SETTINGS
@given(models_2d(), st.sampled_from((0.0, 0.5)))
def test_compiled_and_python_searches_build_the_same_tree(monkeypatch, case, clearance):
    """Not only the plan: every subgoal, its parent and its reference, in order."""
    model, start, goal = case
    s = np.asarray(start, dtype=float)

    def search():
        pm = PlanningModel(model, clearance=clearance)
        try:
            found, nodes, expanded, limited = oqb_search._search_goal_tree(pm, s, goal, 6, 20_000,
                                                                           'sweep')
        except NoPlanError as err:
            return 'node limit', err.nodes_expanded
        n = nodes.n
        found = None if found is None else (found[0], found[1], found[2], found[3].tolist())
        return (found, expanded, limited, nodes.bounds[:n].tolist(), nodes.parent[:n].tolist(),
                nodes.ref[:n].tolist())

    native = search()
    with monkeypatch.context() as m:
        m.setattr(oqb_native, '_oqb_native', None)
        python = search()
    assert native == python


@needs_native
@SEARCH_SETTINGS
@given(models_2d())
def test_the_rare_branch_for_many_survivors_gives_the_same_plan(monkeypatch, case):
    """Over ``_PAIRWISE_MOST`` new subgoals in one level only exact duplicates are dropped; a
    limit of 2 takes that branch on small models."""
    model, start, goal = case
    monkeypatch.setattr(oqb_subgoals, '_PAIRWISE_MOST', 2)
    native, python = _both(monkeypatch, model, start, goal, clearance=0.25, max_depth=6)
    assert native == python


@needs_native
@SEARCH_SETTINGS
@given(models_2d(diagonal=True))
def test_models_with_diagonal_behaviours_say_they_run_the_python_search(monkeypatch, case):
    """Swept OQBs of behaviours changing both sensors have no compiled twin: the plan says so
    (``Plan.search``), and it is the plan the Python search makes without the extension."""
    model, start, goal = case
    native, python = _both(monkeypatch, model, start, goal, max_depth=6)
    assert native == python
    diagonal = any(all(r.behaviour) for regions in model.values() for r in regions)
    if not isinstance(native, tuple) and native.steps:
        expected = ('breadth-first (a behaviour changes several sensors; the compiled search '
                    'sweeps one-sensor behaviours only)') if diagonal \
            else 'compiled breadth-first (swept OQBs of two sensors)'
        assert native.search == expected


@needs_native
def test_limits_beyond_a_c_long_mean_no_limit(monkeypatch):
    model = {'right': [CharacteristicRegion('right', 0, Box.everything(2), (1, 0),
                                            change_mean=(0.5, 0.0))]}
    goal = Box((8.0, 0.0), (9.0, 1.0))
    huge = 10 ** 30
    native, python = _both(monkeypatch, model, (1.0, 0.5), goal, max_depth=huge,
                           max_nodes=huge)
    assert native == python and native.actions == ('right',)


@needs_native
@pytest.mark.parametrize('args, message', [
    ((b'', b''), 'goal'),
    ((np.zeros(4), np.zeros(3)), 'start'),
    ((np.zeros(4), np.zeros(2), np.zeros(3)), 'diag_bounds'),
])
def test_bad_layouts_are_refused_with_a_clear_error(args, message):
    base = [np.zeros(4), np.zeros(2), np.zeros((0, 4)), np.zeros((0, 4)),
            np.zeros(0, dtype=np.int64), np.zeros((0, 5), dtype=np.int64), np.zeros((0, 4)),
            np.zeros((1, 2)), 0.0, 4, 100, 4096]
    base[:len(args)] = args
    with pytest.raises(ValueError, match=message):
        NATIVE.search_goal_tree(*base)


@needs_native
def test_bad_class_references_are_refused():
    meta = np.array([[0, 1, 5, 0, 0]], dtype=np.int64)  # reference 5 of 1
    with pytest.raises(ValueError, match='class_meta'):
        NATIVE.search_goal_tree(np.zeros(4), np.zeros(2), np.zeros((0, 4)), np.zeros((0, 4)),
                                np.zeros(0, dtype=np.int64), meta, np.zeros((0, 4)),
                                np.zeros((1, 2)), 0.0, 4, 100, 4096)
    with pytest.raises(TypeError):
        NATIVE.search_goal_tree('goal')


@needs_native
@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(*[st.sampled_from((-INF, -1.0, 0.0, 1.0, INF))] * 3), max_size=6),
       st.tuples(*[st.sampled_from((-INF, -1.0, 0.0, 1.0, INF))] * 3))
def test_first_below_is_the_first_row_wholly_below(rows, bound):
    arr = np.array(rows, dtype=float).reshape(-1, 3)
    expected = next((i for i, r in enumerate(rows) if all(a <= b for a, b in zip(r, bound))), -1)
    assert NATIVE.first_below(arr, np.array(bound)) == expected
    with pytest.raises(ValueError, match='whole rows'):
        NATIVE.first_below(np.zeros(5), np.array(bound))


@needs_native
@SEARCH_SETTINGS
@given(models_2d(), st.lists(st.tuples(st.floats(-1, 11), st.floats(-1, 11)), min_size=2,
                             max_size=5), st.lists(st.integers(1, 8), min_size=5, max_size=5),
       st.booleans())
def test_a_kept_tree_gives_every_start_what_a_fresh_search_gives(monkeypatch, case, starts,
                                                                 depths, switch):
    """Plans to one goal from several starts on one PlanningModel (the kept regression, built
    by the compiled search, then reused or grown) equal fresh Python searches; with ``switch``
    the Python search grows the trees the compiled one built."""
    model, _, goal = case
    pm = PlanningModel(model)
    for k, (start, depth) in enumerate(zip(starts, depths)):
        with monkeypatch.context() as m:
            if switch and k % 2:
                m.setattr(oqb_native, '_oqb_native', None)
            try:
                kept = plan(pm, start, goal, max_depth=depth)
            except NoPlanError as err:
                kept = ('no plan', err.reason, err.nodes_expanded)
        with monkeypatch.context() as m:
            m.setattr(oqb_native, '_oqb_native', None)
            fresh = _outcome(model, start, goal, max_depth=depth)
        assert kept == fresh
