"""The robot file's strict validation: every mistake is one line naming the file, key and value."""
from __future__ import annotations

import copy
import math
from pathlib import Path

import pytest
import yaml

from ginko_adapter.errors import RobotFileError
from ginko_adapter.robot_file import difference, load_robot, robot_from_dict

REPO = Path(__file__).resolve().parents[2]
ROBOTS = REPO / 'ginko_adapter' / 'robots'
GOOD = {
    'name': 'my_robot', 'use_sim_time': True, 'settle': 0.1,
    'sensors': [
        {'name': 'x', 'topic': '/odom', 'type': 'nav_msgs/msg/Odometry',
         'field': 'pose.pose.position.x'},
        {'name': 'y', 'topic': '/odom', 'type': 'nav_msgs/msg/Odometry',
         'field': 'pose.pose.position.y'},
        {'name': 'heading', 'topic': '/odom', 'type': 'nav_msgs/msg/Odometry',
         'field': 'pose.pose.orientation', 'reduce': 'yaw'},
        {'name': 'front', 'topic': '/scan', 'type': 'sensor_msgs/msg/LaserScan',
         'field': 'ranges', 'reduce': 'min', 'index': [0, 10]}],
    'actions': {
        'forward': {'topic': '/cmd_vel', 'type': 'geometry_msgs/msg/Twist',
                    'linear': [0.2, 0.0, 0.0], 'angular': [0.0, 0.0, 0.0], 'duration': 1.0},
        'turn_left': {'topic': '/cmd_vel', 'type': 'geometry_msgs/msg/Twist',
                      'linear': [0.0, 0.0, 0.0], 'angular': [0.0, 0.0, 0.3927],
                      'duration': 1.0, 'behaviour': {'heading': 1}}},
}


def test_the_issues_example_loads_with_its_defaults():
    robot = robot_from_dict(GOOD)
    assert robot.sensor_names == ('x', 'y', 'heading', 'front')
    assert robot.action_names == ('forward', 'turn_left')
    assert (robot.rate, robot.settle, robot.use_sim_time, robot.stale_after) == (
        20.0, 0.1, True, 1.0)
    assert robot.max_linear == robot.max_angular == math.inf
    assert robot.bounds == ((-math.inf, math.inf),) * 4
    assert robot.sensors[3].index == (0, 10)
    assert robot.topics == (('/odom', 'nav_msgs/msg/Odometry'),
                            ('/scan', 'sensor_msgs/msg/LaserScan'))
    assert robot.actions[1].behaviour == (0, 0, 1, 0)
    assert robot.actions[0].behaviour is None


def test_an_action_without_behaviour_is_unknown_in_the_initial_model():
    from ginko_learner.initial_model import initial_model_from_dict
    model = initial_model_from_dict(robot_from_dict(GOOD).initial_model())
    assert model.nominal('forward') == (0, 0, 0, 0)  # unknown: all zero, never planned through
    assert model.nominal('turn_left') == (0, 0, 1, 0)


@pytest.mark.parametrize('name', sorted(p.name for p in ROBOTS.glob('*.yaml')))
def test_shipped_robot_files_load(name):
    robot = load_robot(ROBOTS / name)
    assert robot.use_sim_time and robot.max_linear == 0.3


def _with(path: str, value, *, delete: bool = False) -> dict:
    data = copy.deepcopy(GOOD)
    keys = path.split('.')
    target = data
    for key in keys[:-1]:
        target = target[int(key)] if isinstance(target, list) else target[key]
    last = keys[-1]
    if delete:
        del target[last]
    elif isinstance(target, list):
        target[int(last)] = value
    else:
        target[last] = value
    return data


