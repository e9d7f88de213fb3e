"""Every service and the navigation action answer bad requests with success false and a reason;
no node dies."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CLIENT = Path(__file__).with_name('bad_client.py')
# Each refused case and what its message must say: the fault and the value at fault.
SAYS = {
    'plan/goal_wrong_dims': 'goal region has 1 dimensions but the model has 2 sensors',
    'plan/goal_empty': 'a box needs at least one dimension',
    'plan/goal_nan': 'box bound 0 is NaN',
    'plan/goal_lower_above_upper': 'box bound 0 has lower > upper: [9.0, 8.0]',
    'plan/goal_empty_at_infinity': 'box bound 0 is empty at infinity',
    'plan/start_nan': 'start configuration (nan, 1.0) has NaN or infinite values',
    'plan/start_infinite': 'start configuration (inf, 1.0) has NaN or infinite values',
    'plan/start_wrong_dims': 'start configuration has 1 values but the model has 2 sensors',
    'plan/cost_unknown': "got 'cheapest'",
    'classify/unknown_action': "unknown action 'fly'",
    'classify/wrong_dims': 'configuration must have 2 values',
    'classify/nan': 'NaN or infinite values: [nan, 1.0]',
    'classify/empty_action': "unknown action ''",
    'get_model/unknown_action': "unknown action 'fly'",
    'relearn/bad_repartitioning': "got 'partial'",
    'relearn/bad_boundary': "got 'wide'",
    'relearn/bad_consistency': "got 'lazy'",
    'relearn/unknown_action': "unknown action 'fly'",
    'reset/nan': "sensor 'x' must be finite, got nan",
    'reset/inside_obstacle': "overlaps obstacle 'A'",
    'reset/outside_room': 'is not inside the room',
    'reset/wrong_dims': 'configuration must have 2 (x, y) values',
    'execute/unknown_action': "unknown action 'fly'",
    'assist/no_request_open': 'no assistance request is open',
    'navigate/wrong_dims': 'goal region has 1 dimensions but the start configuration has 2',
    'navigate/lower_above_upper': 'box bound 0 has lower > upper',
    'navigate/nan': 'box bound 0 is NaN',
    'navigate/empty': 'a box needs at least one dimension',
}


def test_bad_requests_get_success_false_with_a_message_and_no_node_dies(ginko_up, ros_env):
    up = ginko_up('--no-record')
    out = subprocess.run([sys.executable, str(CLIENT), str(up.domain)], env=ros_env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    cases = [json.loads(line) for line in out.stdout.strip().splitlines()]
    messages = {c['case']: c['message'] for c in cases}
    assert set(messages) == set(SAYS) | {'plan/still_answers'}  # every case was tried
    assert len(cases) == len(SAYS) + 1  # once each
    for case in cases:
        if case['case'] == 'plan/still_answers':
            assert case['success'], case
            continue
        assert case['success'] is False, case
        assert SAYS[case['case']] in case['message'], case  # says what was wrong
    session = up.session()
    for name, node in session['nodes'].items():
        assert node['restarts'] == 0, (name, session['events'])
        os.kill(node['pid'], 0)  # still alive
    assert up.stop() == 0
