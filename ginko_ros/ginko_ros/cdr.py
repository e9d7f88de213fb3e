"""GINKO's messages as raw CDR bytes: the one codec of the lock-step streams and their bags.

A lock-step step is a command and its two answers, and rclpy converts every Python message to
its C struct on ``publish(msg)`` and back on taking it: with three readers a publish took ~90 us
against ~50 us for the same message as bytes (``publish(bytes)``), and the conversions were
most of the explorer's, simulator's and learner's own time per step (``bench/graph_rate.py``).
So the simulator and the explorer take these topics raw and write them as bytes made here, the
learner and the monitor decode the streams here, and offline relearning decodes a bag's
messages here (``ginko_lab``). No rclpy import: relearning runs with plain Python.

ROS 2 (Fast DDS, XCDR1) lays out a message after a 4-byte encapsulation header (0x00 0x01:
little endian, 0x00 0x00: big endian); each primitive is aligned to its size (at most 8)
relative to the end of that header; a string is a uint32 length counting a final NUL, then the
bytes; a sequence a uint32 count, then the elements. Encoders write plain little-endian CDR, what
rclpy's ``serialize_message`` gives, from a template per layout (frame, sensor names; strings)
with the numbers packed in at fixed offsets. Decoders read both byte orders and check every
length, so bytes that are no such message raise :class:`CdrError` instead of giving garbage; a
little-endian message of a layout seen before only has its numbers unpacked (the layout
caches: a command 9 -> 2 us, an answer 13 -> 3 us; the learner's and the monitor's
configurations, decoded by layout afresh before the codecs were one, 5.5 -> 1.5 us, their
executed actions 4.1 -> 1.5 us, best of 7 on a loaded 2-core machine).
:func:`configuration_layout` and :func:`executed_layout` say where the numbers of one message
lie and which bytes every message of that layout shares, so a bag's messages decode as numpy
columns. ``ginko_ros.layouts`` checks the layouts assumed here against the installed
``.msg`` definitions; the tests read every field back with rclpy and rosbags.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

from ginko_ros.errors import CdrError

__all__ = ['CdrError', 'CommandEncoder', 'CommandFields', 'ConfigurationEncoder',
           'ConfigurationFields', 'ConfigurationLayout', 'ExecutedActionEncoder',
           'ExecutedFields', 'ExecutedLayout', 'LearnerStatusFields', 'StringFields',
           'configuration_layout', 'decode_command', 'decode_configuration', 'decode_executed',
           'decode_learner_status', 'decode_string', 'executed_layout']

_HEADER = b'\x00\x01\x00\x00'  # CDR, little endian
_NS_PER_S = 1_000_000_000
_MOST_TEMPLATES = 256


# -- encoding -------------------------------------------------------------------------------------


class _Writer:
    """Appends CDR fields, aligned relative to the end of the encapsulation header."""

    def __init__(self) -> None:
        self.data = bytearray(_HEADER)

    def align(self, size: int) -> int:
        self.data.extend(b'\x00' * (-(len(self.data) - 4) % size))
        return len(self.data)

    def slot(self, size: int) -> int:
        """Room for a number of ``size`` bytes, filled later; its offset."""
        at = self.align(size)
        self.data.extend(b'\x00' * size)
        return at

    def string(self, text: str) -> None:
        raw = text.encode('utf-8')
        self.align(4)
        self.data.extend(struct.pack('<I', len(raw) + 1))
        self.data.extend(raw + b'\x00')

    def header(self, frame_id: str) -> int:
        """A std_msgs/Header; the offset of its stamp (int32 sec, uint32 nanosec)."""
        stamp = self.slot(8)
        self.string(frame_id)
        return stamp


def _stamp(nanoseconds: int) -> tuple[int, int]:
    sec, nanosec = divmod(int(nanoseconds), _NS_PER_S)
    return sec, nanosec


class ConfigurationEncoder:
    """ginko_msgs/msg/Configuration as CDR bytes for fixed sensor names and frame."""

    def __init__(self, names: Sequence[str], frame_id: str) -> None:
        w = _Writer()
        self._stamp = w.header(frame_id)
        self._step = w.slot(8)
        w.align(4)
        w.data.extend(struct.pack('<I', len(names)))
        for name in names:
            w.string(name)
        w.align(4)
        w.data.extend(struct.pack('<I', len(names)))
        self._values = w.align(8) if names else len(w.data)
        w.data.extend(b'\x00' * (8 * len(names)))
        self._episode = w.slot(4)
        self._template = bytes(w.data)
        self._pack_values = struct.Struct(f'<{len(names)}d').pack_into
        self.count = len(names)

    def encode(self, *, step: int, values: Sequence[float], episode: int,
               nanoseconds: int) -> bytes:
        """The message's bytes; ``values`` must hold one value per sensor name."""
        if len(values) != self.count:
            raise ValueError(f'{len(values)} values for {self.count} sensors')
        data = bytearray(self._template)
        struct.pack_into('<iI', data, self._stamp, *_stamp(nanoseconds))
        struct.pack_into('<Q', data, self._step, step)
        self._pack_values(data, self._values, *values)
        struct.pack_into('<I', data, self._episode, episode)
        return bytes(data)


