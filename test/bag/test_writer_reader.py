"""BagWriter writes what rosbag2's MCAP plugin writes; the readers see it all, bytes unchanged."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import pytest
import yaml
from mcap.reader import make_reader

from ginko_bag.errors import BagError
from ginko_bag.metadata import QosProfile, parse_metadata, parse_qos_profiles, read_metadata
from ginko_bag.reader import BagReader, read_deserialized, read_messages
from ginko_bag.schemas import message_definition
from ginko_bag.writer import DEFAULT_CHUNK_SIZE, BagWriter

CONFIGURATION = 'ginko_msgs/msg/Configuration'
MARKERS = 'visualization_msgs/msg/MarkerArray'
LATCHED = QosProfile(history='unknown', depth=0, durability='transient_local')
STREAM = QosProfile(history='unknown', depth=0)


@pytest.fixture
def bag(tmp_path: Path, configuration_cdr: Callable[[int], bytes], typestore: Any) -> Path:
    markers = typestore.types[MARKERS](markers=[])
    folder = tmp_path / 'run'
    with BagWriter(folder, chunk_size=4096) as writer:
        writer.add_topic('/ginko/markers', MARKERS, offered_qos_profiles=[LATCHED])
        writer.add_topic('/ginko/configuration', CONFIGURATION, offered_qos_profiles=[STREAM])
        writer.write('/ginko/markers', bytes(typestore.serialize_cdr(markers, MARKERS)), 1_000,
                     900)
        for step in range(300):
            writer.write('/ginko/configuration', configuration_cdr(step), 2_000 + step,
                         1_500 + step, step + 1)
    return folder


def test_bag_is_a_folder_with_metadata_and_the_first_mcap_file(bag: Path) -> None:
    assert sorted(p.name for p in bag.iterdir()) == ['metadata.yaml', 'run_0.mcap']


def test_mcap_file_has_ros2_profile_ros2msg_schemas_and_cdr_channels_with_metadata(
        bag: Path) -> None:
    with open(bag / 'run_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {CONFIGURATION, MARKERS}
    assert all(s.encoding == 'ros2msg' for s in schemas.values())
    assert schemas[MARKERS].data.decode() == message_definition(MARKERS).text
    channels = {c.topic: c for c in summary.channels.values()}
    for topic, qos, msgtype in (('/ginko/markers', LATCHED, MARKERS),
                                ('/ginko/configuration', STREAM, CONFIGURATION)):
        channel = channels[topic]
        assert channel.message_encoding == 'cdr'
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        assert parse_qos_profiles(channel.metadata['offered_qos_profiles']) == (qos,)
        assert channel.metadata['topic_type_hash'] == message_definition(msgtype).type_hash


def test_rosbag2_metadata_record_is_written_at_open_and_at_close(bag: Path) -> None:
    with open(bag / 'run_0.mcap', 'rb') as stream:
        records = [m for m in make_reader(stream).iter_metadata() if m.name == 'rosbag2']
    assert len(records) == 2
    opened, closed = (parse_metadata(r.metadata['serialized_metadata']) for r in records)
    assert opened.message_count == 0
    assert closed == read_metadata(bag)


def test_metadata_counts_match_the_file_statistics(bag: Path) -> None:
    metadata = read_metadata(bag)
    with open(bag / 'run_0.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
    stats = summary.statistics
    by_channel = {c.topic: stats.channel_message_counts[c.id] for c in summary.channels.values()}
    assert metadata.version == 9
    assert metadata.message_count == stats.message_count == 301
    assert {t.name: t.message_count for t in metadata.topics} == by_channel
    assert metadata.starting_time_ns == stats.message_start_time == 1_000
    assert metadata.duration_ns == stats.message_end_time - stats.message_start_time
    assert metadata.files[0].message_count == 301
    assert metadata.relative_file_paths == ('run_0.mcap',)


def test_messages_are_chunked_near_the_chunk_size(bag: Path) -> None:
    with open(bag / 'run_0.mcap', 'rb') as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert len(chunks) > 5
    assert all(c.compression == '' for c in chunks)
    assert all(4096 <= c.uncompressed_size < 4096 + 200 for c in chunks[:-1])
    assert DEFAULT_CHUNK_SIZE == 768 * 1024


def test_reader_returns_the_written_bytes_and_times_unchanged(
        bag: Path, configuration_cdr: Callable[[int], bytes]) -> None:
    messages = list(read_messages(bag, topics=['/ginko/configuration']))
    assert [m.data for m in messages] == [configuration_cdr(s) for s in range(300)]
    assert [m.log_time for m in messages] == list(range(2_000, 2_300))
    assert [m.publish_time for m in messages] == list(range(1_500, 1_800))
    assert [m.sequence for m in messages] == list(range(1, 301))
    assert {m.msgtype for m in messages} == {CONFIGURATION}


def test_reader_agrees_with_the_mcap_library_message_for_message(bag: Path) -> None:
    with open(bag / 'run_0.mcap', 'rb') as stream:
        expected = [(c.topic, m.data, m.log_time, m.publish_time, m.sequence)
                    for _, c, m in make_reader(stream).iter_messages(log_time_order=False)]
    got = [(m.topic, m.data, m.log_time, m.publish_time, m.sequence) for m in read_messages(bag)]
    assert got == expected


def test_reader_deserialises_with_the_bags_own_schemas(bag: Path) -> None:
    decoded = [obj for message, obj in read_deserialized(bag)
               if message.topic == '/ginko/configuration']
    assert [d.step for d in decoded] == list(range(300))
    assert list(decoded[7].values) == [7.0, -7.0]
    reader = BagReader(bag)
    assert reader.hash_mismatches() == {}
    assert set(reader.typestore.types) >= {CONFIGURATION, MARKERS, 'std_msgs/msg/Header'}


def test_rosbags_anyreader_opens_and_deserialises_every_message(bag: Path) -> None:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
        durability = {c.topic: c.ext.offered_qos_profiles[0].durability.name
                      for c in reader.connections}
    assert len(decoded) == 301
    assert durability == {'/ginko/markers': 'TRANSIENT_LOCAL',
                          '/ginko/configuration': 'VOLATILE'}


def test_writer_refuses_an_existing_non_empty_folder(bag: Path) -> None:
    with pytest.raises(BagError, match='already exists') as err:
        BagWriter(bag)
    assert err.value.kind == 'exists'


def test_writing_an_unknown_topic_or_after_close_raises(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / 'b')
    with pytest.raises(BagError, match='was not added'):
        writer.write('/nope', b'', 1)
    writer.close()
    with pytest.raises(BagError, match='closed'):
        writer.add_topic('/a', 'std_msgs/msg/String')


def test_flush_puts_the_partial_chunk_on_disk(tmp_path: Path) -> None:
    writer = BagWriter(tmp_path / 'b')
    writer.add_topic('/a', 'std_msgs/msg/String')
    writer.write('/a', b'\x00\x01\x00\x00\x01\x00\x00\x00\x00\x00\x00\x00', 5)
    assert writer.pending_messages == 1 and writer.chunk_count == 0
    writer.flush()
    assert writer.pending_messages == 0 and writer.chunk_count == 1
    assert writer.close().message_count == 1


def test_empty_bag_closes_to_a_valid_bag_without_messages(tmp_path: Path) -> None:
    BagWriter(tmp_path / 'empty').close()
    reader = BagReader(tmp_path / 'empty')
    assert reader.message_count == 0 and list(reader.messages()) == []
    raw = yaml.safe_load((tmp_path / 'empty' / 'metadata.yaml').read_text())
    assert raw['rosbag2_bagfile_information']['topics_with_message_count'] == []
