"""GINKO's variant of Rendell's PLS: induction of axis-aligned characteristic regions.

PLS (Rendell's *probabilistic learning system*) partitions instance space by recursive
axis-orthogonal splits. GINKO's variant (paper, section 2.2) differs from the original in two
ways that this module implements:

* **data-directed trial splits**: the candidate cuts along each sensor lie between consecutive
  distinct data values, not on a fixed grid. Of those only *boundary points* (Fayyad and Irani,
  1992) are tried: a gap whose neighbouring value groups are both pure and of one class is
  skipped, since a cut there cannot separate classes better than the class change beside it;
* **several classes**: a class is an observed qualitative behaviour, not only positive/negative.

The dissimilarity metric
------------------------
The paper gives ``d = |log u1 - log u2| - t_alpha * log(e1 * e2)`` with ``u_i`` a class-membership
probability of half ``i``, ``e_i`` the error factor due to finite sample size and ``t_alpha`` a
confidence factor. No primary text of Rendell's definition of ``e`` was available, so this module
makes a documented choice (the one proposed in issue 3, plus one correction found by testing):

* ``u = (p + 1) / (n + K)``: the Laplace estimate for ``p`` members of the class among ``n``
  examples with ``K`` classes (the classes of the whole fit); never 0, so ``log u`` is defined.
* ``ln e = sqrt((1 - u) / (n * u))``: the standard error of ``ln u`` by the delta method (so
  ``e`` is about ``1 + 1/sqrt(p)`` for small ``u``), and ``log(e1 * e2) = ln e1 + ln e2``:
  ``d > 0`` means that the halves' log-probabilities differ by more than ``t_alpha`` summed
  standard errors (summing rather than adding in quadrature errs on the side of not splitting).
* ``t_alpha`` is the two-sided normal quantile ``z(1 - alpha / (2 m))``, Bonferroni-corrected for
  the ``m`` comparisons made at a node: trial splits over all dimensions times classes present.
  Data-directed cuts test every gap, so an uncorrected ``t = 1.96`` erects spurious splits on
  pure noise; the corrected one keeps the false split rate per node below ``alpha`` (measured: 0
  of 200 noise data sets of 100 points). A fixed ``t_alpha`` may be passed instead.
* Several classes: ``d`` is the largest one-versus-rest dissimilarity over the classes present
  at the node, so a split that isolates any one behaviour counts.

*Significance* is exactly that: a split may be erected only when ``d > 0``. *Ranking* the
significant trial splits uses the same formula with the error factors taken under the null
hypothesis, ``ln e_i = sqrt((1 - u0) / (n_i * u0))`` with ``u0`` the node's pooled Laplace
estimate (and it too must be positive). The reason: the halves' own errors make ``d`` a lower
confidence bound that is largest when the "pure" half holds a *few* members of the class, since
a half with none has the largest error of ``ln u`` (about 1). Ranked by it, a clean boundary is
missed by several data gaps and leaves slivers too small to split again; the null errors depend
only on the halves' sizes, so the ranking peaks at the class change. Significance keeps the own
errors, which are conservative where the null ones are not (halves with zero counts). The
paper ranks by ``d`` itself: ``split_ranking='dissimilarity'`` (the ``paper`` profile, with a
fixed ``t_alpha``: ``docs/paper-profile.md``).

Ties are broken deterministically (lowest dimension, then lowest cut), so the same data always
give the same tree, whatever the order of the rows.

The split search has a compiled twin, ``ginko_learner/src/pls_native.c`` (ours, a speed hack:
complete repartitioning refits the whole memory on every misclassification). It finds the same
trial splits by the same arithmetic and grows the same trees (``test/learner/test_pls_native.py``
holds it to :func:`_best_split` tree for tree); ``COMPILED_SEARCH`` says whether it is built, and
without it this module's numpy search runs.

Boundary placement
------------------
Between the two data values ``a < b`` adjacent to the chosen cut lies a gap that must go to one
side. "Positive" is the action's nominal behaviour (``positive_label``). Conservative placement
(paper: "just includes the positive configuration", so unknown space defaults negative) puts the
boundary exactly on the outermost positive value; liberal placement ("just excludes the negative
configuration", unknown space defaults positive) puts it one floating-point step short of the
nearest negative value. When neither or both sides have a positive majority the boundary is the
midpoint. A split on sensor ``j`` at threshold ``t`` sends ``x[j] <= t`` left and ``x[j] > t``
right; the right box's lower bound is ``nextafter(t, +inf)``, so leaf boxes are closed, disjoint,
and contain exactly the points the tree sends to them.

>>> X = np.array([[0.0], [1.0], [2.0], [3.0], [4.0], [5.0]] * 20)
>>> y = np.array([1, 1, 1, 0, 0, 0] * 20)
>>> tree = fit_pls(X, y, positive_label=1, boundary='conservative')
>>> tree.n_leaves, float(tree.threshold[0])
(2, 2.0)
>>> liberal = fit_pls(X, y, positive_label=1, boundary='liberal')
>>> float(liberal.threshold[0]) == float(np.nextafter(3.0, 0.0))
True
"""
from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass
from statistics import NormalDist
from typing import Optional, Sequence

