"""Collision integrals for any single-particle distribution f1, with the
Enskog pair distribution.

The seed's estimator samples its pairs from a Maxwellian f1 with the pair
distribution (37)/(38).  Here f1 is any of

* :class:`Maxwellian` (T);
* :class:`Gaussian` (an anisotropic Gaussian with a given kinetic pressure
  tensor, Grad's 10-moment form: f1 ~ exp(-V.C^-1.V/2), C = P^k/n);
* :class:`Sonine` (T, a2): the isotropic Maxwellian times 1 + a2 S2(c^2),
  c^2 = V^2/(2T), S2(x) = x^2/2 - 5x/2 + 15/8, whose fourth cumulant is a2;
* :class:`Empirical`: a sample of peculiar velocities (a DSMC or DEM run),
  resampled uniformly,

and the pair distribution is Enskog's, g0(nu) f1(V1) f1(V2) with the partner
at r + k (sigma = 1) carrying the mean velocity u(r) + grad_u . k: the
relative velocity at contact is g = V1 - V2 - grad_u . k.  (For a Maxwellian
f1 and grad_u = 0 this is the seed's pair distribution at alpha = 0, and its
integrals are the closed forms' collisional parts: tested.)  With ``alpha``
the pair distribution carries the seed's anisotropy (36)-(38) as well,

    g0(nu) [1 - alpha k.grad_u.k / (pi T)^(1/2)] f1(V1) f1(V2),

T the f1's temperature; the factor is linear, as printed, and negative where
the gradient is large (those samples are counted in ``negative_fraction``).

With w = k . g and J = (1 + e) w / 2 (m = sigma = 1, n = 6 nu / pi):

    P^c_ij = (1/2) n^2 g0 < int d2k Theta(w) w  J k_i k_j >            (28)
    q^c_i  = (1/2) n^2 g0 < int d2k Theta(w) w  (-k_i) dK_1 >,  dK_1 = (|V1'|^2 - |V1|^2)/2   (30)
    gamma  = (1/2) n^2 g0 < int d2k Theta(w) w  (1 - e^2) w^2 / 4 >      (32)

where < > averages over pairs drawn from f1 x f1 (with the Sonine weights)
and k is uniform on the sphere (the 4 pi goes into the estimate).  These are
the same collisional transfers the DSMC tallies (:mod:`granmc.dsmc.analysis`),
so with the DSMC's own velocities they must reproduce its measured
collisional stress and dissipation: the identity test of both instruments.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._numba import jit
from ..errors import InputError
from ..results import P_INDEX, Result, sym_to_tensor
from ..theory.g0 import get_g0
from ..theory.inputs import DENSEST_PACKING
from ..theory.state import check_int, check_real
from .rng import _normal, _uniform, chunk_states, run_streams

__all__ = ["Maxwellian", "Gaussian", "Sonine", "Empirical", "collision_integrals", "F1Integrals"]

_MAXWELLIAN, _GAUSSIAN, _SONINE, _EMPIRICAL = 0, 1, 2, 3
_NOUT = 10                       # P (6, P_INDEX order), q (3), gamma
_NOUT_LAMBDA = 16                # ... and Lambda (6, P_INDEX order), with production=True
CHUNK = 1 << 16


@dataclass(frozen=True)
class Maxwellian:
    """The Maxwellian f1 of temperature ``T``."""

    T: float = 1.0

    def _params(self):
        T = check_real("T", self.T, lo=0.0, lo_open=True)
        return _MAXWELLIAN, np.eye(3) * math.sqrt(T), 0.0, T, np.zeros((1, 3))


@dataclass(frozen=True)
class Gaussian:
    """An anisotropic Gaussian f1 with covariance ``C`` = <V V> (3x3, positive
    definite): the kinetic pressure tensor over n (Grad's 10-moment form)."""

    C: tuple

    def _params(self):
        C = np.asarray(self.C, dtype=float)
        if C.shape != (3, 3) or not np.all(np.isfinite(C)) or not np.allclose(C, C.T, rtol=1e-12,
                                                                               atol=0.0):
            raise InputError("C must be a finite symmetric 3x3 matrix")
        try:
            L = np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            raise InputError("C must be positive definite") from None
        return _GAUSSIAN, L, 0.0, float(np.trace(C)) / 3.0, np.zeros((1, 3))


@dataclass(frozen=True)
class Sonine:
    """The isotropic Sonine-corrected Maxwellian M(V; T) (1 + a2 S2(V^2/2T)).
    It is negative where 1 + a2 S2 < 0 (large c for a2 < 0): those samples
    carry negative weights, counted in ``negative_fraction``."""

    T: float = 1.0
    a2: float = 0.0

    def _params(self):
        T = check_real("T", self.T, lo=0.0, lo_open=True)
        a2 = check_real("a2", self.a2, lo=-0.5, hi=0.5)
        return _SONINE, np.eye(3) * math.sqrt(T), a2, T, np.zeros((1, 3))


@dataclass(frozen=True, eq=False)
class Empirical:
    """Peculiar velocities ``V`` (M x 3), e.g. a DSMC or DEM snapshot; pairs are
    drawn uniformly among distinct particles (the mean is not removed: pass
    peculiar velocities)."""

    V: np.ndarray

    def _params(self):
        V = np.ascontiguousarray(self.V, dtype=float)
        if V.ndim != 2 or V.shape[1] != 3 or V.shape[0] < 2 or not np.all(np.isfinite(V)):
            raise InputError("V must be a finite (M, 3) array with M >= 2")
        return _EMPIRICAL, np.eye(3), 0.0, float(np.mean(np.sum(V * V, axis=1))) / 3.0, V


@jit(inline=True)
def _draw(rng, kind, L, T, V, out):
    if kind == _EMPIRICAL:
        i = int(_uniform(rng) * V.shape[0])
        out[0], out[1], out[2] = V[i, 0], V[i, 1], V[i, 2]
        return i
    z0, z1, z2 = _normal(rng), _normal(rng), _normal(rng)
    for a in range(3):
        out[a] = L[a, 0] * z0 + L[a, 1] * z1 + L[a, 2] * z2
    return -1


@jit(inline=True)
def _sonine_weight(a2, T, v):
    x = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) / (2.0 * T)
    return 1.0 + a2 * (0.5 * x * x - 2.5 * x + 1.875)


