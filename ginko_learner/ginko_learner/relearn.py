"""Relearning a recorded run offline: a bag's message stream back into the learner's memory.

The live learner pairs /ginko/configuration and /ginko/executed_action messages into experiences
with :class:`ExperienceBuilder`, learns those whose action succeeded, and publishes every relearn
request with the number of experiences it followed (/ginko/learner/relearns) and its parameters
and initial model (latched /ginko/learner/parameters). A bag of the run holds all of them, in
receive order (the recorder's log time). :func:`relearn_from_messages` rebuilds from them the
memory the learner had: same regions, behaviours, data counts and counters. ``overrides`` learn
the same stream with another strategy.

Pure (no rclpy, no ginko_msgs), so `scripts/ginko relearn` runs on a laptop with only Python.
Messages may be raw CDR bytes or objects with the messages' fields (rclpy or rosbags messages,
test doubles). Speed (issue 9 asks for 50,000 experiences/s, reading included) comes from three
choices, each exact:

* raw messages of one length share one CDR layout, so a whole group is decoded with numpy
  views once its invariant bytes (frame id, sensor names, string lengths) are checked equal
  to those of its first message; the rest is decoded one by one;
* pairing is vectorised when the result provably equals :class:`ExperienceBuilder`'s (unique
  (episode, step) keys and its window never full); otherwise the builder itself pairs them;
* learning goes through :meth:`RegionMemory.observe_many` in batches between relearn points,
  which gives exactly the result of ``observe`` per experience.
"""
from __future__ import annotations

import itertools
import json
import re
import struct
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import numpy as np

from ginko_learner.errors import GinkoError, InvalidDataError, InvalidParameterError
from ginko_learner.experience import ExperienceBuilder
from ginko_learner.memory import RegionMemory
from ginko_learner.replay import apply_relearn, check_relearn, memory_from_parameters

CONFIGURATION_TOPIC = '/ginko/configuration'
EXECUTED_ACTION_TOPIC = '/ginko/executed_action'
PARAMETERS_TOPIC = '/ginko/learner/parameters'
RELEARNS_TOPIC = '/ginko/learner/relearns'
STATUS_TOPIC = '/ginko/learner/status'
TOPICS = (CONFIGURATION_TOPIC, EXECUTED_ACTION_TOPIC, PARAMETERS_TOPIC, RELEARNS_TOPIC,
          STATUS_TOPIC)
"""Every topic relearning reads; a bag reader can skip the others."""

TYPES = {CONFIGURATION_TOPIC: 'ginko_msgs/msg/Configuration',
         EXECUTED_ACTION_TOPIC: 'ginko_msgs/msg/ExecutedAction',
         PARAMETERS_TOPIC: 'std_msgs/msg/String',
         RELEARNS_TOPIC: 'std_msgs/msg/String',
         STATUS_TOPIC: 'ginko_msgs/msg/LearnerStatus'}
"""The message type of each topic read."""

OVERRIDES = ('repartitioning', 'consistency', 'boundary', 'passive_interval')
"""Learner parameters that ``overrides`` may replace."""

BATCH = 4096
"""Experiences per ``observe_many`` call: large enough to be fast, small enough for progress."""

WINDOW = 4096
"""The live learner's ExperienceBuilder window (its default)."""

Decoder = Callable[[str, bytes], Any]
"""Decodes the raw CDR bytes of a message of a topic into an object with the message's fields."""


# -- results --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RelearnRequest:
    """A recorded relearn request: applied after ``experiences`` experiences were learned."""

    experiences: int
    request: Mapping[str, str]


@dataclass(frozen=True)
class OnlineStatus:
    """A /ginko/learner/status: what the live learner had acknowledged when it was sent."""

    experiences: int
    misclassifications: int
    repartitions: int
    regions: int


