"""RegionMemory: classification before learning, marking, repartitioning strategies, files."""
from __future__ import annotations

import json
import math
import pickle

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ginko_learner.memory import region_memory as memory_module
from ginko_learner.box import Box
from ginko_learner.errors import (DimensionMismatchError, InvalidDataError,
                                  InvalidParameterError, ModelFileError, UnknownActionError)
from ginko_learner.initial_model import initial_model_from_dict
from ginko_learner.memory import Observation, RegionMemory

COMBOS = [(r, c, b) for r in ('complete', 'incremental') for c in ('active', 'passive')
          for b in ('conservative', 'liberal')]
CORRIDOR = initial_model_from_dict({'sensors': ['x'],
                                    'actions': {'right': {'x': 1}, 'left': {'x': -1}}})


def corridor_steps(n: int, seed: int, wall: float = 8.0) -> tuple[np.ndarray, list[str],
                                                                   np.ndarray]:
    """A 1-D world: moving right is blocked at x >= wall, moving left always works."""
    rng = np.random.default_rng(seed)
    before = rng.uniform(0.0, 10.0, (n, 1))
    actions = ['right' if a else 'left' for a in rng.random(n) < 0.7]
    after = before.copy()
    for i, name in enumerate(actions):
        if name == 'left':
            after[i, 0] -= 0.1
        elif before[i, 0] < wall:
            after[i, 0] += 0.1
    return before, actions, after


def feed(memory: RegionMemory, before: np.ndarray, actions: list[str],
         after: np.ndarray) -> list[Observation]:
    return [memory.observe(b, a, q) for b, a, q in zip(before, actions, after)]


def test_datum_is_classified_by_its_region_before_it_is_learned_from():
    memory = RegionMemory(('x',), CORRIDOR, consistency='passive')
    first = memory.observe((9.0,), 'right', (9.0,))
    assert first.predicted == (1,) and first.observed == (0,)
    assert first.misclassified and not first.repartitioned
    assert first.step == 0 and first.action == 'right'
    region = memory.classify('right', (9.0,))
    assert region.id == first.region_id
    assert region.marked_incorrect and region.behaviour == (1,)
    assert memory.misclassifications == 1 and memory.experiences == 1


def test_consistent_datum_is_not_a_misclassification_and_does_not_change_the_version():
    memory = RegionMemory(('x',), CORRIDOR)
    version = memory.version
    obs = memory.observe((1.0,), 'right', (1.1,))
    assert not obs.misclassified
    assert memory.version == version
    assert memory.classify('right', (1.0,)).data_count == 1


@pytest.mark.parametrize('repartitioning, consistency, boundary', COMBOS)
def test_every_strategy_combination_learns_the_corridor_wall(repartitioning, consistency,
                                                             boundary):
    memory = RegionMemory(('x',), CORRIDOR, repartitioning=repartitioning,
                          consistency=consistency, boundary=boundary, passive_interval=50)
    feed(memory, *corridor_steps(600, seed=1))
    memory.repartition()
    assert memory.classify('right', (2.0,)).behaviour == (1,)
    assert memory.classify('right', (9.5,)).behaviour == (0,)
    assert memory.classify('left', (9.5,)).behaviour == (-1,)
    assert not any(r.marked_incorrect for r in memory.regions())
    wall = min(r.box.lower[0] for r in memory.regions('right') if r.behaviour == (0,))
    assert 7.8 < wall < 8.2
    for x in np.linspace(8.2, 20.0, 50):
        assert memory.classify('right', (x,)).behaviour == (0,)
    assert memory.repartitions > 0


def test_conservative_and_liberal_memories_place_the_wall_on_either_side_of_the_gap():
    data = corridor_steps(600, seed=2)
    before = data[0][:, 0]
    right = np.array(data[1]) == 'right'
    last_free = before[right & (before < 8.0)].max()
    first_blocked = before[right & (before >= 8.0)].min()
    for boundary, expected in (('conservative', float(np.nextafter(last_free, math.inf))),
                               ('liberal', first_blocked)):
        memory = RegionMemory(('x',), CORRIDOR, boundary=boundary)
        feed(memory, *data)
        wall = [r for r in memory.regions('right') if r.behaviour == (0,)][0]
        assert wall.box.lower[0] == expected


