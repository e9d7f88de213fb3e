"""GINKO's PLS: data-directed splits, the dissimilarity metric, boundary placement."""
from __future__ import annotations

import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ginko_learner.box import Box
from ginko_learner.errors import DimensionMismatchError, InvalidDataError, InvalidParameterError
from ginko_learner.pls import bonferroni_t, dissimilarity, fit_pls

POSITIVE = 1
NEGATIVE = 0


def _intervals(rng: np.random.Generator, count: int) -> list[tuple[float, float]]:
    """``count`` disjoint intervals in [0.1, 0.9], each >= 0.15 long and >= 0.05 apart."""
    free = 0.8 - count * 0.15 - (count - 1) * 0.05
    extra = rng.dirichlet(np.ones(2 * count + 1)) * free
    out, x = [], 0.1 + extra[0]
    for i in range(count):
        length = 0.15 + extra[2 * i + 1]
        out.append((x, x + length))
        x += length + 0.05 + extra[2 * i + 2]
    return out


def _boxes_on_background(rng: np.random.Generator, n_boxes: int) -> list[tuple[Box, int]]:
    """Class boxes 1, 2, ... on a class-0 background in [0, 1]^2.

    The boxes' projections on each axis are disjoint and keep off the edges, so no box's face
    slices another box and no strip of data is too thin to be split off significantly: a learner
    that needs evidence for a split can still find every boundary.
    """
    xs = _intervals(rng, n_boxes)
    y_intervals = _intervals(rng, n_boxes)
    ys = [y_intervals[i] for i in rng.permutation(n_boxes)]
    return [(Box((x[0], y[0]), (x[1], y[1])), i + 1) for i, (x, y) in enumerate(zip(xs, ys))]


def _label(points: np.ndarray, boxes: list[tuple[Box, int]]) -> np.ndarray:
    y = np.zeros(points.shape[0], dtype=np.int64)
    for box, label in boxes:
        y[box.contains_many(points)] = label
    return y


def _far_from_faces(points: np.ndarray, boxes: list[tuple[Box, int]], margin: float) -> np.ndarray:
    keep = np.ones(points.shape[0], dtype=bool)
    for box, _ in boxes:
        for j in range(2):
            for face in (box.lower[j], box.upper[j]):
                keep &= np.abs(points[:, j] - face) > margin
    return keep


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 3))
def test_noise_free_boxes_give_pure_leaves_that_reproduce_labels_on_fresh_points(seed, n_boxes):
    rng = np.random.default_rng(seed)
    boxes = _boxes_on_background(rng, n_boxes)
    X = rng.random((3000, 2))
    y = _label(X, boxes)
    tree = fit_pls(X, y, positive_label=0)
    for leaf in tree.leaves:
        assert len(set(y[leaf.indices].tolist())) == 1, 'every leaf is pure'
        assert leaf.box.contains_many(X[leaf.indices]).all()
    fresh = rng.random((3000, 2))
    fresh = fresh[_far_from_faces(fresh, boxes, 0.05)]
    np.testing.assert_array_equal(tree.predict(fresh), _label(fresh, boxes))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.integers(30, 80), st.integers(30, 80))
