"""GINKO on a ROS robot end to end: the simulator with standard interfaces stands for the robot,
started by the test as a user starts a robot; `scripts/ginko run` and `up` reach it only through
a robot file and ginko_adapter, learn, plan and navigate around an obstacle, and a later `up
--resume` goes on learning from the journal."""
from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.ros, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]
ROBOT = REPO / 'ginko_adapter' / 'robots' / 'ginko_sim_default.yaml'
BEHIND_A = ([4.5, 0.5], [5.5, 1.5])  # from the start (1, 1) only around obstacle A


def _in(lower, upper, point) -> bool:
    return all(lo <= v <= hi for lo, v, hi in zip(lower, point, upper))


@pytest.fixture
def simulated_robot(ros_env, tmp_path):
    """ginko_sim with standard interfaces, 10x real time: a robot on /odom, /scan, /cmd_vel."""
    log = open(tmp_path / 'robot.log', 'w')
    proc = subprocess.Popen([sys.executable, '-m', 'ginko_sim.sim_node', '--ros-args', '-p',
                             'standard_interfaces:=true', '-p', 'world:=default', '-p',
                             'real_time_factor:=10.0'], env=ros_env, stdout=log,
                            stderr=subprocess.STDOUT)
    yield proc
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_ginko_learns_plans_and_navigates_a_robot_through_its_robot_file(
        simulated_robot, ros_env, ros_domain, tmp_path, ginko_up):
    run = tmp_path / 'day1'
    out = subprocess.run(
        [str(REPO / 'scripts' / 'ginko'), 'run', '--domain', str(ros_domain), '--out', str(run),
         '--robot', str(ROBOT), '--steps', '150', '--goal', *map(str, BEHIND_A[0] + BEHIND_A[1]),
         '--cpu-affinity', 'off',
         # the goal lies beyond what a 150-step wander sees: give it the seen goals' budget
         '--set', 'ginko_planner.max_steps_unseen=4000'],
        env=ros_env, capture_output=True, text=True, timeout=1200)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    session = json.loads((run / 'session.json').read_text())
    assert 'ginko_sim' not in session['nodes'] and 'ginko_adapter' in session['nodes']
    assert session['robot']['name'] == 'ginko_sim_default'
    summary = json.loads((run / 'summary.json').read_text())
    assert summary['after_wander']['experiences'] == 150
    task, = summary['tasks']
    assert task['success'], task
    journal = (run / 'memory' / 'experiences.jsonl').read_text().splitlines()
    assert len(journal) == 150 + task['steps_taken']
    adapter_log = (run / 'logs' / 'ginko_adapter.log').read_text()
    assert 'refused a reset' not in adapter_log  # the robot is never reset
    assert 'Traceback' not in adapter_log
    assert yaml.safe_load((run / 'initial_model.yaml').read_text()) == {
        'sensors': ['x', 'y'], 'actions': {'move_left': {'x': -1}, 'move_right': {'x': 1},
                                           'move_up': {'y': 1}, 'move_down': {'y': -1}}}

    # Another day: the same robot file resumes the run's learning where the robot stands.
    up = ginko_up('--robot', str(ROBOT), '--resume', str(run), '--cpu-affinity', 'off',
                  '--no-record', name='day2')
    restored = (up.out / 'logs' / 'ginko_learner.log').read_text()
    assert f'restored {len(journal)} experiences' in restored
    from ginko_commander import GinkoCommander
    with GinkoCommander(domain_id=up.domain, timeout=30.0) as commander:
        world = commander.get_world()
        assert world.success and list(world.sensor_names) == ['x', 'y']
        assert _in(*BEHIND_A, world.configuration.values)  # where day 1 left it
        assert world.configuration.episode > max(json.loads(line)['episode']
                                                 for line in journal)
        plan = commander.plan([0.5, 0.5], [1.5, 1.5])  # from where the robot stands
        assert plan.success and plan.steps, plan.message
        assert list(plan.start) == list(world.configuration.values)
        assert commander.navigate([0.5, 0.5], [1.5, 1.5])  # home: around A again
        result = commander.wait_for_task(timeout=900)
        assert result.success, result.message
        assert _in([0.5, 0.5], [1.5, 1.5], result.final_configuration)
        model = commander.get_model().model
        assert model.experiences == len(journal) + result.steps_taken
        reset = commander.reset()
        assert not reset.success and 'never reset' in reset.message
    assert up.stop() == 0
    assert 'restarted' not in ' '.join(up.lines)


def test_resume_refuses_a_run_of_another_robot_file(tmp_path, ros_env):
    run = tmp_path / 'run'
    (run / 'memory').mkdir(parents=True)
    (run / 'memory' / 'experiences.jsonl').write_text('')
    (run / 'robot.yaml').write_text(ROBOT.read_text())
    other = tmp_path / 'other.yaml'
    other.write_text(ROBOT.read_text().replace('duration: 1.0', 'duration: 2.0'))
    out = subprocess.run([str(REPO / 'scripts' / 'ginko'), 'up', '--robot', str(other),
                          '--resume', str(run), '--out', str(tmp_path / 'next')], env=ros_env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1] == (
        f'ginko up: --resume {run}: that run was made with another robot file '
        f"(actions.move_left: ['move_left', '/cmd_vel', 'geometry_msgs/msg/Twist', [-0.2, 0.0, "
        f"0.0], [0.0, 0.0, 0.0], 1.0, [-1, 0]] vs ['move_left', '/cmd_vel', "
        f"'geometry_msgs/msg/Twist', [-0.2, 0.0, 0.0], [0.0, 0.0, 0.0], 2.0, [-1, 0]]); resume "
        f'it with the same robot')


def test_a_bad_robot_file_stops_up_with_one_line_and_exit_2(tmp_path, ros_env):
    bad = tmp_path / 'bad.yaml'
    bad.write_text(ROBOT.read_text().replace('reduce', 'reduce') + 'colour: red\n')
    out = subprocess.run([str(REPO / 'scripts' / 'ginko'), 'up', '--robot', str(bad), '--out',
                          str(tmp_path / 'run')], env=ros_env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines()[-1] == (
        f"ginko up: {bad}: colour: unknown key (value 'red'); expected one of name, "
        'use_sim_time, settle, rate, sensors, actions, max_linear, max_angular, bounds, '
        'stale_after')
