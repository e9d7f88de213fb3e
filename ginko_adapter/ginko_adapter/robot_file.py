"""The robot file: which topics are the robot's sensors and which velocity commands its actions.

A contract (issue #21; every key is documented in ``ginko_adapter/README.md``). YAML read with a
safe loader that also refuses a key given twice, validated strictly: an unknown key or a bad
value is a :class:`RobotFileError` of one line naming the file, the key path and the value
(``robot.yaml: sensors[3].reduce: expected one of yaw, min, max, mean; got 'median'``). Message
types and field paths are checked against the installed interfaces (``ginko_adapter.fields``).
Pure: no rclpy.

>>> robot = robot_from_dict({
...     'name': 'demo', 'sensors': [{'name': 'x', 'topic': '/odom',
...     'type': 'nav_msgs/msg/Odometry', 'field': 'pose.pose.position.x'}],
...     'actions': {'forward': {'topic': '/cmd_vel', 'type': 'geometry_msgs/msg/Twist',
...                 'linear': [0.2, 0, 0], 'duration': 1.0, 'behaviour': {'x': 1}},
...                 'spin': {'topic': '/cmd_vel', 'type': 'geometry_msgs/msg/Twist',
...                 'angular': [0, 0, 0.5], 'duration': 1.0}}})
>>> robot.rate, robot.settle, robot.use_sim_time
(20.0, 0.1, False)
>>> robot.initial_model()
{'sensors': ['x'], 'actions': {'forward': {'x': 1}, 'spin': {}}}
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import yaml

from ginko_adapter.errors import FieldPathError, RobotFileError
from ginko_adapter.fields import REDUCTIONS, Segment, check_reduction, message_class, parse_path

#: Makes the error for a key path and what is wrong with its value (``load_robot``'s).
Fail = Callable[[str, str], RobotFileError]

COMMAND_TYPES = ('geometry_msgs/msg/Twist', 'geometry_msgs/msg/TwistStamped')
DEFAULT_RATE = 20.0
DEFAULT_SETTLE = 0.1
DEFAULT_STALE_AFTER = 1.0
MAX_DURATION = 3600.0
MAX_RATE = 1000.0
MAX_FILE_BYTES = 1 << 20
TOP_KEYS = ('name', 'use_sim_time', 'settle', 'rate', 'sensors', 'actions', 'max_linear',
            'max_angular', 'bounds', 'stale_after')
SENSOR_KEYS = ('name', 'topic', 'type', 'field', 'reduce', 'index')
ACTION_KEYS = ('topic', 'type', 'linear', 'angular', 'duration', 'behaviour')
_NAME = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_TOPIC = re.compile(r'^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$')
_INFINITIES = {'inf': math.inf, '+inf': math.inf, '-inf': -math.inf, '.inf': math.inf,
               '-.inf': -math.inf}


@dataclass(frozen=True)
class SensorSpec:
    """One sensor: a number read from the messages of ``topic`` (see ``ginko_adapter.fields``)."""

    name: str
    topic: str
    type: str
    field: str
    segments: tuple[Segment, ...]
    reduce: Optional[str] = None
    index: Optional[tuple[int, int]] = None


@dataclass(frozen=True)
class ActionSpec:
    """One action: ``linear`` and ``angular`` (m/s, rad/s, in the base frame) published on
    ``topic`` at the robot's rate for ``duration`` s of ROS time, then a zero command.

    ``behaviour`` is the expected sign of change of each sensor (the initial model's one region
    of the action), or None: unknown, learned from the action's first tries.
    """

    name: str
    topic: str
    type: str
    linear: tuple[float, float, float]
    angular: tuple[float, float, float]
    duration: float
    behaviour: Optional[tuple[int, ...]] = None

    @property
    def speed(self) -> float:
        """The linear speed commanded, m/s (the length of ``linear``)."""
        return math.sqrt(math.fsum(v * v for v in self.linear))

    @property
    def turn_rate(self) -> float:
        """The angular speed commanded, rad/s (the length of ``angular``)."""
        return math.sqrt(math.fsum(v * v for v in self.angular))


@dataclass(frozen=True)
class Robot:
    """A validated robot file; build it with :func:`load_robot` or :func:`robot_from_dict`."""

    name: str
    sensors: tuple[SensorSpec, ...]
    actions: tuple[ActionSpec, ...]
    use_sim_time: bool = False
    settle: float = DEFAULT_SETTLE
    rate: float = DEFAULT_RATE
    max_linear: float = math.inf
    max_angular: float = math.inf
    bounds: tuple[tuple[float, float], ...] = ()
    """Per sensor (in sensor order) the geofence [lower, upper]; (-inf, inf) where none."""
    stale_after: float = DEFAULT_STALE_AFTER
    source: str = '<dict>'
    text: str = field(default='', compare=False, repr=False)

    @property
    def sensor_names(self) -> tuple[str, ...]:
        """Sensor names in configuration order."""
        return tuple(s.name for s in self.sensors)

    @property
    def action_names(self) -> tuple[str, ...]:
        """Action names in file order."""
        return tuple(a.name for a in self.actions)

    @property
    def topics(self) -> tuple[tuple[str, str], ...]:
        """The distinct sensor topics and their types, in file order."""
        seen: dict[str, str] = {}
        for s in self.sensors:
            seen.setdefault(s.topic, s.type)
        return tuple(seen.items())

    @property
    def command_topics(self) -> tuple[tuple[str, str], ...]:
        """The distinct command topics and their types, in file order."""
        seen: dict[str, str] = {}
        for a in self.actions:
            seen.setdefault(a.topic, a.type)
        return tuple(seen.items())

    @property
    def longest_step(self) -> float:
        """Seconds of ROS time the longest action takes with its settle time."""
        return max(a.duration for a in self.actions) + self.settle

    def action(self, name: str) -> Optional[ActionSpec]:
        """The action called ``name``, or None."""
        return next((a for a in self.actions if a.name == name), None)

    def initial_model(self) -> dict[str, Any]:
        """The learner's initial model (``ginko_learner.initial_model`` format): each action's
        ``behaviour`` is its one region; an action without one gets the all-zero behaviour,
        which the planner never plans through (no OQB: ``ginko_planner.oqb.backproject``) and
        PLS learns over from the action's first tries."""
        return {'sensors': list(self.sensor_names),
                'actions': {a.name: ({s: v for s, v in zip(self.sensor_names, a.behaviour) if v}
                                     if a.behaviour is not None else {})
                            for a in self.actions}}

    def learning_signature(self) -> dict[str, Any]:
        """What decides what a learned model means: the name, the sensors and the actions.

        Two robot files with the same signature are the same robot to the learner; the other
        keys (timing, limits, the geofence) may change between runs of one robot."""
        return {'name': self.name,
                'sensors': [[s.name, s.topic, s.type, s.field, s.reduce,
                             list(s.index) if s.index else None] for s in self.sensors],
                'actions': [[a.name, a.topic, a.type, list(a.linear), list(a.angular),
                             a.duration, list(a.behaviour) if a.behaviour else None]
                            for a in self.actions]}

    def signature_digest(self) -> str:
        """A SHA-256 of :meth:`learning_signature`."""
        text = json.dumps(self.learning_signature(), sort_keys=True, separators=(',', ':'))
        return hashlib.sha256(text.encode()).hexdigest()