import numpy as np

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidDataError, InvalidParameterError

try:  # the compiled split search (src/pls_native.c), built by setup.py where a C compiler is
    from ginko_learner import _pls_native  # type: ignore[attr-defined]
except ImportError:  # pragma: no cover - built without one: the same search in numpy
    _pls_native = None
    warnings.warn('the compiled PLS split search (ginko_learner/src/pls_native.c) is not built: '
                  'fit_pls grows the same trees, 3-10x slower. Install a C compiler and '
                  'python3-dev and rebuild ginko_learner.', RuntimeWarning, stacklevel=2)
COMPILED_SEARCH: bool = _pls_native is not None
"""Whether the compiled twin of the tree growth is built: trees are the same either way, with it
3.5x faster at N = 20,000, D = 4 (8.3 against 28.9 ms), 3.3x at 200,000 and 4-8x for a region
memory's complete refits of 1,000 to 100,000 experiences (bench/pls_vs_sklearn.py)."""

_NATIVE_TOL = 1e-10
"""How close (absolutely) two trial splits' dissimilarities, or one and 0, may be before the
compiled search leaves the node to :func:`_best_split`: far above the ulp or two by which numpy's
log may differ from the C library's (src/pls_native.c), far below any real margin."""

BOUNDARIES = ('conservative', 'liberal')
"""The two boundary placements of the paper."""

RANKINGS = ('null_error', 'dissimilarity')
"""How significant trial splits are ranked: by the dissimilarity with the errors under the null
hypothesis (ours, the default), or by the dissimilarity ``d`` itself (the paper)."""

_NORMAL = NormalDist()


def bonferroni_t(alpha: float, comparisons: int) -> float:
    """Two-sided normal quantile for ``comparisons`` tests at family-wise level ``alpha``."""
    check_alpha(alpha)
    m = max(int(comparisons), 1)
    return -_NORMAL.inv_cdf(alpha / (2.0 * m))


def dissimilarity(left_counts: Sequence[int], right_counts: Sequence[int], t_alpha: float,
                  n_classes: Optional[int] = None, *, null: bool = False) -> float:
    """The PLS dissimilarity of one trial split from the class counts of its two halves.

    The scalar reference of what :func:`fit_pls` computes vectorised: the largest
    one-versus-rest ``|ln u1 - ln u2| - t_alpha * (ln e1 + ln e2)`` over the classes present,
    with each half's own error factor, or with ``null=True`` the error factors under the null
    hypothesis (the node's pooled ``u``) that rank trial splits.

    >>> round(dissimilarity([10, 0], [0, 10], 2.0), 3)
    0.11
    >>> round(dissimilarity([10, 0], [0, 10], 2.0, null=True), 3)
    1.133
    >>> dissimilarity([5, 5], [5, 5], 2.0) < 0
    True
    """
    left = np.asarray(left_counts, dtype=float)
    right = np.asarray(right_counts, dtype=float)
    if left.shape != right.shape or left.ndim != 1:
        raise DimensionMismatchError(
            f'class counts must be two 1-D arrays of one length; got {left.shape}, {right.shape}')
    k = int(n_classes) if n_classes is not None else left.shape[0]
    nl, nr = left.sum(), right.sum()
    if nl <= 0 or nr <= 0:
        raise InvalidDataError('both halves of a split need at least one example')
    present = (left + right) > 0
    u1 = (left[present] + 1.0) / (nl + k)
    u2 = (right[present] + 1.0) / (nr + k)
    ratio = np.abs(np.log(u1 / u2))
    if null:
        u0 = (left[present] + right[present] + 1.0) / (nl + nr + k)
        d = ratio - t_alpha * np.sqrt((1.0 - u0) / u0) * (1 / math.sqrt(nl) + 1 / math.sqrt(nr))
    else:
        d = _d_from(ratio, u1, u2, nl, nr, t_alpha)
    return float(np.max(d))


