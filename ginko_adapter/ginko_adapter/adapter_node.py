"""adapter_node: GINKO's simulator interfaces on any ROS 2 robot, through a robot file.

Stands in for ``ginko_sim``'s node in the graph, so the learner, planner, monitor, explorer and
recorder run unchanged on a real base (or on ``ginko_sim`` with ``standard_interfaces``):

- subscribes the robot's sensor topics (best effort, keep last 5: it matches reliable and
  best-effort drivers alike) and keeps each sensor's newest finite reading
  (``ginko_adapter.execution.Readings``); a reading that is not a finite number is refused with
  a throttled warning, never learned;
- takes ``ginko/action_command`` (ginko_msgs/ActionCommand) as the simulator does in lock-step:
  each command is one step. The action's command (Twist or TwistStamped) is published at the
  robot file's ``rate`` for its ``duration`` of ROS time (``/clock`` with ``use_sim_time``),
  then a zero command; after ``settle`` s the newest readings received since make the
  Configuration of the step, published on ``ginko/configuration`` before the step's
  ExecutedAction on ``ginko/executed_action``: the same topics, fields and order as the
  simulator's. A resend of a command (same source, nonzero id and stamp) is answered again,
  or, while it is being carried out, waits for its one answer; it never acts twice. Commands
  that arrive during a step wait their turn (at most MAX_QUEUE);
- refuses (``success`` false, a message, no step) an unknown action, a command while a sensor
  has no finite reading or a sensor topic is silent, and one the geofence refuses
  (``ginko_adapter.safety``); a step whose readings do not come (``stale_after`` s of wall time
  after settling) ends with ``success`` false and no configuration: the robot moved, so the step
  is counted, and the next experience, whose start is unknown, is not made;
- answers ``ginko/sim/get_world`` (the robot's name, sensors, actions, geofence, robot file
  and its configuration) and refuses ``ginko/sim/reset`` and ``ginko/sim/execute`` with a
  message: a real robot is never reset, and its steps go through action commands;
- reports a sensor topic silent for ``stale_after`` s (and its return) as a MonitorEvent
  (``sensor_silent``, ``sensor_resumed``) on ``ginko/monitor/events`` and a warning, stops the
  robot then, and publishes its state as JSON on ``ginko/adapter/status`` (latched);
- stops the robot (a zero command on every command topic) when an action ends, when a sensor
  topic goes silent, and when it exits for any reason it can catch: SIGINT, SIGTERM, an
  exception, interpreter exit. Only SIGKILL or a power cut escape it: keep the base's own
  command timeout on.

Every name is relative (``ginko/...`` and the robot file's topics as written), so the node
works under a namespace. Parameters: ``robot`` (the robot file), ``first_episode``,
``frame_id``. Exit codes: 0 on SIGINT or SIGTERM, 2 on a bad robot file or parameter (one
error line), 1 on an unexpected error (after stopping the robot).
"""
from __future__ import annotations

import atexit
import collections
import functools
import json
import math
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import rclpy
from ginko_msgs.msg import ActionCommand, Configuration, ExecutedAction, MonitorEvent
from ginko_msgs.srv import ExecuteAction, GetWorld, Reset
from rcl_interfaces.msg import IntegerRange, ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from ginko_adapter import conversions
from ginko_adapter.errors import AdapterError
from ginko_adapter.execution import ActionRun, Readings
from ginko_adapter.fields import message_class
from ginko_adapter.robot_file import Robot, load_robot
from ginko_adapter.safety import check_limits, leaving, refusal
from ginko_ros import qos

NODE_NAME = 'ginko_adapter'
CONFIGURATION_TOPIC = 'ginko/configuration'
EXECUTED_ACTION_TOPIC = 'ginko/executed_action'
ACTION_COMMAND_TOPIC = 'ginko/action_command'
EVENTS_TOPIC = 'ginko/monitor/events'
STATUS_TOPIC = 'ginko/adapter/status'
GET_WORLD_SERVICE = 'ginko/sim/get_world'
RESET_SERVICE = 'ginko/sim/reset'
EXECUTE_SERVICE = 'ginko/sim/execute'
MAX_QUEUE = 100  # commands waiting while a step is carried out
MAX_SOURCES = 1000  # sources whose last answer is kept for resends
SILENCE_CHECK = 0.1  # s of wall time between checks for silent sensor topics
STATUS_PERIOD = 1.0  # s of wall time between status messages
EXIT_CONFIG_ERROR = 2
RESET_REFUSAL = ('a real robot is never reset: runs start wherever it stands '
                 '(ginko_adapter stands in for the simulator)')