def difference(a: Robot, b: Robot) -> str:
    """'' when two robots have the same learning signature, else which part differs first."""
    sa, sb = a.learning_signature(), b.learning_signature()
    for key in ('name', 'sensors', 'actions'):
        if sa[key] != sb[key]:
            if key == 'name':
                return f'name {sa[key]!r} vs {sb[key]!r}'
            for i, (x, y) in enumerate(zip(sa[key], sb[key])):
                if x != y:
                    where = f'{key}[{i}]' if key == 'sensors' else f'actions.{x[0]}'
                    return f'{where}: {x} vs {y}'
            return f'{key}: {len(sa[key])} vs {len(sb[key])} entries'
    return ''


# -- loading ------------------------------------------------------------------------------------


class _StrictLoader(yaml.SafeLoader):
    """yaml.safe_load that refuses a mapping key given twice (safe_load keeps the last)."""


def _mapping(loader: _StrictLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if isinstance(key, (str, int, float, bool)) and key in seen:
            raise RobotFileError(f'line {key_node.start_mark.line + 1}: key {key!r} is given '
                                 f'twice')
        if isinstance(key, (str, int, float, bool)):
            seen.add(key)
    return loader.construct_mapping(node, deep=True)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def load_robot(path: Union[str, Path]) -> Robot:
    """Read and validate a robot file; RobotFileError of one line naming the file."""
    p = Path(path)
    where = str(path)
    try:
        if p.stat().st_size > MAX_FILE_BYTES:
            raise RobotFileError(f'{where}: larger than {MAX_FILE_BYTES} bytes')
        text = p.read_text(encoding='utf-8')
    except OSError as err:
        raise RobotFileError(f'{where}: cannot read the robot file: {err.strerror or err}'
                             ) from None
    except UnicodeDecodeError:
        raise RobotFileError(f'{where}: not UTF-8 text') from None
    try:
        data = yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a safe loader
    except RobotFileError as err:
        raise RobotFileError(f'{where}: {err}') from None
    except yaml.YAMLError as err:
        raise RobotFileError(f'{where}: not valid YAML: {" ".join(str(err).split())}') from None
    return robot_from_dict(data, source=where, text=text)


def robot_from_dict(data: Any, *, source: str = '<dict>', text: str = '') -> Robot:
    """Validate the YAML structure of a robot file; RobotFileError naming the bad key."""
    def fail(path: str, what: str) -> RobotFileError:
        return RobotFileError(f'{source}: {path}: {what}' if path else f'{source}: {what}')

    if not isinstance(data, Mapping):
        raise fail('', f'expected a mapping with keys {", ".join(TOP_KEYS)}; got '
                       f'{_show(data)}')
    _unknown(data, TOP_KEYS, '', fail)
    for key in ('name', 'sensors', 'actions'):
        if key not in data:
            raise fail(key, 'missing (required)')
    name = _name(data['name'], 'name', fail)
    use_sim_time = data.get('use_sim_time', False)
    if not isinstance(use_sim_time, bool):
        raise fail('use_sim_time', f'expected true or false; got {_show(use_sim_time)}')
    settle = _number(data.get('settle', DEFAULT_SETTLE), 'settle', fail, low=0.0, high=60.0)
    rate = _number(data.get('rate', DEFAULT_RATE), 'rate', fail, low=0.0, high=MAX_RATE,
                   open_low=True)
    stale_after = _number(data.get('stale_after', DEFAULT_STALE_AFTER), 'stale_after', fail,
                          low=0.0, high=3600.0, open_low=True)
    limits = {}
    for key in ('max_linear', 'max_angular'):
        limits[key] = (_number(data[key], key, fail, low=0.0, high=math.inf, open_low=True)
                       if key in data else math.inf)
    sensors = _sensors(data['sensors'], fail)
    names = tuple(s.name for s in sensors)
    actions = _actions(data['actions'], names, limits, fail)
    bounds = _bounds(data.get('bounds', {}), names, fail)
    return Robot(name=name, sensors=sensors, actions=actions, use_sim_time=use_sim_time,
                 settle=settle, rate=rate, max_linear=limits['max_linear'],
                 max_angular=limits['max_angular'], bounds=bounds, stale_after=stale_after,
                 source=source, text=text)


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + '...'


def _unknown(data: Mapping[str, Any], keys: Sequence[str], path: str, fail: Fail) -> None:
    for key in data:
        if key not in keys:
            where = f'{path}.{key}' if path else str(key)
            raise fail(where, f'unknown key (value {_show(data[key])}); expected one of '
                              f'{", ".join(keys)}')


def _name(value: Any, path: str, fail: Fail) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise fail(path, f'expected a name of letters, digits and underscores; got '
                         f'{_show(value)}')
    return value


def _number(value: Any, path: str, fail: Fail, *, low: float, high: float,
            open_low: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(path, f'expected a number; got {_show(value)}')
    v = float(value)
    if not math.isfinite(v) and not (v == high == math.inf):
        raise fail(path, f'expected a finite number; got {_show(value)}')
    if v < low or (open_low and v == low) or v > high:
        lo = f'> {low:g}' if open_low else f'>= {low:g}'
        hi = '' if high == math.inf else f' and <= {high:g}'
        raise fail(path, f'expected a number {lo}{hi}; got {_show(value)}')
    return v


def _topic(value: Any, path: str, fail: Fail) -> str:
    if not isinstance(value, str) or not _TOPIC.match(value):
        raise fail(path, f'expected a ROS topic name such as /odom or cmd_vel; got '
                         f'{_show(value)}')
    return value


def _message_type(value: Any, path: str, fail: Fail) -> str:
    try:
        message_class(value)
    except FieldPathError as err:
        raise fail(path, f'{err}') from None
    return value


def _sensors(value: Any, fail: Fail) -> tuple[SensorSpec, ...]:
    if not isinstance(value, list) or not value:
        raise fail('sensors', f'expected a non-empty list of sensors; got {_show(value)}')
    sensors = []
    seen: dict[str, int] = {}
    for i, spec in enumerate(value):
        path = f'sensors[{i}]'
        if not isinstance(spec, Mapping):
            raise fail(path, f'expected a mapping with keys {", ".join(SENSOR_KEYS)}; got '
                             f'{_show(spec)}')
        _unknown(spec, SENSOR_KEYS, path, fail)
        for key in ('name', 'topic', 'type', 'field'):
            if key not in spec:
                raise fail(f'{path}.{key}', 'missing (required)')
        name = _name(spec['name'], f'{path}.name', fail)
        if name in seen:
            raise fail(f'{path}.name', f'{name!r} is sensors[{seen[name]}]\'s name too; names '
                                       f'must be distinct')
        seen[name] = i
        topic = _topic(spec['topic'], f'{path}.topic', fail)
        type_name = _message_type(spec['type'], f'{path}.type', fail)
        reduce = spec.get('reduce')
        if reduce is not None and reduce not in REDUCTIONS:
            raise fail(f'{path}.reduce', f'expected one of {", ".join(REDUCTIONS)}; got '
                                         f'{_show(reduce)}')
        try:
            segments = parse_path(spec['field'])
            check_reduction(type_name, segments, reduce)
        except FieldPathError as err:
            raise fail(f'{path}.field', f'{err}; got {_show(spec["field"])}') from None
        index = None
        if 'index' in spec:
            if reduce not in ('min', 'max', 'mean'):
                raise fail(f'{path}.index', f'only a reduce of min, max or mean takes an index '
                                            f'range; got {_show(spec["index"])}')
            index = _index(spec['index'], f'{path}.index', fail)
        sensors.append(SensorSpec(name, topic, type_name, spec['field'], segments, reduce,
                                  index))
    return tuple(sensors)


def _index(value: Any, path: str, fail: Fail) -> tuple[int, int]:
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, int) for v in value)
            or not 0 <= value[0] < value[1]):
        raise fail(path, f'expected [first, last): two integers with 0 <= first < last; got '
                         f'{_show(value)}')
    return (value[0], value[1])


