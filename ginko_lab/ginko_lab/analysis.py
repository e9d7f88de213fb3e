"""The statistics of the paper's experiment: is the misclassification rate decaying exponentially?

Section 5 of the paper reports that "the frequency of repartitioning, and hence misclassification
rate, appeared to be exponentially decreasing". Errors become rare as the robot learns, so the
counts are sparse: a least-squares fit (or its R^2) on per-window rates means nothing there.
This module instead

* counts events (misclassifications, repartitions) in windows that double in length,
  ``[0, 25), [25, 50), [50, 100), [100, 200), ...`` (:func:`doubling_edges`; the last window is
  cut at the run's end), so every window of a decaying process holds a similar share of events;
* pools several seeds by summing their counts per window (runs are cut to the shortest, so every
  window holds every seed);
* fits ``lambda(t) = a * exp(-b * t)`` (``t`` in steps) by Poisson maximum likelihood on the
  window counts, with each window's expected count the rate integrated over it times the number
  of seeds: ``mu_i = n * a * (exp(-b s_i) - exp(-b e_i)) / b``. For a fixed ``b`` the best ``a``
  is closed-form, so the fit maximises the profile log-likelihood of ``b`` (a grid over
  ``asinh``-spaced values, then golden-section refinement);
* gives a 95 % profile-likelihood interval for ``b`` (where twice the drop of the profile
  log-likelihood reaches 3.841, the chi-square quantile of 1 dof), which behaves far better on
  sparse counts than a Wald interval; an interval side the data cannot bound is infinite;
* tests against a constant rate (``b = 0``) by the likelihood ratio, ``2 * (l(b_hat) - l(0))``,
  whose p-value is the chi-square (1 dof) survival function ``erfc(sqrt(x / 2))``;
* tells how well the exponential *shape* fits: the Poisson deviance against one free rate per
  window, chi-square with (windows - 2) dof. A decay can be highly significant while the shape
  is rejected (e.g. a power-law-like fall: fast at first, then slow).

Pure Python and numpy (no scipy, no ROS).

>>> flags = [True] * 20 + [False] * 80 + [True] * 2 + [False] * 898
>>> w = window_counts(flags)
>>> w.start[:4], w.count[:4]
((0, 25, 50, 100), (20, 0, 0, 2))
>>> fit = fit_exponential_decay(w)
>>> fit.decay_rate > 0 and fit.p_value < 0.01
True
>>> round(chi2_sf_1dof(3.841458820694124), 6)
0.05
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Iterable, Optional, Sequence

import numpy as np

from ginko_learner.errors import InvalidDataError, InvalidParameterError

FIRST_WINDOW = 25
"""Length of the first window; each later window is twice as long as the one before."""
CHI2_1DOF_95 = 3.841458820694124
"""The 95 % quantile of the chi-square distribution with 1 degree of freedom."""
_GRID = 801
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def chi2_sf_1dof(x: float) -> float:
    """P(X > x) for X chi-square with 1 dof: P(|Z| > sqrt(x)) = erfc(sqrt(x / 2))."""
    if math.isnan(x):
        return math.nan
    if x <= 0.0:
        return 1.0
    return math.erfc(math.sqrt(x / 2.0))


def chi2_sf(x: float, dof: int) -> float:
    """P(X > x) for X chi-square with ``dof`` degrees of freedom (regularised upper gamma).

    >>> round(chi2_sf(11.0705, 5), 4)
    0.05
    """
    if isinstance(dof, bool) or not isinstance(dof, (int, np.integer)) or dof < 1:
        raise InvalidParameterError(f'dof must be an integer >= 1, got {dof!r}')
    if math.isnan(x):
        return math.nan
    if x <= 0.0:
        return 1.0
    if dof == 1:
        return chi2_sf_1dof(x)
    a, z = 0.5 * dof, 0.5 * x
    log_front = a * math.log(z) - z - math.lgamma(a)
    if z < a + 1.0:  # series of the lower gamma P(a, z)
        term = total = 1.0 / a
        n = a
        for _ in range(1000):
            n += 1.0
            term *= z / n
            total += term
            if abs(term) < abs(total) * 1e-15:
                break
        return max(0.0, 1.0 - math.exp(log_front) * total)
    # continued fraction of the upper gamma Q(a, z) (modified Lentz)
    tiny = 1e-300
    b = z + 1.0 - a
    c = 1.0 / tiny
    d = 1.0 / b
    h = d
    for i in range(1, 1000):
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = tiny if abs(d) < tiny else d
        c = b + an / c
        c = tiny if abs(c) < tiny else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return math.exp(log_front) * h


def doubling_edges(length: int, *, first: int = FIRST_WINDOW) -> tuple[int, ...]:
    """Window edges ``0, first, 2 first, 4 first, ...`` up to ``length`` (the last one cut).

    >>> doubling_edges(1000)
    (0, 25, 50, 100, 200, 400, 800, 1000)
    """
    if isinstance(length, bool) or not isinstance(length, (int, np.integer)) or length < 0:
        raise InvalidParameterError(f'length must be an integer >= 0, got {length!r}')
    if isinstance(first, bool) or not isinstance(first, (int, np.integer)) or first < 1:
        raise InvalidParameterError(f'first must be an integer >= 1, got {first!r}')
    edges = [0]
    end = int(first)
    while end < length:
        edges.append(end)
        end *= 2
    if length > 0:
        edges.append(int(length))
    return tuple(edges)


@dataclass(frozen=True)
class WindowCounts:
    """Event counts of ``series`` pooled runs in the windows ``[start[i], end[i])`` (steps)."""

    start: tuple[int, ...]
    end: tuple[int, ...]
    count: tuple[int, ...]
    series: int = 1
    """How many runs (seeds) were summed into each count."""

    def __post_init__(self) -> None:
        n = len(self.start)
        if len(self.end) != n or len(self.count) != n:
            raise InvalidDataError('start, end and count must have the same length')
        if any(e <= s for s, e in zip(self.start, self.end)):
            raise InvalidDataError('every window must have end > start')
        if any(c < 0 for c in self.count) or self.series < 1:
            raise InvalidDataError('counts must be >= 0 and series >= 1')

    @property
    def exposure(self) -> tuple[int, ...]:
        """Steps observed in each window, over all pooled runs."""
        return tuple((e - s) * self.series for s, e in zip(self.start, self.end))

    @property
    def rate(self) -> tuple[float, ...]:
        """Events per step in each window."""
        return tuple(c / x for c, x in zip(self.count, self.exposure))

    @property
    def total(self) -> int:
        """Events in all windows."""
        return int(sum(self.count))

    @property
    def length(self) -> int:
        """Steps per run covered by the windows."""
        return self.end[-1] if self.end else 0


def _flags(values: Iterable[bool]) -> np.ndarray:
    arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values)
    if arr.ndim != 1:
        raise InvalidDataError(f'event flags must be one-dimensional, got shape {arr.shape}')
    return arr.astype(bool)


def window_counts(flags: Iterable[bool], *, first: int = FIRST_WINDOW,
                  length: Optional[int] = None) -> WindowCounts:
    """Events (True flags, one per step) of one run in doubling windows.

    Args:
        flags: one flag per step, e.g. ``[o.misclassified for o in observations]``.
        first: length of the first window.
        length: count only the first ``length`` steps (default: all).
    """
    arr = _flags(flags)
    n = arr.size if length is None else int(length)
    if n > arr.size or n < 0:
        raise InvalidParameterError(f'length {length} is outside the run of {arr.size} steps')
    edges = doubling_edges(n, first=first)
    cum = np.concatenate([[0], np.cumsum(arr[:n], dtype=np.int64)])
    starts = edges[:-1]
    ends = edges[1:]
    counts = tuple(int(cum[e] - cum[s]) for s, e in zip(starts, ends))
    return WindowCounts(tuple(starts), tuple(ends), counts, 1)


def pooled_window_counts(runs: Sequence[Iterable[bool]], *,
                         first: int = FIRST_WINDOW) -> WindowCounts:
    """Doubling-window counts summed over runs (seeds), each cut to the shortest run."""
    arrays = [_flags(r) for r in runs]
    if not arrays:
        raise InvalidDataError('pooling needs at least one run')
    n = min(a.size for a in arrays)
    parts = [window_counts(a, first=first, length=n) for a in arrays]
    counts = tuple(int(sum(p.count[i] for p in parts)) for i in range(len(parts[0].count)))
    return WindowCounts(parts[0].start, parts[0].end, counts, len(arrays))


def _log_integral(b: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """log of the integral of exp(-b t) over [start, end), for arrays of b (rows) and windows.

    Stable for every b: ``-b s + log(L) + log((1 - exp(-x)) / x)`` with ``x = b L``.
    """
    b = np.asarray(b, dtype=float)[:, None]
    s = np.asarray(start, dtype=float)[None, :]
    length = (np.asarray(end, dtype=float) - np.asarray(start, dtype=float))[None, :]
    x = b * length
    out = np.empty(np.broadcast(x, s).shape)
    small = np.abs(x) < 1e-6
    pos = (x >= 1e-6)
    neg = (x <= -1e-6)
    xs = np.broadcast_to(x, out.shape)
    # log((1 - e^-x) / x) ~ -x/2 + x^2/24 near 0
    out[small] = (-xs[small] / 2.0 + xs[small] ** 2 / 24.0)
    out[pos] = np.log(-np.expm1(-xs[pos])) - np.log(xs[pos])
    out[neg] = -xs[neg] + np.log1p(-np.exp(xs[neg])) - np.log(-xs[neg])
    return out - b * s + np.log(length)


def _profile(b: np.ndarray, windows: WindowCounts) -> tuple[np.ndarray, np.ndarray]:
    """Profile log-likelihood of b (a maximised out) and the best log a, for an array of b."""
    k = np.asarray(windows.count, dtype=float)
    lw = _log_integral(b, np.asarray(windows.start), np.asarray(windows.end))
    lw = lw + math.log(windows.series)
    m = lw.max(axis=1, keepdims=True)
    log_sum = (m + np.log(np.exp(lw - m).sum(axis=1, keepdims=True)))[:, 0]
    total = k.sum()
    if total == 0:
        return np.zeros(b.shape), np.full(b.shape, -math.inf)
    log_a = math.log(total) - log_sum
    # sum k log mu - sum mu, with mu = a w: sum k (log a + log w) - K
    ll = (k[None, :] * lw).sum(axis=1) + total * log_a - total
    ll = ll - sum(math.lgamma(c + 1.0) for c in k)
    return ll, log_a


@dataclass(frozen=True)
class DecayFit:
    """A Poisson maximum-likelihood fit of ``lambda(t) = rate0 * exp(-decay_rate * t)``.

    Infinite ``decay_rate`` or interval bounds mean the data cannot bound them (e.g. every event
    in the first window); NaN means no events at all.
    """

    rate0: float
    """Fitted rate at step 0 (events per step)."""
    decay_rate: float
    """``b``, per step; > 0 is a decay."""
    ci95: tuple[float, float]
    """95 % profile-likelihood interval of ``b``."""
    lr_statistic: float
    """Likelihood-ratio statistic against a constant rate."""
    p_value: float
    """p-value of the likelihood-ratio test against a constant rate (chi-square, 1 dof)."""
    constant_rate: float
    """Maximum-likelihood constant rate (events per step)."""
    log_likelihood: float
    events: int
    series: int
    deviance: float = math.nan
    """Poisson deviance G^2 of the fit against the saturated model (one rate per window)."""
    deviance_dof: int = 0
    """Windows minus the two fitted parameters."""

    @property
    def deviance_p_value(self) -> float:
        """Goodness of fit of the exponential shape: small means the windows disagree with it."""
        if self.deviance_dof < 1 or math.isnan(self.deviance):
            return math.nan
        return chi2_sf(self.deviance, self.deviance_dof)

    @property
    def half_life(self) -> float:
        """Steps in which the fitted rate halves (inf without decay)."""
        if not self.decay_rate > 0:
            return math.inf
        return math.log(2.0) / self.decay_rate

    def rate(self, t: Sequence[float] | float) -> np.ndarray:
        """The fitted rate at steps ``t``."""
        tt = np.asarray(t, dtype=float)
        if not math.isfinite(self.decay_rate):
            return np.where(tt <= 0, self.rate0, 0.0) if self.decay_rate > 0 else tt * math.nan
        return self.rate0 * np.exp(-self.decay_rate * tt)

    def expected_counts(self, windows: WindowCounts) -> np.ndarray:
        """The fitted expected count of every window."""
        if not math.isfinite(self.decay_rate):
            return np.full(len(windows.count), math.nan)
        lw = _log_integral(np.array([self.decay_rate]), np.asarray(windows.start),
                           np.asarray(windows.end))[0]
        return self.rate0 * windows.series * np.exp(lw)


def _golden(f: Callable[[float], float], lo: float, hi: float, iterations: int = 80) -> float:
    """Maximiser of a unimodal f on [lo, hi]."""
    a, b = lo, hi
    c = b - _GOLDEN * (b - a)
    d = a + _GOLDEN * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - _GOLDEN * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _GOLDEN * (b - a)
            fd = f(d)
    return 0.5 * (a + b)


def _bisect(f: Callable[[float], float], lo: float, hi: float, iterations: int = 100) -> float:
    """A root of f between lo and hi (f(lo), f(hi) of opposite signs)."""
    flo = f(lo)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def fit_exponential_decay(windows: WindowCounts) -> DecayFit:
    """Fit ``a * exp(-b t)`` to window counts by Poisson maximum likelihood (module docstring).

    The search covers ``b`` from ``-40 / length`` (a rate growing e^40-fold over the run) to
    ``40 / first window end`` (a rate falling e^40-fold within the first window); a maximum at
    the edge of that range is reported as an infinite ``b``.
    """
    if not windows.count:
        raise InvalidDataError('no windows to fit')
    total = windows.total
    exposure = float(sum(windows.exposure))
    constant = total / exposure
    if total == 0:
        return DecayFit(0.0, math.nan, (math.nan, math.nan), 0.0, 1.0, 0.0, 0.0, 0,
                        windows.series)
    length = float(windows.length)
    scale = 1.0 / length
    b_hi = 40.0 / float(windows.end[0])
    z = np.linspace(-math.asinh(40.0), math.asinh(b_hi / scale), _GRID)
    grid = scale * np.sinh(z)

    def ll(b: float) -> float:
        return float(_profile(np.array([b]), windows)[0][0])

    values, _ = _profile(grid, windows)
    j = int(np.argmax(values))
    ll0 = ll(0.0)
    if j == _GRID - 1 or j == 0:
        b_hat = math.inf if j == _GRID - 1 else -math.inf
        ll_hat = float(values[j])
    else:
        zj = _golden(lambda zz: ll(scale * math.sinh(zz)), z[j - 1], z[j + 1])
        b_hat = scale * math.sinh(zj)
        ll_hat = ll(b_hat)
        if ll_hat < float(values[j]):  # not unimodal in the bracket: keep the grid's best
            b_hat, ll_hat = float(grid[j]), float(values[j])
    lr = max(2.0 * (ll_hat - ll0), 0.0)
    # 95 % profile interval: where 2 (l_hat - l(b)) = 3.841
    cut = ll_hat - CHI2_1DOF_95 / 2.0

    def g(zz: float) -> float:
        return ll(scale * math.sinh(zz)) - cut

    below = values < cut
    if math.isfinite(b_hat):
        z_hat = math.asinh(b_hat / scale)
        left = np.flatnonzero(below & (z < z_hat))
        right = np.flatnonzero(below & (z > z_hat))
        lo = (scale * math.sinh(_bisect(g, z[left[-1]], z_hat)) if left.size else -math.inf)
        hi = (scale * math.sinh(_bisect(g, z_hat, z[right[0]])) if right.size else math.inf)
    elif b_hat > 0:
        left = np.flatnonzero(below)
        lo = (scale * math.sinh(_bisect(g, z[left[-1]], z[-1])) if left.size else -math.inf)
        hi = math.inf
    else:
        right = np.flatnonzero(below)
        lo = -math.inf
        hi = (scale * math.sinh(_bisect(g, z[0], z[right[0]])) if right.size else math.inf)
    if math.isfinite(b_hat):
        _, log_a = _profile(np.array([b_hat]), windows)
        rate0 = float(math.exp(log_a[0]))
    else:
        first = windows.count[0] / windows.exposure[0]
        rate0 = math.inf if b_hat > 0 else first
    fit = DecayFit(rate0, b_hat, (lo, hi), lr, chi2_sf_1dof(lr), constant, ll_hat, total,
                   windows.series)
    if math.isfinite(b_hat):
        k = np.asarray(windows.count, dtype=float)
        mu = fit.expected_counts(windows)
        with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
            logs = np.log(np.where(k > 0, k, 1.0) / mu)
            terms = np.where(k > 0, k * logs, 0.0) - (k - mu)
        fit = replace(fit, deviance=float(2.0 * terms.sum()), deviance_dof=len(k) - 2)
    return fit


@dataclass(frozen=True)
class RateAnalysis:
    """One kind of event (misclassification or repartition) over pooled runs."""

    windows: WindowCounts
    fit: DecayFit
    first_steps: int
    """Length of the early window (1,000 steps, or a quarter of a shorter run)."""
    first_rate: float
    """Pooled rate over the first ``first_steps`` steps of every run."""
    last_steps: int
    """Length of the late window (5,000 steps, or a quarter of a shorter run)."""
    last_rate: float
    """Pooled rate over the last ``last_steps`` steps of every run."""
    per_run: tuple[tuple[float, float], ...]
    """(first_rate, last_rate) of each run."""

    @property
    def fall(self) -> float:
        """How many times lower the late rate is than the early one (inf if it reached 0)."""
        if self.last_rate == 0:
            return math.inf if self.first_rate > 0 else math.nan
        return self.first_rate / self.last_rate


def early_late_steps(length: int, *, first: int = 1000, last: int = 5000) -> tuple[int, int]:
    """The early and late window lengths: ``first`` and ``last``, or a quarter of the run each."""
    quarter = max(length // 4, 1)
    return min(first, quarter), min(last, quarter)


def analyse_rate(runs: Sequence[Iterable[bool]], *, first_window: int = FIRST_WINDOW,
                 first: int = 1000, last: int = 5000) -> RateAnalysis:
    """Pooled windows, decay fit and early/late rates of events over runs (one flag per step).

    Runs are cut to the shortest one, so every statistic has every seed.
    """
    arrays = [_flags(r) for r in runs]
    if not arrays or min(a.size for a in arrays) == 0:
        raise InvalidDataError('analysis needs at least one run with at least one step')
    n = min(a.size for a in arrays)
    arrays = [a[:n] for a in arrays]
    windows = pooled_window_counts(arrays, first=first_window)
    fit = fit_exponential_decay(windows)
    n_first, n_last = early_late_steps(n, first=first, last=last)
    per_run = tuple((float(a[:n_first].mean()), float(a[n - n_last:].mean())) for a in arrays)
    first_rate = float(sum(a[:n_first].sum() for a in arrays)) / (n_first * len(arrays))
    last_rate = float(sum(a[n - n_last:].sum() for a in arrays)) / (n_last * len(arrays))
    return RateAnalysis(windows, fit, n_first, first_rate, n_last, last_rate, per_run)


def event_flags(observations: Iterable[object], kind: str = 'misclassified') -> np.ndarray:
    """One flag per Observation: ``'misclassified'`` or ``'repartitioned'``."""
    if kind not in ('misclassified', 'repartitioned'):
        raise InvalidParameterError(
            f"kind must be 'misclassified' or 'repartitioned', got {kind!r}")
    return np.fromiter((bool(getattr(o, kind)) for o in observations), dtype=bool)


@dataclass(frozen=True)
class RegionGrowth:
    """Characteristic regions per action over a run: sampled counts and whether they grew."""

    actions: tuple[str, ...]
    steps: tuple[int, ...]
    """Experiences learned at each sample."""
    counts: tuple[tuple[int, ...], ...]
    """counts[i][j]: regions of ``actions[j]`` after ``steps[i]`` experiences."""

    @property
    def initial(self) -> int:
        return int(sum(self.counts[0])) if self.counts else 0

    @property
    def final(self) -> int:
        return int(sum(self.counts[-1])) if self.counts else 0

    @property
    def grew(self) -> bool:
        """Whether the total number of regions grew over the run."""
        return self.final > self.initial


def region_growth(actions: Sequence[str], counts: np.ndarray,
                  samples: int = 200) -> RegionGrowth:
    """Sample an (steps + 1, actions) array of region counts (row k: after k experiences).

    Samples are spread evenly in log steps (and include the start and the end), as most change
    happens early.
    """
    arr = np.asarray(counts)
    if arr.ndim != 2 or arr.shape[1] != len(actions) or arr.shape[0] == 0:
        raise InvalidDataError(
            f'counts must have shape (steps + 1, {len(actions)}), got {arr.shape}')
    n = arr.shape[0] - 1
    if n == 0:
        idx = np.array([0])
    else:
        idx = np.unique(np.concatenate([[0], np.round(np.geomspace(1, n, samples)), [n]])
                        .astype(np.int64))
    return RegionGrowth(tuple(actions), tuple(int(i) for i in idx),
                        tuple(tuple(int(v) for v in arr[i]) for i in idx))


__all__ = ['CHI2_1DOF_95', 'FIRST_WINDOW', 'DecayFit', 'RateAnalysis', 'RegionGrowth',
           'WindowCounts', 'analyse_rate', 'chi2_sf', 'chi2_sf_1dof', 'doubling_edges',
           'early_late_steps', 'event_flags', 'fit_exponential_decay',
           'pooled_window_counts', 'region_growth', 'window_counts']
