"""Turn what a SIGKILLed recorder left into a complete rosbag2 bag.

A killed recorder leaves an MCAP file without summary and footer and no (or a stale)
``metadata.yaml``; every chunk it finished is on disk, the one it was filling is not. Repair
reads the complete records of each such file (``reader.salvage_records``: finished chunks,
CRC-checked), rewrites every message of them unchanged (bytes, log and publish times, sequence)
with the original schemas and channel metadata into a new file with summary and footer, and
writes ``metadata.yaml`` for all files of the bag. A damaged file is renamed ``<file>.damaged``
first and deleted only after its replacement is closed, so an interrupted repair can simply be
run again; it is kept when a corrupt chunk stopped the salvage early (what follows it may still
be recoverable with ``mcap recover``).

Upstream's equivalent is ``mcap recover`` followed by ``ros2 bag reindex``. ``continue_bag`` is
the recorder's ``append``: repair, then a writer on the bag's next split file.
"""
from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from mcap.records import Channel, Chunk, Message, Metadata, Schema

from ginko_bag.errors import BagError
from ginko_bag.files import (MAGIC, ROSBAG2_METADATA_NAME, FileState, bag_files, check_file,
                             split_index)
from ginko_bag.metadata import (
    METADATA_FILENAME, ROS_DISTRO, BagMetadata, parse_metadata, read_metadata, write_metadata)
from ginko_bag.reader import BagReader, salvage_records
from ginko_bag.writer import DEFAULT_CHUNK_SIZE, BagWriter

DAMAGED_SUFFIX = '.damaged'


@dataclass(frozen=True)
class RepairReport:
    """What a repair did.

    Attributes:
        path: The bag folder (or the lone ``.mcap`` file given).
        files: The data files, in split order.
        was_complete: Every file had its footer; at most ``metadata.yaml`` was (re)written.
        messages_saved: Messages in the repaired bag.
        topics: Messages per topic (every channel found, zero counts included).
        files_repaired: Files that lacked their footer and were rewritten.
        chunks_saved: Complete chunks read from the rewritten files.
        bytes_dropped: Bytes after their last complete record (unfinished chunks), lost.
        stopped_early: Why a salvage ended before the readable end of a file ('' if none).
        metadata_written: ``metadata.yaml`` was written.
        messages_unreadable: Messages of channels without a schema record, not rewritten.
        originals: Damaged files kept (``keep_original``, or a salvage that stopped early).
    """

    path: Path
    files: tuple[Path, ...]
    was_complete: bool
    messages_saved: int
    topics: Mapping[str, int] = field(default_factory=dict)
    files_repaired: int = 0
    chunks_saved: int = 0
    bytes_dropped: int = 0
    stopped_early: str = ''
    metadata_written: bool = False
    messages_unreadable: int = 0
    originals: tuple[Path, ...] = ()

    def summary(self) -> str:
        """One line for the CLI."""
        per_topic = ', '.join(f'{t}: {n}' for t, n in self.topics.items()) or 'no topics'
        if self.was_complete:
            action = 'wrote metadata.yaml for' if self.metadata_written else 'nothing to do for'
            return (f'{action} complete bag {self.path}: {self.messages_saved} messages '
                    f'({per_topic})')
        text = (f'repaired {self.path}: saved {self.messages_saved} messages ({per_topic}); '
                f'rewrote {self.files_repaired} file(s) from {self.chunks_saved} complete '
                f'chunks, dropping {self.bytes_dropped} bytes of unfinished chunks')
        if self.messages_unreadable:
            text += f'; {self.messages_unreadable} messages without schema left out'
        if self.stopped_early:
            text += f'; stopped early: {self.stopped_early}'
        if self.originals:
            text += f'; damaged original(s) kept: {", ".join(str(p) for p in self.originals)}'
        return text


@dataclass
class _Tally:
    chunks: int = 0
    unreadable: int = 0
    stopped: str = ''


def _data_files(path: Path) -> tuple[Path, list[Path], bool]:
    """(folder, data files by their final names, whether the folder is a bag to describe)."""
    if path.is_dir():
        names = {f for f in path.iterdir() if f.is_file() and f.name.endswith('.mcap')}
        names |= {f.with_name(f.name[:-len(DAMAGED_SUFFIX)])
                  for f in path.glob(f'*.mcap{DAMAGED_SUFFIX}')}
        if not names:
            bag_files(path)  # raises the usual "holds no .mcap file"
        return path, sorted(names, key=lambda f: (split_index(f), f.name)), True
    damaged = path.with_name(path.name + DAMAGED_SUFFIX)
    if not path.exists() and not damaged.exists():
        bag_files(path)  # raises "does not exist"
    if split_index(path) >= 0 and path.name.startswith(f'{path.parent.name}_'):
        return _data_files(path.parent)  # a bag's data file: the bag is the folder
    return path.parent, [path], False