@jit
def _chunk(rng, n, kind, L, a2, T, V, e, G, aniso, acc, acc2, negs):
    """n samples: pair from f1 x f1, k uniform; sums and sums of squares of the
    10 integrands (before the factor (1/2) n^2 g0); aniso = alpha/(pi T)^(1/2)."""
    v1 = np.empty(3)
    v2 = np.empty(3)
    nout = acc.shape[0]             # _NOUT, or _NOUT_LAMBDA when Lambda is wanted
    vals = np.empty(nout)
    four_pi = 4.0 * math.pi
    for _ in range(n):
        i = _draw(rng, kind, L, T, V, v1)
        while True:
            j = _draw(rng, kind, L, T, V, v2)
            if kind != _EMPIRICAL or j != i:
                break
        wt = 1.0
        if kind == _SONINE:
            wt = _sonine_weight(a2, T, v1) * _sonine_weight(a2, T, v2)
        # k uniform on the sphere
        kz = 2.0 * _uniform(rng) - 1.0
        ph = 2.0 * math.pi * _uniform(rng)
        s = math.sqrt(max(0.0, 1.0 - kz * kz))
        kx, ky = s * math.cos(ph), s * math.sin(ph)
        Gk0 = G[0, 0] * kx + G[0, 1] * ky + G[0, 2] * kz
        Gk1 = G[1, 0] * kx + G[1, 1] * ky + G[1, 2] * kz
        Gk2 = G[2, 0] * kx + G[2, 1] * ky + G[2, 2] * kz
        if aniso != 0.0:
            wt *= 1.0 - aniso * (kx * Gk0 + ky * Gk1 + kz * Gk2)
        if wt < 0.0:
            negs[0] += 1.0
        g0_ = v1[0] - v2[0] - Gk0
        g1_ = v1[1] - v2[1] - Gk1
        g2_ = v1[2] - v2[2] - Gk2
        w = kx * g0_ + ky * g1_ + kz * g2_
        for m in range(nout):
            vals[m] = 0.0
        if w > 0.0:
            J = 0.5 * (1.0 + e) * w
            f = four_pi * w * wt
            vals[0] = f * J * kx * kx
            vals[1] = f * J * ky * ky
            vals[2] = f * J * kz * kz
            vals[3] = f * J * kx * ky
            vals[4] = f * J * kx * kz
            vals[5] = f * J * ky * kz
            p0, p1, p2 = v1[0] - J * kx, v1[1] - J * ky, v1[2] - J * kz
            dK = 0.5 * (p0 * p0 + p1 * p1 + p2 * p2 - v1[0] * v1[0] - v1[1] * v1[1] - v1[2] * v1[2])
            vals[6] = -f * kx * dK
            vals[7] = -f * ky * dK
            vals[8] = -f * kz * dK
            vals[9] = f * 0.25 * (1.0 - e * e) * w * w
            if nout > _NOUT:
                # the pair's mean change of V_i V_j, (Delta_1 + Delta_2)/2 with each particle's
                # peculiar velocity at its own position: equal on average to particle 1's change in
                # a homogeneous state, and free of the centre-of-mass velocity's variance
                d0, d1, d2 = v1[0] - v2[0], v1[1] - v2[1], v1[2] - v2[2]
                hJ, JJ = 0.5 * J, J * J
                vals[10] = f * (JJ * kx * kx - 2.0 * hJ * kx * d0)
                vals[11] = f * (JJ * ky * ky - 2.0 * hJ * ky * d1)
                vals[12] = f * (JJ * kz * kz - 2.0 * hJ * kz * d2)
                vals[13] = f * (JJ * kx * ky - hJ * (kx * d1 + d0 * ky))
                vals[14] = f * (JJ * kx * kz - hJ * (kx * d2 + d0 * kz))
                vals[15] = f * (JJ * ky * kz - hJ * (ky * d2 + d1 * kz))
        for m in range(nout):
            acc[m] += vals[m]
            acc2[m] += vals[m] * vals[m]