class ExecutedActionEncoder:
    """ginko_msgs/msg/ExecutedAction as CDR bytes for a fixed frame (templates per strings)."""

    def __init__(self, frame_id: str) -> None:
        self._frame_id = frame_id
        self._templates: dict[tuple[str, str, str], tuple[bytes, tuple[int, ...]]] = {}

    def _template(self, action: str, source: str, message: str
                  ) -> tuple[bytes, tuple[int, ...]]:
        key = (action, source, message)
        found = self._templates.get(key)
        if found is None:
            w = _Writer()
            stamp = w.header(self._frame_id)
            step = w.slot(8)
            episode = w.slot(4)
            w.string(action)
            command = w.slot(8)
            w.string(source)
            success = w.slot(1)
            w.string(message)
            if len(self._templates) >= _MOST_TEMPLATES:
                self._templates.clear()  # rejections carry free text: keep this bounded
            found = self._templates[key] = (bytes(w.data),
                                            (stamp, step, episode, command, success))
        return found

    def encode(self, *, step: int, episode: int, action: str, command_id: int, source: str,
               success: bool, message: str, nanoseconds: int) -> bytes:
        """The message's bytes."""
        template, (stamp, step_at, episode_at, command_at, success_at) = self._template(
            action, source, message)
        data = bytearray(template)
        struct.pack_into('<iI', data, stamp, *_stamp(nanoseconds))
        struct.pack_into('<Q', data, step_at, step)
        struct.pack_into('<I', data, episode_at, episode)
        struct.pack_into('<Q', data, command_at, command_id)
        data[success_at] = 1 if success else 0
        return bytes(data)


class CommandEncoder:
    """ginko_msgs/msg/ActionCommand as CDR bytes for one source (templates per action)."""

    def __init__(self, source: str, frame_id: str = '') -> None:
        self._source = source
        self._frame_id = frame_id
        self._templates: dict[str, tuple[bytes, int, int]] = {}

    def encode(self, *, action: str, command_id: int, sec: int, nanosec: int) -> bytes:
        """The message's bytes (stamp given as ``sec``, ``nanosec``: resends repeat it)."""
        found = self._templates.get(action)
        if found is None:
            w = _Writer()
            stamp = w.header(self._frame_id)
            w.string(action)
            at = w.slot(8)
            w.string(self._source)
            if len(self._templates) >= _MOST_TEMPLATES:
                self._templates.clear()
            found = self._templates[action] = (bytes(w.data), stamp, at)
        template, stamp, at = found
        data = bytearray(template)
        struct.pack_into('<iI', data, stamp, sec, nanosec)
        struct.pack_into('<Q', data, at, command_id)
        return bytes(data)


# -- decoding, one message ------------------------------------------------------------------------


_UNPACK = {e: {fmt: struct.Struct(e + fmt).unpack_from for fmt in ('I', 'Q', 'iI')}
           for e in '<>'}


