#!/usr/bin/env python3
"""GINKO's PLS against scikit-learn's DecisionTreeClassifier, and incremental update cost.

Issues 3 and 9: the same synthetic data (three class boxes plus 5 % label noise; N = 20,000 and
200,000; D = 2, 4, 8) through both learners in one run: fit time (median of repeats,
``time.perf_counter``), their ratio, leaves and held-out accuracy (on fresh data with the same
noise, so 0.95 is the ceiling). A second table shows what one experience costs a
:class:`RegionMemory` with incremental repartitioning as experiences accumulate, beside one
complete refit of all the data. The last line is one JSON object; its headline is N = 20,000,
D = 4: ``ratio`` (our fit time over scikit-learn's) and ``accuracy_delta`` (ours minus theirs).

Usage: ``python bench/pls_vs_sklearn.py [--quick]`` (``--quick`` skips N = 200,000).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from typing import Callable

import numpy as np
from sklearn.tree import DecisionTreeClassifier

from ginko_learner.memory import RegionMemory
from ginko_learner.pls import fit_pls

NOISE = 0.05
CLASSES = 3


def make_data(n: int, dim: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Uniform points in [0, 1]^D; class 1 and 2 boxes on a class-0 background; label noise."""
    X = rng.random((n, dim))
    other = 2 if dim >= 4 else 1
    y = np.zeros(n, dtype=np.int64)
    y[(X[:, 0] < 0.3) & (X[:, 1] > 0.4)] = 1
    y[(X[:, 0] > 0.6) & (X[:, other] < 0.5)] = 2
    flip = rng.random(n) < NOISE
    y[flip] = (y[flip] + rng.integers(1, CLASSES, int(flip.sum()))) % CLASSES
    return X, y


