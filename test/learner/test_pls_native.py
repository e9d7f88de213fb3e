"""The compiled PLS tree growth (ginko_learner/src/pls_native.c) against the numpy search it
mirrors.

``fit_pls`` grows its tree by ``_pls_native.grow`` where it is built and by the numpy loop of
``_best_split`` everywhere else; both must give the same tree on any data (every node's feature,
threshold and children, every leaf's box, rows, label and counts), including ties, duplicates,
several classes, ``min_samples_leaf``, fixed and Bonferroni-corrected ``t_alpha``, depth limits,
both boundary placements and a bounding box, and the same region memory.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ginko_learner import pls
from ginko_learner.box import Box
from ginko_learner.memory import RegionMemory
from ginko_learner.pls import bonferroni_t, fit_pls

NATIVE = pls._pls_native

needs_native = pytest.mark.skipif(NATIVE is None, reason='the compiled PLS search is not built')


def test_the_compiled_search_is_built_here():
    """Set-up builds it (scripts/ginko setup, colcon build): a silent fallback would hide a
    broken build behind fits several times slower."""
    assert pls.COMPILED_SEARCH is True
    assert NATIVE is not None


def _hex(values) -> list[str]:
    return [float(v).hex() for v in values]  # NaN-safe, and -0.0 apart from 0.0


def tree_key(tree: pls.PLSTree) -> tuple:
    """Everything a tree holds, bit for bit."""
    leaves = [(_hex(leaf.box.lower), _hex(leaf.box.upper), leaf.indices.dtype.str,
               leaf.indices.tolist(), leaf.label, leaf.counts, leaf.node) for leaf in tree.leaves]
    arrays = [(a.dtype.str, a.tolist()) for a in (tree.feature, tree.left, tree.right,
                                                   tree.leaf_index, tree.classes)]
    return (arrays, tree.threshold.dtype.str, _hex(tree.threshold), leaves, tree.n_features,
            tree.boundary, tree.positive_label)


def _python(monkeypatch, fn):
    with monkeypatch.context() as m:
        m.setattr(pls, '_pls_native', None)
        return fn()


def _outcome(X, y, kwargs):
    try:
        return tree_key(fit_pls(X, y, **kwargs))
    except Exception as err:  # noqa: BLE001 - both paths must fail alike
        return type(err).__name__, str(err)


def _both(monkeypatch, X, y, **kwargs):
    native = _outcome(X, y, kwargs)
    python = _python(monkeypatch, lambda: _outcome(X, y, kwargs))
    return native, python


@st.composite
def data_sets(draw):
    """Data of many shapes: 1 to 5 sensors, up to 250 rows, values from a coarse grid (ties and
    duplicate rows), a fine grid or floats (zeros of both signs included), 1 to 6 classes with
    arbitrary integer labels, noise-free boxes or random labels."""
    n = draw(st.integers(1, 250))
    dim = draw(st.integers(1, 5))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    kind = draw(st.sampled_from(['coarse', 'fine', 'float', 'signed zero']))
    if kind == 'coarse':
        X = rng.integers(0, draw(st.integers(1, 6)), (n, dim)).astype(float)
    elif kind == 'fine':
        X = rng.integers(0, 40, (n, dim)) / 4.0
    elif kind == 'float':
        X = rng.normal(0.0, 10.0 ** draw(st.integers(-3, 3)), (n, dim))
    else:
        X = rng.choice([-0.0, 0.0, 1.0, -1.0], (n, dim))
    k = draw(st.integers(1, 6))
    labels = np.array(draw(st.lists(st.integers(-5, 50), min_size=k, max_size=k, unique=True)))
    if draw(st.booleans()):  # a class box on a background, a few labels flipped
        lo = rng.uniform(X.min(0), X.max(0) + 1e-9)
        y = labels[np.where((X >= lo).all(1), k - 1, 0)]
        flip = rng.random(n) < draw(st.sampled_from([0.0, 0.05, 0.3]))
        y[flip] = rng.choice(labels, int(flip.sum()))
    else:
        y = rng.choice(labels, n)
    return X, y.astype(np.int64), labels


@st.composite
def parameters(draw, labels):
    kwargs = {
        'positive_label': draw(st.sampled_from([None, int(labels[0]), int(labels[-1]), 99])),
        'boundary': draw(st.sampled_from(['conservative', 'liberal'])),
        'min_samples_leaf': draw(st.sampled_from([1, 1, 2, 3, 7, 40])),
    }
    if draw(st.booleans()):
        kwargs['t_alpha'] = draw(st.sampled_from([0.0, 0.3, 1.0, 1.96, 3.5]))
    else:
        kwargs['alpha'] = draw(st.sampled_from([0.05, 0.05, 0.001, 0.5, 0.9]))
    if draw(st.booleans()):
        kwargs['max_depth'] = draw(st.integers(0, 4))
    return kwargs


FIT_SETTINGS = settings(max_examples=400, deadline=None,
                        suppress_health_check=[HealthCheck.too_slow,
                                               HealthCheck.function_scoped_fixture])


@needs_native
@FIT_SETTINGS
@given(st.data())
def test_compiled_and_numpy_fits_grow_the_same_tree(monkeypatch, data):
    X, y, labels = data.draw(data_sets())
    kwargs = data.draw(parameters(labels))
    if data.draw(st.booleans()):  # the region being partitioned, around the data
        kwargs['box'] = Box(tuple(X.min(0) - 1.0), tuple(X.max(0) + 1.0))
    native, python = _both(monkeypatch, X, y, **kwargs)
    assert native == python


@needs_native
@FIT_SETTINGS
@given(st.data())
def test_the_compiled_search_deciding_every_node_alone_grows_the_same_tree(monkeypatch, data):
    """Without the near-tie hand-over (tol < 0) the compiled search decides every node by the C
    library's log; where numpy's float64 log is the C library's (here), it grows the same trees
    too: the C arithmetic is the numpy search's, operation for operation."""
    probe = np.geomspace(1e-6, 1e6, 20_001)
    if np.log(probe).tolist() != [math.log(v) for v in probe]:
        pytest.skip("numpy's log is not the C library's here: near ties go to numpy")
    X, y, labels = data.draw(data_sets())
    kwargs = data.draw(parameters(labels))
    monkeypatch.setattr(pls, '_NATIVE_TOL', -1.0)
    native, python = _both(monkeypatch, X, y, **kwargs)
    assert native == python


