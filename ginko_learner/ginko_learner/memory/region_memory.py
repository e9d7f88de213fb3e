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

import math
from typing import Mapping, NamedTuple, Optional, Sequence, Union

import numpy as np

from ginko_learner.behaviour import DeadBand
from ginko_learner.box import Box
from ginko_learner.errors import (DimensionMismatchError, InvalidDataError, InvalidParameterError,
                                  UnknownActionError)
from ginko_learner.initial_model import InitialModel
from ginko_learner.memory.inputs import _check_choice, _fast_point, _nominal_behaviours, _points
from ginko_learner.memory.persistence import _Persistence
from ginko_learner.memory.state import _Action, _Region
from ginko_learner.noise_band import NoiseEstimate, WARMUP_STEPS, estimate_noise, requested_band
from ginko_learner.parameters import CONSISTENCIES, DEFAULTS, REPARTITIONINGS
from ginko_learner.pls import (check_alpha, check_boundary, check_int, check_ranking,
                               check_t_alpha, fit_pls, PLSTree)
from ginko_learner.regions import Behaviour, CharacteristicRegion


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


class RegionMemory(_Persistence):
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
        dead_band: per-sensor (or one) magnitude of change that still reads as constant;
            negative: found from the data (``ginko_learner.noise_band``), settled once after
            ``WARMUP_STEPS`` experiences, when the data so far are relabelled with it and every
            action whose labels changed is relearned over its whole space.
        t_alpha: a fixed PLS confidence factor; None for the Bonferroni-corrected one.
        min_samples_leaf: fewest data on either side of a PLS split.
        max_depth: most splits on any path of an action's region tree.
        alpha: family-wise false split rate per node for the corrected ``t_alpha``.
        split_ranking: how PLS ranks significant trial splits: 'null_error' (ours) or
            'dissimilarity' (the paper's ``d``).
    """

    def __init__(self, sensor_names: Sequence[str],
                 initial_model: Union[InitialModel, Mapping[str, Sequence[int]]], *,
                 repartitioning: str = DEFAULTS.repartitioning,
                 consistency: str = DEFAULTS.consistency, boundary: str = DEFAULTS.boundary,
                 passive_interval: int = DEFAULTS.passive_interval,
                 dead_band: DeadBand = DEFAULTS.dead_band, t_alpha: Optional[float] = None,
                 min_samples_leaf: int = 1, max_depth: int = 32, alpha: float = 0.05,
                 split_ranking: str = DEFAULTS.split_ranking) -> None:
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
        self._dead_band, self._auto_band = requested_band(dead_band, self._dim)
        self._requested_band = tuple(float(v) for v in np.where(self._auto_band, -1.0,
                                                                 self._dead_band))
        self._band_pending = bool(self._auto_band.any())
        self.noise_estimate: Optional[NoiseEstimate] = None
        """What the automatic band was found from (None before it is settled, or not asked)."""
        self._t_alpha = check_t_alpha(t_alpha)
        self._min_samples_leaf = check_int(min_samples_leaf, 'min_samples_leaf', 1)
        self._max_depth = check_int(max_depth, 'max_depth', 0)
        self._alpha = check_alpha(alpha)
        self._split_ranking = check_ranking(split_ranking)
        nominal = _nominal_behaviours(initial_model, names)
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
        """Per-sensor dead band of the behaviour extraction (found ones once settled)."""
        return tuple(float(v) for v in self._dead_band)

    @property
    def requested_dead_band(self) -> tuple[float, ...]:
        """The dead band as asked for: -1.0 where it is found from data."""
        return self._requested_band

    @property
    def dead_band_pending(self) -> bool:
        """Whether an automatic band is still to be settled (fewer than WARMUP_STEPS seen)."""
        return self._band_pending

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
        return Box(tuple(self._lower), tuple(self._upper))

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
        point = _fast_point(configuration, 'configuration', self._sensor_names)
        return self._snapshot(state, state.region_for(point))

    def predict(self, action: str, configuration: Sequence[float]) -> Behaviour:
        """The behaviour the model expects of ``action`` at ``configuration``."""
        return self.classify(action, configuration).behaviour

    def regions(self, action: Optional[str] = None) -> list[CharacteristicRegion]:
        """The regions of one action (or of all, in action order), in tree order."""
        names = self.actions if action is None else (self._action(action).name,)
        out: list[CharacteristicRegion] = []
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

    def observe(self, before: Sequence[float], action: str,
                after: Sequence[float]) -> Observation:
        """Classify one experience by its region, then learn from it.

        Raises:
            UnknownActionError: the action is not in the model.
            DimensionMismatchError: a configuration has the wrong number of sensors.
            InvalidDataError: NaN or infinite sensor values, or a change that overflows.
        """
        state = self._action(action)
        b = _fast_point(before, 'before', self._sensor_names)
        a = _fast_point(after, 'after', self._sensor_names)
        change = [y - x for x, y in zip(b, a)]
        if not all(map(math.isfinite, change)):  # finite values, infinite change: never stored
            raise InvalidDataError(f'the change {change} from {b} to {a} is not finite')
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
        if self._band_pending and self.experiences >= WARMUP_STEPS:
            repartitioned = self._settle_band() or repartitioned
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
        if self._band_pending:  # cut at the step that settles the band, as observe() does
            b = _points(before, 'before', self._dim)
            a = _points(after, 'after', self._dim)
            cut = WARMUP_STEPS - self.experiences
            if 0 < cut < b.shape[0]:
                names = actions if isinstance(actions, str) else list(actions)
                if not isinstance(names, str) and len(names) != b.shape[0]:
                    raise DimensionMismatchError(
                        f'{b.shape[0]} configurations but {len(names)} actions')
                head = self._observe_many(b[:cut], names if isinstance(names, str)
                                          else names[:cut], a[:cut])
                return head + self.observe_many(b[cut:], names if isinstance(names, str)
                                                else names[cut:], a[cut:])
        return self._observe_many(before, actions, after)

    def _observe_many(self, before: np.ndarray, actions: Union[str, Sequence[str]],
                      after: np.ndarray) -> list[Observation]:
        """``observe_many`` of a batch that does not cross the settling of the band."""
        b = _points(before, 'before', self._dim)
        a = _points(after, 'after', self._dim)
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
        with np.errstate(over='ignore', invalid='ignore'):
            change = a - b
        if not np.isfinite(change).all():  # finite values, infinite change: never stored
            row = int(np.argwhere(~np.isfinite(change))[0][0])
            raise InvalidDataError(f'the change of experience {row} is not finite')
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
        if self._band_pending and self.experiences >= WARMUP_STEPS:
            flags[-1] = self._settle_band() or flags[-1]
        out.extend(map(Observation, range(first_step, first_step + count), names,
                       seg_rid.tolist(), preds, seen, mis.tolist(), flags))

    def _settle_band(self) -> bool:
        """Find the automatic band from the data so far; relabel and relearn what it changes.

        Returns whether any action was relearned (its data read differently with the band).
        """
        self._band_pending = False
        changes = np.concatenate([s.changes[:s.n] for s in self._actions.values()])
        found = estimate_noise(changes)
        self.noise_estimate = found
        self._dead_band = np.where(self._auto_band, np.asarray(found.band), self._dead_band)
        self._band = [float(v) for v in self._dead_band]
        relearned = False
        for state in self._actions.values():
            if not state.n:
                continue
            change = state.changes[:state.n]
            signs = np.sign(change).astype(np.int64)
            signs[np.abs(change) <= self._dead_band] = 0
            labels = np.fromiter((state.code(tuple(row)) for row in signs.tolist()),
                                 dtype=np.int64, count=state.n)
            if np.array_equal(labels, state.labels[:state.n]):
                continue
            state.labels[:state.n] = labels
            self._refit_complete(state, self._boundary)
            self.repartitions += 1
            relearned = True
        return relearned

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
                       max_depth=max(self._max_depth - depth, 0), box=box,
                       split_ranking=self._split_ranking)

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
        state.replace_tree(tree, rows, self._new_id)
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
        state.replace_region(region, tree, rows, self._new_id)
        self.version += 1
