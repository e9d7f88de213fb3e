"""metadata.yaml is rosbag2 Jazzy's version 9 with every field; QoS in v9 form."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from ginko_bag.errors import BagError
from ginko_bag.metadata import (
    INFINITE_DURATION, REQUIRED_FIELDS, REQUIRED_TOPIC_FIELDS, BagMetadata, FileInfo, QosProfile,
    TopicInfo, dump_metadata, parse_metadata, parse_qos_profiles, qos_profiles_yaml,
    read_metadata, serialize_metadata, write_metadata)

LATCHED = QosProfile(history='unknown', depth=0, durability='transient_local')


def _metadata() -> BagMetadata:
    topic = TopicInfo('/ginko/model', 'ginko_msgs/msg/Model', 'cdr', (LATCHED,), 'RIHS01_ab', 2)
    return BagMetadata(starting_time_ns=10, duration_ns=5, message_count=2, topics=(topic,),
                       relative_file_paths=('run_0.mcap',),
                       files=(FileInfo('run_0.mcap', 10, 5, 2),))


def test_metadata_yaml_has_every_version_9_field_in_rosbag2_order() -> None:
    data = yaml.safe_load(dump_metadata(_metadata()))['rosbag2_bagfile_information']
    assert list(data) == list(REQUIRED_FIELDS)
    assert data['version'] == 9
    assert data['storage_identifier'] == 'mcap'
    assert data['ros_distro'] == 'jazzy'
    assert data['duration'] == {'nanoseconds': 5}
    assert data['starting_time'] == {'nanoseconds_since_epoch': 10}
    assert data['compression_format'] == '' and data['compression_mode'] == ''
    assert data['files'] == [{'path': 'run_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': 10},
                              'duration': {'nanoseconds': 5}, 'message_count': 2}]
    topic = data['topics_with_message_count'][0]
    assert list(topic['topic_metadata']) == list(REQUIRED_TOPIC_FIELDS)
    assert topic['message_count'] == 2


def test_offered_qos_profiles_are_v9_lists_with_enum_names_and_sec_nsec_times() -> None:
    data = yaml.safe_load(dump_metadata(_metadata()))['rosbag2_bagfile_information']
    (profile,) = data['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles']
    assert profile == {
        'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
        'durability': 'transient_local', 'deadline': {'sec': 9223372036, 'nsec': 854775807},
        'lifespan': {'sec': 9223372036, 'nsec': 854775807}, 'liveliness': 'automatic',
        'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
        'avoid_ros_namespace_conventions': False}


def test_channel_qos_string_is_a_yaml_block_list_like_yaml_cpp_dump() -> None:
    text = qos_profiles_yaml([LATCHED])
    assert text.startswith('- history: unknown\n  depth: 0\n  reliability: reliable\n')
    assert not text.endswith('\n')
    assert parse_qos_profiles(text) == (LATCHED,)
    assert qos_profiles_yaml([]) == '[]' and parse_qos_profiles('[]') == ()


def test_version_8_integer_qos_enums_parse() -> None:
    text = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 1\n'
            '  deadline: {sec: 9223372036, nsec: 854775807}\n'
            '  lifespan: {sec: 9223372036, nsec: 854775807}\n  liveliness: 1\n'
            '  liveliness_lease_duration: {sec: 9223372036, nsec: 854775807}\n'
            '  avoid_ros_namespace_conventions: false')
    assert parse_qos_profiles(text) == (LATCHED,)


def test_metadata_round_trips_through_file_and_mcap_record(tmp_path: Path) -> None:
    metadata = _metadata()
    write_metadata(tmp_path, metadata)
    assert read_metadata(tmp_path) == metadata
    assert parse_metadata(serialize_metadata(metadata)) == metadata
    assert 'rosbag2_bagfile_information' not in serialize_metadata(metadata)


def test_missing_version_9_field_raises_one_line_bag_error() -> None:
    data = yaml.safe_load(dump_metadata(_metadata()))
    del data['rosbag2_bagfile_information']['ros_distro']
    with pytest.raises(BagError, match='lacks field') as err:
        parse_metadata(yaml.safe_dump(data))
    assert '\n' not in str(err.value)


def test_unknown_qos_policy_name_is_rejected() -> None:
    with pytest.raises(BagError, match='durability'):
        QosProfile(durability='sticky')


def test_infinite_duration_is_rmw_duration_infinite() -> None:
    assert INFINITE_DURATION[0] * 1_000_000_000 + INFINITE_DURATION[1] == 2**63 - 1