def _mirrored(m: int) -> tuple[np.ndarray, np.ndarray]:
    """1-D data symmetric about its middle: class 1 in the middle third, class 0 outside, so the
    two best cuts are mirror images with the same dissimilarity in exact arithmetic."""
    X = np.arange(3 * m, dtype=float).reshape(-1, 1)
    y = np.zeros(3 * m, dtype=np.int64)
    y[m:2 * m] = 1
    return X, y


@needs_native
@pytest.mark.parametrize('m', [20, 41, 333])
def test_a_near_tie_goes_to_the_numpy_search_and_gives_its_tree(monkeypatch, m):
    X, y = _mirrored(m)
    calls = []
    real = pls._best_split

    def spy(*args):
        calls.append(args[2].shape[1])
        return real(*args)

    monkeypatch.setattr(pls, '_best_split', spy)
    native = tree_key(fit_pls(X, y, positive_label=0))
    assert calls and calls[0] == 3 * m  # the root's two cuts tie: numpy decides
    monkeypatch.setattr(pls, '_best_split', real)
    python = _python(monkeypatch, lambda: tree_key(fit_pls(X, y, positive_label=0)))
    assert native == python
    tree = fit_pls(X, y, positive_label=0)
    assert tree.n_leaves == 3 and [leaf.counts for leaf in tree.leaves] == [(m, 0), (0, m),
                                                                           (m, 0)]


@needs_native
def test_large_noisy_data_grow_the_same_tree(monkeypatch):
    """The bench's data at 20,000 points and 4 sensors, and the world's move_right data."""
    rng = np.random.default_rng(7)
    X = rng.random((20_000, 4))
    y = np.zeros(20_000, dtype=np.int64)
    y[(X[:, 0] < 0.3) & (X[:, 1] > 0.4)] = 1
    y[(X[:, 0] > 0.6) & (X[:, 2] < 0.5)] = 2
    flip = rng.random(20_000) < 0.05
    y[flip] = (y[flip] + rng.integers(1, 3, int(flip.sum()))) % 3
    native, python = _both(monkeypatch, X, y, positive_label=0)
    assert native == python
    assert len(native[3]) == 8  # the leaves this seed gives
    X = np.round(rng.uniform(0.0, 10.0, (5000, 2)), 2)  # a grid: many ties
    y = ((X[:, 0] > 2.55) & (X[:, 0] < 4.25) & (X[:, 1] < 6.25)).astype(np.int64)
    for boundary in ('conservative', 'liberal'):
        native, python = _both(monkeypatch, X, y, positive_label=0, boundary=boundary)
        assert native == python


def _world(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    before = rng.uniform(0.0, 10.0, (n, 2))
    x, y = before[:, 0], before[:, 1]
    blocked = ((x > 2.55) & (x < 4.25) & (y < 6.25)) | ((x > 5.55) & (x < 7.25) & (y > 3.75))
    change = np.where(blocked[:, None], 0.0, np.array([[0.2, 0.0]]))
    noisy = rng.random(n) < 0.02
    change[noisy] = np.array([[0.0, 0.2], [0.0, 0.0], [0.2, 0.0]])[rng.integers(0, 3, noisy.sum())]
    return before, before + change


@needs_native
@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.integers(0, 2**32 - 1), st.sampled_from(['complete', 'incremental']),
       st.sampled_from(['active', 'passive']), st.sampled_from(['conservative', 'liberal']))