@dataclass(frozen=True)
class RelearnResult:
    """What relearning a stream produced, and how much of the stream it used.

    Attributes:
        memory: The relearned memory.
        parameters: The learner parameters learned with (recorded or given, then overrides).
        parameters_source: ``'bag'`` (recorded) or ``'given'`` (the caller's).
        overrides: The strategy parameters replaced.
        experiences: Experiences learned.
        relearns_applied: Recorded relearn requests applied at their place in the stream.
        relearns_skipped: Requests recorded after more experiences than the stream holds
            (a truncated bag) or invalid for this memory.
        dropped: Unpaired configurations or actions the builder dropped (its window was full).
        rejected: Experiences the memory refused (NaN values, unknown action, wrong sizes), as
            the live learner refuses them.
        ignored_configurations: Configurations whose sensor names differ from the model's.
        failed_actions: ExecutedAction messages with ``success=false`` (nothing moved).
        messages: Messages read of the relearning topics.
        online: The last recorded learner status, if the stream has one.
        seconds: Wall time of decoding, pairing and learning (reading included when the
            messages come from a lazy reader).
        vectorised: Whether pairing took the vectorised path and no raw message had to be
            decoded one by one.
    """

    memory: RegionMemory
    parameters: Mapping[str, Any]
    parameters_source: str
    overrides: Mapping[str, Any] = field(default_factory=dict)
    experiences: int = 0
    relearns_applied: int = 0
    relearns_skipped: int = 0
    dropped: int = 0
    rejected: int = 0
    ignored_configurations: int = 0
    failed_actions: int = 0
    messages: int = 0
    online: Optional[OnlineStatus] = None
    seconds: float = 0.0
    vectorised: bool = True

    @property
    def experiences_per_s(self) -> float:
        """Learning rate over :attr:`seconds`."""
        return self.experiences / self.seconds if self.seconds > 0 else 0.0

    @property
    def strategy(self) -> str:
        """``repartitioning-consistency-boundary`` of the memory at the end."""
        m = self.memory
        return f'{m.repartitioning}-{m.consistency}-{m.boundary}'


# -- raw CDR decoding, one message ----------------------------------------------------------------
#
# ROS 2 (Fast DDS, XCDR1) lays out a message after a 4-byte encapsulation header (0x00 0x01:
# little endian, 0x00 0x00: big endian); each primitive is aligned to its size (at most 8)
# relative to the end of that header; a string is a uint32 length counting a final NUL, then the
# bytes; a sequence a uint32 count, then the elements. The tests check these decoders against
# rosbags' deserialiser.


class CdrError(InvalidDataError):
    """Bytes that are not a CDR message of the expected type."""


_U32 = {'<': struct.Struct('<I').unpack_from, '>': struct.Struct('>I').unpack_from}
_U64 = {'<': struct.Struct('<Q').unpack_from, '>': struct.Struct('>Q').unpack_from}
_DECODE_ERRORS = (struct.error, UnicodeDecodeError, IndexError, ValueError)


def _endian(data: bytes) -> str:
    if len(data) < 4 or data[0] != 0:
        raise CdrError('no CDR encapsulation header')
    if data[1] == 1:
        return '<'
    if data[1] == 0:
        return '>'
    raise CdrError(f'unsupported CDR encapsulation {data[1]:#04x} (expected plain CDR)')


def _align(pos: int, size: int) -> int:
    return pos + (-(pos - 4) % size)


def _string_at(data: bytes, pos: int, u32: Callable) -> tuple[int, int]:
    """Start and end (after the NUL) of the string whose length field is at ``pos``."""
    (n,) = u32(data, pos)
    end = pos + 4 + n
    if n == 0 or end > len(data):
        raise CdrError('a string runs past the end of the message')
    return pos + 4, end


@dataclass(frozen=True)
class ConfigurationFields:
    """The fields of ginko_msgs/Configuration that relearning uses."""

    step: int
    names: tuple[str, ...]
    values: tuple[float, ...]
    episode: int


@dataclass(frozen=True)
class ExecutedActionFields:
    """The fields of ginko_msgs/ExecutedAction that relearning uses."""

    step: int
    episode: int
    action: str
    success: bool


@dataclass(frozen=True)
class StringFields:
    """std_msgs/String."""

    data: str


@dataclass(frozen=True)
class _ConfigurationLayout:
    """Where a Configuration's fields lie (byte offsets) and which bytes must be shared."""

    endian: str
    step: int
    names_end: int
    names: tuple[str, ...]
    count: int
    values: int
    episode: int
    size: int
    invariant: tuple[tuple[int, int], ...]


def _configuration_layout(data: bytes) -> _ConfigurationLayout:
    e = _endian(data)
    u32 = _U32[e]
    _, pos = _string_at(data, 12, u32)  # header: stamp (8 bytes), frame_id
    step = _align(pos, 8)
    names_start = pos = step + 8
    (count,) = u32(data, pos)
    pos += 4
    names = []
    for _ in range(count):
        pos = _align(pos, 4)
        start, pos = _string_at(data, pos, u32)
        names.append(data[start:pos - 1].decode('utf-8'))
    pos = _align(pos, 4)
    names_end = pos
    (n_values,) = u32(data, pos)
    pos += 4
    if n_values:
        pos = _align(pos, 8)
    values = pos
    episode = _align(pos + 8 * n_values, 4)
    size = episode + 4
    if size > len(data):
        raise CdrError('message ends before its episode')
    invariant = ((0, 4), (12, step), (names_start, values), (size, len(data)))
    return _ConfigurationLayout(e, step, names_end, tuple(names), n_values, values, episode,
                                len(data), invariant)


