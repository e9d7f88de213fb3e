"""A writer killed with SIGKILL leaves finished chunks; repair makes a complete bag of them."""
from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

from ginko_bag.errors import BagError
from ginko_bag.info import bag_info
from ginko_bag.metadata import read_metadata
from ginko_bag.reader import BagReader
from ginko_bag.repair import repair_bag

KILLED_WRITER = """
import os, signal, sys
from ginko_bag.writer import BagWriter
writer = BagWriter(sys.argv[1], chunk_size=2048)
writer.add_topic('/a', 'std_msgs/msg/String')
writer.add_topic('/b', 'std_msgs/msg/String')
writer.add_topic('/never', 'std_msgs/msg/String')
for i in range(int(sys.argv[2])):
    text = str(i).encode() + b'\\0'
    data = b'\\0\\1\\0\\0' + len(text).to_bytes(4, 'little') + text
    writer.write('/a' if i % 3 else '/b', data, 1000 + i, 900 + i, i)
print(writer.pending_messages, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def _count_messages_with_stream_reader(path: Path) -> tuple[int, int]:
    """(messages, chunks) the mcap StreamReader yields before the file ends: independent."""
    messages = chunks = 0
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, emit_chunks=True).records:
                if isinstance(record, Chunk):
                    chunks += 1
                    messages += sum(isinstance(r, Message) for r in breakup_chunk(record))
                elif isinstance(record, Message):
                    messages += 1
        except Exception:  # noqa: BLE001 - the file simply ends without a footer
            pass
    return messages, chunks


@pytest.fixture
def killed(tmp_path: Path) -> tuple[Path, int, int]:
    """A bag whose writer was SIGKILLed after 1000 messages: (folder, written, pending)."""
    folder = tmp_path / 'run'
    done = subprocess.run([sys.executable, '-c', KILLED_WRITER, str(folder), '1000'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == -9, done.stderr
    return folder, 1000, int(done.stdout)


def test_killed_writer_leaves_no_metadata_and_no_footer(killed: tuple[Path, int, int]) -> None:
    folder, _, pending = killed
    assert sorted(p.name for p in folder.iterdir()) == ['run_0.mcap']
    assert pending > 0
    with pytest.raises(BagError, match='truncated'):
        BagReader(folder)


def test_repair_saves_every_message_up_to_the_last_complete_chunk(
        killed: tuple[Path, int, int]) -> None:
    folder, written, pending = killed
    expected, chunks = _count_messages_with_stream_reader(folder / 'run_0.mcap')
    report = repair_bag(folder)
    assert expected == written - pending
    assert report.messages_saved == expected
    assert report.chunks_saved == chunks
    assert not report.was_complete and report.metadata_written
    assert report.files_repaired == 1
    assert report.topics == {'/a': sum(1 for i in range(expected) if i % 3),
                             '/b': sum(1 for i in range(expected) if not i % 3), '/never': 0}
    assert f'saved {expected} messages' in report.summary()
    assert '\n' not in report.summary()


def test_repaired_bag_is_complete_and_keeps_bytes_times_and_qos(
        killed: tuple[Path, int, int]) -> None:
    from rosbags.highlevel import AnyReader

    folder, _, _ = killed
    report = repair_bag(folder)
    assert sorted(p.name for p in folder.iterdir()) == ['metadata.yaml', 'run_0.mcap']
    metadata = read_metadata(folder)
    assert metadata.message_count == report.messages_saved
    with open(folder / 'run_0.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.message_count == report.messages_saved
    messages = list(BagReader(folder).messages())
    assert [m.sequence for m in messages] == list(range(report.messages_saved))
    assert [m.log_time - m.publish_time for m in messages] == [100] * len(messages)
    with AnyReader([folder]) as reader:
        texts = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages()]
    assert texts == [str(i) for i in range(report.messages_saved)]
    assert bag_info(folder).message_count == report.messages_saved


def test_repair_twice_changes_nothing_the_second_time(killed: tuple[Path, int, int]) -> None:
    folder, _, _ = killed
    first = repair_bag(folder)
    second = repair_bag(folder)
    assert second.was_complete and not second.metadata_written
    assert second.messages_saved == first.messages_saved


def test_repair_can_keep_the_damaged_original(killed: tuple[Path, int, int]) -> None:
    folder, _, _ = killed
    repair_bag(folder, keep_original=True)
    assert (folder / 'run_0.mcap.damaged').is_file()


def test_interrupted_repair_is_resumed_from_the_damaged_copy(
        killed: tuple[Path, int, int]) -> None:
    folder, _, _ = killed
    expected, _ = _count_messages_with_stream_reader(folder / 'run_0.mcap')
    (folder / 'run_0.mcap').rename(folder / 'run_0.mcap.damaged')
    (folder / 'run_0.mcap').write_bytes(b'\x89MCAP0\r\n')  # a half-written new file
    assert repair_bag(folder).messages_saved == expected
    assert not (folder / 'run_0.mcap.damaged').exists()


def test_complete_bag_without_metadata_yaml_gets_one(tmp_path: Path) -> None:
    from ginko_bag.writer import BagWriter

    with BagWriter(tmp_path / 'b') as writer:
        writer.add_topic('/a', 'std_msgs/msg/String')
        writer.write('/a', b'\0\1\0\0\1\0\0\0\0\0\0\0', 7)
    (tmp_path / 'b' / 'metadata.yaml').unlink()
    report = repair_bag(tmp_path / 'b')
    assert report.was_complete and report.metadata_written
    assert read_metadata(tmp_path / 'b').message_count == 1


def _chunk_records(path: Path) -> list[tuple[int, int]]:
    """(offset, length) of every chunk record, walking MCAP record headers."""
    data = path.read_bytes()
    found, offset = [], 8
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, offset)
        if offset + 9 + length > len(data):
            break
        if opcode == 0x06:
            found.append((offset, 9 + length))
        offset += 9 + length
    return found


def test_repair_stops_at_a_corrupt_chunk_and_keeps_the_original(
        killed: tuple[Path, int, int]) -> None:
    folder, _, _ = killed
    file = folder / 'run_0.mcap'
    offset, length = _chunk_records(file)[2]
    data = bytearray(file.read_bytes())
    data[offset + length - 5] ^= 0xFF  # inside the third chunk's records: its CRC fails
    file.write_bytes(bytes(data))
    report = repair_bag(folder)
    assert report.stopped_early and 'unreadable record' in report.stopped_early
    assert report.originals == (folder / 'run_0.mcap.damaged',)
    assert report.originals[0].is_file()
    assert report.chunks_saved == 2
    assert read_metadata(folder).message_count == report.messages_saved > 0


def test_continuing_after_a_kill_repairs_and_goes_on_in_the_next_split_file(
        killed: tuple[Path, int, int]) -> None:
    from ginko_bag.repair import continue_bag

    folder, _, _ = killed
    saved, _ = _count_messages_with_stream_reader(folder / 'run_0.mcap')
    with continue_bag(folder) as writer:
        assert writer.file_path.name == 'run_1.mcap'
        writer.add_topic('/a', 'std_msgs/msg/String')
        for i in range(5):
            writer.write('/a', b'\0\1\0\0\2\0\0\0x\0\0\0', 10_000 + i)
    metadata = read_metadata(folder)
    assert metadata.relative_file_paths == ('run_0.mcap', 'run_1.mcap')
    assert metadata.message_count == saved + 5
    assert [f.message_count for f in metadata.files] == [saved, 5]
    assert metadata.topic('/a').message_count == sum(1 for i in range(saved) if i % 3) + 5
    assert sum(1 for _ in BagReader(folder).messages()) == saved + 5
    assert repair_bag(folder).was_complete
    assert not repair_bag(folder).metadata_written


@pytest.mark.parametrize('left', [b'', b'\x89MC'])
def test_continuing_drops_a_split_file_a_recorder_was_killed_while_opening(
        killed: tuple[Path, int, int], left: bytes) -> None:
    """A recorder killed before it wrote its file's magic left it empty (or a part of it):
    nothing was recorded there, and the next recorder goes on in its place (bench/chaos.py
    found every later recorder refusing the bag: 'run_1.mcap is empty')."""
    from ginko_bag.repair import continue_bag

    folder, _, _ = killed
    saved, _ = _count_messages_with_stream_reader(folder / 'run_0.mcap')
    (folder / 'run_1.mcap').write_bytes(left)
    with continue_bag(folder) as writer:
        assert writer.file_path.name == 'run_1.mcap'
        writer.add_topic('/a', 'std_msgs/msg/String')
        writer.write('/a', b'\0\1\0\0\2\0\0\0x\0\0\0', 10_000)
    metadata = read_metadata(folder)
    assert metadata.relative_file_paths == ('run_0.mcap', 'run_1.mcap')
    assert [f.message_count for f in metadata.files] == [saved, 1]


def test_appending_to_a_killed_bag_unrepaired_is_refused_and_changes_nothing(
        killed: tuple[Path, int, int]) -> None:
    """The writer does not repair (``continue_bag`` does): it refuses a truncated file."""
    from ginko_bag.writer import BagWriter

    folder, _, _ = killed
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    with pytest.raises(BagError, match='truncated') as err:
        BagWriter(folder, append=True)
    assert err.value.kind == 'truncated'
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


def test_repair_of_a_killed_appended_bag_describes_every_file(
        killed: tuple[Path, int, int], tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    folder, _, _ = killed
    first, _ = _count_messages_with_stream_reader(folder / 'run_0.mcap')
    script = KILLED_WRITER.replace('BagWriter(sys.argv[1], chunk_size=2048)',
                                   'continue_bag(sys.argv[1], chunk_size=2048)').replace(
        'from ginko_bag.writer import BagWriter', 'from ginko_bag.repair import continue_bag')
    done = subprocess.run([sys.executable, '-c', script, str(folder), '500'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == -9, done.stderr
    second, _ = _count_messages_with_stream_reader(folder / 'run_1.mcap')
    report = repair_bag(folder)
    assert report.files == (folder / 'run_0.mcap', folder / 'run_1.mcap')
    assert report.files_repaired == 1 and report.messages_saved == first + second
    assert read_metadata(folder).relative_file_paths == ('run_0.mcap', 'run_1.mcap')
    with AnyReader([folder]) as reader:
        assert sum(1 for _ in reader.messages()) == first + second