def test_active_consistency_repartitions_at_the_misclassification():
    memory = RegionMemory(('x',), CORRIDOR, consistency='active')
    obs = memory.observe((9.0,), 'right', (9.0,))
    assert obs.repartitioned
    region = memory.classify('right', (9.0,))
    # One datum: no significant split, so the region takes its majority behaviour, unmarked.
    assert region.behaviour == (0,) and not region.marked_incorrect
    assert memory.repartitions == 1


def test_passive_consistency_defers_repartitioning_to_the_interval():
    memory = RegionMemory(('x',), CORRIDOR, consistency='passive', passive_interval=10)
    observations = [memory.observe((9.0,), 'right', (9.0,)) for _ in range(10)]
    assert [o.repartitioned for o in observations] == [False] * 9 + [True]
    assert all(o.predicted == (1,) for o in observations)
    assert memory.classify('right', (9.0,)).behaviour == (0,)


def test_region_without_significant_split_keeps_majority_behaviour_and_is_unmarked():
    memory = RegionMemory(('x',), CORRIDOR, consistency='passive', passive_interval=10**6)
    for x in np.linspace(0.0, 1.0, 10):
        memory.observe((x,), 'right', (x + 0.1,))
    for x in (0.3, 0.6):
        memory.observe((x,), 'right', (x,))
    assert memory.repartition('right') == 1
    (region,) = memory.regions('right')
    assert region.behaviour == (1,) and not region.marked_incorrect
    assert region.data_count == 12 and region.support == 10


def test_incremental_repartition_touches_only_marked_regions(monkeypatch):
    memory = RegionMemory(('x',), CORRIDOR, consistency='passive', passive_interval=10**6)
    feed(memory, *corridor_steps(800, seed=3))
    memory.repartition()
    before = {r.id: r for r in memory.regions('right')}
    assert len(before) >= 2
    free = memory.classify('right', (1.0,))
    memory.observe((1.0,), 'right', (1.0,))  # a surprise in the free region only
    marked = [r for r in memory.regions() if r.marked_incorrect]
    assert [r.id for r in marked] == [free.id]
    sizes = []
    real_fit = memory_module.fit_pls

    def spy(X, y, **kwargs):
        sizes.append(len(X))
        return real_fit(X, y, **kwargs)

    monkeypatch.setattr(memory_module, 'fit_pls', spy)
    assert memory.repartition() == 1
    assert sizes == [free.data_count + 1]  # only that region's data, not all of the action's
    after = {r.id: r for r in memory.regions('right')}
    for rid, region in before.items():
        if rid != free.id:
            assert after[rid] == region
    assert all(r == memory.classify('left', r.box.center()) for r in memory.regions('left'))


def test_complete_repartition_refits_all_of_the_actions_data(monkeypatch):
    memory = RegionMemory(('x',), CORRIDOR, repartitioning='complete', consistency='passive',
                          passive_interval=10**6)
    data = corridor_steps(300, seed=4)
    feed(memory, *data)
    sizes = []
    real_fit = memory_module.fit_pls

    def spy(X, y, **kwargs):
        sizes.append(len(X))
        return real_fit(X, y, **kwargs)

    monkeypatch.setattr(memory_module, 'fit_pls', spy)
    memory.repartition()
    assert sizes == [data[1].count('right')]  # 'left' was never wrong: not refitted


def test_repartition_all_regions_relearns_with_another_boundary():
    memory = RegionMemory(('x',), CORRIDOR, repartitioning='complete', boundary='conservative')
    feed(memory, *corridor_steps(600, seed=5))
    wall = [r for r in memory.regions('right') if r.behaviour == (0,)][0]
    memory.repartition('right', repartitioning='complete', boundary='liberal', all_regions=True)
    relearned = [r for r in memory.regions('right') if r.behaviour == (0,)][0]
    assert relearned.box.lower[0] > wall.box.lower[0]
    assert memory.boundary == 'conservative'