def timed(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    """Median wall time of ``repeats`` calls and the last result."""
    times = []
    result = None
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def fit_table(sizes: list[int], dims: list[int], seed: int) -> list[dict]:
    rows = []
    for n in sizes:
        repeats = 5 if n <= 20_000 else 1
        for dim in dims:
            rng = np.random.default_rng(seed + n + dim)
            X, y = make_data(n, dim, rng)
            X_test, y_test = make_data(n // 4, dim, rng)
            ours_s, tree = timed(lambda X=X, y=y: fit_pls(X, y, positive_label=0), repeats)
            theirs_s, sk = timed(
                lambda X=X, y=y: DecisionTreeClassifier(random_state=0).fit(X, y), repeats)
            rows.append({
                'n': n, 'd': dim, 'pls_fit_s': ours_s, 'sklearn_fit_s': theirs_s,
                'ratio': ours_s / theirs_s,
                'pls_leaves': tree.n_leaves, 'sklearn_leaves': int(sk.get_n_leaves()),
                'pls_accuracy': float(np.mean(tree.predict(X_test) == y_test)),
                'sklearn_accuracy': float(np.mean(sk.predict(X_test) == y_test)),
            })
            r = rows[-1]
            print(f"{n:>8} {dim:>2} {1e3 * r['pls_fit_s']:>10.1f}"
                  f" {1e3 * r['sklearn_fit_s']:>12.1f} {r['ratio']:>6.2f}"
                  f" {r['pls_leaves']:>7} {r['sklearn_leaves']:>8}"
                  f" {r['pls_accuracy']:>8.4f} {r['sklearn_accuracy']:>8.4f}", flush=True)
    return rows


def world_steps(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Experiences of 'move_right' in the default world: blocked (0, 0) left of the obstacles."""
    before = rng.uniform(0.0, 10.0, (n, 2))
    x, y = before[:, 0], before[:, 1]
    blocked = (((x > 2.55) & (x < 4.25) & (y < 6.25)) | ((x > 5.55) & (x < 7.25) & (y > 3.75))
               | (x > 9.55))
    change = np.where(blocked[:, None], 0.0, np.array([[0.2, 0.0]]))
    noisy = rng.random(n) < 0.02  # wheel slip and bumps: the odd surprising behaviour
    surprises = np.array([[0.0, 0.2], [0.0, 0.0], [0.2, 0.0]])
    change[noisy] = surprises[rng.integers(0, 3, int(noisy.sum()))]
    return before, before + change


def incremental_table(sizes: list[int], seed: int, steps: int = 2000) -> list[dict]:
    rows = []
    for n in sizes:
        rng = np.random.default_rng(seed + n)
        before, after = world_steps(n + steps, rng)
        memory = RegionMemory(('x', 'y'), {'move_right': (1, 0)}, repartitioning='incremental',
                              consistency='passive', passive_interval=n)
        memory.observe_many(before[:n], 'move_right', after[:n])  # learns once, at step n
        complete_s, _ = timed(lambda m=memory: m.repartition(repartitioning='complete',
                                                             all_regions=True), 3)
        memory.configure(consistency='active')
        regions = memory.n_regions()
        step_times, refit_times, refit_sizes = [], [], []
        for b, a in zip(before[n:], after[n:]):
            region = memory.classify('move_right', b)
            start = time.perf_counter()
            obs = memory.observe(b, 'move_right', a)
            elapsed = time.perf_counter() - start
            step_times.append(elapsed)
            if obs.repartitioned:
                refit_times.append(elapsed)
                refit_sizes.append(region.data_count + 1)
        rows.append({
            'experiences': n, 'regions': regions,
            'step_mean_us': 1e6 * statistics.fmean(step_times),
            'step_median_us': 1e6 * statistics.median(step_times),
            'repartitions': len(refit_times),
            'repartition_mean_ms': 1e3 * statistics.fmean(refit_times) if refit_times else 0.0,
            'repartitioned_region_mean_data': (statistics.fmean(refit_sizes)
                                               if refit_sizes else 0.0),
            'complete_refit_ms': 1e3 * complete_s,
        })
        r = rows[-1]
        print(f"{n:>11} {r['regions']:>7} {r['step_median_us']:>10.1f} {r['step_mean_us']:>9.1f}"
              f" {r['repartitions']:>6} {r['repartitioned_region_mean_data']:>11.0f}"
              f" {r['repartition_mean_ms']:>11.2f} {r['complete_refit_ms']:>12.2f}", flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='skip N = 200,000')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    sizes = [20_000] if args.quick else [20_000, 200_000]
    print('PLS fit vs scikit-learn DecisionTreeClassifier (3 classes, 5 % label noise;'
          ' times are medians; accuracy on held-out noisy data, ceiling 0.95)')
    print(f"{'N':>8} {'D':>2} {'PLS ms':>10} {'sklearn ms':>12} {'ratio':>6} {'leaves':>7}"
          f" {'sk leaves':>8} {'PLS acc':>8} {'sk acc':>8}")
    fits = fit_table(sizes, [2, 4, 8], args.seed)
    print()
    print('RegionMemory, incremental + active: cost of one experience after N experiences'
          ' (2 % surprising behaviours), vs one complete refit of all N')
    print(f"{'experiences':>11} {'regions':>7} {'median us':>10} {'mean us':>9} {'refits':>6}"
          f" {'refit data':>11} {'refit ms':>11} {'complete ms':>12}")
    incremental = incremental_table([1_000, 5_000, 20_000, 100_000], args.seed)
    head = next(r for r in fits if r['n'] == 20_000 and r['d'] == 4)
    summary = {
        'ratio': head['ratio'],
        'accuracy_delta': head['pls_accuracy'] - head['sklearn_accuracy'],
        'n': head['n'], 'd': head['d'], 'classes': CLASSES,
        'pls_fit_s': head['pls_fit_s'], 'sklearn_fit_s': head['sklearn_fit_s'],
        'pls_accuracy': head['pls_accuracy'], 'sklearn_accuracy': head['sklearn_accuracy'],
        'pls_leaves': head['pls_leaves'], 'sklearn_leaves': head['sklearn_leaves'],
        'fits': fits, 'incremental': incremental,
    }
    print(json.dumps(summary))
    return 0


if __name__ == '__main__':
    sys.exit(main())
