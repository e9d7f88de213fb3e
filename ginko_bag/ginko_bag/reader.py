"""Read rosbag2 MCAP bags (folders or ``.mcap`` files) without ROS.

Complete files are read with ``mcap.reader.make_reader`` in file order, which is receive order
for bags from our recorder and rosbag2's default read order. A file without footer (what a
SIGKILLed recorder leaves) is refused unless ``salvage=True``: then the complete records are
found by walking record headers and fed to ``mcap.stream_reader.StreamReader`` with chunk CRCs
checked, so every message of a finished chunk is read and nothing of a half-written one.

Every chunk's CRC is checked (and the data section's CRC, where the writer stored one): a
mismatch is a ``CorruptChunkError`` naming the chunk, or with ``salvage=True`` the chunk is
skipped and counted in ``BagReader.corrupt_chunks``.

Messages stay raw CDR bytes; ``BagReader.deserialize`` decodes them with a rosbags typestore
built from the bag's own schemas, so bags open on machines without the message packages.
"""
from __future__ import annotations

import functools
import os
import struct
import zlib
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any, Generator, Iterable, Iterator, NamedTuple, cast

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from ginko_bag.errors import BagError, CorruptChunkError
from ginko_bag.files import (
    RECORD_HEADER, ROSBAG2_METADATA_NAME, FileState, bag_files, check_file)
from ginko_bag.metadata import (
    ROS_DISTRO, BagMetadata, FileInfo, TopicInfo, parse_metadata, parse_qos_profiles)

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

_READ_ERRORS = (McapError, struct.error, ValueError, KeyError, EOFError, OSError,
                UnicodeDecodeError, MemoryError)


class BagMessage(NamedTuple):
    """One recorded message, still serialized.

    Attributes:
        topic: Topic name.
        msgtype: ``pkg/msg/Type``.
        data: CDR bytes with the encapsulation header, as received.
        log_time: Receive time, ns since the epoch.
        publish_time: Send time, ns since the epoch.
        sequence: Publisher sequence number (0 if unknown).
    """

    topic: str
    msgtype: str
    data: bytes
    log_time: int
    publish_time: int
    sequence: int


class _Bounded:
    """A read-only view of the first ``limit`` bytes of a stream."""

    def __init__(self, stream: IO[bytes], limit: int) -> None:
        self._stream = stream
        self._left = limit

    def read(self, size: int = -1) -> bytes:
        if size < 0 or size > self._left:
            size = self._left
        data = self._stream.read(size)
        self._left -= len(data)
        return data


def salvage_records(state: FileState, *,
                    with_chunks: bool = False) -> Generator[Any, None, None]:
    """Records of the complete prefix of a file, chunks opened and CRC-checked.

    Args:
        state: The file, as ``check_file`` found it.
        with_chunks: Also yield each ``Chunk`` record just before the records inside it.

    Stops quietly at the end of the prefix; raises ``BagError`` (kind ``corrupt``) at a chunk
    whose CRC does not match or a record that does not parse, after yielding all before it.
    """
    with open(state.path, 'rb') as stream:
        reader = StreamReader(cast(IO[bytes], _Bounded(stream, state.readable_bytes)),
                              emit_chunks=True)
        records = reader.records
        while True:
            try:
                record = next(records)
                inner = breakup_chunk(record, validate_crc=True) \
                    if isinstance(record, Chunk) else None
            except StopIteration:
                return
            except EndOfFile:
                return
            except (McapError, struct.error, ValueError) as err:
                raise BagError(f'{state.path}: unreadable record after the last good chunk '
                               f'({type(err).__name__}: {err})', kind='corrupt') from err
            if inner is None:
                yield record
                continue
            if with_chunks:
                yield record
            yield from inner


