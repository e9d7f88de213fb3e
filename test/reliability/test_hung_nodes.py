"""SIGSTOP each node of `scripts/ginko up` in turn: the supervisor notices within a few
seconds, says so, and restarts it (issue 17 item 5)."""
from __future__ import annotations

import os
import signal
import time

import pytest

from ginko_commander import GinkoCommander
from ginko_commander.liveness import Watchdog

pytestmark = [pytest.mark.ros, pytest.mark.slow]

NODES = ('ginko_sim', 'ginko_learner', 'ginko_planner', 'ginko_monitor', 'ginko_recorder')
NOTICED_WITHIN = Watchdog().stopped_after + 3.0  # s: the check runs every 0.2 s


def test_each_stopped_node_is_noticed_killed_and_restarted(ginko_up):
    up = ginko_up()
    noticed = {}
    for name in NODES:
        pid = up.session()['nodes'][name]['pid']
        os.kill(pid, signal.SIGSTOP)
        start = time.monotonic()
        deadline = start + NOTICED_WITHIN + 30.0
        while up.session()['nodes'][name]['hung'] != 1:
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGCONT)
                raise AssertionError(f'{name} was not noticed: {up.session()["events"]}')
            time.sleep(0.1)
        noticed[name] = time.monotonic() - start
        while up.session()['nodes'][name]['pid'] == pid:  # restarted as a dead one is
            assert time.monotonic() < deadline, f'{name} not restarted'
            time.sleep(0.1)
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)  # the stopped process was killed, not left behind
    assert all(seconds < NOTICED_WITHIN for seconds in noticed.values()), noticed
    lines = '\n'.join(up.lines)
    for name in NODES:
        assert f'{name} (pid ' in lines and 'stopped answering: stopped (process state T)' \
            in lines, lines
        assert f'{name} exited with code -9; restarted' in lines, lines
    with GinkoCommander(domain_id=up.domain, timeout=30.0) as c:  # the graph works again
        deadline = time.monotonic() + 60
        while not (c.get_world().success and c.get_model().success):
            assert time.monotonic() < deadline, 'the restarted graph does not answer'
        assert c.execute('move_up', 3).success
    assert up.stop() == 0


def test_the_liveliness_probe_measures_how_long_an_executor_has_not_answered(graph,
                                                                            ros_domain):
    """A node whose executor stops (here: the test stops spinning it) goes silent."""
    from ginko_commander.liveness import ParameterProbe

    probe = ParameterProbe(ros_domain, ask_every=0.3)
    try:
        deadline = time.monotonic() + 20
        answered = False
        while not answered:  # spun: it answers, so its silence stays short
            assert time.monotonic() < deadline, 'the test node never answered the probe'
            graph.executor.spin_once(timeout_sec=0.05)
            probe.silent_for('ginko_test_graph', time.monotonic())
            answered = 'ginko_test_graph' in probe._answered
        start = time.monotonic()
        while time.monotonic() - start < 2.5:  # not spun: no answer
            silent = probe.silent_for('ginko_test_graph', time.monotonic())
            time.sleep(0.05)
        assert silent >= 2.0
        assert Watchdog(silent_after=2.0).verdict('x', 'S', now=0.0, silent_for=silent) \
            .startswith('no answer to its liveliness probe')
        for _ in range(100):  # spun again: it answers again
            graph.executor.spin_once(timeout_sec=0.05)
            silent = probe.silent_for('ginko_test_graph', time.monotonic())
            if silent < 1.0:
                break
        assert silent < 1.0
    finally:
        probe.close()