def test_regions_carry_mean_and_spread_of_each_sensors_change():
    memory = RegionMemory(('x',), CORRIDOR)
    before, actions, after = corridor_steps(400, seed=6)
    feed(memory, before, actions, after)
    for region in memory.regions():
        rows = [i for i, (b, a) in enumerate(zip(before, actions))
                if a == region.action and region.box.contains(b)]
        change = (after - before)[rows]
        assert region.data_count == len(rows)
        assert region.change_mean == pytest.approx(tuple(change.mean(axis=0)))
        assert region.change_std == pytest.approx(tuple(change.std(axis=0)), abs=1e-12)


def test_known_extremes_are_the_outer_rectangle_of_all_readings():
    memory = RegionMemory(('x', 'y'), {'move': (1, 0)})
    assert memory.known_lower is None and memory.known_box() is None
    memory.observe((0.0, 5.0), 'move', (0.2, 5.0))
    memory.observe((-1.0, 2.0), 'move', (-0.8, 2.0))
    assert memory.known_lower == (-1.0, 2.0)
    assert memory.known_upper == (0.2, 5.0)
    assert memory.known_box() == Box((-1.0, 2.0), (0.2, 5.0))


def test_version_increments_on_every_model_change():
    memory = RegionMemory(('x',), CORRIDOR, consistency='passive', passive_interval=10**6)
    v0 = memory.version
    memory.observe((9.0,), 'right', (9.0,))
    assert memory.version == v0 + 1  # marked
    memory.observe((9.1,), 'right', (9.1,))
    assert memory.version == v0 + 1  # already marked: no change for the planner
    memory.repartition()
    assert memory.version == v0 + 2


@pytest.mark.parametrize('repartitioning, consistency, boundary', COMBOS)
def test_observe_many_gives_exactly_what_observe_in_a_loop_gives(repartitioning, consistency,
                                                                  boundary):
    kwargs = dict(repartitioning=repartitioning, consistency=consistency, boundary=boundary,
                  passive_interval=37)
    one, many = RegionMemory(('x',), CORRIDOR, **kwargs), RegionMemory(('x',), CORRIDOR, **kwargs)
    before, actions, after = corridor_steps(900, seed=7)
    looped = feed(one, before, actions, after)
    batched = (many.observe_many(before[:500], actions[:500], after[:500])
               + many.observe_many(before[500:], actions[500:], after[500:]))
    assert batched == looped
    assert many.to_dict() == one.to_dict()
    assert many.model() == one.model()


@pytest.mark.parametrize('suffix', ['.json', '.npz'])
@pytest.mark.parametrize('repartitioning, consistency, boundary', COMBOS[::3])
def test_save_and_load_round_trip_is_lossless_now_and_in_future(tmp_path, suffix,
                                                                repartitioning, consistency,
                                                                boundary):
    memory = RegionMemory(('x',), CORRIDOR, repartitioning=repartitioning,
                          consistency=consistency, boundary=boundary, passive_interval=30,
                          dead_band=0.01)
    before, actions, after = corridor_steps(700, seed=8)
    feed(memory, before[:400], actions[:400], after[:400])
    path = tmp_path / f'memory{suffix}'
    memory.save(path)
    loaded = RegionMemory.load(path)
    assert loaded.model() == memory.model()
    assert loaded.to_dict() == memory.to_dict()
    for counter in ('experiences', 'misclassifications', 'repartitions', 'version'):
        assert getattr(loaded, counter) == getattr(memory, counter)
    assert loaded.known_lower == memory.known_lower
    assert (feed(loaded, before[400:], actions[400:], after[400:])
            == feed(memory, before[400:], actions[400:], after[400:]))
    assert loaded.to_dict() == memory.to_dict()


def test_from_dict_accepts_a_json_round_trip_of_to_dict():
    memory = RegionMemory(('x',), CORRIDOR)
    feed(memory, *corridor_steps(200, seed=9))
    copy = RegionMemory.from_dict(json.loads(json.dumps(memory.to_dict())))
    assert copy.model() == memory.model()