EXECUTE_REFUSAL = ('ginko_adapter carries out one step per ActionCommand on '
                   'ginko/action_command; it offers no execute service')

#: Velocity commands as teleop tools and Nav2 publish them (reliable, keep last 10).
COMMAND_QOS = qos.reliable(10)


@dataclass
class _Command:
    """A command waiting for, or being carried out as, a step."""

    action: str
    id: int
    source: str
    key: tuple[int, int, int]  # (id, sec, nanosec): what a resend repeats


class AdapterNode(Node):
    """The robot, as GINKO's graph sees a simulator (see the module docstring).

    Raises AdapterError (RobotFileError among them) from the constructor when the robot file
    or a parameter is unusable (``main`` turns those into exit code 2).
    """

    def __init__(self, robot: Optional[Robot] = None, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        try:
            self._setup(robot)
        except BaseException:
            self.destroy_node()
            raise

    # -- set-up ---------------------------------------------------------------------------------

    def _setup(self, robot: Optional[Robot]) -> None:
        path = self.declare_parameter('robot', '', ParameterDescriptor(
            description='The robot file (YAML): sensors, actions, limits', read_only=True)).value
        self._first_episode = self.declare_parameter('first_episode', 0, ParameterDescriptor(
            description='Episode number of the first configuration (a restarted adapter is '
                        'given a fresh one, so that (episode, step) stays unique in a run)',
            read_only=True, integer_range=[IntegerRange(from_value=0, to_value=2**32 - 1,
                                                        step=1)])).value
        self._idle_period = self.declare_parameter(
            'idle_republish_period', 1.0, ParameterDescriptor(
                description='s without a step after which the last configuration is published '
                            'again, byte for byte (same step and episode: no step), as the '
                            'simulator does; 0: never', read_only=True)).value
        self._republish_at = 0.0
        self._frame_id = self.declare_parameter('frame_id', 'world', ParameterDescriptor(
            description='Frame of configurations', read_only=True)).value
        if robot is None:
            if not path:
                raise AdapterError('parameter robot: give the robot file, e.g. '
                                   '--ros-args -p robot:=my_robot.yaml')
            robot = load_robot(path)
        self.robot = robot
        if robot.use_sim_time:
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, True)])
        for action in robot.actions:
            check_limits(robot, action)
        self._readings = Readings(robot, time.monotonic())
        self._step = 0
        self._episode = self._first_episode
        self._published: Optional[Configuration] = None
        self._subscribers = 0
        self._queue: collections.deque[_Command] = collections.deque()
        self._current: Optional[tuple[_Command, ActionRun, tuple[float, ...]]] = None
        self._answered: collections.OrderedDict[str, tuple[tuple[int, int, int], tuple]] = \
            collections.OrderedDict()
        self._silent: dict[str, float] = {}
        self._next_silence_check = 0.0
        self._next_status = 0.0
        self.counts = {'steps': 0, 'refused_commands': 0, 'refused_readings': 0,
                       'stopped_at_geofence': 0, 'steps_without_readings': 0}
        self._closed = False

        self._commands: dict[str, tuple[Any, str]] = {}
        for topic, type_name in robot.command_topics:
            self._commands[topic] = (self.create_publisher(
                message_class(type_name), topic, COMMAND_QOS), type_name)
        self._messages = {a.name: conversions.action_command(a) for a in robot.actions}
        for topic, type_name in robot.topics:
            self.create_subscription(message_class(type_name), topic,
                                     functools.partial(self._on_sensor, topic),
                                     qos_profile_sensor_data)
        self._config_pub = self.create_publisher(Configuration, CONFIGURATION_TOPIC, qos.STREAM)
        self._executed_pub = self.create_publisher(ExecutedAction, EXECUTED_ACTION_TOPIC,
                                                   qos.STREAM)
        self._events_pub = self.create_publisher(MonitorEvent, EVENTS_TOPIC, qos.EVENTS)
        self._status_pub = self.create_publisher(String, STATUS_TOPIC, qos.LATCHED)
        self.create_subscription(ActionCommand, ACTION_COMMAND_TOPIC, self._on_command,
                                 qos.STREAM)
        self.create_service(GetWorld, GET_WORLD_SERVICE, self._on_get_world)
        self.create_service(Reset, RESET_SERVICE, self._on_reset)
        self.create_service(ExecuteAction, EXECUTE_SERVICE, self._on_execute)
        self.stop_robot()
        self.get_logger().info(
            f'robot {robot.name!r} ({robot.source}): sensors {list(robot.sensor_names)} from '
            f'{[t for t, _ in robot.topics]}, actions {list(robot.action_names)} on '
            f'{list(self._commands)}, rate {robot.rate:g} Hz, settle {robot.settle:g} s, '
            f'{"/clock" if robot.use_sim_time else "system"} time')

    # -- properties -------------------------------------------------------------------------------

    @property
    def step_count(self) -> int:
        """Steps carried out since start."""
        return self._step

    @property
    def busy(self) -> bool:
        """Whether a step is being carried out or waits."""
        return self._current is not None or bool(self._queue)

    @property
    def spin_timeout(self) -> float:
        """How long the spin loop may wait for a callback before :meth:`drive` runs again."""
        if self._current is not None:
            return min(0.25 / self.robot.rate, 0.01)
        return 0.05

    # -- sensors ----------------------------------------------------------------------------------

    def _now(self) -> int:
        return self._clock.now().nanoseconds

    def _on_sensor(self, topic: str, msg: Any) -> None:
        for line in self._readings.take(topic, msg, self._now(), time.monotonic()):
            self.counts['refused_readings'] += 1
            self.get_logger().warning(f'{line} (refused: never learned)',
                                      throttle_duration_sec=2.0)

    def _check_silence(self, wall: float) -> None:
        silent = dict(self._readings.silent(wall))
        now = self._now()
        for topic, age in silent.items():
            if topic not in self._silent:
                message = (f'sensor topic {topic} is silent: nothing for {age:.1f} s (more than '
                           f'stale_after {self.robot.stale_after:g} s); the robot is stopped and '
                           f'commands are refused until it publishes again')
                self._event('sensor_silent', message)
                self.stop_robot()
                if self._current is not None:
                    self._current[1].stop(f'sensor topic {topic} went silent', now)
        for topic in list(self._silent):
            if topic not in silent:
                self._event('sensor_resumed', f'sensor topic {topic} publishes again')
        for topic, age in silent.items():
            self.get_logger().warning(f'sensor topic {topic} silent for {age:.1f} s',
                                      throttle_duration_sec=5.0)
        self._silent = silent

    def _event(self, kind: str, message: str) -> None:
        values = self._published.values if self._published is not None else ()
        self._events_pub.publish(conversions.event_msg(kind, step=self._step, message=message,
                                                       configuration=values,
                                                       nanoseconds=self._now()))
        if kind == 'sensor_silent':  # (rclpy: one severity per logging call site)
            self.get_logger().warning(message)
        else:
            self.get_logger().info(message)

    # -- commands ---------------------------------------------------------------------------------

    def _on_command(self, msg: ActionCommand) -> None:
        command = _Command(msg.action, msg.id, msg.source,
                           (msg.id, msg.header.stamp.sec, msg.header.stamp.nanosec))
        if msg.id:
            if self._answer_again(command):
                return
            if any(c.source == command.source and c.key == command.key
                   for c in self._pending()):
                return  # a resend of a command being carried out: it is answered once, later
        if self.robot.action(command.action) is None:
            known = list(self.robot.action_names)
            self._reject(command, f'empty action: lock-step mode needs one of {known}'
                         if not command.action else
                         f'unknown action {command.action!r}; robot {self.robot.name!r} has '
                         f'{known}')
            return
        if len(self._queue) >= MAX_QUEUE:
            self._reject(command, f'{MAX_QUEUE} commands wait already; this one is refused')
            return
        self._queue.append(command)

    def _pending(self) -> list[_Command]:
        current = [self._current[0]] if self._current is not None else []
        return current + list(self._queue)

    def _answer_again(self, command: _Command) -> bool:
        last = self._answered.get(command.source)
        if last is None or last[0] != command.key:
            return False
        step, episode, action, success, message = last[1]
        self._executed_pub.publish(conversions.executed_msg(
            step=step, episode=episode, action=action, command_id=command.id,
            source=command.source, success=success, message=message, frame_id=self._frame_id,
            nanoseconds=self._now()))
        return True

    def _answer(self, command: _Command, *, success: bool, message: str) -> None:
        answer = (self._step, self._episode, command.action, success, message)
        self._executed_pub.publish(conversions.executed_msg(
            step=self._step, episode=self._episode, action=command.action,
            command_id=command.id, source=command.source, success=success, message=message,
            frame_id=self._frame_id, nanoseconds=self._now()))
        if command.id:
            self._answered[command.source] = (command.key, answer)
            self._answered.move_to_end(command.source)
            while len(self._answered) > MAX_SOURCES:
                self._answered.popitem(last=False)

    def _reject(self, command: _Command, message: str) -> None:
        """Answer a command with success=false; nothing moves and no configuration follows."""
        self.counts['refused_commands'] += 1
        self.get_logger().warning(f'refused command {command.id} ({command.action!r}) from '
                                  f'{command.source!r}: {message}', throttle_duration_sec=1.0)
        self._answer(command, success=False, message=message)

    # -- the loop ---------------------------------------------------------------------------------

    def drive(self) -> None:
        """Everything that is due now: silence checks, the first configuration, the step being
        carried out (its commands, its end), the next waiting command, the status."""
        wall = time.monotonic()
        if wall >= self._next_silence_check:
            self._next_silence_check = wall + SILENCE_CHECK
            self._check_silence(wall)
        self._publish_first_configuration()
        if self._current is not None:
            self._carry_on(wall)
        if self._current is None and self._queue:
            self._start(self._queue.popleft(), wall)
        if self._current is not None or self._published is None:
            self._republish_at = wall + self._idle_period  # moving: no republish
        elif self._idle_period > 0 and wall >= self._republish_at:
            self._republish_at = wall + self._idle_period
            self._config_pub.publish(self._published)  # the state again (ginko_sim README)
        if wall >= self._next_status:
            self._next_status = wall + STATUS_PERIOD
            self._publish_status()

    def _publish_first_configuration(self) -> None:
        """Step 0, once every sensor has read; again to late subscribers until the first step
        (the learner and the recorder may subscribe after it went out)."""
        if self._step != 0:
            return
        count = self._config_pub.get_subscription_count()
        if self._published is not None and count <= self._subscribers:
            return
        values, _ = self._readings.configuration()
        if values is None:
            return
        if self._published is None:
            self._published = conversions.configuration_msg(
                self.robot, step=0, episode=self._episode, values=values,
                frame_id=self._frame_id, nanoseconds=self._now())
        self._subscribers = count
        self._config_pub.publish(self._published)

    def _start(self, command: _Command, wall: float) -> None:
        action = self.robot.action(command.action)
        assert action is not None
        if self._silent:
            topics = ', '.join(f'{t} ({a:.1f} s)' for t, a in self._silent.items())
            self._reject(command, f'sensor topics silent: {topics}; not moving without them')
            return
        values, missing = self._readings.configuration()
        if values is None:
            self._reject(command, f'not ready: {missing}')
            return
        reason = refusal(self.robot, action, values)
        if reason:
            self._reject(command, reason)
            return
        check_limits(self.robot, action)
        now = self._now()
        run = ActionRun(duration_ns=int(action.duration * 1e9), rate=self.robot.rate,
                        settle_ns=int(self.robot.settle * 1e9), start_ns=now,
                        stale_after=self.robot.stale_after, wall=wall)
        self._current = (command, run, values)
        self._carry_on(wall)

    def _carry_on(self, wall: float) -> None:
        assert self._current is not None  # an action runs
        command, run, start = self._current
        now = self._now()
        if run.phase == 'command':
            latest = tuple(self._readings.values)
            if all(math.isfinite(v) for v in latest):
                reason = leaving(self.robot.bounds, self.robot.sensor_names, start, latest)
                if reason:
                    self.counts['stopped_at_geofence'] += 1
                    run.stop(f'stopped at the geofence: {reason}', now)
                    self.stop_robot(now)
        what = run.advance(now, wall)
        if what == 'command':
            self._publish_command(command.action, now)
        elif what == 'zero':
            self.stop_robot(now)
        elif what == 'read':
            values, _ = self._readings.configuration(since_ns=run.settled_ns)
            if values is not None:
                self._finish(command, values, run.stopped)
        elif what == 'expired':
            _, missing = self._readings.configuration(since_ns=run.settled_ns)
            self._finish(command, None, f'the step moved the robot but its configuration '
                                        f'could not be read: {missing} within stale_after '
                                        f'{self.robot.stale_after:g} s; not learned')

    def _publish_command(self, action_name: str, now: int) -> None:
        action = self.robot.action(action_name)
        assert action is not None  # checked when the command came in
        publisher, _ = self._commands[action.topic]
        publisher.publish(conversions.stamped(self._messages[action_name], now))

    def _finish(self, command: _Command, values: Optional[Sequence[float]],
                message: str) -> None:
        self._current = None
        self._step += 1
        self.counts['steps'] += 1
        if values is None:
            self.counts['steps_without_readings'] += 1
            self.get_logger().warning(f'step {self._step} ({command.action}): {message}',
                                      throttle_duration_sec=1.0)
            self._answer(command, success=False, message=message)
            return
        self._published = conversions.configuration_msg(
            self.robot, step=self._step, episode=self._episode, values=values,
            frame_id=self._frame_id, nanoseconds=self._now())
        self._config_pub.publish(self._published)
        self._answer(command, success=True, message=message)

    def stop_robot(self, now: Optional[int] = None) -> None:
        """A zero command on every command topic of the robot."""
        if self._closed:
            return
        stamp = self._now() if now is None else now
        for publisher, type_name in self._commands.values():
            publisher.publish(conversions.stamped(conversions.zero_command(type_name), stamp))

    def close(self, wait: float = 1.0) -> None:
        """Stop the robot and wait (at most ``wait`` s) until the zero commands are delivered;
        nothing is published after."""
        if self._closed:
            return
        try:
            self.stop_robot()
            for publisher, _ in self._commands.values():
                publisher.wait_for_all_acked(Duration(seconds=wait))
        except Exception:  # noqa: BLE001 - a context shut down under us: nothing more to do
            pass
        self._closed = True

    # -- status and services ----------------------------------------------------------------------

    def status(self) -> dict:
        """The adapter's state, as published on ginko/adapter/status."""
        current = self._current[0].action if self._current is not None else ''
        return {'robot': self.robot.name, 'step': self._step, 'episode': self._episode,
                'executing': current, 'waiting': len(self._queue),
                'configuration': list(self._published.values) if self._published else None,
                'silent': {t: round(a, 2) for t, a in self._silent.items()},
                'refusals': [r for r in self._readings.refusals if r], **self.counts}

    def _publish_status(self) -> None:
        self._status_pub.publish(String(data=json.dumps(self.status())))

    def _on_get_world(self, request: GetWorld.Request,
                      response: GetWorld.Response) -> GetWorld.Response:
        _, missing = self._readings.configuration()
        return conversions.fill_get_world(response, self.robot, self._published,
                                          f'not ready: {missing}' if missing else 'not ready')

    def _on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        self.get_logger().warning(f'refused a reset: {RESET_REFUSAL}', throttle_duration_sec=5.0)
        response.success = False
        response.message = RESET_REFUSAL
        if self._published is not None:
            response.configuration = self._published
        return response

    def _on_execute(self, request: ExecuteAction.Request,
                    response: ExecuteAction.Response) -> ExecuteAction.Response:
        response.success = False
        response.message = EXECUTE_REFUSAL
        if self._published is not None:
            response.configuration = self._published
        return response


def main(args: Sequence[str] | None = None) -> int:
    """Run the adapter; 0 on SIGINT/SIGTERM, 2 on a bad robot file or parameter."""
    rclpy.init(args=list(args) if args is not None else None,
               signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []

    def on_signal(signum, frame) -> None:
        stop.append(signum)

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    node: AdapterNode | None = None
    code = 0
    try:
        node = AdapterNode()
        atexit.register(node.close, 0.2)  # an exit this loop does not see still stops the robot
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop and rclpy.ok():
            executor.spin_once(timeout_sec=node.spin_timeout)
            node.drive()
    except AdapterError as err:
        rclpy.logging.get_logger(NODE_NAME).error(' '.join(str(err).split()))
        code = EXIT_CONFIG_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except Exception as err:  # noqa: BLE001 - stop the robot, say why in one line, exit 1
        rclpy.logging.get_logger(NODE_NAME).error(
            f'stopping the robot after an unexpected error: {type(err).__name__}: {err}')
        code = 1
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return code


if __name__ == '__main__':
    sys.exit(main())
