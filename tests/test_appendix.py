"""The collision rule (5)-(8), Carnahan-Starling (10) and the Appendix
integrals (A1)-(A11) of Jenkins & Savage (1983), checked by direct numerical
quadrature over the collision hemisphere k·c12 > 0 (and over velocities where
needed).

For every printed identity there is a test of the *correct* form (passes) and,
where the seed is misprinted, an assertion that the *printed* form is far off,
so each test proves its misprint.  See docs/errata.md (and docs/errata_appendix_details.md).

The hemisphere rule: k = h cos(theta) + i sin(theta) cos(phi) + j sin(theta) sin(phi)
(the paper's (A1), h = c12/|c12|) with Gauss-Legendre in cos(theta) on [0, 1]
and the trapezoid rule in phi; it is exact for polynomials in k of degree
< 2 N, so every integral below is computed exactly up to rounding.
"""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from numpy.polynomial.hermite_e import hermegauss
from numpy.polynomial.laguerre import laggauss
from numpy.polynomial.legendre import leggauss

from granmc.theory.closed_forms import closed_form
from granmc.theory.state import FlowState
from granmc.theory.g0 import g0

RNG = np.random.default_rng(1983)
NH = 12   # hemisphere rule: 12 x 24 nodes


@pytest.fixture(autouse=True)
def _fresh_rng():
    """Same random draws for a test whether it runs alone or with the others."""
    global RNG
    RNG = np.random.default_rng(1983)


def _frame(c12, twist=0.0):
    """Orthonormal (h, i, j) with h = c12/|c12|, i, j rotated by ``twist`` about h."""
    h = c12 / np.linalg.norm(c12)
    a = np.eye(3)[np.argmin(np.abs(h))]
    i = np.cross(h, a)
    i /= np.linalg.norm(i)
    j = np.cross(h, i)
    ct, st = math.cos(twist), math.sin(twist)
    return h, ct * i + st * j, -st * i + ct * j


def hemisphere(c12, n=NH, twist=0.0):
    """Nodes k (N,3), weights (sum 2 pi), and cos(theta), phi, frame, for k·c12 > 0."""
    h, i, j = _frame(c12, twist)
    x, w = leggauss(n)
    mu, wmu = 0.5 * (x + 1.0), 0.5 * w
    nphi = 2 * n
    phi = 2 * math.pi * (np.arange(nphi) + 0.5) / nphi
    MU, PHI = np.meshgrid(mu, phi, indexing="ij")
    W = np.repeat(wmu, nphi) * (2 * math.pi / nphi)
    MU, PHI = MU.ravel(), PHI.ravel()
    ST = np.sqrt(1 - MU**2)
    k = (MU[:, None] * h + (ST * np.cos(PHI))[:, None] * i + (ST * np.sin(PHI))[:, None] * j)
    return k, W, MU, PHI, (h, i, j)


def _rand_c12(mag):
    v = RNG.normal(size=3)
    return mag * v / np.linalg.norm(v)


def _relerr(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / np.abs(b).max())


def _sym(n=3):
    A = RNG.normal(size=(n, n))
    return 0.5 * (A + A.T)


# ---------------------------------------------------------------- collision rule

def _collide(c1, c2, k, e):
    """Post-collision velocities, eqs (5)-(6)."""
    J = 0.5 * (1 + np.asarray(e))[..., None] * np.einsum("...i,...i->...", k, c1 - c2)[..., None]
    return c1 - J * k, c2 + J * k


