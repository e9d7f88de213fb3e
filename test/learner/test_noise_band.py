"""The noise band found from data: synthetic noise of known sigma, and the memory settling it."""
import math

import numpy as np
import pytest

from ginko_learner.errors import DimensionMismatchError, InvalidDataError, InvalidParameterError
from ginko_learner.memory import RegionMemory
from ginko_learner.noise_band import (
    BAND_SIGMAS, MIN_BAND, WARMUP_STEPS, estimate_noise, requested_band)
from ginko_learner.parameters import LearnerParameters


def _steps(rng, n, unchanged, step=0.2):
    """Changes of one sensor: 0 in a share ``unchanged`` of steps, else +-step shortened."""
    moving = rng.random(n) >= unchanged
    size = step * rng.uniform(0.5, 1.0, n) * rng.choice([-1.0, 1.0], n)
    return np.where(moving, size, 0.0)


@pytest.mark.parametrize('sigma', [0.001, 0.005, 0.01, 0.02])
@pytest.mark.parametrize('unchanged', [0.2, 0.5, 0.9])
def test_estimate_finds_the_sigma_of_synthetic_noise_within_10_percent(sigma, unchanged):
    rng = np.random.default_rng(int(sigma * 1e4) + int(unchanged * 10))
    d = _steps(rng, 2000, unchanged) + rng.normal(0.0, sigma, 2000)
    found = estimate_noise(d[:, None])
    assert abs(found.sigma[0] - sigma) <= 0.1 * sigma
    assert found.band[0] == pytest.approx(BAND_SIGMAS * found.sigma[0])
    assert abs(found.unchanged[0] - unchanged) <= 0.05


def test_estimate_is_per_sensor():
    rng = np.random.default_rng(3)
    d = np.column_stack([_steps(rng, 1000, 0.5) + rng.normal(0.0, 0.01, 1000),
                         _steps(rng, 1000, 0.5) + rng.normal(0.0, 0.003, 1000)])
    found = estimate_noise(d)
    assert found.samples == 1000
    assert found.sigma[0] == pytest.approx(0.01, rel=0.1)
    assert found.sigma[1] == pytest.approx(0.003, rel=0.1)


def test_noise_free_sensor_gets_the_smallest_band():
    rng = np.random.default_rng(4)
    d = _steps(rng, 500, 0.5)
    found = estimate_noise(d[:, None])
    assert found.sigma == (0.0,) and found.band == (MIN_BAND,)


def test_rounding_below_the_smallest_band_keeps_the_smallest_band():
    rng = np.random.default_rng(5)
    d = _steps(rng, 500, 0.5) + rng.normal(0.0, 1e-12, 500)
    assert estimate_noise(d[:, None]).band == (MIN_BAND,)


def test_too_few_changes_give_the_smallest_band():
    assert estimate_noise(np.full((5, 2), 0.1)).band == (MIN_BAND, MIN_BAND)


@pytest.mark.parametrize('bad', [np.zeros(5), np.zeros((5, 0)), [[math.nan, 0.0]], [['a']]])
def test_estimate_refuses_what_is_not_finite_changes(bad):
    with pytest.raises(InvalidDataError):
        estimate_noise(bad)


def test_requested_band_marks_negative_entries_automatic():
    band, auto = requested_band((-1.0, 0.05), 2)
    assert band.tolist() == [MIN_BAND, 0.05] and auto.tolist() == [True, False]
    with pytest.raises(InvalidParameterError):
        requested_band(math.nan, 2)
    with pytest.raises(DimensionMismatchError):
        requested_band((0.1, 0.1, 0.1), 2)


def _noisy_walk(rng, n, sigma):
    """A robot on a line in 2-D: moves along x or y by 0.2 per step, readings with noise."""
    true = np.zeros((n + 1, 2))
    actions = rng.choice(['right', 'up'], n)
    for k, a in enumerate(actions):
        true[k + 1] = true[k] + ((0.2, 0.0) if a == 'right' else (0.0, 0.2))
    read = true + rng.normal(0.0, sigma, true.shape)
    return read[:-1], list(actions), read[1:]


