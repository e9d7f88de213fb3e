"""Hostile bags: extreme values, duplicates, gaps and flipped bits (issue 17 items 1, 3, 4).

`scripts/ginko relearn` of any bag either learns it (saying what it refused and where the gaps
are) or exits 2 with one line; never a traceback, never an inf or NaN in what it writes.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from ginko_bag.errors import CorruptChunkError
from ginko_bag.reader import BagReader
from helpers import cli, streams


def _write(kit, tmp_path: Path, events, name: str = 'bag', chunk_size: int = 8 * 1024) -> Path:
    recording = streams.record(events)
    return streams.write_bag(tmp_path / name, kit.store, recording.stream,
                                 chunk_size=chunk_size)


def _relearn(kit, bag: Path, tmp_path: Path, *extra: str):
    return cli.ginko('relearn', str(bag), '--out', str(tmp_path / 'out'),
                             '--no-pictures', *extra)


def _finite_json(path: Path) -> dict:
    def refuse(constant: str) -> float:
        raise AssertionError(f'{path} holds {constant}')
    return json.loads(path.read_text(), parse_constant=refuse)


def _with_values(events, changes: dict[int, float]):
    """The events with configuration ``step``'s x replaced."""
    out = []
    for kind, payload in events:
        if kind == 'config' and payload.step in changes and payload.episode == 0:
            payload = type(payload)(payload.step, payload.names,
                                    (changes[payload.step], *payload.values[1:]),
                                    payload.episode)
        out.append((kind, payload))
    return out


def test_relearn_of_a_bag_with_extreme_values_refuses_them_and_writes_no_inf(bag_kit,
                                                                           tmp_path):
    events = _with_values(streams.wander_events(300, 3),
                          {50: 1e308, 51: -1e308, 120: math.inf})
    bag = _write(bag_kit, tmp_path, events)
    done = _relearn(bag_kit, bag, tmp_path)
    assert done.returncode == 0, done.stderr
    assert 'Traceback' not in done.stdout + done.stderr
    summary = _finite_json(tmp_path / 'out' / 'summary.json')
    _finite_json(tmp_path / 'out' / 'memory.json')
    _finite_json(tmp_path / 'out' / 'model.json')
    # steps 50, 51 and 52 touch +-1e308; 120 and 121 touch inf
    assert summary['refusals'] == {'value out of bounds': 3, 'not finite': 2}
    assert summary['experiences'] == 300 - 5
    assert 'value out of bounds 3' in done.stdout


def test_relearn_counts_duplicates_and_names_the_gaps(bag_kit, tmp_path):
    events = streams.wander_events(300, 4)
    steps = [(k, p) for k, p in events]
    # steps 100..104 never recorded (both topics), and steps 200-201 recorded twice
    missing = [(k, p) for k, p in steps if not 100 <= p.step <= 104]
    twice = [(k, p) for k, p in missing if 200 <= p.step <= 201]
    at = next(i for i, (k, p) in enumerate(missing) if p.step == 202)
    events = missing[:at] + twice + missing[at:]
    bag = _write(bag_kit, tmp_path, events)
    done = _relearn(bag_kit, bag, tmp_path)
    assert done.returncode == 0, done.stderr
    summary = _finite_json(tmp_path / 'out' / 'summary.json')
    # step 105 has no 'before' (104 is missing): steps 100-105 never form an experience
    assert (summary['steps_unseen'], summary['gaps']) == (6, 1)
    assert summary['refusals'] == {'duplicate': 1}
    assert 'the bag has gaps: 6 steps never recorded, in 1 gaps' in done.stdout


def _flip_bit_in_chunk(bag: Path, chunk: int) -> int:
    """Flip one bit in the middle of a chunk's records; the chunk's offset."""
    from mcap.reader import make_reader

    file = next(bag.glob('*.mcap'))
    with open(file, 'rb') as stream:
        indexes = sorted(make_reader(stream).get_summary().chunk_indexes,
                         key=lambda c: c.chunk_start_offset)
    index = indexes[chunk]
    data = bytearray(file.read_bytes())
    data[index.chunk_start_offset + index.chunk_length // 2] ^= 0x10
    file.write_bytes(bytes(data))
    return index.chunk_start_offset


def test_a_flipped_bit_is_one_error_line_naming_the_chunk_or_skipped_under_salvage(
        bag_kit, tmp_path):
    bag = _write(bag_kit, tmp_path, streams.wander_events(600, 5), chunk_size=4096)
    offset = _flip_bit_in_chunk(bag, 2)
    done = _relearn(bag_kit, bag, tmp_path)
    assert done.returncode == 2, done.stdout + done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f'chunk at byte {offset} fails its CRC check' in lines[0], lines
    salvaged = _relearn(bag_kit, bag, tmp_path, '--salvage')
    assert salvaged.returncode == 0, salvaged.stderr
    assert '1 corrupt chunks skipped' in salvaged.stdout
    summary = _finite_json(tmp_path / 'out' / 'summary.json')
    assert summary['corrupt_chunks'] == 1 and summary['steps_unseen'] > 0


def test_the_reader_detects_every_flipped_chunk(bag_kit, tmp_path):
    bag = _write(bag_kit, tmp_path, streams.wander_events(600, 6), chunk_size=4096)
    total = sum(1 for _ in BagReader(bag).messages())
    offsets = {_flip_bit_in_chunk(bag, chunk) for chunk in (1, 3, 5)}
    with pytest.raises(CorruptChunkError) as err:
        list(BagReader(bag).messages())
    assert err.value.offset == min(offsets) and '\n' not in str(err.value)
    reader = BagReader(bag, salvage=True)
    kept = sum(1 for _ in reader.messages())
    assert reader.corrupt_chunks == 3
    assert {o for _, o in reader.corrupt_chunk_offsets} == offsets
    assert 0 < kept < total


def test_bag_check_names_the_chunk_and_salvage_counts_it(bag_kit, tmp_path):
    bag = _write(bag_kit, tmp_path, streams.wander_events(300, 8), chunk_size=4096)
    good = cli.ginko('bag', 'check', str(bag))
    assert good.returncode == 0 and '0 corrupt chunks' in good.stdout, good.stderr
    offset = _flip_bit_in_chunk(bag, 1)
    bad = cli.ginko('bag', 'check', str(bag))
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and f'byte {offset}' in bad.stderr
    salvaged = cli.ginko('bag', 'check', str(bag), '--salvage')
    assert salvaged.returncode == 0 and '1 corrupt chunks skipped' in salvaged.stdout


def test_report_says_a_bag_has_gaps_and_corrupt_chunks(bag_kit, tmp_path):
    events = [(k, p) for k, p in streams.wander_events(400, 9)
              if not 200 <= p.step <= 202]
    bag = _write(bag_kit, tmp_path, events, name='run/bag', chunk_size=4096)
    _flip_bit_in_chunk(bag, 1)
    done = cli.ginko('report', str(tmp_path / 'run'), '--out',
                                 str(tmp_path / 'report'), '--no-plans')
    text = done.stdout + done.stderr
    assert done.returncode == 0, text
    assert 'corrupt chunks skipped' in text
    assert 'the bag has gaps:' in text
