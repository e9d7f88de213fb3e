"""learner_node: GINKO's induction component as a ROS 2 node (the PLS learner service).

Builds experiences from /ginko/configuration and /ginko/executed_action, learns them into the
region memory, journals every experience in the run folder before acknowledging it on
/ginko/learner/status, and restores the journal on start: a learner killed and restarted loses
no acknowledged experience. Serves /ginko/classify, /ginko/get_model and /ginko/relearn, and
publishes the model (latched /ginko/model) and region markers (latched /ginko/region_markers).
"""
from __future__ import annotations

import json
import sys
import time
from collections import deque
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, Optional

import rclpy
from ginko_msgs.msg import Configuration, ExecutedAction, Experience, LearnerStatus
from ginko_msgs.msg import Model as ModelMsg
from ginko_msgs.srv import Classify, GetModel, GetWorld, Relearn
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy._rclpy_pybind11 import RCLError  # type: ignore[import-not-found]
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from ginko_learner.box import Box
from ginko_learner.conversions import ModelMessages, region_to_msg
from ginko_learner.errors import GinkoError
from ginko_learner.experience import ExperienceBuilder
from ginko_learner.initial_model import default_initial_model_path, initial_model_of
from ginko_learner.journal import ExperienceJournal
from ginko_learner.memory import RegionMemory
from ginko_learner.parameters import LearnerParameters, NodeSettings
from ginko_learner.plausibility import REASONS, StepLedger, refusal
from ginko_learner.replay import (apply_relearn, check_relearn, memory_from_parameters,
                                  replay_journal)
from ginko_ros import qos
from ginko_ros.calls import AskAgain
from ginko_ros.cdr import (CdrError, ConfigurationFields, ExecutedFields, decode_configuration,
                           decode_executed)
from ginko_ros.streams import UndecodableLog, take_queued

#: s the spin loop pauses between wake-ups, so stream messages are taken in batches: 10 ms (up
#: to ~40 messages at the graph's rate) took 0.7 s less CPU per 20,000-step wander than 2 ms;
#: services wait at most this long more (acknowledgements go out every publish_period anyway).
BATCH_PERIOD = 0.010
MAX_LOG = 300  # characters of a peer's text in one log line
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's name of a node not discovered yet
UNDECIDED = 10_000  # experiences kept while the streams' publishers are not known yet
SEED_RESEND_AFTER = 2.0  # s without an answer to the seeding GetWorld before asking again
JOURNAL_NAME = 'experiences.jsonl'


def build_memory(params: LearnerParameters, journal: Path | None
                 ) -> tuple[RegionMemory, int, int, int]:
    """A memory from parameters, with every journalled entry learned again, in order.

    Returns the memory, the number of experiences restored and the last (step, episode).
    """
    memory = memory_from_parameters(params)
    if journal is None or not journal.exists():
        return memory, 0, 0, 0
    return (memory, *replay_journal(memory, journal))


def _descriptor(about: dict) -> ParameterDescriptor:
    """A declared parameter's descriptor from its field's metadata (ginko_learner.parameters)."""
    descriptor = ParameterDescriptor(description=about['description'])
    if about['integer_range'] is not None:
        lo, hi = about['integer_range']
        descriptor.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
    if about['floating_point_range'] is not None:
        lo, hi = about['floating_point_range']
        descriptor.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi)]
    return descriptor


