"""`scripts/ginko relearn BAG`: learn a recorded run again offline, with its or another strategy.

Reads the bag with ginko_bag (no ROS process, no rclpy: a laptop with only Python will do),
rebuilds the experiences exactly as the live learner did and learns them with the learner
parameters the run recorded (`/ginko/learner/parameters`), or those of `--params`, or of the run
folder's session, with any strategy given on the command line instead. With the run's own
parameters the model is the one the learner had. Writes into `--out` only:

- `memory.json`: the whole memory (RegionMemory.save's JSON; RegionMemory.load reads it);
- `model.json`: each action's regions (box, behaviour, data count, support, purity...);
- `summary.json`: counts, parameters, timing;
- `regions-<action>.png`: each action's regions over the sensor extremes (first two sensors),
  coloured by behaviour, with the world's obstacles when the bag records them.
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import json
import math
import os
import re
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

from ginko_cli import CommandError
from ginko_cli.bag_cmd import resolve_bag

WORLD_MARKERS_TOPIC = '/ginko/world_markers'
_MAX_PARAMS_BYTES = 1 << 20
_SAFE_NAME = re.compile(r'^[A-Za-z0-9_][A-Za-z0-9_.-]*$')
_CHUNK_FIXED = struct.Struct('<QQQI')
_MESSAGE_INDEX = struct.Struct('<BQHI')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bag', type=Path, metavar='BAG',
                        help='a bag folder, an .mcap file, or a run folder holding bag/')
    parser.add_argument('--out', type=Path, default=None, metavar='DIR',
                        help='output folder (default: <bag parent>/relearn-<strategy>)')
    parser.add_argument('--repartitioning', choices=('complete', 'incremental'), default=None,
                        help='instead of the recorded one')
    parser.add_argument('--consistency', choices=('active', 'passive'), default=None,
                        help='instead of the recorded one')
    parser.add_argument('--boundary', choices=('conservative', 'liberal'), default=None,
                        help='instead of the recorded one')
    parser.add_argument('--passive-interval', type=int, default=None, metavar='N',
                        help='experiences between repartitions in passive mode')
    parser.add_argument('--salvage', action='store_true',
                        help='relearn the readable part of a truncated bag (its complete '
                        'chunks) instead of refusing it')
    parser.add_argument('--params', type=Path, default=None, metavar='FILE',
                        help='learner parameters for a bag that records none: JSON as '
                        '/ginko/learner/parameters carries them, or a ROS params YAML')
    parser.add_argument('--no-pictures', action='store_true', help='skip the PNG pictures')


def run(args: argparse.Namespace) -> int:
    from ginko_bag.errors import BagError
    from ginko_learner.errors import GinkoError

    wall = time.perf_counter()
    bag, run_folder = resolve_bag(args.bag)
    overrides = {'repartitioning': args.repartitioning, 'consistency': args.consistency,
                 'boundary': args.boundary, 'passive_interval': args.passive_interval}
    if args.passive_interval is not None and args.passive_interval < 1:
        raise CommandError(f'--passive-interval must be >= 1, got {args.passive_interval}')
    given = load_parameters(args.params) if args.params is not None else None
    if given is None and run_folder is not None:
        given = session_parameters(run_folder)
    try:
        result, opened, fast = relearn_bag(bag, salvage=args.salvage, overrides=overrides,
                                           params=given)
        obstacles = world_obstacles(opened, result.memory.sensor_names)
    except BagError as err:
        raise CommandError(str(err)) from err
    except GinkoError as err:
        raise CommandError(f'{bag}: {err}') from err
    if result.experiences == 0:
        raise CommandError(
            f'{bag}: no experiences to relearn ({result.messages} messages of the learner\'s '
            f'topics; {result.ignored_configurations} configurations with other sensors, '
            f'{result.failed_actions} failed actions)')
    if args.params is not None and result.parameters_source == 'bag':
        print('note: --params ignored: the bag records the learner\'s own parameters')
    out = args.out if args.out is not None else default_out(bag, result)
    pictures = [] if args.no_pictures else [
        (f'regions-{action}.png', action) for action in result.memory.actions]
    summary = summary_dict(bag, result, opened, fast, obstacles, [p for p, _ in pictures])
    writer = OutputFolder(out)
    writer.write_text('memory.json', json.dumps(result.memory.to_dict(), allow_nan=False))
    writer.write_text('model.json', json.dumps(model_dict(result.memory), indent=1,
                                               allow_nan=False))
    for name, action in pictures:
        writer.write_bytes(name, draw_regions(result.memory, action, obstacles))
    summary['total_seconds'] = round(time.perf_counter() - wall, 3)
    writer.write_text('summary.json', json.dumps(summary, indent=2, allow_nan=False) + '\n')
    _report(bag, out, result, summary, len(pictures))
    return 0


# -- reading and relearning ----------------------------------------------------------------------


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
    _reader: Any = None

    @property
    def complete(self) -> bool:
        return all(f.complete for f in self.files)

    @property
    def truncated(self) -> bool:
        return not self.complete

    @property
    def reader(self) -> Any:
        """ginko_bag's BagReader of the bag (opened on first use)."""
        if self._reader is None:
            from ginko_bag.reader import BagReader
            self._reader = BagReader(self.path, salvage=self.salvage)
        return self._reader