def _d_from(ratio: np.ndarray, u1: np.ndarray, u2: np.ndarray, nl: np.ndarray | float,
            nr: np.ndarray | float, t: float) -> np.ndarray:
    """``ratio - t * (ln e1 + ln e2)`` with each half's own delta-method error factor."""
    se1 = np.sqrt((1.0 - u1) / (nl * u1))
    se2 = np.sqrt((1.0 - u2) / (nr * u2))
    return ratio - t * (se1 + se2)


def check_alpha(alpha: float) -> float:
    """``alpha`` as a float in (0, 1), or InvalidParameterError."""
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.floating)):
        raise InvalidParameterError(f'alpha must be a number in (0, 1); got {alpha!r}')
    if not 0.0 < float(alpha) < 1.0:
        raise InvalidParameterError(f'alpha must lie in (0, 1); got {alpha!r}')
    return float(alpha)


def check_boundary(boundary: str) -> str:
    """The boundary placement name, or InvalidParameterError naming the valid ones."""
    if boundary not in BOUNDARIES:
        raise InvalidParameterError(
            f'boundary must be one of {BOUNDARIES}; got {boundary!r}')
    return boundary


def check_ranking(ranking: str) -> str:
    """The split ranking's name, or InvalidParameterError naming the valid ones."""
    if ranking not in RANKINGS:
        raise InvalidParameterError(f'split_ranking must be one of {RANKINGS}; got {ranking!r}')
    return ranking


def check_t_alpha(t_alpha: Optional[float]) -> Optional[float]:
    """None (Bonferroni-corrected) or a finite non-negative confidence factor."""
    if t_alpha is None:
        return None
    if isinstance(t_alpha, bool) or not isinstance(t_alpha, (int, float, np.floating)):
        raise InvalidParameterError(f't_alpha must be None or a number; got {t_alpha!r}')
    if not math.isfinite(float(t_alpha)) or float(t_alpha) < 0:
        raise InvalidParameterError(f't_alpha must be finite and >= 0; got {t_alpha!r}')
    return float(t_alpha)


def check_int(value: int, name: str, minimum: int) -> int:
    """An integer parameter at least ``minimum``, or InvalidParameterError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidParameterError(f'{name} must be an integer; got {value!r}')
    if int(value) < minimum:
        raise InvalidParameterError(f'{name} must be >= {minimum}; got {value!r}')
    return int(value)


@dataclass(frozen=True)
class PLSLeaf:
    """A leaf of a PLS tree: its box, the rows of the training data in it, and their classes."""

    box: Box
    indices: np.ndarray
    """Rows of the training data in the leaf, ascending (int64)."""
    label: int
    """Majority class (ties go to the lowest label)."""
    counts: tuple[int, ...]
    """Examples of each class, in the order of :attr:`PLSTree.classes`."""
    node: int
    """Index of the leaf among the tree's nodes."""

    @property
    def n(self) -> int:
        """Number of training examples in the leaf."""
        return int(self.indices.shape[0])

    @property
    def purity(self) -> float:
        """Share of the leaf's examples in its majority class."""
        return max(self.counts) / self.n if self.n else 1.0


