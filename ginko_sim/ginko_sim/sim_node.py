"""ROS 2 node wrapping the simulator: configurations out, action commands in.

Interface (names relative, so ``--ros-args -r __ns:=/NAME`` puts the graph under ``/NAME/``;
without a namespace they are the ``/ginko/...`` below):

- publishes ``/ginko/configuration`` (ginko_msgs/Configuration) after every action step and every
  reset, and once at start (step 0); ``/ginko/executed_action`` (ginko_msgs/ExecutedAction) for
  every command, ``success=false`` with a message for rejected ones (then no configuration
  follows). Both reliable, keep last 1000, volatile: lock-step learning needs every reading.
  While no step happens for ``idle_republish_period`` s (default 1), the last configuration is
  published again, byte for byte: the same header stamp, step and episode. A Configuration
  whose (episode, step) is the last one is the current state again, never a step, so the
  learner, the recorder and the monitor skip it; ``ros2 topic echo /ginko/configuration``
  (a volatile subscriber) shows the robot's state on an idle graph, as a robot's topics do.
- subscribes ``/ginko/action_command`` (ginko_msgs/ActionCommand), reliable, keep last 1000.
- services ``/ginko/sim/reset`` (Reset), ``/ginko/sim/get_world`` (GetWorld),
  ``/ginko/sim/execute`` (ExecuteAction).
- latched (transient local, reliable, depth 1) ``/ginko/world_markers``
  (visualization_msgs/MarkerArray) and ``/ginko/robot_marker`` (visualization_msgs/Marker).

Modes: ``lockstep`` (each command is one step and exactly one Configuration) and ``realtime``
(a timer at ``rate_hz`` executes the held action; an empty action stops the robot).
In lock-step mode a command that repeats its source's last one (same nonzero ``id``, same
``header.stamp``) is a resend after a lost answer: its ExecutedAction is published again and
nothing moves. Commands with ``id`` 0 (e.g. from ``ros2 topic pub``) always execute.

Bounded against hostile peers (issue 17): at most ``max_command_rate`` commands a second
(``ginko_sim.rate_limit``; more are answered success=false), actions and sources of at most
``MAX_NAME_LENGTH`` characters, and the last answers of the ``MAX_SOURCES`` most recent sources.

With ``standard_interfaces`` the node is a plain ROS mobile base instead (/odom, /scan, /tf,
/clock out, /cmd_vel in: ``ginko_sim.standard_interfaces``) and offers none of the above but
the markers; GINKO then runs on it through a robot file and ``ginko_adapter``.

Exit codes: 0 on SIGINT or SIGTERM, 2 on a bad world file or parameter (one error line).
"""
from __future__ import annotations

import os
import sys
import time
from collections import OrderedDict
from typing import Any, Sequence

import rclpy
from ginko_msgs.msg import ActionCommand, Configuration, ExecutedAction
from ginko_msgs.srv import ExecuteAction, GetWorld, Reset
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from visualization_msgs.msg import Marker, MarkerArray

try:
    from rclpy.experimental import EventsExecutor
except ImportError:  # older rclpy
    EventsExecutor = None  # type: ignore[assignment]

from ginko_ros import cdr, qos

from ginko_sim import conversions
from ginko_sim.errors import (GinkoSimError, InvalidConfigurationError, InvalidSettingError,
                              UndefinedActionError)
from ginko_sim.physics import Simulator
from ginko_sim.rate_limit import TokenBucket
from ginko_sim.standard_interfaces import StandardInterfaces
from ginko_sim.world import load_world, resolve_world

NODE_NAME = 'ginko_sim'
CONFIGURATION_TOPIC = 'ginko/configuration'
EXECUTED_ACTION_TOPIC = 'ginko/executed_action'
ACTION_COMMAND_TOPIC = 'ginko/action_command'
WORLD_MARKERS_TOPIC = 'ginko/world_markers'
ROBOT_MARKER_TOPIC = 'ginko/robot_marker'
RESET_SERVICE = 'ginko/sim/reset'
GET_WORLD_SERVICE = 'ginko/sim/get_world'
EXECUTE_SERVICE = 'ginko/sim/execute'
MODES = ('lockstep', 'realtime')
MAX_EXECUTE_REPEAT = 100_000
#: Bounds on what a peer can make the node hold or echo (issue 17): the longest command
#: ``source`` and ``action`` taken (longer ones are refused, echoed cut), and the sources whose
#: last answer is kept for resends (the least recently used is forgotten first).
MAX_NAME_LENGTH = 256
MAX_SOURCES = 1024
EXIT_CONFIG_ERROR = 2


