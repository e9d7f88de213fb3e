"""Every bad bag gives BagError with a one-line message; salvage reads complete chunks only."""
from __future__ import annotations

import shutil
from pathlib import Path
from typing import Callable

import pytest
from mcap.records import Message
from mcap.stream_reader import StreamReader

from ginko_bag.errors import BagError
from ginko_bag.info import bag_info
from ginko_bag.reader import BagReader, read_messages
from ginko_bag.repair import repair_bag
from ginko_bag.writer import BagWriter

CONFIGURATION = 'ginko_msgs/msg/Configuration'


@pytest.fixture
def complete(tmp_path: Path, configuration_cdr: Callable[[int], bytes]) -> Path:
    with BagWriter(tmp_path / 'good', chunk_size=2048) as writer:
        writer.add_topic('/ginko/configuration', CONFIGURATION)
        for step in range(200):
            writer.write('/ginko/configuration', configuration_cdr(step), 10 + step)
    return tmp_path / 'good'


def _chunk_offsets(path: Path) -> list[tuple[int, int]]:
    from mcap.reader import make_reader

    with open(path, 'rb') as stream:
        return [(c.chunk_start_offset, c.chunk_length)
                for c in make_reader(stream).get_summary().chunk_indexes]


def _cut_mid_chunk(bag: Path, chunk: int) -> tuple[Path, int]:
    """Copy of the bag's file cut in the middle of chunk ``chunk``; messages before it."""
    file = bag / 'good_0.mcap'
    start, length = _chunk_offsets(file)[chunk]
    cut = bag.parent / 'cut'
    cut.mkdir()
    data = file.read_bytes()[:start + length // 2]
    (cut / 'cut_0.mcap').write_bytes(data)
    return cut, _count_with_stream_reader(cut / 'cut_0.mcap')


def _count_with_stream_reader(path: Path) -> int:
    """Messages the mcap library's StreamReader yields before the file ends (independent)."""
    count = 0
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, emit_chunks=True).records:
                if type(record).__name__ == 'Chunk':
                    from mcap.stream_reader import breakup_chunk
                    count += sum(isinstance(r, Message) for r in breakup_chunk(record))
                elif isinstance(record, Message):
                    count += 1
        except Exception:  # noqa: BLE001 - the cut ends the stream somehow; count what came
            pass
    return count


def _one_line_error(call: Callable[[], object], kind: str) -> BagError:
    with pytest.raises(BagError) as err:
        call()
    assert err.value.kind == kind
    assert '\n' not in str(err.value) and str(err.value)
    return err.value


@pytest.mark.parametrize('opener', [
    lambda p: BagReader(p), lambda p: list(read_messages(p)), bag_info, repair_bag])
def test_missing_bag_raises_one_line_error(tmp_path: Path, opener: Callable) -> None:
    err = _one_line_error(lambda: opener(tmp_path / 'nothing'), 'missing')
    assert 'does not exist' in str(err)


@pytest.mark.parametrize('opener', [lambda p: BagReader(p), bag_info, repair_bag])
def test_empty_file_raises_one_line_error(tmp_path: Path, opener: Callable) -> None:
    (tmp_path / 'e').mkdir()
    (tmp_path / 'e' / 'e_0.mcap').write_bytes(b'')
    assert 'is empty' in str(_one_line_error(lambda: opener(tmp_path / 'e'), 'empty'))


@pytest.mark.parametrize('opener', [lambda p: BagReader(p), bag_info, repair_bag])
def test_not_mcap_file_raises_one_line_error(tmp_path: Path, opener: Callable) -> None:
    path = tmp_path / 'notes.mcap'
    path.write_text('just some text, not a bag at all\n' * 10)
    assert 'not an MCAP file' in str(_one_line_error(lambda: opener(path), 'not_mcap'))


def test_sqlite_bag_is_not_mcap(tmp_path: Path) -> None:
    (tmp_path / 'old').mkdir()
    (tmp_path / 'old' / 'old_0.mcap').write_bytes(b'SQLite format 3\x00' + bytes(100))
    _one_line_error(lambda: BagReader(tmp_path / 'old'), 'not_mcap')


def test_folder_without_mcap_file_raises_one_line_error(tmp_path: Path) -> None:
    (tmp_path / 'f').mkdir()
    assert 'holds no .mcap file' in str(_one_line_error(lambda: BagReader(tmp_path / 'f'),
                                                        'missing'))


@pytest.mark.parametrize('opener', [lambda p: BagReader(p), lambda p: list(read_messages(p)),
                                    bag_info])
def test_truncated_mid_chunk_raises_one_line_error(complete: Path, opener: Callable) -> None:
    cut, _ = _cut_mid_chunk(complete, 3)
    assert 'truncated' in str(_one_line_error(lambda: opener(cut), 'truncated'))


def test_truncated_inside_the_magic_is_truncated(tmp_path: Path) -> None:
    path = tmp_path / 'x.mcap'
    path.write_bytes(b'\x89MCA')
    _one_line_error(lambda: BagReader(path), 'truncated')


def test_salvage_reads_every_message_of_complete_chunks_and_none_of_the_cut_one(
        complete: Path, configuration_cdr: Callable[[int], bytes]) -> None:
    cut, expected = _cut_mid_chunk(complete, 3)
    reader = BagReader(cut, salvage=True)
    messages = list(reader.messages())
    assert reader.truncated
    assert 0 < len(messages) == expected == reader.message_count
    assert [m.data for m in messages] == [configuration_cdr(s) for s in range(len(messages))]
    assert reader.files[0].dropped_bytes > 0


def test_salvage_of_a_complete_bag_reads_everything(complete: Path) -> None:
    assert sum(1 for _ in read_messages(complete, salvage=True)) == 200


def test_salvage_stops_at_a_chunk_with_a_bad_crc(complete: Path) -> None:
    cut, _ = _cut_mid_chunk(complete, 3)
    file = cut / 'cut_0.mcap'
    start, length = _chunk_offsets(complete / 'good_0.mcap')[1]
    data = bytearray(file.read_bytes())
    data[start + length - 20] ^= 0xFF  # flip a byte inside chunk 1's records
    file.write_bytes(bytes(data))
    with pytest.raises(BagError, match='unreadable record') as err:
        list(read_messages(cut, salvage=True))
    assert err.value.kind == 'corrupt'


def test_corrupt_complete_file_raises_one_line_error(complete: Path, tmp_path: Path) -> None:
    bad = tmp_path / 'bad'
    shutil.copytree(complete, bad)
    file = bad / 'good_0.mcap'
    start, _ = _chunk_offsets(file)[2]
    data = bytearray(file.read_bytes())
    data[start + 50:start + 58] = b'\xff' * 8  # the first message's record length
    file.write_bytes(bytes(data))
    _one_line_error(lambda: list(read_messages(bad)), 'corrupt')