@dataclass(repr=False)
class F1Integrals(Result):
    """Collisional P^c (3x3), q^c (3) and gamma for one f1, with standard
    errors, the sample count and the wall time; ``production`` (None unless
    asked for) is Lambda (3x3),
    the collisional rate of change of the kinetic pressure tensor,
    Lambda_ij = n^2 g0 < int d2k Theta(w) w (V1'_i V1'_j - V1_i V1_j) > (m = 1), estimated
    with the pair's mean change (lower variance, the same mean in a homogeneous state):
    in homogeneous shear d P^k_ij/dt + L_ik P^k_kj + L_jk P^k_ki = Lambda_ij, and
    tr Lambda / 2 = -gamma - P^c : L (tested)."""

    P: np.ndarray
    P_stderr: np.ndarray
    q: np.ndarray
    q_stderr: np.ndarray
    gamma: float
    gamma_stderr: float
    production: np.ndarray | None
    production_stderr: np.ndarray | None
    samples: int
    seconds: float
    negative_fraction: float
    inputs: dict
    warnings: list = field(default_factory=list)

    def components(self) -> dict:
        out = {}
        for (i, j), n in zip(P_INDEX, ("xx", "yy", "zz", "xy", "xz", "yz")):
            out[f"P_{n}"] = (float(self.P[i, j]), float(self.P_stderr[i, j]))
        for a, n in enumerate("xyz"):
            out[f"q_{n}"] = (float(self.q[a]), float(self.q_stderr[a]))
        out["gamma"] = (self.gamma, self.gamma_stderr)
        for (i, j), n in zip(P_INDEX if self.production is not None else (),
                             ("xx", "yy", "zz", "xy", "xz", "yz")):
            out[f"Lambda_{n}"] = (float(self.production[i, j]), float(self.production_stderr[i, j]))
        return out

    def _payload(self) -> dict:
        return dict(P=self.P, P_stderr=self.P_stderr, q=self.q, q_stderr=self.q_stderr,
                    gamma=self.gamma, gamma_stderr=self.gamma_stderr, production=self.production,
                    production_stderr=self.production_stderr, samples=self.samples,
                    seconds=self.seconds, negative_fraction=self.negative_fraction)


