"""Recorded streams of a run for relearning: message doubles, a simulated live learner, bags.

A stream is what a bag of a run holds for relearning: ``(topic, message, log_time)`` of the
learner's parameters, configurations, executed actions and relearn records. ``record`` plays
events through a copy of learner_node's callbacks (ExperienceBuilder, names check, success
check, observe with GinkoError skipped, relearn requests published with the experience count),
so the memory it returns is the one the live learner would have had.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ginko_lab.topics import (CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, PARAMETERS_TOPIC,
                              RELEARNS_TOPIC)
from ginko_learner.errors import GinkoError
from ginko_learner.experience import ExperienceBuilder
from ginko_learner.initial_model import load_initial_model
from ginko_learner.memory import RegionMemory
from ginko_learner.replay import apply_relearn, memory_from_parameters

REPO = Path(__file__).resolve().parents[2]
INITIAL_MODEL = REPO / 'ginko_learner' / 'config' / 'initial_model.yaml'
T0 = 1_700_000_000_000_000_000
TYPES = {CONFIGURATION_TOPIC: 'ginko_msgs/msg/Configuration',
         EXECUTED_ACTION_TOPIC: 'ginko_msgs/msg/ExecutedAction',
         PARAMETERS_TOPIC: 'std_msgs/msg/String', RELEARNS_TOPIC: 'std_msgs/msg/String',
         '/ginko/world_markers': 'visualization_msgs/msg/MarkerArray'}
GINKO_TYPES = ('ginko_msgs/msg/Configuration', 'ginko_msgs/msg/ExecutedAction',
               'ginko_msgs/msg/LearnerStatus')


# -- message doubles --------------------------------------------------------------------------


@dataclass(frozen=True)
class Configuration:
    """The fields of ginko_msgs/Configuration relearning reads."""

    step: int
    names: tuple[str, ...]
    values: tuple[float, ...]
    episode: int


@dataclass(frozen=True)
class ExecutedAction:
    """The fields of ginko_msgs/ExecutedAction relearning reads."""

    step: int
    episode: int
    action: str
    success: bool = True
    message: str = ''


@dataclass(frozen=True)
class String:
    data: str


def learner_parameters(**changes: Any) -> dict[str, Any]:
    """What learner_node publishes on /ginko/learner/parameters with the default params."""
    initial = load_initial_model(INITIAL_MODEL)
    params = {'repartitioning': 'incremental', 'consistency': 'active',
              'boundary': 'conservative', 'passive_interval': 100,
              'dead_band': [1e-6] * len(initial.sensors), 'sensor_names': list(initial.sensors),
              'initial_model': initial.as_dict()}
    params.update(changes)
    return params


# -- streams ------------------------------------------------------------------------------------


def wander_events(steps: int, seed: int, *, reset_every: int = 0, fail_every: int = 0,
                  relearn_at: dict[int, dict] | None = None) -> list[tuple[str, Any]]:
    """What sim_node publishes for a seeded random wander in the default world.

    Every step: its Configuration, then its ExecutedAction. ``reset_every``: a reset (a new
    episode's Configuration at the same step) every so many steps; ``fail_every``: a rejected
    command (success false, no Configuration); ``relearn_at``: step -> a relearn request made
    right after that step.
    """
    from ginko_sim.physics import Simulator
    from ginko_sim.world import load_world

    sim = Simulator(load_world('default'))
    rng = np.random.default_rng(seed)
    actions = list(sim.action_names)
    names = tuple(sim.sensor_names)
    step = episode = 0
    events: list[tuple[str, Any]] = [
        ('config', Configuration(0, names, tuple(sim.readings()), 0))]
    while step < steps:
        action = actions[int(rng.integers(len(actions)))]
        for _ in range(int(rng.integers(1, 11))):
            if step >= steps:
                break
            if fail_every and rng.random() < 1.0 / fail_every:
                events.append(('action', ExecutedAction(step, episode, 'jump', False,
                                                        'unknown action')))
            values = tuple(float(v) for v in sim.step(action))
            step += 1
            events.append(('config', Configuration(step, names, values, episode)))
            events.append(('action', ExecutedAction(step, episode, action)))
            if relearn_at and step in relearn_at:
                events.append(('relearn', relearn_at[step]))
            if reset_every and step % reset_every == 0:
                episode += 1
                start = (float(rng.uniform(0.5, 2.5)), float(rng.uniform(0.5, 9.5)))
                values = tuple(float(v) for v in sim.reset(list(start)))
                events.append(('config', Configuration(step, names, values, episode)))
    return events


@dataclass
class Recording:
    """A recorded stream and the memory the live learner ended with."""

    stream: list[tuple[str, Any, int]]
    memory: RegionMemory
    experiences: list[tuple[tuple[float, ...], str, tuple[float, ...]]] = field(
        default_factory=list)


def record(events: Sequence[tuple[str, Any]], params: dict[str, Any] | None = None, *,
           window: int = 4096, spacing: int = 50_000) -> Recording:
    """Play events through learner_node's logic; the stream a recorder would have written."""
    params = params or learner_parameters()
    memory = memory_from_parameters(params)
    builder = ExperienceBuilder(window=window)
    names = list(memory.sensor_names)
    stream: list[tuple[str, Any, int]] = [(PARAMETERS_TOPIC, String(json.dumps(params)), T0)]
    learned = []
    now = T0

    def learn(made) -> None:
        for exp in made:
            try:
                memory.observe(exp.before, exp.action, exp.after)
            except GinkoError:
                continue
            learned.append((exp.before, exp.action, exp.after))

    for kind, payload in events:
        now += spacing
        if kind == 'config':
            stream.append((CONFIGURATION_TOPIC, payload, now))
            if list(payload.names) == names:
                learn(builder.add_configuration(payload.episode, payload.step, payload.values))
        elif kind == 'action':
            stream.append((EXECUTED_ACTION_TOPIC, payload, now))
            if payload.success:
                learn(builder.add_action(payload.episode, payload.step, payload.action))
        else:
            apply_relearn(memory, payload)
            stream.append((RELEARNS_TOPIC, String(json.dumps(
                {'experiences': memory.experiences, 'relearn': payload})), now))
            republished = dict(params, repartitioning=memory.repartitioning,
                               consistency=memory.consistency, boundary=memory.boundary)
            stream.append((PARAMETERS_TOPIC, String(json.dumps(republished)), now + 1))
    return Recording(stream, memory, learned)


def direct_memory(experiences, params: dict[str, Any] | None = None) -> RegionMemory:
    """A memory fed experiences one by one with observe."""
    memory = memory_from_parameters(params or learner_parameters())
    for before, action, after in experiences:
        memory.observe(before, action, after)
    return memory


# -- raw bytes and bags -------------------------------------------------------------------------


def typestore() -> Any:
    """A rosbags typestore: Jazzy's types plus ginko_msgs, built from the installed .msg files."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from ginko_bag.schemas import message_definition

    store = get_typestore(Stores.ROS2_JAZZY)
    for name in GINKO_TYPES:
        store.register(get_types_from_msg(message_definition(name).text, name))
    return store


def serialize(store: Any, topic: str, message: Any, log_time: int = T0, *,
              little_endian: bool = True) -> bytes:
    """CDR bytes of a message double, as rclpy would publish it."""
    types = store.types
    stamp = types['builtin_interfaces/msg/Time'](sec=log_time // 10**9,
                                                 nanosec=log_time % 10**9)
    header = types['std_msgs/msg/Header'](stamp=stamp, frame_id='world')
    name = TYPES[topic]
    if isinstance(message, Configuration):
        msg = types[name](header=header, step=message.step, names=list(message.names),
                          values=np.array(message.values, dtype=float),
                          episode=message.episode)
    elif isinstance(message, ExecutedAction):
        msg = types[name](header=header, step=message.step, episode=message.episode,
                          action=message.action, command_id=message.step, source='explorer',
                          success=message.success, message=message.message)
    elif isinstance(message, String):
        msg = types[name](data=message.data)
    else:
        return message
    return bytes(store.serialize_cdr(msg, name, little_endian=little_endian))


def raw_stream(store: Any, stream: Sequence[tuple[str, Any, int]]) -> list[tuple[str, bytes, int]]:
    return [(topic, serialize(store, topic, message, t), t) for topic, message, t in stream]


def world_markers_cdr(store: Any) -> bytes:
    """The default world's obstacles as sim_node latches them (CUBE markers 'obstacles')."""
    from ginko_sim.world import load_world

    types = store.types
    marker_cls = types['visualization_msgs/msg/Marker']
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id='world')
    markers = []
    for i, obstacle in enumerate(load_world('default').obstacles):
        (x0, y0), (x1, y1) = obstacle.rect.lower, obstacle.rect.upper
        markers.append(_marker(types, marker_cls, header, 'obstacles', i, 1,
                               ((x0 + x1) / 2, (y0 + y1) / 2), (x1 - x0, y1 - y0), ''))
        markers.append(_marker(types, marker_cls, header, 'obstacle_names', i, 9,
                               ((x0 + x1) / 2, (y0 + y1) / 2), (0.4, 0.4), obstacle.name))
    array = types['visualization_msgs/msg/MarkerArray'](markers=markers)
    return bytes(store.serialize_cdr(array, 'visualization_msgs/msg/MarkerArray'))


