"""A bag's messages as topic columns: the read every offline path of the lab shares.

A column holds one topic's messages (raw CDR bytes, or objects with the message's fields),
their receive times and their places in the whole stream. :func:`read_bag_columns` reads a
bag's topics into columns through the MCAP message indexes in bulk (:func:`read_columns`), or
message by message with ginko_bag's ``BagReader`` where that is not possible (a truncated
file, compression); :func:`columns_from_messages` makes them from any message stream. It also
says how to decode the bag's messages: the raw codec (``ginko_ros.cdr``) when the bag's
schemas fit its layouts, else rosbags' deserialiser with the bag's own definitions.
"""
from __future__ import annotations

import itertools
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import numpy as np

from ginko_bag.errors import CorruptChunkError
from ginko_lab.errors import LabError
from ginko_lab.topics import (CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, PARAMETERS_TOPIC,
                              RELEARNS_TOPIC, STATUS_TOPIC, TYPES)
from ginko_learner.errors import InvalidDataError
from ginko_ros.cdr import (decode_configuration, decode_executed, decode_learner_status,
                           decode_string)

__all__ = ['RAW_DECODERS', 'Decoder', 'OpenBag', 'TopicColumn', 'columns_from_messages',
           'decode_message', 'open_bag', 'read_bag_columns', 'read_columns', 'read_for_replay',
           'read_topics']

Decoder = Callable[[str, bytes], Any]
"""Decodes the raw CDR bytes of a message of a topic into an object with the message's fields."""

RAW_DECODERS: dict[str, Callable[[bytes], Any]] = {
    CONFIGURATION_TOPIC: decode_configuration, EXECUTED_ACTION_TOPIC: decode_executed,
    PARAMETERS_TOPIC: decode_string, RELEARNS_TOPIC: decode_string,
    STATUS_TOPIC: decode_learner_status}
"""The raw codec's decoder of each topic."""


def decode_message(topic: str, message: Any, decode: Optional[Decoder] = None) -> Any:
    """A message of a topic with its fields: raw bytes decoded by ``decode`` (else the raw
    codec), an object as it is."""
    if isinstance(message, (bytes, bytearray, memoryview)):
        if decode is not None:
            return decode(topic, bytes(message))
        return RAW_DECODERS[topic](bytes(message))
    return message

_CHUNK_FIXED = struct.Struct('<QQQI')
_MESSAGE_INDEX = struct.Struct('<BQHI')


@dataclass(frozen=True)
class TopicColumn:
    """One topic's messages as columns: what a bulk bag reader hands over without tuples.

    Attributes:
        messages: Raw CDR bytes or objects with the message's fields.
        log_times: Receive time of each, ns (int64).
        places: Place of each in the whole stream: integers that increase in stream (file)
            order across all topics; they break ties of equal log times.
    """

    messages: Sequence[Any]
    log_times: np.ndarray
    places: np.ndarray

    def __post_init__(self) -> None:
        if not len(self.messages) == len(self.log_times) == len(self.places):
            raise InvalidDataError(
                f'a topic column needs as many log times and places as messages; got '
                f'{len(self.messages)}, {len(self.log_times)} and {len(self.places)}')

    @classmethod
    def empty(cls) -> TopicColumn:
        return cls([], np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))

    def in_stream_order(self) -> list[Any]:
        """The messages by (log time, place)."""
        order = np.lexsort((self.places, self.log_times)).tolist()
        return [self.messages[i] for i in order]


