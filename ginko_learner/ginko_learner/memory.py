"""GINKO's memory: each action's characteristic regions, their behaviours and their sensor data.

The paper (section 2) divides memory into the characteristic regions of every action with their
qualitative behaviours, and the sensor data collected in each region. A new datum is classified
by the region it falls into *before* it is learned from; if the region's behaviour differs from
the observed one, the datum is a misclassification and the region is marked incorrect
(section 2.3). Two parameters control repartitioning:

* ``repartitioning='complete'`` refits PLS over all of the action's data (all of its space);
  ``'incremental'`` refits only on the data inside each marked region, within its box, and
  splices the resulting subtree in, so its cost is proportional to that region's data;
* ``consistency='active'`` repartitions at once on a misclassification; ``'passive'`` defers
  it to every ``passive_interval`` experiences or an explicit :meth:`RegionMemory.repartition`.

A region whose repartition finds no significant split keeps the majority behaviour of its data
and is unmarked. Each region also carries the mean and (population) standard deviation of every
sensor's change per step over its data: the "quantitative information" the paper's closing
section asks for, and its ``data_box``, the bounding box of its data that show its behaviour
(where that behaviour was actually seen, for optimistic planning). They are computed from the
region's data (cached), so they do not depend on the order in which the data arrived, and a saved
memory reproduces them bit for bit.

Counters: ``experiences`` (steps observed), ``misclassifications``, ``repartitions`` (PLS refits
run: one per region for incremental, one per action for complete) and ``version``, which
increments whenever what a planner plans on changes: a region's box, behaviour or mark.

>>> from ginko_learner.initial_model import initial_model_from_dict
>>> model = initial_model_from_dict({'sensors': ['x'], 'actions': {'right': {'x': 1}}})
>>> memory = RegionMemory(('x',), model)
>>> memory.observe((0.0,), 'right', (0.2,)).misclassified
False
>>> memory.observe((9.8,), 'right', (9.8,)).misclassified
True
"""
from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple, Optional, Sequence, Union

import numpy as np

from ginko_learner.behaviour import DeadBand, check_dead_band
from ginko_learner.box import Box
from ginko_learner.errors import (DimensionMismatchError, GinkoError, InvalidBoxError,
                                  InvalidDataError, InvalidParameterError, ModelFileError,
                                  UnknownActionError)
from ginko_learner.initial_model import InitialModel
from ginko_learner.pls import (check_alpha, check_boundary, check_int, check_t_alpha, fit_pls,
                               PLSTree)
from ginko_learner.regions import Behaviour, CharacteristicRegion

REPARTITIONINGS = ('complete', 'incremental')
CONSISTENCIES = ('active', 'passive')
FORMAT = 'ginko_region_memory'
FORMAT_VERSION = 1
_MAX_JSON_BYTES = 1 << 30


class Observation(NamedTuple):
    """What one experience did: how it was classified and whether the model changed."""

    step: int
    """Index of the experience (0 for the first one the memory saw)."""
    action: str
    region_id: int
    """The region that classified the datum, before learning from it."""
    predicted: Behaviour
    observed: Behaviour
    misclassified: bool
    repartitioned: bool
    """Whether any region was repartitioned as a consequence of this step."""


class _Region:
    """Mutable state of one region: box, behaviour code, mark and the rows of its data."""

    __slots__ = ('id', 'box', 'code', 'marked', 'idx', 'n', 'counts', 'snapshot')

    def __init__(self, rid: int, box: Box, code: int, idx: Optional[np.ndarray] = None,
                 counts: Optional[dict[int, int]] = None) -> None:
        self.id = rid
        self.box = box
        self.code = code
        self.marked = False
        self.idx = idx if idx is not None else np.empty(8, dtype=np.int64)
        self.n = 0 if idx is None else int(idx.shape[0])
        self.counts: dict[int, int] = counts if counts is not None else {}
        self.snapshot: Optional[CharacteristicRegion] = None

    def append(self, row: int, code: int) -> None:
        if self.n == self.idx.shape[0]:
            grown = np.empty(max(8, 2 * self.n), dtype=np.int64)
            grown[:self.n] = self.idx[:self.n]
            self.idx = grown
        self.idx[self.n] = row
        self.n += 1
        self.counts[code] = self.counts.get(code, 0) + 1
        self.snapshot = None

    def extend(self, rows: np.ndarray, codes: np.ndarray) -> None:
        need = self.n + rows.shape[0]
        if need > self.idx.shape[0]:
            grown = np.empty(max(8, 2 * need), dtype=np.int64)
            grown[:self.n] = self.idx[:self.n]
            self.idx = grown
        self.idx[self.n:need] = rows
        self.n = need
        values, counts = np.unique(codes, return_counts=True)
        for v, c in zip(values.tolist(), counts.tolist()):
            self.counts[v] = self.counts.get(v, 0) + c
        self.snapshot = None

    def rows(self) -> np.ndarray:
        return self.idx[:self.n]