def decode_configuration(data: bytes) -> ConfigurationFields:
    """The relearning fields of a raw ginko_msgs/Configuration."""
    try:
        lay = _configuration_layout(data)
        (step,) = _U64[lay.endian](data, lay.step)
        values = struct.unpack_from(f'{lay.endian}{lay.count}d', data, lay.values)
        (episode,) = _U32[lay.endian](data, lay.episode)
    except CdrError:
        raise
    except _DECODE_ERRORS as err:
        raise CdrError(f'not a ginko_msgs/msg/Configuration: {err}') from err
    return ConfigurationFields(step, lay.names, values, episode)


@dataclass(frozen=True)
class _ExecutedLayout:
    endian: str
    step: int
    action: tuple[int, int]
    success: int
    invariant: tuple[tuple[int, int], ...]


def _executed_layout(data: bytes) -> _ExecutedLayout:
    e = _endian(data)
    u32 = _U32[e]
    _, pos = _string_at(data, 12, u32)
    step = _align(pos, 8)
    action_field = step + 12  # after step (uint64) and episode (uint32)
    action_start, action_end = _string_at(data, action_field, u32)
    command = _align(action_end, 8)
    source_field = _align(command + 8, 4)
    _, success = _string_at(data, source_field, u32)
    if success >= len(data):
        raise CdrError('message ends before its success flag')
    _string_at(data, _align(success + 1, 4), u32)  # message
    # Shared by every message of this layout: all but stamp, step, episode, the action's
    # letters, command_id and success.
    invariant = ((0, 4), (12, step), (action_field, action_start), (action_end - 1, command),
                 (source_field, success), (success + 1, len(data)))
    return _ExecutedLayout(e, step, (action_start, action_end - 1), success, invariant)


def decode_executed_action(data: bytes) -> ExecutedActionFields:
    """The relearning fields of a raw ginko_msgs/ExecutedAction."""
    try:
        lay = _executed_layout(data)
        step, episode = struct.unpack_from(f'{lay.endian}QI', data, lay.step)
        action = data[lay.action[0]:lay.action[1]].decode('utf-8')
        success = data[lay.success] != 0
    except CdrError:
        raise
    except _DECODE_ERRORS as err:
        raise CdrError(f'not a ginko_msgs/msg/ExecutedAction: {err}') from err
    return ExecutedActionFields(step, episode, action, success)


def decode_string(data: bytes) -> StringFields:
    """A raw std_msgs/String."""
    try:
        start, end = _string_at(data, 4, _U32[_endian(data)])
        return StringFields(data[start:end - 1].decode('utf-8'))
    except CdrError:
        raise
    except _DECODE_ERRORS as err:
        raise CdrError(f'not a std_msgs/msg/String: {err}') from err


def decode_learner_status(data: bytes) -> OnlineStatus:
    """The counters of a raw ginko_msgs/LearnerStatus."""
    try:
        e = _endian(data)
        _, pos = _string_at(data, 12, _U32[e])
        # experiences, last_step, last_episode, (pad), misclassifications, repartitions, regions
        values = struct.unpack_from(f'{e}QQI4xQQI', data, _align(pos, 8))
    except CdrError:
        raise
    except _DECODE_ERRORS as err:
        raise CdrError(f'not a ginko_msgs/msg/LearnerStatus: {err}') from err
    experiences, _, _, mis, rep, regions = values
    return OnlineStatus(experiences, mis, rep, regions)


RAW_DECODERS: dict[str, Callable[[bytes], Any]] = {
    CONFIGURATION_TOPIC: decode_configuration, EXECUTED_ACTION_TOPIC: decode_executed_action,
    PARAMETERS_TOPIC: decode_string, RELEARNS_TOPIC: decode_string,
    STATUS_TOPIC: decode_learner_status}
"""The built-in decoder of each topic's raw bytes."""

# The fields (type, name) of each type's root definition that the decoders above assume.
LAYOUTS: dict[str, tuple[tuple[str, str], ...]] = {
    'ginko_msgs/msg/Configuration': (
        ('std_msgs/Header', 'header'), ('uint64', 'step'), ('string[]', 'names'),
        ('float64[]', 'values'), ('uint32', 'episode')),
    'ginko_msgs/msg/ExecutedAction': (
        ('std_msgs/Header', 'header'), ('uint64', 'step'), ('uint32', 'episode'),
        ('string', 'action'), ('uint64', 'command_id'), ('string', 'source'),
        ('bool', 'success'), ('string', 'message')),
    'ginko_msgs/msg/LearnerStatus': (
        ('std_msgs/Header', 'header'), ('uint64', 'experiences'), ('uint64', 'last_step'),
        ('uint32', 'last_episode'), ('uint64', 'misclassifications'),
        ('uint64', 'repartitions'), ('uint32', 'regions'), ('uint64', 'model_version')),
    'std_msgs/msg/String': (('string', 'data'),),
}


