"""Property tests (hypothesis) of the Monte Carlo estimator, every sampler and both
pair distributions.

* Whole domain: finite numbers or the documented InputError, never NaN/inf or a
  stray exception.
* Agreement with the closed forms (40)-(42) within k SE (linear f2).  Choice of k:
  the examples are fixed (``derandomize=True``) and so are their seeds, and a
  correct estimator fails a comparison with probability p(k).  With
  ``M_COMPARISONS = 2e4`` >= (examples x 10 components) over all the property
  tests, Bonferroni gives a false-failure probability <= 1e-6 for
  ``p(k) = 1e-6 / M``: k = Phi^-1(1 - p/2) = 6.7 for Monte Carlo (SE from >= 2^14
  samples: Gaussian limit), and for rqmc, whose SE comes from 16 scramblings
  (studentized error ~ Student t with 15 dof), k = t15^-1(1 - p/2).
* Exact T-scaling at fixed reduced gradients: P ~ T, q ~ T^{3/2},
  gamma ~ T^{3/2}, bit for bit in the reduced sums (c = 4^j, so sqrt(c) is exact).
* Symmetry zeros of simple shear: exact for the symmetrised samplers, within
  k SE for the others.
"""
import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from conftest import prop_settings
from test_state_properties import _make_state   # at import time: a module defining @given tests may not be imported inside one
from scipy import stats

import granmc as g
from granmc.errors import InputError
from granmc.integrals.estimator import SAMPLERS, estimate
from granmc.theory.f2 import pair_model
from granmc.theory.inputs import DENSEST_PACKING

pytestmark = [pytest.mark.property,
              pytest.mark.filterwarnings("ignore::granmc.errors.NegativeWeightWarning"),
              pytest.mark.filterwarnings("ignore::RuntimeWarning")]

M_COMPARISONS = 20_000
P_FALSE = 1e-6 / M_COMPARISONS
K_MC = float(stats.norm.isf(P_FALSE / 2))          # 6.7
K_RQMC = float(stats.t(15).isf(P_FALSE / 2))       # RQMC_SCRAMBLINGS = 16
SYMMETRISED = ("symmetric", "tilted", "linear-response", "rqmc")


_settings = prop_settings


def _k(sampler):
    return K_RQMC if sampler == "rqmc" else K_MC


def _logu(lo, hi):
    return st.builds(lambda mant, ex: mant * 10.0 ** ex, st.floats(1.0, 9.99), st.integers(lo, hi - 1))


signed = st.one_of(st.just(0.0), _logu(-300, 300), _logu(-300, 300).map(lambda x: -x), st.floats(-1, 1))
vec3 = st.lists(signed, min_size=3, max_size=3)
mat33 = st.lists(vec3, min_size=3, max_size=3)
seeds = st.integers(0, 2**63)

wide = st.builds(
    lambda nu, e, alpha, T, sigma, m, gu, gT, gn: dict(nu=nu, e=e, alpha=alpha, T=T, sigma=sigma, m=m,
                                                       grad_u=gu, grad_T=gT, grad_nu=gn),
    st.one_of(st.floats(1e-300, DENSEST_PACKING, exclude_max=True),
              st.sampled_from([1e-9, 0.6, 0.74])),
    st.one_of(st.floats(0, 1), st.sampled_from([0.0, 1.0])),
    st.one_of(st.floats(0, 10), _logu(-300, 300)), _logu(-300, 300), _logu(-100, 100),
    _logu(-300, 300), mat33, vec3, vec3)


@pytest.mark.slow
@_settings(150)
@given(kw=wide, sampler=st.sampled_from(SAMPLERS + (None,)), f2=st.sampled_from(["linear", "exact"]),
       n=st.integers(2, 3000), seed=seeds)
def test_estimate_whole_domain(kw, sampler, f2, n, seed):
    s = _make_state(kw)         # None: a density outside float range, refused and checked there
    if s is None:
        return
    try:
        r = estimate(s, samples=n, seed=seed, sampler=sampler, f2=f2)
    except InputError as exc:
        assert "\n" not in str(exc)
        return
    v, se, cf = r.flat()
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(se)) and np.all(se >= 0)
    assert np.all(np.isfinite(cf))
    np.testing.assert_array_equal(r.P, r.P.T)
    np.testing.assert_array_equal(r.P_stderr, r.P_stderr.T)
    assert math.isfinite(r.rel_stderr) and r.rel_stderr >= 0
    assert 0.0 <= r.negative_weight_fraction <= 1.0
    assert r.stop_reason == "samples" and r.converged
    assert r.f2 == f2 and r.sampler == (sampler or ("tilted" if f2 == "linear" else "plain"))
    if f2 == "exact":
        assert r.sampler == "plain"
    if r.sampler == "rqmc":
        assert r.samples >= n and r.samples % 16 == 0
    else:
        assert r.samples == n
    for zz in (np.asarray(r.z["P"]).ravel(), np.asarray(r.z["q"]), [r.z["gamma"]]):
        assert not np.any(np.isnan(zz))
    if f2 == "linear" and r.sampler in SYMMETRISED:
        nz = pair_model(s, f2).structural_nonzero()
        assert np.all(v[~nz] == 0) and np.all(se[~nz] == 0)