def test_conservative_boundary_just_includes_positive_configuration(seed, positive_left, n_pos,
                                                                     n_neg):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 4.0, n_pos)
    neg = rng.uniform(6.0, 10.0, n_neg)
    if not positive_left:
        pos, neg = -pos, -neg
    X = np.concatenate([pos, neg])[:, None]
    y = np.array([POSITIVE] * n_pos + [NEGATIVE] * n_neg)
    tree = fit_pls(X, y, positive_label=POSITIVE, boundary='conservative')
    assert tree.n_leaves == 2
    outermost_positive = pos.max() if positive_left else pos.min()
    # The boundary lies exactly on the outermost positive value: it is still positive, ...
    assert tree.predict([[outermost_positive]])[0] == POSITIVE
    # ... and the unknown space up to the nearest negative value defaults negative.
    step = math.inf if positive_left else -math.inf
    just_beyond = float(np.nextafter(outermost_positive, step))
    assert tree.predict([[just_beyond]])[0] == NEGATIVE
    assert tree.predict([[0.5 * (pos.max() + neg.min())]] if positive_left
                        else [[0.5 * (pos.min() + neg.max())]])[0] == NEGATIVE


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.integers(30, 80), st.integers(30, 80))
def test_liberal_boundary_just_excludes_negative_configuration(seed, positive_left, n_pos,
                                                               n_neg):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 4.0, n_pos)
    neg = rng.uniform(6.0, 10.0, n_neg)
    if not positive_left:
        pos, neg = -pos, -neg
    X = np.concatenate([pos, neg])[:, None]
    y = np.array([POSITIVE] * n_pos + [NEGATIVE] * n_neg)
    tree = fit_pls(X, y, positive_label=POSITIVE, boundary='liberal')
    assert tree.n_leaves == 2
    nearest_negative = neg.min() if positive_left else neg.max()
    # The nearest negative value is excluded from the positive region, ...
    assert tree.predict([[nearest_negative]])[0] == NEGATIVE
    # ... everything short of it, the unknown gap included, defaults positive.
    step = -math.inf if positive_left else math.inf
    just_short = float(np.nextafter(nearest_negative, step))
    assert tree.predict([[just_short]])[0] == POSITIVE
    assert tree.predict([[0.5 * (pos.max() + neg.min())]] if positive_left
                        else [[0.5 * (pos.min() + neg.max())]])[0] == POSITIVE


def test_boundary_goes_to_the_midpoint_when_no_side_is_positive():
    X = np.repeat([[0.0], [1.0]], 50, axis=0)
    y = np.repeat([2, 3], 50)
    tree = fit_pls(X, y, positive_label=POSITIVE)
    assert float(tree.threshold[0]) == 0.5


def test_leaf_boxes_are_closed_disjoint_and_extend_to_infinity_at_the_edges():
    X = np.repeat([[0.0], [1.0]], 50, axis=0)
    y = np.repeat([POSITIVE, NEGATIVE], 50)
    tree = fit_pls(X, y, positive_label=POSITIVE, boundary='conservative')
    left, right = (leaf.box for leaf in tree.leaves)
    assert left == Box((-math.inf,), (0.0,))
    assert right == Box((float(np.nextafter(0.0, 1.0)),), (math.inf,))
    assert left.intersect(right) is None


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_same_data_give_the_same_tree_in_any_row_order(seed):
    rng = np.random.default_rng(seed)
    X = np.round(rng.random((400, 3)), 2)  # ties in values exercise the tie-breaking
    y = ((X[:, 0] > 0.4).astype(int) + (X[:, 1] > 0.7)).astype(np.int64)
    y[rng.random(400) < 0.05] = 2
    a = fit_pls(X, y, positive_label=0)
    b = fit_pls(X, y, positive_label=0)
    perm = rng.permutation(400)
    c = fit_pls(X[perm], y[perm], positive_label=0)
    for other in (b, c):
        np.testing.assert_array_equal(a.feature, other.feature)
        np.testing.assert_array_equal(a.threshold, other.threshold)
        np.testing.assert_array_equal(a.left, other.left)
        assert [leaf.box for leaf in a.leaves] == [leaf.box for leaf in other.leaves]
        assert [leaf.counts for leaf in a.leaves] == [leaf.counts for leaf in other.leaves]
    for la, lb in zip(a.leaves, b.leaves):
        np.testing.assert_array_equal(la.indices, lb.indices)


def test_ties_go_to_the_lowest_dimension():
    X = np.repeat([[0.0, 0.0], [1.0, 1.0]], 40, axis=0)  # both dimensions separate equally
    y = np.repeat([0, 1], 40)
    assert fit_pls(X, y).feature[0] == 0


@pytest.mark.parametrize('n_classes', [2, 3])
def test_pure_label_noise_is_not_split(n_classes):
    rng = np.random.default_rng(7)
    X = rng.random((2000, 3))
    y = rng.integers(0, n_classes, 2000)
    assert fit_pls(X, y).n_leaves == 1