def schema_fields(text: str) -> tuple[tuple[str, str], ...]:
    """The (type, name) fields of the root message of a ``ros2msg`` schema text.

    >>> schema_fields('# a comment\\nuint64 step  # steps\\nstring[] names\\nint8 K = 3\\n')
    (('uint64', 'step'), ('string[]', 'names'))
    """
    fields = []
    for line in text.split('=' * 80)[0].splitlines():
        parts = line.split('#', 1)[0].strip().split(None, 1)
        if len(parts) < 2:
            continue
        kind, rest = parts
        name = re.split(r'[\s=]', rest, maxsplit=1)[0]
        if rest[len(name):].lstrip().startswith('='):
            continue  # a constant
        fields.append(('std_msgs/Header' if kind == 'Header' else kind.replace('/msg/', '/'),
                       name))
    return tuple(fields)


def raw_layout_matches(msgtype: str, schema_text: str) -> bool:
    """Whether the built-in raw decoder of ``msgtype`` fits a bag's schema of it."""
    expected = LAYOUTS.get(msgtype)
    return expected is not None and schema_fields(schema_text) == expected


# -- raw CDR decoding, many messages at once ------------------------------------------------------


def _rows(payloads: Sequence[bytes], index: np.ndarray, size: int) -> np.ndarray:
    """The payloads at ``index`` (all ``size`` bytes long) as an (n, size) uint8 array."""
    joined = b''.join([payloads[i] for i in index.tolist()])
    return np.frombuffer(joined, dtype=np.uint8).reshape(index.shape[0], size)


def _shared(rows: np.ndarray, spans: Iterable[tuple[int, int]]) -> np.ndarray:
    """Rows whose bytes in ``spans`` equal the first row's there (one pass over the rows)."""
    mask = np.zeros(rows.shape[1], dtype=np.uint8)
    for a, b in spans:
        mask[a:b] = 0xFF
    return ~((rows ^ rows[0]) & mask).any(axis=1)


def _column(rows: np.ndarray, offset: int, dtype: str, count: int = 1) -> np.ndarray:
    width = np.dtype(dtype).itemsize * count
    return np.ascontiguousarray(rows[:, offset:offset + width]).view(dtype)


def _groups(payloads: Sequence[Any]) -> tuple[dict[int, np.ndarray], list[int]]:
    """Indexes of raw payloads by length, and the indexes of objects (decoded one by one)."""
    if set(map(type, payloads)) <= {bytes}:  # the usual case, checked at C speed
        lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
    else:
        lengths = np.fromiter((len(p) if isinstance(p, bytes) else -1 for p in payloads),
                              dtype=np.int64, count=len(payloads))
    objects = np.flatnonzero(lengths < 0).tolist()
    groups = {}
    raw = np.flatnonzero(lengths >= 0)
    if raw.size:
        order = raw[np.argsort(lengths[raw], kind='stable')]
        sizes, first = np.unique(lengths[order], return_index=True)
        bounds = np.append(first, order.size)
        for k, size in enumerate(sizes.tolist()):
            groups[size] = order[bounds[k]:bounds[k + 1]]
    return groups, objects


def _layouts(payloads: Sequence[Any], groups: Mapping[int, np.ndarray],
             layout_of: Callable[[bytes], Any], singles: list[int],
             tries: int = 8) -> Iterable[tuple[Any, np.ndarray, np.ndarray]]:
    """(layout, indexes, rows) of raw messages sharing the layout of one of them.

    Messages of one length may still differ in layout (action names of 9 and 10 letters pad
    to the same size), so each group is split by the layout of its first message that is not
    yet placed, a few times; what is left, and what does not parse, goes to ``singles``.
    """
    for size, index in groups.items():
        rows = _rows(payloads, index, size)
        for _ in range(tries):
            if not index.size:
                break
            try:
                lay = layout_of(payloads[int(index[0])])
            except _DECODE_ERRORS:
                lay = None  # decoded one by one below, which names the error
            if lay is None:
                singles.append(int(index[0]))
                index, rows = index[1:], rows[1:]
                continue
            ok = _shared(rows, lay.invariant)
            yield lay, index[ok], rows[ok]
            index, rows = index[~ok], rows[~ok]
        singles.extend(index.tolist())


@dataclass
class _Configurations:
    """Decoded configurations: keys, values (NaN rows where sizes differ), name matches."""

    episode: np.ndarray
    step: np.ndarray
    values: np.ndarray
    named: np.ndarray


