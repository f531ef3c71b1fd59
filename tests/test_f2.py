"""The exact pair distribution (37): Monte Carlo against the deterministic
quadrature, the approach to the linear form (38) as the gradients vanish, the
negative-weight diagnostics and the range checks.

Tolerances are the estimator's own standard errors: |MC - reference| <= 4 SE on
every component (the quadrature error estimate is ~1e-13, far below any SE).

The weight W of (38) is coded twice on purpose: in the MC/RQMC kernels
(granmc.theory.f2.weight_38_kernel, reduced velocities, numba) and in the
quadrature (granmc.integrals.quadrature._weight_38, physical velocities,
numpy).  They must agree pointwise; a third coding (conftest.linear_weight) too
(the last tests of this file)."""
import math
import warnings

import numpy as np
import pytest

import granmc as g
from granmc.integrals import samplers
from granmc.errors import IgnoredInputWarning, NegativeWeightWarning
from granmc.integrals.estimator import estimate
from granmc.integrals.quadrature import reference

from conftest import flat_closed, linear_weight
from granmc.integrals.quadrature import _weight_38
from granmc.theory.f2 import weight_38_kernel
from granmc.theory.f2 import pair_model

K = 4.0
N = 2_000_000

EXACT_CASES = {
    # simple shear, moderate and large G (sigma G / T^(1/2))
    "shear_moderate": dict(nu=0.3, e=0.8, alpha=1.0, T=1.0, grad_u=[[0, 0, 0.3], [0, 0, 0], [0, 0, 0]]),
    "shear_large": dict(nu=0.3, e=0.8, alpha=1.0, T=1.0, grad_u=[[0, 0, 2.0], [0, 0, 0], [0, 0, 0]]),
    "grad_T": dict(nu=0.15, e=0.95, alpha=2.0, T=0.7, grad_T=[0.1, -0.25, 0.5]),
    "grad_nu": dict(nu=0.3, e=0.8, alpha=1.0, T=1.0, grad_nu=[0.0, 0.2, 0.3]),
    "mixed": dict(nu=0.45, e=0.6, alpha=0.5, T=2.5,
                  grad_u=[[0.15, -0.1, 0.6], [0.2, -0.1, 0.05], [0.3, 0.05, 0.1]],
                  grad_T=[0.4, 0.0, -0.8], grad_nu=[0.1, -0.1, 0.2]),
}


def _flat_ref(r):
    return r.flat()


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXACT_CASES))
def test_exact_mc_matches_exact_quadrature(name):
    st = g.FlowState(**EXACT_CASES[name])
    r = estimate(st, samples=N, seed=2024, f2="exact")
    ref = reference(st, f2="exact")
    assert r.f2 == "exact" and r.sampler == "plain" and r.samples == N
    v, se, _ = r.flat()
    exact = _flat_ref(ref)
    assert np.all(np.isfinite(v)) and np.all(se > 0)
    assert max(ref.error.values()) < 1e-6 * np.min(se)
    for i, comp in enumerate(samplers.OUTPUT_NAMES):
        assert abs(v[i] - exact[i]) <= K * se[i], (name, comp, v[i], exact[i], se[i])


def test_exact_mc_detects_departure_from_linear():
    """Power: at sigma G / T^(1/2) = 2 the exact (37) differs from (40)-(42) by far
    more than 4 SE, and the MC sees it (P_xx, P_zz, P_xz, gamma)."""
    st = g.FlowState(**EXACT_CASES["shear_large"])
    r = estimate(st, samples=N, seed=7, f2="exact")
    v, se, cf = r.flat()
    for i in (0, 2, 4, 9):
        assert abs(v[i] - cf[i]) > 10 * se[i], samplers.OUTPUT_NAMES[i]


def _mixed_direction(s):
    return g.FlowState(nu=0.3, e=0.7, alpha=1.0, T=1.3,
                       grad_u=s * np.array([[0.3, -0.2, 1.0], [0.4, -0.1, 0.1], [0.5, 0.1, 0.2]]),
                       grad_T=s * np.array([0.5, 0.0, -1.0]), grad_nu=s * np.array([0.2, 0.1, 0.3]))