def open_bag(path: Path, *, salvage: bool = False) -> OpenBag:
    """Check every file of a bag; BagError (one line) for a missing, empty, non-MCAP or truncated
    (unless ``salvage``) bag."""
    from mcap.reader import make_reader

    from ginko_bag.reader import bag_files, check_file

    files = tuple(check_file(f) for f in bag_files(path))
    bag = OpenBag(path, salvage, files, {}, {})
    if not bag.complete:
        reader = bag.reader  # refuses a truncated bag unless salvage
        bag.topics = {t.name: t.type for t in reader.topics}
        bag.schemas = reader.schemas
        return bag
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
        raise CommandError(f'{path}: unreadable MCAP summary ({err})') from err
    return bag


def relearn_bag(bag: Path, *, salvage: bool = False, overrides: Mapping[str, Any] | None = None,
                params: Mapping[str, Any] | None = None) -> tuple[Any, OpenBag, bool]:
    """Relearn a bag; the result, the open bag and whether the bulk column read was used."""
    from tqdm import tqdm

    from ginko_learner.relearn import (TOPICS, TYPES, columns_from_messages,
                                       raw_layout_matches, relearn_from_columns)

    start, cpu = time.perf_counter(), time.process_time()
    opened = open_bag(bag, salvage=salvage)
    types = opened.topics
    for topic in TOPICS:
        if topic in types and types[topic] != TYPES[topic]:
            raise CommandError(f'{bag}: {topic} holds {types[topic]} messages, expected '
                               f'{TYPES[topic]}')
    decode = None
    if not all(raw_layout_matches(TYPES[t], opened.schemas[types[t]][1])
               for t in TOPICS if t in types and types[t] in opened.schemas):
        decode = _typestore_decoder(opened.reader)  # other definitions: rosbags decodes them
    columns = read_columns(opened, TOPICS)
    fast = columns is not None
    if columns is None:
        columns = columns_from_messages(opened.reader.messages(topics=TOPICS))
    bar = tqdm(total=None, unit=' exp', desc='relearn', disable=None, leave=False)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        result = relearn_from_columns(columns, overrides=overrides, params=params,
                                      progress=progress, decode=decode)
    finally:
        bar.close()
    # Timed from opening the bag (reading included), not from the first column.
    opened.cpu_seconds = time.process_time() - cpu
    return dataclasses.replace(result, seconds=time.perf_counter() - start), opened, fast


def _typestore_decoder(reader: Any) -> Any:
    from ginko_bag.reader import BagMessage
    from ginko_learner.relearn import TYPES

    def decode(topic: str, data: bytes) -> Any:
        return reader.deserialize(BagMessage(topic, TYPES[topic], data, 0, 0, 0))

    return decode