def test_false_split_rate_on_noise_data_sets_is_about_zero():
    splits = 0
    for seed in range(200):
        rng = np.random.default_rng(seed)
        X = rng.random((100, 2))
        y = rng.integers(0, 3 if seed % 2 else 2, 100)
        splits += fit_pls(X, y).n_leaves > 1
    assert splits <= 2  # Bonferroni bounds the rate by alpha = 0.05; observed: 0


def test_uncorrected_confidence_factor_splits_noise_where_the_corrected_one_does_not():
    # Why the Bonferroni correction exists: t = 1.96 with data-directed cuts finds "structure".
    data = [(np.random.default_rng(s).random((100, 2)),
             np.random.default_rng(s + 1000).integers(0, 2, 100)) for s in range(100)]
    uncorrected = sum(fit_pls(X, y, t_alpha=1.96).n_leaves > 1 for X, y in data)
    corrected = sum(fit_pls(X, y).n_leaves > 1 for X, y in data)
    assert corrected == 0
    assert uncorrected >= 3


def _noisy_boundary() -> tuple[np.ndarray, np.ndarray]:
    """80 points, class 1 from x = 40 on, four labels flipped: several trial splits."""
    x = np.arange(80.0)
    y = (x >= 40).astype(np.int64)
    y[[22, 32, 67, 75]] ^= 1
    return x.reshape(-1, 1), y


def test_the_papers_ranking_erects_the_trial_split_of_largest_dissimilarity():
    X, y = _noisy_boundary()
    own = [dissimilarity(np.bincount(y[:i + 1], minlength=2), np.bincount(y[i + 1:], minlength=2),
                         1.0) for i in range(79)]
    paper = fit_pls(X, y, t_alpha=1.0, split_ranking='dissimilarity', max_depth=1)
    ours = fit_pls(X, y, t_alpha=1.0, max_depth=1)
    assert int(np.argmax(own)) == 39
    assert float(paper.threshold[0]) == 39.5  # the largest d, as the paper ranks
    assert float(ours.threshold[0]) == 21.5  # the null-error ranking chooses otherwise


def test_one_blocked_datum_is_split_off_with_a_fixed_t_but_not_with_the_corrected_one():
    # The paper's first partition: 40 moves, then one that did not move, at the largest x.
    X = np.arange(41.0).reshape(-1, 1)
    y = (X[:, 0] == 40).astype(np.int64)
    paper = fit_pls(X, y, positive_label=0, t_alpha=1.0, split_ranking='dissimilarity')
    assert paper.n_leaves == 2 and float(paper.threshold[0]) == 39.0  # conservative
    assert round(dissimilarity([40, 0], [0, 1], 1.0), 3) == 1.613
    assert fit_pls(X, y, positive_label=0).n_leaves == 1  # t = 2.24 for 2 comparisons


@pytest.mark.parametrize('dim', range(8))
def test_single_clean_boundary_in_one_of_eight_dimensions_is_found_within_one_data_gap(dim):
    rng = np.random.default_rng(100 + dim)
    X = rng.random((600, 8))
    cut = 0.37
    y = (X[:, dim] > cut).astype(np.int64)
    tree = fit_pls(X, y, positive_label=1)
    assert tree.n_leaves == 2
    assert tree.feature[0] == dim
    below = X[X[:, dim] <= cut, dim].max()
    above = X[X[:, dim] > cut, dim].min()
    assert below <= tree.threshold[0] < above


def test_min_samples_leaf_and_max_depth_bound_the_tree():
    rng = np.random.default_rng(3)
    X = rng.random((2000, 2))
    y = ((X[:, 0] * 10).astype(int) % 2).astype(np.int64)  # ten stripes
    assert fit_pls(X, y).n_leaves == 10
    assert fit_pls(X, y, max_depth=0).n_leaves == 1
    assert fit_pls(X, y, max_depth=2).depth <= 2
    assert min(leaf.n for leaf in fit_pls(X, y, min_samples_leaf=300).leaves) >= 300