@pytest.mark.slow
def test_exact_tends_to_linear_quadratically():
    """(37) - (38) = O(grad^2): halving every gradient divides the difference by
    4 + O(grad) (measured ratios 4.01-4.07 at 0.01 -> 0.005, except P_xy whose
    s^2 coefficient is small: 4.40), on all ten components, q included.  The
    linear closed form ignores grad_nu; the exact model does not, at second order."""
    scales = [0.04, 0.02, 0.01, 0.005]
    diffs = []
    for s in scales:
        st = _mixed_direction(s)
        diffs.append(_flat_ref(reference(st, f2="exact")) - flat_closed(g.closed_form(st)))
    diffs = np.array(diffs)
    assert np.all(np.abs(diffs[-1]) > 1e-8)        # far above the ~1e-15 quadrature error
    dev = np.abs(diffs[:-1] / diffs[1:] - 4.0)      # |ratio - 4| per halving
    assert np.all(dev[1:] < 0.7 * dev[:-1] + 1e-3), dev   # -> 0 like the scale (O(s^3) term)
    assert np.all(dev[-1] < 0.5), dev
    assert np.all(np.delete(dev[-1], 3) < 0.1), dev
    # the difference relative to the isotropic pressure is ~s^2: 3e-4 at s = 0.04
    p0 = g.closed_form(_mixed_direction(0.0)).P[0, 0]
    assert np.max(np.abs(diffs[0])) / p0 < 1e-3


def test_exact_mc_agrees_with_linear_closed_form_at_small_gradients():
    """At gradients 0.02 the O(grad^2) difference is ~1e-4 of P, below the MC's
    resolution: the exact-model MC agrees with (40)-(42) within 4 SE."""
    st = _mixed_direction(0.02)
    r = estimate(st, samples=N, seed=11, f2="exact")
    v, se, cf = r.flat()
    ref = _flat_ref(reference(st, f2="exact"))
    assert np.max(np.abs(ref - cf) / se) < 0.5        # the bias is far below 1 SE here
    assert np.all(np.abs(v - cf) <= K * se), (v - cf) / se
    assert r.negative_weight_fraction == 0.0


def test_exact_without_gradients_is_the_isotropic_linear_result():
    st = g.FlowState(nu=0.4, e=0.5, alpha=1.0, T=2.0)
    r = estimate(st, samples=N, seed=5, f2="exact")
    v, se, cf = r.flat()
    np.testing.assert_allclose(_flat_ref(reference(st, f2="exact")), cf, rtol=1e-12, atol=1e-14)
    for i in range(10):
        assert abs(v[i] - cf[i]) <= K * se[i], samplers.OUTPUT_NAMES[i]


def _negative_fraction_shear(G, alpha, n=4000):
    """Fraction of collisions at which 1 - (alpha/sqrt(pi)) G k_x k_z < 0 (midpoint
    rule over k, n nodes in mu = k_z and 2n in phi).  Collisions are weighted by their rate at k, E[(k.c12)_+] with
    k.c12 ~ N(-G k_x k_z, 2) in reduced units (the Maxwellians of (37) are centred
    on -/+ Lam k / 2): E[X_+] = mu Phi(mu/s) + s phi(mu/s).

    The integrand depends on phi through cos(phi) only, and the midpoint nodes of
    (pi, 2 pi) mirror those of (0, pi), so the n nodes of (0, pi) give the same
    ratio (to rounding: checked 0 and 2e-16 relative for G = 5, 20).  Rows of mu
    in blocks and scipy.special.ndtr instead of scipy.stats.norm: the same
    numbers without 32M-point temporaries (18 s -> ~1 s)."""
    from scipy.special import ndtr
    mu = -1 + (np.arange(n) + 0.5) * 2 / n
    phi = (np.arange(n) + 0.5) * math.pi / n
    cphi = np.cos(phi)[None, :]
    sd = math.sqrt(2.0)
    rate_sum = neg_sum = 0.0
    for i in range(0, n, 500):
        kz = mu[i:i + 500, None]
        kx = np.sqrt(1 - kz ** 2) * cphi
        m = -G * kx * kz
        rate = m * ndtr(m / sd) + sd * np.exp(-0.5 * (m / sd) ** 2) / math.sqrt(2 * math.pi)
        neg = 1 - alpha / math.sqrt(math.pi) * G * kx * kz < 0
        rate_sum += float(np.sum(rate))
        neg_sum += float(np.sum(rate[neg]))
    return neg_sum / rate_sum