class BagReader:
    """An open bag: its topics, schemas, messages and a typestore to decode them.

    Example:
        >>> with BagReader('run') as bag:  # doctest: +SKIP
        ...     for message in bag.messages(topics=['/ginko/configuration']):
        ...         configuration = bag.deserialize(message)
    """

    def __init__(self, path: str | os.PathLike[str], *, salvage: bool = False) -> None:
        """Check every file and read the topics.

        Args:
            path: A bag folder or an ``.mcap`` file.
            salvage: Read truncated files up to their last complete chunk instead of refusing.

        Raises:
            BagError: Missing, empty, not MCAP, truncated (unless ``salvage``) or corrupt.
        """
        self.path = Path(path)
        self.files = tuple(check_file(f) for f in bag_files(self.path))
        for state in self.files:
            if not state.complete and not salvage:
                raise BagError(
                    f'{state.path} is truncated (no MCAP footer: its recorder was killed?); '
                    f'repair it with `ginko bag repair {self.path}` or read it with --salvage',
                    kind='truncated')
        self.salvage = salvage
        self._corrupt: set[tuple[str, int]] = set()  # chunks skipped under salvage
        self._schemas: dict[str, tuple[str, bytes]] = {}
        self._topics: dict[str, TopicInfo] = {}
        self._typestore: Typestore | None = None
        self._times: list[tuple[int, int]] = []
        self.ros_distro = ''
        self.custom_data: dict[str, str] = {}
        self._file_times: list[tuple[int, int]] = []
        self._file_counts: list[int] = []
        for state in self.files:
            if state.complete:
                count, times = self._scan_summary(state)
            else:
                count, times = self._scan_salvage(state)
            self._file_counts.append(count)
            self._file_times.append(times or (0, 0))
            if times:
                self._times.append(times)

    # -- topics -----------------------------------------------------------------------------

    @property
    def topics(self) -> tuple[TopicInfo, ...]:
        """Every topic, with its message count in the readable part of the bag."""
        return tuple(self._topics.values())

    @property
    def corrupt_chunks(self) -> int:
        """Chunks skipped so far under salvage because their CRC did not match."""
        return len(self._corrupt)

    @property
    def corrupt_chunk_offsets(self) -> list[tuple[str, int]]:
        """(file, byte offset) of each such chunk."""
        return sorted(self._corrupt)

    @property
    def truncated(self) -> bool:
        """Whether any file lacks its footer (read in salvage mode)."""
        return any(not f.complete for f in self.files)

    @property
    def message_count(self) -> int:
        """Readable messages in all files."""
        return sum(t.message_count for t in self._topics.values())

    @property
    def start_time_ns(self) -> int:
        """Earliest log time (0 for a bag without messages)."""
        return min((t[0] for t in self._times), default=0)

    @property
    def end_time_ns(self) -> int:
        """Latest log time (0 for a bag without messages)."""
        return max((t[1] for t in self._times), default=0)

    def to_metadata(self) -> BagMetadata:
        """The ``metadata.yaml`` content matching what the files hold."""
        files = []
        for state, (start, end), count in zip(self.files, self._file_times, self._file_counts):
            files.append(FileInfo(path=state.path.name, starting_time_ns=start,
                                  duration_ns=end - start, message_count=count))
        return BagMetadata(
            starting_time_ns=self.start_time_ns,
            duration_ns=self.end_time_ns - self.start_time_ns,
            message_count=self.message_count, topics=self.topics,
            relative_file_paths=tuple(f.path for f in files), files=tuple(files),
            custom_data=dict(self.custom_data), ros_distro=self.ros_distro or ROS_DISTRO)

    @property
    def schemas(self) -> dict[str, tuple[str, str]]:
        """Message type -> (encoding, definition text), as stored in the bag."""
        return {name: (enc, data.decode()) for name, (enc, data) in self._schemas.items()}

    def _add_channel(self, channel: Channel, schema: Schema | None, count: int) -> None:
        if schema is not None and schema.name not in self._schemas:
            self._schemas[schema.name] = (schema.encoding, schema.data)
        old = self._topics.get(channel.topic)
        self._topics[channel.topic] = TopicInfo(
            name=channel.topic,
            type=schema.name if schema is not None else '',
            serialization_format=channel.message_encoding,
            offered_qos_profiles=_qos_or_empty(channel.metadata.get('offered_qos_profiles')),
            type_description_hash=channel.metadata.get('topic_type_hash', ''),
            message_count=count + (old.message_count if old else 0),
        )

    def _note_metadata(self, record: Metadata) -> None:
        if record.name != ROSBAG2_METADATA_NAME:
            return
        text = record.metadata.get('serialized_metadata', '')
        try:
            meta = parse_metadata(text, source='rosbag2 record') if text else None
        except BagError:
            meta = None
        if meta is not None:
            self.custom_data = dict(meta.custom_data)
        distro = meta.ros_distro if meta is not None else ''
        self.ros_distro = distro or record.metadata.get('ROS_DISTRO', self.ros_distro)

    def _scan_summary(self, state: FileState) -> tuple[int, tuple[int, int] | None]:
        try:
            with open(state.path, 'rb') as stream:
                reader = make_reader(stream)
                summary = reader.get_summary()
                if summary is None:
                    raise BagError(f'{state.path} has no MCAP summary', kind='corrupt')
                counts = summary.statistics.channel_message_counts if summary.statistics else {}
                for channel in summary.channels.values():
                    self._add_channel(channel, summary.schemas.get(channel.schema_id),
                                      counts.get(channel.id, 0))
                for record in reader.iter_metadata():
                    self._note_metadata(record)
                stats = summary.statistics
                if stats is None or not stats.message_count:
                    return 0, None
                return stats.message_count, (stats.message_start_time, stats.message_end_time)
        except BagError:
            raise
        except _READ_ERRORS as err:
            raise BagError(f'{state.path} is corrupt: {type(err).__name__}: {err}',
                           kind='corrupt') from err

    def _scan_salvage(self, state: FileState) -> tuple[int, tuple[int, int] | None]:
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        counts: dict[int, int] = {}
        start, end = None, 0
        for record in salvage_records(state):
            if isinstance(record, Message):
                counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                start = record.log_time if start is None else min(start, record.log_time)
                end = max(end, record.log_time)
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Metadata):
                self._note_metadata(record)
        for cid, channel in channels.items():
            self._add_channel(channel, schemas.get(channel.schema_id), counts.get(cid, 0))
        readable = sum(n for cid, n in counts.items() if cid in channels)
        return readable, None if start is None else (start, end)

    # -- messages ---------------------------------------------------------------------------

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Every readable message in file order, optionally only of some topics.

        Raises:
            BagError: A file turns out corrupt while reading.
        """
        wanted = None if topics is None else frozenset(topics)
        for state in self.files:
            if state.complete:
                yield from self._read_complete(state, wanted)
            else:
                yield from self._read_salvage(state, wanted)

    def _read_complete(self, state: FileState,
                       wanted: frozenset[str] | None) -> Iterator[BagMessage]:
        try:
            with open(state.path, 'rb') as stream:
                reader = make_reader(stream)
                summary = reader.get_summary()
                if summary is None or not summary.chunk_indexes or not summary.channels:
                    # Unchunked file, or channels only inside chunks: let the library walk it.
                    for schema, channel, message in reader.iter_messages(
                            topics=wanted, log_time_order=False):
                        yield BagMessage(channel.topic, schema.name if schema else '',
                                         message.data, message.log_time, message.publish_time,
                                         message.sequence)
                    return
                channels = {}
                for cid, channel in summary.channels.items():
                    if wanted is None or channel.topic in wanted:
                        schema = summary.schemas.get(channel.schema_id)
                        channels[cid] = (channel.topic, schema.name if schema else '')
                if wanted is None:
                    check_data_section(state.path, stream)
                for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                    if wanted is not None and index.message_index_offsets and not any(
                            cid in channels for cid in index.message_index_offsets):
                        continue
                    stream.seek(index.chunk_start_offset)
                    try:
                        messages = list(_chunk_messages(
                            stream.read(index.chunk_length), channels,
                            where=(state.path, index.chunk_start_offset)))
                    except CorruptChunkError:
                        if not self.salvage:
                            raise
                        self._corrupt.add((str(state.path), index.chunk_start_offset))
                        continue
                    yield from messages
        except _READ_ERRORS as err:
            raise BagError(f'{state.path} is corrupt: {type(err).__name__}: {err}',
                           kind='corrupt') from err

    def _read_salvage(self, state: FileState,
                      wanted: frozenset[str] | None) -> Iterator[BagMessage]:
        schemas: dict[int, Schema] = {}
        channels: dict[int, tuple[str, str]] = {}
        for record in salvage_records(state):
            if isinstance(record, Message):
                topic, msgtype = channels.get(record.channel_id, ('', ''))
                if topic and (wanted is None or topic in wanted):
                    yield BagMessage(topic, msgtype, record.data, record.log_time,
                                     record.publish_time, record.sequence)
            elif isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                schema = schemas.get(record.schema_id)
                channels[record.id] = (record.topic, schema.name if schema else '')

    # -- decoding ---------------------------------------------------------------------------

    @property
    def typestore(self) -> Typestore:
        """A rosbags typestore holding exactly the bag's own schemas."""
        if self._typestore is None:
            self._typestore = _typestore_from_schemas(self._schemas)
        return self._typestore

    def deserialize(self, message: BagMessage) -> Any:
        """Decode a message with the bag's schemas.

        Raises:
            BagError: The bytes do not match the schema of their type.
        """
        typestore = self.typestore
        try:
            return typestore.deserialize_cdr(message.data, message.msgtype)
        except _decode_errors() as err:
            raise BagError(f'{message.topic}: cannot decode a {message.msgtype} message at '
                           f'{message.log_time} ns: {err}', kind='corrupt') from err

    def hash_mismatches(self) -> dict[str, tuple[str, str]]:
        """Types whose recorded ``topic_type_hash`` differs from the hash of their schema."""
        result = {}
        for topic in self._topics.values():
            if topic.type_description_hash and topic.type in self._schemas:
                have = self.typestore.hash_rihs01(topic.type)
                if have != topic.type_description_hash:
                    result[topic.type] = (topic.type_description_hash, have)
        return result

    def close(self) -> None:
        """Nothing stays open between calls; kept for the context manager protocol."""

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()