BAD = [
    (_with('speed', 3), 'robot.yaml: speed: unknown key (value 3); expected one of name, '
                        'use_sim_time, settle, rate, sensors, actions, max_linear, '
                        'max_angular, bounds, stale_after'),
    (_with('name', None, delete=True), 'robot.yaml: name: missing (required)'),
    (_with('name', 'my robot'), "robot.yaml: name: expected a name of letters, digits and "
                                "underscores; got 'my robot'"),
    (_with('use_sim_time', 'yes'), "robot.yaml: use_sim_time: expected true or false; got "
                                   "'yes'"),
    (_with('settle', -1), 'robot.yaml: settle: expected a number >= 0 and <= 60; got -1'),
    (_with('rate', 0), 'robot.yaml: rate: expected a number > 0 and <= 1000; got 0'),
    (_with('rate', '20 Hz'), "robot.yaml: rate: expected a number; got '20 Hz'"),
    (_with('sensors', []), 'robot.yaml: sensors: expected a non-empty list of sensors; got []'),
    (_with('sensors.0.reduce', 'median'), "robot.yaml: sensors[0].reduce: expected one of "
                                          "yaw, min, max, mean; got 'median'"),
    (_with('sensors.1.name', 'x'), "robot.yaml: sensors[1].name: 'x' is sensors[0]'s name "
                                   "too; names must be distinct"),
    (_with('sensors.0.colour', 'red'), "robot.yaml: sensors[0].colour: unknown key (value "
                                       "'red'); expected one of name, topic, type, field, "
                                       "reduce, index"),
    (_with('sensors.0.topic', 'odom topic'), "robot.yaml: sensors[0].topic: expected a ROS "
                                             "topic name such as /odom or cmd_vel; got "
                                             "'odom topic'"),
    (_with('sensors.0.type', 'nav_msgs/Odometry'),
     "robot.yaml: sensors[0].type: expected a message type as package/msg/Type (e.g. "
     "nav_msgs/msg/Odometry), got 'nav_msgs/Odometry'"),
    (_with('sensors.0.type', 'no_such_msgs/msg/Thing'),
     'robot.yaml: sensors[0].type: message type no_such_msgs/msg/Thing is not installed (no '
     'Python package no_such_msgs.msg; is its interface package built and sourced?)'),
    (_with('sensors.0.type', 'nav_msgs/msg/Odometer'),
     'robot.yaml: sensors[0].type: message type nav_msgs/msg/Odometer is not installed '
     '(nav_msgs has no message Odometer)'),
    (_with('sensors.0.field', 'pose.pose.positon.x'),
     "robot.yaml: sensors[0].field: geometry_msgs/msg/Pose has no field 'positon'; its fields "
     "are ['position', 'orientation']; got 'pose.pose.positon.x'"),
    (_with('sensors.0.field', 'pose.pose.position'),
     'robot.yaml: sensors[0].field: pose.pose.position is a message geometry_msgs/msg/Point in '
     'nav_msgs/msg/Odometry, not a number: give a reduce (yaw of a quaternion; min, max or mean '
     "of an array) or a path to a number; got 'pose.pose.position'"),
    (_with('sensors.0.field', 'pose.covariance[36]'),
     "robot.yaml: sensors[0].field: covariance[36] is beyond the 36 elements of double[36]; "
     "got 'pose.covariance[36]'"),
    (_with('sensors.0.field', 'pose[0].pose'),
     "robot.yaml: sensors[0].field: pose is geometry_msgs/PoseWithCovariance, not an array: it "
     "takes no [0]; got 'pose[0].pose'"),
    (_with('sensors.0.field', 'pose.pose.position.x.y'),
     "robot.yaml: sensors[0].field: pose.pose.position.x is a number: it has no field 'y'; got "
     "'pose.pose.position.x.y'"),
    (_with('sensors.2.field', 'pose.pose.position'),
     'robot.yaml: sensors[2].field: reduce yaw needs a quaternion (x, y, z, w); '
     'pose.pose.position is a message geometry_msgs/msg/Point in nav_msgs/msg/Odometry; got '
     "'pose.pose.position'"),
    (_with('sensors.3.field', 'range_min'),
     'robot.yaml: sensors[3].field: reduce min needs an array of numbers; range_min is a number '
     "in sensor_msgs/msg/LaserScan; got 'range_min'"),
    (_with('sensors.3.index', [5, 5]), 'robot.yaml: sensors[3].index: expected [first, last): '
                                       'two integers with 0 <= first < last; got [5, 5]'),
    (_with('sensors.0.index', [0, 3]), 'robot.yaml: sensors[0].index: only a reduce of min, '
                                       'max or mean takes an index range; got [0, 3]'),
    (_with('actions', {}), 'robot.yaml: actions: expected a non-empty mapping of action names '
                           'to commands; got {}'),
    (_with('actions.forward.type', 'geometry_msgs/msg/Pose'),
     'robot.yaml: actions.forward.type: expected one of geometry_msgs/msg/Twist, '
     "geometry_msgs/msg/TwistStamped; got 'geometry_msgs/msg/Pose'"),
    (_with('actions.forward.linear', [0.2, 0.0]),
     'robot.yaml: actions.forward.linear: expected a list of 3 finite numbers [x, y, z]; got '
     '[0.2, 0.0]'),
    (_with('actions.forward.angular', [0.0, 0.0, math.nan]),
     'robot.yaml: actions.forward.angular: expected a list of 3 finite numbers [x, y, z]; got '
     '[0.0, 0.0, nan]'),
    (_with('actions.forward.duration', None, delete=True),
     'robot.yaml: actions.forward.duration: missing (required)'),
    (_with('actions.forward.duration', 0), 'robot.yaml: actions.forward.duration: expected a '
                                           'number > 0 and <= 3600; got 0'),
    (_with('actions.forward.speed', 1), 'robot.yaml: actions.forward.speed: unknown key (value '
                                        '1); expected one of topic, type, linear, angular, '
                                        'duration, behaviour'),
    (_with('actions.forward.behaviour', {'z': 1}),
     "robot.yaml: actions.forward.behaviour.z: unknown sensor; the sensors are ['x', 'y', "
     "'heading', 'front'] (value 1)"),
    (_with('actions.forward.behaviour', {'x': 2}),
     'robot.yaml: actions.forward.behaviour.x: expected +1, -1 or 0; got 2'),
    (_with('max_linear', 0.1), 'robot.yaml: actions.forward.linear: a speed of 0.2 m/s is above '
                               'max_linear 0.1; got [0.2, 0.0, 0.0]'),
    (_with('max_angular', 0.3), 'robot.yaml: actions.turn_left.angular: a turn rate of 0.3927 '
                                'rad/s is above max_angular 0.3; got [0.0, 0.0, 0.3927]'),
    (_with('max_linear', -1), 'robot.yaml: max_linear: expected a number > 0; got -1'),
    (_with('bounds', {'x': [1, 0]}), 'robot.yaml: bounds.x: expected [lower, upper], two '
                                     'numbers (or -inf, inf) with lower < upper; got [1, 0]'),
    (_with('bounds', {'z': [0, 1]}), "robot.yaml: bounds.z: unknown sensor; the sensors are "
                                     "['x', 'y', 'heading', 'front'] (value [0, 1])"),
    (_with('stale_after', 0), 'robot.yaml: stale_after: expected a number > 0 and <= 3600; '
                              'got 0'),
]


