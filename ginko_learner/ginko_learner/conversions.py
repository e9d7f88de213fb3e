"""The only place where ginko_learner's core types become ROS messages and back."""
from __future__ import annotations

import math
import os
from functools import cache
from typing import Any, Iterable, Sequence, TypeVar

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from ginko_msgs.msg import Box as BoxMsg
from ginko_msgs.msg import CharacteristicRegion as RegionMsg
from ginko_msgs.msg import Model as ModelMsg
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ginko_learner.box import Box
from ginko_learner.regions import CharacteristicRegion


M = TypeVar('M')
# ROS_PYTHON_CHECK_FIELDS=1 asks the generated messages to check every field: then every
# message is built by its constructor
_CHECK_FIELDS = os.environ.get('ROS_PYTHON_CHECK_FIELDS', '') == '1'


@cache
def _field_names(cls: type) -> frozenset[str] | None:
    """A generated message class's field names, or None if its layout is not the one
    ``build_msg`` knows (rosidl_generator_py of Jazzy: one slot per field and _check_fields)."""
    slots = getattr(cls, '__slots__', None)
    fields = getattr(cls, '_fields_and_field_types', None)
    if not slots or not isinstance(fields, dict) or \
            set(slots) != {'_' + f for f in fields} | {'_check_fields'}:
        return None
    return frozenset(fields)


def build_msg(cls: type[M], **fields: Any) -> M:
    """``cls(**fields)`` with every field given, without the generated constructor.

    The constructor builds a default for every nested message field even when it is given
    (``kwargs.get('oqb', Box())``): a plan step cost 19 us instead of 6, most of the plan
    service's time outside the search (bench/plan_latency.py). The fields are set through the
    message's own setters, as the constructor does; a class of another layout, a call that
    does not give every field, and ``ROS_PYTHON_CHECK_FIELDS=1`` go through the constructor.
    """
    names = None if _CHECK_FIELDS else _field_names(cls)  # type: ignore[arg-type]
    if names is None or fields.keys() != names:
        return cls(**fields)
    msg: Any = cls.__new__(cls)
    msg._check_fields = False  # what the constructor sets unless ROS_PYTHON_CHECK_FIELDS=1
    for name, value in fields.items():
        setattr(msg, name, value)
    return msg


def box_to_msg(box: Box) -> BoxMsg:
    return build_msg(BoxMsg, lower=box.lower, upper=box.upper)


def box_from_msg(msg: BoxMsg) -> Box:
    """A core Box; raises InvalidBoxError for NaN bounds, lower > upper or unequal lengths."""
    return Box(tuple(msg.lower), tuple(msg.upper))


def region_to_msg(region: CharacteristicRegion) -> RegionMsg:
    """A region as a message; a region without data gets a data_box with empty bounds."""
    data_box = BoxMsg(lower=[], upper=[]) if region.data_box is None else \
        box_to_msg(region.data_box)
    return build_msg(
        RegionMsg, action=region.action, id=int(region.id), box=box_to_msg(region.box),
        behaviour=[int(b) for b in region.behaviour], data_count=int(region.data_count),
        support=int(region.support), purity=float(region.purity),
        marked_incorrect=bool(region.marked_incorrect),
        change_mean=[float(v) for v in region.change_mean],
        change_std=[float(v) for v in region.change_std], data_box=data_box)


def region_from_msg(msg: RegionMsg) -> CharacteristicRegion:
    """A core region; empty data_box bounds read as None (no data show the behaviour)."""
    data = msg.data_box
    data_box = None if len(data.lower) == 0 and len(data.upper) == 0 else box_from_msg(data)
    return CharacteristicRegion(
        action=msg.action, id=int(msg.id), box=box_from_msg(msg.box),
        behaviour=tuple(int(b) for b in msg.behaviour), data_count=int(msg.data_count),
        support=int(msg.support), marked_incorrect=bool(msg.marked_incorrect),
        change_mean=tuple(msg.change_mean), change_std=tuple(msg.change_std),
        data_box=data_box)


def model_from_msg(msg: ModelMsg) -> dict[str, list[CharacteristicRegion]]:
    """The planner's view of a Model message: each action's regions."""
    model: dict[str, list[CharacteristicRegion]] = {a: [] for a in msg.actions}
    for r in msg.regions:
        model.setdefault(r.action, []).append(region_from_msg(r))
    return model


# Behaviour colours for RViz/Foxglove: hue from the direction of change, grey for "no change".
def behaviour_colour(behaviour: Sequence[int], alpha: float = 0.35) -> ColorRGBA:
    b = list(behaviour) + [0, 0]
    if not any(behaviour):
        return ColorRGBA(r=0.5, g=0.5, b=0.5, a=alpha)
    angle = math.atan2(b[1], b[0])
    hue = (angle / (2 * math.pi)) % 1.0
    import colorsys
    r, g, bl = colorsys.hsv_to_rgb(hue, 0.85, 0.9)
    return ColorRGBA(r=r, g=g, b=bl, a=alpha)