def _descriptor(description: str, *, floating: tuple[float, float] | None = None,
                integer: tuple[int, int] | None = None) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=description, read_only=True)
    if floating is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=floating[0], to_value=floating[1], step=0.0)]
    if integer is not None:
        descriptor.integer_range = [IntegerRange(from_value=integer[0], to_value=integer[1],
                                                 step=1)]
    return descriptor


#: name -> (default, descriptor). Read-only: the world is built once at start.
PARAMETERS: dict[str, tuple[Any, ParameterDescriptor]] = {
    'world': ('default', _descriptor(
        "World to simulate: a shipped world's name (default, noisy, ranges, diffdrive) or a "
        'YAML path.')),
    'mode': ('lockstep', _descriptor(
        'lockstep: each command is one step and one configuration, as fast as the graph goes; '
        'realtime: a timer at rate_hz executes the last commanded action.')),
    'rate_hz': (10.0, _descriptor('Action steps per second in realtime mode.',
                                  floating=(0.1, 1000.0))),
    'step_size': (0.0, _descriptor("Distance of one action step; 0 keeps the world's.",
                                   floating=(0.0, 100.0))),
    'first_episode': (0, _descriptor(
        'Episode number of the start configuration; resets count on from it (a restarted '
        'simulator is given a fresh one, so that (episode, step) stays unique in a run).',
        integer=(0, 2**32 - 1))),
    'seed': (-1, _descriptor("Seed of sensor noise and slip; -1 keeps the world's.",
                             integer=(-1, 2**31 - 1))),
    'noise_scale': (1.0, _descriptor(
        "Multiplies every sensor's noise sigma of the world; 0 turns noise off.",
        floating=(0.0, 100.0))),
    'frame_id': ('world', _descriptor('Frame of configurations and markers.')),
    'publish_markers': (True, _descriptor(
        'Publish the latched world markers and the robot marker.')),
    'marker_rate_hz': (10.0, _descriptor(
        'Rate of the robot marker while it moves; 0 publishes it with every configuration.',
        floating=(0.0, 1000.0))),
    'idle_republish_period': (1.0, _descriptor(
        'While no step happens for this many s, publish the last configuration again, byte for '
        'byte (same stamp, step and episode: the current state, never a step), so that '
        '`ros2 topic echo` shows it on an idle graph; 0: never.', floating=(0.0, 3600.0))),
    'max_command_rate': (3000.0, _descriptor(
        'Commands per second the simulator executes at most (a token bucket of '
        'command_burst); more are answered success=false and nothing moves. The graph runs '
        'at ~2,300 steps/s, so this binds only under a flood; 0 disables it.',
        floating=(0.0, 1e6))),
    'command_burst': (1000, _descriptor(
        'Commands executed at once above max_command_rate before the limit binds.',
        integer=(1, 1_000_000))),
    'standard_interfaces': (False, _descriptor(
        'Speak the interfaces of a ROS mobile base instead of GINKO\'s lock-step ones: /odom, '
        '/scan, /tf, /clock out, /cmd_vel in (ginko_sim.standard_interfaces); GINKO then runs '
        'on it through a robot file and ginko_adapter.')),
}