def read_columns(bag: OpenBag, topics: Sequence[str]) -> dict[str, Any] | None:
    """The topics' messages as columns, read through the MCAP message indexes in bulk.

    The same messages, bytes, log times and file order as ``BagReader.messages`` but without a
    Python object per message: offsets and lengths come out of the chunks' message indexes with
    numpy, so reading costs about a fifth. None when a file is not a complete, uncompressed,
    indexed MCAP file whose index counts match its statistics; then read message by message.
    """
    import numpy as np

    from ginko_learner.relearn import TopicColumn

    if not bag.complete or len(bag.summaries) != len(bag.files):
        return None
    found: dict[str, tuple[list, list, list]] = {t: ([], [], []) for t in topics}
    base = 0
    heads = np.arange(1, 31)
    try:
        for state, summary in zip(bag.files, bag.summaries):
            if not summary.chunk_indexes or summary.statistics is None:
                return None
            channels = {cid: c.topic for cid, c in summary.channels.items() if c.topic in found}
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
                    pos = 9 + _CHUNK_FIXED.size
                    (name_length,) = struct.unpack_from('<I', data, pos)
                    pos += 4 + name_length
                    (records_length,) = struct.unpack_from('<Q', data, pos)
                    records = data[pos + 8:pos + 8 + records_length]
                    if len(records) != records_length:
                        return None
                    raw = np.frombuffer(records, dtype=np.uint8)
                    for cid in wanted:
                        at = index.message_index_offsets[cid] - index.chunk_start_offset
                        opcode, _, channel, size = _MESSAGE_INDEX.unpack_from(data, at)
                        if opcode != 0x07 or channel != cid:
                            return None
                        pairs = np.frombuffer(data, dtype='<u8', count=size // 8,
                                              offset=at + _MESSAGE_INDEX.size).reshape(-1, 2)
                        offsets = pairs[:, 1].astype(np.int64)
                        if offsets.size and offsets.max() + 31 > records_length:
                            return None
                        head = raw[offsets[:, None] + heads]
                        if np.any(raw[offsets] != 0x05) or np.any(
                                np.ascontiguousarray(head[:, 8:10]).view('<u2').ravel() != cid):
                            return None
                        lengths = np.ascontiguousarray(head[:, 0:8]).view('<u8').ravel()
                        ends = offsets + 9 + lengths.astype(np.int64)
                        if ends.size and ends.max() > records_length:
                            return None
                        log_times = np.ascontiguousarray(head[:, 14:22]).view('<u8').ravel()
                        column = found[channels[cid]]
                        column[0].extend([records[a:b] for a, b in
                                          zip((offsets + 31).tolist(), ends.tolist())])
                        column[1].append(log_times.astype(np.int64))
                        column[2].append(offsets + base)
                        counted[cid] += offsets.size
                    base += 1 << 40
            if counted != expected:
                return None
    except (OSError, ValueError, struct.error, IndexError, KeyError):
        return None
    return {topic: TopicColumn(m, np.concatenate(t), np.concatenate(p))
            for topic, (m, t, p) in found.items() if m}


# -- parameters -----------------------------------------------------------------------------------


def default_initial_model() -> Path:
    """ginko_learner's shipped initial model (what the learner uses without a parameter)."""
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'share' / 'ginko_learner' / 'config' / 'initial_model.yaml'
        if prefix and candidate.is_file():
            return candidate
    import ginko_learner
    return Path(ginko_learner.__file__).resolve().parents[1] / 'config' / 'initial_model.yaml'


def _learner_section(data: Any, source: str) -> dict[str, Any]:
    """The learner's parameters of a params document (ROS params-file form or flat)."""
    if not isinstance(data, dict):
        raise CommandError(f'{source}: expected a mapping of learner parameters')
    if 'ginko_learner' in data:
        data = data['ginko_learner']
        if not isinstance(data, dict):
            raise CommandError(f'{source}: ginko_learner must be a mapping')
    if 'ros__parameters' in data:
        data = data['ros__parameters']
        if not isinstance(data, dict):
            raise CommandError(f'{source}: ros__parameters must be a mapping')
    return dict(data)


def _with_initial_model(params: dict[str, Any], folder: Path) -> dict[str, Any]:
    model = params.get('initial_model')
    if not model:
        params['initial_model'] = str(default_initial_model())
    elif isinstance(model, str) and not Path(model).is_absolute() and (folder / model).is_file():
        params['initial_model'] = str(folder / model)
    return params


def load_parameters(path: Path) -> dict[str, Any]:
    """Learner parameters from a JSON or YAML file (data only: ``yaml.safe_load``)."""
    import yaml

    try:
        if path.stat().st_size > _MAX_PARAMS_BYTES:
            raise CommandError(f'--params {path}: larger than {_MAX_PARAMS_BYTES} bytes')
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise CommandError(f'--params {path}: no such file') from None
    except (OSError, UnicodeDecodeError) as err:
        raise CommandError(f'--params {path}: cannot read: {err}') from err
    try:
        data = yaml.safe_load(text)  # JSON is YAML too
    except yaml.YAMLError as err:
        raise CommandError(f'--params {path}: neither JSON nor YAML: '
                           f'{" ".join(str(err).split())}') from err
    return _with_initial_model(_learner_section(data, f'--params {path}'), path.parent)