def _decode_configurations(payloads: Sequence[Any], names: tuple[str, ...],
                           decode: Optional[Decoder]) -> tuple[_Configurations, bool]:
    n, dim = len(payloads), len(names)
    out = _Configurations(np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
                          np.full((n, dim), np.nan), np.zeros(n, dtype=bool))
    groups, singles = _groups(payloads)
    if decode is not None:  # another schema: every message through the caller's decoder
        singles, groups = list(range(n)), {}
    for lay, good, rows in _layouts(payloads, groups, _configuration_layout, singles):
        e = lay.endian
        out.step[good] = _column(rows, lay.step, f'{e}u8').ravel()
        out.episode[good] = _column(rows, lay.episode, f'{e}u4').ravel()
        if lay.names == names:
            out.named[good] = True
            if lay.count == dim:
                out.values[good] = _column(rows, lay.values, f'{e}f8', dim).reshape(-1, dim)
    raw_singles = 0
    for i in singles:
        msg = payloads[i]
        if isinstance(msg, (bytes, bytearray, memoryview)):
            raw_singles += 1
            msg = decode(CONFIGURATION_TOPIC, bytes(msg)) if decode else \
                decode_configuration(bytes(msg))
        out.step[i], out.episode[i] = int(msg.step), int(msg.episode)
        if tuple(msg.names) == names:
            out.named[i] = True
            values = [float(v) for v in msg.values]
            if len(values) == dim:
                out.values[i] = values
    return out, not raw_singles


@dataclass
class _Actions:
    """Decoded executed actions: keys, action names (an index into ``names``), success."""

    episode: np.ndarray
    step: np.ndarray
    action: np.ndarray
    names: list[str]
    success: np.ndarray


def _decode_actions(payloads: Sequence[Any], decode: Optional[Decoder]) -> tuple[_Actions, bool]:
    n = len(payloads)
    out = _Actions(np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64),
                   np.zeros(n, dtype=np.int64), [], np.zeros(n, dtype=bool))
    lookup: dict[str, int] = {}

    def code(name: str) -> int:
        if name not in lookup:
            lookup[name] = len(out.names)
            out.names.append(name)
        return lookup[name]

    groups, singles = _groups(payloads)
    if decode is not None:  # another schema: every message through the caller's decoder
        singles, groups = list(range(n)), {}
    for lay, good, rows in _layouts(payloads, groups, _executed_layout, singles):
        e = lay.endian
        out.step[good] = _column(rows, lay.step, f'{e}u8').ravel()
        out.episode[good] = _column(rows, lay.step + 8, f'{e}u4').ravel()
        out.success[good] = rows[:, lay.success] != 0
        a, b = lay.action
        if b == a:  # an empty action name
            out.action[good] = code('')
            continue
        # Letters of equal length as fixed-width byte strings: one decode per distinct name
        # (numpy drops trailing NULs, which ROS strings never hold).
        texts, inverse = np.unique(np.ascontiguousarray(rows[:, a:b]).view(f'S{b - a}'),
                                   return_inverse=True)
        try:
            codes = np.array([code(t.decode('utf-8')) for t in texts.tolist()], dtype=np.int64)
        except UnicodeDecodeError as err:
            raise CdrError(f'not a ginko_msgs/msg/ExecutedAction: {err}') from err
        out.action[good] = codes[inverse.ravel()]
    raw_singles = 0
    for i in singles:
        msg = payloads[i]
        if isinstance(msg, (bytes, bytearray, memoryview)):
            raw_singles += 1
            msg = decode(EXECUTED_ACTION_TOPIC, bytes(msg)) if decode else \
                decode_executed_action(bytes(msg))
        out.step[i], out.episode[i] = int(msg.step), int(msg.episode)
        out.action[i] = code(str(msg.action))
        out.success[i] = bool(msg.success)
    return out, not raw_singles


# -- pairing --------------------------------------------------------------------------------------


_MAX_STEP = (1 << 32) - 1
_MAX_EPISODE = (1 << 31) - 1


