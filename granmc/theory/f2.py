"""The collisional pair distribution f2 at contact: eq (38) and eq (37).

The samplers work in *reduced velocities* xi = c / T^{1/2} about the mean
velocity at the contact point r (u(r) = 0 without loss of generality, so
C = c - u(r) = c).  Then the Maxwellian product f10 f20 of (39)/(A10) is the
standard normal density in (xi1, xi2) times n^2, and the only case data the
kernels need are dimensionless gradients

    Lam = sigma L / T^{1/2}     (L[i][j] = du_i/dx_j)
    tau = sigma grad T / T
    dlnn = sigma grad nu / nu   (exact model only; "dlnn": sigma times grad ln n)

Linearised f2, eq (38).  With the gradient of the Maxwellians derived from (35)
(the seed's eq (A11) is misprinted; see docs/errata.md):

    (sigma/2)(k.grad) ln(f20/f10) = -(sigma/2T) c12.(L k) - (sigma/2T^2)(c12.Cbar)(k.grad T),

with Cbar = (c1+c2)/2 - u, so that f2 = g0 f10 f20 W and

    W = 1 - (alpha/sqrt(pi)) k.Lam k - (1/2) xi12.Lam k - (1/2)(xi12.Xibar)(k.tau).

The density gradient cancels in (38) (it enters ln f20 and ln f10 equally).

Exact f2, eq (37), for linear fields with particle 1 at r - sigma k/2 and
particle 2 at r + sigma k/2 (no Taylor truncation): in reduced units
xi1 ~ N(-Lam k/2, (1 - k.tau/2) I), xi2 ~ N(+Lam k/2, (1 + k.tau/2) I), and the
weight n1 n2 / n^2 [1 - alpha k.u21/(pi T)^{1/2}] = (1 - (k.dlnn)^2/4)(1 - (alpha/sqrt(pi)) k.Lam k),
with nu and T of g taken at the contact point.

Scale factors back to physical units (m, sigma, n = 6 nu/(pi sigma^3)):
P = n^2 g0(nu) m sigma^3 T I_P, q = n^2 g0 m sigma^3 T^{3/2} I_q, gamma = n^2 g0 m sigma^2 T^{3/2} I_gamma,
where I are the reduced integrals the kernels estimate (I_gamma carrying the
factor (1 - e^2) in front, see :func:`granmc.integrals.samplers._raw`), with
g0 the model the :class:`FlowState` carries (``state.g0``, Carnahan-Starling
eq (10) by default).  This makes the
scaling laws P ~ T, q ~ T^{3/2}, gamma ~ T^{3/2} exact by construction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .._numba import jit
from .state import FlowState

# weight_38_kernel: the jitted W the integrals layer calls
__all__ = ["PairModel", "pair_model", "F2_KINDS", "weight_38_kernel"]

from ..names import F2_KINDS  # noqa: E402  (the words live in granmc.names)
MAX_REDUCED_GRADIENT = 1e100
SQRT_PI = math.sqrt(math.pi)


@dataclass(frozen=True)
class PairModel:
    """A pair distribution reduced to what the kernels need.

    Attributes
    ----------
    kind : {"linear", "exact"}
        Eq (38) or eq (37).
    e, alpha : float
        Restitution and anisotropy.
    Lam, tau, dlnn : ndarray
        Dimensionless gradients sigma L / T^(1/2), sigma grad T / T and
        sigma grad nu / nu (module docstring).
    g0 : G0Model
        The radial-distribution model the scale factors were built with.
    scale_P, scale_q, scale_gamma : float
        Factors from reduced integrals to physical P, q, gamma.
    """

    kind: str
    e: float
    alpha: float
    Lam: np.ndarray
    tau: np.ndarray
    dlnn: np.ndarray
    scale_P: float
    scale_q: float
    scale_gamma: float
    g0: object = None

    @property
    def has_velocity_gradient(self) -> bool:
        return bool(np.any(self.Lam != 0.0))

    @property
    def has_temperature_gradient(self) -> bool:
        return bool(np.any(self.tau != 0.0))

    def structural_nonzero(self) -> np.ndarray:
        """Which of the 10 outputs (in :data:`granmc.results.OUTPUT_NAMES` order) are
        not zero by the reflection symmetry of the isotropic Maxwellian pair.

        P_ij (i != j) needs Lam_ij + Lam_ji != 0, q_i needs tau_i != 0 (for eq 38;
        eq 37 also couples q to Lam at second order, so all are kept there).
        """
        nz = np.ones(10, dtype=bool)
        nz[9] = self.e < 1.0          # gamma carries the exact factor (1 - e^2)
        if self.kind == "linear":
            S = self.Lam + self.Lam.T
            nz[3], nz[4], nz[5] = S[0, 1] != 0, S[0, 2] != 0, S[1, 2] != 0
            nz[6:9] = self.tau != 0
            return nz
        # exact (37): a coordinate reflection R that leaves Lam, tau and dlnn
        # invariant (R Lam R = Lam, R tau = tau, R dlnn = +-dlnn: it enters squared)
        # is a symmetry of f2, and every output odd under it vanishes.  Without tau,
        # the inversion (xi1, xi2, k) -> -(xi1, xi2, k) is one too, and q vanishes.
        pairs = ((0, 1), (0, 2), (1, 2))
        for a in range(3):
            sgn = np.ones(3)
            sgn[a] = -1.0
            if (np.array_equal(self.Lam * np.outer(sgn, sgn), self.Lam)
                    and np.array_equal(self.tau * sgn, self.tau)
                    and (np.array_equal(self.dlnn * sgn, self.dlnn)
                         or np.array_equal(self.dlnn * sgn, -self.dlnn))):
                for m, (i, j) in enumerate(pairs):
                    if (i == a) != (j == a):
                        nz[3 + m] = False
                nz[6 + a] = False
        if not self.has_temperature_gradient:
            nz[6:9] = False
        return nz


def pair_model(state: FlowState, f2: str = "linear") -> PairModel:
    """Reduce a :class:`FlowState` to the dimensionless :class:`PairModel`.

    The scale factors use ``state.g0`` (the g0 model the state carries).
    Raises :class:`InputError` for the exact model when a temperature or density
    gradient would make T or n negative within one diameter of the contact point.
    """
    if f2 not in F2_KINDS:
        raise InputError(f"f2 must be one of {F2_KINDS}, got {f2!r}")
    sigma, T = state.sigma, state.T
    Lam = np.ascontiguousarray(sigma * state.grad_u / math.sqrt(T))
    tau = np.ascontiguousarray(sigma * state.grad_T / T)
    dlnn = np.ascontiguousarray(sigma * state.grad_nu / state.nu)
    for a, name, what in ((Lam, "grad_u", "sigma |grad_u| / T^(1/2)"),
                          (tau, "grad_T", "sigma |grad_T| / T"), (dlnn, "grad_nu", "sigma |grad_nu| / nu")):
        size = float(np.max(np.abs(a))) if np.all(np.isfinite(a)) else math.inf
        if size > MAX_REDUCED_GRADIENT:
            # beyond this the per-sample integrands' squares overflow float64; the
            # linear model is long meaningless there anyway (weight < 0 for ~1/2 of samples)
            raise InputError(f"{name} must satisfy {what} <= {MAX_REDUCED_GRADIENT:g}, got {size:g}")
    if f2 == "exact":
        if 0.5 * np.linalg.norm(tau) >= 1.0:
            raise InputError(
                f"grad_T must satisfy sigma |grad_T| / 2 < T for the exact f2 (37) "
                f"(T would be negative at a particle centre), got sigma|grad_T|/T = {np.linalg.norm(tau):g}")
        if 0.5 * np.linalg.norm(dlnn) > 1.0:
            raise InputError(
                f"grad_nu must satisfy sigma |grad_nu| / 2 <= nu for the exact f2 (37) "
                f"(n would be negative at a particle centre), got sigma|grad_nu|/nu = {np.linalg.norm(dlnn):g}")
    n = state.n
    base = n * n * state.g0(state.nu) * state.m
    T15 = T * math.sqrt(T)   # not T**1.5: a float power raises OverflowError
    scales = (base * sigma**3 * T, base * sigma**3 * T15,
              base * sigma**2 * T15 * (1.0 - state.e) * (1.0 + state.e))
    if not all(math.isfinite(x) for x in scales):
        raise InputError(
            f"T, m, sigma and nu overflow float64 together (nu={state.nu:g}, T={T:g}, "
            f"sigma={sigma:g}, m={state.m:g}): T must be small enough that n^2 g0 m sigma^3 T^(3/2) "
            f"is finite; rescale the units")
    return PairModel(kind=f2, e=state.e, alpha=state.alpha, Lam=Lam, tau=tau, dlnn=dlnn,
                     scale_P=scales[0], scale_q=scales[1], scale_gamma=scales[2], g0=state.g0)


@jit(inline=True)
def weight_38_kernel(x1, x2, k, Lam, tau, alpha, use_L, use_T):
    """W of eq (38) in reduced velocities (module docstring).

    The MC and RQMC kernels use this coding.  :mod:`granmc.integrals.quadrature`
    codes W again, independently, in physical velocities (its ``_weight_38``):
    two routes on purpose, so that a slip in one shows up as a disagreement
    with the other (``tests/test_f2.py`` compares them pointwise).
    """
    w = 1.0
    if use_L:
        kLk = 0.0
        xLk = 0.0
        for a in range(3):
            Lk = Lam[a, 0] * k[0] + Lam[a, 1] * k[1] + Lam[a, 2] * k[2]
            kLk += k[a] * Lk
            xLk += (x1[a] - x2[a]) * Lk
        w -= alpha / SQRT_PI * kLk + 0.5 * xLk
    if use_T:
        xx = 0.0
        kt = 0.0
        for a in range(3):
            xx += (x1[a] - x2[a]) * 0.5 * (x1[a] + x2[a])
            kt += k[a] * tau[a]
        w -= 0.5 * xx * kt
    return w
