"""Two `scripts/ginko up` runs at once on two domains do not see each other, and every node
`up` starts discovers on localhost only unless told otherwise."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import processes

pytestmark = [pytest.mark.ros, pytest.mark.slow]
PROBE = Path(__file__).with_name('isolation_probe.py')
GRAPH_NODES = ('ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor')
STEPS = 20


def _names(nodes: list[str]) -> list[str]:
    return [n.rsplit('/', 1)[-1] for n in nodes]


def test_two_graphs_on_two_domains_are_isolated(ginko_up_on, ros_domain, more_domains,
                                                 ros_env):
    a_domain, b_domain = ros_domain, more_domains()
    assert a_domain != b_domain
    # A: started from a shell without ROS_AUTOMATIC_DISCOVERY_RANGE and with ROS_DOMAIN_ID
    # naming B's domain: `up` itself must give its nodes --domain and localhost discovery.
    env_a = {k: v for k, v in ros_env.items() if k != 'ROS_AUTOMATIC_DISCOVERY_RANGE'}
    env_a['ROS_DOMAIN_ID'] = str(b_domain)
    env_b = dict(ros_env, ROS_DOMAIN_ID=str(b_domain))
    a = ginko_up_on(a_domain, 'a', env_a, '--no-record')
    b = ginko_up_on(b_domain, 'b', env_b)  # records: its ginko_recorder would give B away
    a.wait_ready(timeout=180.0)
    b.wait_ready(timeout=180.0)

    # Every child of `up` has its session's domain and localhost-only discovery.
    for up, domain in ((a, a_domain), (b, b_domain)):
        session = up.session()
        assert session['domain'] == domain and session['localhost_only'] is True, session
        for name, node in session['nodes'].items():
            environ = processes.environ_of(node['pid'])
            assert environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST', (name, domain)
            assert environ.get('ROS_DOMAIN_ID') == str(domain), (name, domain, environ.get(
                'ROS_DOMAIN_ID'))
    assert 'ROS_AUTOMATIC_DISCOVERY_RANGE' not in processes.environ_of(a.proc.pid)  # up's own

    out = subprocess.run([sys.executable, str(PROBE), str(a_domain), str(b_domain),
                          '--settle', '5', '--steps', str(STEPS)],
                         env=ros_env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    seen = json.loads(out.stdout.strip().splitlines()[-1])
    assert seen['a_ready'] and seen['b_ready'], seen
    a_sees, b_sees = seen['a_sees'], seen['b_sees']
    print('A sees nodes', a_sees['nodes'], '\nB sees nodes', b_sees['nodes'])

    # A sees A's graph: each node once, its topics and services.
    a_names = _names(a_sees['nodes'])
    for name in GRAPH_NODES:
        assert a_names.count(name) == 1, a_sees['nodes']
    for topic in ('/ginko/configuration', '/ginko/executed_action', '/ginko/model',
                  '/ginko/action_command', '/ginko/active_plan', '/ginko/monitor/events'):
        assert topic in a_sees['topics'], a_sees['topics']
    for service in ('/ginko/plan', '/ginko/classify', '/ginko/sim/execute'):
        assert service in a_sees['services'], a_sees['services']
    # B would be recognisable: its recorder and the probe's own node on B.
    b_names = _names(b_sees['nodes'])
    assert 'ginko_recorder' in b_names and 'ginko_isolation_probe_b' in b_names, b_names
    assert '/ginko/recorder/status' in b_sees['topics']
    for name in GRAPH_NODES:
        assert b_names.count(name) == 1, b_sees['nodes']
    # ... and A sees nothing of it after waiting.
    assert 'ginko_recorder' not in a_names and 'ginko_isolation_probe_b' not in a_names, a_names
    assert '/ginko/recorder/status' not in a_sees['topics'], a_sees['topics']
    # Node for node, A is B without B's recorder (up's own ginko_session_probe on each).
    expected = [n for n in b_names if n not in ('ginko_recorder', 'ginko_isolation_probe_b')]
    assert sorted(a_names) == sorted(expected + ['ginko_isolation_probe_a']), (a_names, b_names)

    # B's robot moved (on B) while A's stream stayed silent; A's own moves are heard.
    assert seen['b_execute'] and seen['b_execute']['success'], seen['b_execute']
    assert seen['b_configurations_on_b'] >= STEPS, seen
    assert seen['count_on_a_while_b_moved'] == 0, seen['configurations_on_a_while_b_moved']
    assert seen['a_execute'] and seen['a_execute']['success'], seen['a_execute']
    assert seen['count_on_a_after_a_moved'] >= 1, seen

    for up in (a, b):
        session = up.session()
        for name, node in session['nodes'].items():
            assert node['restarts'] == 0, (name, session['events'])
    assert a.stop() == 0
    assert b.stop() == 0