class _Reader:
    """Reads CDR fields in order, checking every length against the data.

    The full decoder, on precompiled structs; on the lock-step path (a step is ~0.5 ms in all)
    a message of a layout seen before skips it (the layout caches below).
    """

    __slots__ = ('data', 'pos', 'what', 'size', 'endian', '_u32', '_u64', '_stamp')

    def __init__(self, data: bytes, what: str) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError(f'not a {what}: no plain CDR encapsulation header')
        self.data = data
        self.pos = 4
        self.what = what
        self.size = len(data)
        self.endian = '<' if data[1] == 1 else '>'
        unpack = _UNPACK[self.endian]
        self._u32, self._u64, self._stamp = unpack['I'], unpack['Q'], unpack['iI']

    def _at(self, align: int, size: int) -> int:
        """The offset of the next field of ``size`` bytes aligned to ``align``; moves past it."""
        pos = self.pos + (-(self.pos - 4) % align)
        end = pos + size
        if end > self.size:
            raise CdrError(f'not a {self.what}: it ends at byte {self.size}')
        self.pos = end
        return pos

    def u32(self) -> int:
        return self._u32(self.data, self._at(4, 4))[0]

    def u64(self) -> int:
        return self._u64(self.data, self._at(8, 8))[0]

    def stamp(self) -> tuple[int, int]:
        return self._stamp(self.data, self._at(4, 8))

    def boolean(self) -> bool:
        return self.data[self._at(1, 1)] != 0

    def string(self) -> str:
        n = self._u32(self.data, self._at(4, 4))[0]
        end = self.pos + n
        if n == 0 or end > self.size or self.data[end - 1] != 0:
            raise CdrError(f'not a {self.what}: a string runs past its end')
        try:
            text = self.data[self.pos:end - 1].decode('utf-8')
        except UnicodeDecodeError as err:
            raise CdrError(f'not a {self.what}: a string is not UTF-8 ({err})') from None
        self.pos = end
        return text

    def count(self, smallest: int) -> int:
        """A sequence's element count, checked against the bytes left (``smallest`` each)."""
        n = self.u32()
        if n * smallest > self.size - self.pos:
            raise CdrError(f'not a {self.what}: a sequence of {n} runs past its end')
        return n

    def doubles(self, n: int) -> tuple[float, ...]:
        if not n:
            return ()
        at = self._at(8, 8 * n)
        return struct.unpack_from(f'{self.endian}{n}d', self.data, at)


class CommandFields(NamedTuple):
    """The fields of a ginko_msgs/msg/ActionCommand."""

    sec: int
    nanosec: int
    frame_id: str
    action: str
    id: int
    source: str


class ExecutedFields(NamedTuple):
    """The fields of a ginko_msgs/msg/ExecutedAction."""

    sec: int
    nanosec: int
    frame_id: str
    step: int
    episode: int
    action: str
    command_id: int
    source: str
    success: bool
    message: str


class ConfigurationFields(NamedTuple):
    """The fields of a ginko_msgs/msg/Configuration."""

    sec: int
    nanosec: int
    frame_id: str
    step: int
    names: tuple[str, ...]
    values: tuple[float, ...]
    episode: int


class StringFields(NamedTuple):
    """std_msgs/msg/String."""

    data: str


class LearnerStatusFields(NamedTuple):
    """The counters of a ginko_msgs/msg/LearnerStatus (its header left out)."""

    experiences: int
    last_step: int
    last_episode: int
    misclassifications: int
    repartitions: int
    regions: int
    model_version: int
    refused: int = 0
    duplicates: int = 0
    steps_unseen: int = 0