@pytest.mark.parametrize('data, error', BAD, ids=[e.split(':')[1].strip() for _, e in BAD])
def test_every_mistake_is_one_line_naming_file_key_and_value(tmp_path, data, error):
    path = tmp_path / 'robot.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(RobotFileError) as info:
        load_robot(path)
    message = str(info.value)
    assert '\n' not in message
    assert message == f'{tmp_path}/{error}'


def test_bounds_take_infinities_and_the_geofence_is_in_sensor_order():
    robot = robot_from_dict(_with('bounds', {'y': ['-inf', 9.5], 'x': [0.5, float('inf')]}))
    assert robot.bounds[:2] == ((0.5, math.inf), (-math.inf, 9.5))


def test_a_key_given_twice_and_bad_yaml_are_refused(tmp_path):
    path = tmp_path / 'robot.yaml'
    path.write_text('name: a\nname: b\n')
    with pytest.raises(RobotFileError, match=r'robot.yaml: line 2: key .name. is given twice$'):
        load_robot(path)
    path.write_text('name: [a\n')
    with pytest.raises(RobotFileError, match=r'robot.yaml: not valid YAML: '):
        load_robot(path)
    with pytest.raises(RobotFileError, match=r'missing.yaml: cannot read the robot file'):
        load_robot(tmp_path / 'missing.yaml')


def test_a_python_tag_is_refused_not_run(tmp_path):
    path = tmp_path / 'robot.yaml'
    path.write_text('name: !!python/object/apply:os.system ["true"]\n')
    with pytest.raises(RobotFileError, match='not valid YAML'):
        load_robot(path)


def test_the_same_robot_differs_only_in_what_learning_depends_on():
    a = robot_from_dict(GOOD)
    assert difference(a, robot_from_dict(_with('settle', 0.5))) == ''
    assert difference(a, robot_from_dict(_with('bounds', {'x': [0, 1]}))) == ''
    assert difference(a, robot_from_dict(_with('sensors.3.index', [0, 5]))).startswith(
        'sensors[3]: ')
    assert difference(a, robot_from_dict(_with('actions.forward.duration', 2.0))).startswith(
        'actions.forward: ')
    assert difference(a, robot_from_dict(_with('name', 'other'))) == "name 'my_robot' vs 'other'"
    assert a.signature_digest() == robot_from_dict(_with('rate', 50)).signature_digest()
