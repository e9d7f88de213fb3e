"""An append-only journal of experiences: the learner's memory survives SIGKILL.

Each line is one JSON object; floats are written with ``repr`` so reading them back is exact.
A process killed mid-write leaves at most one partial last line, which ``read`` ignores and
``ExperienceJournal`` cuts off before appending. Data only: nothing in the file is executed.

Besides experiences the journal holds the learner's relearn requests (lines with a ``relearn``
key), in stream order, so a restored memory is the one that was lost.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Iterator, Union

from ginko_learner.errors import ModelFileError
from ginko_learner.experience import Experience


def _encode(exp: Experience) -> str:
    return json.dumps({'episode': exp.episode, 'step': exp.step, 'action': exp.action,
                       'before': list(exp.before), 'after': list(exp.after)},
                      separators=(',', ':'), allow_nan=False) + '\n'


def _decode(line: str, where: str) -> Experience:
    try:
        d = json.loads(line)
        exp = Experience(int(d['episode']), int(d['step']), str(d['action']),
                         tuple(float(v) for v in d['before']),
                         tuple(float(v) for v in d['after']))
    except (ValueError, KeyError, TypeError, OverflowError, RecursionError) as err:
        raise ModelFileError(f'{where}: not a journal line ({err})') from err
    if len(exp.before) != len(exp.after) or not all(
            math.isfinite(v) for v in exp.before + exp.after):
        raise ModelFileError(f'{where}: configurations must be finite and of equal length')
    return exp


Entry = Union[Experience, dict]
"""A journal entry: an experience, or a relearn request {'relearn': {...}}."""


def _decode_event(line: str, where: str) -> dict:
    try:
        d = json.loads(line)
        event = d['relearn']
        if not isinstance(event, dict) or not all(
                isinstance(k, str) and isinstance(v, str) for k, v in event.items()):
            raise ValueError('relearn must map strategy names to strings')
    except (ValueError, KeyError, TypeError, RecursionError) as err:
        raise ModelFileError(f'{where}: not a journal line ({err})') from err
    return {'relearn': event}


def read_journal(path: Path | str) -> Iterator[Entry]:
    """Every complete entry of a journal, in order; a partial last line is skipped."""
    path = Path(path)
    if not path.exists():
        return
    with path.open('rb') as f:  # bytes: a line that is not UTF-8 is reported as that line
        for number, raw in enumerate(f, 1):
            if not raw.endswith(b'\n'):
                return  # cut off by a crash mid-write: never acknowledged
            try:
                line = raw.decode('utf-8')
            except UnicodeDecodeError as err:
                raise ModelFileError(f'{path}:{number}: not a journal line ({err})') from err
            if line.startswith('{"relearn"'):
                yield _decode_event(line, f'{path}:{number}')
            elif line.strip():
                yield _decode(line, f'{path}:{number}')


class ExperienceJournal:
    """Appends experiences; ``flush`` makes them survive the process (the acknowledgement)."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._cut_partial_line()
        self._file = self.path.open('a', encoding='utf-8')
        self.pending = 0

    def _cut_partial_line(self) -> None:
        if not self.path.exists():
            return
        with self.path.open('rb+') as f:
            data = f.read()
            end = data.rfind(b'\n') + 1
            if end != len(data):
                f.truncate(end)

    def append(self, exp: Experience) -> None:
        self._file.write(_encode(exp))
        self.pending += 1

    def append_relearn(self, request: dict[str, str]) -> None:
        """Journal a relearn request at its place in the stream."""
        self._file.write(json.dumps({'relearn': request}, separators=(',', ':')) + '\n')
        self.pending += 1

    def flush(self, *, sync: bool = False) -> int:
        """Hand written lines to the OS (enough to survive SIGKILL); fsync when ``sync``."""
        n = self.pending
        self._file.flush()
        if sync:
            os.fsync(self._file.fileno())
        self.pending = 0
        return n

    def close(self) -> None:
        if not self._file.closed:
            self.flush(sync=True)
            self._file.close()