def test_memory_settles_the_band_after_the_warmup_and_relearns_the_noise_away():
    rng = np.random.default_rng(6)
    before, actions, after = _noisy_walk(rng, 600, 0.01)
    memory = RegionMemory(('x', 'y'), {'right': (1, 0), 'up': (0, 1)}, dead_band=-1.0)
    assert memory.dead_band_pending and memory.dead_band == (MIN_BAND, MIN_BAND)
    for k in range(WARMUP_STEPS - 1):
        memory.observe(before[k], actions[k], after[k])
    assert memory.dead_band_pending and memory.noise_estimate is None
    memory.observe(before[WARMUP_STEPS - 1], actions[WARMUP_STEPS - 1],
                   after[WARMUP_STEPS - 1])
    assert not memory.dead_band_pending
    sigma = memory.noise_estimate.sigma
    assert sigma == pytest.approx((0.01 * math.sqrt(2.0),) * 2, rel=0.15)
    assert memory.dead_band == memory.noise_estimate.band
    assert memory.requested_dead_band == (-1.0, -1.0)
    wrong_before = memory.misclassifications
    for k in range(WARMUP_STEPS, 600):
        memory.observe(before[k], actions[k], after[k])
    assert memory.misclassifications - wrong_before <= 2  # noise past 3.5 sigma: ~0.05 %
    assert memory.n_regions() == 2


def test_observe_many_settles_at_the_same_step_as_observe():
    rng = np.random.default_rng(7)
    before, actions, after = _noisy_walk(rng, 500, 0.01)
    one = RegionMemory(('x', 'y'), {'right': (1, 0), 'up': (0, 1)}, dead_band=-1.0)
    seen_one = [one.observe(b, a, c) for b, a, c in zip(before, actions, after)]
    many = RegionMemory(('x', 'y'), {'right': (1, 0), 'up': (0, 1)}, dead_band=-1.0)
    seen_many = many.observe_many(before[:150], actions[:150], after[:150])
    seen_many += many.observe_many(before[150:], actions[150:], after[150:])
    assert seen_many == seen_one
    assert many.dead_band == one.dead_band and many.version == one.version
    assert many.to_dict() == one.to_dict()


def test_a_set_dead_band_overrides_and_is_never_changed():
    rng = np.random.default_rng(8)
    before, actions, after = _noisy_walk(rng, 300, 0.01)
    memory = RegionMemory(('x', 'y'), {'right': (1, 0), 'up': (0, 1)}, dead_band=(-1.0, 0.05))
    memory.observe_many(before, actions, after)
    assert memory.dead_band[1] == 0.05
    assert memory.dead_band[0] == pytest.approx(BAND_SIGMAS * 0.01 * math.sqrt(2.0), rel=0.15)


def test_a_pending_band_is_saved_as_asked_and_a_settled_one_as_found():
    rng = np.random.default_rng(9)
    before, actions, after = _noisy_walk(rng, 300, 0.01)
    memory = RegionMemory(('x', 'y'), {'right': (1, 0), 'up': (0, 1)}, dead_band=-1.0)
    memory.observe_many(before[:100], actions[:100], after[:100])
    loaded = RegionMemory.from_dict(memory.to_dict())
    assert loaded.dead_band_pending
    memory.observe_many(before[100:], actions[100:], after[100:])
    loaded.observe_many(before[100:], actions[100:], after[100:])
    assert loaded.to_dict() == memory.to_dict()
    again = RegionMemory.from_dict(memory.to_dict())
    assert not again.dead_band_pending and again.dead_band == memory.dead_band


def test_noise_free_data_keep_the_old_fixed_band_and_the_same_model():
    rng = np.random.default_rng(10)
    before, actions, after = _noisy_walk(rng, 400, 0.0)
    auto = RegionMemory(('x', 'y'), {'right': (1, 0), 'up': (0, 1)})
    fixed = RegionMemory(('x', 'y'), {'right': (1, 0), 'up': (0, 1)}, dead_band=1e-6)
    assert [auto.observe(*e) for e in zip(before, actions, after)] == \
        [fixed.observe(*e) for e in zip(before, actions, after)]
    assert auto.dead_band == fixed.dead_band == (1e-6, 1e-6)


def test_learner_parameters_take_negative_dead_band_as_found_from_data():
    assert LearnerParameters().dead_band == -1.0
    assert LearnerParameters(dead_band=-3.0).dead_band == -1.0
    assert LearnerParameters(dead_band=[0.1, -2.0]).dead_band == (0.1, -1.0)
