"""Qualitative behaviour: the sign of each sensor's change, noise inside the dead band as 0."""
from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ginko_learner.behaviour import qualitative_behaviour, qualitative_behaviours
from ginko_learner.errors import DimensionMismatchError, InvalidDataError, InvalidParameterError


def test_move_right_reads_as_x_increasing_y_constant():
    assert qualitative_behaviour((1.0, 2.0), (1.2, 2.0), 1e-6) == (1, 0)


def test_blocked_move_reads_as_all_constant():
    assert qualitative_behaviour((2.7, 3.0), (2.7, 3.0), 1e-6) == (0, 0)


def test_change_equal_to_dead_band_reads_as_constant():
    assert qualitative_behaviour((0.0,), (0.5,), 0.5) == (0,)
    assert qualitative_behaviour((0.0,), (0.5000001,), 0.5) == (1,)


def test_per_sensor_dead_band_applies_to_its_own_sensor():
    assert qualitative_behaviour((0.0, 0.0), (0.05, -0.05), (0.1, 0.01)) == (0, -1)


def test_behaviour_entries_are_python_ints():
    assert all(type(v) is int for v in qualitative_behaviour((0.0, 1.0), (1.0, 0.0)))


finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 5).flatmap(lambda d: st.tuples(
    st.lists(st.tuples(st.lists(finite, min_size=d, max_size=d),
                       st.lists(finite, min_size=d, max_size=d)), min_size=1, max_size=20),
    st.floats(0, 10))))
def test_vectorised_behaviours_equal_the_scalar_ones(case):
    pairs, band = case
    before = np.array([p[0] for p in pairs])
    after = np.array([p[1] for p in pairs])
    out = qualitative_behaviours(before, after, band)
    assert out.dtype == np.int8
    assert out.shape == before.shape
    for row, b, a in zip(out, before, after):
        assert tuple(int(v) for v in row) == qualitative_behaviour(b, a, band)


def test_vectorised_behaviours_accept_empty_batches():
    assert qualitative_behaviours(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0, 2)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_readings_raise_invalid_data(bad):
    with pytest.raises(InvalidDataError):
        qualitative_behaviour((0.0, bad), (0.0, 0.0))
    with pytest.raises(InvalidDataError):
        qualitative_behaviours(np.zeros((2, 2)), np.array([[0.0, 0.0], [bad, 0.0]]))


def test_mismatched_dimensions_raise_dimension_mismatch():
    with pytest.raises(DimensionMismatchError):
        qualitative_behaviour((0.0, 0.0), (0.0,))
    with pytest.raises(DimensionMismatchError):
        qualitative_behaviours(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(DimensionMismatchError):
        qualitative_behaviour((0.0, 0.0), (1.0, 1.0), (0.1, 0.1, 0.1))


def test_negative_or_nan_dead_band_raises_invalid_parameter():
    with pytest.raises(InvalidParameterError):
        qualitative_behaviour((0.0,), (1.0,), -0.1)
    with pytest.raises(InvalidParameterError):
        qualitative_behaviours(np.zeros((1, 2)), np.ones((1, 2)), (0.1, math.nan))


def test_non_numeric_or_wrongly_shaped_input_raises_invalid_data():
    with pytest.raises(InvalidDataError):
        qualitative_behaviour(('a', 'b'), (0.0, 0.0))
    with pytest.raises(InvalidDataError):
        qualitative_behaviours(np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidDataError):
        qualitative_behaviour((), ())
