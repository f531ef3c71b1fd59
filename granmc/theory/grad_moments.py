"""Enskog collision moments of Grad's f1 in a homogeneous flow with a velocity gradient.

Grad's 13-moment f1 without heat flux (m = sigma = 1, n = 6 nu/pi, V the
peculiar velocity, T = tr P^k/(3n) the temperature, Pi = P^k - n T I the
traceless kinetic stress),

    f1(V) = n (2 pi T)^{-3/2} exp(-V^2/2T) [1 + Pi : V V / (2 n T^2)],

with Enskog's pair distribution g0 f1(V1) f1(V2), the partner at r + k
carrying the mean velocity u + L . k.  The relative velocity at contact is
g = G - L . k with G = V1 - V2 (both peculiar to their own positions), so
its normal part is w = s + b, s = k . G ~ N(0, 2T), b = -k . L . k.  For each
contact direction k the pair average reduces to one-dimensional moments of
the shifted half-Gaussian, M_j = E[Theta(w) w^j] (closed forms in erf and
exp of b/(2T)^{1/2}), because the centre-of-mass velocity averages out and
G's part normal to k is independent of s.  What is left is the integral over
k, done here by Gauss-Legendre in cos(theta) and the trapezoidal rule in phi
(spectrally accurate: the integrand is smooth in k).

To first order in Pi and to all orders in L, this gives

* ``production`` Lambda_ij, the collisional rate of change of P^k
  (the mean of V1'_i V1'_j - V1_i V1_j over the collision rate,
  V1' = V1 - (1 + e) w k / 2),
* ``P`` the collisional transfer P^c_ij (the seed's (28) with the Enskog pair),
* ``gamma`` the dissipation rate (32),

the same moments that :func:`granmc.integrals.any_f1.collision_integrals`
estimates by Monte Carlo for any f1.  Checked in ``tests/test_grad_moments.py``:
at L = 0 they are Garzó & Dufty's (1999) Maxwellian-reference values
(Lambda = -nu0 chi beta Pi - n T zeta I, beta = (1 + e)(3 - e)/4;
P^c = (1 + e) phi chi [2 n T I + (4/5) Pi]); to first order in L they give
Garzó & Dufty's kinetic-viscosity numerator 1 - (2/5)(1 + e)(1 - 3e) phi chi
and collisional viscosity (3/5) gamma*; tr Lambda/2 = -gamma - P^c : L holds
to rounding; and the Monte Carlo with a Maxwellian f1 and with the
odd-in-Pi part of the anisotropic Gaussian agrees within its standard errors.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import erf

__all__ = ["grad_collision_moments", "GradMoments"]

_NODES: dict = {}


def _directions(n_theta: int, n_phi: int):
    key = (n_theta, n_phi)
    if key not in _NODES:
        x, w = np.polynomial.legendre.leggauss(n_theta)
        phi = 2.0 * math.pi * np.arange(n_phi) / n_phi
        ct, ph = np.meshgrid(x, phi, indexing="ij")
        st = np.sqrt(1.0 - ct * ct)
        k = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1).reshape(-1, 3)
        wt = np.repeat(w, n_phi) * (2.0 * math.pi / n_phi)
        _NODES[key] = (k, wt)
    return _NODES[key]


def _half_moments(b, var, jmax):
    """M_j = E[Theta(w) w^j], w ~ N(b, var), j = 0..jmax (recursion by parts)."""
    sd = math.sqrt(var)
    z = b / sd
    M = [0.5 * (1.0 + erf(z / math.sqrt(2.0)))]
    M.append(b * M[0] + sd * np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi))
    for j in range(2, jmax + 1):
        M.append(b * M[j - 1] + (j - 1) * var * M[j - 2])
    return M


class GradMoments:
    """Lambda, P^c and gamma of Grad's f1 (module docstring); 3x3 arrays and a float."""

    __slots__ = ("production", "P", "gamma")

    def __init__(self, production, P, gamma):
        self.production, self.P, self.gamma = production, P, gamma

    def __repr__(self) -> str:
        return (f"GradMoments(gamma={self.gamma:.6g}, P_xz={self.P[0, 2]:.6g}, "
                f"Lambda_xz={self.production[0, 2]:.6g})")


