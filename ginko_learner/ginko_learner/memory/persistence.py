"""A RegionMemory's files: ``to_dict``/``from_dict``, and ``save``/``load`` as .npz or JSON.

What is stored is the memory's whole state (parameters, counters, sensor extremes, and per action
its behaviour codes, region tree, regions and data), so a loaded memory goes on learning exactly
as the saved one would; the regions' statistics are recomputed from the data bit for bit.
Loading never executes code from the file (no pickle) and refuses anything malformed with a
``ModelFileError`` that says what was wrong.
"""
from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Optional, Self, Sequence, Union

import numpy as np

from ginko_learner.box import Box
from ginko_learner.errors import GinkoError, InvalidBoxError, ModelFileError
from ginko_learner.memory.state import _Action, _Region
from ginko_learner.pls import check_int

FORMAT = 'ginko_region_memory'
FORMAT_VERSION = 1
_MAX_JSON_BYTES = 1 << 30


class _Persistence:
    """The files of ``RegionMemory`` (a mixin of that class alone).

    It reads the memory's state as RegionMemory holds it (``_actions``, the parameters, the
    counters and the sensor extremes) and restores a memory by constructing it with the saved
    parameters, then setting that state.
    """

    # The state of RegionMemory this mixin reads and sets (declared for the type checker).
    _sensor_names: tuple[str, ...]
    _dim: int
    _repartitioning: str
    _consistency: str
    _boundary: str
    _passive_interval: int
    _dead_band: np.ndarray
    _requested_band: tuple[float, ...]
    _band_pending: bool
    _split_ranking: str
    _t_alpha: Optional[float]
    _min_samples_leaf: int
    _max_depth: int
    _alpha: float
    experiences: int
    misclassifications: int
    repartitions: int
    version: int
    _next_id: int
    _lower: list[float]
    _upper: list[float]
    _actions: dict[str, _Action]

    if TYPE_CHECKING:
        def __init__(self, sensor_names: Sequence[str], initial_model: Mapping[str, Any],
                     **parameters: Any) -> None: ...

    def _parameters(self) -> dict[str, Any]:
        # an automatic band still to be settled is saved as asked (-1.0), a settled one as found
        band = list(self._requested_band) if self._band_pending else \
            [float(v) for v in self._dead_band]
        return {'repartitioning': self._repartitioning, 'consistency': self._consistency,
                'boundary': self._boundary, 'passive_interval': self._passive_interval,
                'dead_band': band, 't_alpha': self._t_alpha,
                'min_samples_leaf': self._min_samples_leaf, 'max_depth': self._max_depth,
                'alpha': self._alpha, 'split_ranking': self._split_ranking}

    def _meta(self) -> dict[str, Any]:
        actions = []
        for state in self._actions.values():
            regions = {r.id: r for r in state.regions.values()}
            actions.append({
                'name': state.name,
                'behaviours': [list(b) for b in state.behaviours],
                'tree': {'feature': list(state.feature),
                         'threshold': [None if f < 0 else float(t)
                                       for f, t in zip(state.feature, state.threshold)],
                         'left': list(state.left), 'right': list(state.right),
                         'region': list(state.region_of_node)},
                'regions': [{'id': rid, 'behaviour': regions[rid].code,
                             'marked': regions[rid].marked}
                            for rid in sorted(regions)],
                'n': state.n,
            })
        return {'format': FORMAT, 'format_version': FORMAT_VERSION,
                'sensor_names': list(self._sensor_names), 'parameters': self._parameters(),
                'counters': {'experiences': self.experiences,
                             'misclassifications': self.misclassifications,
                             'repartitions': self.repartitions, 'version': self.version,
                             'next_region_id': self._next_id},
                'known_lower': list(self._lower) if self.experiences else None,
                'known_upper': list(self._upper) if self.experiences else None,
                'actions': actions}

    def to_dict(self) -> dict[str, Any]:
        """The whole memory as plain JSON-able data (lists, numbers, strings, None)."""
        meta = self._meta()
        for entry, state in zip(meta['actions'], self._actions.values()):
            entry['configs'] = state.configs[:state.n].tolist()
            entry['changes'] = state.changes[:state.n].tolist()
            entry['labels'] = state.labels[:state.n].tolist()
        return meta

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Self:
        """Rebuild a memory from :meth:`to_dict` output; ModelFileError if malformed."""
        try:
            if not isinstance(d, Mapping) or not isinstance(d.get('actions'), list):
                raise ModelFileError('not a GINKO region memory: expected a mapping with actions')
            arrays = {}
            for i, entry in enumerate(d['actions']):
                if not isinstance(entry, Mapping):
                    raise ModelFileError(f'actions[{i}] must be a mapping')
                arrays[i] = (_array(entry.get('configs'), float, f'actions[{i}].configs'),
                             _array(entry.get('changes'), float, f'actions[{i}].changes'),
                             _array(entry.get('labels'), np.int64, f'actions[{i}].labels'))
            return cls._restore(d, arrays)
        except ModelFileError:
            raise
        except (GinkoError, KeyError, TypeError, ValueError, IndexError, AttributeError,
                OverflowError) as err:
            raise ModelFileError(f'malformed region memory: {err}') from err

    @classmethod
    def _restore(cls, d: Mapping[str, Any],
                 arrays: Mapping[int, tuple[np.ndarray, np.ndarray, np.ndarray]]) -> Self:
        if d.get('format') != FORMAT or d.get('format_version') != FORMAT_VERSION:
            raise ModelFileError(
                f'not a {FORMAT} file of version {FORMAT_VERSION}: '
                f'format={d.get("format")!r}, version={d.get("format_version")!r}')
        names = d['sensor_names']
        p = d['parameters']
        if not isinstance(names, list) or not isinstance(p, Mapping):
            raise ModelFileError('sensor_names must be a list and parameters a mapping')
        entries = d['actions']
        nominal = {}
        for i, entry in enumerate(entries):
            behaviours = entry['behaviours']
            if not isinstance(behaviours, list) or not behaviours:
                raise ModelFileError(f'actions[{i}].behaviours must be a non-empty list')
            nominal[entry['name']] = behaviours[0]
        if len(nominal) != len(entries):
            raise ModelFileError('action names must be unique')
        memory = cls(names, nominal, repartitioning=p['repartitioning'],
                     consistency=p['consistency'], boundary=p['boundary'],
                     passive_interval=p['passive_interval'], dead_band=p['dead_band'],
                     t_alpha=p['t_alpha'], min_samples_leaf=p['min_samples_leaf'],
                     max_depth=p['max_depth'], alpha=p['alpha'],
                     split_ranking=p.get('split_ranking', 'null_error'))  # older files: ours
        dim = memory._dim
        counters = d['counters']
        for key in ('experiences', 'misclassifications', 'repartitions', 'version',
                    'next_region_id'):
            check_int(counters[key], f'counters.{key}', 0)
        memory.experiences = int(counters['experiences'])
        memory.misclassifications = int(counters['misclassifications'])
        memory.repartitions = int(counters['repartitions'])
        memory.version = int(counters['version'])
        memory._next_id = int(counters['next_region_id'])
        if memory.experiences:
            for key in ('known_lower', 'known_upper'):
                arr = _array(d[key], float, key)
                if arr.shape != (dim,) or not np.isfinite(arr).all():
                    raise ModelFileError(f'{key} must be {dim} finite numbers')
                setattr(memory, '_lower' if key == 'known_lower' else '_upper', arr.tolist())
        seen_ids: set[int] = set()
        total = 0
        for i, entry in enumerate(entries):
            state = memory._actions[entry['name']]
            _restore_action(state, entry, arrays[i], dim, f'actions[{i}]', seen_ids,
                            memory._next_id)
            total += state.n
        if total > memory.experiences:
            raise ModelFileError(
                f'{total} data points stored but only {memory.experiences} experiences counted')
        return memory

    def save(self, path: Union[str, Path]) -> None:
        """Write the memory to ``path``: ``.npz`` (compact, no pickle) or JSON otherwise."""
        p = Path(path)
        tmp = p.with_name(p.name + '.tmp')
        if p.suffix == '.npz':
            meta = self._meta()
            payload: dict[str, Any] = {
                'meta': np.frombuffer(json.dumps(meta, allow_nan=False).encode(), dtype=np.uint8)}
            for i, state in enumerate(self._actions.values()):
                payload[f'configs_{i}'] = state.configs[:state.n]
                payload[f'changes_{i}'] = state.changes[:state.n]
                payload[f'labels_{i}'] = state.labels[:state.n]
            with open(tmp, 'wb') as f:
                np.savez_compressed(f, **payload)
        else:
            with open(tmp, 'w', encoding='utf-8') as f:
                json.dump(self.to_dict(), f, allow_nan=False)
        tmp.replace(p)

    @classmethod
    def load(cls, path: Union[str, Path]) -> Self:
        """Read a memory written by :meth:`save` (never executes code from the file).

        Raises:
            ModelFileError: the file is missing, malformed or not a region memory.
        """
        p = Path(path)
        try:
            with open(p, 'rb') as f:
                head = f.read(4)
        except OSError as err:
            raise ModelFileError(f'{p}: cannot read region memory: {err}') from err
        if head.startswith(b'PK'):
            return cls._load_npz(p)
        try:
            if p.stat().st_size > _MAX_JSON_BYTES:
                raise ModelFileError(f'{p}: larger than {_MAX_JSON_BYTES} bytes')
            with open(p, encoding='utf-8') as f:
                data = json.load(f, parse_constant=_reject_constant)
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
            raise ModelFileError(f'{p}: not a JSON region memory: {err}') from err
        try:
            return cls.from_dict(data)
        except ModelFileError as err:
            raise ModelFileError(f'{p}: {err}') from err

    @classmethod
    def _load_npz(cls, p: Path) -> Self:
        try:
            with np.load(p, allow_pickle=False) as npz:
                if 'meta' not in npz.files:
                    raise ModelFileError('no meta entry')
                raw = npz['meta']
                if raw.dtype != np.uint8 or raw.ndim != 1:
                    raise ModelFileError('meta entry must be UTF-8 bytes')
                meta = json.loads(raw.tobytes().decode('utf-8'), parse_constant=_reject_constant)
                if not isinstance(meta, Mapping) or not isinstance(meta.get('actions'), list):
                    raise ModelFileError('meta must describe actions')
                arrays = {}
                for i in range(len(meta['actions'])):
                    configs, changes, labels = (
                        _array(npz[f'{key}_{i}'], dtype, f'{key}_{i}')
                        for key, dtype in (('configs', float), ('changes', float),
                                           ('labels', np.int64)))
                    arrays[i] = (configs, changes, labels)
            return cls._restore(meta, arrays)
        except ModelFileError as err:
            raise ModelFileError(f'{p}: {err}') from err
        except (GinkoError, KeyError, TypeError, ValueError, IndexError, AttributeError,
                OverflowError, OSError, EOFError, zipfile.BadZipFile, UnicodeDecodeError,
                RecursionError) as err:
            raise ModelFileError(f'{p}: malformed region memory: {err}') from err


