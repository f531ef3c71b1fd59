"""Closure objects for the shear-flow solver (:mod:`granmc.flow.shear`).

A closure supplies, at fixed restitution ``e`` (and anisotropy ``alpha`` where
the theory has one), the four coefficients the balance laws (43)-(45) need, as
vectorised functions of the solid fraction ``nu`` and temperature ``T``:

* ``pressure(nu, T)``        p, with P_zz = p in plane shear (47),
* ``shear_viscosity(nu, T)`` mu, with P_xz = -mu u' (46),
* ``conductivity(nu, T)``    kappa, with q_z = -kappa T' (48),
* ``dissipation(nu, T)``     gamma at tr D = 0 (49).

Shared structure
----------------
All three closure families here are purely collisional and share

    p = a_p Phi(nu) T,   mu = a_mu Phi(nu) T^{1/2},
    kappa = a_k Phi(nu) T^{1/2},   gamma = a_g Phi(nu) T^{3/2},

with ``Phi(nu) = rho_p nu^2 g0(nu)`` (Carnahan-Starling g0, eq 10) and
dimensionless constants ``a_*`` that depend on e (and alpha) only (reduced
units m = sigma = 1, rho_p = 6/pi).  :meth:`Closure.scaling` *measures* the
constants from the closure's own functions and checks the structure at several
(nu, T) points; the solver uses only the measured constants.  At a local
pressure P the coefficients then follow without nu:
``mu = (a_mu/a_p) P T^{-1/2}``, ``kappa = (a_k/a_p) P T^{-1/2}``,
``gamma = (a_g/a_p) P T^{1/2}`` -- this is why (53) and (60) are linear in
``w = T^{1/2}``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..theory.closed_forms import transport_coefficients
from ..theory.state import check_real
from ..theory.g0 import dnu2g0 as _dnu2g0, nu2g0 as _nu2g0, nu_from_nu2g0 as _nu_from_nu2g0

__all__ = ["RHO_P", "Closure", "ClosureScaling", "ClosedFormClosure", "LunClosure",
           "MCClosure", "phi", "nu_from_phi"]

RHO_P = 6.0 / math.pi   # particle material density in reduced units m = sigma = 1


def phi(nu):
    """Phi(nu) = rho_p nu^2 g0(nu), the density factor shared by all closures."""
    return RHO_P * _nu2g0(nu)


def dphi_dnu(nu):
    """d Phi / d nu = rho_p (2 nu g0 + nu^2 g0')."""
    return RHO_P * _dnu2g0(nu)


def nu_from_phi(y) -> np.ndarray:
    """Invert Phi(nu) = y (vectorised, y > 0) for nu in (0, 1)."""
    y = np.asarray(y, dtype=float)
    if np.any(~np.isfinite(y)) or np.any(y <= 0):
        raise InputError("the local pressure function p/(a_p T) must be positive and finite")
    return _nu_from_nu2g0(y / RHO_P)


@dataclass(frozen=True)
class ClosureScaling:
    """The measured constants of the shared structure (see module docstring).

    ``a_p, a_mu, a_k, a_g`` are dimensionless; ``mu_hat = a_mu/a_p`` etc. are
    the coefficients at unit local pressure, e.g. ``kappa = k_hat P T^{-1/2}``.
    """

    a_p: float
    a_mu: float
    a_k: float
    a_g: float

    @property
    def mu_hat(self) -> float:
        return self.a_mu / self.a_p

    @property
    def k_hat(self) -> float:
        return self.a_k / self.a_p

    @property
    def g_hat(self) -> float:
        return self.a_g / self.a_p

    def perturbed(self, **delta) -> "ClosureScaling":
        d = dict(a_p=self.a_p, a_mu=self.a_mu, a_k=self.a_k, a_g=self.a_g)
        for k, v in delta.items():
            d[k] += v
        return ClosureScaling(**d)


_PROBES = ((0.05, 0.3), (0.3, 1.0), (0.45, 2.7), (0.58, 0.01))


class Closure:
    """Base class: subclasses implement the four coefficient functions.

    Attributes ``e`` and ``alpha`` are validated with :func:`check_real`.
    ``name`` is a short label ("closed", "lun", "mc").
    """

    name = "closure"

    def __init__(self, e: float, alpha: float = 1.0):
        self.e = check_real("e", e, lo=0.0, hi=1.0)
        self.alpha = check_real("alpha", alpha, lo=0.0)
        self._scaling: ClosureScaling | None = None

    # --- the four coefficients (vectorised in nu, T) -------------------------
    def pressure(self, nu, T):
        raise NotImplementedError

    def shear_viscosity(self, nu, T):
        raise NotImplementedError

    def conductivity(self, nu, T):
        raise NotImplementedError

    def dissipation(self, nu, T):
        raise NotImplementedError

    # --- structure ----------------------------------------------------------
    def scaling(self, *, rtol: float = 1e-10) -> ClosureScaling:
        """Measure (a_p, a_mu, a_k, a_g) and check the shared structure.

        Raises ``ValueError`` if the closure's functions are not of the form
        ``a Phi(nu) T^k`` with k = 1, 1/2, 1/2, 3/2 to relative tolerance rtol.
        """
        if self._scaling is not None:
            return self._scaling
        nus = np.array([p[0] for p in _PROBES])
        Ts = np.array([p[1] for p in _PROBES])
        F = phi(nus)
        vals = {
            "a_p": np.asarray(self.pressure(nus, Ts), float) / (F * Ts),
            "a_mu": np.asarray(self.shear_viscosity(nus, Ts), float) / (F * np.sqrt(Ts)),
            "a_k": np.asarray(self.conductivity(nus, Ts), float) / (F * np.sqrt(Ts)),
            "a_g": np.asarray(self.dissipation(nus, Ts), float) / (F * Ts ** 1.5),
        }
        out = {}
        for k, v in vals.items():
            ref = v[1]
            if not np.all(np.isfinite(v)) or np.any(np.abs(v - ref) > rtol * max(abs(ref), 1e-300)):
                raise ValueError(f"closure {self.name!r}: {k} is not state independent "
                                 f"(values {v.tolist()}); the shear solver needs the "
                                 "structure a Phi(nu) T^k")
            out[k] = float(ref)
        if out["a_p"] <= 0 or out["a_mu"] <= 0 or out["a_k"] <= 0 or out["a_g"] < 0:
            raise InputError(f"closure {self.name!r}: coefficients must be positive "
                             f"(gamma >= 0), got {out}")
        self._scaling = ClosureScaling(**out)
        return self._scaling

    def nu_from_pressure(self, p, T):
        """Solid fraction with pressure(nu, T) = p, using the shared structure."""
        sc = self.scaling()
        return nu_from_phi(np.asarray(p, float) / (sc.a_p * np.asarray(T, float)))

    def describe(self) -> dict:
        sc = self.scaling()
        return dict(closure=self.name, e=self.e, alpha=self.alpha, a_p=sc.a_p, a_mu=sc.a_mu,
                    a_k=sc.a_k, a_g=sc.a_g)

    def __repr__(self):
        return f"{type(self).__name__}(e={self.e:g}, alpha={self.alpha:g})"


class ClosedFormClosure(Closure):
    """Jenkins & Savage (1983) closed forms (40)-(42), via :mod:`granmc.theory.closed_forms`.

    p = 2 (1+e) rho_p nu^2 g0 T (47), mu = kappa (2+alpha)/5 (46),
    kappa = 2 rho_p nu^2 g0 (1+e) (T/pi)^{1/2} (below 40), gamma = 6 (1-e) kappa T (49).
    The functions call :func:`granmc.theory.closed_forms.transport_coefficients` point
    by point, so :meth:`scaling` checks the structure against that code.
    """

    name = "closed"

    def _tc(self, nu, T, attr):
        nu, T = np.broadcast_arrays(np.asarray(nu, float), np.asarray(T, float))
        out = np.empty(nu.shape)
        for idx in np.ndindex(nu.shape):
            out[idx] = getattr(transport_coefficients(nu[idx], self.e, self.alpha, T[idx]), attr)
        return float(out) if out.ndim == 0 else out

    def pressure(self, nu, T):
        return self._tc(nu, T, "pressure")

    def shear_viscosity(self, nu, T):
        return self._tc(nu, T, "shear_viscosity")

    def conductivity(self, nu, T):
        return self._tc(nu, T, "conductivity")

    def dissipation(self, nu, T):
        return self._tc(nu, T, "dissipation")


class LunClosure(Closure):
    """Collisional parts of Lun, Savage, Jeffrey & Chepurniy (1984) ("LUN_1984").

    With eta = (1+e)/2 and the kinetic-theory coefficients written as in MFIX
    (``gt_pde_lun``; granular gas without interstitial fluid), the terms of
    order Phi(nu) = rho_p nu^2 g0 are kept (the dense, purely collisional part;
    the kinetic 1/g0 and mixed O(nu) terms are dropped, as Jenkins & Savage
    neglect streaming).  In reduced units (m = sigma = 1):

    * p     = 4 eta Phi T                          (same as JS83 47)
    * mu    = Phi T^{1/2} pi^{1/2} [ 2 eta (3 eta - 2) / (15 (2 - eta)) + 8 eta / (5 pi) ]
    * kappa = Phi T^{1/2} [ 9 pi^{1/2} eta^2 (4 eta - 3) / (41 - 33 eta) + 4 eta / pi^{1/2} ]
    * gamma = 12 (1 - e^2) Phi T^{3/2} / pi^{1/2}   (same as JS83 49)

    The second terms of mu and kappa are exactly the JS83 values with alpha = 0;
    ``alpha`` is not a parameter of this theory (it is stored as 0).
    """

    name = "lun"

    def __init__(self, e: float):
        super().__init__(e, 0.0)
        eta = 0.5 * (1.0 + self.e)
        sp = math.sqrt(math.pi)
        self.c_p = 4.0 * eta
        self.c_mu = sp * (2.0 * eta * (3.0 * eta - 2.0) / (15.0 * (2.0 - eta)) + 8.0 * eta / (5.0 * math.pi))
        self.c_k = 9.0 * sp * eta * eta * (4.0 * eta - 3.0) / (41.0 - 33.0 * eta) + 4.0 * eta / sp
        self.c_g = 12.0 * (1.0 - self.e ** 2) / sp
        if self.c_mu <= 0 or self.c_k <= 0:
            raise InputError(f"e must be large enough for positive Lun collisional viscosity "
                             f"and conductivity, got e={self.e:g}")

    def pressure(self, nu, T):
        return self.c_p * phi(nu) * np.asarray(T, float)

    def shear_viscosity(self, nu, T):
        return self.c_mu * phi(nu) * np.sqrt(np.asarray(T, float))

    def conductivity(self, nu, T):
        return self.c_k * phi(nu) * np.sqrt(np.asarray(T, float))

    def dissipation(self, nu, T):
        return self.c_g * phi(nu) * np.asarray(T, float) ** 1.5

    def __repr__(self):
        return f"LunClosure(e={self.e:g})"


class MCClosure(Closure):
    """Coefficients estimated by the Monte Carlo collision integrals.

    Holds the four dimensionless constants and their standard errors.  Build
    it from the estimator with :meth:`from_estimator`, or directly.

    Parameters
    ----------
    e, alpha : float
        Restitution and anisotropy used by the estimator.
    a_p, a_mu, a_k, a_g : float
        Dimensionless coefficients (see module docstring).
    stderr : dict, optional
        Standard errors with the same keys.
    """

    name = "mc"

    def __init__(self, e: float, alpha: float, a_p: float, a_mu: float, a_k: float, a_g: float,
                 stderr: dict | None = None, info: dict | None = None):
        super().__init__(e, alpha)
        self.a = dict(a_p=check_real("a_p", a_p, lo=0.0, lo_open=True),
                      a_mu=check_real("a_mu", a_mu, lo=0.0, lo_open=True),
                      a_k=check_real("a_k", a_k, lo=0.0, lo_open=True),
                      a_g=check_real("a_g", a_g, lo=0.0))
        se = dict(stderr or {})
        self.stderr = {k: check_real(f"stderr[{k}]", se.get(k, 0.0), lo=0.0) for k in self.a}
        self.info = dict(info or {})

    @classmethod
    def from_estimator(cls, e: float, alpha: float = 1.0, *, rtol: float = 1e-3, seed: int = 0,
                       samples: int | None = None, threads: int | None = None,
                       nu: float = 0.3, T: float = 1.0, shear_rate: float = 0.1,
                       grad_T: float = 0.1) -> "MCClosure":
        """Estimate the coefficients with :func:`granmc.integrals.estimator.estimate`.

        Each coefficient comes from its own estimator run, on independent
        streams (seeds spawned from ``seed``), so that the four are statistically
        independent and the error propagation of :func:`granmc.flow.shear` (which
        adds their effects in quadrature) is exact to first order:

        * ``a_p = P_zz / (Phi T)`` and ``a_g = gamma / (Phi T^{3/2})`` from two
          runs at rest;
        * ``a_mu = -P_xz / (shear_rate Phi T^{1/2})`` in simple shear ``u_x = shear_rate z``;
        * ``a_k = -q_z / (grad_T Phi T^{1/2})`` with ``T' = grad_T``.

        For the linearised f2 (38) the quotients are state independent.
        Standard errors are divided the same way.
        """
        from ..integrals.estimator import estimate
        from ..theory.state import FlowState

        e = check_real("e", e, lo=0.0, hi=1.0)
        alpha = check_real("alpha", alpha, lo=0.0)
        shear_rate = check_real("shear_rate", shear_rate, lo=0.0, lo_open=True)
        grad_T = check_real("grad_T", grad_T, lo=0.0, lo_open=True)
        kw = {}
        if samples is not None:
            kw["samples"] = samples
        elif rtol is not None:
            kw["rtol"] = rtol
        if threads is not None:
            kw["threads"] = threads
        seeds = [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(4)]
        rest = FlowState(nu=nu, e=e, alpha=alpha, T=T)
        shear = FlowState.simple_shear(nu, e, alpha=alpha, T=T, G=shear_rate)
        cond = FlowState(nu=nu, e=e, alpha=alpha, T=T, grad_T=[0.0, 0.0, grad_T])
        rp, rg, rm, rk = (estimate(st, seed=sd, **kw)
                          for st, sd in zip((rest, rest, shear, cond), seeds))
        F = phi(rest.nu)
        sT = math.sqrt(rest.T)
        a = dict(a_p=rp.P[2, 2] / (F * rest.T), a_mu=-rm.P[0, 2] / (shear_rate * F * sT),
                 a_k=-rk.q[2] / (grad_T * F * sT), a_g=rg.gamma / (F * rest.T * sT))
        se = dict(a_p=rp.P_stderr[2, 2] / (F * rest.T), a_mu=rm.P_stderr[0, 2] / (shear_rate * F * sT),
                  a_k=rk.q_stderr[2] / (grad_T * F * sT), a_g=rg.gamma_stderr / (F * rest.T * sT))
        runs = (rp, rg, rm, rk)
        info = dict(samples=sum(r.samples for r in runs), seconds=sum(r.seconds for r in runs),
                    rtol=rtol, seed=seed, nu=rest.nu, T=rest.T,
                    converged=all(r.converged for r in runs))
        return cls(e, alpha, stderr={k: float(v) for k, v in se.items()}, info=info,
                   **{k: float(v) for k, v in a.items()})

    def with_coefficients(self, **a) -> "MCClosure":
        """A copy with some coefficients replaced (for error propagation)."""
        d = dict(self.a)
        d.update(a)
        return MCClosure(self.e, self.alpha, stderr=self.stderr, info=self.info, **d)

    def pressure(self, nu, T):
        return self.a["a_p"] * phi(nu) * np.asarray(T, float)

    def shear_viscosity(self, nu, T):
        return self.a["a_mu"] * phi(nu) * np.sqrt(np.asarray(T, float))

    def conductivity(self, nu, T):
        return self.a["a_k"] * phi(nu) * np.sqrt(np.asarray(T, float))

    def dissipation(self, nu, T):
        return self.a["a_g"] * phi(nu) * np.asarray(T, float) ** 1.5


def make_closure(kind: str, e: float, alpha: float = 1.0, **mc_kw) -> Closure:
    """``"closed"`` | ``"lun"`` | ``"mc"`` -> a closure object."""
    if kind == "closed":
        return ClosedFormClosure(e, alpha)
    if kind == "lun":
        return LunClosure(e)
    if kind == "mc":
        return MCClosure.from_estimator(e, alpha, **mc_kw)
    raise InputError(f"closure must be one of closed, mc, lun; got {kind!r}")