def grad_collision_moments(nu: float, e: float, chi: float, T: float, Pi=None, grad_u=None, *,
                           n_theta: int = 48, n_phi: int = 64) -> GradMoments:
    """Enskog collision moments of Grad's f1, first order in ``Pi``, all orders in ``grad_u``.

    Parameters
    ----------
    nu, e, chi : float
        Solid fraction, restitution and the contact value g0(nu).
    T : float
        Temperature (a squared speed).
    Pi : (3, 3) array, optional
        The traceless kinetic stress P^k - n T I (default 0: the Maxwellian).
    grad_u : (3, 3) array, optional
        L_ij = du_i/dx_j (default 0).
    n_theta, n_phi : int
        Quadrature nodes over the contact directions.

    Returns
    -------
    GradMoments
    """
    n = 6.0 * nu / math.pi
    Pi = np.zeros((3, 3)) if Pi is None else np.asarray(Pi, float)
    L = np.zeros((3, 3)) if grad_u is None else np.asarray(grad_u, float)
    if abs(np.trace(Pi)) > 1e-12 * max(1.0, np.abs(Pi).max()):
        raise ValueError("Pi must be traceless (T carries the trace)")
    k, wt = _directions(n_theta, n_phi)
    b = -np.einsum("ai,ij,aj->a", k, L, k)
    var = 2.0 * T
    M = _half_moments(b, var, 5)

    def E(m, p):                 # E[Theta(w) w^m s^p], s = w - b
        return sum(math.comb(p, q) * (-b) ** (p - q) * M[m + q] for q in range(p + 1))

    Pk = k @ Pi                  # (Pi k)_i
    Pkk = np.einsum("ai,ai->a", Pk, k)
    kk = np.einsum("ai,aj->aij", k, k)
    c1, c2 = 0.5 * (1.0 + e), 0.25 * (1.0 + e) ** 2
    g = 1.0 / (4.0 * n * T * T)  # Grad's weight Pi:GG/(4 n T^2) per pair, after the centre of mass
    # Lambda: Theta(w) w (V1'V1' - V1 V1), V1 -> G/2, G_j -> s k_j + G_perp
    lam_M = -c1 * E(2, 1) + c2 * E(3, 0)
    lam_Pkk = g * (-c1 * (E(2, 3) - 2.0 * T * E(2, 1) - 4.0 * T * E(2, 1))
                   + c2 * (E(3, 2) - 2.0 * T * E(3, 0)))
    lam_cross = g * (-c1 * 2.0 * T * E(2, 1))
    Pk_k = np.einsum("ai,aj->aij", k, Pk)
    lam = np.einsum("a,aij->ij", wt * (lam_M + lam_Pkk * Pkk), kk) \
        + np.einsum("a,aij->ij", wt * lam_cross, Pk_k + Pk_k.transpose(0, 2, 1))
    lam *= chi * n * n
    # P^c: (1 + e)/4 Theta(w) w^2 k k;  gamma: (1 - e^2)/8 Theta(w) w^3
    pc = np.einsum("a,aij->ij", wt * (E(2, 0) + g * Pkk * (E(2, 2) - 2.0 * T * E(2, 0))), kk)
    pc *= 0.25 * (1.0 + e) * chi * n * n
    gam = float(np.sum(wt * (E(3, 0) + g * Pkk * (E(3, 2) - 2.0 * T * E(3, 0)))))
    gam *= 0.125 * (1.0 - e * e) * chi * n * n
    return GradMoments(0.5 * (lam + lam.T), 0.5 * (pc + pc.T), gam)
