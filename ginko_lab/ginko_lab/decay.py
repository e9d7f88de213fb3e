"""How the misclassification rate falls, judged as a statistician would.

The paper (section 5) says the frequency of repartitioning, "and hence misclassification rate,
appeared to be exponentially decreasing". :mod:`analysis` fits one exponential by Poisson
maximum likelihood; that alone reads as confirmation even when the data disagree with it: the
window counts of real runs vary far more than a Poisson count would (the robot's errors come in
bursts, when it meets a new obstacle face), and the exponential's own goodness of fit rejects
its shape. This module (ours, not the paper's) asks the questions a statistician would:

* **Overdispersion.** ``dispersion`` is the Pearson ``X^2 / (W - 2)`` of the pooled window
  counts around the exponential fit; with several seeds, ``dispersion_seeds`` is the model-free
  *pure error*: how much the seeds' counts in the same window vary, relative to their mean
  (``sum (k_ws - mean_w)^2 / mean_w`` over ``W (S - 1)`` degrees of freedom; 1 for Poisson).
* **Is there a decay?** ``p_value_quasi``: the quasi-Poisson test of ``b = 0`` on the pooled
  counts, the likelihood-ratio statistic divided by ``dispersion`` and referred to F(1, W - 2);
  ``p_value_seeds``: a seed-level test, a two-sided one-sample t-test of the seeds' own fitted
  decay rates (each seed an independent replicate, so between-seed variation is the error).
* **Is it one exponential?** ``shape_p_value``: with seeds, a lack-of-fit F test (the
  exponential's Pearson ``X^2 / (W - 2)`` over the pure error, F(W - 2, W (S - 1))), which
  separates a wrong shape from overdispersion; with one run, the Poisson deviance on W - 2 dof.
* **Which shape then?** :func:`fit_shape` fits a constant, one exponential, a power law
  ``a (1 + t / c)^-k`` and a two-phase exponential ``a (w e^(-b1 t) + (1 - w) e^(-b2 t))`` by
  Poisson maximum likelihood on the same windows; they are compared by QAIC
  (``-2 log L / c_hat + 2 p``, ``c_hat`` the pure-error dispersion when there are seeds, else the
  two-phase model's Pearson dispersion, at least 1), which is AIC with overdispersion accounted
  for. ``best_shape`` is the lowest QAIC.

Window counts come from :func:`analysis.window_counts` (doubling windows). Pure numpy and scipy.

>>> import numpy as np
>>> rng = np.random.default_rng(1)
>>> runs = [rng.random(20000) < 0.05 * np.exp(-3e-4 * np.arange(20000)) for _ in range(5)]
>>> verdict = judge_decay(runs)
>>> verdict.p_value_quasi < 0.01 and verdict.p_value_seeds < 0.01
True
>>> verdict.best_shape
'exponential'
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping, Optional, Sequence

import numpy as np
from scipy import optimize, special, stats

from ginko_lab.analysis import (FIRST_WINDOW, WindowCounts, _flags, fit_exponential_decay,
                                    pooled_window_counts, window_counts)
from ginko_learner.errors import InvalidDataError, InvalidParameterError

SHAPES: tuple[str, ...] = ('constant', 'exponential', 'power_law', 'two_phase')
"""The rate shapes compared, simplest first (a tie in QAIC goes to the simpler one)."""
N_PARAMETERS = {'constant': 1, 'exponential': 2, 'power_law': 3, 'two_phase': 4}
RATE_RESOLUTION = 1e-9
"""Decay rates (per step) below this are the fit's numerical zero (over 20,000 steps a factor
of 1.00002 in the rate)."""


@dataclass(frozen=True)
class ShapeFit:
    """A Poisson maximum-likelihood fit of one rate shape to window counts."""

    shape: str
    parameters: Mapping[str, float]
    """The shape's parameters (rates per step; ``c`` and ``k`` of the power law, ``w`` ...)."""
    log_likelihood: float
    expected: tuple[float, ...]
    """Fitted expected count of every window (all pooled runs)."""
    deviance: float
    """Poisson deviance against one free rate per window."""
    pearson: float
    """Pearson ``sum (k - mu)^2 / mu`` over the windows."""

    @property
    def n_parameters(self) -> int:
        """Free parameters of the shape."""
        return N_PARAMETERS[self.shape]

    @property
    def aic(self) -> float:
        """Akaike's criterion (Poisson likelihood)."""
        return -2.0 * self.log_likelihood + 2.0 * self.n_parameters

    def qaic(self, c_hat: float) -> float:
        """AIC with the log-likelihood divided by the dispersion ``c_hat``."""
        return -2.0 * self.log_likelihood / c_hat + 2.0 * self.n_parameters


