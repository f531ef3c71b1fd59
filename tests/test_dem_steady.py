"""Steady-state detection and autocorrelation-corrected standard errors
(granmc.dem.steady) on synthetic series with known answers."""
import math

import numpy as np
import pytest

from granmc.dem import steady


def ar1(n, phi, rng, mean=0.0):
    """x_t = phi x_{t-1} + sqrt(1-phi^2) eps_t, started in its stationary law (variance 1)."""
    from scipy.signal import lfilter

    eps = rng.standard_normal(n)
    eps[1:] *= math.sqrt(1 - phi * phi)
    return lfilter([1.0], [1.0, -phi], eps) + mean


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8, 0.95])
def test_tau_int_of_ar1(phi):
    # exact: tau_int = (1 + phi) / (2 (1 - phi)); statistical error of the
    # Sokal estimate ~ sqrt(2 (2W+1)/n) ~ 2-4% here, window bias ~ exp(-5)
    x = ar1(400_000, phi, np.random.default_rng(11))
    tau, W = steady.autocorr_time(x)
    exact = (1 + phi) / (2 * (1 - phi))
    assert abs(tau - exact) <= 0.08 * exact
    assert W >= steady.SOKAL_C * tau - 1


@pytest.mark.parametrize("phi", [0.5, 0.9])
def test_stderr_of_ar1_mean_matches_exact_and_replicas(phi):
    rng = np.random.default_rng(5)
    n = 4000
    exact = math.sqrt((1 + phi) / (1 - phi) / n)     # asymptotic SE of the mean, sigma = 1
    ses, means = [], []
    for _ in range(200):
        s = steady.mean_se(ar1(n, phi, rng, mean=3.0))
        ses.append(s.stderr)
        means.append(s.mean)
        assert s.n == n and abs(s.n_eff - n / (2 * s.tau)) < 1e-9
    assert abs(np.mean(ses) / exact - 1) < 0.08          # the estimate is not biased low
    assert abs(np.std(means) / exact - 1) < 0.15         # and it is the actual scatter (200 replicas)
    # a naive SE that ignores the correlation is far off: the test above separates them
    assert math.sqrt(1 / n) < 0.6 * exact


def test_ratio_se_by_delta_method_matches_replicas():
    rng = np.random.default_rng(7)
    R, ses = [], []
    for _ in range(300):
        common = ar1(3000, 0.7, rng)
        a = 0.3 + 0.05 * (common + 0.5 * ar1(3000, 0.7, rng))
        b = 1.0 + 0.10 * (common + 0.5 * ar1(3000, 0.7, rng))
        s = steady.ratio_se(a, b)
        R.append(s.mean)
        ses.append(s.stderr)
    assert abs(np.mean(R) - 0.3) < 4 * np.std(R) / math.sqrt(len(R))
    assert abs(np.mean(ses) / np.std(R) - 1) < 0.15


def test_mser_cuts_an_exponential_transient():
    rng = np.random.default_rng(3)
    t = np.arange(2000)
    x = 5.0 * np.exp(-t / 60.0) + ar1(2000, 0.5, rng)
    d, ok = steady.mser_cut(x)
    assert ok
    # the transient is below 0.1 sigma after 60 ln 50 = 235 samples, and MSER keeps a few sigma of it
    assert 100 <= d <= 400
    # a stationary series is barely cut
    d0, ok0 = steady.mser_cut(ar1(2000, 0.5, rng))
    assert ok0 and d0 < 200


def test_mser_flags_a_trend_that_never_ends():
    x = np.linspace(10, 0, 500) + 0.01 * np.random.default_rng(1).standard_normal(500)
    d, ok = steady.mser_cut(x)
    assert not ok and d >= 0.9 * 250
