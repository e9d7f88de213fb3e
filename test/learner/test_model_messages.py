"""ModelMessages: the learner's model and marker messages, reused for unchanged regions, say
exactly what the plain conversions say."""
from __future__ import annotations

import dataclasses

from builtin_interfaces.msg import Time

from ginko_learner.box import Box
from ginko_learner.conversions import ModelMessages, region_markers, region_to_msg
from ginko_learner.regions import CharacteristicRegion

INF = float('inf')


def _regions() -> list[CharacteristicRegion]:
    return [
        CharacteristicRegion('move_right', 0, Box((-INF, -INF), (2.0, INF)), (1, 0),
                             data_count=5, support=5, change_mean=(0.2, 0.0),
                             change_std=(0.01, 0.0), data_box=Box((0.5, 0.5), (1.9, 3.0))),
        CharacteristicRegion('move_right', 1, Box((2.0, -INF), (INF, INF)), (0, 0),
                             data_count=2, support=2, change_mean=(0.0, 0.0),
                             change_std=(0.0, 0.0), data_box=Box((2.0, 1.0), (2.0, 1.2))),
        CharacteristicRegion('move_up', 2, Box((-INF, -INF), (INF, INF)), (0, 1)),
        CharacteristicRegion('probe', 3, Box((0.0,), (1.0,)), (1,)),  # 1-D: no marker
    ]


def _same_markers(cache: ModelMessages, regions, lower, upper, frame='world', sec=1):
    stamp = Time(sec=sec)
    got = cache.markers(regions, known_lower=lower, known_upper=upper, frame_id=frame,
                        stamp=stamp)
    want = region_markers(regions, known_lower=lower, known_upper=upper, frame_id=frame,
                          stamp=stamp)
    assert got == want
    return got


def test_region_messages_equal_the_plain_conversion_and_are_reused_while_unchanged():
    cache = ModelMessages()
    regions = _regions()
    first = cache.regions(regions)
    assert first == [region_to_msg(r) for r in regions]
    # one more datum in region 0: its message is new, the others are the same objects
    changed = [dataclasses.replace(regions[0], data_count=6, support=6)] + regions[1:]
    second = cache.regions(changed)
    assert second == [region_to_msg(r) for r in changed]
    assert second[0] is not first[0] and second[0].data_count == 6
    assert all(a is b for a, b in zip(first[1:], second[1:]))


def test_region_messages_forget_regions_no_longer_in_the_model():
    cache = ModelMessages()
    regions = _regions()
    first = cache.regions(regions)
    cache.regions(regions[:1])  # a repartition replaced the rest
    again = cache.regions(regions)
    assert again == first
    assert again[0] is first[0] and again[1] is not first[1]


def test_markers_equal_the_plain_conversion_through_changes_of_regions_bounds_and_frame():
    cache = ModelMessages()
    regions = _regions()
    first = _same_markers(cache, regions, (0.0, 0.0), (4.0, 4.0))
    assert len(first.markers) == 1 + 3  # DELETEALL, then one per 2-D region
    # new statistics only: the same marker objects, stamped anew
    stats = [dataclasses.replace(r, data_count=r.data_count + 1) for r in regions]
    second = _same_markers(cache, stats, (0.0, 0.0), (4.0, 4.0), sec=2)
    assert all(a is b for a, b in zip(first.markers[1:], second.markers[1:]))
    assert {m.header.stamp.sec for m in second.markers[1:]} == {2}
    # a region's box changed: only its marker is new
    moved = [dataclasses.replace(stats[0], box=Box((-INF, -INF), (2.5, INF)))] + stats[1:]
    third = _same_markers(cache, moved, (0.0, 0.0), (4.0, 4.0), sec=3)
    assert third.markers[1] is not second.markers[1]
    assert third.markers[2] is second.markers[2]
    # the known box grew (infinite sides are drawn to it) and the frame changed: all redrawn
    _same_markers(cache, moved, (-1.0, 0.0), (6.0, 4.0), sec=4)
    _same_markers(cache, moved, (-1.0, 0.0), (6.0, 4.0), frame='map', sec=5)
