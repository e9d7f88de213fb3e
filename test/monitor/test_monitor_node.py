"""monitor_node over ROS: it only reports. A premature exit is reported and no patch plan is
asked of /ginko/plan (the executor's in-process monitor patches; two patchers would race); the
executor's patched plan, the next revision on /ginko/active_plan, is reported and followed; and
nothing is published on /ginko/monitor/patch_plan."""
from __future__ import annotations

import subprocess
import time

import pytest
from ginko_msgs.msg import ActivePlan, Box, Configuration, MonitorEvent, PlanStep
from ginko_msgs.srv import Plan

from ginko_ros.qos import LATCHED as LATCHED_QOS
from ginko_ros.qos import STREAM as STREAM_QOS

OQB = Box(lower=[0.0, 0.0], upper=[5.0, 2.0])
GOAL = Box(lower=[4.0, 0.0], upper=[5.0, 2.0])
PATCH_OQB = Box(lower=[0.0, 0.0], upper=[5.0, 9.0])


class Harness:
    """monitor_node in a process of its own, and the test's graph node talking to it (with a
    /ginko/plan service that counts what it is asked)."""

    def __init__(self, ros_env, python, log, graph) -> None:
        self.log = log
        self.graph = graph
        self.spin_until = graph.spin_until
        with log.open('w') as out:
            self.proc = subprocess.Popen([python, '-m', 'ginko_monitor.monitor_node'],
                                         env=ros_env, stdout=out, stderr=subprocess.STDOUT)
        node = graph.node
        self.events: list[MonitorEvent] = []
        node.create_subscription(MonitorEvent, '/ginko/monitor/events', self.events.append, 100)
        self.plans = node.create_publisher(ActivePlan, '/ginko/active_plan', LATCHED_QOS)
        self.configs = node.create_publisher(Configuration, '/ginko/configuration', STREAM_QOS)
        self.arrivals = graph.lossy_service(Plan, '/ginko/plan', self._plan, lost=0)

    def _plan(self, request, response):
        response.success = True
        response.message = 'never to be asked'
        return response

    def publish_plan(self, revision: int, steps: list[PlanStep]) -> None:
        self.plans.publish(ActivePlan(plan_id=7, revision=revision, goal=GOAL, index=0,
                                      active=True, steps=steps))
        self.spin_until(lambda: False, 1.0)  # the latched plan reaches the monitor

    def leave_the_oqb_early(self) -> None:
        """Start a one-step plan and leave its OQB upwards, short of its next region."""
        assert self.spin_until(lambda: self.configs.get_subscription_count() > 0
                               and self.plans.get_subscription_count() > 0, 20.0)
        time.sleep(1.0)  # the monitor would see the planner's service, were it to ask
        self.publish_plan(0, [PlanStep(action='move_right', oqb=OQB, expected_behaviour=[1, 0],
                                       next_region=GOAL)])
        for step, values in enumerate(([1.0, 1.0], [1.2, 1.0], [1.2, 3.0])):
            self.configs.publish(Configuration(step=step, names=['x', 'y'], values=values))

    def kinds(self) -> list[str]:
        return [e.kind for e in self.events]

    def close(self) -> str:
        self.proc.terminate()
        self.proc.wait(timeout=10)
        return self.log.read_text()


@pytest.fixture
def harness(ros_env, python, tmp_path, graph):
    h = Harness(ros_env, python, tmp_path / 'monitor.log', graph)
    yield h
    assert 'Traceback' not in h.close()


def test_a_premature_exit_is_reported_and_no_patch_plan_is_asked(harness):
    harness.leave_the_oqb_early()
    assert harness.spin_until(lambda: 'premature_exit' in harness.kinds(), 20.0), \
        harness.kinds()
    harness.spin_until(lambda: False, 2.0 + 1.0)  # longer than any retry would have waited
    assert harness.arrivals == []
    assert 'plan_failed' not in harness.kinds()  # waiting for the executor's patch
    topics = dict(harness.graph.node.get_topic_names_and_types())
    assert '/ginko/monitor/patch_plan' not in topics


def test_the_executors_patched_revision_is_reported_and_followed(harness):
    harness.leave_the_oqb_early()
    assert harness.spin_until(lambda: 'premature_exit' in harness.kinds(), 20.0)
    patch = PlanStep(action='move_down', oqb=PATCH_OQB, expected_behaviour=[0, -1],
                     next_region=GOAL)
    harness.publish_plan(1, [patch])
    assert harness.spin_until(lambda: 'patch_plan' in harness.kinds(), 10.0), harness.kinds()
    assert 'revision 1, 1 steps' in harness.events[harness.kinds().index('patch_plan')].message
    harness.configs.publish(Configuration(step=3, names=['x', 'y'], values=[4.5, 1.0]))
    assert harness.spin_until(lambda: 'goal_reached' in harness.kinds(), 10.0), harness.kinds()
    assert harness.arrivals == []
