"""The experiment's statistics: doubling windows, Poisson decay fit, interval and test."""
from __future__ import annotations

import doctest
import math

import numpy as np
import pytest

from ginko_lab import analysis
from ginko_lab.analysis import (WindowCounts, analyse_rate, chi2_sf, chi2_sf_1dof,
                                    doubling_edges, event_flags, fit_exponential_decay,
                                    pooled_window_counts, region_growth, window_counts)
from ginko_learner.errors import InvalidDataError, InvalidParameterError
from ginko_learner.memory import Observation


def most_failures(n: int, p: float) -> int:
    """The most of ``n`` independent trials failing with probability ``p`` that a correct method
    shows but in one repetition of a thousand (the binomial's 99.9 % quantile)."""
    from scipy import stats
    return int(stats.binom.ppf(0.999, n, p))


def decaying_runs(rng: np.random.Generator, *, a: float, b: float, steps: int,
                  seeds: int) -> list[np.ndarray]:
    """Event flags per step, P(event at t) = a exp(-b t): a thinned Poisson process."""
    t = np.arange(steps)
    return [rng.random(steps) < a * np.exp(-b * t) for _ in range(seeds)]


def test_docstring_examples_hold():
    result = doctest.testmod(analysis)
    assert result.failed == 0 and result.attempted > 0



def test_windows_double_from_25_steps_and_the_last_is_cut_at_the_end():
    assert doubling_edges(20000) == (0, 25, 50, 100, 200, 400, 800, 1600, 3200, 6400, 12800,
                                     20000)
    assert doubling_edges(25) == (0, 25)
    assert doubling_edges(10, first=4) == (0, 4, 8, 10)
    assert doubling_edges(0) == (0,)


def test_bad_window_arguments_raise_invalid_parameter():
    with pytest.raises(InvalidParameterError):
        doubling_edges(-1)
    with pytest.raises(InvalidParameterError):
        doubling_edges(100, first=0)


def test_window_counts_sum_the_flags_of_each_window():
    flags = np.zeros(200, dtype=bool)
    flags[[0, 3, 24, 25, 60, 199]] = True
    w = window_counts(flags)
    assert w.start == (0, 25, 50, 100)
    assert w.end == (25, 50, 100, 200)
    assert w.count == (3, 1, 1, 1)
    assert w.exposure == (25, 25, 50, 100)
    assert w.rate == pytest.approx((0.12, 0.04, 0.02, 0.01))


def test_pooling_sums_counts_per_window_and_cuts_runs_to_the_shortest():
    a = np.zeros(300, dtype=bool)
    b = np.zeros(200, dtype=bool)
    a[[1, 30, 250]] = True
    b[[2, 3, 150]] = True
    w = pooled_window_counts([a, b])
    assert w.series == 2
    assert w.end[-1] == 200
    assert w.count == (3, 1, 0, 1)  # a's event at 250 lies beyond the shortest run
    assert w.exposure == (50, 50, 100, 200)


def test_chi_square_survival_of_one_dof_matches_the_normal_tails():
    assert chi2_sf_1dof(0.0) == 1.0
    assert chi2_sf_1dof(1.0) == pytest.approx(0.31731050786291415, rel=1e-12)
    assert chi2_sf_1dof(3.841458820694124) == pytest.approx(0.05, rel=1e-9)
    assert chi2_sf_1dof(6.634896601021214) == pytest.approx(0.01, rel=1e-9)
    assert math.isnan(chi2_sf_1dof(math.nan))


def test_chi_square_survival_of_k_dof_has_its_closed_forms():
    for x in (0.1, 1.0, 4.0, 30.0, 300.0):
        assert chi2_sf(x, 2) == pytest.approx(math.exp(-x / 2), rel=1e-12)  # exponential
        assert chi2_sf(x, 4) == pytest.approx(math.exp(-x / 2) * (1 + x / 2), rel=1e-12)
        assert chi2_sf(x, 1) == chi2_sf_1dof(x)
    assert chi2_sf(18.307038053275146, 10) == pytest.approx(0.05, rel=1e-9)
    with pytest.raises(InvalidParameterError):
        chi2_sf(1.0, 0)


