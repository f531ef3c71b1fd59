"""Deterministic reference quadrature of the collision integrals (28), (30), (32).

This module evaluates, by tensor-product Gauss quadrature and without any
sampling, the collisional pressure tensor, energy flux and dissipation of
Jenkins & Savage (1983)

    P     = -(1/2) m sigma^3 ∫ (c1' - c1) ⊗ k      f2 (c12·k) dk dc1 dc2     (28)
    q     = -(1/4) m sigma^3 ∫ k (C1'^2 - C1^2)    f2 (c12·k) dk dc1 dc2     (30)
    gamma = -(1/4) m sigma^2 ∫ (c1'^2 + c2'^2 - c1^2 - c2^2) f2 (c12·k) dk dc1 dc2   (32)

over impending collisions, c12·k > 0, with the post-collision velocities
computed explicitly from the collision rule (5)-(6),

    c1' = c1 - (1/2)(1+e)(k·c12) k,     c2' = c2 + (1/2)(1+e)(k·c12) k,

(never from a printed energy-change shortcut such as eq (8), which is
misprinted).  The mean velocity vanishes at the contact point r, so C = c there.

Two pair distributions are available (``f2=``):

``"linear"``
    The first-order (Taylor-truncated) form (38),
    ``f2 = g0 f10 f20 W`` with the isotropic Maxwellians (39) and

        W = 1 - alpha sigma (k·L k)/(pi T)^{1/2} - sigma/(2T) c12·(L k)
              - sigma/(2T^2) (c12·Cbar)(k·grad T),          Cbar = (c1+c2)/2,

    i.e. (sigma/2)(k·∇) ln(f20/f10) evaluated with the *corrected* (A11),
    ln(f20/f10) = +(1/T)(Q-u)·c12.  The density gradient cancels.  For this
    model the quadrature is exact up to rounding (see "Exactness" below), so it
    reproduces the closed forms (40)-(42) to ~1e-14.
``"exact"``
    The product form (37) for linear mean fields, with no Taylor truncation:
    particle 1 at r - sigma k/2 with u1 = -(sigma/2) L k,
    T1 = T - (sigma/2) k·grad T, n1 = n (1 - sigma k·grad nu/(2 nu)), particle 2
    at r + sigma k/2 with the opposite signs, and
    ``f2 = g0(nu) [1 - alpha sigma k·L k/(pi T)^{1/2}] f1(c1; n1,u1,T1) f1(c2; n2,u2,T2)``
    (Maxwellians (35); nu and T of g taken at the contact point).  It agrees
    with ``"linear"`` to O(gradient^2).  Convergence in ``order`` is spectral
    (measured, gradients sigma|L| ~ T^{1/2}, sigma|grad T| ~ T: error ~1e-8 at
    order 8, ~1e-13 at order 12, rounding from 16 on; default 20) and the
    returned error estimate is the difference to a lower order.

Quadrature layout (both models)
-------------------------------
By Fubini the domain {k ∈ S^2, (c1, c2) ∈ R^6 : k·c12 > 0} is integrated with
k outermost over the *whole* sphere and, for each k, the velocities over the
half-space k·c12 > 0.  For fixed k both velocity distributions are Gaussians,
``c_i = u_i + s_i z_i`` with ``s_i = T_i^{1/2}`` and z_i standard normal
(for ``"linear"``: u_i = 0, s_i = T^{1/2}, and W is a polynomial factor).
Write ``z_i = x_i k + p_i1 e1 + p_i2 e2`` with an orthonormal frame
(k, e1, e2) and rotate the two normal components,

    zeta = (s1 x1 - s2 x2)/S,   omega = (s2 x1 + s1 x2)/S,   S = (T1 + T2)^{1/2},

so that ``k·c12 = k·(u1-u2) + S zeta`` and the collision condition is the
single half-line ``zeta > beta = -k·(u1-u2)/S``.  With ``zeta = beta + t``:

* t ∈ [0, ∞): Gauss rule for the weight exp(-t^2/2) on the half line
  ("half-range Hermite"), built once by the Lanczos/Stieltjes procedure on a
  fine Gauss-Legendre discretisation and Golub-Welsch (:func:`half_range_rule`);
  the shift enters as the factor exp(-t beta - beta^2/2) (beta = 0 for
  ``"linear"``);
* omega and the four perpendicular components p: probabilists' Gauss-Hermite;
* k: Gauss-Legendre in cos(theta) times the trapezoid rule in phi.

Exactness (``"linear"``)
~~~~~~~~~~~~~~~~~~~~~~~~
With u_i = 0 and T_i = T every factor of the integrand -- the flux factor
k·c12 = S t, the moment (c1'-c1), C1'^2 - C1^2, the energy change (all from
(5)-(6)) and W -- is a polynomial in (t, omega, p) of degree <= 4 in t, <= 3 in
omega and <= 2 in each p.  The half-range rule with ``order`` nodes is exact to
degree 2*order-1, 3-point Gauss-Hermite to degree 5 and 2-point to degree 3.
After the (exact) p-integration the perpendicular frame enters only through
rotation invariants (e1⊗e1 + e2⊗e2 = I - k⊗k), so the k-integrand is a
polynomial in the components of k, of degree <= 4 (P: k⊗k times k·Lk;
q: k times k·grad T times a scalar; gamma: k·Lk).  Gauss-Legendre with
``order`` nodes in cos(theta) and ``2*order`` trapezoid points in phi integrate
polynomials in k of degree <= 2 order - 1 exactly.  Hence every order >= 3 is
exact up to rounding (measured: order 2 is off by O(1), orders 3-8 agree with
(40)-(42) to ~1e-15 relative for T from 1e-8 to 1e8); the default 6 and its
comparison order 4 both are, so the error estimate is ~1e-15.

g0 is the model the state carries (``state.g0``).

Two routes on purpose.  W of (38) is coded here (:func:`_weight_38`, physical
velocities, numpy) independently of the MC/RQMC kernels' coding
(:func:`granmc.theory.f2.weight_38_kernel`, reduced velocities, numba); and the
exact (37) weight and Maxwellian shifts are coded here independently of
``granmc.integrals.samplers._chunk_exact``.  ``tests/test_f2.py``
checks that the two W codings agree pointwise, and the MC-vs-quadrature tests
check the integrals.

Units: reduced (m = sigma = 1) unless the state says otherwise;
n = 6 nu/(pi sigma^3), rho = m n (see :mod:`granmc.theory.state`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.polynomial.hermite_e import hermegauss
from numpy.polynomial.legendre import leggauss
from scipy.linalg import eigh_tridiagonal

from ..errors import InputError
from ..results import OUTPUT_NAMES, Result, flatten
from ..theory.state import FlowState

__all__ = ["QuadratureResult", "reference", "half_range_rule", "DEFAULT_ORDER"]

#: Default ``order`` per pair-distribution model.
DEFAULT_ORDER = {"linear": 6, "exact": 20}

_N_OMEGA = 3  # Gauss-Hermite nodes for omega (exact to degree 5)
_N_PERP = 2   # Gauss-Hermite nodes per perpendicular component (exact to degree 3)
_MAX_ORDER = 64
_PANEL_NODES = 32
_CHUNK_POINTS = 400_000   # quadrature points per vectorised block


@dataclass(frozen=True, repr=False)
class QuadratureResult(Result):
    """Collisional P, q and gamma from :func:`reference`.

    Follows :class:`granmc.results.Result`: ``components()`` gives
    ``{name: (value, error)}`` with the per-component error estimate
    ``|order - lower_order|``; ``inputs``, ``warnings`` (empty) and ``to_dict()``.

    Attributes
    ----------
    P : ndarray, shape (3, 3)
        Collisional pressure tensor, eq (28).
    q : ndarray, shape (3,)
        Collisional flux of fluctuation energy, eq (30).
    gamma : float
        Collisional rate of dissipation per unit volume, eq (32).
    order : int
        Quadrature order used (Gauss-Legendre nodes in cos(theta); the
        half-range rule also has ``order`` nodes and the phi rule ``2 order``).
    lower_order : int
        Order of the comparison evaluation behind the error estimates.
    nodes : int
        Number of quadrature points of the ``order`` evaluation.
    seconds : float
        Wall time of the whole call (both evaluations).
    error_P, error_q, error_gamma : float
        Error estimates: max absolute difference between the ``order`` and
        ``lower_order`` results (conservative: it bounds the error of the lower
        order rather than of the returned one).
    f2 : str
        The pair-distribution model, ``"linear"`` (38) or ``"exact"`` (37).
    """

    P: np.ndarray
    q: np.ndarray
    gamma: float
    order: int
    lower_order: int
    nodes: int
    seconds: float
    error_P: float
    error_q: float
    error_gamma: float
    f2: str
    error_flat: np.ndarray = None
    inputs: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    def flat(self) -> np.ndarray:
        """The 10 outputs in :data:`~granmc.results.OUTPUT_NAMES` order."""
        return flatten(self.P, self.q, self.gamma)

    def components(self) -> dict:
        return {name: (float(v), float(err))
                for name, v, err in zip(OUTPUT_NAMES, self.flat(), self.error_flat)}

    def _payload(self) -> dict:
        return {"P": self.P, "q": self.q, "gamma": self.gamma, "error": self.error_flat,
                "order": self.order, "lower_order": self.lower_order, "nodes": self.nodes,
                "seconds": self.seconds, "f2": self.f2}

    @property
    def error(self) -> dict:
        """The three error estimates as a dict with keys ``P``, ``q``, ``gamma``."""
        return {"P": self.error_P, "q": self.error_q, "gamma": self.error_gamma}


# ----------------------------------------------------------------------------
# one-dimensional and spherical rules
# ----------------------------------------------------------------------------

@lru_cache(maxsize=None)
def half_range_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss rule for ``∫_0^∞ exp(-t^2/2) g(t) dt`` with ``n`` nodes.

    Exact for polynomials g of degree <= 2n - 1.  The Jacobi matrix of the
    weight is obtained by the Lanczos procedure (Stieltjes with full
    re-orthogonalisation) on a Gauss-Legendre discretisation of [0, L] with
    M >> n points (composite: panels of width <= 1/2 with 32 nodes each), with
    L far beyond the largest node (exp(-L^2/2) < 1e-40), and
    the nodes and weights by Golub-Welsch.  Moments are checked to ~1e-14
    against 2^{(k-1)/2} Gamma((k+1)/2) in the tests.

    Parameters
    ----------
    n : int
        Number of nodes, 1 <= n <= 64.

    Returns
    -------
    t, w : ndarray
        Nodes (ascending, positive) and positive weights; ``w.sum()`` is
        (pi/2)^{1/2}.
    """
    if not (1 <= n <= _MAX_ORDER):
        raise InputError(f"half-range rule order must be in [1, {_MAX_ORDER}], got {n}")
    L = 2.0 * math.sqrt(2.0 * n) + 14.0
    n_panel = int(math.ceil(2.0 * L))          # panels of width <= 1/2
    x, wx = leggauss(_PANEL_NODES)
    h = L / n_panel
    left = h * np.arange(n_panel)
    t = (left[:, None] + 0.5 * h * (x[None, :] + 1.0)).ravel()
    wd = np.tile(0.5 * h * wx, n_panel) * np.exp(-0.5 * t * t)
    M = t.size
    mu0 = math.sqrt(math.pi / 2.0)
    # Lanczos on diag(t) with start vector sqrt(wd)/sqrt(mu0)
    Q = np.zeros((n, M))
    q = np.sqrt(wd)
    q /= np.linalg.norm(q)
    alpha = np.zeros(n)
    beta = np.zeros(n)     # beta[j] couples j-1 and j (beta[0] unused)
    q_prev = np.zeros(M)
    for j in range(n):
        Q[j] = q
        v = t * q
        alpha[j] = q @ v
        v = v - alpha[j] * q - (beta[j] * q_prev if j > 0 else 0.0)
        # full re-orthogonalisation (twice is enough)
        for _ in range(2):
            v -= Q[: j + 1].T @ (Q[: j + 1] @ v)
        if j + 1 < n:
            b = np.linalg.norm(v)
            beta[j + 1] = b
            q_prev, q = q, v / b
    nodes, vecs = eigh_tridiagonal(alpha, beta[1:])
    weights = mu0 * vecs[0, :] ** 2
    nodes.setflags(write=False)
    weights.setflags(write=False)
    return nodes, weights


