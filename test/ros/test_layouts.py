"""The raw codec's layouts are the installed ``.msg`` definitions, and what the codec reads.

Three links: the ``.msg`` files installed in the ament prefix (read through ament_index) declare
exactly the fields of ``ginko_ros.layouts.LAYOUTS``, in order; messages serialised by rosbags
from definitions written out of ``LAYOUTS`` decode with the codec field for field (and the
codec's bytes deserialise with them); and a changed definition is found.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ginko_ros import cdr
from ginko_ros.layouts import LAYOUTS, installed_fields, mismatches, schema_fields

CODEC_TYPES = ('ginko_msgs/msg/Configuration', 'ginko_msgs/msg/ExecutedAction',
               'ginko_msgs/msg/ActionCommand', 'ginko_msgs/msg/LearnerStatus',
               'std_msgs/msg/String')


@pytest.mark.parametrize('msgtype', sorted(LAYOUTS))
def test_the_installed_definition_declares_the_codecs_fields_in_order(msgtype):
    assert installed_fields(msgtype) == LAYOUTS[msgtype]


def test_every_type_the_codec_reads_or_writes_has_a_layout():
    assert set(CODEC_TYPES) <= set(LAYOUTS)
    assert mismatches() == {}


def _layout_store():
    """A rosbags typestore of the layouts alone (not the installed definitions)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    for msgtype in ('builtin_interfaces/msg/Time', 'std_msgs/msg/Header', *CODEC_TYPES):
        text = '\n'.join(f'{kind} {name}' for kind, name in LAYOUTS[msgtype])
        store.register(get_types_from_msg(text, msgtype))
    return store


def test_messages_made_from_the_layouts_decode_with_the_codec_and_back():
    store = _layout_store()
    t = store.types
    rng = np.random.default_rng(3)

    def header(frame: str):
        return t['std_msgs/msg/Header'](
            stamp=t['builtin_interfaces/msg/Time'](sec=int(rng.integers(0, 2**31)),
                                                   nanosec=int(rng.integers(0, 10**9))),
            frame_id=frame)

    for little_endian in (True, False):
        h = header('world')
        config = t['ginko_msgs/msg/Configuration'](
            header=h, step=12, names=['x', 'y', 'z'], values=np.array([1.5, -2.0, 3.25]),
            episode=4)
        raw = bytes(store.serialize_cdr(config, 'ginko_msgs/msg/Configuration',
                                        little_endian=little_endian))
        assert cdr.decode_configuration(raw) == cdr.ConfigurationFields(
            h.stamp.sec, h.stamp.nanosec, 'world', 12, ('x', 'y', 'z'), (1.5, -2.0, 3.25), 4)
        executed = t['ginko_msgs/msg/ExecutedAction'](
            header=h, step=7, episode=2, action='move_up', command_id=99, source='explorer',
            success=True, message='ok')
        raw = bytes(store.serialize_cdr(executed, 'ginko_msgs/msg/ExecutedAction',
                                        little_endian=little_endian))
        assert cdr.decode_executed(raw) == cdr.ExecutedFields(
            h.stamp.sec, h.stamp.nanosec, 'world', 7, 2, 'move_up', 99, 'explorer', True, 'ok')
        command = t['ginko_msgs/msg/ActionCommand'](header=header(''), action='move_left',
                                                      id=5, source='planner')
        raw = bytes(store.serialize_cdr(command, 'ginko_msgs/msg/ActionCommand',
                                        little_endian=little_endian))
        fields = cdr.decode_command(raw)
        assert (fields.action, fields.id, fields.source) == ('move_left', 5, 'planner')
        status = t['ginko_msgs/msg/LearnerStatus'](
            header=h, experiences=10, last_step=9, last_episode=1, misclassifications=3,
            repartitions=2, regions=6, model_version=8, refused=5, duplicates=4,
            steps_unseen=11)
        raw = bytes(store.serialize_cdr(status, 'ginko_msgs/msg/LearnerStatus',
                                        little_endian=little_endian))
        assert cdr.decode_learner_status(raw) == cdr.LearnerStatusFields(
            10, 9, 1, 3, 2, 6, 8, 5, 4, 11)
        # a status recorded before the refusal counters: its counters, the new ones 0
        assert cdr.decode_learner_status(raw[:-24]) == cdr.LearnerStatusFields(
            10, 9, 1, 3, 2, 6, 8)
        text = t['std_msgs/msg/String'](data='{"a": 1}')
        raw = bytes(store.serialize_cdr(text, 'std_msgs/msg/String',
                                        little_endian=little_endian))
        assert cdr.decode_string(raw).data == '{"a": 1}'

    back = store.deserialize_cdr(
        cdr.ConfigurationEncoder(['x', 'y'], 'w').encode(step=3, values=[0.5, 1.0], episode=2,
                                                         nanoseconds=7),
        'ginko_msgs/msg/Configuration')
    assert (back.step, back.names, back.values.tolist(), back.episode) == (
        3, ['x', 'y'], [0.5, 1.0], 2)
    back = store.deserialize_cdr(cdr.CommandEncoder('explorer').encode(
        action='move_up', command_id=4, sec=1, nanosec=2), 'ginko_msgs/msg/ActionCommand')
    assert (back.action, back.id, back.source) == ('move_up', 4, 'explorer')
    back = store.deserialize_cdr(cdr.ExecutedActionEncoder('w').encode(
        step=5, episode=1, action='move_up', command_id=4, source='explorer', success=False,
        message='blocked', nanoseconds=9), 'ginko_msgs/msg/ExecutedAction')
    assert (back.step, back.episode, back.success, back.message) == (5, 1, False, 'blocked')


def test_a_changed_definition_in_the_prefix_is_reported(tmp_path):
    """ros2 run ginko_ros check_layouts, with a Configuration whose episode became uint64."""
    from ament_index_python.packages import get_package_share_directory

    prefix = tmp_path / 'prefix'
    share = prefix / 'share' / 'ginko_msgs'
    (share / 'msg').mkdir(parents=True)
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'ginko_msgs').write_text('')
    installed = Path(get_package_share_directory('ginko_msgs')) / 'msg'
    for msg in installed.glob('*.msg'):
        text = msg.read_text()
        if msg.name == 'Configuration.msg':
            assert 'uint32 episode' in text
            text = text.replace('uint32 episode', 'uint64 episode')
        (share / 'msg' / msg.name).write_text(text)
    env = dict(os.environ, AMENT_PREFIX_PATH=os.pathsep.join(
        [str(prefix), os.environ['AMENT_PREFIX_PATH']]))
    out = subprocess.run([sys.executable, '-m', 'ginko_ros.layouts'], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1, out.stdout + out.stderr
    assert out.stdout.splitlines() == [
        "ginko_msgs/msg/Configuration: the raw codec assumes "
        f"{list(LAYOUTS['ginko_msgs/msg/Configuration'])}, the installed definition has "
        f"{list(schema_fields((share / 'msg' / 'Configuration.msg').read_text()))}"]
    fine = subprocess.run([sys.executable, '-m', 'ginko_ros.layouts'], capture_output=True,
                          text=True, timeout=60)
    assert fine.returncode == 0 and 'fit the raw codec' in fine.stdout, fine.stderr