def test_fit_within_a_box_keeps_leaves_inside_it():
    rng = np.random.default_rng(4)
    X = rng.uniform(2.0, 3.0, (500, 2))
    y = (X[:, 1] > 2.5).astype(np.int64)
    box = Box((2.0, 2.0), (3.0, 3.0))
    tree = fit_pls(X, y, box=box)
    assert all(box.contains_box(leaf.box) for leaf in tree.leaves)


def test_apply_agrees_with_leaf_boxes_and_leaf_for():
    rng = np.random.default_rng(5)
    X = rng.random((1000, 3))
    y = (X[:, 0] > 0.5).astype(np.int64) + (X[:, 2] > 0.3)
    tree = fit_pls(X, y)
    fresh = rng.random((200, 3))
    leaves = tree.apply(fresh)
    for point, k in zip(fresh, leaves):
        assert tree.leaves[k].box.contains(point)
        assert tree.leaf_for(point) is tree.leaves[k]


def test_dissimilarity_prefers_clean_separation_and_penalises_small_samples():
    t = 2.0
    assert dissimilarity([50, 0], [0, 50], t) > dissimilarity([5, 0], [0, 5], t)
    assert dissimilarity([25, 25], [25, 25], t) < 0
    assert dissimilarity([40, 10, 0], [10, 40, 0], t, n_classes=3) > 0


def test_bonferroni_t_grows_with_the_number_of_comparisons():
    assert bonferroni_t(0.05, 1) == pytest.approx(1.959964, abs=1e-5)
    assert bonferroni_t(0.05, 1000) > bonferroni_t(0.05, 10) > bonferroni_t(0.05, 1)


def test_empty_data_raises_invalid_data():
    with pytest.raises(InvalidDataError):
        fit_pls(np.zeros((0, 2)), np.zeros(0, dtype=np.int64))


@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_non_finite_data_raises_invalid_data(bad):
    X = np.zeros((3, 2))
    X[1, 1] = bad
    with pytest.raises(InvalidDataError):
        fit_pls(X, np.zeros(3, dtype=np.int64))


def test_mismatched_dimensions_raise_dimension_mismatch():
    with pytest.raises(DimensionMismatchError):
        fit_pls(np.zeros((3, 2)), np.zeros(4, dtype=np.int64))
    with pytest.raises(DimensionMismatchError):
        fit_pls(np.zeros((3, 2)), np.zeros(3, dtype=np.int64), box=Box.everything(3))
    tree = fit_pls(np.zeros((3, 2)), np.zeros(3, dtype=np.int64))
    with pytest.raises(DimensionMismatchError):
        tree.apply(np.zeros((2, 3)))
    with pytest.raises(DimensionMismatchError):
        tree.leaf_for((0.0,))


def test_non_integer_labels_and_bad_shapes_raise_invalid_data():
    with pytest.raises(InvalidDataError):
        fit_pls(np.zeros((3, 2)), np.array([0.5, 1.0, 0.0]))
    with pytest.raises(InvalidDataError):
        fit_pls(np.zeros(3), np.zeros(3, dtype=np.int64))
    with pytest.raises(InvalidDataError):
        fit_pls(np.zeros((3, 2)), np.zeros((3, 1), dtype=np.int64))


@pytest.mark.parametrize('kwargs', [
    {'boundary': 'optimistic'}, {'alpha': 0.0}, {'alpha': 1.5}, {'t_alpha': -1.0},
    {'t_alpha': math.nan}, {'min_samples_leaf': 0}, {'min_samples_leaf': 1.5},
    {'max_depth': -1}, {'max_depth': True}, {'positive_label': 'move_right'},
    {'split_ranking': 'null'},
])
def test_bad_parameters_raise_invalid_parameter(kwargs):
    with pytest.raises(InvalidParameterError):
        fit_pls(np.zeros((3, 2)), np.zeros(3, dtype=np.int64), **kwargs)


def test_hyperparameters_are_keyword_only():
    with pytest.raises(TypeError):
        fit_pls(np.zeros((3, 2)), np.zeros(3, dtype=np.int64), 1)  # type: ignore[misc]