class LearnerNode(Node):
    """Thin ROS wrapper of RegionMemory: topics in, services and latched model out."""

    def __init__(self) -> None:
        super().__init__('ginko_learner')
        # Every parameter, its default, description and range from ginko_learner.parameters;
        # the initial model's default is the shipped file, resolved here.
        defaults: dict[str, Any] = {'initial_model': str(default_initial_model_path()),
                    'executors': list(NodeSettings().executors)}
        for table in (LearnerParameters, NodeSettings):
            for f in fields(table):
                self.declare_parameter(f.name, defaults.get(f.name, f.default),
                                       _descriptor(dict(f.metadata)))
        values = {f.name: self.get_parameter(f.name).value
                  for table in (LearnerParameters, NodeSettings) for f in fields(table)}
        learning = LearnerParameters.from_mapping(
            {f.name: values[f.name] for f in fields(LearnerParameters)})
        if not learning.initial_model:  # set empty: the shipped one, as by default
            learning = replace(learning, initial_model=defaults['initial_model'])
        params = {**values, 'initial_model': learning.initial_model}
        self._params = params
        run_dir = params['run_dir']
        journal_path = Path(run_dir) / 'memory' / JOURNAL_NAME if run_dir else None
        start = time.monotonic()
        self.memory, restored, self._last_step, self._last_episode = build_memory(
            learning, journal_path)
        self._journal = ExperienceJournal(journal_path) if journal_path else None
        self._acknowledged = restored
        if restored:
            self.get_logger().info(
                f'restored {restored} experiences from {journal_path} in '
                f'{time.monotonic() - start:.2f} s')
        self._builder = ExperienceBuilder()
        # Only real experiences (ginko_learner.plausibility): each (episode, step) once, in
        # order, with plausible values, and only while one node (the executor) publishes both
        # streams: a second publisher's steps cannot be told from the executor's.
        self._limits = learning.limits()
        self._ledger = StepLedger(
            last=(self._last_episode, self._last_step) if restored else None)
        self._refused = {reason: 0 for reason in (*REASONS, 'several publishers')}
        self._refusal_logged: dict[str, float] = {}  # reason -> when last logged
        self._publisher_counts: tuple[int, ...] = (-1, -1)
        # Why the streams cannot be trusted now; '': executors only; None: not known yet (a
        # publisher's endpoint is discovered a moment before its node's name).
        self._foreign: str | None = None
        self._undecided: deque = deque(maxlen=UNDECIDED)
        self._executors = frozenset(params['executors'])
        self._sensor_names = list(self.memory.sensor_names)
        self._names_warned = False
        self._published_version = -1
        self._published_known: Optional[Box] = None
        self._messages = ModelMessages()  # unchanged regions keep their messages

        # Each stream callback also takes whatever else is queued on both streams (see
        # ginko_ros.streams): one executor wake-up per batch instead of one per message.
        # The streams are taken raw and decoded here (ginko_ros.cdr, as from a bag): rclpy's
        # conversion to Python messages was the learner's largest cost per step.
        self._streams = [
            self.create_subscription(Configuration, 'ginko/configuration',
                                     self._on_configuration_batch, qos.LEARNER_STREAM,
                                     raw=True),
            self.create_subscription(ExecutedAction, 'ginko/executed_action',
                                     self._on_executed_batch, qos.LEARNER_STREAM, raw=True)]
        self._undecodable = UndecodableLog(self.get_logger(), CdrError)
        # As resolved (in the node's namespace): what the publisher check counts and logs name.
        self._stream_topics = tuple(s.topic_name for s in self._streams)
        self._model_pub = self.create_publisher(ModelMsg, 'ginko/model', qos.LATCHED)
        self._marker_pub = self.create_publisher(MarkerArray, 'ginko/region_markers',
                                                 qos.LATCHED)
        self._misclassified_pub = self.create_publisher(
            Experience, 'ginko/learner/misclassified', qos.EVENTS)
        self._status_pub = self.create_publisher(LearnerStatus, 'ginko/learner/status',
                                                 qos.STATUS)
        # The learner's own parameters and initial model, latched: a recorded bag carries them,
        # so `scripts/ginko relearn BAG` reproduces this learner exactly.
        self._params_pub = self.create_publisher(String, 'ginko/learner/parameters',
                                                 qos.LATCHED)
        self._params_pub.publish(String(data=json.dumps(self.learning_parameters())))
        self._relearn_pub = self.create_publisher(String, 'ginko/learner/relearns',
                                                  qos.RELEARNS)
        self.create_service(Classify, 'ginko/classify', self._classify)
        self.create_service(GetModel, 'ginko/get_model', self._get_model)
        self.create_service(Relearn, 'ginko/relearn', self._relearn)
        self.create_timer(params['publish_period'], self._tick)
        # The simulator's first configuration may be published before this subscription
        # matched: ask the simulator for its current one so the first experience is not lost.
        self._world_client = self.create_client(GetWorld, 'ginko/sim/get_world')
        self._seed = AskAgain(self._world_client, GetWorld.Request(),
                              retry_every=SEED_RESEND_AFTER)
        self._seed_pending = False  # a GetWorld call in flight
        self._seed_timer = self.create_timer(0.5, self._seed_configuration)
        self._seed_configuration()
        self._tick()

    def learning_parameters(self) -> dict:
        """Everything that decides what this learner learns from a stream of experiences."""
        m = self.memory
        found = m.noise_estimate
        return {'repartitioning': m.repartitioning, 'consistency': m.consistency,
                'boundary': m.boundary, 'passive_interval': m.passive_interval,
                'dead_band': list(m.requested_dead_band), 'sensor_names': list(m.sensor_names),
                'max_abs_value': self._limits.max_abs_value,
                'max_change': self._limits.max_change,
                'initial_model': initial_model_of(self._params['initial_model']).as_dict(),
                'dead_band_found': list(m.dead_band) if found else None,
                'noise_sigma_found': list(found.sigma) if found else None}

    # --- topics ---------------------------------------------------------------------------
    def _on_configuration_batch(self, data: bytes) -> None:
        self._check_publishers()
        self._on_raw_configuration(data)
        self._take_queued()

    def _on_executed_batch(self, data: bytes) -> None:
        self._check_publishers()
        self._on_raw_executed(data)
        self._take_queued()

    def _take_queued(self) -> None:
        take_queued(((self._streams[0], self._on_raw_configuration),
                     (self._streams[1], self._on_raw_executed)))

    def _on_raw_configuration(self, data: bytes) -> None:
        self._undecodable.handle(data, decode_configuration, '/ginko/configuration',
                                 self._on_configuration)

    def _on_raw_executed(self, data: bytes) -> None:
        self._undecodable.handle(data, decode_executed, '/ginko/executed_action',
                                 self._on_executed)

    def _on_configuration(self, msg: Configuration | ConfigurationFields) -> None:
        if list(msg.names) != self._sensor_names:
            if not self._names_warned:
                self._names_warned = True
                self.get_logger().error(
                    f'configuration sensors {_capped(list(msg.names))} differ from the '
                    f'model\'s {self._sensor_names}: ignoring such configurations')
            return
        self._learn(self._builder.add_configuration(msg.episode, msg.step, msg.values))

    def _seed_configuration(self) -> None:
        if self._seed_pending:
            if not self._seed.overdue():
                return
            self._seed.drop()  # the answer was lost: ask again
        if self._world_client.service_is_ready() is False:
            return
        self._seed_pending = True
        self._seed.send().add_done_callback(self._on_seed)

    def _on_seed(self, future) -> None:
        if future is not self._seed.future:
            return
        self._seed_pending = False
        response = future.result()
        if response is None or not response.success:
            return  # try again on the next tick
        self._seed_timer.cancel()
        self._on_configuration(response.configuration)

    def _on_executed(self, msg: ExecutedFields) -> None:
        if msg.success:
            self._learn(self._builder.add_action(msg.episode, msg.step, msg.action))

    def _check_publishers(self) -> None:
        """Trust the streams only while executors alone publish them.

        Checked when the publisher counts change (two cheap counts per batch): a peer's
        publisher is discovered before any of its messages can arrive, so the check at each
        batch sees it before its first message is taken.
        """
        topics = self._stream_topics
        counts = tuple(self.count_publishers(t) for t in topics)
        if counts == self._publisher_counts:
            return
        self._publisher_counts = counts
        nodes = {t: [i.node_name for i in self.get_publishers_info_by_topic(t)]
                 for t in topics}
        if any(n == UNKNOWN_NODE for names in nodes.values() for n in names):
            self._publisher_counts = (-1, -1)  # ask again at the next batch or tick
            self._foreign = None  # undecided: experiences wait (bounded) until it is known
            return
        foreign = ''
        if any(n not in self._executors for names in nodes.values() for n in names):
            foreign = '; '.join(f'{t} has publishers {_capped(sorted(n))}'
                                for t, n in nodes.items())
        elif any(names.count(n) > 1 for names in nodes.values() for n in names):
            # Trusted all the same: a restarted executor's dead endpoints stay until the DDS
            # lease ends (~15 s measured), and refusing meanwhile lost every step after a
            # restart; the ledger and the limits still apply.
            self.get_logger().warning(
                f'an executor has two publishers on a stream ({nodes}): a restarted one whose '
                'old endpoints have not expired yet, or a peer that took its name')
        if foreign != self._foreign:
            if foreign:
                self.get_logger().error(
                    f'{foreign}: only the executors {sorted(self._executors)} may publish them, '
                    'one publisher each (another\'s steps cannot be told from theirs), so no '
                    'experience is learned meanwhile')
            else:
                self.get_logger().info(f'only executors publish the streams: {nodes}')
        self._foreign = foreign
        waiting, self._undecided = self._undecided, deque(maxlen=UNDECIDED)
        self._learn(waiting)

    def _refuse(self, topic: str, exp, reason: str, key: str) -> None:
        """Count a refusal; log it, at most once a second per reason (with the counts)."""
        self._refused[key] += 1
        now = time.monotonic()
        if now - self._refusal_logged.get(key, -1.0) < 1.0:
            return
        self._refusal_logged[key] = now
        counts = ', '.join(f'{k} {n}' for k, n in self._refused.items() if n)
        self.get_logger().warning(
            f'{topic}: refused the experience of episode {exp.episode} step {exp.step}: '
            f'{reason} (refused so far: {counts})')

    def _admit(self, exp) -> bool:
        """Whether an experience is real (ginko_learner.plausibility); refusals are counted."""
        if self._foreign is None:  # a publisher's node is not known yet: decide then
            if len(self._undecided) == UNDECIDED:
                self._refuse(self._stream_topics[1], self._undecided[0],
                             f'publishers unknown for {UNDECIDED} experiences',
                             'several publishers')
            self._undecided.append(exp)
            return False
        if self._foreign:  # before the ledger: a peer's step from the future takes no key
            self._refuse(self._stream_topics[1], exp, self._foreign, 'several publishers')
            return False
        verdict = self._ledger.admit(exp.episode, exp.step)
        if verdict is not None:
            self._refuse(self._stream_topics[1], exp, verdict, verdict)
            return False
        reason = refusal(exp.before, exp.after, self._limits)
        if reason is not None:
            self._refuse(self._stream_topics[0], exp, reason, reason.split(' (')[0])
            return False
        return True

    def _learn(self, experiences) -> None:
        for exp in experiences:
            if not self._admit(exp):
                continue
            pending = self.memory.dead_band_pending
            try:
                observation = self.memory.observe(exp.before, exp.action, exp.after)
            except GinkoError as err:
                self.get_logger().warning(
                    f'experience at step {exp.step} not learned: {str(err)[:MAX_LOG]}',
                    throttle_duration_sec=1.0)
                continue
            if pending and not self.memory.dead_band_pending:
                self._band_settled()
            if observation.misclassified:
                self._publish_misclassified(exp, observation)
            if self._journal is not None:
                self._journal.append(exp)
            self._last_step, self._last_episode = exp.step, exp.episode

    def _band_settled(self) -> None:
        """Say what the automatic dead band was found to be: a log line and the parameters."""
        m = self.memory
        found = m.noise_estimate
        assert found is not None  # the band was just settled from an estimate
        self.get_logger().info(
            f'dead band found from the first {found.samples} experiences: '
            + ', '.join(f'{name} {band:.3g} (noise sigma {sigma:.3g}, unchanged in '
                        f'{share:.0%} of steps)' for name, band, sigma, share in
                        zip(m.sensor_names, m.dead_band, found.sigma, found.unchanged)))
        self._params_pub.publish(String(data=json.dumps(self.learning_parameters())))

    def _publish_misclassified(self, exp, observation) -> None:
        """A datum that contradicted its region (rare once learned): for the monitors."""
        msg = Experience(action=exp.action, behaviour=list(observation.observed))
        msg.before.step, msg.before.episode = exp.step - 1, exp.episode
        msg.before.names = self._sensor_names
        msg.before.values = list(exp.before)
        msg.after.step, msg.after.episode = exp.step, exp.episode
        msg.after.names = self._sensor_names
        msg.after.values = list(exp.after)
        self._misclassified_pub.publish(msg)

    # --- periodic: acknowledge, publish ------------------------------------------------------
    def _tick(self) -> None:
        self._check_publishers()
        if self._journal is not None:
            self._journal.flush()
        self._acknowledged = self.memory.experiences
        self._status_pub.publish(self.status())
        # Also when the sensor extremes seen grew: the planner tells plans from outside them.
        known = self.memory.known_box()
        if self.memory.version != self._published_version or known != self._published_known:
            self._published_version = self.memory.version
            self._published_known = known
            self._model_pub.publish(self.model_msg())
            if self._params['publish_markers']:
                self._marker_pub.publish(self.markers())

    def status(self) -> LearnerStatus:
        m = self.memory
        msg = LearnerStatus(experiences=self._acknowledged, last_step=self._last_step,
                            last_episode=self._last_episode,
                            misclassifications=m.misclassifications,
                            repartitions=m.repartitions, regions=m.n_regions(),
                            model_version=m.version, refused=sum(self._refused.values()),
                            duplicates=self._refused['duplicate'],
                            steps_unseen=self._ledger.unseen)
        msg.header.stamp = self.get_clock().now().to_msg()
        return msg

    def model_msg(self, action: str = '') -> ModelMsg:
        m = self.memory
        regions = m.regions(action or None)
        known = m.known_box()
        msg = ModelMsg(
            sensor_names=list(m.sensor_names), actions=list(m.actions),
            regions=(self._messages.regions(regions) if not action
                     else [region_to_msg(r) for r in regions]),
            known_lower=list(known.lower) if known else [],
            known_upper=list(known.upper) if known else [],
            experiences=m.experiences, misclassifications=m.misclassifications,
            repartitions=m.repartitions, repartitioning=m.repartitioning,
            consistency=m.consistency, boundary=m.boundary, version=m.version)
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self._params['frame_id']
        return msg

    def markers(self) -> MarkerArray:
        known = self.memory.known_box()
        lo = known.lower if known else (0.0, 0.0)
        hi = known.upper if known else (1.0, 1.0)
        return self._messages.markers(self.memory.regions(), known_lower=lo, known_upper=hi,
                                      frame_id=self._params['frame_id'],
                                      stamp=self.get_clock().now().to_msg())

    # --- services ---------------------------------------------------------------------------
    def _classify(self, request: Classify.Request, response: Classify.Response):
        try:
            region = self.memory.classify(request.action, list(request.configuration))
        except GinkoError as err:
            response.success, response.message = False, str(err)
            return response
        response.success, response.message = True, f'region {region.id} of {region.action}'
        response.region = region_to_msg(region)
        return response

    def _get_model(self, request: GetModel.Request, response: GetModel.Response):
        if request.action and request.action not in self.memory.actions:
            response.success = False
            response.message = (f'unknown action {request.action!r}; actions are '
                                f'{list(self.memory.actions)}')
            return response
        response.model = self.model_msg(request.action)
        response.success = True
        response.message = (f'{len(response.model.regions)} regions, '
                            f'{self.memory.experiences} experiences')
        return response

    def _relearn(self, request: Relearn.Request, response: Relearn.Response):
        start = time.perf_counter()
        fields = {'repartitioning': request.repartitioning, 'consistency': request.consistency,
                  'boundary': request.boundary, 'action': request.action}
        try:
            check_relearn(fields, self.memory)
            changed = apply_relearn(self.memory, fields)
        except GinkoError as err:
            response.success, response.message = False, str(err)
            return response
        if self._journal is not None:
            self._journal.append_relearn(fields)
        self._relearn_pub.publish(String(data=json.dumps(
            {'experiences': self.memory.experiences, 'relearn': fields})))
        self._params_pub.publish(String(data=json.dumps(self.learning_parameters())))
        response.success = True
        response.regions = self.memory.n_regions(request.action or None)
        response.experiences = self.memory.experiences
        response.duration_ms = (time.perf_counter() - start) * 1e3
        response.message = (f'repartitioned {changed} regions ({self.memory.repartitioning}, '
                            f'{self.memory.consistency}, {self.memory.boundary})')
        self._tick()
        return response

    def close(self) -> None:
        if self._journal is not None:
            self._journal.close()


def _capped(names: list[str], most: int = 8) -> str:
    """A list of names for a log line, at most ``most`` of them (a peer may start many)."""
    shown = ', '.join(n[:80] for n in names[:most])
    return f'[{shown}' + (f', ... {len(names) - most} more]' if len(names) > most else ']')


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = LearnerNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
            time.sleep(BATCH_PERIOD)  # let messages queue up: taken in batches
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:  # SIGTERM shut the context down between rclpy.ok() and the wait
        if rclpy.ok():
            raise
    except GinkoError as err:
        print(f'learner_node: {err}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
