"""The lock-step messages (ActionCommand in; Configuration, ExecutedAction out) as CDR bytes.

A lock-step step is a command and its two answers, and rclpy converts every Python message to
its C struct on ``publish(msg)`` and back on taking it: with three readers a publish took ~90 us
against ~50 us for the same message as bytes (``publish(bytes)``), and the conversions were
most of the explorer's, simulator's and learner's own time per step (``bench/graph_rate.py``).
So the simulator and the explorer take these topics raw and write them as bytes made here:
plain CDR with its 4-byte encapsulation header, what rclpy's ``serialize_message`` gives (the
tests read every field back with rclpy), from a template per layout (frame, sensor names;
strings) with the numbers packed in at fixed offsets. Decoding checks every length, so bytes
that are no such message raise ``CdrError`` instead of giving garbage. No rclpy import.
"""
from __future__ import annotations

import struct
from typing import NamedTuple, Sequence

_HEADER = b'\x00\x01\x00\x00'  # CDR, little endian
_NS_PER_S = 1_000_000_000
_MOST_TEMPLATES = 256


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


class CdrError(ValueError):
    """Bytes that are not a CDR message of the expected type."""


_UNPACK = {e: {fmt: struct.Struct(e + fmt).unpack_from for fmt in ('I', 'Q', 'iI')}
           for e in '<>'}


class _Reader:
    """Reads CDR fields in order, checking every length against the data.

    The full decoder, on precompiled structs; on the lock-step path (a step is ~0.5 ms in all)
    a message of a layout seen before skips it (``decode_command``, ``decode_executed``).
    """

    __slots__ = ('data', 'pos', 'what', 'size', '_u32', '_u64', '_stamp')

    def __init__(self, data: bytes, what: str) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError(f'not a {what}: no plain CDR encapsulation header')
        self.data = data
        self.pos = 4
        self.what = what
        self.size = len(data)
        unpack = _UNPACK['<' if data[1] == 1 else '>']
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
        return self._stamp(self.data, self._at(4, 8))  # type: ignore[return-value]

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


# Layouts seen before, per message length: the bytes between and after the numbers (strings,
# their lengths, padding, and the trailing alignment a received payload may carry, which its
# encapsulation header counts) and where the numbers are. A message whose bytes between its numbers equal
# a known layout's decodes as the full reader would (what it reads depends on nothing else),
# so the lock-step path only unpacks numbers. Bounded: free text (rejection messages) clears it.
_MOST_LAYOUTS = 64
_command_layouts: dict[int, list[tuple[bytes, bytes, int, bytes, tuple[str, str, str]]]] = {}
_executed_layouts: dict[int, list[tuple[bytes, bytes, int, bytes, int, bytes, tuple]]] = {}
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