def _vector(value: Any, path: str, fail: Fail) -> tuple[float, float, float]:
    if (not isinstance(value, list) or len(value) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
            or not all(math.isfinite(float(v)) for v in value)):
        raise fail(path, f'expected a list of 3 finite numbers [x, y, z]; got {_show(value)}')
    return (float(value[0]), float(value[1]), float(value[2]))


def _actions(value: Any, names: tuple[str, ...], limits: dict[str, float],
             fail: Fail) -> tuple[ActionSpec, ...]:
    if not isinstance(value, Mapping) or not value:
        raise fail('actions', f'expected a non-empty mapping of action names to commands; got '
                              f'{_show(value)}')
    actions = []
    for action_name, spec in value.items():
        path = f'actions.{action_name}'
        _name(action_name, 'actions', fail)
        if not isinstance(spec, Mapping):
            raise fail(path, f'expected a mapping with keys {", ".join(ACTION_KEYS)}; got '
                             f'{_show(spec)}')
        _unknown(spec, ACTION_KEYS, path, fail)
        for key in ('topic', 'type', 'duration'):
            if key not in spec:
                raise fail(f'{path}.{key}', 'missing (required)')
        topic = _topic(spec['topic'], f'{path}.topic', fail)
        if spec['type'] not in COMMAND_TYPES:
            raise fail(f'{path}.type', f'expected one of {", ".join(COMMAND_TYPES)}; got '
                                       f'{_show(spec["type"])}')
        linear = _vector(spec.get('linear', [0.0, 0.0, 0.0]), f'{path}.linear', fail)
        angular = _vector(spec.get('angular', [0.0, 0.0, 0.0]), f'{path}.angular', fail)
        duration = _number(spec['duration'], f'{path}.duration', fail, low=0.0,
                           high=MAX_DURATION, open_low=True)
        behaviour = None
        if 'behaviour' in spec:
            behaviour = _behaviour(spec['behaviour'], names, f'{path}.behaviour', fail)
        action = ActionSpec(action_name, topic, spec['type'], linear, angular, duration,
                            behaviour)
        if action.speed > limits['max_linear']:
            raise fail(f'{path}.linear', f'a speed of {action.speed:g} m/s is above max_linear '
                                         f'{limits["max_linear"]:g}; got {list(linear)}')
        if action.turn_rate > limits['max_angular']:
            raise fail(f'{path}.angular', f'a turn rate of {action.turn_rate:g} rad/s is above '
                                          f'max_angular {limits["max_angular"]:g}; got '
                                          f'{list(angular)}')
        actions.append(action)
    return tuple(actions)