def marker_bounds(known_lower: Sequence[float], known_upper: Sequence[float]
                  ) -> tuple[list[float], list[float]]:
    """Where region markers are drawn: one metre beyond the sensor extremes seen (x, y)."""
    lo = [v - 1.0 for v in known_lower[:2]] if len(known_lower) >= 2 else [-1.0, -1.0]
    hi = [v + 1.0 for v in known_upper[:2]] if len(known_upper) >= 2 else [1.0, 1.0]
    return lo, hi


def region_marker(region: CharacteristicRegion, lo: Sequence[float], hi: Sequence[float],
                  frame_id: str, stamp) -> Marker | None:
    """A region as a flat cube (x, y of its first two sensors) clipped to [lo, hi], in the
    namespace of its action; None for a region of fewer than two sensors."""
    if region.box.dim < 2:
        return None
    xy = Box(region.box.lower[:2], region.box.upper[:2])
    clipped = xy.clip(lo, hi)
    m = Marker()
    m.header.frame_id = frame_id
    m.header.stamp = stamp
    m.ns = region.action
    m.id = int(region.id)
    m.type = Marker.CUBE
    m.action = Marker.ADD
    m.pose.position = Point(x=0.5 * (clipped.lower[0] + clipped.upper[0]),
                            y=0.5 * (clipped.lower[1] + clipped.upper[1]), z=0.0)
    m.pose.orientation.w = 1.0
    m.scale.x = max(clipped.upper[0] - clipped.lower[0], 1e-3)
    m.scale.y = max(clipped.upper[1] - clipped.lower[1], 1e-3)
    m.scale.z = 0.01
    m.color = behaviour_colour(region.behaviour)
    m.lifetime = Duration()
    m.frame_locked = False
    return m


def region_markers(regions: Iterable[CharacteristicRegion], *, known_lower: Sequence[float],
                   known_upper: Sequence[float], frame_id: str, stamp) -> MarkerArray:
    """One flat cube per region of each action (x, y of the first two sensors), one namespace
    per action; infinite sides are drawn to one metre beyond the sensor extremes seen."""
    lo, hi = marker_bounds(known_lower, known_upper)
    markers = [Marker(action=Marker.DELETEALL)]
    for region in regions:
        m = region_marker(region, lo, hi, frame_id, stamp)
        if m is not None:
            markers.append(m)
    return MarkerArray(markers=markers)


class ModelMessages:
    """Region and marker messages kept from one model publish to the next.

    Between two model versions most regions are unchanged (a repartition replaces a few, new
    data change the statistics of the few regions they land in), while building one message in
    rclpy costs ~40 us (a Marker ~80 us): rebuilt every time, the learner's model and markers
    took ~18 ms of each publish on a 150-region model. A message is reused only for an equal
    region (markers: equal action, id, box and behaviour, and the same drawing bounds and
    frame); what the messages say is exactly what ``region_to_msg`` and ``region_markers`` say.
    Reused messages are shared between results: treat them as read-only.
    """

    def __init__(self) -> None:
        self._regions: dict[CharacteristicRegion, RegionMsg] = {}
        self._markers: dict[tuple, Marker | None] = {}
        self._marker_view: tuple | None = None

    def regions(self, regions: Iterable[CharacteristicRegion]) -> list[RegionMsg]:
        """``[region_to_msg(r) for r in regions]``, reusing the messages of unchanged regions
        (the cache keeps the regions of the last full model only)."""
        regions = list(regions)
        out = []
        fresh = {}
        cache = self._regions
        for r in regions:
            msg = cache.get(r)
            if msg is None:
                msg = region_to_msg(r)
            fresh[r] = msg
            out.append(msg)
        self._regions = fresh
        return out

    def markers(self, regions: Iterable[CharacteristicRegion], *, known_lower: Sequence[float],
                known_upper: Sequence[float], frame_id: str, stamp) -> MarkerArray:
        """``region_markers(...)``, reusing the markers of unchanged regions (stamped anew)."""
        lo, hi = marker_bounds(known_lower, known_upper)
        view = (tuple(lo), tuple(hi), frame_id)
        if view != self._marker_view:
            self._markers = {}
            self._marker_view = view
        cache = self._markers
        fresh: dict[tuple, Marker | None] = {}
        markers = [Marker(action=Marker.DELETEALL)]
        for r in regions:
            key = (r.action, r.id, r.box, r.behaviour)
            if key in cache:
                m = cache[key]
                if m is not None:
                    m.header.stamp = stamp
            else:
                m = region_marker(r, lo, hi, frame_id, stamp)
            fresh[key] = m
            if m is not None:
                markers.append(m)
        self._markers = fresh
        return MarkerArray(markers=markers)