class PLSTree:
    """A fitted PLS partition: a binary decision tree of axis-aligned splits with box leaves.

    Node arrays follow scikit-learn's layout: node ``i`` splits on ``feature[i]`` at
    ``threshold[i]`` (``x <= threshold`` goes to ``left[i]``, ``x > threshold`` to ``right[i]``);
    a leaf has ``feature[i] == -1`` and ``leaf_index[i]`` its position in :attr:`leaves`. Nodes
    are numbered in pre-order, left first, and the leaves are listed in that order.
    """

    def __init__(self, *, feature: np.ndarray, threshold: np.ndarray, left: np.ndarray,
                 right: np.ndarray, leaf_index: np.ndarray, leaves: tuple[PLSLeaf, ...],
                 classes: np.ndarray, n_features: int, boundary: str,
                 positive_label: Optional[int]) -> None:
        self.feature = feature
        self.threshold = threshold
        self.left = left
        self.right = right
        self.leaf_index = leaf_index
        self.leaves = leaves
        self.classes = classes
        self.n_features = n_features
        self.boundary = boundary
        self.positive_label = positive_label

    @property
    def n_leaves(self) -> int:
        """Number of leaves (characteristic regions)."""
        return len(self.leaves)

    @property
    def n_nodes(self) -> int:
        """Number of nodes, internal and leaves."""
        return int(self.feature.shape[0])

    @property
    def depth(self) -> int:
        """Length of the longest root-to-leaf path (0 for a single leaf)."""
        depth = np.zeros(self.n_nodes, dtype=np.int64)
        for i in range(self.n_nodes):  # pre-order: parents come before children
            if self.feature[i] >= 0:
                depth[self.left[i]] = depth[self.right[i]] = depth[i] + 1
        return int(depth.max())

    def _points(self, X: np.ndarray) -> np.ndarray:
        points = np.asarray(X, dtype=float)
        if points.ndim != 2 or points.shape[1] != self.n_features:
            raise DimensionMismatchError(
                f'expected an (N, {self.n_features}) array; got shape {points.shape}')
        return points

    def apply(self, X: np.ndarray) -> np.ndarray:
        """Index (into :attr:`leaves`) of the leaf each row of ``X`` falls into."""
        points = self._points(X)
        node = np.zeros(points.shape[0], dtype=np.int64)
        active = np.arange(points.shape[0])
        while active.size:
            nd = node[active]
            internal = self.feature[nd] >= 0
            active = active[internal]
            nd = nd[internal]
            if not active.size:
                break
            f = self.feature[nd]
            go_left = points[active, f] <= self.threshold[nd]
            node[active] = np.where(go_left, self.left[nd], self.right[nd])
        return self.leaf_index[node]

    def predict(self, X: np.ndarray) -> np.ndarray:
        """Majority class of the leaf of each row of ``X``."""
        labels = np.array([leaf.label for leaf in self.leaves], dtype=np.int64)
        return labels[self.apply(X)]

    def leaf_for(self, point: Sequence[float]) -> PLSLeaf:
        """The leaf that one configuration falls into."""
        if len(point) != self.n_features:
            raise DimensionMismatchError(
                f'configuration has {len(point)} values but the tree has {self.n_features}')
        i = 0
        while self.feature[i] >= 0:
            i = self.left[i] if point[self.feature[i]] <= self.threshold[i] else self.right[i]
        return self.leaves[self.leaf_index[i]]