def _random_collisions(N=2000):
    c1, c2 = RNG.normal(size=(N, 3)) * 1.7, RNG.normal(size=(N, 3)) * 0.8 + 0.3
    k = RNG.normal(size=(N, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    e = RNG.uniform(0, 1, size=N)
    return c1, c2, k, e


def test_collision_rule_conserves_momentum_and_restitutes_normal_velocity():
    c1, c2, k, e = _random_collisions()
    c1p, c2p = _collide(c1, c2, k, e)
    assert np.allclose(c1p + c2p, c1 + c2, atol=1e-13)                               # (1)
    assert np.allclose(np.sum(k * (c1p - c2p), 1), -e * np.sum(k * (c1 - c2), 1), atol=1e-13)  # (3)


def test_eq8_energy_change_is_quarter_not_half():
    """(7) with (5)-(6): Delta E = (1/4) m (e^2-1)(k·c12)^2; printed (8) has 1/2."""
    m = 2.3
    c1, c2, k, e = _random_collisions()
    c1p, c2p = _collide(c1, c2, k, e)
    dE = 0.5 * m * (np.sum(c1p**2, 1) + np.sum(c2p**2, 1)) - 0.5 * m * (np.sum(c1**2, 1) + np.sum(c2**2, 1))
    kc = np.sum(k * (c1 - c2), 1)
    correct = 0.25 * m * (e**2 - 1) * kc**2
    printed = 0.5 * m * (e**2 - 1) * kc**2
    assert np.allclose(dE, correct, rtol=0, atol=1e-12 * np.abs(correct).max())
    mask = np.abs(correct) > 1e-3
    assert np.allclose(printed[mask] / dE[mask], 2.0)          # printed is twice the truth


def test_eq8_printed_energy_change_would_double_the_dissipation_40():
    """gamma (32) at equilibrium by quadrature over k and c12: the correct energy change
    reproduces (40); the printed (8) gives exactly twice (40)."""
    st = FlowState(nu=0.3, e=0.6, alpha=1.0, T=1.7, sigma=1.2, m=0.8)
    n, T, m, sig = st.n, st.T, st.m, st.sigma
    # radial c12 (Maxwellian of c12, variance 2T per component) in x = s^2/(4T):
    # s^2 ds = 4 T^{3/2} x^{1/2} dx, integrand s^3 x ... -> exact with Gauss-Laguerre in x
    x, wx = laggauss(10)
    s = 2 * np.sqrt(T * x)
    # the c12-directions are irrelevant (isotropic): use one direction, times 4 pi
    c12dir = np.array([0.3, -0.5, 0.81])
    k, wk, *_ = hemisphere(c12dir)
    h = c12dir / np.linalg.norm(c12dir)
    kc = (k @ h)[None, :] * s[:, None]                      # k·c12 (radial x k)
    # Q integrates to n^2 (2 pi T)^{-3} (pi T)^{3/2}; the c12 Gaussian to its normalisation
    norm = n**2 * (2 * math.pi * T) ** -3 * (math.pi * T) ** 1.5 * 4 * math.pi * 4 * T**1.5
    rad_w = wx * np.sqrt(x)                                  # x^{1/2} e^{-x} dx
    def gamma(dE_over_kc2):
        dE = dE_over_kc2 * kc**2
        # gamma = -(1/4) m sigma^2 ∫ (2 dE/m) f2 (k·c12) = -(1/2) sigma^2 ∫ dE f2 (k·c12)
        return -0.5 * sig**2 * g0(st.nu) * norm * float(rad_w @ (dE * kc) @ wk)
    g_true = gamma(0.25 * m * (st.e**2 - 1))
    g_printed = gamma(0.5 * m * (st.e**2 - 1))
    assert g_true == pytest.approx(closed_form(st).gamma, rel=1e-13)
    assert g_printed == pytest.approx(2 * closed_form(st).gamma, rel=1e-13)


# ---------------------------------------------------------------- (10)

def test_eq10_carnahan_starling_equals_compact_form():
    """(10) = (1 - nu/2)/(1-nu)^3.  Multiplied by (1-nu)^3 both sides are
    quadratics in nu, so agreement at 3 distinct rationals is a proof; we check 7."""
    for nu in [Fraction(0), Fraction(1, 7), Fraction(1, 3), Fraction(1, 2), Fraction(3, 5),
               Fraction(2, 3), Fraction(9, 10)]:
        lhs = 1 / (1 - nu) + 3 * nu / (2 * (1 - nu) ** 2) + nu**2 / (2 * (1 - nu) ** 3)
        assert lhs == (1 - nu / 2) / (1 - nu) ** 3
    nus = np.linspace(0.0, 0.95, 200)
    lhs = 1 / (1 - nus) + 3 * nus / (2 * (1 - nus) ** 2) + nus**2 / (2 * (1 - nus) ** 3)
    assert np.allclose(g0(nus), lhs, rtol=1e-14, atol=0)


# ---------------------------------------------------------------- (A1), (A2)

def test_A1_A2_parametrisation():
    """(A2): the rule integrates 1 to 2 pi over the hemisphere; (A1): k·c12 = |c12| cos(theta)
    (the printed 'c12·k = cos theta' omits the magnitude)."""
    c12 = _rand_c12(2.7)
    k, w, mu, phi, _ = hemisphere(c12)
    assert w.sum() == pytest.approx(2 * math.pi, rel=1e-15)
    assert np.allclose(np.linalg.norm(k, axis=1), 1.0)
    assert np.allclose(k @ c12, 2.7 * mu)
    assert np.all(k @ c12 > 0)
    assert not np.allclose(k @ c12, mu)                       # printed (A1) text


# ---------------------------------------------------------------- (A3)-(A6)

@pytest.mark.parametrize("mag", [0.4, 2.7])
def test_A3_correct_is_c12_squared_times_vector(mag):
    c12 = _rand_c12(mag)
    k, w, mu, phi, (h, i, j) = hemisphere(c12)
    lhs = (w * (k @ c12) ** 3) @ k
    middle = mag**3 * (w * mu**4).sum() * h                     # c12^3 ∫∫ h cos^4 sin
    correct = 2 * math.pi / 5 * mag**2 * c12
    printed = 2 * math.pi / 5 * mag**3 * c12
    assert _relerr(lhs, correct) < 1e-14
    assert _relerr(middle, correct) < 1e-14                     # the middle step is right
    assert _relerr(printed, lhs) > 0.5                          # printed RHS: extra factor |c12|


@pytest.mark.parametrize("mag", [0.4, 2.7])
def test_A4_correct_is_c12_squared_times_v_dot_c12(mag):
    c12 = _rand_c12(mag)
    v = RNG.normal(size=3)
    k, w, mu, phi, (h, i, j) = hemisphere(c12)
    lhs = float(w @ ((k @ v) * (k @ c12) ** 3))
    middle = mag**3 * (v @ h) * float(w @ mu**4)
    correct = 2 * math.pi / 5 * mag**2 * (v @ c12)
    printed = 2 * math.pi / 5 * mag**3 * (v @ c12)
    assert lhs == pytest.approx(correct, rel=1e-13)
    assert middle == pytest.approx(correct, rel=1e-13)
    assert abs(printed - lhs) > 0.5 * abs(lhs)


def test_A5_as_printed():
    mag = 2.3
    c12 = _rand_c12(mag)
    v = RNG.normal(size=3)
    k, w, mu, phi, (h, i, j) = hemisphere(c12, twist=0.7)
    lhs = float(w @ ((k @ v) ** 2 * (k @ c12) ** 3))
    st2 = 1 - mu**2
    middle = mag**3 * float(w @ (((v @ h) ** 2 * mu**2 + (v @ i) ** 2 * st2 * np.cos(phi) ** 2
                                  + (v @ j) ** 2 * st2 * np.sin(phi) ** 2) * mu**3))
    rhs = math.pi / 12 * mag**3 * (4 * (v @ h) ** 2 + (v @ i) ** 2 + (v @ j) ** 2)
    assert lhs == pytest.approx(rhs, rel=1e-13)
    assert middle == pytest.approx(rhs, rel=1e-13)


def _A6_bracket(v, h, i, j):
    """The bracket [...] of the printed right-hand side of (A6)."""
    o = np.outer
    vh, vi, vj = v @ h, v @ i, v @ j
    return (vh**2 * (15 * o(h, h) + 3 * o(i, i) + 3 * o(j, j))
            + 6 * vh * vi * (o(h, i) + o(i, h)) + 6 * vh * vj * (o(h, j) + o(j, h))
            + 2 * vi * vj * (o(i, j) + o(j, i))
            + vi**2 * (3 * o(h, h) + o(j, j) + 3 * o(i, i))
            + vj**2 * (3 * o(h, h) + 3 * o(j, j) + o(i, i)))


def _A6_middle_braces(v, k, mu, phi, h, i, j):
    """The braces {...} of the printed middle line of (A6), per node (N,3,3)."""
    o = lambda a, b: np.einsum("n,i,j->nij", np.ones_like(mu), a, b)
    st2 = 1 - mu**2
    c2, s2 = np.cos(phi) ** 2, np.sin(phi) ** 2
    vh, vi, vj = v @ h, v @ i, v @ j
    diagk = (mu**2)[:, None, None] * o(h, h) + (st2 * c2)[:, None, None] * o(i, i) \
        + (st2 * s2)[:, None, None] * o(j, j)
    diagv = vh**2 * mu**2 + vi**2 * st2 * c2 + vj**2 * st2 * s2
    cross = 2 * vh * ((o(h, i) + o(i, h)) * (vi * c2)[:, None, None]
                      + (o(h, j) + o(j, h)) * (vj * s2)[:, None, None]) * (st2 * mu**2)[:, None, None]
    ij = 2 * (o(i, j) + o(j, i)) * (vi * vj * st2**2 * s2 * c2)[:, None, None]
    return diagk * diagv[:, None, None] + cross + ij


def test_A6_needs_kc12_squared_and_c12_squared():
    """Printed (A6): ∫ k⊗k (v·k)^2 (k·c12) dk = c12 ∫∫{...} cos(theta) sin(theta)
    = (2pi/105) c12 [...].  The first two members agree with each other, but not
    with the right-hand side; the right-hand side is correct for the integrand
    with (k·c12)^2, i.e. ∫ k⊗k (v·k)^2 (k·c12)^2 dk = c12^2 ∫∫{...} cos^2(theta)
    sin(theta) = (2pi/105) c12^2 [...] -- the form used in (A9)."""
    mag = 1.9
    c12 = _rand_c12(mag)
    v = RNG.normal(size=3)
    k, w, mu, phi, (h, i, j) = hemisphere(c12, twist=0.3)
    kk = np.einsum("ni,nj->nij", k, k)
    vk2 = (k @ v) ** 2
    kc = k @ c12
    braces = _A6_middle_braces(v, k, mu, phi, h, i, j)
    # (the braces are k⊗k (v·k)^2 with the terms odd in cos/sin(phi) dropped)
    rhs_bracket = 2 * math.pi / 105 * _A6_bracket(v, h, i, j)

    lhs_printed = np.einsum("n,nij->ij", w * vk2 * kc, kk)
    mid_printed = mag * np.einsum("n,nij->ij", w * mu, braces)
    rhs_printed = mag * rhs_bracket
    assert _relerr(mid_printed, lhs_printed) < 1e-13          # printed LHS = printed middle
    assert _relerr(rhs_printed, lhs_printed) > 0.1            # ... but != printed RHS

    lhs_ok = np.einsum("n,nij->ij", w * vk2 * kc**2, kk)
    mid_ok = mag**2 * np.einsum("n,nij->ij", w * mu**2, braces)
    rhs_ok = mag**2 * rhs_bracket
    assert _relerr(lhs_ok, rhs_ok) < 1e-13
    assert _relerr(mid_ok, rhs_ok) < 1e-13
    # not a mere prefactor: the printed LHS is not proportional to the bracket
    ratio = lhs_printed / rhs_bracket
    assert np.nanmax(ratio) - np.nanmin(ratio) > 0.05 * np.abs(ratio).max()


def test_A6_printed_rhs_with_cos_theta_only_is_wrong_coefficient():
    """With the printed cos(theta) the (v·h)^2 h⊗h coefficient is pi/3, not 2pi/7 = 30pi/105."""
    k, w, mu, phi, _ = hemisphere(np.array([0.0, 0.0, 1.0]))
    assert float(w @ mu**5) == pytest.approx(math.pi / 3, rel=1e-14)      # printed cos(theta)
    assert float(w @ mu**6) == pytest.approx(2 * math.pi / 7, rel=1e-14)  # cos^2(theta)
    assert abs(math.pi / 3 - 30 * math.pi / 105) > 0.1


# ---------------------------------------------------------------- (A7)

def test_A7_as_printed():
    c1, c2, k, e = _random_collisions()
    u = RNG.normal(size=(c1.shape[0], 3))
    c1p, _ = _collide(c1, c2, k, e)
    lhs = np.sum((c1p - u) ** 2, 1) - np.sum((c1 - u) ** 2, 1)
    Q = 0.5 * (c1 + c2)
    kc = np.sum(k * (c1 - c2), 1)
    rhs = -(1 + e) * np.sum((Q - u) * k, 1) * kc - 0.25 * (1 - e**2) * kc**2
    assert np.allclose(lhs, rhs, rtol=0, atol=1e-12 * np.abs(lhs).max())


# ---------------------------------------------------------------- (A8), (A9)

@pytest.mark.parametrize("mag", [0.5, 2.2])
def test_A8_as_printed(mag):
    c12 = _rand_c12(mag)
    D = _sym()
    k, w, *_ = hemisphere(c12, twist=1.1)
    kDk = np.einsum("ni,ij,nj->n", k, D, k)
    lhs = float(w @ (kDk * (k @ c12) ** 3))
    rhs = math.pi / 12 * mag * (3 * c12 @ D @ c12 + mag**2 * np.trace(D))
    assert lhs == pytest.approx(rhs, rel=1e-13)


@pytest.mark.parametrize("mag", [0.5, 2.2])
def test_A9_last_terms_need_c12_squared(mag):
    c12 = _rand_c12(mag)
    D = _sym() + 0.8 * np.eye(3)        # with a trace
    k, w, *_ = hemisphere(c12, twist=0.4)
    kDk = np.einsum("ni,ij,nj->n", k, D, k)
    lhs = np.einsum("n,ni,nj->ij", w * kDk * (k @ c12) ** 2, k, k)
    I = np.eye(3)
    Dc = D @ c12
    trD = np.trace(D)
    common = (2 * trD * np.outer(c12, c12) + 2 * (c12 @ Dc) * I
              + 4 * (np.outer(c12, Dc) + np.outer(Dc, c12)))
    correct = 2 * math.pi / 105 * (common + mag**2 * (trD * I + 2 * D))
    printed = 2 * math.pi / 105 * (common + (trD * I + 2 * D))
    assert _relerr(lhs, correct) < 1e-13
    assert _relerr(printed, lhs) > 0.1


# ---------------------------------------------------------------- (A10), (A11)

def _f1(c, n, u, T):
    """Maxwellian (35)/(39)."""
    return n * (2 * math.pi * T) ** -1.5 * np.exp(-np.sum((c - u) ** 2, -1) / (2 * T))


def test_A10_as_printed():
    n, T = 1.7, 0.9
    u = np.array([0.3, -0.2, 0.5])
    c1, c2 = RNG.normal(size=(500, 3)) + u, RNG.normal(size=(500, 3)) * 1.3
    Q, c12 = 0.5 * (c1 + c2), c1 - c2
    lhs = _f1(c1, n, u, T) * _f1(c2, n, u, T)
    rhs = n**2 / (2 * math.pi * T) ** 3 * np.exp(
        -(2 * np.sum((Q - u) ** 2, 1) + 0.5 * np.sum(c12**2, 1)) / (2 * T))
    assert np.allclose(lhs, rhs, rtol=1e-13, atol=0)
    # and it integrates to n^2 over (Q, c12) (unit Jacobian): Gauss-Hermite in each
    x, wx = hermegauss(8)
    wx = wx / math.sqrt(2 * math.pi)
    # Q - u has variance T/2, c12 variance 2T per component: total = n^2 * (product of 1s)
    Qs = u + math.sqrt(T / 2) * np.stack(np.meshgrid(x, x, x, indexing="ij"), -1).reshape(-1, 3)
    Cs = math.sqrt(2 * T) * np.stack(np.meshgrid(x, x, x, indexing="ij"), -1).reshape(-1, 3)
    W3 = np.einsum("a,b,c->abc", wx, wx, wx).ravel()
    # ratio f/Gaussian-densities is constant, so the rule is exact
    dens = lambda z, var: (2 * math.pi * var) ** -1.5 * np.exp(-np.sum(z**2, -1) / (2 * var))
    f = lambda Qv, Cv: n**2 / (2 * math.pi * T) ** 3 * np.exp(
        -(2 * np.sum((Qv - u) ** 2, -1) + 0.5 * np.sum(Cv**2, -1)) / (2 * T))
    tot = np.einsum("a,b,ab->", W3, W3, f(Qs[:, None], Cs[None, :])
                    / (dens(Qs[:, None] - u, T / 2) * dens(Cs[None, :], 2 * T)))
    assert tot == pytest.approx(n**2, rel=1e-13)


def test_A11_sign_and_factor():
    """ln(f20/f10) = +(1/T)(Q-u)·c12; printed -(1/(2T))(Q-u)·c12."""
    n, T = 0.8, 1.4
    u = np.array([-0.4, 0.1, 0.9])
    c1, c2 = RNG.normal(size=(500, 3)), RNG.normal(size=(500, 3)) + 0.5
    Q, c12 = 0.5 * (c1 + c2), c1 - c2
    lhs = np.log(_f1(c2, n, u, T) / _f1(c1, n, u, T))
    correct = np.sum((Q - u) * c12, 1) / T
    printed = -np.sum((Q - u) * c12, 1) / (2 * T)
    assert np.allclose(lhs, correct, rtol=0, atol=1e-12)
    big = np.abs(correct) > 0.1
    assert np.allclose(printed[big] / lhs[big], -0.5)         # wrong sign and factor 2


def test_A11_gradient_term_of_38():
    """(sigma/2)(k·∇) ln(f20/f10), with ∇ acting on linear fields n, u, T (u(r) = 0),
    by central differences, equals -(sigma/2T) c12·(L k) - (sigma/2T^2)(c12·Cbar)(k·∇T),
    the form implied by the corrected (A11); the density gradient cancels; the
    printed (A11) would give -1/2 of it."""
    sig, n0, T0 = 1.3, 0.9, 1.1
    L = RNG.normal(size=(3, 3))
    gT, gn = RNG.normal(size=3), RNG.normal(size=3)
    fields = lambda x: (n0 + gn @ x, L @ x, T0 + gT @ x)
    k = RNG.normal(size=3)
    k /= np.linalg.norm(k)
    c1, c2 = RNG.normal(size=(50, 3)), RNG.normal(size=(50, 3))
    lnratio = lambda x: np.log(_f1(c2, *fields(x)) / _f1(c1, *fields(x)))
    hstep = 1e-5
    fd = 0.5 * sig * (lnratio(hstep * k) - lnratio(-hstep * k)) / (2 * hstep)
    c12, Cbar = c1 - c2, 0.5 * (c1 + c2)
    W1 = -(sig / (2 * T0)) * (c12 @ (L @ k)) - sig / (2 * T0**2) * np.sum(c12 * Cbar, 1) * (k @ gT)
    assert np.allclose(fd, W1, rtol=1e-8, atol=1e-9)
    # with the printed (A11), ln(f20/f10) = -(1/2T)(Q-u)·c12, the same term is -W1/2
    lnp = lambda x: -np.sum((Cbar - fields(x)[1]) * c12, 1) / (2 * fields(x)[2])
    fdp = 0.5 * sig * (lnp(hstep * k) - lnp(-hstep * k)) / (2 * hstep)
    assert np.allclose(fdp, -0.5 * W1, rtol=1e-7, atol=1e-9)
    assert np.abs(fdp - W1).max() > 0.5 * np.abs(W1).max()