def test_a_region_memory_learns_the_same_regions_either_way(monkeypatch, seed, repartitioning,
                                                            consistency, boundary):
    before, after = _world(1500, seed)

    def learn():
        memory = RegionMemory(('x', 'y'), {'move_right': (1, 0)}, repartitioning=repartitioning,
                              consistency=consistency, boundary=boundary, passive_interval=300)
        observations = memory.observe_many(before, 'move_right', after)
        memory.repartition(repartitioning='complete', all_regions=True)
        return (json.dumps(memory.to_dict(), sort_keys=True),
                [(o.region_id, o.misclassified, o.repartitioned) for o in observations])

    native = learn()
    assert native == _python(monkeypatch, learn)


@needs_native
@settings(max_examples=300, deadline=None)
@given(st.floats(1e-12, 0.999), st.integers(1, 10**12))
def test_the_compiled_bonferroni_t_is_pls_bonferroni_t(alpha, m):
    assert NATIVE.bonferroni_t(alpha, m).hex() == bonferroni_t(alpha, m).hex()


def _grow_args(n=4, dim=1):
    points = np.arange(n * dim, dtype=float).reshape(n, dim)
    orders = np.argsort(points, axis=0).T.copy()
    return [np.ascontiguousarray(points.T), np.zeros(n, dtype=np.int64), orders, 1,
            np.full(dim, -math.inf), np.full(dim, math.inf), 1, 8, -1.0, 0.05, -1, False, 1e-10,
            lambda start, end: None]


@needs_native
@pytest.mark.parametrize('change, message', [
    ({1: np.zeros(3, dtype=np.int64)}, 'grow: need codes'),
    ({1: np.array([0, 0, 5, 0])}, 'codes: class outside n_classes'),
    ({2: np.array([[0, 1, 1, 3]])}, 'not a permutation'),
    ({2: np.array([[3, 2, 1, 0]])}, 'not a permutation'),  # not sorting the column
    ({3: 0}, 'n_classes'),
    ({9: 1.0}, 'alpha'),
    ({13: 'resolve'}, 'resolve callable'),
])
def test_bad_layouts_are_refused_with_a_clear_error(change, message):
    args = _grow_args()
    for index, value in change.items():
        args[index] = value
    with pytest.raises(ValueError, match=message):
        NATIVE.grow(*args)
    with pytest.raises(TypeError):
        NATIVE.grow('columns')


@needs_native
def test_the_numpy_searchs_answer_for_a_near_tie_is_checked_and_its_errors_propagate():
    X, y = _mirrored(20)
    args = _grow_args(60)
    args[0] = np.ascontiguousarray(X.T)
    args[1] = y.copy()
    args[2] = np.argsort(X, axis=0).T.copy()
    args[3] = 2

    def failing(start, end):
        raise RuntimeError(f'asked about {start}..{end}')

    for resolve, error, message in ((failing, RuntimeError, 'asked about 0..60'),
                                    (lambda s, e: (0, 59), ValueError, 'outside the node'),
                                    (lambda s, e: (1, 3), ValueError, 'outside the node'),
                                    (lambda s, e: 'no', TypeError, 'None or')):
        args[13] = resolve
        with pytest.raises(error, match=message):
            NATIVE.grow(*[a.copy() if isinstance(a, np.ndarray) else a for a in args])
    orders = args[2].copy()

    def meddling(start, end):
        orders[0, 0] = 10**9
        return None

    with pytest.raises(ValueError, match='orders changed'):
        NATIVE.grow(*args[:2], orders, *args[3:13], meddling)
    args[13] = lambda s, e: None  # numpy says: no split
    out = NATIVE.grow(*args)
    assert np.frombuffer(out[0], dtype=np.int64).tolist() == [-1]


def test_without_the_compiled_search_pls_warns_at_import_and_fits_the_same():
    """Where the extension is missing, importing ginko_learner.pls says so once (a
    RuntimeWarning naming the fix) and fit_pls gives the tree it gives here."""
    code = """
import importlib.abc, json, sys, warnings
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == 'ginko_learner._pls_native':
            raise ImportError('blocked')
sys.meta_path.insert(0, Block())
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter('always')
    from ginko_learner import pls
import numpy as np
X = np.array([[0.0], [1.0], [2.0], [3.0], [4.0], [5.0]] * 20)
y = np.array([1, 1, 1, 0, 0, 0] * 20)
tree = pls.fit_pls(X, y, positive_label=1)
print(json.dumps([pls.COMPILED_SEARCH, [str(w.message) for w in caught],
                  tree.n_leaves, float(tree.threshold[0])]))
"""
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    compiled, warnings, leaves, threshold = json.loads(out.stdout.splitlines()[-1])
    assert compiled is False
    assert len(warnings) == 1 and 'is not built' in warnings[0] and 'python3-dev' in warnings[0]
    assert (leaves, threshold) == (2, 2.0)