def _log_exp_integral(b: float, s: np.ndarray, e: np.ndarray) -> np.ndarray:
    """log of the integral of exp(-b t) over each [s, e)."""
    length = e - s
    x = b * length
    if abs(b) * float(length.max()) < 1e-8:
        core = -x / 2.0
    elif b > 0:
        core = np.log(-np.expm1(-x)) - np.log(x)
    else:
        core = -x + np.log(np.expm1(-x)) - np.log(-x)
    return core - b * s + np.log(length)


def _log_power_integral(c: float, k: float, s: np.ndarray, e: np.ndarray) -> np.ndarray:
    """log of the integral of (1 + t / c)^-k over each [s, e)."""
    m = 1.0 - k
    ls = np.log1p(s / c)
    delta = np.log1p(e / c) - ls
    y = m * delta
    if abs(m) < 1e-10:
        core = np.log(delta)
    else:
        with np.errstate(over='ignore'):
            core = np.where(np.abs(y) < 1e-8, np.log(delta) + y / 2.0,
                            np.log(np.abs(np.expm1(y))) - math.log(abs(m)))
    return math.log(c) + m * ls + core


def _two_phase_weights(w: float, b1: float, b2: float, s: np.ndarray,
                       e: np.ndarray) -> np.ndarray:
    return (w * np.exp(_log_exp_integral(b1, s, e))
            + (1.0 - w) * np.exp(_log_exp_integral(b2, s, e)))