class _Action:
    """One action's data, behaviour codes, region tree and regions."""

    def __init__(self, name: str, nominal: Behaviour, dim: int) -> None:
        self.name = name
        self.dim = dim
        self.behaviours: list[Behaviour] = [nominal]  # code -> behaviour; code 0 is nominal
        self.code_of: dict[Behaviour, int] = {nominal: 0}
        self.configs = np.empty((64, dim))
        self.changes = np.empty((64, dim))
        self.labels = np.empty(64, dtype=np.int64)
        self.n = 0
        # The region tree, in scikit-learn's layout (feature -1 marks a leaf).
        self.feature: list[int] = []
        self.threshold: list[float] = []
        self.left: list[int] = []
        self.right: list[int] = []
        self.depth: list[int] = []
        self.region_of_node: list[int] = []
        self.regions: dict[int, _Region] = {}
        self.node_of_region: dict[int, int] = {}
        self._arrays: Optional[tuple[np.ndarray, ...]] = None
        self._order: Optional[list[int]] = None

    def code(self, behaviour: Behaviour) -> int:
        code = self.code_of.get(behaviour)
        if code is None:
            code = len(self.behaviours)
            self.behaviours.append(behaviour)
            self.code_of[behaviour] = code
        return code

    def reserve(self, extra: int) -> None:
        need = self.n + extra
        if need <= self.configs.shape[0]:
            return
        cap = max(need, 2 * self.configs.shape[0])
        for attr in ('configs', 'changes', 'labels'):
            old = getattr(self, attr)
            new = np.empty((cap,) + old.shape[1:], dtype=old.dtype)
            new[:self.n] = old[:self.n]
            setattr(self, attr, new)

    def structure_changed(self) -> None:
        self._arrays = None
        self._order = None

    def leaf_node(self, point: Sequence[float]) -> int:
        i = 0
        feature, threshold, left, right = self.feature, self.threshold, self.left, self.right
        while feature[i] >= 0:
            i = left[i] if point[feature[i]] <= threshold[i] else right[i]
        return i

    def region_for(self, point: Sequence[float]) -> _Region:
        return self.regions[self.region_of_node[self.leaf_node(point)]]

    def regions_for(self, points: np.ndarray) -> np.ndarray:
        """Region id of each row of ``points`` (vectorised traversal)."""
        if self._arrays is None:
            self._arrays = (np.asarray(self.feature, dtype=np.int64),
                            np.asarray(self.threshold, dtype=float),
                            np.asarray(self.left, dtype=np.int64),
                            np.asarray(self.right, dtype=np.int64),
                            np.asarray(self.region_of_node, dtype=np.int64))
        feature, threshold, left, right, region = self._arrays
        node = np.zeros(points.shape[0], dtype=np.int64)
        active = np.arange(points.shape[0])
        while active.size:
            nd = node[active]
            internal = feature[nd] >= 0
            active = active[internal]
            nd = nd[internal]
            if not active.size:
                break
            go_left = points[active, feature[nd]] <= threshold[nd]
            node[active] = np.where(go_left, left[nd], right[nd])
        return region[node]

    def ordered_regions(self) -> list[_Region]:
        """Regions in the tree's pre-order, left first (spatial order along each split)."""
        if self._order is None:
            order = []
            stack = [0]
            while stack:
                i = stack.pop()
                if self.feature[i] < 0:
                    order.append(self.region_of_node[i])
                else:
                    stack.append(self.right[i])
                    stack.append(self.left[i])
            self._order = order
        return [self.regions[r] for r in self._order]

    def new_node(self, depth: int) -> int:
        self.feature.append(-1)
        self.threshold.append(math.nan)
        self.left.append(-1)
        self.right.append(-1)
        self.depth.append(depth)
        self.region_of_node.append(-1)
        return len(self.feature) - 1


