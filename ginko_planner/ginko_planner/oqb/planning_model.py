"""The planning model: a model's regions as numpy arrays, and their OQBs for many subgoals.

Built once per model version (``PlanningModel``), it holds what the search reads on every level:
the regions' signed bounds (``ginko_planner.oqb.subgoals``), their behaviours and mean change per
step, the behaviour classes that are swept together (``ginko_planner.oqb.sweep``), its readings
with other clearances and its optimistic readings (``ginko_planner.oqb.optimistic``), the swept
OQBs already computed and the regressions kept per goal.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidParameterError
from ginko_learner.regions import Behaviour, CharacteristicRegion, Model
from ginko_planner.errors import EmptyModelError, InvalidModelError
from ginko_planner.oqb import native
from ginko_planner.oqb.optimistic import (
    _nominal_key, nominal_behaviours, optimistic_model, step_length)
from ginko_planner.oqb.subgoals import _GoalTree, _le_all, _signed
from ginko_planner.oqb.sweep import (
    _Obstruction, _Record, _single_axis, _sort_obstructions, _sweep_diagonal, _sweep_pieces,
    _sweep_records, _sweep_signed_2d)

_SWEEP_MEMO = 200_000  # swept OQBs remembered per PlanningModel (pure, so safe to reuse)


@dataclass(frozen=True)
class _BehaviourClass:
    """The regions of one action that share one moving behaviour (swept together)."""

    action: str
    behaviour: Behaviour
    axis: int  # -1 for a behaviour that changes several sensors (``diagonal``)
    sign: int
    rows: np.ndarray
    records: tuple[_Record, ...]  # its obstructions, nearest first (``_sweep_records``)
    obstructions: tuple[_Obstruction, ...] = ()  # a diagonal class's, in row order

    @property
    def diagonal(self) -> bool:
        """Whether the behaviour changes several sensors (``_sweep_diagonal``)."""
        return self.axis < 0


class PlanningModel:
    """A model's regions as numpy arrays, built once per model version.

    A box is held as its signed bounds ``(lower, -upper)``: then containment, intersection and
    the contact test are each one comparison or one maximum, and the search computes the OQBs of
    all subgoals of a depth for all regions in a handful of array operations. Rows are ordered by
    action name, then by the model's region order; behaviour classes follow the rows as extra
    references, so the search is deterministic.

    ``clearance`` is how far a swept OQB that passes an obstruction keeps from its sides. A
    learned boundary is only as exact as the data beside it (a step apart), and the robot enters
    the next region at the first step inside it, so a plan that skims a boundary fails where the
    boundary is a step off: at the rounded corner of an obstacle, a move that "increases x" by
    a hair and then blocks is learned as free, and where PLS finds no significant split a
    boundary may lie a few steps off. With a clearance of a few steps (``step_length``,
    ``ROBUST_CLEARANCE_STEPS``) the robot passes obstructions with steps to spare. 0 is the
    paper's OQB.
    """

    def __init__(self, model: Model, *, clearance: float = 0.0) -> None:
        clearance = float(clearance)
        if not math.isfinite(clearance) or clearance < 0.0:
            raise InvalidParameterError(
                f'clearance must be a finite number >= 0, got {clearance!r}')
        self.clearance = clearance
        if not model:
            raise EmptyModelError('the model has no actions; expected at least one action with '
                                  'characteristic regions')
        regions: list[CharacteristicRegion] = []
        for action in sorted(model):
            regions.extend(model[action])
        if not regions:
            raise EmptyModelError(
                f'the model has no characteristic regions for its actions {sorted(model)}')
        dim = regions[0].box.dim
        for r in regions:
            if r.box.dim != dim or len(r.behaviour) != dim:
                raise DimensionMismatchError(
                    f'region {r.action}#{r.id} has a {r.box.dim}-D box and a '
                    f'{len(r.behaviour)}-sensor behaviour; the model is {dim}-D')
            if any(b not in (-1, 0, 1) for b in r.behaviour):
                raise InvalidModelError(
                    f'region {r.action}#{r.id} has behaviour {r.behaviour}; '
                    'expected signs -1, 0 or +1')
        self.model = model
        self.dim = dim
        self.actions: tuple[str, ...] = tuple(sorted(model))
        self.regions: tuple[CharacteristicRegion, ...] = tuple(regions)
        self.lower = np.array([r.box.lower for r in regions], dtype=float)
        self.upper = np.array([r.box.upper for r in regions], dtype=float)
        self.behaviour = np.array([r.behaviour for r in regions], dtype=np.int8)
        self.mean = np.array(
            [r.change_mean if len(r.change_mean) == dim else (math.nan,) * dim
             for r in regions], dtype=float)
        # Signed bounds (lower, -upper). The extension of a subgoal against a behaviour keeps
        # the subgoal's lower bound where the sensor does not increase and its upper bound where
        # it does not decrease; elsewhere a -inf penalty drops the subgoal's bound.
        self.bounds = np.concatenate([self.lower, -self.upper], axis=1)
        keep = np.concatenate([self.behaviour <= 0, self.behaviour >= 0], axis=1)
        self.penalty = np.where(keep, 0.0, -np.inf)
        self.moving = np.any(self.behaviour != 0, axis=1)
        self.classes = self._classes()
        self.has_diagonal = any(c.diagonal for c in self.classes)
        """Whether a behaviour changes several sensors (swept by ``_sweep_diagonal``)."""
        # per class, its regions and their signed bounds, in row order (ref_regions)
        self._class_members = tuple(
            ([self.regions[i] for i in c.rows.tolist()], np.ascontiguousarray(self.bounds[c.rows]))
            for c in self.classes)
        # per reference (rows, then classes): behaviour and mean change per step
        self.ref_behaviour = np.concatenate(
            [self.behaviour] + [np.array([c.behaviour], dtype=np.int8) for c in self.classes])
        self.ref_behaviours: list[Behaviour] = [
            tuple(row) for row in self.ref_behaviour.tolist()]
        self.ref_mean = np.concatenate(
            [self.mean] + [self._class_mean(c)[None] for c in self.classes])
        # |mean change per step| along the sensors a reference changes; 0 where unknown
        step = np.abs(self.ref_mean)
        self._ref_step = np.where((self.ref_behaviour != 0) & np.isfinite(step), step, 0.0)
        finite = np.where(np.isfinite(self.bounds), self.bounds, np.nan)
        both = np.concatenate([finite[:, :dim], -finite[:, dim:]])
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', RuntimeWarning)  # all-NaN columns: no finite bound
            self.extent_lower = np.nanmin(both, axis=0)
            self.extent_upper = np.nanmax(both, axis=0)
        self._per_region: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._sweeps: dict[tuple[float, ...], tuple[list[int], list[list[float]]]] = {}
        # goal trees by (goal lower, goal upper, mode)
        self._trees: dict[tuple[object, ...], _GoalTree] = {}
        self._optimistic: dict[tuple[object, ...], PlanningModel] = {}
        self._siblings: dict[float, PlanningModel] = {clearance: self}  # shared by siblings
        self._native: tuple[np.ndarray, ...] | None = None

    def with_clearance(self, clearance: float) -> PlanningModel:
        """This model with another clearance (built once and kept; itself if the same)."""
        clearance = float(clearance)
        found = self._siblings.get(clearance)
        if found is None:
            if len(self._siblings) >= 4:
                self._siblings.clear()
                self._siblings[self.clearance] = self
            found = PlanningModel(self.model, clearance=clearance)
            found._siblings = self._siblings
            self._siblings[clearance] = found
        return found

    def optimistic(self, nominal: Mapping[str, Behaviour] | None = None,
                   margin: float | None = None) -> PlanningModel:
        """The optimistic reading of this model (``optimistic_model``), built once and kept.

        Args:
            nominal: each action's nominal behaviour; None: ``nominal_behaviours(model)``.
            margin: trust radius around a region's data; None: ``step_length``.
        """
        if nominal is None:
            nominal = nominal_behaviours(self.model)
        if margin is None:
            margin = step_length(self.model, nominal)
        return self._optimistic_reading(_nominal_key(nominal), nominal, float(margin))

    def _optimistic_reading(self, nominal_key: tuple[object, ...],
                            nominal: Mapping[str, Behaviour], margin: float) -> PlanningModel:
        """``optimistic`` with the key of ``nominal`` made once for several margins."""
        key = (nominal_key, margin)
        found = self._optimistic.get(key)
        if found is None:
            if len(self._optimistic) >= 16:
                self._optimistic.clear()
            found = self._optimistic[key] = PlanningModel(
                optimistic_model(self.model, nominal, margin), clearance=self.clearance)
        return found

    def __len__(self) -> int:
        return len(self.regions)

    def _classes(self) -> tuple[_BehaviourClass, ...]:
        out = []
        for action in self.actions:
            rows = [i for i, r in enumerate(self.regions) if r.action == action]
            seen: list[Behaviour] = []
            diagonal: list[Behaviour] = []
            for i in rows:
                b = tuple(int(v) for v in self.regions[i].behaviour)
                if b not in seen and _single_axis(b) is not None:
                    seen.append(b)
                elif b not in diagonal and np.count_nonzero(b) > 1:
                    diagonal.append(b)
            for b in seen + diagonal:  # one-sensor classes first: their order as before
                members = np.array([i for i in rows if tuple(self.regions[i].behaviour) == b])
                if b in diagonal:
                    out.append(_BehaviourClass(action, b, -1, 0, members, (), tuple(
                        (self.regions[i].box.lower, self.regions[i].box.upper)
                        for i in rows if tuple(self.regions[i].behaviour) != b)))
                    continue
                axis, sign = _single_axis(b)  # type: ignore[misc]
                obstructions = _sort_obstructions(
                    [(self.regions[i].box.lower, self.regions[i].box.upper)
                     for i in rows if tuple(self.regions[i].behaviour) != b], axis, sign)
                out.append(_BehaviourClass(action, b, axis, sign, members,
                                           _sweep_records(obstructions, axis, sign)))
        return tuple(out)

    def _class_mean(self, cls: _BehaviourClass) -> np.ndarray:
        """Data-weighted mean change per step over the class's regions with a known mean."""
        means = self.mean[cls.rows]
        known = np.all(np.isfinite(means), axis=1)
        if not np.any(known):
            return np.full(self.dim, np.nan)
        weights = np.array([self.regions[i].data_count + 1.0 for i in cls.rows])[known]
        return np.average(means[known], axis=0, weights=weights)

    def ref_region(self, ref: int, oqb: Box) -> CharacteristicRegion:
        """The region a reference stands for: the row's, or a class's first meeting the OQB."""
        return self.ref_regions([ref], _signed(oqb)[None])[0]

    def ref_regions(self, refs: Sequence[int], oqbs: np.ndarray) -> list[CharacteristicRegion]:
        """``ref_region`` of several references and their OQBs (signed bounds, one row each)."""
        base = len(self.regions)
        dim = self.dim
        out = []
        for ref, oqb in zip(refs, oqbs.tolist()):
            if ref < base:
                out.append(self.regions[ref])
                continue
            # a region meets the OQB (closed boxes: touching counts) when its signed bounds
            # lie at or below the OQB's reach; the first such, or the class's first region
            reach = [-v for v in oqb[dim:]] + [-v for v in oqb[:dim]]
            regions, signed = self._class_members[ref - base]
            out.append(regions[max(native.first_below(signed, reach), 0)])
        return out

    def too_narrow(self, subgoals: np.ndarray, refs: np.ndarray) -> np.ndarray:
        """Which subgoals are narrower, along a sensor the reference changes, than its mean step.

        A robot that moves by about ``|change_mean|`` per step would jump over such a subgoal
        and leave its OQB without entering it, so that patch plans oscillate around it (a thin
        region is usually an artefact of learning, not a real corridor). Unknown means never
        count as too wide a step.
        """
        dim = self.dim
        width = -subgoals[:, dim:] - subgoals[:, :dim]
        return (width < self._ref_step[refs]).any(axis=1)

    def native_layout(self) -> tuple[np.ndarray, ...]:
        """The arrays the compiled search reads for swept OQBs (``native``), built once.

        Region rows backprojected one by one (bounds, penalty, reference), the behaviour
        classes (axis, sign, reference, first record, records), their records' first four
        fields as four columns, and every reference's mean step (``too_narrow``).
        """
        if self._native is None:
            rows, bounds, penalty = self._region_rows('sweep')
            base = len(self.regions)
            meta: list[tuple[int, ...]] = []
            records: list[Any] = []
            for c, cls in enumerate(self.classes):
                meta.append((cls.axis, cls.sign, base + c, len(records), len(cls.records)))
                records.extend(r[:4] for r in cls.records)
            self._native = (
                np.ascontiguousarray(bounds, dtype=np.float64),
                np.ascontiguousarray(penalty, dtype=np.float64),
                np.ascontiguousarray(rows, dtype=np.int64),
                np.array(meta, dtype=np.int64).reshape(-1, 5),
                np.ascontiguousarray(np.array(records, dtype=np.float64).reshape(-1, 4).T),
                np.ascontiguousarray(self._ref_step, dtype=np.float64))
        return self._native

    def _region_rows(self, mode: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows backprojected one region at a time in ``mode``, with their bounds and penalty."""
        if mode not in self._per_region:
            # in 'sweep' every moving behaviour is swept by its class: no rows one by one
            rows = np.flatnonzero(self.moving & (mode != 'sweep'))
            self._per_region[mode] = (rows, self.bounds[rows], self.penalty[rows])
        return self._per_region[mode]

    def backproject_many(self, subgoals: np.ndarray, *, mode: str = 'sweep'
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """OQBs of several subgoals (signed bounds, one row each) in one reading of OQBs.

        Returns:
            (subgoal index, reference, OQB signed bounds) of every OQB, ordered by subgoal,
            then reference (region rows, then behaviour classes). A reference below
            ``len(self)`` is a region row; above, a behaviour class.
        """
        dim = self.dim
        rows, bounds, penalty = self._region_rows(mode)
        parts_si, parts_ref, parts_oqb = [], [], []
        if rows.size:
            if mode == 'paper':
                oqb = np.maximum(bounds[None], subgoals[:, None] + penalty[None])
                ok = (oqb[..., :dim] + oqb[..., dim:] <= 0.0).all(axis=2)
                si, mi = ok.nonzero()
                oqb = oqb[si, mi]
            else:  # region meets subgoal: r.lower <= s.upper and -r.upper <= -s.lower
                reach = -np.concatenate([subgoals[:, dim:], subgoals[:, :dim]], axis=1)
                ok = _le_all(bounds[None], reach[:, None])
                si, mi = ok.nonzero()
                oqb = np.maximum(bounds[mi], subgoals[si] + penalty[mi])
            parts_si.append(si)
            parts_ref.append(rows[mi])
            parts_oqb.append(oqb)
        if mode == 'sweep' and self.classes:
            si_list, ref_list, oqb_list = [], [], []
            base = len(self.regions)
            memo = self._sweeps
            if len(memo) > _SWEEP_MEMO:
                memo.clear()
            for k, signed in enumerate(subgoals.tolist()):
                key = tuple(signed)
                found = memo.get(key)
                if found is None:
                    refs: list[int] = []
                    pieces: list[list[float]] = []
                    lo, hi = signed[:dim], [-v for v in signed[dim:]]
                    for c, cls in enumerate(self.classes):
                        if cls.diagonal:
                            for p_lo, p_hi in _sweep_diagonal(lo, hi, cls.behaviour,
                                                              cls.obstructions, self.clearance):
                                refs.append(base + c)
                                pieces.append(list(p_lo) + [-v for v in p_hi])
                        elif dim == 2:
                            swept = _sweep_signed_2d(signed, cls.axis, cls.sign, cls.records,
                                                     self.clearance)
                            refs.extend([base + c] * len(swept))
                            pieces.extend(swept)
                        else:
                            for p_lo, p_hi in _sweep_pieces(lo, hi, cls.axis, cls.sign,
                                                            cls.records, self.clearance):
                                refs.append(base + c)
                                pieces.append(list(p_lo) + [-v for v in p_hi])
                    found = memo[key] = (refs, pieces)
                si_list.extend([k] * len(found[0]))
                ref_list.extend(found[0])
                oqb_list.extend(found[1])
            if si_list:
                parts_si.append(np.array(si_list, dtype=np.int64))
                parts_ref.append(np.array(ref_list, dtype=np.int64))
                parts_oqb.append(np.array(oqb_list, dtype=float))
        if not parts_si:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty, np.zeros((0, 2 * dim))
        si = np.concatenate(parts_si)
        ref = np.concatenate(parts_ref)
        oqb = np.concatenate(parts_oqb)
        if len(parts_si) > 1:
            order = np.lexsort((ref, si))
            si, ref, oqb = si[order], ref[order], oqb[order]
        return si, ref, oqb


def _as_planning_model(model: Model | PlanningModel) -> PlanningModel:
    return model if isinstance(model, PlanningModel) else PlanningModel(model)