_CHUNK_FIXED = struct.Struct('<QQQI')
_MESSAGE_FIELDS = struct.Struct('<HIQQ')


def check_data_section(path: Path, stream: IO[bytes]) -> None:
    """Raise ``BagError`` if the file's data section CRC is stored (nonzero) and wrong.

    The CRC covers every byte before the DataEnd record, which sits just before the summary
    (or the footer); our writer stores 0 (chunk CRCs cover the messages), rosbag2's stores it.
    """
    size = stream.seek(0, os.SEEK_END)
    if size < 8 + 29 + 13:
        return
    stream.seek(size - 8 - 29)
    footer = stream.read(29)
    opcode, _length, summary_start, _summary_offsets, _crc = struct.unpack('<BQQQI', footer)
    if opcode != 0x02:
        return
    end = summary_start if summary_start else size - 8 - 29
    stream.seek(end - 13)
    record = stream.read(13)
    if len(record) != 13 or record[0] != 0x0F:
        return
    (stored,) = struct.unpack_from('<I', record, 9)
    if not stored:
        return
    stream.seek(0)
    crc, left = 0, end - 13
    while left > 0:
        block = stream.read(min(left, 1 << 22))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        left -= len(block)
    if crc != stored:
        raise BagError(f'{path}: the data section fails its CRC check (stored {stored:#010x}, '
                       f'computed {crc:#010x}): the bag is corrupt', kind='corrupt')


