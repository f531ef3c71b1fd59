"""Deterministic reference quadrature (granmc.integrals.quadrature) against the closed forms
(40)-(42), and the exact pair distribution (37) against the linear one (38)."""
from __future__ import annotations

import dataclasses
import math

import mpmath
import numpy as np
import pytest

from granmc.theory.closed_forms import closed_form, kappa, transport_coefficients
from granmc.theory.state import FlowState
from granmc.integrals.quadrature import DEFAULT_ORDER, QuadratureResult, half_range_rule, reference
import granmc as g

# (nu, e, alpha, T, sigma, m): includes e = 0, e = 1, T = 1e-8 and T = 1e8
STATES = [
    (0.30, 0.8, 1.0, 1.0, 1.0, 1.0),
    (0.05, 0.0, 0.0, 1e-8, 2.0, 0.5),
    (0.55, 1.0, 2.5, 1e8, 0.3, 3.0),
    (0.45, 0.5, 1.0, 3.7, 1.0, 1.0),
    (0.62, 0.95, 0.4, 0.02, 5.0, 7.0),
]

_RNG = np.random.default_rng(20260613)
_LFULL = _RNG.normal(size=(3, 3))        # a full, non-symmetric velocity gradient
_GT = _RNG.normal(size=3)


def _flow(kind: str, T: float, sigma: float):
    """(grad_u, grad_T) with gradients of order sqrt(T)/sigma and T/sigma."""
    G = 0.7 * math.sqrt(T) / sigma
    L = np.zeros((3, 3))
    gT = np.zeros(3)
    if kind == "shear":
        L[0, 2] = G
    elif kind == "dilatation":
        L = G * np.diag([1.0, 0.6, -0.3])
    elif kind == "gradT":
        gT = 0.5 * T / sigma * np.array([0.3, -0.8, 0.5])
    elif kind == "mixed":
        L = G * _LFULL / np.linalg.norm(_LFULL)
        gT = 0.5 * T / sigma * _GT / np.linalg.norm(_GT)
    else:  # pragma: no cover
        raise KeyError(kind)
    return L, gT


def _scales(st: FlowState):
    """Scales of P, q and gamma for relative comparisons."""
    tc = transport_coefficients(st.nu, st.e, st.alpha, st.T, st.sigma, st.m)
    D = st.D
    trD = float(np.trace(D))
    sP = max(tc.pressure, tc.shear_viscosity * np.abs(trD * np.eye(3) + 2 * D).max())
    k = tc.conductivity
    sq = k * max(float(np.linalg.norm(st.grad_T)), st.T / st.sigma)
    # gamma without its factor (1 - e), so that e = 1 (gamma = 0) is meaningful
    sg = k * (12 * st.T + (3 * math.pi + 4 * st.alpha) * st.sigma
              * math.sqrt(st.T / math.pi) * abs(trD)) / (2 * st.sigma**2)
    return sP, sq, sg


def _rel_errors(res, st):
    cf = closed_form(st)
    sP, sq, sg = _scales(st)
    return (np.abs(res.P - cf.P).max() / sP, np.abs(res.q - cf.q).max() / sq,
            abs(res.gamma - cf.gamma) / sg)


@pytest.mark.parametrize("kind", ["shear", "dilatation", "gradT", "mixed"])
@pytest.mark.parametrize("params", STATES)
def test_linear_quadrature_equals_closed_forms(kind, params):
    nu, e, alpha, T, sigma, m = params
    L, gT = _flow(kind, T, sigma)
    st = FlowState(nu=nu, e=e, alpha=alpha, T=T, grad_u=L, grad_T=gT, sigma=sigma, m=m)
    res = reference(st)
    eP, eq, eg = _rel_errors(res, st)
    assert eP < 1e-11 and eq < 1e-11 and eg < 1e-11, (eP, eq, eg)
    # the gradient parts on their own scales, too
    cf = closed_form(st)
    tc = transport_coefficients(nu, e, alpha, T, sigma, m)
    dev = res.P - tc.pressure * np.eye(3)
    dev_cf = cf.P - tc.pressure * np.eye(3)
    if np.abs(dev_cf).max() > 0:
        assert np.abs(dev - dev_cf).max() < 1e-10 * np.abs(dev_cf).max()
    if np.any(gT):
        assert np.abs(res.q - cf.q).max() < 1e-11 * np.abs(cf.q).max()
    # the estimate compares two orders that are both exact for (38)
    assert res.error_P < 1e-12 * _scales(st)[0]
    assert res.error_gamma < 1e-12 * _scales(st)[2]


def test_linear_is_exact_from_order_3():
    """Documented exactness: order >= 3 integrates (38) exactly (degree 4 in t); order 2 does not."""
    st = FlowState(nu=0.4, e=0.3, alpha=1.7, T=2.0, grad_u=_LFULL, grad_T=_GT, m=1.3)
    for o in (3, 4, 5, 8):
        assert max(_rel_errors(reference(st, order=o), st)) < 1e-13
    assert max(_rel_errors(reference(st, order=2), st)) > 1e-3