def _check_xy(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    try:
        points = np.asarray(X, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidDataError(f'X must be a numeric (N, D) array: {err}') from err
    if points.ndim != 2:
        raise InvalidDataError(f'X must be a 2-D (N, D) array; got shape {points.shape}')
    if points.shape[0] == 0:
        raise InvalidDataError('cannot induce regions from empty data (N = 0)')
    if points.shape[1] == 0:
        raise InvalidDataError('X has no sensors (D = 0)')
    if not np.isfinite(points).all():
        row = int(np.argwhere(~np.isfinite(points))[0][0])
        raise InvalidDataError(f'X contains NaN or infinite values (first in row {row})')
    labels = np.asarray(y)
    if labels.ndim != 1:
        raise InvalidDataError(f'y must be 1-D; got shape {labels.shape}')
    if labels.shape[0] != points.shape[0]:
        raise DimensionMismatchError(
            f'X has {points.shape[0]} rows but y has {labels.shape[0]} labels')
    if labels.dtype.kind not in 'iu':
        raise InvalidDataError(
            f'y must hold integer class labels (encode behaviours as ints); got {labels.dtype}')
    return points, labels.astype(np.int64, copy=False)


def fit_pls(X: np.ndarray, y: np.ndarray, *, positive_label: Optional[int] = None,
            boundary: str = 'conservative', alpha: float = 0.05,
            t_alpha: Optional[float] = None, min_samples_leaf: int = 1, max_depth: int = 32,
            box: Optional[Box] = None, split_ranking: str = 'null_error') -> PLSTree:
    """Partition the data's space into boxes of uniform class by GINKO's PLS.

    Args:
        X: (N, D) configurations, finite.
        y: (N,) integer class labels (encoded behaviours).
        positive_label: the class showing the action's desired effect, for boundary placement;
            None places every boundary at the midpoint of its gap.
        boundary: 'conservative' or 'liberal' (see the module docstring).
        alpha: family-wise false split rate per node for the Bonferroni-corrected ``t_alpha``.
        t_alpha: a fixed confidence factor instead of the corrected one.
        min_samples_leaf: fewest examples either half of a split may have.
        max_depth: most splits on any root-to-leaf path (a safety bound).
        box: the region being partitioned (default: all space); leaf boxes lie inside it.
        split_ranking: 'null_error' ranks significant trial splits by their null-error
            dissimilarity (ours); 'dissimilarity' by ``d`` itself, as the paper does. The
            compiled search knows only the first: the second runs the numpy search.

    Returns:
        The tree, its leaves listed in pre-order.

    Raises:
        InvalidDataError: empty data, NaN/inf, non-integer labels.
        DimensionMismatchError: X, y and box disagree.
        InvalidParameterError: a parameter outside its documented values.
    """
    points, labels = _check_xy(X, y)
    check_boundary(boundary)
    check_alpha(alpha)
    by_d = check_ranking(split_ranking) == 'dissimilarity'
    t_fixed = check_t_alpha(t_alpha)
    msl = check_int(min_samples_leaf, 'min_samples_leaf', 1)
    max_depth = check_int(max_depth, 'max_depth', 0)
    if positive_label is not None and (isinstance(positive_label, bool) or
                                       not isinstance(positive_label, (int, np.integer))):
        raise InvalidParameterError(
            f'positive_label must be None or an integer label; got {positive_label!r}')
    n, dim = points.shape
    if box is None:
        box = Box.everything(dim)
    elif box.dim != dim:
        raise DimensionMismatchError(f'box has {box.dim} dimensions but X has {dim}')

    classes, codes = np.unique(labels, return_inverse=True)
    codes = codes.reshape(-1).astype(np.int64)
    n_classes = int(classes.shape[0])
    pos_code = -1
    if positive_label is not None:
        hit = np.flatnonzero(classes == int(positive_label))
        pos_code = int(hit[0]) if hit.size else -1
    liberal = boundary == 'liberal'
    positive = None if positive_label is None else int(positive_label)
    if _pls_native is not None and not by_d:
        return _fit_compiled(points, codes, classes, box, boundary, positive, pos_code, t_fixed,
                             alpha, msl, max_depth)

    feature: list[int] = []
    threshold: list[float] = []
    left: list[int] = []
    right: list[int] = []
    leaf_index: list[int] = []
    leaves: list[PLSLeaf] = []
    mask = np.zeros(n, dtype=bool)
    orders0 = np.argsort(points, axis=0).T.copy()  # cuts and leaves ignore tie order
    # Stack of (parent node, is_left, orders (D, n_node), depth, lower, upper); the right child is
    # pushed first so that nodes are numbered in pre-order, left first.
    stack = [(-1, True, orders0, 0, list(box.lower), list(box.upper))]
    while stack:
        parent, is_left, orders, depth, lower, upper = stack.pop()
        node = len(feature)
        if parent >= 0:
            (left if is_left else right)[parent] = node
        split = None
        if depth < max_depth and orders.shape[1] >= 2 * msl:
            split = _best_split(points, codes, orders, n_classes, t_fixed, alpha, msl, by_d)
        if split is None:
            idx = np.sort(orders[0])
            counts = np.bincount(codes[idx], minlength=n_classes)
            feature.append(-1)
            threshold.append(math.nan)
            left.append(-1)
            right.append(-1)
            leaf_index.append(len(leaves))
            leaves.append(PLSLeaf(Box(tuple(lower), tuple(upper)), idx,
                                  int(classes[int(np.argmax(counts))]),
                                  tuple(int(c) for c in counts), node))
            continue
        j, i = split
        order = orders[j]
        a = points[order[i], j]
        b = points[order[i + 1], j]
        left_major = int(np.argmax(np.bincount(codes[order[:i + 1]], minlength=n_classes)))
        right_major = int(np.argmax(np.bincount(codes[order[i + 1:]], minlength=n_classes)))
        thr = _place(a, b, left_major == pos_code, right_major == pos_code, liberal)
        feature.append(j)
        threshold.append(thr)
        left.append(-1)
        right.append(-1)
        leaf_index.append(-1)
        mask[order[:i + 1]] = True
        goes_left = mask[orders]
        n_left = i + 1
        left_orders = orders[goes_left].reshape(dim, n_left)
        right_orders = orders[~goes_left].reshape(dim, orders.shape[1] - n_left)
        mask[order[:i + 1]] = False
        left_upper = list(upper)
        left_upper[j] = thr
        right_lower = list(lower)
        right_lower[j] = float(np.nextafter(thr, math.inf))
        stack.append((node, False, right_orders, depth + 1, right_lower, list(upper)))
        stack.append((node, True, left_orders, depth + 1, list(lower), left_upper))

    return PLSTree(
        feature=np.asarray(feature, dtype=np.int64),
        threshold=np.asarray(threshold, dtype=float),
        left=np.asarray(left, dtype=np.int64),
        right=np.asarray(right, dtype=np.int64),
        leaf_index=np.asarray(leaf_index, dtype=np.int64),
        leaves=tuple(leaves), classes=classes, n_features=dim, boundary=boundary,
        positive_label=positive)


def _fit_compiled(points: np.ndarray, codes: np.ndarray, classes: np.ndarray, box: Box,
                  boundary: str, positive: Optional[int], pos_code: int,
                  t_fixed: Optional[float], alpha: float, msl: int, max_depth: int) -> PLSTree:
    """:func:`fit_pls`'s loop by ``_pls_native.grow``: the same tree, node for node.

    The compiled loop partitions the presorted orders in place (as scikit-learn's trees do) and
    leaves a node to :func:`_best_split` when its winner is a near tie (``_NATIVE_TOL``).
    """
    n, dim = points.shape
    n_classes = int(classes.shape[0])
    orders = np.argsort(points, axis=0).T.copy()  # cuts and leaves ignore tie order

    def resolve(start: int, end: int) -> Optional[tuple[int, int]]:
        return _best_split(points, codes, orders[:, start:end], n_classes, t_fixed, alpha, msl)

    out = _pls_native.grow(
        np.ascontiguousarray(points.T), codes, orders, n_classes,
        np.array(box.lower, dtype=float), np.array(box.upper, dtype=float),
        min(msl, n + 1), min(max_depth, n), -1.0 if t_fixed is None else t_fixed, alpha,
        pos_code, boundary == 'liberal', _NATIVE_TOL, resolve)
    feature, threshold, left, right, leaf_index, leaf_node, counts, lower, upper, (idx, off) = out
    as_int = functools.partial(np.frombuffer, dtype=np.int64)
    counts = as_int(counts).reshape(-1, n_classes)
    indices, offsets = as_int(idx), as_int(off).tolist()
    labels = classes[np.argmax(counts, axis=1)].tolist()
    leaves = tuple(
        PLSLeaf(Box.of_floats(tuple(lo), tuple(up)), indices[offsets[k]:offsets[k + 1]],
                label, tuple(c), node)  # type: ignore[arg-type]  # counts are ints
        for k, (lo, up, label, c, node) in enumerate(zip(
            np.frombuffer(lower).reshape(-1, dim).tolist(),
            np.frombuffer(upper).reshape(-1, dim).tolist(), labels, counts.tolist(),
            as_int(leaf_node).tolist())))
    return PLSTree(
        feature=as_int(feature), threshold=np.frombuffer(threshold), left=as_int(left),
        right=as_int(right), leaf_index=as_int(leaf_index), leaves=leaves, classes=classes,
        n_features=dim, boundary=boundary, positive_label=positive)


def _place(a: float, b: float, left_positive: bool, right_positive: bool,
           liberal: bool) -> float:
    """Threshold t with a <= t < b: which side of the gap (a, b) gets the unknown space."""
    a = float(a)
    b = float(b)
    just_below_b = float(np.nextafter(b, -math.inf))
    if left_positive and not right_positive:
        return just_below_b if liberal else a
    if right_positive and not left_positive:
        return a if liberal else just_below_b
    mid = 0.5 * a + 0.5 * b
    return mid if a <= mid < b else a


def _best_split(points: np.ndarray, codes: np.ndarray, orders: np.ndarray, n_classes: int,
                t_fixed: Optional[float], alpha: float, msl: int,
                by_d: bool = False) -> Optional[tuple[int, int]]:
    """(dimension, cut position) of the best-ranked significant trial split, or None.

    Significant: the own-error dissimilarity (max over classes) is > 0; ranked by the
    null-error dissimilarity (max over classes), which must be > 0 too (module docstring), or
    with ``by_d`` by the own-error dissimilarity itself (the paper's ranking).

    Cut position ``i`` separates the first ``i + 1`` examples in the dimension's sorted order
    from the rest; only positions between distinct values (and leaving ``msl`` examples on each
    side) are trial splits.
    """
    dim, n = orders.shape
    node_codes = codes[orders]  # (D, n) classes in each dimension's sorted order
    present = np.flatnonzero(np.bincount(node_codes[0], minlength=n_classes))
    if present.shape[0] < 2:
        return None
    positions = []
    trials = 0
    for j in range(dim):
        xs = points[orders[j], j]
        ys = node_codes[j]
        cuts = np.flatnonzero(xs[1:] > xs[:-1])  # cut after position i: between distinct values
        if cuts.shape[0]:
            # Keep only boundary points: skip a cut whose neighbouring value groups are both pure
            # and of the same class (no split there can separate classes better).
            starts = np.concatenate(([0], cuts + 1))
            low = np.minimum.reduceat(ys, starts)
            high = np.maximum.reduceat(ys, starts)
            pure = low == high
            same = pure[:-1] & pure[1:] & (low[:-1] == low[1:])
            cuts = cuts[~same]
        if msl > 1:
            cuts = cuts[(cuts >= msl - 1) & (cuts <= n - msl - 1)]
        positions.append(cuts)
        trials += cuts.shape[0]
    if trials == 0:
        return None
    t = t_fixed if t_fixed is not None else bonferroni_t(alpha, trials * present.shape[0])
    best_d = 0.0
    best: Optional[tuple[int, int]] = None
    for j in range(dim):
        pos = positions[j]
        if not pos.shape[0]:
            continue
        nl = (pos + 1).astype(float)
        nr = n - nl
        denom_l = nl + n_classes
        denom_r = nr + n_classes
        inv_sqrt_l = 1.0 / np.sqrt(nl)
        inv_sqrt_r = 1.0 / np.sqrt(nr)
        ys = node_codes[j]
        own_max = None
        null_max = None
        for k in present:
            cum = np.cumsum(ys == k)
            cl = cum[pos]
            total = cum[-1]
            u1 = (cl + 1.0) / denom_l
            u2 = ((total + 1.0) - cl) / denom_r
            ratio = np.abs(np.log(u1 / u2))
            u0 = (total + 1.0) / (n + n_classes)
            own = _d_from(ratio, u1, u2, nl, nr, t)
            null = ratio - t * math.sqrt((1.0 - u0) / u0) * (inv_sqrt_l + inv_sqrt_r)
            own_max = own if own_max is None else np.maximum(own_max, own)
            null_max = null if null_max is None else np.maximum(null_max, null)
        assert own_max is not None and null_max is not None  # some class is present
        d_max = np.where(own_max > 0, own_max if by_d else null_max, -np.inf)
        i = int(np.argmax(d_max))
        if d_max[i] > best_d:
            best_d = float(d_max[i])
            best = (j, int(pos[i]))
    return best