def _chunk_messages(record: bytes, channels: dict[int, tuple[str, str]], *,
                    where: tuple[Path, int] = (Path(), 0)) -> Iterator[BagMessage]:
    """Messages of one chunk record, parsed with ``struct`` (about 5x the library's rate).

    The record layout is the MCAP spec's; a record whose lengths do not add up raises
    ``ValueError`` so the caller reports the file as corrupt; records that do not match the
    chunk's CRC (when stored, nonzero) raise ``CorruptChunkError`` naming ``where``.
    """
    view = memoryview(record)
    opcode, _length = RECORD_HEADER.unpack_from(view, 0)
    if opcode != 0x06:
        raise ValueError(f'chunk index points at opcode {opcode:#x}, not a chunk')
    _start, _end, uncompressed_size, stored_crc = _CHUNK_FIXED.unpack_from(view, 9)
    pos = 9 + _CHUNK_FIXED.size
    (name_length,) = struct.unpack_from('<I', view, pos)
    compression = bytes(view[pos + 4:pos + 4 + name_length]).decode()
    pos += 4 + name_length
    (records_length,) = struct.unpack_from('<Q', view, pos)
    pos += 8
    data = view[pos:pos + records_length]
    if len(data) != records_length:
        raise ValueError('chunk shorter than its declared length')
    if compression:
        data = memoryview(_decompress(compression, bytes(data), uncompressed_size))
    if stored_crc:
        computed = zlib.crc32(data)
        if computed != stored_crc:
            raise CorruptChunkError(where[0], where[1], stored_crc, computed)
    size = len(data)
    pos = 0
    header = RECORD_HEADER.unpack_from
    fields = _MESSAGE_FIELDS.unpack_from
    while pos < size:
        opcode, length = header(data, pos)
        end = pos + 9 + length
        if end > size:
            raise ValueError('record runs past the end of its chunk')
        if opcode == 0x05:
            cid, sequence, log_time, publish_time = fields(data, pos + 9)
            channel = channels.get(cid)
            if channel is not None:
                yield BagMessage(channel[0], channel[1], bytes(data[pos + 31:end]), log_time,
                                 publish_time, sequence)
        pos = end


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == 'zstd':
        import zstandard
        return zstandard.decompress(data, size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    raise ValueError(f'unsupported chunk compression {compression!r}')


def _qos_or_empty(text: str | None) -> tuple[Any, ...]:
    try:
        return parse_qos_profiles(text)
    except BagError:
        return ()


@functools.lru_cache(maxsize=1)
def _decode_errors() -> tuple[type[BaseException], ...]:
    from rosbags.serde import SerdeError
    return (SerdeError, KeyError, struct.error, ValueError, IndexError, TypeError)


def _typestore_from_schemas(schemas: dict[str, tuple[str, bytes]]) -> Typestore:
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
    from rosbags.typesys.base import TypesysError

    types: dict[str, Any] = {}
    separator = '=' * 80 + '\n'
    try:
        for name, (encoding, data) in schemas.items():
            text = data.decode()
            if encoding == 'ros2msg':
                types.update(get_types_from_msg(text, name))
            elif encoding == 'ros2idl':
                blocks = text.split(separator)[1:] if text.startswith(separator) else [text]
                for block in blocks:
                    idl = block.split('\n', 1)[1] if block.startswith('IDL: ') else block
                    types.update(get_types_from_idl(idl))
        store = get_typestore(Stores.EMPTY)
        store.register(types)
    except (TypesysError, UnicodeDecodeError, IndexError) as err:
        raise BagError(f'the bag\'s message definitions do not parse: {err}',
                       kind='corrupt') from err
    return store


def read_messages(
    path: str | os.PathLike[str],
    *,
    salvage: bool = False,
    topics: Iterable[str] | None = None,
) -> Iterator[BagMessage]:
    """Raw messages of a bag in file order; see ``BagReader`` for errors."""
    yield from BagReader(path, salvage=salvage).messages(topics)


def read_deserialized(
    path: str | os.PathLike[str],
    *,
    salvage: bool = False,
    topics: Iterable[str] | None = None,
) -> Iterator[tuple[BagMessage, Any]]:
    """Messages with their decoded objects (rosbags dataclasses built from the bag's schemas)."""
    reader = BagReader(path, salvage=salvage)
    for message in reader.messages(topics):
        yield message, reader.deserialize(message)