def _profile(counts: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    """(log-likelihood, best scale a) for expected counts ``a * weights`` (a profiled out)."""
    total = float(counts.sum())
    wsum = float(weights.sum())
    if not (wsum > 0 and math.isfinite(wsum)) or np.any(weights <= 0):
        return -math.inf, math.nan
    a = total / wsum
    mu = a * weights
    ll = float(np.sum(special.xlogy(counts, mu)) - total - np.sum(special.gammaln(counts + 1)))
    return ll, a


def _shape_weights(shape: str, theta: Sequence[float] | np.ndarray, s: np.ndarray,
                   e: np.ndarray) -> tuple[np.ndarray, dict[str, float]]:
    """Per-window integrals of the shape at unit scale, and its named parameters."""
    if shape == 'constant':
        return e - s, {}
    if shape == 'exponential':
        b = float(theta[0])
        return np.exp(_log_exp_integral(b, s, e)), {'b': b}
    if shape == 'power_law':
        c, k = math.exp(theta[0]), float(theta[1])
        return np.exp(_log_power_integral(c, k, s, e)), {'c': c, 'k': k}
    if shape == 'two_phase':
        w = float(special.expit(theta[0]))
        b1 = math.exp(theta[1])
        b2 = b1 + math.exp(theta[2])
        return _two_phase_weights(w, b1, b2, s, e), {'w': w, 'b_fast': b2, 'b_slow': b1}
    raise InvalidParameterError(f'shape must be one of {SHAPES}; got {shape!r}')


def _grid(shape: str, length: float, b_exp: float) -> list[list[float]]:
    """Starting points of the search: a coarse grid over the shape's parameters."""
    scale = 1.0 / length
    if shape == 'power_law':
        return [[math.log(c), k] for c in np.geomspace(0.5, 10.0 * length, 24)
                for k in np.linspace(-1.0, 4.0, 21)]
    b0 = b_exp if math.isfinite(b_exp) and b_exp > 0 else 3.0 * scale
    slows = np.geomspace(scale / 30.0, max(30.0 * b0, scale), 10)
    return [[logit, math.log(slow), math.log(slow * (ratio - 1.0))]
            for logit in np.linspace(-4.0, 4.0, 9) for slow in slows
            for ratio in (1.5, 3.0, 10.0, 30.0, 100.0, 1000.0)]


def fit_shape(windows: WindowCounts, shape: str, *, starts: int = 3,
              max_iterations: int = 1500) -> ShapeFit:
    """Fit one of :data:`SHAPES` to window counts by Poisson maximum likelihood.

    The scale is profiled out (closed form); the other parameters are searched from several
    starts (Nelder-Mead, on logs where they must be positive). The exponential reuses
    :func:`analysis.fit_exponential_decay`. A nested shape's optimum is kept when the search of
    a larger one ends below it, so the likelihood never falls as parameters are added.

    Args:
        windows: the event counts.
        shape: one of :data:`SHAPES`.
        starts: how many of the best grid points are refined.
        max_iterations: most Nelder-Mead iterations per refinement.
    """
    if shape not in SHAPES:
        raise InvalidParameterError(f'shape must be one of {SHAPES}; got {shape!r}')
    counts = np.asarray(windows.count, dtype=float)
    if counts.size == 0:
        raise InvalidDataError('no windows to fit')
    s = np.asarray(windows.start, dtype=float)
    e = np.asarray(windows.end, dtype=float)
    series = float(windows.series)
    if counts.sum() == 0:
        raise InvalidDataError('no events to fit a rate shape to')

    def objective(theta: Sequence[float]) -> float:
        try:
            with np.errstate(all='ignore'):
                weights, _ = _shape_weights(shape, theta, s, e)
                ll, _ = _profile(counts, series * weights)
        except (ValueError, OverflowError, FloatingPointError):
            return math.inf
        return -ll if math.isfinite(ll) else math.inf

    exp_fit = fit_exponential_decay(windows)
    b_exp = exp_fit.decay_rate
    if shape == 'constant':
        best = np.array([])
    elif shape == 'exponential':
        if not math.isfinite(b_exp):
            raise InvalidDataError('the exponential has no finite maximum on these counts')
        best = np.array([b_exp])
    else:
        grid = _grid(shape, float(e[-1]), b_exp)
        values = [objective(theta) for theta in grid]
        best, best_value = None, math.inf
        for i in np.argsort(values, kind='stable')[:max(int(starts), 1)]:
            if not math.isfinite(values[i]):
                break
            res = optimize.minimize(objective, grid[i], method='Nelder-Mead',
                                    options={'xatol': 1e-8, 'fatol': 1e-10,
                                             'maxiter': int(max_iterations)})
            if res.fun < best_value:
                best, best_value = res.x, float(res.fun)
        if best is None:
            raise InvalidDataError(f'the {shape} shape could not be fitted to these counts')
    assert best is not None  # fitted above, or raised
    weights, params = _shape_weights(shape, best, s, e)
    ll, a = _profile(counts, series * weights)
    fit = _shape_fit(shape, {'a': a, **params}, ll, counts, a * series * weights)
    if shape in ('power_law', 'two_phase') and math.isfinite(b_exp):
        nested = fit_shape(windows, 'exponential')
        if nested.log_likelihood > fit.log_likelihood:  # the limit the search did not reach
            fit = _shape_fit(shape, _nested_parameters(shape, nested), nested.log_likelihood,
                             counts, np.asarray(nested.expected))
    return fit


def _nested_parameters(shape: str, exp: ShapeFit) -> dict[str, float]:
    a, b = exp.parameters['a'], exp.parameters['b']
    if shape == 'two_phase':
        return {'a': a, 'w': 1.0, 'b_fast': b, 'b_slow': b}
    return {'a': a, 'c': math.inf, 'k': math.inf, 'b_limit': b}


def _shape_fit(shape: str, params: dict[str, float], ll: float, counts: np.ndarray,
               mu: np.ndarray) -> ShapeFit:
    with np.errstate(divide='ignore', invalid='ignore'):
        dev = 2.0 * float(np.sum(special.xlogy(counts, counts / mu) - (counts - mu)))
        pearson = float(np.sum((counts - mu) ** 2 / mu))
    return ShapeFit(shape, params, ll, tuple(float(v) for v in mu), dev, pearson)


def pure_error_dispersion(per_seed: Sequence[WindowCounts]) -> tuple[float, int]:
    """(dispersion, degrees of freedom) of the seeds' counts around their window means.

    1 for Poisson counts; windows with no event in any seed carry no information and are left
    out. ``(nan, 0)`` for fewer than two seeds.
    """
    if len(per_seed) < 2:
        return math.nan, 0
    k = np.array([w.count for w in per_seed], dtype=float)  # (S, W)
    mean = k.mean(axis=0)
    used = mean > 0
    dof = int(used.sum()) * (k.shape[0] - 1)
    if dof == 0:
        return math.nan, 0
    x2 = float(np.sum((k[:, used] - mean[used]) ** 2 / mean[used]))
    return x2 / dof, dof


@dataclass(frozen=True)
class DecayJudgement:
    """Whether and how the event rate falls over pooled runs (module docstring)."""

    windows: WindowCounts
    shapes: Mapping[str, ShapeFit]
    dispersion: float
    """Pearson X^2 / (W - 4) of the pooled counts around the two-phase (largest) fit."""
    dispersion_seeds: Optional[float]
    """Pure-error dispersion between seeds (None with one run)."""
    p_value_poisson: float
    """Likelihood-ratio test of b = 0 assuming Poisson counts (what analysis reports)."""
    p_value_quasi: float
    """Quasi-Poisson F test of b = 0 on the pooled counts."""
    p_value_seeds: Optional[float]
    """Two-sided t-test of the seeds' decay rates (None with fewer than two seeds)."""
    seed_decay_rates: tuple[float, ...]
    """Each seed's own fitted exponential decay rate (per step)."""
    seed_best_shapes: tuple[str, ...]
    """Each seed's best shape by AIC (its own Poisson fit)."""
    shape_p_value: float
    """Goodness of fit of one exponential (small: the shape is rejected)."""
    shape_test: str
    """Which test gave ``shape_p_value``."""
    c_hat: float
    """The dispersion the quasi-Poisson test and QAIC divide by: ``dispersion``, at least 1."""
    qaic: Mapping[str, float] = field(default_factory=dict)
    best_shape: str = 'exponential'

    @property
    def decays(self) -> bool:
        """The exponential's rate falls (b > 0)."""
        return self.shapes['exponential'].parameters['b'] > 0

    def delta_qaic(self) -> dict[str, float]:
        """Each shape's QAIC minus the lowest."""
        low = min(self.qaic.values())
        return {k: v - low for k, v in self.qaic.items()}

    def summary(self, what: str = 'misclassification rate', level: float = 0.01) -> str:
        """The verdict in plain words."""
        parts = []
        direction = 'falls' if self.decays else 'does not fall'
        sig = self.p_value_quasi < level and (self.p_value_seeds is None
                                              or self.p_value_seeds < level)
        disp = f'dispersion {self.dispersion:.1f} around the best-fitting shape'
        if self.dispersion_seeds is not None:
            disp += f', {self.dispersion_seeds:.1f} between seeds; 1 for Poisson counts'
        seeds = ('' if self.p_value_seeds is None else
                 f', and the {len(self.seed_decay_rates)} seeds\' own decay rates give '
                 f'p = {self.p_value_seeds:.2g} (t-test)')
        parts.append(
            f'The {what} {direction} over the run{"" if sig else " (not significantly)"}: '
            f'accounting for overdispersion ({disp}), the test against a constant rate gives '
            f'p = {self.p_value_quasi:.2g} (quasi-Poisson){seeds}; '
            f'assuming Poisson counts it would be p = {self.p_value_poisson:.2g}.')
        if self.shape_p_value < level:
            parts.append(f'One exponential does not describe the fall (goodness of fit '
                         f'p = {self.shape_p_value:.2g}, {self.shape_test}).')
        else:
            parts.append(f'One exponential is consistent with the data (goodness of fit '
                         f'p = {self.shape_p_value:.2g}, {self.shape_test}).')
        low = min(self.qaic.values())
        others = ', '.join(f'{SHAPE_WORDS[k]} +{v - low:.1f}' for k, v in self.qaic.items()
                           if k != self.best_shape)
        parts.append(f'Of the shapes compared by QAIC (dispersion {self.c_hat:.2f}), '
                     f'{SHAPE_WORDS[self.best_shape]} describes the fall best ({others}; '
                     'within 2 the simpler shape is taken).')
        return ' '.join(parts)


SHAPE_WORDS = {'constant': 'a constant rate', 'exponential': 'one exponential',
               'power_law': 'a power law', 'two_phase': 'a two-phase exponential'}


def judge_decay(runs: Sequence[Iterable[bool]], *, first_window: int = FIRST_WINDOW
                ) -> DecayJudgement:
    """Judge the decay of events (one flag per step and run; runs cut to the shortest)."""
    arrays = [_flags(r) for r in runs]
    if not arrays or min(a.size for a in arrays) == 0:
        raise InvalidDataError('the decay needs at least one run with at least one step')
    n = min(a.size for a in arrays)
    pooled = pooled_window_counts([a[:n] for a in arrays], first=first_window)
    if pooled.total == 0:
        raise InvalidDataError('no events in any run: there is no rate to judge')
    n_windows = len(pooled.count)
    if n_windows < 3:
        raise InvalidDataError(f'{n_windows} windows are too few to judge a decay '
                               f'(a run of {n} steps; at least {4 * first_window} are needed)')
    per_seed = [window_counts(a, first=first_window, length=n) for a in arrays]
    fit = fit_exponential_decay(pooled)
    if not math.isfinite(fit.decay_rate):
        raise InvalidDataError('every event lies in the first window: the decay rate is '
                               'unbounded')
    shapes = {shape: fit_shape(pooled, shape) for shape in SHAPES}
    global_dof = n_windows - N_PARAMETERS['two_phase']
    if global_dof < 1:
        raise InvalidDataError(f'{n_windows} windows are too few to judge a decay '
                               f'(at least {N_PARAMETERS["two_phase"] + 1} are needed: a run '
                               f'of {16 * first_window} steps or more)')
    dispersion = shapes['two_phase'].pearson / global_dof
    phi = max(dispersion, 1.0)
    p_quasi = float(stats.f.sf(fit.lr_statistic / phi, 1, global_dof))
    resid_dof = n_windows - 2
    pe, pe_dof = pure_error_dispersion(per_seed)
    if pe_dof > 0 and pe > 0:
        shape_p = float(stats.f.sf(shapes['exponential'].pearson / resid_dof / pe, resid_dof,
                                   pe_dof))
        shape_test = f'lack-of-fit F({resid_dof}, {pe_dof}) against the seeds\' pure error'
    else:
        shape_p = float(stats.f.sf(shapes['exponential'].pearson / resid_dof / phi, resid_dof,
                                   global_dof)) if dispersion > 0 else fit.deviance_p_value
        shape_test = f'F({resid_dof}, {global_dof}) against the two-phase fit\'s dispersion'
    seed_rates = []
    seed_shapes = []
    for w in per_seed:
        if w.total == 0:
            seed_rates.append(math.nan)
            seed_shapes.append('constant')
            continue
        seed_rates.append(fit_exponential_decay(w).decay_rate)
        fits = [f for f in (_safe_fit(w, shape) for shape in SHAPES) if f is not None]
        seed_shapes.append(simplest_best({f.shape: f.aic for f in fits}))
    finite = [r for r in seed_rates if math.isfinite(r)]
    p_seeds: Optional[float] = None
    if len(finite) >= 2:
        sd = float(np.std(finite, ddof=1))
        if sd == 0:  # identical seeds: a decay, or none, beyond doubt
            p_seeds = 0.0 if abs(finite[0]) > RATE_RESOLUTION else 1.0
        else:
            t = float(np.mean(finite)) / (sd / math.sqrt(len(finite)))
            p_seeds = float(2.0 * stats.t.sf(abs(t), len(finite) - 1))
    qaic = {shape: f.qaic(phi) for shape, f in shapes.items()}
    return DecayJudgement(pooled, shapes, dispersion, pe if pe_dof > 0 else None,
                          fit.p_value, p_quasi, p_seeds, tuple(seed_rates), tuple(seed_shapes),
                          shape_p, shape_test, phi, qaic, simplest_best(qaic))


def simplest_best(criterion: Mapping[str, float], within: float = 2.0) -> str:
    """The simplest shape whose criterion (AIC or QAIC) is within ``within`` of the lowest.

    Shapes less than two units apart are about equally supported (Burnham and Anderson), so
    the one with fewer parameters is the better description.
    """
    low = min(criterion.values())
    return min((k for k, v in criterion.items() if v <= low + within),
               key=lambda k: N_PARAMETERS[k])


def _safe_fit(windows: WindowCounts, shape: str) -> Optional[ShapeFit]:
    """A quicker fit of one seed's counts (one refinement), None when it has no maximum."""
    try:
        return fit_shape(windows, shape, starts=1, max_iterations=400)
    except InvalidDataError:
        return None


__all__ = ['N_PARAMETERS', 'SHAPES', 'SHAPE_WORDS', 'DecayJudgement', 'ShapeFit', 'fit_shape',
           'judge_decay', 'pure_error_dispersion']