def _reduced_state(nu, e, alpha, T, sigma, m, Lam, tau):
    """A state with the given reduced gradients Lam = sigma L/T^{1/2}, tau = sigma grad T/T."""
    return g.FlowState(nu=nu, e=e, alpha=alpha, T=T, sigma=sigma, m=m,
                       grad_u=np.array(Lam) * math.sqrt(T) / sigma, grad_T=np.array(tau) * T / sigma)


small = st.one_of(st.just(0.0), st.floats(-0.5, 0.5, allow_subnormal=False))
moderate = st.builds(
    _reduced_state, st.floats(0.01, 0.6), st.floats(0, 1), st.floats(0, 4), _logu(-4, 4), _logu(-3, 3),
    _logu(-3, 3), st.lists(st.lists(small, min_size=3, max_size=3), min_size=3, max_size=3),
    st.lists(small, min_size=3, max_size=3))


def _assert_agrees(r, k):
    v, se, cf = r.flat()
    scale = np.abs(cf).max()
    for i in range(10):
        assert abs(v[i] - cf[i]) <= k * se[i] + 1e-12 * scale, (i, v[i], cf[i], se[i], r.sampler)


@pytest.mark.slow
@_settings(150)
@given(s=moderate, sampler=st.sampled_from(SAMPLERS), seed=seeds)
def test_estimate_agrees_with_closed_forms(s, sampler, seed):
    n = (1 << 15) if sampler == "plain" else (1 << 14)
    r = estimate(s, samples=n, seed=seed, sampler=sampler)
    _assert_agrees(r, _k(sampler))


@pytest.mark.slow
@_settings(60)
@given(s=moderate, seed=seeds, use_nu=st.booleans())
def test_exact_f2_finite_and_close_to_linear(s, seed, use_nu):
    """(37) differs from (38) at second order in the gradients: with |reduced
    gradients| <= 1/2 and no density gradient the MC of (37) stays within
    k SE + 0.5 x scale of the closed form -- a loose bound that catches gross
    errors (sign of a drift, missing factor) of the exact sampler."""
    gn = np.array([0.0, 0.1, -0.2]) * s.nu / s.sigma if use_nu else np.zeros(3)
    s = s.replace(grad_nu=gn)
    r = estimate(s, samples=1 << 14, seed=seed, f2="exact")
    v, se, cf = r.flat()
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(se))
    assert r.sampler == "plain" and r.f2 == "exact"
    scale = np.abs(cf).max()
    assert np.all(np.abs(v - cf) <= K_MC * se + 0.5 * scale)


@pytest.mark.slow
@_settings(60)
@given(s=moderate, sampler=st.sampled_from(SAMPLERS + ("exact",)), j=st.integers(-6, 6), seed=seeds)
def test_estimate_exact_temperature_scaling(s, sampler, j, seed):
    c = 4.0 ** j
    f2 = "exact" if sampler == "exact" else "linear"
    smp = "plain" if sampler == "exact" else sampler
    n = 1 << 12
    a = estimate(s, samples=n, seed=seed, sampler=smp, f2=f2)
    b = estimate(s.replace(T=c * s.T, grad_u=math.sqrt(c) * s.grad_u, grad_T=c * s.grad_T),
                 samples=n, seed=seed, sampler=smp, f2=f2)
    rt = 1e-12
    for x, y, p in ((a.P, b.P, 1.0), (a.P_stderr, b.P_stderr, 1.0), (a.q, b.q, 1.5),
                    (a.q_stderr, b.q_stderr, 1.5)):
        np.testing.assert_allclose(y, c ** p * x, rtol=rt, atol=rt * c ** p * np.abs(x).max())
    assert b.gamma == pytest.approx(c ** 1.5 * a.gamma, rel=rt, abs=1e-300)
    assert b.gamma_stderr == pytest.approx(c ** 1.5 * a.gamma_stderr, rel=rt, abs=1e-300)
    assert a.samples == b.samples


@pytest.mark.slow
@_settings(60)
@given(nu=st.floats(0.01, 0.6), e=st.floats(0, 1), alpha=st.floats(0, 4), T=_logu(-3, 3),
       lam=st.floats(-0.5, 0.5), sampler=st.sampled_from(SAMPLERS + ("exact",)), seed=seeds)
def test_simple_shear_symmetry_zeros(nu, e, alpha, T, lam, sampler, seed):
    s = g.FlowState.simple_shear(nu, e, alpha=alpha, T=T, G=lam * math.sqrt(T))
    f2 = "exact" if sampler == "exact" else "linear"
    smp = "plain" if sampler == "exact" else sampler
    r = estimate(s, samples=1 << 14, seed=seed, sampler=smp, f2=f2)
    zeros = [(r.P[0, 1], r.P_stderr[0, 1]), (r.P[1, 2], r.P_stderr[1, 2])]
    zeros += list(zip(r.q, r.q_stderr))
    if smp in SYMMETRISED:
        assert all(v == 0.0 and se == 0.0 for v, se in zeros)
    else:
        assert all(abs(v) <= _k(smp) * se for v, se in zeros)
    if e == 1.0:
        assert r.gamma == 0.0 and r.gamma_stderr == 0.0
    if f2 == "linear":
        _assert_agrees(r, _k(smp))
