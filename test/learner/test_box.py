"""Box: its checks, and Box.of_floats, the planner's fast constructor, checking the same."""
from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ginko_learner.box import Box
from ginko_learner.errors import InvalidBoxError

BOUND = st.sampled_from((-math.inf, -1.0, -0.0, 0.0, 0.5, 1.0, math.inf, math.nan)) | \
    st.floats(allow_nan=True, allow_infinity=True)


def _outcome(make, lower, upper):
    try:
        box = make(lower, upper)
    except InvalidBoxError as err:
        return 'error', str(err)
    return 'box', box.lower, box.upper


@settings(max_examples=500, deadline=None)
@given(st.lists(BOUND, max_size=3), st.lists(BOUND, max_size=3))
def test_of_floats_checks_and_builds_as_the_constructor(lower, upper):
    lower, upper = tuple(lower), tuple(upper)
    fast = _outcome(Box.of_floats, lower, upper)
    slow = _outcome(Box, lower, upper)
    assert repr(fast) == repr(slow)  # repr: NaN and -0.0 compare as they print
    valid = bool(lower) and len(lower) == len(upper) and all(
        lo <= hi and lo != math.inf and hi != -math.inf for lo, hi in zip(lower, upper))
    assert (slow[0] == 'box') == valid


@pytest.mark.parametrize('lower, upper, message', [
    ((math.nan,), (1.0,), 'is NaN'), ((2.0,), (1.0,), 'lower > upper'),
    ((math.inf,), (math.inf,), 'empty at infinity'),
    ((-math.inf,), (-math.inf,), 'empty at infinity'), ((0.0,), (1.0, 2.0), 'different lengths'),
    ((), (), 'at least one dimension')])
def test_bad_bounds_are_refused_saying_which(lower, upper, message):
    for make in (Box, Box.of_floats):
        with pytest.raises(InvalidBoxError, match=message):
            make(lower, upper)


def test_the_constructor_converts_numbers_to_floats():
    box = Box((0, 1), (True, 2))
    assert box.lower == (0.0, 1.0) and box.upper == (1.0, 2.0)
    assert all(type(v) is float for v in box.lower + box.upper)
    assert Box.of_floats((0.0, 1.0), (1.0, 2.0)) == box
