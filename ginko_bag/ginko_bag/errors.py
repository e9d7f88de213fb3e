"""Errors of ginko_bag: one line each, saying what was wrong with which path and what to do.

The CLI prints ``str(err)`` and exits with code 2, so messages never span lines or carry a
traceback's worth of detail.
"""
from __future__ import annotations


class BagError(Exception):
    """A bag that cannot be read, written or repaired as asked.

    Attributes:
        kind: A stable machine-readable reason: ``missing``, ``empty``, ``not_mcap``,
            ``truncated``, ``corrupt``, ``metadata``, ``exists``, ``topic``, ``closed``, ``io``,
            ``invalid`` or ``schema``.
        lost: Messages the failure cost (a chunk that could not be written), else 0.
    """

    def __init__(self, message: str, *, kind: str = 'corrupt', lost: int = 0) -> None:
        super().__init__(' '.join(str(message).split()))
        self.kind = kind
        self.lost = lost


class SchemaError(BagError):
    """A message type whose definition or type hash cannot be found in the ament prefixes."""

    def __init__(self, message: str) -> None:
        super().__init__(message, kind='schema')


class RecorderConfigError(BagError, ValueError):
    """A parameter of the recorder outside its documented values."""

    def __init__(self, message: str) -> None:
        super().__init__(message, kind='invalid')


class CorruptChunkError(BagError):
    """A chunk whose records do not match its stored CRC (a flipped bit on disk or in transit).

    Attributes:
        path: The file holding it.
        offset: The chunk's byte offset in the file.
    """

    def __init__(self, path: object, offset: int, stored: int, computed: int) -> None:
        super().__init__(
            f'{path}: the chunk at byte {offset} fails its CRC check (stored {stored:#010x}, '
            f'computed {computed:#010x}): the bag is corrupt; read the other chunks with '
            '--salvage', kind='corrupt')
        self.path = path
        self.offset = offset