# Layouts seen before, per message length: the bytes between and after the numbers (strings,
# their lengths, padding, and the trailing alignment a received payload may carry, which its
# encapsulation header counts) and where the numbers are. A message whose bytes between its
# numbers equal a known layout's decodes as the full reader would (what it reads depends on
# nothing else), so the stream path only unpacks numbers. Little endian only (what every ROS 2
# middleware here writes). Bounded: free text (rejection messages) clears it.
_MOST_LAYOUTS = 64
_command_layouts: dict[int, list[tuple[bytes, bytes, int, bytes, tuple[str, str, str]]]] = {}
_executed_layouts: dict[int, list[tuple[bytes, bytes, int, bytes, int, bytes, tuple]]] = {}
_configuration_layouts: dict[int, list[tuple]] = {}
_LE_STAMP = _UNPACK['<']['iI']
_LE_U64 = _UNPACK['<']['Q']
_LE_U32 = _UNPACK['<']['I']


def _remember(table: dict, size: int, layout: tuple) -> None:
    if sum(len(v) for v in table.values()) >= _MOST_LAYOUTS:
        table.clear()
    table.setdefault(size, []).append(layout)


def decode_command(data: bytes) -> CommandFields:
    """A raw ginko_msgs/msg/ActionCommand; raises CdrError when it is none."""
    for head, prefix, at, rest, (frame_id, action, source) in _command_layouts.get(
            len(data), ()):
        if data.startswith(prefix, 12) and data.endswith(rest) and data.startswith(head):
            sec, nanosec = _LE_STAMP(data, 4)
            return CommandFields(sec, nanosec, frame_id, action, _LE_U64(data, at)[0], source)
    r = _Reader(data, 'ginko_msgs/msg/ActionCommand')
    sec, nanosec = r.stamp()
    frame_id, action = r.string(), r.string()
    command_id = r.u64()
    at = r.pos - 8
    source = r.string()
    if data[1] == 1:  # little endian, as the fast path reads (trailing padding is kept in rest)
        _remember(_command_layouts, len(data),
                  (data[:4], data[12:at], at, data[at + 8:], (frame_id, action, source)))
    return CommandFields(sec, nanosec, frame_id, action, command_id, source)


def decode_executed(data: bytes) -> ExecutedFields:
    """A raw ginko_msgs/msg/ExecutedAction; raises CdrError when it is none."""
    for head, prefix, step_at, middle, command_at, rest, strings in _executed_layouts.get(
            len(data), ()):
        if data.startswith(prefix, 12) and data.startswith(middle, step_at + 12) and \
                data.endswith(rest) and data.startswith(head):
            sec, nanosec = _LE_STAMP(data, 4)
            frame_id, action, source, success, message = strings
            return ExecutedFields(sec, nanosec, frame_id, _LE_U64(data, step_at)[0],
                                  _LE_U32(data, step_at + 8)[0], action,
                                  _LE_U64(data, command_at)[0], source, success, message)
    r = _Reader(data, 'ginko_msgs/msg/ExecutedAction')
    sec, nanosec = r.stamp()
    frame_id = r.string()
    step = r.u64()
    step_at = r.pos - 8
    episode = r.u32()
    action = r.string()
    command_id = r.u64()
    command_at = r.pos - 8
    source = r.string()
    success = r.boolean()
    message = r.string()
    if data[1] == 1:
        _remember(_executed_layouts, len(data),
                  (data[:4], data[12:step_at], step_at, data[step_at + 12:command_at],
                   command_at, data[command_at + 8:],
                   (frame_id, action, source, success, message)))
    return ExecutedFields(sec, nanosec, frame_id, step, episode, action, command_id, source,
                          success, message)


def decode_configuration(data: bytes) -> ConfigurationFields:
    """A raw ginko_msgs/msg/Configuration; raises CdrError when it is none."""
    for head, frame, step_at, names_at, names, values_at, unpack, episode_at, rest, known in \
            _configuration_layouts.get(len(data), ()):
        if data.startswith(frame, 12) and data.startswith(names, names_at) and \
                data.endswith(rest) and data.startswith(head):
            sec, nanosec = _LE_STAMP(data, 4)
            frame_id, sensor_names = known
            return ConfigurationFields(sec, nanosec, frame_id, _LE_U64(data, step_at)[0],
                                       sensor_names, unpack(data, values_at),
                                       _LE_U32(data, episode_at)[0])
    r = _Reader(data, 'ginko_msgs/msg/Configuration')
    sec, nanosec = r.stamp()
    frame_id = r.string()
    step = r.u64()
    step_at = r.pos - 8
    names_at = r.pos
    sensor_names = tuple(r.string() for _ in range(r.count(5)))
    n = r.count(8)
    values = r.doubles(n)
    values_at = r.pos - 8 * n
    episode = r.u32()
    episode_at = r.pos - 4
    if data[1] == 1:
        _remember(_configuration_layouts, len(data),
                  (data[:4], data[12:step_at], step_at, names_at, data[names_at:values_at],
                   values_at, struct.Struct(f'<{n}d').unpack_from, episode_at,
                   data[episode_at + 4:], (frame_id, sensor_names)))
    return ConfigurationFields(sec, nanosec, frame_id, step, sensor_names, values, episode)