@pytest.mark.slow
def test_negative_weight_fraction_and_warning_exact():
    """The weight of (37) is (1 - (k.dlnn)^2/4)(1 - (alpha/sqrt(pi)) k.Lam k): for
    simple shear it is negative iff k_x k_z > sqrt(pi)/(alpha G), possible only
    for G > 2 sqrt(pi)/alpha = 3.54.  The reported (collision-rate-weighted)
    fraction matches a deterministic quadrature of it, and the warning fires."""
    n = 1_000_000
    st = g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NegativeWeightWarning)
        r = estimate(st, samples=n, seed=1, f2="exact")
    assert r.negative_weight_fraction == 0.0
    for G in (5.0, 20.0):
        st = g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=G)
        with pytest.warns(NegativeWeightWarning, match="negative"):
            r = estimate(st, samples=n, seed=1, f2="exact")
        p = _negative_fraction_shear(G, 1.0)
        assert p > 1e-3
        # a ratio estimator with weights (k.c12)_+: allow ~3x the binomial SE
        assert abs(r.negative_weight_fraction - p) <= 3 * K * math.sqrt(p * (1 - p) / n), (G, p)
        assert np.all(np.isfinite(r.flat()[0])) and np.all(np.isfinite(r.flat()[1]))
    # the density factor 1 - (k.dlnn)^2/4 is >= 0 up to and including the bound
    st = g.FlowState(nu=0.3, e=0.8, grad_nu=[0.0, 0.0, 0.6])
    r = estimate(st, samples=200_000, seed=1, f2="exact")
    assert r.negative_weight_fraction == 0.0


@pytest.mark.slow
def test_large_shear_exact_mc_matches_quadrature_beyond_positivity():
    """Even where (37) has negative weight (G = 5) the MC still estimates the same
    integral as the quadrature."""
    st = g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=5.0)
    with pytest.warns(NegativeWeightWarning):
        r = estimate(st, samples=N, seed=3, f2="exact")
    v, se, _ = r.flat()
    ref = _flat_ref(reference(st, f2="exact"))
    assert np.all(np.abs(v - ref) <= K * se), (v - ref) / se


@pytest.mark.parametrize("kw, match", [
    (dict(T=1.0, grad_T=[0.0, 0.0, 2.0]), "grad_T"),             # sigma|grad T|/2 = T exactly
    (dict(T=1.0, grad_T=[1.5, 0.0, 1.5]), "grad_T"),             # by the norm, not per component
    (dict(T=1e-12, grad_T=[0.0, 1e-6, 0.0]), "grad_T"),
    (dict(nu=0.3, grad_nu=[0.0, 0.0, 0.6000001]), "grad_nu"),    # sigma|grad nu|/2 > nu
    (dict(nu=0.3, grad_nu=[0.5, 0.0, 0.5]), "grad_nu"),
    (dict(nu=0.3, sigma=2.0, grad_nu=[0.0, 0.31, 0.0]), "grad_nu"),  # sigma enters
])
def test_exact_range_errors(kw, match):
    base = dict(nu=0.3, e=0.8)
    base.update(kw)
    st = g.FlowState(**base)
    with pytest.raises(ValueError, match=match):
        estimate(st, samples=1000, f2="exact")
    with pytest.raises(ValueError, match=match):
        reference(st, f2="exact")
    with warnings.catch_warnings():                 # the linear model has no such limit
        warnings.simplefilter("ignore", NegativeWeightWarning)   # (but W < 0 often there)
        warnings.simplefilter("ignore", IgnoredInputWarning)     # grad_nu drops out of (38)
        r = estimate(st, samples=1000, f2="linear")
    assert np.all(np.isfinite(r.flat()[0]))


@pytest.mark.slow
@pytest.mark.parametrize("kw", [
    dict(T=1.0, grad_T=[0.0, 0.0, 1.999]), dict(nu=0.3, grad_nu=[0.0, 0.0, 0.6]),
    dict(nu=0.3, sigma=2.0, grad_nu=[0.0, 0.3, 0.0]),
])
def test_exact_range_edges_allowed(kw):
    base = dict(nu=0.3, e=0.8)
    base.update(kw)
    st = g.FlowState(**base)
    r = estimate(st, samples=200_000, seed=4, f2="exact")
    v, se, _ = r.flat()
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(se))
    ref = _flat_ref(reference(st, f2="exact"))
    assert np.all(np.isfinite(ref))


