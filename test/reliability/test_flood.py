"""A command flood against `scripts/ginko up`: every step the simulator took is learned or
reported, never lost silently (issue 17 items 2-3).

Commands are published as fast as one Python publisher goes (about 1 kHz here, not the 10 kHz
of the issue: the simulator's stated limit of 3,000 commands/s is not reached from one
process). Every step the simulator executed must be accounted for by the learner: learned,
refused or counted as unseen on its status topic.
"""
from __future__ import annotations

import time

import pytest

from ginko_commander import GinkoCommander

pytestmark = [pytest.mark.ros, pytest.mark.slow]

FLOOD_S = 3.0


def _settled(c: GinkoCommander, timeout: float = 60.0):
    """The learner's status once it stopped changing for 1.5 s."""
    last, since = None, time.monotonic()
    deadline = time.monotonic() + timeout
    status = None
    while time.monotonic() < deadline:
        c.spin(0.2)
        status = c.learner_status()
        if status is None:
            continue
        key = (status.experiences, status.refused, status.steps_unseen)
        if key != last:
            last, since = key, time.monotonic()
        elif time.monotonic() - since > 1.5:
            return status
    raise AssertionError(f'the learner did not settle in {timeout:.0f} s: {status}')


def test_every_step_of_a_command_flood_is_learned_or_reported(ginko_up):
    import rclpy
    from ginko_msgs.msg import ActionCommand

    from ginko_ros import qos

    up = ginko_up()
    with GinkoCommander(domain_id=up.domain, timeout=30.0) as c:
        before = _settled(c)
        first = c.get_world().configuration.step
        peer = rclpy.create_node('flooder', context=c.context)
        commands = peer.create_publisher(ActionCommand, '/ginko/action_command', qos.STREAM)
        c.executor.add_node(peer)
        deadline = time.monotonic() + 20.0
        while commands.get_subscription_count() == 0:
            assert time.monotonic() < deadline, 'the simulator never subscribed'
            c.spin(0.1)
        actions = ('move_up', 'move_right', 'move_down', 'move_left')
        sent, start = 0, time.monotonic()
        while time.monotonic() - start < FLOOD_S:
            commands.publish(ActionCommand(action=actions[(sent // 7) % 4], id=sent + 1,
                                           source=f'flood-{sent}'))
            sent += 1
        c.executor.remove_node(peer)
        peer.destroy_node()
        after = _settled(c, 120.0)
        steps = c.get_world().configuration.step - first
    learned = after.experiences - before.experiences
    refused = after.refused - before.refused
    unseen = after.steps_unseen - before.steps_unseen
    assert sent > 500 and steps > 0, (sent, steps)
    assert learned + refused + unseen >= steps, (steps, learned, refused, unseen)
    assert learned <= steps, (steps, learned)
    assert up.stop() == 0