def collision_integrals(f1, *, nu: float, e: float, g0: str = "carnahan-starling",
                        nu_max: float | None = None, grad_u=None, alpha: float = 0.0,
                        samples: int = 1 << 20, seed: int = 0,
                        production: bool = False) -> F1Integrals:
    """P^c, q^c and gamma of ``f1`` with the Enskog pair distribution, or the
    seed's (36)-(38) with ``alpha``; with ``production`` also Lambda.

    Parameters
    ----------
    f1 : Maxwellian, Gaussian, Sonine or Empirical
    nu, e : float
        Solid fraction (below the g0 model's limit) and restitution (0, 1].
    g0, nu_max
        The contact value model (:mod:`granmc.theory.g0`).
    grad_u : (3, 3) array, optional
        L_ij = du_i/dx_j; the partner's mean velocity differs by L . k.
    alpha : float
        The seed's anisotropy of the pair distribution at contact (36): the
        weight 1 - alpha k.L.k/(pi T)^(1/2), T the f1's temperature; 0 is
        Enskog's molecular chaos.
    samples : int
        Pair-and-direction samples, in chunks of 2^16 on their own streams
        spawned from ``seed`` (the numbers do not depend on the thread count).
    production : bool
        Also estimate Lambda (:class:`F1Integrals`), for the second-moment balance
        of :mod:`granmc.flow.uniform_shear`; off by default, since it costs six more
        integrands per sample and changes no other number.
    """
    model = get_g0(g0, nu_max)
    nu = check_real("nu", nu, lo=0.0, hi=min(model.nu_max, DENSEST_PACKING), lo_open=True,
                    hi_open=True)
    e = check_real("e", e, lo=0.0, hi=1.0, lo_open=True)
    samples = check_int("samples", samples, 2, accept_float=True)
    alpha = check_real("alpha", alpha)
    G = np.zeros((3, 3)) if grad_u is None else np.asarray(grad_u, dtype=float)
    if G.shape != (3, 3) or not np.all(np.isfinite(G)):
        raise InputError("grad_u must be a finite 3x3 matrix")
    kind, L, a2, T, V = f1._params()
    nout = _NOUT_LAMBDA if production else _NOUT
    t0 = time.perf_counter()
    nch = -(-samples // CHUNK)
    counts = np.full(nch, CHUNK, dtype=np.int64)
    counts[-1] = samples - CHUNK * (nch - 1)
    acc, acc2, negs = run_streams(_chunk, chunk_states(seed, 0, nch), counts,
                                  (kind, np.ascontiguousarray(L), a2, T, V, e, G,
                                   alpha / math.sqrt(math.pi * T)), (nout, nout, 1))
    s, s2 = acc.sum(axis=0), acc2.sum(axis=0)
    mean = s / samples
    var = np.maximum(s2 / samples - mean * mean, 0.0)
    se = np.sqrt(var / (samples - 1))
    n = 6.0 * nu / math.pi
    c = 0.5 * n * n * float(model(nu))
    val, err = c * mean, c * se
    return F1Integrals(P=sym_to_tensor(val[:6]), P_stderr=sym_to_tensor(err[:6]), q=val[6:9],
                       q_stderr=err[6:9], gamma=float(val[9]), gamma_stderr=float(err[9]),
                       production=sym_to_tensor(2.0 * val[_NOUT:]) if production else None,
                       production_stderr=sym_to_tensor(2.0 * err[_NOUT:]) if production else None,
                       samples=samples, seconds=time.perf_counter() - t0,
                       negative_fraction=float(negs.sum()) / samples,
                       inputs=dict(f1=type(f1).__name__, nu=nu, e=e, g0=model.name, T=T, a2=a2,
                                   grad_u=G, alpha=alpha, samples=samples, seed=seed))