@pytest.mark.parametrize("sampler", ["importance", "tilted", "linear-response"])
def test_exact_rejects_other_samplers(sampler):
    with pytest.raises(ValueError, match="sampler"):
        estimate(g.FlowState(**EXACT_CASES["mixed"]), samples=1000, f2="exact", sampler=sampler)


@pytest.mark.slow
def test_pure_temperature_gradient_exact_equals_linear():
    """Finding: with grad T alone (37) equals (38) exactly (to rounding) for every
    allowed sigma|grad T|/T < 2: the relative velocity has variance T1 + T2 = 2T
    whatever k, so P and gamma ignore grad T, and q is linear in T2 - T1."""
    for tau in (0.1, 1.0, 1.9):
        st = g.FlowState(nu=0.3, e=0.8, T=1.0, grad_T=[0.0, 0.6 * tau, 0.8 * tau])
        np.testing.assert_allclose(_flat_ref(reference(st, f2="exact")), flat_closed(g.closed_form(st)),
                                   rtol=1e-11, atol=1e-13)


@pytest.mark.slow
def test_exact_rtol_converges_for_pure_shear():
    """q (and P_xy, P_yz) of (37) vanish by symmetry in pure shear, so an rtol run
    must not wait for them (structural_nonzero)."""
    st = g.FlowState(**EXACT_CASES["shear_moderate"])
    assert np.max(np.abs(reference(st, f2="exact").q)) < 1e-15
    r = estimate(st, rtol=2e-2, max_samples=2_000_000, seed=3, f2="exact")
    assert r.converged and r.stop_reason == "rtol"


@pytest.mark.slow
def test_weight_codings_agree_pointwise():
    rng = np.random.default_rng(20261214)
    for case in range(20):
        T = float(rng.uniform(0.1, 5.0))
        sigma = float(rng.uniform(0.3, 3.0))
        st = g.FlowState(nu=0.3, e=0.8, alpha=float(rng.uniform(0, 3)), T=T, sigma=sigma,
                         grad_u=rng.normal(scale=0.3, size=(3, 3)),
                         grad_T=rng.normal(scale=0.2, size=3))
        model = pair_model(st)
        xi1 = rng.normal(size=(200, 3))
        xi2 = rng.normal(size=(200, 3))
        k = rng.normal(size=(200, 3))
        k /= np.linalg.norm(k, axis=1, keepdims=True)
        mc = np.array([weight_38_kernel(a, b, c, model.Lam, model.tau, model.alpha, True, True)
                       for a, b, c in zip(xi1, xi2, k)])
        c1, c2 = math.sqrt(T) * xi1, math.sqrt(T) * xi2       # u(r) = 0
        quad = _weight_38(c1 - c2, 0.5 * (c1 + c2), k, st.grad_u, st.grad_T, T, sigma, st.alpha)
        np.testing.assert_allclose(mc, quad, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(linear_weight(xi1, xi2, k, model), quad, rtol=1e-12, atol=1e-13)
        # and W is not trivially 1 here
        assert np.std(quad) > 1e-2


def test_weight_parts_switch_off():
    st = g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.3], [0, 0, 0], [0, 0, 0]], grad_T=[0, 0, 0.2])
    model = pair_model(st)
    x1, x2, k = np.array([0.3, -1.0, 0.5]), np.array([-0.2, 0.4, 1.1]), np.array([0.0, 0.6, 0.8])
    full = weight_38_kernel(x1, x2, k, model.Lam, model.tau, model.alpha, True, True)
    only_L = weight_38_kernel(x1, x2, k, model.Lam, model.tau, model.alpha, True, False)
    only_T = weight_38_kernel(x1, x2, k, model.Lam, model.tau, model.alpha, False, True)
    assert abs((full - 1.0) - (only_L - 1.0) - (only_T - 1.0)) < 1e-15
    assert only_L != 1.0 and only_T != 1.0
