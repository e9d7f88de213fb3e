"""Plans from unseen starts and goals beyond everything seen (#21 item 8, #17 item 7)."""
from __future__ import annotations

import math

from ginko_planner.extremes import goal_note, goal_outside_seen, outside_seen, start_note

SEEN = ([0.5, 0.5], [9.5, 9.5])


def test_a_start_beyond_either_extreme_is_named_per_sensor():
    assert outside_seen([-1.0, 12.0], *SEEN, ['x', 'y']) == 'x -1 < 0.5, y 12 > 9.5'
    assert outside_seen([0.5, 9.5], *SEEN, ['x', 'y']) == ''  # the extremes are seen


def test_nothing_seen_yet_or_other_sensors_say_nothing():
    assert outside_seen([12.0, 1.0], [], [], ['x', 'y']) == ''
    assert outside_seen([12.0, 1.0, 0.0], *SEEN, ['x', 'y']) == ''


def test_unnamed_sensors_are_numbered():
    assert outside_seen([12.0, 1.0], *SEEN, []) == 'sensor 0 12 > 9.5'


def test_the_start_note_says_the_bounds_there_are_extrapolated():
    assert start_note([12.0, 1.0], *SEEN, ['x', 'y']) == (
        'the start lies outside the sensor extremes seen so far (x 12 > 9.5): the region '
        'bounds there are extrapolated')
    assert start_note([1.0, 1.0], *SEEN, ['x', 'y']) == ''


def test_a_goal_overlapping_the_seen_extremes_is_not_unseen():
    assert goal_outside_seen([9.0, 9.0], [20.0, 20.0], *SEEN, ['x', 'y']) == ''
    assert goal_outside_seen([-math.inf, 30.0], [math.inf, 31.0], *SEEN, ['x', 'y']) == \
        'y [30, 31] > 9.5'


def test_the_goal_note_states_the_budget():
    assert goal_note([20.0, -5.0], [21.0, 5.0], *SEEN, ['x', 'y'], 500) == (
        'the goal lies outside every configuration seen so far (x [20, 21] > 9.5): accepted '
        'with a step budget of 500')
    assert goal_note([8.0, 8.0], [9.5, 9.5], *SEEN, ['x', 'y'], 500) == ''