def decode_string(data: bytes) -> StringFields:
    """A raw std_msgs/msg/String; raises CdrError when it is none."""
    return StringFields(_Reader(data, 'std_msgs/msg/String').string())


def decode_learner_status(data: bytes) -> LearnerStatusFields:
    """The counters of a raw ginko_msgs/msg/LearnerStatus; raises CdrError when it is none."""
    r = _Reader(data, 'ginko_msgs/msg/LearnerStatus')
    r.stamp()
    r.string()  # frame_id
    counters = (r.u64(), r.u64(), r.u32(), r.u64(), r.u64(), r.u32(), r.u64())
    if r.pos == r.size:  # recorded before the refusal counters were added
        return LearnerStatusFields(*counters)
    return LearnerStatusFields(*counters, r.u64(), r.u64(), r.u64())


# -- layouts of many messages at once -------------------------------------------------------------
#
# For decoding a bag's messages as numpy columns: messages of one length that share the bytes
# of a layout's ``invariant`` spans with the message it was read from decode the same but for
# their numbers, which lie at the layout's offsets.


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


_LAYOUT_ERRORS = (struct.error, UnicodeDecodeError, IndexError, ValueError)


@dataclass(frozen=True)
class ConfigurationLayout:
    """Where a Configuration's numbers lie (byte offsets) and which bytes must be shared."""

    endian: str
    step: int
    names_end: int
    names: tuple[str, ...]
    count: int
    values: int
    episode: int
    size: int
    invariant: tuple[tuple[int, int], ...]


def configuration_layout(data: bytes) -> ConfigurationLayout:
    """The layout of one raw ginko_msgs/msg/Configuration; CdrError when it has none."""
    try:
        e = _endian(data)
        u32 = _UNPACK[e]['I']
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
    except CdrError:
        raise
    except _LAYOUT_ERRORS as err:
        raise CdrError(f'not a ginko_msgs/msg/Configuration: {err}') from err
    if size > len(data):
        raise CdrError('message ends before its episode')
    invariant = ((0, 4), (12, step), (names_start, values), (size, len(data)))
    return ConfigurationLayout(e, step, names_end, tuple(names), n_values, values, episode,
                               len(data), invariant)


@dataclass(frozen=True)
class ExecutedLayout:
    """Where an ExecutedAction's numbers and action letters lie, and which bytes are shared."""

    endian: str
    step: int
    """Offset of the step (uint64); the episode (uint32) follows at ``step + 8``."""
    action: tuple[int, int]
    success: int
    invariant: tuple[tuple[int, int], ...]


def executed_layout(data: bytes) -> ExecutedLayout:
    """The layout of one raw ginko_msgs/msg/ExecutedAction; CdrError when it has none."""
    try:
        e = _endian(data)
        u32 = _UNPACK[e]['I']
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
    except CdrError:
        raise
    except _LAYOUT_ERRORS as err:
        raise CdrError(f'not a ginko_msgs/msg/ExecutedAction: {err}') from err
    # Shared by every message of this layout: all but stamp, step, episode, the action's
    # letters, command_id and success.
    invariant = ((0, 4), (12, step), (action_field, action_start), (action_end - 1, command),
                 (source_field, success), (success + 1, len(data)))
    return ExecutedLayout(e, step, (action_start, action_end - 1), success, invariant)