@lru_cache(maxsize=None)
def _hermite_prob(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Probabilists' Gauss-Hermite rule normalised to the N(0,1) density."""
    x, w = hermegauss(n)
    w = w / math.sqrt(2.0 * math.pi)
    return x, w


@lru_cache(maxsize=None)
def _sphere_rule(n_mu: int, n_phi: int):
    """Product rule on the unit sphere: Gauss-Legendre in cos(theta) x trapezoid in phi.

    Returns k (K,3), the orthonormal frame vectors e1 = dk/dtheta and
    e2 = (dk/dphi)/sin(theta), and weights (sum 4 pi).  Exact for polynomials
    in the components of k of degree <= min(2 n_mu - 1, n_phi - 1).
    """
    mu, wmu = leggauss(n_mu)
    phi = 2.0 * math.pi * (np.arange(n_phi) + 0.5) / n_phi
    MU, PHI = np.meshgrid(mu, phi, indexing="ij")
    W = np.repeat(wmu, n_phi) * (2.0 * math.pi / n_phi)
    ct = MU.ravel()
    st = np.sqrt(1.0 - ct * ct)
    cp, sp = np.cos(PHI.ravel()), np.sin(PHI.ravel())
    k = np.stack([st * cp, st * sp, ct], axis=1)
    e1 = np.stack([ct * cp, ct * sp, -st], axis=1)
    e2 = np.stack([-sp, cp, np.zeros_like(sp)], axis=1)
    return k, e1, e2, W


@lru_cache(maxsize=None)
def _velocity_grid(n_t: int):
    """Flattened (t, omega, p11, p12, p21, p22) grid and its weights."""
    t, wt = half_range_rule(n_t)
    omega, womega = _hermite_prob(_N_OMEGA)
    p, wp = _hermite_prob(_N_PERP)
    grids = np.meshgrid(t, omega, p, p, p, p, indexing="ij")
    wgrids = np.meshgrid(wt, womega, wp, wp, wp, wp, indexing="ij")
    pts = np.stack([g.ravel() for g in grids], axis=1)       # (V, 6)
    w = np.prod(np.stack([g.ravel() for g in wgrids], axis=1), axis=1)
    return pts, w


# ----------------------------------------------------------------------------
# the integrals
# ----------------------------------------------------------------------------

def _psum(x: np.ndarray, axis: int) -> np.ndarray:
    """Sum over ``axis`` with numpy's pairwise summation (axis moved last, contiguous)."""
    return np.ascontiguousarray(np.moveaxis(x, axis, -1)).sum(axis=-1)


def _check_exact_range(state: FlowState) -> None:
    """Raise if some contact direction k gives T1, T2 <= 0 or n1, n2 < 0 in (37)."""
    s = state.sigma
    gT = float(np.linalg.norm(state.grad_T))
    if 0.5 * s * gT >= state.T:
        lim = 2.0 * state.T / s
        raise InputError(
            f"grad_T too large for f2='exact': T1, T2 = T -/+ (sigma/2) k.grad_T must be > 0 "
            f"for every k, i.e. |grad_T| must be in [0, 2 T/sigma) = [0, {lim:g}), "
            f"got |grad_T| = {gT:g}")
    gn = float(np.linalg.norm(state.grad_nu))
    if 0.5 * s * gn > state.nu:
        lim = 2.0 * state.nu / s
        raise InputError(
            f"grad_nu too large for f2='exact': n1, n2 = n (1 -/+ sigma k.grad_nu/(2 nu)) must "
            f"be >= 0 for every k, i.e. |grad_nu| must be in [0, 2 nu/sigma] = [0, {lim:g}], "
            f"got |grad_nu| = {gn:g}")


def _weight_38(c12, Cbar, k, L, grad_T, T, sigma, alpha):
    """W of (38) in physical velocities: broadcasting over leading axes
    (c12, Cbar: (..., 3); k: (..., 3)).  Independent of the kernels' coding
    (module docstring, "Two routes on purpose")."""
    Lk = np.einsum("ij,...j->...i", L, k)
    kLk = np.sum(k * Lk, axis=-1)
    return (1.0 - alpha * sigma * kLk / math.sqrt(math.pi * T)
            - (0.5 * sigma / T) * np.sum(c12 * Lk, axis=-1)
            - (0.5 * sigma / T) / T * np.sum(c12 * Cbar, axis=-1) * (k @ grad_T))


def _integrate(state: FlowState, model: str, order: int):
    """One evaluation of (28), (30), (32) at quadrature order ``order``.

    Returns (P, q, gamma, number_of_points).
    """
    sig, m, T, e, alpha = state.sigma, state.m, state.T, state.e, state.alpha
    L = np.asarray(state.grad_u, dtype=float)
    gT = np.asarray(state.grad_T, dtype=float)
    gnu = np.asarray(state.grad_nu, dtype=float)
    n = state.n
    g0 = state.g0(state.nu)
    exact = model == "exact"

    kk, ee1, ee2, wkk = _sphere_rule(order, 2 * order)
    pts, wv = _velocity_grid(order)
    t, omega = pts[:, 0], pts[:, 1]
    p = pts[:, 2:]
    nV = t.size
    P = np.zeros((3, 3))
    q = np.zeros(3)
    gam = 0.0
    chunk = max(1, _CHUNK_POINTS // nV)
    for lo in range(0, kk.shape[0], chunk):
        k, e1, e2, wk = kk[lo:lo + chunk], ee1[lo:lo + chunk], ee2[lo:lo + chunk], wkk[lo:lo + chunk]
        Lk = k @ L.T                                   # (K,3): L k
        kLk = np.einsum("ki,ki->k", k, Lk)
        if exact:
            u1, u2 = -0.5 * sig * Lk, 0.5 * sig * Lk
            dT = 0.5 * sig * (k @ gT)
            T1, T2 = T - dT, T + dT
            dn = 0.5 * sig * (k @ gnu) / state.nu
            pref = g0 * (1.0 - alpha * sig * kLk / math.sqrt(math.pi * T)) * n * n * (1 - dn) * (1 + dn)
        else:
            u1 = u2 = np.zeros_like(k)
            T1 = T2 = np.full(k.shape[0], T)
            pref = np.full(k.shape[0], g0 * n * n)
        s1, s2 = np.sqrt(T1), np.sqrt(T2)
        S = np.sqrt(T1 + T2)
        beta = -np.einsum("ki,ki->k", k, u1 - u2) / S        # (K,)
        zeta = beta[:, None] + t[None, :]                    # (K,V)
        x1 = (s1[:, None] * zeta + s2[:, None] * omega[None, :]) / S[:, None]
        x2 = (-s2[:, None] * zeta + s1[:, None] * omega[None, :]) / S[:, None]
        # velocities (K,V,3)
        z1 = (x1[..., None] * k[:, None, :] + p[None, :, 0, None] * e1[:, None, :]
              + p[None, :, 1, None] * e2[:, None, :])
        z2 = (x2[..., None] * k[:, None, :] + p[None, :, 2, None] * e1[:, None, :]
              + p[None, :, 3, None] * e2[:, None, :])
        c1 = u1[:, None, :] + s1[:, None, None] * z1
        c2 = u2[:, None, :] + s2[:, None, None] * z2
        # weights: sphere x velocity grid x shift factor of the half-line x prefactor
        w = (wk * pref)[:, None] * wv[None, :] * np.exp(-t[None, :] * beta[:, None]
                                                         - 0.5 * beta[:, None] ** 2)
        w *= 1.0 / math.sqrt(2.0 * math.pi)   # the N(0,1) density of zeta
        c12 = c1 - c2
        if not exact:                                         # W of (38)
            Cbar = 0.5 * (c1 + c2)                            # u(r) = 0
            w = w * _weight_38(c12, Cbar, k[:, None, :], L, gT, T, sig, alpha)
        a = np.einsum("kvi,ki->kv", c12, k)                  # k.c12 = S t >= 0
        J = 0.5 * (1.0 + e) * a                               # |impulse|/m, eq (4)
        c1p = c1 - J[..., None] * k[:, None, :]               # eq (5)
        c2p = c2 + J[..., None] * k[:, None, :]               # eq (6)
        d1 = c1p - c1
        dE1 = np.einsum("kvi,kvi->kv", d1, c1p + c1)          # C1'^2 - C1^2 (u(r) = 0)
        dE2 = np.einsum("kvi,kvi->kv", c2p - c2, c2p + c2)    # C2'^2 - C2^2
        wa = w * a
        # sums over v, then over k, by pairwise summation (_psum); a naive
        # einsum accumulation loses ~1e-13 relative here.
        Pk = _psum(wa[..., None] * d1, axis=1)                               # (K,3)
        P += -0.5 * m * sig**3 * _psum(Pk[:, :, None] * k[:, None, :], axis=0)   # (28)
        qk = _psum(wa * dE1, axis=1)                                         # (K,)
        q += -0.25 * m * sig**3 * _psum(qk[:, None] * k, axis=0)             # (30)
        gam += -0.25 * m * sig**2 * float(_psum(_psum(wa * (dE1 + dE2), axis=1), axis=0))  # (32)
    return P, q, gam, kk.shape[0] * nV


def reference(state: FlowState, *, f2: str = "linear", order: int | None = None) -> QuadratureResult:
    """Deterministic quadrature of the collision integrals (28), (30), (32).

    Parameters
    ----------
    state : FlowState
        Contact-point fields: nu, e, alpha, T, grad_u (L[i][j] = du_i/dx_j),
        grad_T, grad_nu, sigma, m.
    f2 : {"linear", "exact"}
        Pair distribution: the first-order form (38) (with the corrected
        (A11)), for which the quadrature is exact up to rounding and equals
        (40)-(42); or the untruncated product form (37) for linear fields.
    order : int, optional
        Quadrature order (>= 2): Gauss-Legendre nodes in cos(theta), nodes of
        the half-range rule; the phi rule has ``2 order`` points.  Default
        ``DEFAULT_ORDER[f2]`` (6 for linear, 20 for exact).

    Returns
    -------
    QuadratureResult
        P (28), q (30), gamma (32), with an error estimate from a second
        evaluation at ``lower_order = max(1, order - max(2, order // 3))``.

    Raises
    ------
    ValueError
        Unknown ``f2``, bad ``order``, a non-FlowState ``state``, or (for
        ``"exact"``) gradients so large that T1, T2 <= 0 or n1, n2 < 0 for
        some contact direction (message names grad_T / grad_nu and the range).
    """
    t0 = time.perf_counter()
    if not isinstance(state, FlowState):
        raise InputError(f"state must be a granmc.theory.state.FlowState, got {type(state).__name__}")
    if f2 not in DEFAULT_ORDER:
        raise InputError(f"f2 must be one of {sorted(DEFAULT_ORDER)}, got {f2!r}")
    if order is None:
        order = DEFAULT_ORDER[f2]
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) \
            or not (2 <= order <= _MAX_ORDER):
        raise InputError(f"order must be an integer in [2, {_MAX_ORDER}], got {order!r}")
    order = int(order)
    if f2 == "exact":
        _check_exact_range(state)
    lower = max(1, order - max(2, order // 3))
    # Integrate at T = 1 with the same reduced gradients (sigma L / T^1/2,
    # sigma grad T / T) and scale back: c = T^1/2 xi makes P ~ T and q, gamma ~ T^3/2
    # exact, and keeps the nodes' velocities O(1) whatever T (no under/overflow).
    T = state.T
    unit = state.replace(T=1.0, grad_u=state.grad_u / math.sqrt(T), grad_T=state.grad_T / T)
    P, q, gam, npts = _integrate(unit, f2, order)
    P2, q2, gam2, _ = _integrate(unit, f2, lower)
    T15 = T * math.sqrt(T)
    with np.errstate(over="ignore", invalid="ignore"):
        P, P2, q, q2, gam, gam2 = P * T, P2 * T, q * T15, q2 * T15, gam * T15, gam2 * T15
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(q)) and math.isfinite(gam)):
        raise InputError(f"the collision integrals overflow float64 at T={T:g} (nu={state.nu:g}, "
                         f"sigma={state.sigma:g}, m={state.m:g}); rescale the units")
    P.setflags(write=False)
    q.setflags(write=False)
    return QuadratureResult(
        P=P, q=q, gamma=float(gam), order=order, lower_order=lower, nodes=int(npts),
        seconds=time.perf_counter() - t0,
        error_P=float(np.max(np.abs(P - P2))), error_q=float(np.max(np.abs(q - q2))),
        error_gamma=abs(gam - gam2), f2=f2,
        error_flat=np.abs(flatten(P, q, gam) - flatten(P2, q2, gam2)), inputs=state.as_dict())
