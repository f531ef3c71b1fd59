"""Steady uniform shear of the Enskog equation with an anisotropic Gaussian f1.

In homogeneous simple shear u_x = a z (L_xz = a) the kinetic pressure tensor
P^k = n <V V> obeys the second-moment balance of the Enskog equation

    d P^k_ij/dt + L_ik P^k_kj + L_jk P^k_ki = Lambda_ij,

with Lambda the collisional rate of change of P^k
(:attr:`granmc.integrals.any_f1.F1Integrals.production`).  Closing it with
the anisotropic Gaussian f1 whose covariance is C = P^k/n (Grad's 10-moment
form; to first order in the anisotropy it is Grad's f1) turns the steady state
into four equations for C_xx, C_yy, C_zz, C_xz:

    2 a n C_xz = Lambda_xx,   0 = Lambda_yy,   0 = Lambda_zz,   a n C_zz = Lambda_xz.

Lambda is computed by the any-f1 Monte Carlo with the Enskog pair
distribution, whose partner carries u + a k_z x̂: the shear rate enters to all
orders, in f1's anisotropy and in the relative velocity at contact, where the
Navier-Stokes closures (the seed's, Lun's, Garzó-Dufty's) keep only the first.
The equations are solved with common random numbers (one seed: the same
normal deviates and contact directions for every C, so the residual is a
smooth function of C) and repeated on independent seeds, whose spread is the
standard error.  Trace of the balance: a S = gamma, S = -(P^k_xz + P^c_xz).

The same balance in Grad's approximation, :func:`grad_uniform_shear`, closes it
with Grad's f1 (first order in the anisotropy Pi = P^k - n T I, the order
Santos, Garzó & Dufty (2004) keep) and evaluates Lambda and P^c
deterministically (:mod:`granmc.theory.grad_moments`, all orders in the shear
rate): no sampling noise, about 10 ms a state.  The two routes differ by the
terms of second order in Pi that the Gaussian keeps and Grad's f1 drops.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConvergenceError
from ..names import UNIFORM_SHEAR_F1
from ..integrals.any_f1 import Gaussian, collision_integrals
from ..theory.state import check_int, check_real

__all__ = ["UniformShearState", "GradShearState", "gaussian_uniform_shear", "grad_uniform_shear",
           "rheology_beside", "F1_CHOICES"]


@dataclass(frozen=True)
class _ShearRheology:
    """What both routes return: the state and its stresses (kinetic + collisional)."""

    nu: float
    e: float
    shear_rate: float
    T: float
    S: float
    N: float
    S_over_N: float
    N1: float
    N2: float

    @property
    def pressure(self) -> float:
        """tr P/3 = P_zz + (N1 - N2)/3."""
        return self.N + (self.N1 - self.N2) / 3.0


@dataclass(frozen=True)
class UniformShearState(_ShearRheology):
    """The steady uniform-shear state of the Gaussian-f1 Enskog balance, mean over seeds.

    ``T`` = tr C/3; ``S`` = -P_xz and ``N`` = P_zz (kinetic + collisional);
    ``N1`` = P_xx - P_zz and ``N2`` = P_zz - P_yy (normal stress differences);
    each with its standard error over ``seeds`` independent solves of
    ``samples`` samples.
    """

    stderr: dict
    C: np.ndarray
    samples: int
    seeds: int
    seconds: float
    per_seed: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return dict(nu=self.nu, e=self.e, shear_rate=self.shear_rate, T=self.T, S=self.S, N=self.N,
                    S_over_N=self.S_over_N, N1=self.N1, N2=self.N2, stderr=dict(self.stderr),
                    C=self.C.tolist(), samples=self.samples, seeds=self.seeds, seconds=self.seconds)


def _C_of(x):
    cxx, cyy, czz = np.exp(x[:3])
    r = math.tanh(x[3])           # correlation coefficient: C stays positive definite
    cxz = r * math.sqrt(cxx * czz)
    return np.array([[cxx, 0.0, cxz], [0.0, cyy, 0.0], [cxz, 0.0, czz]])


def _solve_one(nu, e, a, g0, nu_max, samples, seed, T0):
    from scipy.optimize import root
    n = 6.0 * nu / math.pi
    L = np.zeros((3, 3))
    L[0, 2] = a

    def integrals(x):
        return collision_integrals(Gaussian(tuple(map(tuple, _C_of(x)))), nu=nu, e=e, g0=g0,
                                   nu_max=nu_max, grad_u=L, samples=samples, seed=seed, production=True)

    def resid(x):
        C = _C_of(x)
        lam = integrals(x).production
        scale = n * a * max(np.trace(C) / 3.0, 1e-300) ** 0.5 * math.sqrt(T0)
        return np.array([lam[0, 0] - 2.0 * a * n * C[0, 2], lam[1, 1], lam[2, 2],
                         lam[0, 2] - a * n * C[2, 2]]) / scale

    x0 = np.array([math.log(T0)] * 3 + [math.atanh(-0.2)])
    sol = root(resid, x0, method="hybr", options=dict(xtol=1e-10))
    if not sol.success or np.max(np.abs(sol.fun)) > 1e-6:
        raise ConvergenceError(f"the Gaussian uniform-shear balance did not converge at nu = {nu:g}, "
                               f"e = {e:g} (seed {seed}): {sol.message}", "not_converged")
    I = integrals(sol.x)
    C = _C_of(sol.x)
    P = n * C + I.P
    return dict(T=float(np.trace(C) / 3.0), S=float(-P[0, 2]), N=float(P[2, 2]),
                S_over_N=float(-P[0, 2] / P[2, 2]), N1=float(P[0, 0] - P[2, 2]),
                N2=float(P[2, 2] - P[1, 1]), C=C, gamma=I.gamma)


def gaussian_uniform_shear(nu: float, e: float, shear_rate: float = 1.0, *,
                           g0: str = "carnahan-starling", nu_max: float | None = None,
                           samples: int = 1 << 19, seeds: int = 4, seed: int = 0,
                           T_start: float | None = None) -> UniformShearState:
    """Solve the steady Gaussian-f1 Enskog balance of uniform shear (module docstring).

    Parameters
    ----------
    nu, e : float
        Solid fraction and restitution (0 < e < 1: an elastic fluid has no steady shear).
    shear_rate : float
        a = du_x/dz (reduced units m = sigma = 1).
    g0, nu_max :
        The contact value model of the Enskog pair distribution.
    samples : int
        Monte Carlo samples of each evaluation of Lambda.
    seeds : int
        Independent solves (seeds ``seed``, ``seed + 1``, ...); their spread gives the
        standard errors (at least 2).
    T_start : float, optional
        First guess of T (default: the Garzó-Dufty prediction).

    Returns
    -------
    UniformShearState
    """
    from .closures import make_closure
    from .homogeneous import predict_shear
    nu = check_real("nu", nu, lo=0.0, hi=0.7405, lo_open=True, hi_open=True)
    e = check_real("e", e, lo=0.0, hi=1.0, hi_open=True)
    shear_rate = check_real("shear_rate", shear_rate, lo=0.0, lo_open=True)
    samples = check_int("samples", samples, 1 << 12, accept_float=True)
    seeds = check_int("seeds", seeds, 2)
    if T_start is None:
        T_start = predict_shear(make_closure("garzo-dufty", e, g0=g0, nu_max=nu_max), nu, shear_rate).T
    T_start = check_real("T_start", T_start, lo=0.0, lo_open=True)
    t0 = time.perf_counter()
    runs = [_solve_one(nu, e, shear_rate, g0, nu_max, samples, seed + k, T_start) for k in range(seeds)]
    keys = ("T", "S", "N", "S_over_N", "N1", "N2")
    mean = {k: float(np.mean([r[k] for r in runs])) for k in keys}
    se = {k: float(np.std([r[k] for r in runs], ddof=1) / math.sqrt(seeds)) for k in keys}
    C = np.mean([r["C"] for r in runs], axis=0)
    return UniformShearState(nu=nu, e=e, shear_rate=shear_rate, stderr=se, C=C, samples=samples,
                             seeds=seeds, seconds=time.perf_counter() - t0,
                             per_seed=[{k: r[k] for k in keys} for r in runs], **mean)


@dataclass(frozen=True)
class GradShearState(_ShearRheology):
    """The steady uniform-shear state of the Enskog balance closed with Grad's f1.

    ``T`` = tr P^k/(3n); ``S`` = -P_xz, ``N`` = P_zz (kinetic + collisional),
    ``N1`` = P_xx - P_zz, ``N2`` = P_zz - P_yy; ``C`` = P^k/n; ``anisotropy`` is
    max |Pi_ij|/(n T), the size of the term Grad's f1 keeps to first order
    (its square is the order of the neglected terms).  Deterministic: no
    standard errors (the quadrature's error is below 1e-12 relative).
    """

    C: np.ndarray
    anisotropy: float
    seconds: float

    def to_dict(self) -> dict:
        return dict(nu=self.nu, e=self.e, shear_rate=self.shear_rate, T=self.T, S=self.S, N=self.N,
                    S_over_N=self.S_over_N, N1=self.N1, N2=self.N2, C=self.C.tolist(),
                    anisotropy=self.anisotropy, seconds=self.seconds)


def _grad_Pi(x, n, T):
    pxx, pyy, pxz = x
    return n * T * np.array([[pxx, 0.0, pxz], [0.0, pyy, 0.0], [pxz, 0.0, -pxx - pyy]])


def grad_uniform_shear(nu: float, e: float, shear_rate: float = 1.0, *,
                       g0: str = "carnahan-starling", nu_max: float | None = None) -> GradShearState:
    """Solve the steady uniform-shear balance with Grad's f1 (module docstring).

    The four equations of the Gaussian route, with Lambda and P^c of
    :func:`granmc.theory.grad_moments.grad_collision_moments` (first order in
    Pi, every order in the shear rate), solved for T and Pi by Newton's method.

    Parameters
    ----------
    nu, e : float
        Solid fraction and restitution (0 < e < 1).
    shear_rate : float
        a = du_x/dz (reduced units m = sigma = 1).
    g0, nu_max :
        The contact value model of the Enskog pair distribution.

    Returns
    -------
    GradShearState

    Raises
    ------
    ConvergenceError
        When Newton's method does not converge (``not_converged``).
    """
    from scipy.optimize import root
    from ..theory.g0 import get_g0
    from ..theory.grad_moments import grad_collision_moments
    from .closures import make_closure
    from .homogeneous import predict_shear
    model = get_g0(g0, nu_max)
    nu = check_real("nu", nu, lo=0.0, hi=min(model.nu_max, 0.7405), lo_open=True, hi_open=True)
    e = check_real("e", e, lo=0.0, hi=1.0, hi_open=True)
    a = check_real("shear_rate", shear_rate, lo=0.0, lo_open=True)
    t0 = time.perf_counter()
    chi = float(model(nu))
    n = 6.0 * nu / math.pi
    L = np.zeros((3, 3))
    L[0, 2] = a
    T0 = predict_shear(make_closure("garzo-dufty", e, g0=g0, nu_max=nu_max), nu, a).T

    def parts(x):
        T = T0 * math.exp(x[0])
        Pi = _grad_Pi(x[1:], n, T)
        return T, Pi, grad_collision_moments(nu, e, chi, T, Pi, L)

    def resid(x):
        T, Pi, m = parts(x)
        Pk = n * T * np.eye(3) + Pi
        lam = m.production
        return np.array([lam[0, 0] - 2.0 * a * Pk[0, 2], lam[1, 1], lam[2, 2],
                         lam[0, 2] - a * Pk[2, 2]]) / (n * T * a)

    sol = root(resid, np.array([0.0, 0.0, 0.0, -0.1]), method="hybr", options=dict(xtol=1e-13))
    if not sol.success or np.max(np.abs(sol.fun)) > 1e-9:
        raise ConvergenceError(f"the Grad uniform-shear balance did not converge at nu = {nu:g}, "
                               f"e = {e:g}: {sol.message}", "not_converged")
    T, Pi, m = parts(sol.x)
    P = n * T * np.eye(3) + Pi + m.P
    return GradShearState(nu=nu, e=e, shear_rate=a, T=float(T), S=float(-P[0, 2]), N=float(P[2, 2]),
                          S_over_N=float(-P[0, 2] / P[2, 2]), N1=float(P[0, 0] - P[2, 2]),
                          N2=float(P[2, 2] - P[1, 1]), C=T * np.eye(3) + Pi / n,
                          anisotropy=float(np.abs(Pi).max() / (n * T)),
                          seconds=time.perf_counter() - t0)


#: the ``f1`` choices of the homogeneous-shear scenes
F1_CHOICES = UNIFORM_SHEAR_F1


def rheology_beside(f1: str, case, measured: dict, compare):
    """The uniform-shear rheology with ``f1`` beside a homogeneous-shear simulation.

    Parameters
    ----------
    f1 : {"grad", "gaussian", "none"}
        ``grad``: :func:`grad_uniform_shear` (deterministic, ~30 ms);
        ``gaussian``: :func:`gaussian_uniform_shear` (Monte Carlo, 4 seeds of
        2^19 samples, ~40 s, seeded by ``case.seed``); ``none``: nothing.
    case :
        The simulated state: ``nu``, ``e``, ``shear_rate``, ``g0``, ``nu_max``, ``seed``.
    measured : dict
        ``{observable: (value, stderr)}`` for observables among ``T``, ``S``,
        ``N``, ``S_over_N``, ``N1``, ``N2`` (the last two over the pressure).
    compare : callable
        ``compare(predicted, value, stderr) -> dict``, the simulation's own comparison.

    Returns
    -------
    (str, dict) or None
        ``("uniform-shear(<f1>)", {observable: compare(...)})``, or ``{"error": ...}``
        when the balance does not converge; None for ``none``.
    """
    if f1 not in F1_CHOICES:
        raise ValueError(f"f1 must be one of {', '.join(F1_CHOICES)}, got {f1!r}")
    if f1 == "none":
        return None
    name = f"uniform-shear({f1})"
    kw = dict(g0=case.g0, nu_max=case.nu_max)
    try:
        st = (grad_uniform_shear(case.nu, case.e, case.shear_rate, **kw) if f1 == "grad" else
              gaussian_uniform_shear(case.nu, case.e, case.shear_rate, seed=case.seed, **kw))
    except ConvergenceError as exc:
        return name, dict(error=str(exc))
    pred = dict(T=st.T, S=st.S, N=st.N, S_over_N=st.S_over_N, N1=st.N1 / st.pressure,
                N2=st.N2 / st.pressure)
    return name, {k: compare(pred[k], v, se) for k, (v, se) in measured.items()}