def _reject_constant(name: str) -> None:
    raise ModelFileError(f'non-finite number {name} in region memory')


def _array(values: Any, dtype: Any, what: str) -> np.ndarray:
    if values is None:
        raise ModelFileError(f'{what} is missing')
    if isinstance(values, np.ndarray):
        if values.dtype == object or values.dtype.kind not in 'iuf':
            raise ModelFileError(f'{what} must be numeric; got dtype {values.dtype}')
        if np.dtype(dtype).kind == 'i' and values.dtype.kind == 'f':
            raise ModelFileError(f'{what} must hold integers')
        return np.array(values, dtype=dtype)
    if not isinstance(values, list):
        raise ModelFileError(f'{what} must be a list')
    flat = values
    while flat and isinstance(flat[0], list):
        flat = flat[0]
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in flat):
        raise ModelFileError(f'{what} must hold numbers')
    if np.dtype(dtype).kind == 'i' and any(not isinstance(v, int) for v in values):
        raise ModelFileError(f'{what} must hold integers')
    return np.array(values, dtype=dtype)


def _restore_action(state: _Action, entry: Mapping[str, Any],
                    arrays: tuple[np.ndarray, np.ndarray, np.ndarray], dim: int, where: str,
                    seen_ids: set[int], next_id: int) -> None:
    """Rebuild one action's codes, data, tree and regions from validated file contents."""
    behaviours = []
    for k, b in enumerate(entry['behaviours']):
        if (not isinstance(b, list) or len(b) != dim or
                any(isinstance(v, bool) or v not in (-1, 0, 1) for v in b)):
            raise ModelFileError(f'{where}.behaviours[{k}] must be {dim} values of -1, 0, 1')
        behaviours.append(tuple(int(v) for v in b))
    if len(set(behaviours)) != len(behaviours):
        raise ModelFileError(f'{where}.behaviours has duplicates')
    state.behaviours = behaviours
    state.code_of = {b: k for k, b in enumerate(behaviours)}
    configs, changes, labels = arrays
    n = entry['n']
    check_int(n, f'{where}.n', 0)
    if configs.shape != (n, dim) and not (n == 0 and configs.size == 0):
        raise ModelFileError(f'{where}.configs must have shape ({n}, {dim})')
    if changes.shape != (n, dim) and not (n == 0 and changes.size == 0):
        raise ModelFileError(f'{where}.changes must have shape ({n}, {dim})')
    if labels.shape != (n,):
        raise ModelFileError(f'{where}.labels must have {n} entries')
    configs = configs.reshape(n, dim)
    changes = changes.reshape(n, dim)
    if not (np.isfinite(configs).all() and np.isfinite(changes).all()):
        raise ModelFileError(f'{where}: data must be finite')
    if n and (labels.min() < 0 or labels.max() >= len(behaviours)):
        raise ModelFileError(f'{where}.labels must index behaviours')
    state.configs = np.empty((max(n, 64), dim))
    state.changes = np.empty((max(n, 64), dim))
    state.labels = np.empty(max(n, 64), dtype=np.int64)
    state.configs[:n] = configs
    state.changes[:n] = changes
    state.labels[:n] = labels
    state.n = n

    tree = entry['tree']
    feature = tree['feature']
    count = len(feature)
    lists = {key: tree[key] for key in ('feature', 'left', 'right', 'region')}
    for key, values in lists.items():
        if (not isinstance(values, list) or len(values) != count or
                any(isinstance(v, bool) or not isinstance(v, int) for v in values)):
            raise ModelFileError(f'{where}.tree.{key} must be {count} integers')
    thresholds = tree['threshold']
    if not isinstance(thresholds, list) or len(thresholds) != count or count == 0:
        raise ModelFileError(f'{where}.tree.threshold must have {count} (> 0) entries')
    region_info = {}
    for k, r in enumerate(entry['regions']):
        rid, code, marked = r['id'], r['behaviour'], r['marked']
        check_int(rid, f'{where}.regions[{k}].id', 0)
        check_int(code, f'{where}.regions[{k}].behaviour', 0)
        if code >= len(behaviours) or not isinstance(marked, bool):
            raise ModelFileError(f'{where}.regions[{k}] has a bad behaviour or mark')
        if rid in seen_ids or rid in region_info or rid >= next_id:
            raise ModelFileError(f'{where}.regions[{k}]: id {rid} duplicated or out of range')
        region_info[rid] = (code, marked)
    seen_ids.update(region_info)

    # Walk the tree from the root, checking that it is a proper tree (every node reached once)
    # and rebuilding each leaf's box exactly as PLS built it.
    state.feature, state.threshold, state.left, state.right = [], [], [], []
    state.depth, state.region_of_node = [], []
    for _ in range(count):
        state.new_node(0)
    state.regions = {}
    state.node_of_region = {}
    visited = [False] * count
    stack = [(0, 0, [-math.inf] * dim, [math.inf] * dim)]
    while stack:
        i, depth, lower, upper = stack.pop()
        if not 0 <= i < count or visited[i]:
            raise ModelFileError(f'{where}.tree is not a tree (node {i})')
        visited[i] = True
        state.depth[i] = depth
        f = lists['feature'][i]
        if f >= 0:
            thr = thresholds[i]
            if (f >= dim or isinstance(thr, bool) or not isinstance(thr, (int, float)) or
                    not math.isfinite(thr) or lists['region'][i] != -1):
                raise ModelFileError(f'{where}.tree node {i} is a bad split')
            thr = float(thr)
            state.feature[i] = f
            state.threshold[i] = thr
            state.left[i] = lists['left'][i]
            state.right[i] = lists['right'][i]
            left_upper = list(upper)
            left_upper[f] = thr
            right_lower = list(lower)
            right_lower[f] = float(np.nextafter(thr, math.inf))
            stack.append((lists['right'][i], depth + 1, right_lower, list(upper)))
            stack.append((lists['left'][i], depth + 1, list(lower), left_upper))
        else:
            rid = lists['region'][i]
            if f != -1 or rid not in region_info or rid in state.regions:
                raise ModelFileError(f'{where}.tree leaf {i} names no (or a reused) region')
            try:
                box = Box(tuple(lower), tuple(upper))
            except InvalidBoxError as err:
                raise ModelFileError(f'{where}.tree leaf {i} has an empty box: {err}') from err
            code, marked = region_info[rid]
            region = _Region(rid, box, code)
            region.marked = marked
            state.regions[rid] = region
            state.region_of_node[i] = rid
            state.node_of_region[rid] = i
    if not all(visited) or len(state.regions) != len(region_info):
        raise ModelFileError(f'{where}.tree has unreachable nodes or regions')
    state.structure_changed()
    if n:
        rids = state.regions_for(configs)
        by_region = np.argsort(rids, kind='stable')
        uniq, first = np.unique(rids[by_region], return_index=True)
        bounds = np.append(first, n)
        for k, r in enumerate(uniq.tolist()):
            rows = by_region[bounds[k]:bounds[k + 1]]
            state.regions[r].extend(rows.astype(np.int64), labels[rows])
    state.structure_changed()
