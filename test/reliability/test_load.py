"""50 /ginko/plan clients at once (one node per thread, each spinning its own executor), 40
valid requests each: every request is answered with a plan and the planner is the same process
at the end.

The clients keep a deep response history (``--depth 1000``): with Fast DDS every client of a
service receives every answer and picks out its own when it takes them, so 50 busy clients
with rclpy's services default (KEEP_LAST 10) lose answers in their own histories whatever the
server does (see load_client.py). The planner's side is what this test holds to account.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import processes

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CLIENT = Path(__file__).with_name('load_client.py')
CLIENTS = 50
REQUESTS = 40


def test_fifty_concurrent_clients_are_all_answered(ginko_up, ros_env):
    up = ginko_up('--no-record')
    pid = processes.node_pid(up, 'ginko_planner')
    started = time.monotonic()
    out = subprocess.run(
        [sys.executable, str(CLIENT), str(up.domain), '--clients', str(CLIENTS),
         '--requests', str(REQUESTS), '--seed', '3', '--timeout', '60', '--depth', '1000'],
        env=ros_env, capture_output=True, text=True, timeout=600)
    seconds = time.monotonic() - started
    assert out.returncode == 0, out.stderr[-3000:]
    result = json.loads(out.stdout.strip().splitlines()[-1])
    totals = {k: result[k] for k in ('sent', 'answered', 'success', 'lost', 'seconds',
                                     'max_latency')}
    print(f'load: {totals}; {seconds:.1f} s in all')

    assert not result['errors'], result['errors']
    assert result['sent'] == CLIENTS * REQUESTS, totals
    assert result['lost'] == 0, result['problems']
    assert result['answered'] == CLIENTS * REQUESTS, totals
    assert result['success'] == CLIENTS * REQUESTS, result['problems']
    for i, client in result['per_client'].items():
        assert client['success'] == REQUESTS, (i, client)

    processes.planner_survived(up, pid)