def _behaviour(value: Any, names: tuple[str, ...], path: str, fail: Fail) -> tuple[int, ...]:
    if not isinstance(value, Mapping):
        raise fail(path, f'expected a mapping of sensor names to +1, -1 or 0; got '
                         f'{_show(value)}')
    signs = [0] * len(names)
    for sensor, sign in value.items():
        if sensor not in names:
            raise fail(f'{path}.{sensor}', f'unknown sensor; the sensors are {list(names)} '
                                           f'(value {_show(sign)})')
        if isinstance(sign, bool) or not isinstance(sign, int) or sign not in (-1, 0, 1):
            raise fail(f'{path}.{sensor}', f'expected +1, -1 or 0; got {_show(sign)}')
        signs[names.index(sensor)] = sign
    return tuple(signs)


def _bound(value: Any) -> Optional[float]:
    if isinstance(value, str) and value.strip().lower() in _INFINITIES:
        return _INFINITIES[value.strip().lower()]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        return None
    return float(value)


def _bounds(value: Any, names: tuple[str, ...], fail: Fail) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, Mapping):
        raise fail('bounds', f'expected a mapping of sensor names to [lower, upper]; got '
                             f'{_show(value)}')
    bounds = [(-math.inf, math.inf)] * len(names)
    for sensor, pair in value.items():
        path = f'bounds.{sensor}'
        if sensor not in names:
            raise fail(path, f'unknown sensor; the sensors are {list(names)} (value '
                             f'{_show(pair)})')
        parsed = [_bound(v) for v in pair] if isinstance(pair, list) and len(pair) == 2 else []
        lower, upper = parsed if len(parsed) == 2 else (None, None)
        if lower is None or upper is None or not lower < upper:
            raise fail(path, f'expected [lower, upper], two numbers (or -inf, inf) with lower '
                             f'< upper; got {_show(pair)}')
        bounds[names.index(sensor)] = (lower, upper)
    return tuple(bounds)