def columns_from_messages(messages: Iterable[Any],
                          topics: Iterable[str] = tuple(TYPES)) -> dict[str, TopicColumn]:
    """The given topics of a stream of ``(topic, message, log_time)`` as columns.

    Items may also be objects with ``topic``, ``data`` and ``log_time`` (ginko_bag's
    ``BagMessage``), which saves building a tuple per message.
    """
    found: dict[str, tuple[list[Any], list[Any], list[Any]]] = {t: ([], [], []) for t in topics}
    iterator = iter(messages)
    first = next(iterator, None)
    if first is None:
        return {}
    if isinstance(first, tuple) and not hasattr(first, 'data'):
        items: Iterable[tuple[str, Any, int]] = itertools.chain([first], iterator)
    else:
        items = ((m.topic, m.data, m.log_time) for m in itertools.chain([first], iterator))
    get = found.get
    for n, (topic, message, log_time) in enumerate(items):
        column = get(topic)
        if column is not None:
            column[0].append(message)
            column[1].append(log_time)
            column[2].append(n)
    return {topic: TopicColumn(m, np.asarray(t, dtype=np.int64), np.asarray(p, dtype=np.int64))
            for topic, (m, t, p) in found.items() if m}


@dataclass
class OpenBag:
    """A bag checked file by file, with the channels and schemas of its MCAP summaries.

    Cheaper than ``BagReader`` for complete files (it parses no QoS YAML: a run's bag has some
    twenty topics); a ``BagReader`` is opened only when needed (truncated files, other schemas).
    """

    path: Path
    salvage: bool
    files: tuple[Any, ...]
    topics: dict[str, str]
    schemas: dict[str, tuple[str, str]]
    summaries: list[Any] = field(default_factory=list)
    cpu_seconds: float = 0.0
    namespace: str = ''
    """A namespaced graph's bag (``/NAME/ginko/...``): ``/NAME``; ``topics`` and every column
    then go by the lab's names (``/ginko/...``), ``recorded`` gives the bag's."""
    _reader: Any = None

    def local(self, topic: str) -> str:
        """A recorded topic name by the lab's name (the graph's namespace left out)."""
        ns = self.namespace
        return topic[len(ns):] if ns and topic.startswith(ns + '/') else topic

    def recorded(self, topic: str) -> str:
        """The recorded name of a topic of the lab's name."""
        return self.namespace + topic

    @property
    def complete(self) -> bool:
        return all(f.complete for f in self.files)

    @property
    def truncated(self) -> bool:
        return not self.complete

    @property
    def corrupt_chunks(self) -> int:
        """Chunks skipped under salvage because their CRC did not match."""
        return self._reader.corrupt_chunks if self._reader is not None else 0

    @property
    def reader(self) -> Any:
        """ginko_bag's BagReader of the bag (opened on first use)."""
        if self._reader is None:
            from ginko_bag.reader import BagReader
            self._reader = BagReader(self.path, salvage=self.salvage)
        return self._reader

    def decoder(self, topics: Iterable[str]) -> Optional[Decoder]:
        """None when the raw codec fits the bag's schemas of ``topics``; else rosbags'
        deserialiser with the bag's own definitions.

        Raises:
            LabError: a topic holds messages of another type than the lab reads.
        """
        from ginko_bag.reader import BagMessage
        from ginko_ros.layouts import raw_layout_matches

        types = self.topics
        present = [t for t in topics if t in types]
        for topic in present:
            if types[topic] != TYPES[topic]:
                raise LabError(f'{self.path}: {topic} holds {types[topic]} messages, expected '
                               f'{TYPES[topic]}')
        if all(raw_layout_matches(TYPES[t], self.schemas[types[t]][1])
               for t in present if types[t] in self.schemas):
            return None
        reader = self.reader

        def decode(topic: str, data: bytes) -> Any:
            return reader.deserialize(BagMessage(topic, TYPES[topic], data, 0, 0, 0))

        return decode