def _hostile_dicts() -> list[object]:
    memory = RegionMemory(('x',), CORRIDOR)
    feed(memory, *corridor_steps(300, seed=10))
    good = memory.to_dict()
    cases: list[object] = [[], 'memory', {'actions': 'no'}]

    def mutate(fn):
        d = json.loads(json.dumps(good))
        fn(d)
        cases.append(d)

    mutate(lambda d: d.update(format='pickle'))
    mutate(lambda d: d.update(format_version=99))
    mutate(lambda d: d['actions'][0]['tree']['left'].__setitem__(0, 0))  # a cycle
    mutate(lambda d: d['actions'][0]['tree']['feature'].__setitem__(0, 5))
    mutate(lambda d: d['actions'][0]['labels'].__setitem__(0, 99))
    mutate(lambda d: d['actions'][0]['configs'].__setitem__(0, ['x']))
    mutate(lambda d: d['actions'][0]['configs'].pop())
    mutate(lambda d: d['actions'][0]['regions'].pop())
    mutate(lambda d: d['actions'][0]['behaviours'].__setitem__(0, [7]))
    mutate(lambda d: d['parameters'].update(repartitioning='sometimes'))
    mutate(lambda d: d['counters'].update(experiences=-1))
    mutate(lambda d: d['counters'].update(experiences=3))
    mutate(lambda d: d.pop('sensor_names'))
    mutate(lambda d: d['actions'][1].update(name=d['actions'][0]['name']))
    return cases


@pytest.mark.parametrize('case', range(len(_hostile_dicts())))
def test_malformed_memory_dict_raises_model_file_error(case):
    with pytest.raises(ModelFileError):
        RegionMemory.from_dict(_hostile_dicts()[case])  # type: ignore[arg-type]


class _Exploit:
    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, 'w'))


def test_hostile_files_raise_model_file_error_and_never_run_code(tmp_path):
    marker = tmp_path / 'pwned'
    pickled = tmp_path / 'memory.pkl'
    pickled.write_bytes(pickle.dumps(_Exploit(str(marker))))
    npz_with_pickle = tmp_path / 'memory.npz'
    np.savez(npz_with_pickle, meta=np.array([_Exploit(str(marker))], dtype=object))
    truncated = tmp_path / 'truncated.json'
    good = tmp_path / 'good.json'
    memory = RegionMemory(('x',), CORRIDOR)
    feed(memory, *corridor_steps(100, seed=11))
    memory.save(good)
    truncated.write_text(good.read_text()[:200])
    nested = tmp_path / 'nested.json'
    nested.write_text('[' * 100000 + ']' * 100000)
    nan = tmp_path / 'nan.json'
    nan.write_text(good.read_text().replace('"known_lower": [', '"known_lower": [NaN, ', 1))
    garbage = tmp_path / 'garbage.npz'
    garbage.write_bytes(b'PK\x03\x04' + b'\x00' * 64)
    for path in (pickled, npz_with_pickle, truncated, nested, nan, garbage,
                 tmp_path / 'missing.json'):
        with pytest.raises(ModelFileError):
            RegionMemory.load(path)
    assert not marker.exists()


def test_unknown_action_raises_unknown_action_error():
    memory = RegionMemory(('x',), CORRIDOR)
    with pytest.raises(UnknownActionError):
        memory.observe((0.0,), 'jump', (0.0,))
    with pytest.raises(UnknownActionError):
        memory.classify('jump', (0.0,))
    with pytest.raises(UnknownActionError):
        memory.regions('jump')
    with pytest.raises(UnknownActionError):
        memory.repartition('jump')
    with pytest.raises(UnknownActionError):
        memory.observe_many(np.zeros((2, 1)), ['right', 'jump'], np.zeros((2, 1)))
    assert memory.experiences == 0