class SimNode(Node):
    """The simulated robot as a node; every bad command is answered, none stops the node.

    Raises WorldFileError or InvalidSettingError from the constructor when the world or a
    parameter is unusable (``main`` turns those into exit code 2).
    """

    def __init__(self, *, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    # -- set-up ------------------------------------------------------------------------------

    def _setup(self) -> None:
        params = self._declare_parameters()
        mode = params['mode']
        if mode not in MODES:
            raise InvalidSettingError(f'parameter mode: expected one of {list(MODES)}, '
                                        f'got {mode!r}')
        world = load_world(params['world'])
        self._world_yaml = resolve_world(params['world']).read_text()
        step_size = params['step_size'] or None
        seed = None if params['seed'] < 0 else params['seed']
        self._sim = Simulator(world, seed=seed, step_size=step_size,
                              noise_scale=params['noise_scale'])
        self._world = world
        self._mode = mode
        self._frame_id = params['frame_id']
        self._names = world.sensor_names
        self._action_index = {name: i for i, name in enumerate(world.action_names)}
        self._step = 0
        self._episode = params['first_episode']
        self._held: tuple[int, str, int, str] | None = None  # realtime: index, name, id, source
        # Lock-step: the last command of each source (the MAX_SOURCES most recent) and what
        # answered it, so that a resend (same nonzero id and stamp, after a lost answer) is
        # answered again, not executed again.
        self._answered: OrderedDict[str, tuple[tuple[int, int, int], tuple]] = OrderedDict()
        self._commands = TokenBucket(rate=params['max_command_rate'],
                                     burst=params['command_burst'])
        # The two stream messages go out as CDR bytes made here (ginko_ros.cdr): rclpy's
        # conversion of a Python message costs as much again as the publish itself.
        self._config_cdr = cdr.ConfigurationEncoder(self._names, self._frame_id)
        self._executed_cdr = cdr.ExecutedActionEncoder(self._frame_id)
        self._last_executed: tuple = (0, 0, '', False, '')  # step, episode, action, ok, message

        self._standard = bool(params['standard_interfaces'])
        self._markers = bool(params['publish_markers'])
        self._marker_every_step = self._markers and params['marker_rate_hz'] == 0.0
        self._marker_dirty = True
        if self._markers:
            self._world_markers_pub = self.create_publisher(MarkerArray, WORLD_MARKERS_TOPIC,
                                                            qos.LATCHED)
            self._robot_marker_pub = self.create_publisher(Marker, ROBOT_MARKER_TOPIC,
                                                           qos.LATCHED)
            self._robot_marker = conversions.make_robot_marker(world, self._frame_id)
            if not self._marker_every_step:
                self.create_timer(1.0 / params['marker_rate_hz'], self._on_marker_timer)

        if self._markers:
            self._world_markers_pub.publish(conversions.world_markers(
                world, self._frame_id, self._clock.now().nanoseconds))
        self.get_logger().info(
            f'world {world.name!r} ({world.source}), mode '
            f'{"standard interfaces" if self._standard else mode}, sensors {list(self._names)}, '
            f'actions {list(world.action_names)}, step {self._sim.step_size}, '
            f'seed {self._sim.seed}')
        if self._standard:  # a plain ROS robot: no GINKO interface at all
            self.standard = StandardInterfaces(self, self._sim, world_frame=self._frame_id,
                                               on_moved=self._moved)
            return
        self._config_pub = self.create_publisher(Configuration, CONFIGURATION_TOPIC, qos.STREAM)
        self._executed_pub = self.create_publisher(ExecutedAction, EXECUTED_ACTION_TOPIC,
                                                   qos.STREAM)
        # Raw, decoded by ginko_ros.cdr: half the cost of rclpy's conversion on every step.
        self.create_subscription(ActionCommand, ACTION_COMMAND_TOPIC, self._on_raw_command,
                                 qos.STREAM, raw=True)
        self._undecodable = 0
        self.create_service(Reset, RESET_SERVICE, self._on_reset)
        self.create_service(GetWorld, GET_WORLD_SERVICE, self._on_get_world)
        self.create_service(ExecuteAction, EXECUTE_SERVICE, self._on_execute)
        if mode == 'realtime':
            self.create_timer(1.0 / params['rate_hz'], self._on_realtime_tick)
        self._idle_period = params['idle_republish_period']
        self._last_configuration = b''
        self._published_at = 0.0  # monotonic s of the last configuration (a step's or reset's)
        self._publish_configuration(self._clock.now().nanoseconds)
        if self._idle_period > 0:
            self.create_timer(self._idle_period, self._on_idle_tick)

    def _declare_parameters(self) -> dict[str, Any]:
        """Declare every parameter once; bad overrides become InvalidSettingError."""
        values: dict[str, Any] = {}
        for name, (default, descriptor) in PARAMETERS.items():
            try:
                values[name] = self.declare_parameter(name, default, descriptor).value
            except ParameterException as err:  # wrong type, out of range, ...
                detail = ' '.join(str(err).split())
                raise InvalidSettingError(f'parameter {name}: {detail}') from err
        return values

    # -- properties --------------------------------------------------------------------------

    @property
    def simulator(self) -> Simulator:
        """The wrapped pure simulator."""
        return self._sim

    @property
    def step_count(self) -> int:
        """Action steps executed since start."""
        return self._step

    @property
    def episode(self) -> int:
        """Resets so far."""
        return self._episode

    # -- hot path ------------------------------------------------------------------------------

    def _on_raw_command(self, data: bytes) -> None:
        try:
            msg = cdr.decode_command(data)
        except cdr.CdrError as err:
            self._undecodable += 1
            self.get_logger().warning(f'ignored {self._undecodable} undecodable commands; the '
                                      f'last: {err}', throttle_duration_sec=1.0)
            return
        self._on_command(msg)

    def _on_command(self, msg: cdr.CommandFields) -> None:
        """An ActionCommand: one step now (lock-step) or the new held action (real-time)."""
        action = msg.action
        if len(action) > MAX_NAME_LENGTH or len(msg.source) > MAX_NAME_LENGTH:
            self._reject(action[:MAX_NAME_LENGTH], msg.id, msg.source[:MAX_NAME_LENGTH],
                         f'action of {len(action)} and source of {len(msg.source)} characters:'
                         f' at most {MAX_NAME_LENGTH} each')
            return
        index = self._action_index.get(action)
        if index is None:
            if action == '' and self._mode == 'realtime':
                self._held = None  # stop
                return
            if not (msg.id and self._answer_again(msg)):
                self._reject(action, msg.id, msg.source, self._unknown_action_message(action))
                if msg.id:
                    self._remember_answer(msg)
            return
        if self._mode == 'realtime':
            self._held = (index, action, msg.id, msg.source)
            return
        if msg.id and self._answer_again(msg):
            return
        if not self._commands.take(time.monotonic()):
            self._reject(action, msg.id, msg.source, self._rate_message())
            return  # not remembered: its resend may run once the rate allows
        self._execute(index, action, msg.id, msg.source)
        if msg.id:
            self._remember_answer(msg)

    def _answer_again(self, msg: cdr.CommandFields) -> bool:
        """Re-publish the answer of a resent command (lost answers are resent, never re-run)."""
        last = self._answered.get(msg.source)
        if last is None or last[0] != (msg.id, msg.sec, msg.nanosec):
            return False
        step, episode, action, success, message = last[1]
        self._publish_executed(step=step, episode=episode, action=action, command_id=msg.id,
                               source=msg.source, success=success, message=message,
                               nanoseconds=self._clock.now().nanoseconds)
        return True

    def _remember_answer(self, msg: cdr.CommandFields) -> None:
        answered = self._answered
        answered[msg.source] = ((msg.id, msg.sec, msg.nanosec), self._last_executed)
        answered.move_to_end(msg.source)
        if len(answered) > MAX_SOURCES:
            answered.popitem(last=False)

    def _publish_executed(self, *, step: int, episode: int, action: str, command_id: int,
                          source: str, success: bool, message: str, nanoseconds: int) -> None:
        self._last_executed = (step, episode, action, success, message)
        self._executed_pub.publish(self._executed_cdr.encode(
            step=step, episode=episode, action=action, command_id=command_id, source=source,
            success=success, message=message, nanoseconds=nanoseconds))

    def _execute(self, index: int, action: str, command_id: int, source: str) -> None:
        """One action step: physics, then its Configuration, then its ExecutedAction."""
        values = self._sim.step_index(index)
        self._step += 1
        # The node clock's time: system time unless /clock drives it (use_sim_time), read
        # directly then (rclpy's Clock.now() costs ~6 us, ~1 % of a lock-step step).
        now = self._clock.now().nanoseconds if self._clock.ros_time_is_active \
            else time.time_ns()
        self._publish_configuration(now, values)
        self._publish_executed(step=self._step, episode=self._episode, action=action,
                               command_id=command_id, source=source, success=True, message='',
                               nanoseconds=now)

    def _publish_configuration(self, now: int, values: Sequence[float] | None = None) -> None:
        if values is None:
            values = self._sim.readings()
        data = self._config_cdr.encode(step=self._step, values=values, episode=self._episode,
                                       nanoseconds=now)
        self._config_pub.publish(data)
        self._last_configuration = data
        self._published_at = time.monotonic()
        if self._markers:
            if self._marker_every_step:
                self._publish_robot_marker(now)
            else:
                self._marker_dirty = True

    def _publish_robot_marker(self, now: int) -> None:
        self._robot_marker_pub.publish(conversions.fill_robot_marker(
            self._robot_marker, self._sim.pose, now))
        self._marker_dirty = False

    def _moved(self) -> None:
        if self._marker_every_step:
            self._publish_robot_marker(self._clock.now().nanoseconds)
        else:
            self._marker_dirty = True

    def _on_marker_timer(self) -> None:
        if self._marker_dirty:
            self._publish_robot_marker(self._clock.now().nanoseconds)

    def _on_idle_tick(self) -> None:
        """The current configuration again when nothing moved for a period (a republish:
        the same bytes, so (episode, step) and the stamp say it is no step)."""
        if time.monotonic() - self._published_at >= self._idle_period * 0.999:
            self._config_pub.publish(self._last_configuration)

    def _on_realtime_tick(self) -> None:
        held = self._held
        if held is not None:
            self._execute(*held)

    # -- errors --------------------------------------------------------------------------------

    def _unknown_action_message(self, action: str) -> str:
        if action == '':
            return (f'empty action: lock-step mode needs one of '
                    f'{list(self._world.action_names)}')
        shown = repr(action[:MAX_NAME_LENGTH]) + ('...' if len(action) > MAX_NAME_LENGTH else '')
        return str(UndefinedActionError(
            f'unknown action {shown}; world {self._world.name!r} has '
            f'{list(self._world.action_names)}'))

    def _rate_message(self) -> str:
        bucket = self._commands
        return (f'rate limit: at most {bucket.rate:g} commands/s (burst {bucket.burst}); '
                f'not executed ({bucket.refused} refused so far), send it again')

    def _reject(self, action: str, command_id: int, source: str, message: str) -> None:
        """Answer a bad command with success=false; nothing moves and no configuration follows."""
        self.get_logger().warning(f'rejected command {command_id} from {source!r}: {message}',
                                  throttle_duration_sec=1.0)
        self._publish_executed(step=self._step, episode=self._episode, action=action,
                               command_id=command_id, source=source, success=False,
                               message=message, nanoseconds=self._clock.now().nanoseconds)

    # -- services ------------------------------------------------------------------------------

    def _current_configuration(self, now: int) -> Configuration:
        return conversions.configuration_msg(self._names, self._frame_id, step=self._step,
                                             values=self._sim.readings(),
                                             episode=self._episode, nanoseconds=now)

    def _on_reset(self, request: Reset.Request, response: Reset.Response) -> Reset.Response:
        """Reset to a configuration or the start; a new episode; the robot stops (real-time)."""
        target = conversions.reset_target(request)
        try:
            self._sim.reset(target)
        except InvalidConfigurationError as err:
            self.get_logger().warning(f'rejected reset to {str(target)[:200]}: '
                                      f'{str(err)[:300]}', throttle_duration_sec=1.0)
            response.success = False
            response.message = str(err)
            response.configuration = self._current_configuration(
                self._clock.now().nanoseconds)
            return response
        self._episode += 1
        self._held = None
        now = self._clock.now().nanoseconds
        self._publish_configuration(now)
        response.success = True
        response.message = ''
        response.configuration = self._current_configuration(now)
        return response

    def _on_get_world(self, request: GetWorld.Request,
                      response: GetWorld.Response) -> GetWorld.Response:
        response = conversions.fill_get_world(response, self._sim)
        response.configuration = self._current_configuration(
            self.get_clock().now().nanoseconds)
        response.world_yaml = self._world_yaml
        return response

    def _on_execute(self, request: ExecuteAction.Request,
                    response: ExecuteAction.Response) -> ExecuteAction.Response:
        """Execute an action ``repeat`` times, publishing every step as a command would."""
        action = request.action
        index = self._action_index.get(action)
        repeat = max(1, request.repeat)
        message = ''
        if index is None:
            message = self._unknown_action_message(action)
        elif repeat > MAX_EXECUTE_REPEAT:
            message = f'repeat {repeat} is too large; at most {MAX_EXECUTE_REPEAT} per call'
        if message:
            self.get_logger().warning(f'rejected execute: {message}')
            response.success = False
            response.message = message
        else:
            for _ in range(repeat):
                self._execute(index, action, 0, 'execute')  # type: ignore[arg-type]
            response.success = True
            response.message = ''
        response.configuration = self._current_configuration(self._clock.now().nanoseconds)
        return response


def make_executor(context: Context) -> Executor:
    """The fastest executor that works here: rclpy's EventsExecutor, else the single-threaded.

    Measured on the lock-step path it is about 1.5-2x faster than SingleThreadedExecutor.
    """
    if EventsExecutor is not None and os.environ.get('GINKO_SIM_EXECUTOR', '') != 'single':
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(node: Node) -> None:
    """Spin one node until its context shuts down (SIGINT, SIGTERM).

    A ``spin_once`` loop, not ``executor.spin()``: the EventsExecutor's ``spin()`` was seen
    spinning at 100 % CPU without answering here.
    """
    executor = make_executor(node.context)
    executor.add_node(node)
    try:
        while node.context.ok():
            executor.spin_once(timeout_sec=0.5)
    finally:
        executor.remove_node(node)


def main(args: Sequence[str] | None = None) -> int:
    """Run the simulator node; 0 on SIGINT/SIGTERM, 2 on a bad world file or parameter."""
    rclpy.init(args=list(args) if args is not None else None)
    node: SimNode | None = None
    code = 0
    try:
        node = SimNode()
        spin(node)
    except GinkoSimError as err:  # WorldFileError, InvalidSettingError: configuration
        rclpy.logging.get_logger(NODE_NAME).error(' '.join(str(err).split()))
        code = EXIT_CONFIG_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except Exception:
        if rclpy.ok():
            raise
        code = 0  # a signal arrived while starting up: rclpy objects fail on a shut-down context
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