def open_bag(path: Path, *, salvage: bool = False) -> OpenBag:
    """Check every file of a bag.

    Raises:
        BagError: a missing, empty, non-MCAP or truncated (unless ``salvage``) bag (one line).
        LabError: an MCAP summary that cannot be read.
    """
    from mcap.reader import make_reader

    from ginko_bag.files import bag_files, check_file

    files = tuple(check_file(f) for f in bag_files(path))
    bag = OpenBag(path, salvage, files, {}, {})
    if not bag.complete:
        reader = bag.reader  # refuses a truncated bag unless salvage
        bag.topics = {t.name: t.type for t in reader.topics}
        bag.schemas = reader.schemas
        return _in_namespace(bag)
    try:
        for state in files:
            with open(state.path, 'rb') as stream:
                summary = make_reader(stream).get_summary()
            if summary is None:
                raise ValueError('no summary')
            bag.summaries.append(summary)
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                if schema is not None:
                    bag.topics.setdefault(channel.topic, schema.name)
                    bag.schemas.setdefault(schema.name, (schema.encoding, schema.data.decode()))
    except (OSError, ValueError, UnicodeDecodeError, KeyError, struct.error) as err:
        bag.reader  # noqa: B018 - let ginko_bag say what is wrong with the file
        raise LabError(f'{path}: unreadable MCAP summary ({err})') from err
    return _in_namespace(bag)


def _in_namespace(bag: OpenBag) -> OpenBag:
    """A bag of one namespaced graph (``scripts/ginko up --namespace NAME``: every topic
    ``/NAME/ginko/...``, no ``/ginko/configuration``) read by the lab's topic names."""
    if CONFIGURATION_TOPIC in bag.topics:
        return bag
    prefixes = {t[:-len(CONFIGURATION_TOPIC)] for t in bag.topics
                if t.endswith(CONFIGURATION_TOPIC)}
    if len(prefixes) == 1:
        bag.namespace = prefixes.pop()
        bag.topics = {bag.local(t): kind for t, kind in bag.topics.items()}
    return bag


def read_topics(bag: OpenBag, topics: Sequence[str]) -> tuple[dict[str, TopicColumn], bool]:
    """The topics' columns, and whether the bulk read through the indexes was used."""
    columns = read_columns(bag, topics)
    if columns is not None:
        return columns, True
    messages = bag.reader.messages(topics=[bag.recorded(t) for t in topics])
    if bag.namespace:
        messages = ((bag.local(m.topic), m.data, m.log_time) for m in messages)
    return columns_from_messages(messages, topics), False


def read_bag_columns(path: Path, topics: Sequence[str], *, salvage: bool = False
                     ) -> tuple[OpenBag, dict[str, TopicColumn], bool, Optional[Decoder]]:
    """Open a bag and read its topics: the open bag, the columns, whether the bulk read was
    used, and the decoder its schemas need (None: the raw codec)."""
    opened = open_bag(path, salvage=salvage)
    decode = opened.decoder(topics)
    columns, bulk = read_topics(opened, topics)
    return opened, columns, bulk, decode


def read_columns(bag: OpenBag, topics: Sequence[str]) -> Optional[dict[str, TopicColumn]]:
    """The topics' messages as columns, read through the MCAP message indexes in bulk.

    The same messages, bytes, log times and file order as ``BagReader.messages`` but without a
    Python object per message: offsets and lengths come out of the chunks' message indexes with
    numpy, so reading costs about a fifth. None when a file is not a complete, uncompressed,
    indexed MCAP file whose index counts match its statistics; then read message by message.
    """
    if not bag.complete or len(bag.summaries) != len(bag.files):
        return None
    found: dict[str, tuple[list[Any], list[Any], list[Any]]] = {t: ([], [], []) for t in topics}
    base = 0
    heads = np.arange(1, 31)
    try:
        for state, summary in zip(bag.files, bag.summaries):
            if not summary.chunk_indexes or summary.statistics is None:
                return None
            channels = {cid: bag.local(c.topic) for cid, c in summary.channels.items()
                        if bag.local(c.topic) in found}
            expected = {cid: summary.statistics.channel_message_counts.get(cid, 0)
                        for cid in channels}
            counted = dict.fromkeys(channels, 0)
            with open(state.path, 'rb') as stream:
                for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                    wanted = [cid for cid in index.message_index_offsets if cid in channels]
                    if not wanted:
                        continue
                    if index.compression:
                        return None
                    stream.seek(index.chunk_start_offset)
                    data = stream.read(index.chunk_length + index.message_index_length)
                    try:
                        readable = _read_chunk(data, index, wanted, channels, found, counted,
                                               heads, base, state.path)
                    except CorruptChunkError:
                        if bag.salvage:  # BagReader skips and counts it
                            return None
                        raise
                    if not readable:
                        return None
                    base += 1 << 40
            if counted != expected:
                return None
    except (OSError, ValueError, struct.error, IndexError, KeyError):
        return None
    return {topic: TopicColumn(m, np.concatenate(t), np.concatenate(p))
            for topic, (m, t, p) in found.items() if m}