def test_deviance_accepts_exponential_data_and_rejects_a_power_law_shape():
    rng = np.random.default_rng(13)
    rejected = 0
    for _ in range(30):
        fit = fit_exponential_decay(pooled_window_counts(
            decaying_runs(rng, a=0.05, b=1 / 3000, steps=20000, seeds=5)))
        assert fit.deviance_dof == 9
        rejected += fit.deviance_p_value < 0.01
    assert rejected <= most_failures(30, 0.01)
    t = np.arange(20000)
    runs = [rng.random(20000) < 0.3 / (1 + t / 20) for _ in range(5)]
    fit = fit_exponential_decay(pooled_window_counts(runs))
    assert fit.decay_rate > 0 and fit.p_value < 1e-6  # a decay, clearly
    assert fit.deviance_p_value < 1e-6                # but not an exponential one


def test_fit_recovers_the_decay_rate_within_its_interval_most_of_the_time():
    rng = np.random.default_rng(7)
    b_true = 1 / 2000
    covered = significant = 0
    reps = 60
    estimates = []
    for _ in range(reps):
        runs = decaying_runs(rng, a=0.05, b=b_true, steps=20000, seeds=5)
        fit = fit_exponential_decay(pooled_window_counts(runs))
        estimates.append(fit.decay_rate)
        covered += fit.ci95[0] <= b_true <= fit.ci95[1]
        significant += fit.p_value < 0.01
    assert reps - covered <= most_failures(reps, 0.05)  # nominal 95 %
    assert significant == reps
    # the median of 60 estimates, each with a standard error of some 4 %
    assert np.median(estimates) == pytest.approx(b_true, rel=0.03)


def test_fit_recovers_a_fast_decay_from_sparse_counts():
    rng = np.random.default_rng(3)
    b_true = 1 / 300
    covered = 0
    for _ in range(40):
        runs = decaying_runs(rng, a=0.02, b=b_true, steps=20000, seeds=5)
        fit = fit_exponential_decay(pooled_window_counts(runs))
        assert fit.events < 200
        covered += fit.ci95[0] <= b_true <= fit.ci95[1]
        assert fit.p_value < 0.01
    assert 40 - covered <= most_failures(40, 0.05)


def test_constant_rate_is_not_called_a_decay_most_of_the_time():
    rng = np.random.default_rng(11)
    rejected = 0
    reps = 60
    for _ in range(reps):
        runs = [rng.random(20000) < 0.002 for _ in range(5)]
        fit = fit_exponential_decay(pooled_window_counts(runs))
        rejected += fit.p_value <= 0.01
        assert fit.ci95[0] < fit.ci95[1]
    assert rejected <= most_failures(reps, 0.01)  # nominal 1 %


def clustered_runs(rng: np.random.Generator, *, steps: int = 20000, seeds: int = 5,
                   burst_rate: float = 4e-4, burst: int = 8) -> list[np.ndarray]:
    """A constant rate whose events come in bursts (a burst starts with ``burst_rate`` per step
    and flags ``burst`` steps in a row), as a robot's errors do when it meets a new face."""
    runs = []
    for _ in range(seeds):
        flags = np.zeros(steps, dtype=bool)
        for start in np.flatnonzero(rng.random(steps) < burst_rate):
            flags[start:start + burst] = True
        runs.append(flags)
    return runs


def test_clustered_events_fool_the_poisson_test_but_not_the_overdispersed_ones():
    """No decay, but bursts: the Poisson likelihood-ratio test calls a decay far more often than
    its nominal 1 % (measured: 14 of 40), and its most confident false decay (p ~ 3e-11) is not
    one once overdispersion is accounted for (ginko_lab.decay: quasi-Poisson p 0.027, the
    seeds' own rates p 0.10, dispersion 5.7)."""
    from ginko_lab.decay import judge_decay
    rng = np.random.default_rng(17)
    samples = [clustered_runs(rng) for _ in range(40)]
    fits = [fit_exponential_decay(pooled_window_counts(runs)) for runs in samples]
    assert sum(f.p_value < 0.01 for f in fits) > 3 * most_failures(40, 0.01)
    worst = min(range(40), key=lambda k: fits[k].p_value)
    assert fits[worst].p_value < 1e-9
    verdict = judge_decay(samples[worst])
    assert verdict.dispersion > 2 and verdict.dispersion_seeds > 2  # the bursts show
    assert verdict.p_value_quasi > 0.01
    assert verdict.p_value_seeds > 0.01