def _marker(types, cls, header, ns, marker_id, kind, centre, size, text):
    pose = types['geometry_msgs/msg/Pose'](
        position=types['geometry_msgs/msg/Point'](x=centre[0], y=centre[1], z=0.25),
        orientation=types['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=1.0))
    zero = types['builtin_interfaces/msg/Duration'](sec=0, nanosec=0)
    return cls(header=header, ns=ns, id=marker_id, type=kind, action=0, pose=pose,
               scale=types['geometry_msgs/msg/Vector3'](x=size[0], y=size[1], z=0.5),
               color=types['std_msgs/msg/ColorRGBA'](r=0.5, g=0.3, b=0.1, a=1.0),
               lifetime=zero, frame_locked=False, points=[], colors=[], texture_resource='',
               texture=types['sensor_msgs/msg/CompressedImage'](
                   header=header, format='', data=np.zeros(0, dtype=np.uint8)),
               uv_coordinates=[], text=text, mesh_resource='',
               mesh_file=types['visualization_msgs/msg/MeshFile'](
                   filename='', data=np.zeros(0, dtype=np.uint8)),
               mesh_use_embedded_materials=False)


def write_bag(path: Path, store: Any, stream: Sequence[tuple[str, Any, int]], *,
              chunk_size: int = 768 * 1024, world: bool = False) -> Path:
    """A rosbag2 MCAP bag of the stream, written by ginko_bag's BagWriter (the recorder's)."""
    from ginko_bag.writer import BagWriter

    with BagWriter(path, chunk_size=chunk_size) as bag:
        if world:
            bag.add_topic('/ginko/world_markers', TYPES['/ginko/world_markers'])
            bag.write('/ginko/world_markers', world_markers_cdr(store), T0 - 1)
        for topic, message, log_time in stream:
            if not bag.has_topic(topic):
                bag.add_topic(topic, TYPES[topic])
            bag.write(topic, serialize(store, topic, message, log_time), log_time)
    return path