def test_wrong_dimensions_raise_dimension_mismatch_error():
    memory = RegionMemory(('x', 'y'), {'move': (1, 0)})
    with pytest.raises(DimensionMismatchError):
        memory.observe((0.0,), 'move', (0.0,))
    with pytest.raises(DimensionMismatchError):
        memory.observe((0.0, 0.0), 'move', (0.0, 0.0, 0.0))
    with pytest.raises(DimensionMismatchError):
        memory.classify('move', np.zeros((1, 2)))
    with pytest.raises(DimensionMismatchError):
        memory.observe_many(np.zeros((3, 2)), 'move', np.zeros((3, 3)))
    with pytest.raises(DimensionMismatchError):
        memory.observe_many(np.zeros((3, 2)), ['move'] * 2, np.zeros((3, 2)))
    with pytest.raises(DimensionMismatchError):
        RegionMemory(('x', 'y'), {'move': (1,)})
    with pytest.raises(DimensionMismatchError):
        RegionMemory(('x', 'y', 'z'), CORRIDOR)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_readings_raise_invalid_data_error_and_learn_nothing(bad):
    memory = RegionMemory(('x',), CORRIDOR)
    with pytest.raises(InvalidDataError):
        memory.observe((bad,), 'right', (0.0,))
    with pytest.raises(InvalidDataError):
        memory.observe((0.0,), 'right', (bad,))
    with pytest.raises(InvalidDataError):
        memory.observe_many(np.array([[0.0], [bad]]), 'right', np.zeros((2, 1)))
    with pytest.raises(InvalidDataError):
        memory.observe(('a',), 'right', (0.0,))
    assert memory.experiences == 0 and memory.regions('right')[0].data_count == 0


@pytest.mark.parametrize('kwargs', [
    {'repartitioning': 'partial'}, {'consistency': 'lazy'}, {'boundary': 'middle'},
    {'passive_interval': 0}, {'passive_interval': 2.5}, {'dead_band': float('nan')},
    {'t_alpha': -2.0}, {'min_samples_leaf': 0}, {'max_depth': -1}, {'alpha': 2.0},
])
def test_bad_parameters_raise_invalid_parameter_error(kwargs):
    with pytest.raises(InvalidParameterError):
        RegionMemory(('x',), CORRIDOR, **kwargs)


def test_bad_strategy_names_in_calls_raise_invalid_parameter_error():
    memory = RegionMemory(('x',), CORRIDOR)
    with pytest.raises(InvalidParameterError):
        memory.repartition(repartitioning='sometimes')
    with pytest.raises(InvalidParameterError):
        memory.repartition(boundary='wide')
    with pytest.raises(InvalidParameterError):
        memory.configure(consistency='eventually')
    with pytest.raises(InvalidParameterError):
        RegionMemory((), CORRIDOR)
    with pytest.raises(InvalidParameterError):
        RegionMemory(('x', 'x'), {'right': (1, 0)})


def test_configure_switches_strategy_and_keeps_what_was_learned():
    memory = RegionMemory(('x',), CORRIDOR, consistency='passive', passive_interval=10**6)
    feed(memory, *corridor_steps(300, seed=12))
    model = memory.model()
    memory.configure(consistency='active', repartitioning='complete')
    assert memory.consistency == 'active' and memory.repartitioning == 'complete'
    assert memory.model() == model


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(COMBOS))
def test_regions_partition_space_and_every_datum_is_in_its_region(seed, combo):
    repartitioning, consistency, boundary = combo
    memory = RegionMemory(('x', 'y'), {'move': (1, 0)}, repartitioning=repartitioning,
                          consistency=consistency, boundary=boundary, passive_interval=25)
    rng = np.random.default_rng(seed)
    before = rng.uniform(0, 10, (300, 2))
    blocked = (before[:, 0] > 6) | (before[:, 1] > 7)
    after = before + np.where(blocked[:, None], 0.0, [[0.2, 0.0]])
    memory.observe_many(before, 'move', after)
    regions = memory.regions('move')
    assert sum(r.data_count for r in regions) == 300
    probes = rng.uniform(-5, 15, (200, 2))
    for p in probes:
        containing = [r for r in regions if r.box.contains(p)]
        assert containing == [memory.classify('move', p)]
