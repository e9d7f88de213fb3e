"""Each region's data_box: where its behaviour was actually seen (for optimistic planning)."""
from __future__ import annotations

import numpy as np
import pytest

from ginko_learner.box import Box
from ginko_learner.initial_model import initial_model_from_dict
from ginko_learner.memory import RegionMemory
from ginko_learner.regions import CharacteristicRegion

CORRIDOR = initial_model_from_dict({'sensors': ['x'],
                                    'actions': {'right': {'x': 1}, 'left': {'x': -1}}})


def corridor(n: int, seed: int) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Moving right is blocked at x >= 8; moving left always works."""
    rng = np.random.default_rng(seed)
    before = rng.uniform(0.0, 10.0, (n, 1))
    actions = ['right' if a else 'left' for a in rng.random(n) < 0.7]
    after = before.copy()
    for i, name in enumerate(actions):
        if name == 'left':
            after[i, 0] -= 0.1
        elif before[i, 0] < 8.0:
            after[i, 0] += 0.1
    return before, actions, after


def expected_box(memory: RegionMemory, region: CharacteristicRegion) -> Box | None:
    configs, _, behaviours = memory.data(region.action)
    seen = configs[region.box.contains_many(configs)
                   & np.all(behaviours == np.array(region.behaviour), axis=1)]
    if not len(seen):
        return None
    return Box(tuple(seen.min(axis=0)), tuple(seen.max(axis=0)))


def test_a_region_without_data_has_no_data_box():
    memory = RegionMemory(('x',), CORRIDOR)
    assert [r.data_box for r in memory.regions()] == [None, None]


@pytest.mark.parametrize('repartitioning', ['complete', 'incremental'])
@pytest.mark.parametrize('consistency', ['active', 'passive'])
def test_data_box_bounds_the_data_that_show_the_regions_behaviour(repartitioning, consistency):
    memory = RegionMemory(('x',), CORRIDOR, repartitioning=repartitioning,
                          consistency=consistency, passive_interval=25)
    before, actions, after = corridor(600, seed=3)
    for k, (b, a, q) in enumerate(zip(before, actions, after)):
        memory.observe(b, a, q)
        if k % 97 == 0 or k == len(actions) - 1:  # snapshots stay right as data arrive
            for region in memory.regions():
                assert region.data_box == expected_box(memory, region)
                if region.data_box is not None:
                    assert region.box.contains_box(region.data_box)
    blocked = [r for r in memory.regions('right') if r.behaviour == (0,)]
    assert blocked and all(r.data_box.lower[0] >= 7.5 for r in blocked)


def test_data_box_ignores_data_that_contradict_the_region():
    """An impure region's box of support: a datum against its behaviour does not widen it."""
    memory = RegionMemory(('x', 'y'), {'up': (0, 1)}, t_alpha=50.0)  # no split is significant
    for x in np.linspace(0.0, 1.0, 20):
        memory.observe((x, 4.0), 'up', (x, 4.0))  # blocked near x in [0, 1]
    memory.observe((9.0, 4.0), 'up', (9.0, 4.2))  # moves far away
    (region,) = memory.regions('up')
    assert region.behaviour == (0, 0) and region.data_count == 21
    assert region.data_box == Box((0.0, 4.0), (1.0, 4.0))


def test_data_box_survives_save_and_load(tmp_path):
    memory = RegionMemory(('x',), CORRIDOR)
    before, actions, after = corridor(300, seed=5)
    memory.observe_many(before, actions, after)
    for suffix in ('.npz', '.json'):
        memory.save(tmp_path / f'memory{suffix}')
        loaded = RegionMemory.load(tmp_path / f'memory{suffix}')
        assert [r.data_box for r in loaded.regions()] == [r.data_box for r in memory.regions()]


def test_region_messages_carry_the_data_box():
    from ginko_learner.conversions import region_from_msg, region_to_msg
    with_data = CharacteristicRegion('up', 3, Box((0.0, -1.0), (2.0, 1.0)), (0, 1),
                                     data_count=4, support=3, change_mean=(0.0, 0.2),
                                     change_std=(0.0, 0.0),
                                     data_box=Box((0.5, -0.5), (1.5, 0.5)))
    without = CharacteristicRegion('up', 4, Box.everything(2), (0, 1))
    msg = region_to_msg(with_data)
    assert list(msg.data_box.lower) == [0.5, -0.5] and list(msg.data_box.upper) == [1.5, 0.5]
    assert region_from_msg(msg) == with_data
    empty = region_to_msg(without)
    assert list(empty.data_box.lower) == [] and list(empty.data_box.upper) == []
    assert region_from_msg(empty) == without