def session_parameters(run_folder: Path) -> dict[str, Any] | None:
    """The learner's parameters of a run (session.json: its params file and overrides)."""
    import yaml

    try:
        session = json.loads((run_folder / 'session.json').read_text(encoding='utf-8'))
        params_file = Path(session['params'])
        section = _learner_section(yaml.safe_load(params_file.read_text(encoding='utf-8')),
                                   str(params_file))
        section.update(session['nodes']['ginko_learner']['parameters'])
    except (OSError, ValueError, KeyError, TypeError, yaml.YAMLError, CommandError):
        return None
    return _with_initial_model(section, params_file.parent)


# -- outputs --------------------------------------------------------------------------------------


def strategy_name(params: Mapping[str, Any]) -> str:
    """``<repartitioning>-<consistency>-<boundary>`` (and the interval when passive)."""
    name = '-'.join(str(params.get(k, d)) for k, d in (
        ('repartitioning', 'incremental'), ('consistency', 'active'),
        ('boundary', 'conservative')))
    if params.get('consistency') == 'passive':
        name += f'-every{params.get("passive_interval", 100)}'
    return re.sub(r'[^A-Za-z0-9_.-]', '_', name)  # a folder name, whatever a bag says


def default_out(bag: Path, result: Any) -> Path:
    """``<bag parent>/relearn-<strategy>``: beside the bag folder (in the run folder)."""
    folder = bag if bag.is_dir() else bag.parent
    if bag.is_file() and not (folder / 'metadata.yaml').is_file():
        parent = folder  # a lone .mcap file: beside it
    else:
        parent = folder.parent
    return parent / f'relearn-{strategy_name(result.parameters)}'


class OutputFolder:
    """Writes named files into one folder and nowhere else.

    Names are plain file names (no separators, no '..'); a file is written to a temporary name
    opened with O_NOFOLLOW and moved into place, so a symlink planted in the folder never
    redirects a write outside it.
    """

    def __init__(self, folder: Path) -> None:
        if folder.exists() and not folder.is_dir():
            raise CommandError(f'--out {folder} exists and is not a folder')
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise CommandError(f'--out {folder}: cannot create: {err.strerror or err}') from err
        self.folder = folder
        self._real = folder.resolve()

    def path(self, name: str) -> Path:
        if not _SAFE_NAME.match(name) or name in ('.', '..'):
            raise CommandError(f'refusing to write {name!r}: not a plain file name')
        target = self.folder / name
        if target.is_symlink() or target.resolve().parent != self._real:
            raise CommandError(f'refusing to write {target}: it leads outside --out '
                               f'{self.folder}')
        return target

    def write_bytes(self, name: str, data: bytes) -> Path:
        target = self.path(name)
        tmp = self.folder / f'.{name}.tmp'
        try:
            if tmp.is_symlink():
                tmp.unlink()
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(
                os, 'O_NOFOLLOW', 0), 0o644)
            with os.fdopen(fd, 'wb') as f:
                f.write(data)
            os.replace(tmp, target)
        except OSError as err:
            raise CommandError(f'cannot write {target}: {err.strerror or err}') from err
        return target

    def write_text(self, name: str, text: str) -> Path:
        return self.write_bytes(name, text.encode('utf-8'))


