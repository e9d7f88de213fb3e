"""What ``scripts/ginko relearn`` writes: the memory, the model as JSON, a summary, pictures.

:func:`relearn_to_folder` relearns a bag (``ginko_lab.relearn``) with its or another strategy and
writes into one folder only (``--out``):

- ``memory.json``: the whole memory (RegionMemory.save's JSON; RegionMemory.load reads it);
- ``model.json``: each action's regions (box, behaviour, data count, support, purity...);
- ``summary.json``: counts, parameters, timing;
- ``regions-<action>.png``: each action's regions over the sensor extremes (first two sensors),
  coloured by behaviour, with the world's obstacles when the bag records them
  (``ginko_lab.region_pictures``).
"""
from __future__ import annotations

import json
import math
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional

from ginko_lab.bag_columns import OpenBag
from ginko_lab.errors import LabError
from ginko_lab.profiles import learning_overrides
from ginko_lab.relearn import RelearnResult, relearn_bag
from ginko_lab.run_parameters import load_parameters, run_folder_parameters
from ginko_lab.runs import resolve_bag
from ginko_learner.errors import GinkoError
from ginko_learner.parameters import DEFAULTS
from ginko_ros.errors import CdrError

__all__ = ['OutputFolder', 'RelearnRun', 'default_out', 'model_dict', 'relearn_to_folder',
           'strategy_name', 'summary_dict']

_SAFE_NAME = re.compile(r'^[A-Za-z0-9_][A-Za-z0-9_.-]*$')


@dataclass
class RelearnRun:
    """A bag relearned into a folder: the result, what was written and what to tell."""

    bag: Path
    out: Path
    result: RelearnResult
    summary: dict[str, Any]
    pictures: list[str]
    notes: list[str] = field(default_factory=list)


def relearn_to_folder(path: Path, *, out: Optional[Path] = None,
                      repartitioning: Optional[str] = None, consistency: Optional[str] = None,
                      boundary: Optional[str] = None, passive_interval: Optional[int] = None,
                      salvage: bool = False, params: Optional[Path] = None,
                      pictures: bool = True, profile: Optional[str] = None,
                      progress: Optional[Callable[[int, int], None]] = None) -> RelearnRun:
    """``scripts/ginko relearn PATH`` from Python, with the command's options as keywords.

    ``profile``: learn as that profile (``ginko_lab.profiles``) would, the strategy options
    still winning over it.

    Raises:
        LabError: what makes the bag, its parameters or the output folder unusable.
        BagError: a bag that cannot be read (one line each).
    """
    from ginko_lab.region_pictures import draw_regions, world_obstacles

    wall = time.perf_counter()
    bag, run_folder = resolve_bag(path)
    if passive_interval is not None and passive_interval < 1:
        raise LabError(f'--passive-interval must be >= 1, got {passive_interval}')
    overrides = {'repartitioning': repartitioning, 'consistency': consistency,
                 'boundary': boundary, 'passive_interval': passive_interval}
    if profile is not None:
        overrides = {**learning_overrides(profile),
                     **{k: v for k, v in overrides.items() if v is not None}}
    given = load_parameters(params) if params is not None else None
    if given is None and run_folder is not None:
        given = run_folder_parameters(run_folder)
    try:
        result, opened, bulk = relearn_bag(bag, salvage=salvage, overrides=overrides,
                                           params=given, progress=progress)
    except (GinkoError, CdrError) as err:
        raise LabError(f'{bag}: {err}') from err
    notes: list[str] = []
    obstacles = world_obstacles(opened, result.memory.sensor_names, notes)
    if result.experiences == 0:
        raise LabError(
            f'{bag}: no experiences to relearn ({result.messages} messages of the learner\'s '
            f'topics; {result.ignored_configurations} configurations with other sensors, '
            f'{result.failed_actions} failed actions)')
    if params is not None and result.parameters_source == 'bag':
        notes.append('--params ignored: the bag records the learner\'s own parameters')
    out = out if out is not None else default_out(bag, result)
    names = [] if not pictures else [f'regions-{action}.png' for action in result.memory.actions]
    summary = summary_dict(bag, result, opened, bulk, obstacles, names)
    writer = OutputFolder(out)
    writer.write_text('memory.json', json.dumps(result.memory.to_dict(), allow_nan=False))
    writer.write_text('model.json', json.dumps(model_dict(result.memory), indent=1,
                                               allow_nan=False))
    for name, action in zip(names, result.memory.actions):
        writer.write_bytes(name, draw_regions(result.memory, action, obstacles))
    summary['total_seconds'] = round(time.perf_counter() - wall, 3)
    writer.write_text('summary.json', json.dumps(summary, indent=2, allow_nan=False) + '\n')
    return RelearnRun(bag, out, result, summary, names, notes)


def strategy_name(params: Mapping[str, Any]) -> str:
    """``<repartitioning>-<consistency>-<boundary>`` (and the interval when passive)."""
    name = '-'.join(str(params.get(k, getattr(DEFAULTS, k)))
                    for k in ('repartitioning', 'consistency', 'boundary'))
    if params.get('consistency') == 'passive':
        name += f'-every{params.get("passive_interval", DEFAULTS.passive_interval)}'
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
            raise LabError(f'--out {folder} exists and is not a folder')
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise LabError(f'--out {folder}: cannot create: {err.strerror or err}') from err
        self.folder = folder
        self._real = folder.resolve()

    def path(self, name: str) -> Path:
        if not _SAFE_NAME.match(name) or name in ('.', '..'):
            raise LabError(f'refusing to write {name!r}: not a plain file name')
        target = self.folder / name
        if target.is_symlink() or target.resolve().parent != self._real:
            raise LabError(f'refusing to write {target}: it leads outside --out '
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
            raise LabError(f'cannot write {target}: {err.strerror or err}') from err
        return target

    def write_text(self, name: str, text: str) -> Path:
        return self.write_bytes(name, text.encode('utf-8'))


def _bound(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _box(box: Any) -> dict[str, list[Any]] | None:
    if box is None:
        return None
    return {'lower': [_bound(v) for v in box.lower], 'upper': [_bound(v) for v in box.upper]}


def model_dict(memory: Any) -> dict[str, Any]:
    """Each action's regions as plain JSON (``null`` bounds are unbounded)."""
    known = memory.known_box()
    regions: dict[str, list[Any]] = {}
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
    """summary.json of a relearned bag (its keys are a contract: extend, never rename)."""
    memory = result.memory
    online = result.online
    parameters = dict(result.parameters)
    return {
        'bag': str(bag), 'truncated': opened.truncated, 'corrupt_chunks': opened.corrupt_chunks,
        'messages': result.messages,
        'experiences': result.experiences,
        'regions': {a: memory.n_regions(a) for a in memory.actions},
        'regions_total': memory.n_regions(), 'misclassifications': memory.misclassifications,
        'repartitions': memory.repartitions, 'relearns_applied': result.relearns_applied,
        'relearns_skipped': result.relearns_skipped, 'dropped': result.dropped,
        'rejected': result.rejected, 'refusals': dict(result.refusals),
        'steps_unseen': result.steps_unseen, 'gaps': result.gaps,
        'ignored_configurations': result.ignored_configurations,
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