def test_result_type_and_timing():
    st = FlowState(nu=0.4, e=0.7, grad_u=_LFULL, grad_T=_GT)
    reference(st)          # warm the node caches
    res = reference(st)
    assert isinstance(res, QuadratureResult)
    assert res.P.shape == (3, 3) and res.q.shape == (3,) and isinstance(res.gamma, float)
    assert res.order == DEFAULT_ORDER["linear"] and res.lower_order < res.order
    assert res.nodes > 0 and res.f2 == "linear"
    assert set(res.error) == {"P", "q", "gamma"}
    assert res.seconds < 0.5          # measured ~10 ms
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.gamma = 0.0               # type: ignore[misc]
    with pytest.raises(ValueError):
        res.P[0, 0] = 1.0


def test_equilibrium_values():
    """Zero gradients: P = p I with p = 2(1+e) rho nu g0 T, q = 0, gamma = 6(1-e) kappa T/sigma^2."""
    st = FlowState(nu=0.35, e=0.6, alpha=1.0, T=2.0, sigma=1.3, m=0.7)
    res = reference(st)
    from granmc.theory.g0 import g0
    p = 2 * (1 + st.e) * st.rho * st.nu * g0(st.nu) * st.T
    assert np.allclose(res.P, p * np.eye(3), rtol=0, atol=1e-14 * p)
    assert np.abs(res.q).max() < 1e-15 * p
    k = kappa(st.nu, st.e, st.T, st.sigma, st.m)
    assert res.gamma == pytest.approx(6 * (1 - st.e) * k * st.T / st.sigma**2, rel=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("f2", ["linear", "exact"])
def test_antisymmetric_part_of_grad_u_does_not_contribute(f2):
    W = np.array([[0.0, 0.9, -0.4], [-0.9, 0.0, 0.7], [0.4, -0.7, 0.0]])   # rotation
    D = np.array([[0.3, 0.2, 0.0], [0.2, -0.1, 0.25], [0.0, 0.25, 0.15]])
    gT = np.array([0.2, -0.1, 0.3])
    base = dict(nu=0.4, e=0.75, alpha=1.3, T=1.5, grad_T=gT)
    r_D = reference(FlowState(grad_u=D, **base), f2=f2)
    r_L = reference(FlowState(grad_u=D + W, **base), f2=f2)
    r_W = reference(FlowState(grad_u=W, **base), f2=f2)
    r_0 = reference(FlowState(**base), f2=f2)
    sP = r_0.P[0, 0]
    assert np.abs(r_L.P - r_D.P).max() < 1e-13 * sP
    assert np.abs(r_L.q - r_D.q).max() < 1e-13 * sP
    assert abs(r_L.gamma - r_D.gamma) < 1e-13 * r_0.gamma
    assert np.abs(r_W.P - r_0.P).max() < 1e-13 * sP
    assert abs(r_W.gamma - r_0.gamma) < 1e-13 * r_0.gamma
    # the rotation alone is far from negligible pointwise: |W| ~ |D|, so this is a real test
    assert np.abs(r_D.P - r_0.P).max() > 1e-3 * sP


def _mixed_unit():
    rng = np.random.default_rng(7)
    L, gT, gn = rng.normal(size=(3, 3)), rng.normal(size=3), rng.normal(size=3)
    return L / np.linalg.norm(L), gT / np.linalg.norm(gT), gn / np.linalg.norm(gn)


@pytest.mark.slow
def test_exact_equals_linear_without_gradients():
    st = FlowState(nu=0.5, e=0.9, alpha=0.7, T=0.3)
    ex, li = reference(st, f2="exact"), reference(st)
    assert np.abs(ex.P - li.P).max() < 1e-14 * li.P[0, 0]
    assert abs(ex.gamma - li.gamma) < 1e-14 * li.gamma


@pytest.mark.slow
def test_exact_minus_linear_is_second_order_in_the_gradients():
    L, gT, gn = _mixed_unit()
    base = dict(nu=0.4, e=0.7, alpha=1.2, T=1.3, sigma=1.1, m=0.9)
    eps = np.array([0.0025, 0.005, 0.01, 0.02])
    d = []
    for s in eps:
        st = FlowState(grad_u=s * L, grad_T=s * gT, grad_nu=s * gn, **base)
        ex, li = reference(st, f2="exact", order=16), reference(st)
        assert max(ex.error.values()) < 1e-12
        d.append([np.linalg.norm(ex.P - li.P), np.linalg.norm(ex.q - li.q),
                  abs(ex.gamma - li.gamma)])
    d = np.array(d)
    # observed order from successive halvings, for each of P, q, gamma
    orders = np.log2(d[1:] / d[:-1])
    # (q has a relatively large eps^3 term: its observed order is 1.98 -> 1.89)
    assert np.all(np.abs(orders[0] - 2.0) < 0.03), orders
    assert np.all(np.abs(orders - 2.0) < 0.15), orders
    assert np.all(np.abs(orders[0] - 2.0) <= np.abs(orders[-1] - 2.0)), orders   # -> 2
    # and the difference is not small by accident: it is O(1) * eps^2 relative to p
    p = transport_coefficients(base["nu"], base["e"], base["alpha"], base["T"],
                               base["sigma"], base["m"]).pressure
    assert 1e-3 < d[0, 0] / (eps[0] ** 2 * p) < 10


@pytest.mark.slow
@pytest.mark.parametrize("strength", [0.3, 1.0])
def test_exact_model_converges_in_order(strength):
    L, gT, gn = _mixed_unit()
    st = FlowState(nu=0.4, e=0.7, alpha=1.2, T=1.3, sigma=1.1, m=0.9,
                   grad_u=strength * L, grad_T=strength * gT, grad_nu=0.5 * strength * gn)
    ref = reference(st, f2="exact", order=32)
    p = ref.P[0, 0]
    errs = []
    for o in (4, 6, 8, 12):
        r = reference(st, f2="exact", order=o)
        errs.append(max(np.abs(r.P - ref.P).max(), np.abs(r.q - ref.q).max(),
                        abs(r.gamma - ref.gamma)) / p)
    for a, b in zip(errs, errs[1:]):                  # spectral convergence down to rounding
        assert b < a or b < 1e-13, errs
    assert errs[0] > 1e-8 and errs[3] < 1e-10, errs
    # default order: converged, and the reported estimate says so
    r = reference(st, f2="exact")
    assert r.order == DEFAULT_ORDER["exact"]
    assert max(r.error.values()) < 1e-12 * p
    assert np.abs(r.P - ref.P).max() < 1e-12 * p
    # a low order reports an estimate at least as large as its real error
    r6 = reference(st, f2="exact", order=6)
    true6 = max(np.abs(r6.P - ref.P).max(), np.abs(r6.q - ref.q).max(), abs(r6.gamma - ref.gamma))
    assert max(r6.error.values()) >= true6


@pytest.mark.rounding
@pytest.mark.parametrize("n", [1, 3, 8, 20, 40])
def test_half_range_rule_moments(n):
    # Nodes and weights come from LAPACK's tridiagonal eigensolver, whose last
    # bits depend on the BLAS kernel; t^k turns a relative node error d into
    # k d.  Allowed: 64 k eps (+ 2e-14); the worst measured across OpenBLAS
    # kernels (scripts/rounding_matrix.py) is 2.1e-13 = 33 k eps at n = 40, k = 29.
    t, w = half_range_rule(n)
    assert np.all(t > 0) and np.all(w > 0)
    eps = np.finfo(float).eps
    for k in range(min(2 * n, 30)):
        exact = float(mpmath.mpf(2) ** (mpmath.mpf(k - 1) / 2) * mpmath.gamma(mpmath.mpf(k + 1) / 2))
        assert float(np.dot(w, t**k)) == pytest.approx(exact, rel=64 * k * eps + 2e-14)


def test_validation_errors():
    st = FlowState(nu=0.3, e=0.9, T=2.0, sigma=0.5)
    with pytest.raises(ValueError, match="f2"):
        reference(st, f2="quadratic")
    for bad in (1, 0, 65, 2.5, True, "8"):
        with pytest.raises(ValueError, match="order"):
            reference(st, order=bad)
    with pytest.raises(ValueError, match="FlowState"):
        reference({"nu": 0.3, "e": 0.9})
    # T1 = T - (sigma/2) k.grad_T must stay > 0: |grad_T| < 2 T / sigma = 8
    with pytest.raises(ValueError, match=r"grad_T.*\[0, 2 T/sigma\) = \[0, 8\)"):
        reference(st.replace(grad_T=[0.0, 8.0, 0.0]), f2="exact")
    reference(st.replace(grad_T=[0.0, 7.9, 0.0]), f2="exact", order=4)   # allowed
    # n1 = n (1 - sigma k.grad_nu / (2 nu)) must stay >= 0: |grad_nu| <= 2 nu / sigma = 1.2
    with pytest.raises(ValueError, match=r"grad_nu.*\[0, 1\.2\]"):
        reference(st.replace(grad_nu=[1.0, 0.0, 1.0]), f2="exact")
    reference(st.replace(grad_nu=[1.2, 0.0, 0.0]), f2="exact", order=4)  # allowed (n1 = 0)
    # the linear model has no such restriction
    reference(st.replace(grad_T=[0.0, 80.0, 0.0], grad_nu=[5.0, 0, 0]))


@pytest.mark.slow
@pytest.mark.parametrize("T", [1e-200, 1e200])
def test_reference_quadrature_extreme_temperature(T):
    st = g.FlowState(nu=0.3, e=0.8, T=T)
    for f2 in ("linear", "exact"):
        try:
            r = reference(st, f2=f2)
        except ValueError as exc:
            assert "T" in str(exc)
        else:
            assert np.all(np.isfinite(r.P)) and math.isfinite(r.gamma)
