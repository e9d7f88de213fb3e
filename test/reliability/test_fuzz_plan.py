"""10,000 random /ginko/plan requests, most of them malformed, eight in flight: every one is
answered (malformed ones with success false and a reason, valid ones with a plan that is a chain
of OQBs on the model from the start into the goal), the planner's memory stays bounded and it
is the same process at the end."""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import processes

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CLIENT = Path(__file__).with_name('fuzz_client.py')
REQUESTS = 10_000
WARMUP = 1_000
MAX_GROWTH_KIB = 30 * 1024
# Valid goals come from a pool: the planner caches what it derives from each goal, by design
# (some 4 KB per distinct goal, up to 200,000 swept OQBs per planning model; fuzz_client.py),
# so with every goal new its memory would grow with the number of requests without a leak.
GOALS = 32


def test_fuzzed_plan_requests_are_all_answered_and_the_planner_survives(ginko_up, ros_env):
    up = ginko_up('--no-record')
    pid = processes.node_pid(up, 'ginko_planner')
    started = time.monotonic()
    client = subprocess.Popen(
        [sys.executable, str(CLIENT), str(up.domain), '--requests', str(REQUESTS),
         '--warmup', str(WARMUP), '--in-flight', '8', '--seed', '8', '--goals', str(GOALS)],
        env=ros_env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True)
    try:
        warmup = json.loads(client.stdout.readline() or '{}')
        assert warmup.get('event') == 'warmup', (warmup, client.stderr.read()[-3000:])
        assert warmup['answered'] == WARMUP and warmup['lost'] == 0, warmup
        rss_warm = processes.rss_kib(pid)
        client.stdin.write('go\n')
        client.stdin.flush()
        stdout, stderr = client.communicate(timeout=300)
    finally:
        if client.poll() is None:
            client.kill()
            client.wait()
    seconds = time.monotonic() - started
    assert client.returncode == 0, stderr[-3000:]
    done = json.loads(stdout.strip().splitlines()[-1])
    rss_end = processes.rss_kib(pid)
    report = {k: done[k] for k in ('sent', 'answered', 'lost', 'wrong', 'seconds', 'rate',
                                   'latency_median', 'latency_max')}
    print(f'fuzz: {report}; planner RSS {rss_warm} KiB after warm-up, {rss_end} KiB at the '
          f'end; {seconds:.1f} s in all')

    assert done['sent'] == REQUESTS, done
    assert done['lost'] == 0, done['lost_requests']
    assert done['answered'] == REQUESTS, report
    assert done['wrong'] == 0, done['wrong_answers']  # every plan a chain of OQBs on the model
    assert done['plans_checked'] >= done['kinds'].get('valid', 0), done
    # Every kind of fault was tried, and valid requests were mixed in.
    kinds = done['kinds']
    assert kinds.get('valid', 0) > REQUESTS // 10, kinds
    assert sum(1 for k in kinds if k.startswith('bad/')) >= 15, kinds
    assert sum(n for k, n in kinds.items() if k.startswith('bad/')) > REQUESTS // 2, kinds

    assert rss_end - rss_warm < MAX_GROWTH_KIB, (rss_warm, rss_end)
    processes.planner_survived(up, pid)