def _bound(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _box(box: Any) -> dict[str, list] | None:
    if box is None:
        return None
    return {'lower': [_bound(v) for v in box.lower], 'upper': [_bound(v) for v in box.upper]}


def model_dict(memory: Any) -> dict[str, Any]:
    """Each action's regions as plain JSON (``null`` bounds are unbounded)."""
    known = memory.known_box()
    regions: dict[str, list] = {}
    for action in memory.actions:
        regions[action] = [{
            'id': r.id,
            'box': _box(r.box),
            'behaviour': list(r.behaviour), 'data_count': r.data_count, 'support': r.support,
            'purity': r.purity, 'marked_incorrect': r.marked_incorrect,
            'change_mean': list(r.change_mean), 'change_std': list(r.change_std),
            'data_box': _box(getattr(r, 'data_box', None)),
        } for r in memory.regions(action)]
    return {'sensor_names': list(memory.sensor_names), 'actions': list(memory.actions),
            'known_lower': list(known.lower) if known else None,
            'known_upper': list(known.upper) if known else None,
            'strategy': {'repartitioning': memory.repartitioning,
                         'consistency': memory.consistency, 'boundary': memory.boundary,
                         'passive_interval': memory.passive_interval},
            'counters': {'experiences': memory.experiences,
                         'misclassifications': memory.misclassifications,
                         'repartitions': memory.repartitions, 'version': memory.version},
            'unbounded': 'a null bound is infinite', 'regions': regions}


def summary_dict(bag: Path, result: Any, opened: OpenBag, fast: bool, obstacles: Any,
                 pictures: list[str]) -> dict[str, Any]:
    memory = result.memory
    online = result.online
    parameters = dict(result.parameters)
    return {
        'bag': str(bag), 'truncated': opened.truncated, 'messages': result.messages,
        'experiences': result.experiences,
        'regions': {a: memory.n_regions(a) for a in memory.actions},
        'regions_total': memory.n_regions(), 'misclassifications': memory.misclassifications,
        'repartitions': memory.repartitions, 'relearns_applied': result.relearns_applied,
        'relearns_skipped': result.relearns_skipped, 'dropped': result.dropped,
        'rejected': result.rejected, 'ignored_configurations': result.ignored_configurations,
        'failed_actions': result.failed_actions,
        'parameters': parameters, 'parameters_source': result.parameters_source,
        'overrides': dict(result.overrides), 'strategy_at_end': result.strategy,
        'online_status': None if online is None else {
            'experiences': online.experiences, 'misclassifications': online.misclassifications,
            'repartitions': online.repartitions, 'regions': online.regions},
        'seconds': round(result.seconds, 4), 'cpu_seconds': round(opened.cpu_seconds, 4),
        'experiences_per_s': round(result.experiences / result.seconds, 1)
        if result.seconds > 0 else None,
        'bulk_read': fast, 'vectorised': result.vectorised,
        'obstacles': None if obstacles is None else len(obstacles), 'pictures': pictures,
    }


def _report(bag: Path, out: Path, result: Any, summary: Mapping[str, Any], pictures: int) -> None:
    memory = result.memory
    per_action = ', '.join(f'{a} {n}' for a, n in summary['regions'].items())
    print(f'relearned {result.experiences} experiences of {bag} in {result.seconds:.2f} s '
          f'({result.experiences_per_s:,.0f} experiences/s) with '
          f'{strategy_name(result.parameters)} ({result.parameters_source} parameters)')
    print(f'  {memory.n_regions()} regions ({per_action}); {memory.misclassifications} '
          f'misclassifications, {memory.repartitions} repartitions, '
          f'{result.relearns_applied} recorded relearn requests applied')
    notes = [f'{n} {what}' for n, what in (
        (result.relearns_skipped, 'relearn requests past the readable stream skipped'),
        (result.dropped, 'unpaired messages dropped'),
        (result.rejected, 'experiences refused (bad values or unknown action)'),
        (result.ignored_configurations, 'configurations with other sensors ignored'),
        (result.failed_actions, 'failed actions skipped')) if n]
    if summary['truncated']:
        notes.append('bag truncated: relearned its complete chunks only (--salvage)')
    online = result.online
    if online is not None and online.experiences != result.experiences and \
            not result.overrides:
        notes.append(f'the live learner last reported {online.experiences} experiences '
                     '(its status lags, or it and the recorder did not see the same stream)')
    if notes:
        print('  note: ' + '; '.join(notes))
    print(f'  wrote {out}: memory.json, model.json, summary.json'
          + (f' and {pictures} pictures' if pictures else ''))


# -- pictures -------------------------------------------------------------------------------------


Obstacle = tuple[str, float, float, float, float]


def world_obstacles(bag: OpenBag, sensors: Sequence[str]) -> list[Obstacle] | None:
    """Obstacles (name, x0, y0, x1, y1) of the recorded world, when its x, y are the sensors.

    The simulator latches its world on /ginko/world_markers (a MarkerArray of CUBE markers in
    namespace ``obstacles``); they are drawn only over position sensors named x and y. The last
    recorded one is decoded with a typestore of its own schema only.
    """
    msgtype = bag.topics.get(WORLD_MARKERS_TOPIC)
    if tuple(sensors[:2]) != ('x', 'y') or msgtype is None or msgtype not in bag.schemas:
        return None
    columns = read_columns(bag, [WORLD_MARKERS_TOPIC])
    if columns is not None:
        column = columns.get(WORLD_MARKERS_TOPIC)
        if column is None:
            return None
        data = column.messages[int(column.log_times.argmax())]
    else:
        last = None
        for message in bag.reader.messages(topics=[WORLD_MARKERS_TOPIC]):
            last = message
        if last is None:
            return None
        data = last.data
    try:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        store = get_typestore(Stores.EMPTY)
        store.register(get_types_from_msg(bag.schemas[msgtype][1], msgtype))
        markers = store.deserialize_cdr(data, msgtype).markers
    except Exception as err:  # rosbags' own errors too: then pictures without obstacles
        print(f'note: world markers not drawn: {type(err).__name__}: {err}')
        return None
    names = {m.id: m.text for m in markers if m.ns == 'obstacle_names'}
    out = []
    for m in markers:
        if m.ns == 'obstacles' and m.type == 1 and m.action == 0:  # CUBE, ADD
            x, y, w, h = m.pose.position.x, m.pose.position.y, m.scale.x, m.scale.y
            out.append((names.get(m.id, str(m.id)), x - w / 2, y - h / 2, x + w / 2, y + h / 2))
    return out


def behaviour_label(sensors: Sequence[str], behaviour: Sequence[int]) -> str:
    """``x+ y0``: each sensor increasing (+), decreasing (-) or constant (0)."""
    return ' '.join(f'{s}{"+" if b > 0 else "-" if b < 0 else "0"}'
                    for s, b in zip(sensors, behaviour))


def draw_regions(memory: Any, action: str, obstacles: Any) -> bytes:
    """A PNG of one action's regions over the sensor extremes (first two sensors)."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    sensors = memory.sensor_names
    known = memory.known_box()
    lo = list(known.lower) if known else [0.0] * len(sensors)
    hi = list(known.upper) if known else [1.0] * len(sensors)
    two = len(sensors) >= 2
    xlo, xhi = lo[0], hi[0]
    ylo, yhi = (lo[1], hi[1]) if two else (0.0, 1.0)
    regions = memory.regions(action)
    palette = _palette(memory)
    fig = Figure(figsize=(6.4, 5.6), dpi=100)
    ax = fig.subplots()
    seen: dict[tuple, str] = {}
    for r in regions:
        x0, x1 = max(r.box.lower[0], xlo), min(r.box.upper[0], xhi)
        y0, y1 = (max(r.box.lower[1], ylo), min(r.box.upper[1], yhi)) if two else (ylo, yhi)
        colour = palette[r.behaviour]
        ax.add_patch(Rectangle((x0, y0), max(x1 - x0, 0.0), max(y1 - y0, 0.0),
                               facecolor=colour, edgecolor='black', linewidth=0.6,
                               alpha=0.45 if len(sensors) > 2 else 0.8,
                               hatch='//' if r.marked_incorrect else None))
        seen.setdefault(r.behaviour, colour)
    handles = [Patch(facecolor=c, edgecolor='black', label=behaviour_label(sensors, b))
               for b, c in sorted(seen.items())]
    if obstacles:
        for name, x0, y0, x1, y1 in obstacles:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor='none',
                                   edgecolor='black', linewidth=1.6, hatch='xx'))
            ax.text((x0 + x1) / 2, (y0 + y1) / 2, name, ha='center', va='center', fontsize=9,
                    fontweight='bold')
        handles.append(Patch(facecolor='none', edgecolor='black', hatch='xx', label='obstacle'))
    if any(r.marked_incorrect for r in regions):
        handles.append(Patch(facecolor='white', edgecolor='black', hatch='//',
                             label='marked incorrect'))
    pad_x = (xhi - xlo) * 0.02 or 0.5
    pad_y = (yhi - ylo) * 0.02 or 0.5
    ax.set_xlim(xlo - pad_x, xhi + pad_x)
    ax.set_ylim(ylo - pad_y, yhi + pad_y)
    ax.set_xlabel(sensors[0])
    ax.set_ylabel(sensors[1] if two else '')
    if tuple(sensors[:2]) == ('x', 'y'):
        ax.set_aspect('equal')
    extra = f', projected on {sensors[0]}, {sensors[1]}' if len(sensors) > 2 else ''
    ax.set_title(f'{action}: {len(regions)} regions, {memory.experiences} experiences{extra}',
                 fontsize=10)
    ax.legend(handles=handles, loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8,
              title='behaviour', title_fontsize=8)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png')
    return buffer.getvalue()


def _palette(memory: Any) -> dict[tuple, Any]:
    """One colour per behaviour, the same in every action's picture."""
    from matplotlib import colormaps

    behaviours = sorted({r.behaviour for r in memory.regions()})
    cmap = colormaps['tab10' if len(behaviours) <= 10 else 'tab20']
    return {b: cmap(i % cmap.N) for i, b in enumerate(behaviours)}