def repair_bag(
    path: str | os.PathLike[str],
    *,
    keep_original: bool = False,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
) -> RepairReport:
    """Make a complete bag of a damaged one, saving every message of every complete chunk.

    Args:
        path: The bag folder (or one of its ``<folder>_N.mcap`` files: the same), or a lone
            ``.mcap`` file, which is repaired without writing any ``metadata.yaml``.
        keep_original: Keep damaged files as ``<file>.damaged`` (always kept when a corrupt
            chunk stopped the salvage early).
        chunk_size: Chunk size of rewritten files.

    Returns:
        What was saved.

    Raises:
        BagError: Missing, empty or not an MCAP file: nothing to save.
    """
    folder, files, describe = _data_files(Path(path))
    tally = _Tally()
    repaired = 0
    dropped = 0
    kept: list[Path] = []
    for file in files:
        damaged = file.with_name(file.name + DAMAGED_SUFFIX)
        source = damaged if damaged.is_file() else file
        state = check_file(source)
        if state.complete and source == file:
            continue
        if source == file:
            os.replace(file, damaged)
            state = FileState(damaged, state.size, state.complete, state.readable_bytes)
        before = tally.stopped
        _rewrite(file, state, chunk_size, tally)
        repaired += 1
        dropped += state.dropped_bytes
        if keep_original or tally.stopped != before:
            kept.append(damaged)
        else:
            damaged.unlink()
    metadata = BagReader(folder if describe else files[0]).to_metadata()
    written = False
    if describe and not _metadata_matches(folder, metadata):
        write_metadata(folder, metadata)
        written = True
    return RepairReport(
        path=Path(path), files=tuple(files), was_complete=repaired == 0,
        messages_saved=metadata.message_count,
        topics={t.name: t.message_count for t in metadata.topics}, files_repaired=repaired,
        chunks_saved=tally.chunks, bytes_dropped=dropped, stopped_early=tally.stopped,
        metadata_written=written, messages_unreadable=tally.unreadable, originals=tuple(kept))


def continue_bag(path: str | os.PathLike[str], **options: Any) -> BagWriter:
    """A writer that goes on with the bag in ``path`` (a recorder restarted after a crash).

    A folder holding files is repaired first (``repair_bag``: what a killed recorder left
    becomes a complete bag), then written on in its next split file ``<folder>_<N+1>.mcap``
    (``BagWriter(append=True)``); an empty or missing folder gets a new bag.

    Args:
        path: The bag folder.
        **options: ``BagWriter``'s other keyword arguments (``chunk_size``, ``custom_data``...).

    Raises:
        BagError: What ``repair_bag`` or ``BagWriter`` raise: nothing to save in a file, or a
            folder that cannot be written.
    """
    folder = Path(path)
    if folder.is_dir():
        _drop_unstarted(folder)
    if folder.is_dir() and any(folder.iterdir()):
        repair_bag(folder)
    return BagWriter(folder, append=True, **options)


def _drop_unstarted(folder: Path) -> None:
    """Remove the data files a recorder killed while opening them left: empty, or a part of
    the MCAP magic. Nothing was recorded in them; kept, they would stop every later recorder
    (the chaos run, ``bench/chaos.py``: a recorder killed at its start, then 13 restarts
    refused 'bag_1.mcap is empty')."""
    for file in folder.glob('*.mcap'):
        try:
            head = file.read_bytes() if file.stat().st_size <= len(MAGIC) else None
        except OSError:
            continue
        if head is not None and MAGIC.startswith(head):
            file.unlink()


def _metadata_matches(folder: Path, metadata: BagMetadata) -> bool:
    """Whether the folder's metadata.yaml exists and agrees with the files' counts."""
    try:
        current = read_metadata(folder)
    except BagError:
        return False
    return (current.relative_file_paths == metadata.relative_file_paths and
            current.message_count == metadata.message_count and
            {t.name: t.message_count for t in current.topics} ==
            {t.name: t.message_count for t in metadata.topics})


def _rewrite(file: Path, state: FileState, chunk_size: int, tally: _Tally) -> None:
    """Write the complete records of ``state`` into a new, finished ``file``."""
    schemas: dict[int, Schema] = {}
    topics_by_channel: dict[int, str] = {}
    ros_distro, custom_data = _recorded_settings(state)
    writer = BagWriter(file.parent, chunk_size=chunk_size, file_name=file.name, exist_ok=True,
                       ros_distro=ros_distro, custom_data=custom_data, metadata_file=False)
    try:
        for record in salvage_records(state, with_chunks=True):
            if isinstance(record, Chunk):
                tally.chunks += 1
            elif isinstance(record, Message):
                topic = topics_by_channel.get(record.channel_id)
                if topic is None:
                    tally.unreadable += 1
                    continue
                writer.write(topic, record.data, record.log_time, record.publish_time,
                             record.sequence)
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                _add_channel(writer, record, schemas, topics_by_channel)
    except BagError as err:
        if err.kind != 'corrupt':
            raise
        tally.stopped = str(err)
    finally:
        writer.close()


def _add_channel(writer: BagWriter, channel: Channel, schemas: Mapping[int, Schema],
                 topics_by_channel: dict[int, str]) -> None:
    schema = schemas.get(channel.schema_id)
    if schema is None:
        return
    if not writer.has_topic(channel.topic):
        writer.add_channel(channel.topic, schema.name, schema_encoding=schema.encoding,
                           schema_text=schema.data, message_encoding=channel.message_encoding,
                           metadata=channel.metadata)
    topics_by_channel[channel.id] = channel.topic


def _recorded_settings(state: FileState) -> tuple[str, dict[str, str]]:
    """ros_distro and custom_data from the file's first ``rosbag2`` metadata record."""
    with contextlib.closing(salvage_records(state, with_chunks=True)) as records:
        for record in records:
            if isinstance(record, Metadata) and record.name == ROSBAG2_METADATA_NAME:
                try:
                    meta = parse_metadata(record.metadata.get('serialized_metadata', ''),
                                          source='rosbag2 record')
                except BagError:
                    break
                return meta.ros_distro or ROS_DISTRO, dict(meta.custom_data)
            if isinstance(record, (Chunk, Message)):
                break
    return ROS_DISTRO, {}


__all__ = ['DAMAGED_SUFFIX', 'METADATA_FILENAME', 'RepairReport', 'continue_bag', 'repair_bag']
