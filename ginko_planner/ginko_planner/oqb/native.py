"""The glue to the compiled OQB search (``ginko_planner._oqb_native``, ``src/oqb_native.c``).

For two sensors, swept OQBs and behaviours that each change one sensor (what /ginko/plan runs on
the default world) the breadth-first regression of
``ginko_planner.oqb.search`` has a compiled twin that builds the same subgoals in the same order
about 15x faster (bench/plan_latency.py), and a compiled ``first_below`` for the region lookup of
swept plan steps. It is built by ``ginko_planner/setup.py`` where a C compiler is; without it the
same search runs in Python. ``test/planner/test_native.py`` holds both to the same trees, and
fails if the fast path is silently missing. Everything that touches the extension is here:
setting ``_oqb_native`` to None (as the tests and benches do) runs the Python search everywhere.
Every other case (more sensors: the A* search; a behaviour changing several sensors; other
readings or costs) runs in Python, and ``search_used`` says which search and why: the plan
carries it (``Plan.search``), /ginko/plan's answer says it and the planner logs it.
"""
from __future__ import annotations

import operator

import numpy as np

from ginko_learner.box import Box
from ginko_planner.oqb import subgoals
from ginko_planner.oqb.subgoals import (
    _Found, _GoalTree, _keep_tree, _node_limit, _signed, _Subgoals)

try:  # the compiled regression (src/oqb_native.c), built by setup.py where a C compiler is
    from ginko_planner import _oqb_native  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - built without one: the same search in Python
    _oqb_native = None
COMPILED_SEARCH: bool = _oqb_native is not None
"""Whether the compiled twin of the breadth-first search is built (``_native_search``): plans
are the same either way, about 15 times faster with it (bench/plan_latency.py)."""

_NATIVE_STATUS = ('found', 'exhausted', 'depth limit', 'node limit')
_NATIVE_MOST = 2 ** 62  # limits beyond a C long mean "no limit" alike


def covers(mode: str, dim: int, diagonal: bool = False) -> bool:
    """Whether the compiled search builds this regression: swept OQBs of two sensors whose
    behaviours each change one sensor (``diagonal``: some change several), if it is built."""
    return _oqb_native is not None and mode == 'sweep' and dim == 2 and not diagonal


def search_used(mode: str, dim: int, diagonal: bool, cost: str) -> tuple[str, str]:
    """(the search ``plan`` runs, why): what the planner says in its answer and its log.

    The compiled twin covers what /ginko/plan asks most (swept OQBs of two sensors, one-sensor
    behaviours); for the rest the Python search runs, and this says which and why.
    """
    if cost != 'steps':
        return 'label-correcting', f'cost {cost!r} has no compiled twin'
    if dim > 2:
        return 'A*', (f'{dim} sensors: the A* order finds plans as short with fewer subgoals; '
                      'the compiled search is the breadth-first one of two sensors')
    if covers(mode, dim, diagonal):
        return 'compiled breadth-first', 'swept OQBs of two sensors'
    if mode != 'sweep':
        why = f'{mode!r} OQBs have no compiled twin'
    elif diagonal:
        why = ('a behaviour changes several sensors; the compiled search sweeps one-sensor '
               'behaviours only')
    elif _oqb_native is None:
        why = 'the compiled search is not built here'
    else:
        why = f'{dim} sensor(s): the compiled search is the one of two sensors'
    return 'breadth-first', why


def first_below(rows: np.ndarray, bound: list[float]) -> int:
    """Index of the first of ``rows`` lying wholly at or below ``bound``; -1 when none does."""
    if _oqb_native is not None:
        return _oqb_native.first_below(rows, np.array(bound))
    return next((i for i, row in enumerate(rows.tolist())
                 if all(map(operator.le, row, bound))), -1)


def _native_search(layout: tuple[np.ndarray, ...], clearance: float,
                   trees: dict[tuple[object, ...], _GoalTree], s: np.ndarray, goal: Box,
                   key: tuple[object, ...], max_depth: int, max_nodes: int
                   ) -> tuple[_Found | None, _Subgoals, int, bool]:
    """``_search_goal_tree`` by ``_oqb_native``: its result, and the tree kept for other starts.

    ``layout`` and ``clearance`` are the PlanningModel's (``PlanningModel.native_layout``), and
    ``trees`` its kept regressions. The compiled search builds, from scratch, the levels
    ``_search_goal_tree`` builds one at a time, node for node in the same order
    (``test/planner/test_native.py``), and stops where that search would: at the first level
    holding ``s``, at an empty level, after ``max_depth`` levels, or before a level that would
    pass ``max_nodes``. A kept tree's levels did not hold this start, so the fresh search gives
    the answer the kept tree would.
    """
    status, expanded, found, n, bounds, parent, ref = _oqb_native.search_goal_tree(
        _signed(goal), np.ascontiguousarray(s, dtype=np.float64), *layout,
        clearance, min(int(max_depth), _NATIVE_MOST), min(int(max_nodes), _NATIVE_MOST),
        subgoals._PAIRWISE_MOST)
    nodes = _Subgoals.of(np.frombuffer(bounds).reshape(n, 4),
                         np.frombuffer(parent, dtype=np.int64),
                         np.frombuffer(ref, dtype=np.int64), np.empty(0))  # costs: _levels
    outcome = _NATIVE_STATUS[status]
    tree = _GoalTree.__new__(_GoalTree)
    tree.nodes = nodes
    tree.levels = None  # made from the parents when the tree is reused (_levels)
    tree.exhausted = outcome == 'exhausted'
    _keep_tree(trees, key, tree)
    if outcome == 'node limit':
        raise _node_limit(max_nodes, expanded)
    if outcome != 'found':
        return None, nodes, expanded, outcome == 'depth limit'
    depth = 1
    node = int(nodes.parent[found])
    while node > 0:
        depth += 1
        node = int(nodes.parent[node])
    return ((float(depth), int(nodes.parent[found]), int(nodes.ref[found]), nodes.bounds[found]),
            nodes, expanded, False)


def _levels(tree: _GoalTree) -> None:
    """The levels, expansion counts and costs of a tree the compiled search built.

    A level's subgoals follow one another in their parents' order, so the parents are sorted
    and a level ends where they leave the level before it; building a level expanded every
    subgoal before it.
    """
    n = tree.nodes.n
    starts = [0, 1]
    while starts[-1] < n:
        starts.append(int(np.searchsorted(tree.nodes.parent, starts[-1], side='left')))
    tree.levels = [np.arange(a, b) for a, b in zip(starts[:-1], starts[1:])]
    tree.expanded_before = starts[:-1]
    nodes = tree.nodes
    nodes.cost = np.repeat(np.arange(len(tree.levels), dtype=float),
                           np.diff(starts))  # a subgoal's cost is its depth
    # the search's arrays are read-only views of its bytes: the Python search may grow them
    nodes.bounds, nodes.parent, nodes.ref = nodes.bounds.copy(), nodes.parent.copy(), \
        nodes.ref.copy()
    if tree.exhausted:
        tree.levels.append(np.arange(n, n))
        tree.expanded_before.append(n)