def test_fitted_rate_integrates_to_the_observed_total():
    rng = np.random.default_rng(5)
    w = pooled_window_counts(decaying_runs(rng, a=0.03, b=1e-3, steps=8000, seeds=3))
    fit = fit_exponential_decay(w)
    # at the maximum likelihood the expected counts add up to the observed ones
    assert fit.expected_counts(w).sum() == pytest.approx(w.total, rel=1e-9)
    assert fit.rate(0.0) == pytest.approx(fit.rate0)
    assert fit.half_life == pytest.approx(math.log(2) / fit.decay_rate)


def test_every_event_in_the_first_window_gives_an_unbounded_decay_with_a_finite_lower_bound():
    flags = np.zeros(20000, dtype=bool)
    flags[:8] = True
    fit = fit_exponential_decay(window_counts(flags))
    assert fit.decay_rate > 0.1 or math.isinf(fit.decay_rate)
    assert fit.ci95[1] == math.inf
    assert 0 < fit.ci95[0] < fit.decay_rate
    assert fit.p_value < 1e-6


def test_no_events_gives_nan_decay_and_p_value_one():
    fit = fit_exponential_decay(window_counts(np.zeros(1000, dtype=bool)))
    assert math.isnan(fit.decay_rate)
    assert fit.p_value == 1.0
    assert fit.events == 0


def test_a_growing_rate_has_a_negative_decay_rate():
    rng = np.random.default_rng(2)
    t = np.arange(10000)
    runs = [rng.random(10000) < 0.001 * np.exp(t / 3000) for _ in range(3)]
    fit = fit_exponential_decay(pooled_window_counts(runs))
    assert fit.decay_rate < 0
    assert fit.ci95[1] < 0


def test_analyse_rate_reports_first_1000_and_last_5000_pooled_rates():
    runs = [np.zeros(20000, dtype=bool) for _ in range(2)]
    runs[0][:10] = True       # 10 in the first 1000
    runs[1][500:530] = True   # 30 in the first 1000
    runs[0][-5] = True        # 1 in the last 5000
    result = analyse_rate(runs)
    assert (result.first_steps, result.last_steps) == (1000, 5000)
    assert result.first_rate == pytest.approx(40 / 2000)
    assert result.last_rate == pytest.approx(1 / 10000)
    assert result.fall == pytest.approx(200.0)
    assert result.per_run == ((0.01, 0.0002), (0.03, 0.0))


def test_short_runs_use_a_quarter_of_the_run_for_the_early_and_late_rates():
    result = analyse_rate([np.ones(2000, dtype=bool)])
    assert (result.first_steps, result.last_steps) == (500, 500)


def test_event_flags_read_observations():
    obs = [Observation(0, 'a', 0, (1,), (0,), True, True),
           Observation(1, 'a', 1, (1,), (1,), False, False),
           Observation(2, 'a', 1, (1,), (0,), True, False)]
    assert event_flags(obs).tolist() == [True, False, True]
    assert event_flags(obs, 'repartitioned').tolist() == [True, False, False]
    with pytest.raises(InvalidParameterError):
        event_flags(obs, 'steps')


def test_region_growth_samples_log_spaced_steps_and_tells_growth():
    counts = np.ones((1001, 2), dtype=int)
    counts[500:, 0] = 5
    growth = region_growth(('a', 'b'), counts, samples=20)
    assert growth.steps[0] == 0 and growth.steps[-1] == 1000
    assert growth.initial == 2 and growth.final == 6 and growth.grew


def test_malformed_windows_raise_invalid_data():
    with pytest.raises(InvalidDataError):
        WindowCounts((0, 10), (10,), (1, 2))
    with pytest.raises(InvalidDataError):
        WindowCounts((0,), (0,), (1,))
    with pytest.raises(InvalidDataError):
        analyse_rate([])
