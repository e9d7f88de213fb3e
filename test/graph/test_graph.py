"""The GINKO node graph end to end, started by `scripts/ginko up`, driven over ROS."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ginko_commander.session import LOCKSTEP_NODES, UNPLACED_NODES, lockstep_cpus
from ginko_sim.physics import Simulator
from ginko_sim.world import load_world

pytestmark = [pytest.mark.ros, pytest.mark.slow]
CLIENT = Path(__file__).with_name('graph_client.py')


def _in(box_lower, box_upper, point) -> bool:
    return all(lo <= v <= hi for lo, v, hi in zip(box_lower, point, box_upper))


def execute_in_real_world(steps: list[dict], start, goal_lower, goal_upper,
                          limit: int = 500) -> bool:
    """Run a plan as the simple monitor would in the pure simulator: each action until its
    next region is entered; True when the robot ends in the goal."""
    sim = Simulator(load_world('default'))
    x = list(sim.reset(list(start)))
    for step in steps:
        for _ in range(limit):
            if _in(step['next_lower'], step['next_upper'], x) or _in(goal_lower, goal_upper, x):
                break
            new = list(sim.step(step['action']))
            if new == x:
                return False  # blocked: the plan is not valid in the real world
            x = new
        else:
            return False
    return _in(goal_lower, goal_upper, x)


def test_up_plans_and_navigates_around_both_obstacles_by_learning(ginko_up, ros_env):
    up = ginko_up('--no-record')
    assert any('ros2 service call /ginko/plan' in line for line in up.lines)
    assert any('ros2 action send_goal' in line and '/ginko/navigate' in line
               for line in up.lines)
    assert any(f'scripts/ginko env --domain {up.domain}' in line for line in up.lines)
    # `up` places its nodes as --cpu-affinity auto says for this machine, every thread too
    placed = lockstep_cpus('auto', os.sched_getaffinity(0))
    session = up.session()
    assert session['cpu_affinity'] == 'auto'
    for name, node in session['nodes'].items():
        want = None if placed is None or name in UNPLACED_NODES else sorted(
            placed[name not in LOCKSTEP_NODES])
        assert node['cpus'] == want, name
        threads = os.listdir(f'/proc/{node["pid"]}/task')
        for thread in threads:
            assert sorted(os.sched_getaffinity(int(thread))) == (
                want or sorted(os.sched_getaffinity(0))), (name, thread)
    out = subprocess.run([sys.executable, str(CLIENT), str(up.domain)], env=ros_env,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    calls = {d['call']: d for d in map(json.loads, out.stdout.strip().splitlines())}
    assert calls['plan_initial']['success']
    for name in ('far', 'home', 'far_again'):
        assert calls[name]['accepted'], calls[name]
        assert calls[name]['success'], calls[name]
    far = calls['far_again']
    assert _in([8.0, 8.0], [9.5, 9.5], far['final'])
    assert _in([0.5, 0.5], [1.5, 1.5], calls['home']['final'])
    learned = calls['plan_learned']
    assert learned['success'], learned
    actions = [s['action'] for s in learned['steps']]
    assert {'move_up', 'move_right', 'move_down'} <= set(actions), actions
    assert execute_in_real_world(learned['steps'], [1.0, 1.0], [8.0, 8.0], [9.5, 9.5]), actions
    # The served model is the learner's whole memory: its regions and experiences are the
    # learner's own count, and every step of the three tasks was learned (nothing else moved).
    model = calls['model']
    assert model['regions'] == model['status_regions'] > 4
    assert model['experiences'] == model['status_experiences'] == sum(
        calls[name]['steps'] for name in ('far', 'home', 'far_again'))
    assert up.stop() == 0
    assert any('GINKO stopped' in line for line in up.lines)
