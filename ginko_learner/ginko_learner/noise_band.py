"""Each sensor's noise band found from the learner's own data (ours; the paper assumes it known).

The paper relaxes noise into the partition but leaves open how large a change still reads as
constant. A hand-set ``dead_band`` only works when the user knows the sensors' noise; here it is
found from the data. Over the steps a sensor did not really change (the robot moved along another
sensor, or was blocked) its change is pure noise: a cluster around zero. The other steps change it
by about an action step, far from zero. So each sensor's changes are a zero-centred Gaussian (the
noise of two readings) beside changes far larger; ``estimate_noise`` finds the Gaussian's
deviation from the changes near zero alone (a trimmed deviation, iterated up from far below the
noise so that the large changes are never reached) and the noise band is ``BAND_SIGMAS`` deviations
of the change's noise, never below ``MIN_BAND`` (the old fixed default, for noise-free sensors).
``RegionMemory`` settles the band once, after ``WARMUP_STEPS`` experiences (``dead_band`` < 0
asks for it).

>>> rng = np.random.default_rng(0)
>>> steps = np.where(rng.random((2000, 1)) < 0.5, 0.0, 0.2)
>>> found = estimate_noise(steps + rng.normal(0.0, 0.02, steps.shape))
>>> round(found.sigma[0], 3), round(found.band[0], 3)
(0.02, 0.071)
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence, Union

import numpy as np

from ginko_learner.behaviour import check_dead_band
from ginko_learner.errors import InvalidDataError, InvalidParameterError

__all__ = ['AUTO', 'BAND_SIGMAS', 'MIN_BAND', 'MIN_SAMPLES', 'NoiseEstimate', 'WARMUP_STEPS',
           'estimate_noise', 'requested_band']

AUTO = -1.0
"""The ``dead_band`` value (any negative number) that asks for the band found from data."""
BAND_SIGMAS = 3.5
"""The band in deviations of a change's noise: noise alone passes it in 0.05 % of steps."""
MIN_BAND = 1e-6
"""The smallest band found: changes of noise-free sensors still carry rounding."""
MIN_SAMPLES = 20
"""Fewest changes to estimate from; with fewer, the band is ``MIN_BAND``."""
WARMUP_STEPS = 200
"""Experiences ``RegionMemory`` collects before it settles an automatic band: about a hundred
unchanged steps per sensor, enough for the deviation within some 10 %."""

_ITERATIONS = 500
_TOLERANCE = 1e-9
_CUT = 3.0
_START = 0.05
_CUT_MASS = math.erf(_CUT / math.sqrt(2.0))  # share of a Gaussian within the cut
_CUT_VARIANCE = 1.0 - 2.0 * _CUT * math.exp(-0.5 * _CUT ** 2) / math.sqrt(2.0 * math.pi) \
    / _CUT_MASS  # the variance of a unit Gaussian within the cut


class NoiseEstimate(NamedTuple):
    """Per sensor: the deviation of a change's noise, the share of unchanged steps, the band."""

    sigma: tuple[float, ...]
    """Standard deviation of the change of a sensor over a step that did not change it."""
    unchanged: tuple[float, ...]
    """Share of the steps that did not change the sensor (the Gaussian's weight)."""
    band: tuple[float, ...]
    """``max(BAND_SIGMAS * sigma, MIN_BAND)``: the dead band found."""
    samples: int
    """Changes the estimate was made from."""


def _fit(d: np.ndarray) -> tuple[float, float]:
    """(sigma, share) of the zero-centred noise in the changes ``d`` of one sensor.

    The deviation of the changes within ``_CUT`` deviations of zero, corrected for the cut,
    iterated up to the first fixed point from below the noise: from where the cut holds the
    smallest ``_START`` of the changes (below the noise while at least twice that share of the
    steps left the sensor unchanged), each step grows an underestimate, and the changes of
    moving steps, much larger, are never reached from below. Exact zeros: a noise-free sensor.
    """
    a = np.abs(d)
    sigma = float(np.quantile(a, _START)) / _CUT
    if sigma == 0.0:
        return 0.0, float(np.mean(a == 0.0))
    for _ in range(_ITERATIONS):
        core = a[a < _CUT * sigma]
        if core.size == 0:  # nothing left under the cut: keep the estimate
            break
        new = math.sqrt(float(core @ core) / core.size / _CUT_VARIANCE)
        if new == 0.0 or abs(new - sigma) <= _TOLERANCE * sigma:
            sigma = new
            break
        sigma = new
    share = float(np.mean(a < _CUT * sigma)) / _CUT_MASS if sigma > 0 else float(np.mean(a == 0))
    return sigma, min(share, 1.0)


def estimate_noise(changes: Union[np.ndarray, Sequence[Sequence[float]]]) -> NoiseEstimate:
    """Each sensor's noise from its changes over steps, an (N, D) array (rows: steps).

    Raises:
        InvalidDataError: not a finite numeric (N, D) array.
    """
    try:
        d = np.asarray(changes, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidDataError(f'changes must be numeric; got {changes!r}') from err
    if d.ndim != 2 or d.shape[1] == 0:
        raise InvalidDataError(f'changes must be an (N, D) array; got shape {d.shape}')
    if not np.isfinite(d).all():
        raise InvalidDataError('changes contain NaN or infinite values')
    sigmas, weights = [], []
    for column in d.T:
        if column.size < MIN_SAMPLES:
            sigma, weight = 0.0, float('nan')
        else:
            sigma, weight = _fit(column)
        if not math.isfinite(sigma):
            sigma = 0.0
        sigmas.append(sigma)
        weights.append(weight)
    band = tuple(max(BAND_SIGMAS * s, MIN_BAND) for s in sigmas)
    return NoiseEstimate(tuple(sigmas), tuple(weights), band, int(d.shape[0]))


def requested_band(dead_band: Union[float, Sequence[float], np.ndarray], dim: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(band, auto): the dead band with automatic entries (< 0) at ``MIN_BAND``, and which.

    Raises:
        InvalidParameterError: NaN, not numeric or not one number (or one per sensor).
        DimensionMismatchError: a per-sensor band of the wrong length.
    """
    try:
        raw = np.asarray(dead_band, dtype=float)
    except (TypeError, ValueError) as err:
        raise InvalidParameterError(
            f'dead band must be a number or a sequence of numbers; got {dead_band!r}') from err
    auto = raw < 0  # NaN is not: check_dead_band refuses it
    band = check_dead_band(np.where(auto, MIN_BAND, raw), dim)
    return band, np.broadcast_to(auto, band.shape).copy()