def _check_choice(value: Any, name: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise InvalidParameterError(f'{name} must be one of {choices}; got {value!r}')
    return value


class RegionMemory:
    """Characteristic regions of every action, learned from experience by GINKO's PLS.

    Args:
        sensor_names: one name per sensor, the dimensions of configuration space.
        initial_model: the deliberately inadequate initial model (an :class:`InitialModel`, or a
            mapping of action name to nominal behaviour): one all-space region per action.
        repartitioning: 'complete' or 'incremental'.
        consistency: 'active' or 'passive'.
        boundary: PLS boundary placement, 'conservative' or 'liberal'; "positive" is the
            action's nominal behaviour.
        passive_interval: experiences between deferred repartitions in passive mode.
        dead_band: per-sensor (or one) magnitude of change that still reads as constant.
        t_alpha: a fixed PLS confidence factor; None for the Bonferroni-corrected one.
        min_samples_leaf: fewest data on either side of a PLS split.
        max_depth: most splits on any path of an action's region tree.
        alpha: family-wise false split rate per node for the corrected ``t_alpha``.
    """

    def __init__(self, sensor_names: Sequence[str],
                 initial_model: Union[InitialModel, Mapping[str, Sequence[int]]], *,
                 repartitioning: str = 'incremental', consistency: str = 'active',
                 boundary: str = 'conservative', passive_interval: int = 100,
                 dead_band: DeadBand = 1e-6, t_alpha: Optional[float] = None,
                 min_samples_leaf: int = 1, max_depth: int = 32, alpha: float = 0.05) -> None:
        names = tuple(sensor_names) if not isinstance(sensor_names, str) else (sensor_names,)
        if not names or not all(isinstance(s, str) and s for s in names):
            raise InvalidParameterError(
                f'sensor_names must be a non-empty sequence of names; got {sensor_names!r}')
        if len(set(names)) != len(names):
            raise InvalidParameterError(f'sensor_names has duplicates: {list(names)}')
        self._sensor_names = names
        self._dim = len(names)
        self._repartitioning = _check_choice(repartitioning, 'repartitioning', REPARTITIONINGS)
        self._consistency = _check_choice(consistency, 'consistency', CONSISTENCIES)
        self._boundary = check_boundary(boundary)
        self._passive_interval = check_int(passive_interval, 'passive_interval', 1)
        self._dead_band = check_dead_band(dead_band, self._dim)
        self._t_alpha = check_t_alpha(t_alpha)
        self._min_samples_leaf = check_int(min_samples_leaf, 'min_samples_leaf', 1)
        self._max_depth = check_int(max_depth, 'max_depth', 0)
        self._alpha = check_alpha(alpha)
        nominal = self._nominal_behaviours(initial_model)
        self.experiences = 0
        self.misclassifications = 0
        self.repartitions = 0
        self.version = 0
        self._next_id = 0
        self._band = [float(v) for v in self._dead_band]
        self._lower = [math.inf] * self._dim
        self._upper = [-math.inf] * self._dim
        self._actions: dict[str, _Action] = {}
        for name, behaviour in nominal:
            state = _Action(name, behaviour, self._dim)
            node = state.new_node(0)
            region = _Region(self._new_id(), Box.everything(self._dim), 0)
            state.regions[region.id] = region
            state.region_of_node[node] = region.id
            state.node_of_region[region.id] = node
            self._actions[name] = state

    # ----------------------------------------------------------------- configuration
    def _nominal_behaviours(self, initial_model: Any) -> list[tuple[str, Behaviour]]:
        if isinstance(initial_model, InitialModel):
            if len(initial_model.sensors) != self._dim:
                raise DimensionMismatchError(
                    f'initial model has {len(initial_model.sensors)} sensors '
                    f'{list(initial_model.sensors)} but sensor_names has {self._dim}')
            if initial_model.sensors != self._sensor_names:
                raise InvalidParameterError(
                    f'initial model sensors {list(initial_model.sensors)} differ from '
                    f'sensor_names {list(self._sensor_names)}')
            return list(zip(initial_model.actions, initial_model.behaviours))
        if not isinstance(initial_model, Mapping) or not initial_model:
            raise InvalidParameterError(
                'initial_model must be an InitialModel or a non-empty mapping of action name '
                f'to nominal behaviour; got {initial_model!r}')
        out = []
        for name, behaviour in initial_model.items():
            if not isinstance(name, str) or not name:
                raise InvalidParameterError(f'action names must be non-empty strings: {name!r}')
            b = tuple(behaviour)
            if len(b) != self._dim:
                raise DimensionMismatchError(
                    f'nominal behaviour of {name!r} has {len(b)} entries for {self._dim} sensors')
            if any(isinstance(v, bool) or v not in (-1, 0, 1) for v in b):
                raise InvalidParameterError(
                    f'nominal behaviour of {name!r} must hold -1, 0 or 1; got {b}')
            out.append((name, tuple(int(v) for v in b)))
        return out

    def configure(self, *, repartitioning: Optional[str] = None,
                  consistency: Optional[str] = None, boundary: Optional[str] = None,
                  passive_interval: Optional[int] = None) -> None:
        """Change strategies from now on (the learned state is kept as it is)."""
        if repartitioning is not None:
            _check_choice(repartitioning, 'repartitioning', REPARTITIONINGS)
        if consistency is not None:
            _check_choice(consistency, 'consistency', CONSISTENCIES)
        if boundary is not None:
            check_boundary(boundary)
        if passive_interval is not None:
            check_int(passive_interval, 'passive_interval', 1)
        self._repartitioning = repartitioning or self._repartitioning
        self._consistency = consistency or self._consistency
        self._boundary = boundary or self._boundary
        if passive_interval is not None:
            self._passive_interval = int(passive_interval)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """The sensors, one per dimension of configuration space."""
        return self._sensor_names

    @property
    def actions(self) -> tuple[str, ...]:
        """The actions, in the initial model's order."""
        return tuple(self._actions)

    @property
    def repartitioning(self) -> str:
        """'complete' or 'incremental'."""
        return self._repartitioning

    @property
    def consistency(self) -> str:
        """'active' or 'passive'."""
        return self._consistency

    @property
    def boundary(self) -> str:
        """'conservative' or 'liberal'."""
        return self._boundary

    @property
    def passive_interval(self) -> int:
        """Experiences between deferred repartitions in passive mode."""
        return self._passive_interval

    @property
    def dead_band(self) -> tuple[float, ...]:
        """Per-sensor dead band of the behaviour extraction."""
        return tuple(float(v) for v in self._dead_band)

    @property
    def known_lower(self) -> Optional[tuple[float, ...]]:
        """Smallest value of each sensor seen so far (None before any experience)."""
        if not self.experiences:
            return None
        return tuple(self._lower)

    @property
    def known_upper(self) -> Optional[tuple[float, ...]]:
        """Largest value of each sensor seen so far (None before any experience)."""
        if not self.experiences:
            return None
        return tuple(self._upper)

    def known_box(self) -> Optional[Box]:
        """The sensor extremes as a box: the paper's outer rectangle (None before data)."""
        if not self.experiences:
            return None
        return Box(self.known_lower, self.known_upper)

    def nominal(self, action: str) -> Behaviour:
        """The action's nominal behaviour from the initial model."""
        return self._action(action).behaviours[0]

    # ----------------------------------------------------------------- queries
    def _action(self, action: str) -> _Action:
        state = self._actions.get(action) if isinstance(action, str) else None
        if state is None:
            raise UnknownActionError(
                f'unknown action {action!r}; the memory knows {list(self._actions)}')
        return state

    def _snapshot(self, state: _Action, region: _Region) -> CharacteristicRegion:
        if region.snapshot is None:
            # Cached with the snapshot, which every change of the region's data or behaviour
            # drops: one pass over the region's rows per model change, as for the means.
            mean: tuple[float, ...] = ()
            std: tuple[float, ...] = ()
            data_box: Optional[Box] = None
            if region.n:
                rows = region.rows()
                changes = state.changes[rows]
                mean = tuple(float(v) for v in changes.mean(axis=0))
                std = tuple(float(v) for v in changes.std(axis=0))
                seen = state.configs[rows[state.labels[rows] == region.code]]
                if seen.shape[0]:
                    data_box = Box(tuple(seen.min(axis=0).tolist()),
                                   tuple(seen.max(axis=0).tolist()))
            region.snapshot = CharacteristicRegion(
                action=state.name, id=region.id, box=region.box,
                behaviour=state.behaviours[region.code], data_count=region.n,
                support=region.counts.get(region.code, 0), marked_incorrect=region.marked,
                change_mean=mean, change_std=std, data_box=data_box)
        return region.snapshot

    def classify(self, action: str, configuration: Sequence[float]) -> CharacteristicRegion:
        """The characteristic region of ``action`` that contains ``configuration``."""
        state = self._action(action)
        point = self._fast_point(configuration, 'configuration')
        return self._snapshot(state, state.region_for(point))

    def predict(self, action: str, configuration: Sequence[float]) -> Behaviour:
        """The behaviour the model expects of ``action`` at ``configuration``."""
        return self.classify(action, configuration).behaviour

    def regions(self, action: Optional[str] = None) -> list[CharacteristicRegion]:
        """The regions of one action (or of all, in action order), in tree order."""
        names = self.actions if action is None else (self._action(action).name,)
        out = []
        for name in names:
            state = self._actions[name]
            out.extend(self._snapshot(state, r) for r in state.ordered_regions())
        return out

    def region(self, region_id: int) -> CharacteristicRegion:
        """The region with id ``region_id`` (ids are unique over all actions)."""
        for state in self._actions.values():
            region = state.regions.get(region_id)
            if region is not None:
                return self._snapshot(state, region)
        raise InvalidParameterError(f'no region has id {region_id!r}')

    def model(self) -> dict[str, list[CharacteristicRegion]]:
        """What the planner plans on: each action's characteristic regions."""
        return {name: self.regions(name) for name in self._actions}

    def n_regions(self, action: Optional[str] = None) -> int:
        """Number of regions of one action, or of all actions."""
        if action is not None:
            return len(self._action(action).regions)
        return sum(len(s.regions) for s in self._actions.values())

    def data(self, action: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of an action's data: configurations (N, D), changes (N, D), behaviours (N, D)."""
        state = self._action(action)
        codes = np.asarray(state.behaviours, dtype=np.int8).reshape(-1, self._dim)
        return (state.configs[:state.n].copy(), state.changes[:state.n].copy(),
                codes[state.labels[:state.n]])

    # ----------------------------------------------------------------- learning
    def _new_id(self) -> int:
        rid = self._next_id
        self._next_id += 1
        return rid

    def _fast_point(self, values: Any, what: str) -> list[float]:
        """A configuration as a list of floats (pure Python: the per-step path is hot)."""
        if isinstance(values, np.ndarray):
            if values.ndim != 1:
                raise DimensionMismatchError(
                    f'{what} must have {self._dim} values {list(self._sensor_names)}; '
                    f'got an array of shape {values.shape}')
            items: Sequence[Any] = values.tolist()
        elif isinstance(values, (list, tuple)):
            items = values
        elif isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
            raise InvalidDataError(f'{what} must be {self._dim} numbers; got {values!r}')
        else:
            items = list(values)
        if len(items) != self._dim:
            raise DimensionMismatchError(
                f'{what} must have {self._dim} values {list(self._sensor_names)}; '
                f'got {len(items)}')
        try:
            if any(isinstance(v, (str, bytes)) for v in items):
                raise TypeError('strings are not sensor readings')
            point = [float(v) for v in items]
        except (TypeError, ValueError) as err:
            raise InvalidDataError(f'{what} must be {self._dim} numbers; got {values!r}') from err
        if not all(map(math.isfinite, point)):
            raise InvalidDataError(f'{what} contains NaN or infinite values: {point}')
        return point

    def observe(self, before: Sequence[float], action: str,
                after: Sequence[float]) -> Observation:
        """Classify one experience by its region, then learn from it.

        Raises:
            UnknownActionError: the action is not in the model.
            DimensionMismatchError: a configuration has the wrong number of sensors.
            InvalidDataError: NaN or infinite sensor values.
        """
        state = self._action(action)
        b = self._fast_point(before, 'before')
        a = self._fast_point(after, 'after')
        change = [y - x for x, y in zip(b, a)]
        observed = tuple(0 if abs(c) <= band else (1 if c > 0 else -1)
                         for c, band in zip(change, self._band))
        code = state.code(observed)
        region = state.region_for(b)
        predicted = state.behaviours[region.code]
        misclassified = code != region.code
        step = self.experiences
        state.reserve(1)
        row = state.n
        state.configs[row] = b
        state.changes[row] = change
        state.labels[row] = code
        state.n += 1
        region.append(row, code)
        lower, upper = self._lower, self._upper
        for i in range(self._dim):
            lo, hi = (b[i], a[i]) if b[i] <= a[i] else (a[i], b[i])
            if lo < lower[i]:
                lower[i] = lo
            if hi > upper[i]:
                upper[i] = hi
        self.experiences += 1
        if misclassified:
            self.misclassifications += 1
            if not region.marked:
                region.marked = True
                self.version += 1
        repartitioned = False
        if self._consistency == 'active':
            if misclassified:
                repartitioned = self._repartition_action(state, self._repartitioning,
                                                         self._boundary, False) > 0
        elif self.experiences % self._passive_interval == 0:
            repartitioned = self._repartition_all(self._repartitioning, self._boundary) > 0
        return Observation(step, state.name, region.id, predicted, observed, misclassified,
                           repartitioned)

    def observe_many(self, before: np.ndarray, actions: Union[str, Sequence[str]],
                     after: np.ndarray) -> list[Observation]:
        """Learn from a batch of experiences; the same result as :meth:`observe` in a loop.

        Runs of correctly classified experiences are classified and stored vectorised; the
        model changes only at misclassifications (active) or interval ends (passive), where the
        batch is cut. The whole batch is validated before anything is learned.

        Args:
            before: (N, D) configurations before each step.
            actions: the action of each step (or one name for all).
            after: (N, D) configurations after each step.
        """
        b = self._points(before, 'before')
        a = self._points(after, 'after')
        if b.shape != a.shape:
            raise DimensionMismatchError(f'before has shape {b.shape} but after {a.shape}')
        n = b.shape[0]
        if isinstance(actions, str):
            names = [actions] * n
        else:
            names = list(actions)
            if len(names) != n:
                raise DimensionMismatchError(f'{n} configurations but {len(names)} actions')
        order = list(self._actions)
        lookup = {name: i for i, name in enumerate(order)}
        try:
            act = np.fromiter((lookup[x] for x in names), dtype=np.int64, count=n)
        except (KeyError, TypeError):
            bad = next(x for x in names if not isinstance(x, str) or x not in lookup)
            raise UnknownActionError(
                f'unknown action {bad!r}; the memory knows {order}') from None
        if n == 0:
            return []
        change = a - b
        signs = np.sign(change).astype(np.int64)
        signs[np.abs(change) <= self._dead_band] = 0
        # Behaviour codes in order of first appearance per action, as observe() assigns them.
        codes = np.empty(n, dtype=np.int64)
        weights = 3 ** np.arange(self._dim, dtype=np.int64)
        keys = (signs + 1) @ weights
        for ai, name in enumerate(order):
            rows = np.flatnonzero(act == ai)
            if not rows.size:
                continue
            state = self._actions[name]
            uniq, first, inverse = np.unique(keys[rows], return_index=True, return_inverse=True)
            mapped = np.empty(uniq.shape[0], dtype=np.int64)
            for u in np.argsort(first, kind='stable'):
                mapped[u] = state.code(tuple(int(s) for s in signs[rows[first[u]]]))
            codes[rows] = mapped[inverse.reshape(-1)]
        out: list[Observation] = []
        start = 0
        chunk = 64
        while start < n:
            stop = min(n, start + chunk)
            if self._consistency == 'passive':
                stop = min(stop, start + self._passive_interval
                           - self.experiences % self._passive_interval)
            rid = np.empty(stop - start, dtype=np.int64)
            pred = np.empty(stop - start, dtype=np.int64)
            seg_act = act[start:stop]
            for ai in np.unique(seg_act).tolist():
                state = self._actions[order[ai]]
                sel = np.flatnonzero(seg_act == ai)
                rid[sel] = state.regions_for(b[start + sel])
                pred[sel] = [state.regions[r].code for r in rid[sel].tolist()]
            mis = pred != codes[start:stop]
            if self._consistency == 'active' and mis.any():
                first_mis = int(np.argmax(mis))
                if first_mis:
                    self._bulk(out, start, start + first_mis, b, a, change, act, codes, rid, pred,
                               signs, order)
                out.append(self.observe(b[start + first_mis], order[act[start + first_mis]],
                                        a[start + first_mis]))
                start += first_mis + 1
                chunk = 64
                continue
            self._bulk(out, start, stop, b, a, change, act, codes, rid, pred, signs, order)
            start = stop
            chunk = min(2 * chunk, 8192)
        return out

    def _points(self, values: Any, what: str) -> np.ndarray:
        try:
            p = np.asarray(values, dtype=float)
        except (TypeError, ValueError) as err:
            raise InvalidDataError(f'{what} must be a numeric (N, D) array') from err
        if p.ndim != 2 or p.shape[1] != self._dim:
            raise DimensionMismatchError(
                f'{what} must have shape (N, {self._dim}); got {p.shape}')
        if not np.isfinite(p).all():
            row = int(np.argwhere(~np.isfinite(p))[0][0])
            raise InvalidDataError(f'{what} contains NaN or infinite values (row {row})')
        return p

    def _bulk(self, out: list[Observation], start: int, stop: int, b: np.ndarray, a: np.ndarray,
              change: np.ndarray, act: np.ndarray, codes: np.ndarray, rid: np.ndarray,
              pred: np.ndarray, signs: np.ndarray, order: list[str]) -> None:
        """Store steps start..stop-1, already classified (rid, pred relative to ``start``)."""
        count = stop - start
        seg_act = act[start:stop]
        seg_codes = codes[start:stop]
        seg_rid = rid[:count]
        mis = pred[:count] != seg_codes
        for ai in np.unique(seg_act).tolist():
            state = self._actions[order[ai]]
            sel = np.flatnonzero(seg_act == ai)
            state.reserve(sel.shape[0])
            rows = np.arange(state.n, state.n + sel.shape[0])
            state.configs[rows] = b[start + sel]
            state.changes[rows] = change[start + sel]
            state.labels[rows] = seg_codes[sel]
            state.n += sel.shape[0]
            rids = seg_rid[sel]
            by_region = np.argsort(rids, kind='stable')
            uniq, first = np.unique(rids[by_region], return_index=True)
            bounds = np.append(first, by_region.shape[0])
            for k, r in enumerate(uniq.tolist()):
                part = by_region[bounds[k]:bounds[k + 1]]
                state.regions[r].extend(rows[part], seg_codes[sel[part]])
            for r in np.unique(rids[mis[sel]]).tolist():
                region = state.regions[r]
                if not region.marked:
                    region.marked = True
                    self.version += 1
        seg_b = b[start:stop]
        seg_a = a[start:stop]
        lows = np.minimum(seg_b.min(axis=0), seg_a.min(axis=0)).tolist()
        highs = np.maximum(seg_b.max(axis=0), seg_a.max(axis=0)).tolist()
        self._lower = [min(x, y) for x, y in zip(self._lower, lows)]
        self._upper = [max(x, y) for x, y in zip(self._upper, highs)]
        first_step = self.experiences
        self.experiences += count
        self.misclassifications += int(mis.sum())
        repartitioned_last = False
        if self._consistency == 'passive' and self.experiences % self._passive_interval == 0:
            repartitioned_last = self._repartition_all(self._repartitioning, self._boundary) > 0
        names = [order[i] for i in seg_act.tolist()]
        tables = [self._actions[name].behaviours for name in order]
        preds = [tables[i][c] for i, c in zip(seg_act.tolist(), pred[:count].tolist())]
        seen = [tables[i][c] for i, c in zip(seg_act.tolist(), seg_codes.tolist())]
        flags = [False] * count
        if repartitioned_last:
            flags[-1] = True
        out.extend(map(Observation, range(first_step, first_step + count), names,
                       seg_rid.tolist(), preds, seen, mis.tolist(), flags))

    def repartition(self, action: Optional[str] = None, *, repartitioning: Optional[str] = None,
                    boundary: Optional[str] = None, all_regions: bool = False) -> int:
        """Repartition now ("relearn"): the marked regions, or every region if ``all_regions``.

        Args:
            action: one action, or None for all.
            repartitioning: 'complete' or 'incremental' for this call (default: the memory's).
            boundary: 'conservative' or 'liberal' for this call (default: the memory's).
            all_regions: also refit regions that are not marked incorrect. Incremental
                repartitioning refits each region within its own box, so the boundaries between
                regions stay where they are; to relearn those (e.g. with another boundary
                placement) use ``repartitioning='complete'``.

        Returns:
            The number of regions repartitioned.
        """
        strategy = _check_choice(repartitioning or self._repartitioning, 'repartitioning',
                                 REPARTITIONINGS)
        placement = check_boundary(boundary or self._boundary)
        if action is not None:
            return self._repartition_action(self._action(action), strategy, placement,
                                            bool(all_regions))
        return self._repartition_all(strategy, placement, bool(all_regions))

    def _repartition_all(self, strategy: str, placement: str, all_regions: bool = False) -> int:
        return sum(self._repartition_action(state, strategy, placement, all_regions)
                   for state in self._actions.values())

    def _fit(self, state: _Action, rows: np.ndarray, box: Box, placement: str,
             depth: int) -> PLSTree:
        return fit_pls(state.configs[rows], state.labels[rows], positive_label=0,
                       boundary=placement, alpha=self._alpha, t_alpha=self._t_alpha,
                       min_samples_leaf=self._min_samples_leaf,
                       max_depth=max(self._max_depth - depth, 0), box=box)

    def _repartition_action(self, state: _Action, strategy: str, placement: str,
                            all_regions: bool) -> int:
        targets = [r for r in state.ordered_regions() if all_regions or r.marked]
        if not targets:
            return 0
        if strategy == 'complete':
            replaced = len(state.regions)
            if state.n:
                self._refit_complete(state, placement)
            else:
                for region in targets:
                    region.marked = False
                    region.snapshot = None
                self.version += 1
            self.repartitions += 1
            return replaced
        for region in targets:
            self._refit_region(state, region, placement)
            self.repartitions += 1
        return len(targets)

    def _refit_complete(self, state: _Action, placement: str) -> None:
        rows = np.arange(state.n)
        tree = self._fit(state, rows, Box.everything(self._dim), placement, 0)
        for attr in ('feature', 'threshold', 'left', 'right', 'depth', 'region_of_node'):
            setattr(state, attr, [])
        state.regions = {}
        state.node_of_region = {}
        root = state.new_node(0)
        self._splice(state, root, tree, rows)
        state.structure_changed()
        self.version += 1

    def _refit_region(self, state: _Action, region: _Region, placement: str) -> None:
        rows = region.rows().copy()
        node = state.node_of_region[region.id]
        if rows.shape[0] == 0:  # nothing to learn from: keep the behaviour, drop the mark
            region.marked = False
            region.snapshot = None
            self.version += 1
            return
        tree = self._fit(state, rows, region.box, placement, state.depth[node])
        if tree.n_leaves == 1:
            leaf = tree.leaves[0]
            region.code = int(leaf.label)
            region.marked = False
            region.snapshot = None
            self.version += 1
            return
        del state.regions[region.id]
        del state.node_of_region[region.id]
        self._splice(state, node, tree, rows)
        state.structure_changed()
        self.version += 1

    def _splice(self, state: _Action, node: int, tree: PLSTree, rows: np.ndarray) -> None:
        """Put ``tree`` (fitted on ``rows`` of the action's data) in place of leaf ``node``."""
        base_depth = state.depth[node]
        mapping = [node] + [-1] * (tree.n_nodes - 1)
        for s in range(1, tree.n_nodes):
            mapping[s] = state.new_node(0)
        for s in range(tree.n_nodes):
            t = mapping[s]
            if tree.feature[s] >= 0:
                state.feature[t] = int(tree.feature[s])
                state.threshold[t] = float(tree.threshold[s])
                state.left[t] = mapping[int(tree.left[s])]
                state.right[t] = mapping[int(tree.right[s])]
                state.region_of_node[t] = -1
                state.depth[mapping[int(tree.left[s])]] = state.depth[t] + 1
                state.depth[mapping[int(tree.right[s])]] = state.depth[t] + 1
            else:
                leaf = tree.leaves[int(tree.leaf_index[s])]
                leaf_rows = rows[leaf.indices]
                counts = {int(tree.classes[c]): int(k) for c, k in enumerate(leaf.counts) if k}
                region = _Region(self._new_id(), leaf.box, int(leaf.label), leaf_rows, counts)
                state.feature[t] = -1
                state.threshold[t] = math.nan
                state.left[t] = state.right[t] = -1
                state.regions[region.id] = region
                state.region_of_node[t] = region.id
                state.node_of_region[region.id] = t
        state.depth[node] = base_depth

    # ----------------------------------------------------------------- persistence
    def _parameters(self) -> dict[str, Any]:
        band = [float(v) for v in self._dead_band]
        return {'repartitioning': self._repartitioning, 'consistency': self._consistency,
                'boundary': self._boundary, 'passive_interval': self._passive_interval,
                'dead_band': band, 't_alpha': self._t_alpha,
                'min_samples_leaf': self._min_samples_leaf, 'max_depth': self._max_depth,
                'alpha': self._alpha}

    def _meta(self) -> dict[str, Any]:
        actions = []
        for state in self._actions.values():
            regions = {r.id: r for r in state.regions.values()}
            actions.append({
                'name': state.name,
                'behaviours': [list(b) for b in state.behaviours],
                'tree': {'feature': list(state.feature),
                         'threshold': [None if f < 0 else float(t)
                                       for f, t in zip(state.feature, state.threshold)],
                         'left': list(state.left), 'right': list(state.right),
                         'region': list(state.region_of_node)},
                'regions': [{'id': rid, 'behaviour': regions[rid].code,
                             'marked': regions[rid].marked}
                            for rid in sorted(regions)],
                'n': state.n,
            })
        return {'format': FORMAT, 'format_version': FORMAT_VERSION,
                'sensor_names': list(self._sensor_names), 'parameters': self._parameters(),
                'counters': {'experiences': self.experiences,
                             'misclassifications': self.misclassifications,
                             'repartitions': self.repartitions, 'version': self.version,
                             'next_region_id': self._next_id},
                'known_lower': list(self._lower) if self.experiences else None,
                'known_upper': list(self._upper) if self.experiences else None,
                'actions': actions}

    def to_dict(self) -> dict[str, Any]:
        """The whole memory as plain JSON-able data (lists, numbers, strings, None)."""
        meta = self._meta()
        for entry, state in zip(meta['actions'], self._actions.values()):
            entry['configs'] = state.configs[:state.n].tolist()
            entry['changes'] = state.changes[:state.n].tolist()
            entry['labels'] = state.labels[:state.n].tolist()
        return meta

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RegionMemory:
        """Rebuild a memory from :meth:`to_dict` output; ModelFileError if malformed."""
        try:
            if not isinstance(d, Mapping) or not isinstance(d.get('actions'), list):
                raise ModelFileError('not a GINKO region memory: expected a mapping with actions')
            arrays = {}
            for i, entry in enumerate(d['actions']):
                if not isinstance(entry, Mapping):
                    raise ModelFileError(f'actions[{i}] must be a mapping')
                arrays[i] = (_array(entry.get('configs'), float, f'actions[{i}].configs'),
                             _array(entry.get('changes'), float, f'actions[{i}].changes'),
                             _array(entry.get('labels'), np.int64, f'actions[{i}].labels'))
            return cls._restore(d, arrays)
        except ModelFileError:
            raise
        except (GinkoError, KeyError, TypeError, ValueError, IndexError, AttributeError,
                OverflowError) as err:
            raise ModelFileError(f'malformed region memory: {err}') from err

    @classmethod
    def _restore(cls, d: Mapping[str, Any],
                 arrays: Mapping[int, tuple[np.ndarray, np.ndarray, np.ndarray]]) -> RegionMemory:
        if d.get('format') != FORMAT or d.get('format_version') != FORMAT_VERSION:
            raise ModelFileError(
                f'not a {FORMAT} file of version {FORMAT_VERSION}: '
                f'format={d.get("format")!r}, version={d.get("format_version")!r}')
        names = d['sensor_names']
        p = d['parameters']
        if not isinstance(names, list) or not isinstance(p, Mapping):
            raise ModelFileError('sensor_names must be a list and parameters a mapping')
        entries = d['actions']
        nominal = {}
        for i, entry in enumerate(entries):
            behaviours = entry['behaviours']
            if not isinstance(behaviours, list) or not behaviours:
                raise ModelFileError(f'actions[{i}].behaviours must be a non-empty list')
            nominal[entry['name']] = behaviours[0]
        if len(nominal) != len(entries):
            raise ModelFileError('action names must be unique')
        memory = cls(names, nominal, repartitioning=p['repartitioning'],
                     consistency=p['consistency'], boundary=p['boundary'],
                     passive_interval=p['passive_interval'], dead_band=p['dead_band'],
                     t_alpha=p['t_alpha'], min_samples_leaf=p['min_samples_leaf'],
                     max_depth=p['max_depth'], alpha=p['alpha'])
        dim = memory._dim
        counters = d['counters']
        for key in ('experiences', 'misclassifications', 'repartitions', 'version',
                    'next_region_id'):
            check_int(counters[key], f'counters.{key}', 0)
        memory.experiences = int(counters['experiences'])
        memory.misclassifications = int(counters['misclassifications'])
        memory.repartitions = int(counters['repartitions'])
        memory.version = int(counters['version'])
        memory._next_id = int(counters['next_region_id'])
        if memory.experiences:
            for key in ('known_lower', 'known_upper'):
                arr = _array(d[key], float, key)
                if arr.shape != (dim,) or not np.isfinite(arr).all():
                    raise ModelFileError(f'{key} must be {dim} finite numbers')
                setattr(memory, '_lower' if key == 'known_lower' else '_upper', arr.tolist())
        seen_ids: set[int] = set()
        total = 0
        for i, entry in enumerate(entries):
            state = memory._actions[entry['name']]
            _restore_action(state, entry, arrays[i], dim, f'actions[{i}]', seen_ids,
                            memory._next_id)
            total += state.n
        if total > memory.experiences:
            raise ModelFileError(
                f'{total} data points stored but only {memory.experiences} experiences counted')
        return memory

    def save(self, path: Union[str, Path]) -> None:
        """Write the memory to ``path``: ``.npz`` (compact, no pickle) or JSON otherwise."""
        p = Path(path)
        tmp = p.with_name(p.name + '.tmp')
        if p.suffix == '.npz':
            meta = self._meta()
            payload = {'meta': np.frombuffer(json.dumps(meta, allow_nan=False).encode(),
                                             dtype=np.uint8)}
            for i, state in enumerate(self._actions.values()):
                payload[f'configs_{i}'] = state.configs[:state.n]
                payload[f'changes_{i}'] = state.changes[:state.n]
                payload[f'labels_{i}'] = state.labels[:state.n]
            with open(tmp, 'wb') as f:
                np.savez_compressed(f, **payload)
        else:
            with open(tmp, 'w', encoding='utf-8') as f:
                json.dump(self.to_dict(), f, allow_nan=False)
        tmp.replace(p)

    @classmethod
    def load(cls, path: Union[str, Path]) -> RegionMemory:
        """Read a memory written by :meth:`save` (never executes code from the file).

        Raises:
            ModelFileError: the file is missing, malformed or not a region memory.
        """
        p = Path(path)
        try:
            with open(p, 'rb') as f:
                head = f.read(4)
        except OSError as err:
            raise ModelFileError(f'{p}: cannot read region memory: {err}') from err
        if head.startswith(b'PK'):
            return cls._load_npz(p)
        try:
            if p.stat().st_size > _MAX_JSON_BYTES:
                raise ModelFileError(f'{p}: larger than {_MAX_JSON_BYTES} bytes')
            with open(p, encoding='utf-8') as f:
                data = json.load(f, parse_constant=_reject_constant)
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
            raise ModelFileError(f'{p}: not a JSON region memory: {err}') from err
        try:
            return cls.from_dict(data)
        except ModelFileError as err:
            raise ModelFileError(f'{p}: {err}') from err

    @classmethod
    def _load_npz(cls, p: Path) -> RegionMemory:
        try:
            with np.load(p, allow_pickle=False) as npz:
                if 'meta' not in npz.files:
                    raise ModelFileError('no meta entry')
                raw = npz['meta']
                if raw.dtype != np.uint8 or raw.ndim != 1:
                    raise ModelFileError('meta entry must be UTF-8 bytes')
                meta = json.loads(raw.tobytes().decode('utf-8'), parse_constant=_reject_constant)
                if not isinstance(meta, Mapping) or not isinstance(meta.get('actions'), list):
                    raise ModelFileError('meta must describe actions')
                arrays = {}
                for i in range(len(meta['actions'])):
                    arrays[i] = tuple(
                        _array(npz[f'{key}_{i}'], dtype, f'{key}_{i}')
                        for key, dtype in (('configs', float), ('changes', float),
                                           ('labels', np.int64)))
            return cls._restore(meta, arrays)
        except ModelFileError as err:
            raise ModelFileError(f'{p}: {err}') from err
        except (GinkoError, KeyError, TypeError, ValueError, IndexError, AttributeError,
                OverflowError, OSError, EOFError, zipfile.BadZipFile, UnicodeDecodeError,
                RecursionError) as err:
            raise ModelFileError(f'{p}: malformed region memory: {err}') from err


def _reject_constant(name: str) -> None:
    raise ModelFileError(f'non-finite number {name} in region memory')


def _array(values: Any, dtype: Any, what: str) -> np.ndarray:
    if values is None:
        raise ModelFileError(f'{what} is missing')
    if isinstance(values, np.ndarray):
        if values.dtype == object or values.dtype.kind not in 'iuf':
            raise ModelFileError(f'{what} must be numeric; got dtype {values.dtype}')
        if np.dtype(dtype).kind == 'i' and values.dtype.kind == 'f':
            raise ModelFileError(f'{what} must hold integers')
        return np.array(values, dtype=dtype)
    if not isinstance(values, list):
        raise ModelFileError(f'{what} must be a list')
    flat = values
    while flat and isinstance(flat[0], list):
        flat = flat[0]
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in flat):
        raise ModelFileError(f'{what} must hold numbers')
    if np.dtype(dtype).kind == 'i' and any(not isinstance(v, int) for v in values):
        raise ModelFileError(f'{what} must hold integers')
    return np.array(values, dtype=dtype)


def _restore_action(state: _Action, entry: Mapping[str, Any],
                    arrays: tuple[np.ndarray, np.ndarray, np.ndarray], dim: int, where: str,
                    seen_ids: set[int], next_id: int) -> None:
    """Rebuild one action's codes, data, tree and regions from validated file contents."""
    behaviours = []
    for k, b in enumerate(entry['behaviours']):
        if (not isinstance(b, list) or len(b) != dim or
                any(isinstance(v, bool) or v not in (-1, 0, 1) for v in b)):
            raise ModelFileError(f'{where}.behaviours[{k}] must be {dim} values of -1, 0, 1')
        behaviours.append(tuple(int(v) for v in b))
    if len(set(behaviours)) != len(behaviours):
        raise ModelFileError(f'{where}.behaviours has duplicates')
    state.behaviours = behaviours
    state.code_of = {b: k for k, b in enumerate(behaviours)}
    configs, changes, labels = arrays
    n = entry['n']
    check_int(n, f'{where}.n', 0)
    if configs.shape != (n, dim) and not (n == 0 and configs.size == 0):
        raise ModelFileError(f'{where}.configs must have shape ({n}, {dim})')
    if changes.shape != (n, dim) and not (n == 0 and changes.size == 0):
        raise ModelFileError(f'{where}.changes must have shape ({n}, {dim})')
    if labels.shape != (n,):
        raise ModelFileError(f'{where}.labels must have {n} entries')
    configs = configs.reshape(n, dim)
    changes = changes.reshape(n, dim)
    if not (np.isfinite(configs).all() and np.isfinite(changes).all()):
        raise ModelFileError(f'{where}: data must be finite')
    if n and (labels.min() < 0 or labels.max() >= len(behaviours)):
        raise ModelFileError(f'{where}.labels must index behaviours')
    state.configs = np.empty((max(n, 64), dim))
    state.changes = np.empty((max(n, 64), dim))
    state.labels = np.empty(max(n, 64), dtype=np.int64)
    state.configs[:n] = configs
    state.changes[:n] = changes
    state.labels[:n] = labels
    state.n = n

    tree = entry['tree']
    feature = tree['feature']
    count = len(feature)
    lists = {key: tree[key] for key in ('feature', 'left', 'right', 'region')}
    for key, values in lists.items():
        if (not isinstance(values, list) or len(values) != count or
                any(isinstance(v, bool) or not isinstance(v, int) for v in values)):
            raise ModelFileError(f'{where}.tree.{key} must be {count} integers')
    thresholds = tree['threshold']
    if not isinstance(thresholds, list) or len(thresholds) != count or count == 0:
        raise ModelFileError(f'{where}.tree.threshold must have {count} (> 0) entries')
    region_info = {}
    for k, r in enumerate(entry['regions']):
        rid, code, marked = r['id'], r['behaviour'], r['marked']
        check_int(rid, f'{where}.regions[{k}].id', 0)
        check_int(code, f'{where}.regions[{k}].behaviour', 0)
        if code >= len(behaviours) or not isinstance(marked, bool):
            raise ModelFileError(f'{where}.regions[{k}] has a bad behaviour or mark')
        if rid in seen_ids or rid in region_info or rid >= next_id:
            raise ModelFileError(f'{where}.regions[{k}]: id {rid} duplicated or out of range')
        region_info[rid] = (code, marked)
    seen_ids.update(region_info)

    # Walk the tree from the root, checking that it is a proper tree (every node reached once)
    # and rebuilding each leaf's box exactly as PLS built it.
    state.feature, state.threshold, state.left, state.right = [], [], [], []
    state.depth, state.region_of_node = [], []
    for _ in range(count):
        state.new_node(0)
    state.regions = {}
    state.node_of_region = {}
    visited = [False] * count
    stack = [(0, 0, [-math.inf] * dim, [math.inf] * dim)]
    while stack:
        i, depth, lower, upper = stack.pop()
        if not 0 <= i < count or visited[i]:
            raise ModelFileError(f'{where}.tree is not a tree (node {i})')
        visited[i] = True
        state.depth[i] = depth
        f = lists['feature'][i]
        if f >= 0:
            thr = thresholds[i]
            if (f >= dim or isinstance(thr, bool) or not isinstance(thr, (int, float)) or
                    not math.isfinite(thr) or lists['region'][i] != -1):
                raise ModelFileError(f'{where}.tree node {i} is a bad split')
            thr = float(thr)
            state.feature[i] = f
            state.threshold[i] = thr
            state.left[i] = lists['left'][i]
            state.right[i] = lists['right'][i]
            left_upper = list(upper)
            left_upper[f] = thr
            right_lower = list(lower)
            right_lower[f] = float(np.nextafter(thr, math.inf))
            stack.append((lists['right'][i], depth + 1, right_lower, list(upper)))
            stack.append((lists['left'][i], depth + 1, list(lower), left_upper))
        else:
            rid = lists['region'][i]
            if f != -1 or rid not in region_info or rid in state.regions:
                raise ModelFileError(f'{where}.tree leaf {i} names no (or a reused) region')
            try:
                box = Box(tuple(lower), tuple(upper))
            except InvalidBoxError as err:
                raise ModelFileError(f'{where}.tree leaf {i} has an empty box: {err}') from err
            code, marked = region_info[rid]
            region = _Region(rid, box, code)
            region.marked = marked
            state.regions[rid] = region
            state.region_of_node[i] = rid
            state.node_of_region[rid] = i
    if not all(visited) or len(state.regions) != len(region_info):
        raise ModelFileError(f'{where}.tree has unreachable nodes or regions')
    state.structure_changed()
    if n:
        rids = state.regions_for(configs)
        by_region = np.argsort(rids, kind='stable')
        uniq, first = np.unique(rids[by_region], return_index=True)
        bounds = np.append(first, n)
        for k, r in enumerate(uniq.tolist()):
            rows = by_region[bounds[k]:bounds[k + 1]]
            state.regions[r].extend(rows.astype(np.int64), labels[rows])
    state.structure_changed()

