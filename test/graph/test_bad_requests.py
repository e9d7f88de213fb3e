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


def test_bad_requests_get_success_false_with_a_message_and_no_node_dies(ginko_up, ros_env):
    up = ginko_up('--no-record')
    out = subprocess.run([sys.executable, str(CLIENT), str(up.domain)], env=ros_env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    cases = [json.loads(line) for line in out.stdout.strip().splitlines()]
    assert len(cases) > 25
    for case in cases:
        if case['case'] == 'plan/still_answers':
            assert case['success'], case
            continue
        assert case['success'] is False, case
        assert len(case['message']) > 10, case
    messages = {c['case']: c['message'] for c in cases}
    assert 'one per sensor' in messages['plan/goal_wrong_dims']
    assert 'lower > upper' in messages['plan/goal_lower_above_upper']
    assert 'fly' in messages['classify/unknown_action']
    session = up.session()
    for name, node in session['nodes'].items():
        assert node['restarts'] == 0, (name, session['events'])
        os.kill(node['pid'], 0)  # still alive
    assert up.stop() == 0