def _read_chunk(data: bytes, index: Any, wanted: Sequence[int], channels: Mapping[int, str],
                found: dict[str, tuple[list[Any], list[Any], list[Any]]], counted: dict[int, int],
                heads: np.ndarray, base: int, path: Path) -> bool:
    """One chunk's messages of the wanted channels into ``found``; False: not readable so.

    Raises:
        CorruptChunkError: the chunk's records do not match its stored CRC.
    """
    pos = 9 + _CHUNK_FIXED.size
    (name_length,) = struct.unpack_from('<I', data, pos)
    pos += 4 + name_length
    (records_length,) = struct.unpack_from('<Q', data, pos)
    records = data[pos + 8:pos + 8 + records_length]
    if len(records) != records_length:
        return False
    stored = _CHUNK_FIXED.unpack_from(data, 9)[3]
    if stored and zlib.crc32(records) != stored:
        raise CorruptChunkError(path, index.chunk_start_offset, stored, zlib.crc32(records))
    raw = np.frombuffer(records, dtype=np.uint8)
    for cid in wanted:
        at = index.message_index_offsets[cid] - index.chunk_start_offset
        opcode, _, channel, size = _MESSAGE_INDEX.unpack_from(data, at)
        if opcode != 0x07 or channel != cid:
            return False
        pairs = np.frombuffer(data, dtype='<u8', count=size // 8,
                              offset=at + _MESSAGE_INDEX.size).reshape(-1, 2)
        offsets = pairs[:, 1].astype(np.int64)
        if offsets.size and offsets.max() + 31 > records_length:
            return False
        head = raw[offsets[:, None] + heads]
        if np.any(raw[offsets] != 0x05) or np.any(
                np.ascontiguousarray(head[:, 8:10]).view('<u2').ravel() != cid):
            return False
        lengths = np.ascontiguousarray(head[:, 0:8]).view('<u8').ravel()
        ends = offsets + 9 + lengths.astype(np.int64)
        if ends.size and ends.max() > records_length:
            return False
        log_times = np.ascontiguousarray(head[:, 14:22]).view('<u8').ravel()
        column = found[channels[cid]]
        column[0].extend([records[a:b] for a, b in zip((offsets + 31).tolist(), ends.tolist())])
        column[1].append(log_times.astype(np.int64))
        column[2].append(offsets + base)
        counted[cid] += offsets.size
    return True


def read_for_replay(bag: Path, topics: Sequence[str], *, salvage: bool = False
                    ) -> tuple[list[Any], dict[str, str], dict[str, Any]]:
    """The topics' messages (``BagMessage``) in log-time order (stable), their types and the
    QoS profiles their publishers offered, for publishing them again as recorded."""
    from ginko_bag.reader import BagReader

    reader = BagReader(bag, salvage=salvage)
    recorded = {t.name: t for t in reader.topics}
    missing = [t for t in topics if t not in recorded]
    if missing:
        raise LabError(f'{bag} records no {", ".join(missing)}; it has '
                       f'{", ".join(sorted(recorded)) or "no topics"}')
    messages = list(reader.messages(topics=list(topics)))
    if any(b.log_time < a.log_time for a, b in zip(messages, messages[1:])):
        messages.sort(key=lambda m: m.log_time)  # stable: equal times keep file order
    return (messages, {t: recorded[t].type for t in topics},
            {t: recorded[t].offered_qos_profiles for t in topics})