def _pair_vectorised(c_episode: np.ndarray, c_step: np.ndarray, c_pos: np.ndarray,
                     a_episode: np.ndarray, a_step: np.ndarray, a_pos: np.ndarray,
                     window: int) -> Optional[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """ExperienceBuilder's experiences as (before, after, action) row indexes, or None.

    With unique keys the builder emits experience (e, s) exactly when the action (e, s) and the
    configurations (e, s-1) and (e, s) have all arrived, at the last of those three events, as
    long as (e, s+1) was not emitted before (it pops configuration (e, s)); two experiences of
    one event come in step order. It never drops anything while neither of its tables holds
    more than ``window`` entries. None when any of this does not hold.
    """
    if (c_step.size and (c_step.max() >= _MAX_STEP or c_episode.max() >= _MAX_EPISODE)) or \
            (a_step.size and (a_step.max() >= _MAX_STEP or a_episode.max() >= _MAX_EPISODE)):
        return None  # keys would not fit one int64
    c_key = (c_episode << 32) | c_step
    a_key = (a_episode << 32) | a_step
    c_order = np.argsort(c_key, kind='stable')
    c_sorted = c_key[c_order]
    if np.any(c_sorted[1:] == c_sorted[:-1]) or np.unique(a_key).size != a_key.size:
        return None

    def find(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not c_sorted.size:
            return np.zeros(keys.shape, dtype=bool), np.zeros(keys.shape, dtype=np.int64)
        at = np.minimum(np.searchsorted(c_sorted, keys), c_sorted.size - 1)
        return c_sorted[at] == keys, c_order[at]

    has_after, after = find(a_key)
    has_before, before = find(a_key - 1)
    emitted = np.flatnonzero(has_after & has_before & (a_step >= 1))
    after, before = after[emitted], before[emitted]
    when = np.maximum(a_pos[emitted], np.maximum(c_pos[after], c_pos[before]))
    # Emitting (e, s+1) pops configuration (e, s); if that happens before (e, s) completes,
    # (e, s) is never emitted. Only reordering within a topic does that: leave it to the
    # builder.
    by_key = np.argsort(a_key[emitted], kind='stable')
    keys, times = a_key[emitted][by_key], when[by_key]
    if np.any((keys[1:] == keys[:-1] + 1) & (times[1:] < times[:-1])):
        return None
    order = np.lexsort((a_step[emitted], when))
    when_sorted = when[order]
    # Table sizes after each insertion: inserted so far minus popped so far (same event too).
    c_inserted = np.sort(c_pos)
    a_inserted = np.sort(a_pos)
    c_size = np.arange(1, c_inserted.size + 1) - np.searchsorted(when_sorted, c_inserted,
                                                                 side='right')
    a_size = np.arange(1, a_inserted.size + 1) - np.searchsorted(when_sorted, a_inserted,
                                                                 side='right')
    if (c_size.size and c_size.max() > window) or (a_size.size and a_size.max() > window):
        return None
    return before[order], after[order], emitted[order]


def _pair_with_builder(c_episode: np.ndarray, c_step: np.ndarray, c_pos: np.ndarray,
                       a_episode: np.ndarray, a_step: np.ndarray, a_pos: np.ndarray,
                       window: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The live learner's ExperienceBuilder itself, fed row indexes as one-sensor 'values'."""
    builder = ExperienceBuilder(window=window)
    kinds = np.concatenate([np.zeros(c_pos.size, dtype=np.int64),
                            np.ones(a_pos.size, dtype=np.int64)])
    rows = np.concatenate([np.arange(c_pos.size), np.arange(a_pos.size)])
    order = np.argsort(np.concatenate([c_pos, a_pos]), kind='stable')
    c_ep, c_st, a_ep, a_st = (c_episode.tolist(), c_step.tolist(), a_episode.tolist(),
                              a_step.tolist())
    before: list[int] = []
    after: list[int] = []
    action: list[int] = []
    for kind, row in zip(kinds[order].tolist(), rows[order].tolist()):
        if kind == 0:
            made = builder.add_configuration(c_ep[row], c_st[row], (row,))
        else:
            made = builder.add_action(a_ep[row], a_st[row], str(row))
        for exp in made:
            before.append(int(exp.before[0]))
            after.append(int(exp.after[0]))
            action.append(int(exp.action))
    return (np.array(before, dtype=np.int64), np.array(after, dtype=np.int64),
            np.array(action, dtype=np.int64), builder.dropped)


# -- parameters -----------------------------------------------------------------------------------


def parse_parameters(text: str) -> dict[str, Any]:
    """The learner parameters from the JSON of a /ginko/learner/parameters message."""
    try:
        params = json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as err:
        raise InvalidParameterError(f'{PARAMETERS_TOPIC}: not JSON ({err})') from err
    if not isinstance(params, dict):
        raise InvalidParameterError(f'{PARAMETERS_TOPIC}: expected a JSON object')
    return params


def parse_relearn(text: str) -> RelearnRequest:
    """A relearn request from the JSON of a /ginko/learner/relearns message."""
    try:
        d = json.loads(text, parse_constant=_reject_constant)
        count = d['experiences']
        request = d['relearn']
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise ValueError('experiences must be an integer >= 0')
        if not isinstance(request, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in request.items()):
            raise ValueError('relearn must map strategy names to strings')
    except (ValueError, KeyError, TypeError, RecursionError) as err:
        raise InvalidDataError(f'{RELEARNS_TOPIC}: not a relearn record ({err})') from err
    return RelearnRequest(count, dict(request))


def check_overrides(overrides: Mapping[str, Any]) -> dict[str, Any]:
    """Validated strategy overrides (unset ones left out)."""
    out = {k: v for k, v in overrides.items() if v is not None and v != ''}
    unknown = sorted(set(out) - set(OVERRIDES))
    if unknown:
        raise InvalidParameterError(f'cannot override {unknown}; overridable: {list(OVERRIDES)}')
    if 'passive_interval' in out:
        value = out['passive_interval']
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise InvalidParameterError(
                f'passive_interval must be an integer >= 1, got {value!r}')
    return out


def _reject_constant(name: str) -> None:
    raise ValueError(f'non-finite number {name}')


# -- relearning -----------------------------------------------------------------------------------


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


def columns_from_messages(messages: Iterable[Any]) -> dict[str, TopicColumn]:
    """The relearning topics of a stream of ``(topic, message, log_time)`` as columns.

    Items may also be objects with ``topic``, ``data`` and ``log_time`` (ginko_bag's
    ``BagMessage``), which saves building a tuple per message.
    """
    found: dict[str, tuple[list, list, list]] = {t: ([], [], []) for t in TOPICS}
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


def _empty_column() -> TopicColumn:
    return TopicColumn([], np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))


def _stream_order(column: TopicColumn) -> list[Any]:
    """A column's messages by (log time, place)."""
    order = np.lexsort((column.places, column.log_times)).tolist()
    return [column.messages[i] for i in order]


def _ranks(configs: TopicColumn, actions: TopicColumn) -> tuple[np.ndarray, np.ndarray]:
    """Each configuration's and action's rank in the merged (log time, place) order."""
    times = np.concatenate([configs.log_times, actions.log_times]).astype(np.int64)
    places = np.concatenate([configs.places, actions.places]).astype(np.int64)
    rank = np.empty(times.size, dtype=np.int64)
    rank[np.lexsort((places, times))] = np.arange(times.size)
    return rank[:len(configs.messages)], rank[len(configs.messages):]


def _decoded(topic: str, message: Any, decode: Optional[Decoder]) -> Any:
    if isinstance(message, (bytes, bytearray, memoryview)):
        if decode is not None:
            return decode(topic, bytes(message))
        return RAW_DECODERS[topic](bytes(message))
    return message


def _online(message: Any) -> OnlineStatus:
    if isinstance(message, OnlineStatus):
        return message
    return OnlineStatus(int(message.experiences), int(message.misclassifications),
                        int(message.repartitions), int(message.regions))


def _pin(request: Mapping[str, str], overrides: Mapping[str, Any]) -> dict[str, str]:
    """A recorded request without the overridden strategies: the user's choice stays."""
    return {k: v for k, v in request.items() if k not in overrides}


def relearn_from_messages(
    messages: Iterable[Any],
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    params: Optional[Mapping[str, Any]] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    decode: Optional[Decoder] = None,
    window: int = WINDOW,
) -> RelearnResult:
    """Learn a recorded message stream again, as the live learner learned it.

    Args:
        messages: ``(topic, message, log_time)`` of a bag (or objects with those attributes
            and ``data``), in any order; a message is raw CDR bytes or an object with the
            message's fields. Topics outside :data:`TOPICS` are skipped.
        overrides: Strategy parameters (:data:`OVERRIDES`) that replace the recorded ones for
            the whole stream; recorded relearn requests are still applied at their place, but
            without the strategies overridden here.
        params: Learner parameters (as /ginko/learner/parameters carries them, or a learner's
            ROS parameters with ``initial_model``) for a stream that records none.
        progress: Called with (experiences learned, experiences in all) after each batch.
        decode: Decoder of raw bytes, for bags whose schemas differ from :data:`LAYOUTS`; by
            default the built-in (vectorised) decoders.
        window: The live learner's ExperienceBuilder window.

    Raises:
        InvalidParameterError: No parameters recorded or given, or bad parameters/overrides.
        InvalidDataError: A message that cannot be decoded, or a malformed relearn record.
    """
    start = time.perf_counter()
    return _relearn(columns_from_messages(messages), start, overrides=overrides, params=params,
                    progress=progress, decode=decode, window=window)


def relearn_from_columns(
    columns: Mapping[str, TopicColumn],
    *,
    overrides: Optional[Mapping[str, Any]] = None,
    params: Optional[Mapping[str, Any]] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    decode: Optional[Decoder] = None,
    window: int = WINDOW,
) -> RelearnResult:
    """:func:`relearn_from_messages` for a stream already split into topic columns."""
    return _relearn(columns, time.perf_counter(), overrides=overrides, params=params,
                    progress=progress, decode=decode, window=window)


def _relearn(columns: Mapping[str, TopicColumn], start: float, *,
             overrides: Optional[Mapping[str, Any]], params: Optional[Mapping[str, Any]],
             progress: Optional[Callable[[int, int], None]], decode: Optional[Decoder],
             window: int) -> RelearnResult:
    pinned = check_overrides(overrides or {})
    recorded_params = _stream_order(columns.get(PARAMETERS_TOPIC, _empty_column()))
    if recorded_params:  # the first is the learner's start; later ones follow relearns
        recorded = parse_parameters(_decoded(PARAMETERS_TOPIC, recorded_params[0], decode).data)
        source = 'bag'
    elif params is not None:
        recorded = dict(params)
        source = 'given'
    else:
        raise InvalidParameterError(
            f'the stream records no learner parameters ({PARAMETERS_TOPIC}) and none were '
            'given: pass the learner\'s parameters (e.g. --params FILE)')
    used = {**recorded, **pinned}
    try:
        memory = memory_from_parameters(used)
    except (GinkoError, TypeError, ValueError, AttributeError) as err:
        raise InvalidParameterError(f'unusable learner parameters ({source}): {err}') from err
    relearns = [parse_relearn(_decoded(RELEARNS_TOPIC, m, decode).data)
                for m in _stream_order(columns.get(RELEARNS_TOPIC, _empty_column()))]
    statuses = _stream_order(columns.get(STATUS_TOPIC, _empty_column()))
    online = _online(_decoded(STATUS_TOPIC, statuses[-1], decode)) if statuses else None

    config_column = columns.get(CONFIGURATION_TOPIC, _empty_column())
    action_column = columns.get(EXECUTED_ACTION_TOPIC, _empty_column())
    config_ranks, action_ranks = _ranks(config_column, action_column)
    names = tuple(memory.sensor_names)
    configs, fast_configs = _decode_configurations(config_column.messages, names, decode)
    actions, fast_actions = _decode_actions(action_column.messages, decode)
    named = np.flatnonzero(configs.named)  # the learner ignores the others altogether
    succeeded = np.flatnonzero(actions.success)
    keys = (configs.episode[named], configs.step[named], config_ranks[named],
            actions.episode[succeeded], actions.step[succeeded], action_ranks[succeeded],
            window)
    paired = _pair_vectorised(*keys)
    dropped = 0
    if paired is None:
        before_rows, after_rows, action_rows, dropped = _pair_with_builder(*keys)
    else:
        before_rows, after_rows, action_rows = paired
    before = configs.values[named[before_rows]]
    after = configs.values[named[after_rows]]
    known = np.array([name in memory.actions for name in actions.names], dtype=bool)
    codes = actions.action[succeeded[action_rows]]
    valid = np.isfinite(before).all(axis=1) & np.isfinite(after).all(axis=1) & known[codes]
    before, after, codes = before[valid], after[valid], codes[valid]
    action_names = [actions.names[c] for c in codes.tolist()]

    total = int(valid.sum())
    done = applied = skipped = 0

    def learn_until(stop: int) -> None:
        nonlocal done
        for a in range(done, stop, BATCH):
            b = min(a + BATCH, stop)
            memory.observe_many(before[a:b], action_names[a:b], after[a:b])
            done = b
            if progress is not None:
                progress(done, total)

    for relearn in sorted(relearns, key=lambda r: r.experiences):  # stable: recorded order
        if relearn.experiences > total:
            skipped += 1
            continue
        learn_until(relearn.experiences)
        request = _pin(relearn.request, pinned)
        try:
            check_relearn(request, memory)
        except GinkoError:
            skipped += 1  # the live learner refused it too
            continue
        apply_relearn(memory, request)
        applied += 1
    learn_until(total)
    messages = sum(len(c.messages) for t, c in columns.items() if t in TYPES)
    return RelearnResult(
        memory=memory, parameters=used, parameters_source=source, overrides=pinned,
        experiences=done, relearns_applied=applied, relearns_skipped=skipped, dropped=dropped,
        rejected=int(valid.size - total),
        ignored_configurations=int(configs.named.size - named.size),
        failed_actions=int(actions.success.size - succeeded.size), messages=messages,
        online=online, seconds=time.perf_counter() - start,
        vectorised=fast_configs and fast_actions and paired is not None)


__all__ = ['BATCH', 'CONFIGURATION_TOPIC', 'EXECUTED_ACTION_TOPIC', 'LAYOUTS', 'OVERRIDES',
           'PARAMETERS_TOPIC', 'RAW_DECODERS', 'RELEARNS_TOPIC', 'STATUS_TOPIC', 'TOPICS',
           'TYPES', 'WINDOW', 'CdrError', 'ConfigurationFields', 'ExecutedActionFields',
           'OnlineStatus', 'RelearnRequest', 'RelearnResult', 'StringFields', 'TopicColumn',
           'check_overrides', 'columns_from_messages', 'decode_configuration',
           'decode_executed_action',
           'decode_learner_status', 'decode_string', 'parse_parameters', 'parse_relearn',
           'raw_layout_matches', 'relearn_from_columns', 'relearn_from_messages',
           'schema_fields']
