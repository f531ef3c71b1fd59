"""Closure objects for the shear-flow solver (:mod:`granmc.flow.shear`).

A closure supplies, at fixed restitution ``e`` (and anisotropy ``alpha`` where
the theory has one) and for a g0 model (:mod:`granmc.theory.g0`, default
Carnahan-Starling), the four coefficients the balance laws (43)-(45) need, as
vectorised functions of the solid fraction ``nu`` and temperature ``T``
(reduced units m = sigma = 1, rho_p = 6/pi):

* ``pressure(nu, T)``        p, with P_zz = p in plane shear (47),
* ``shear_viscosity(nu, T)`` mu, with P_xz = -mu u' (46),
* ``conductivity(nu, T)``    kappa, with q_z = -kappa T' (48),
* ``dissipation(nu, T)``     gamma at tr D = 0 (49),

and their derivatives, :meth:`Closure.derivatives` (analytic where the
closure has them, Richardson-extrapolated central differences otherwise; see
:func:`richardson_derivative`).  The solver needs nothing else: any closure of
any form can be handed to it.

Closures here
-------------
``closed``           :class:`ClosedFormClosure`, Jenkins & Savage (1983) (40)-(42), collisional.
``lun``              :class:`LunClosure`, the full Lun et al. (1984) closure: streaming + collisional.
``lun-collisional``  :class:`LunCollisionalClosure`, its collisional (order nu^2 g0) part.
``lun-mfix``         :class:`LunClosure` with MFIX's viscosity factor (2 + A)/3, A = 1.6.
``mc``               :class:`MCClosure`, Monte Carlo estimates of the collision integrals.

Scaling structure
-----------------
The collisional closures (closed, lun-collisional, mc) have the form
``p = a_p Phi T, mu = a_mu Phi T^{1/2}, kappa = a_k Phi T^{1/2},
gamma = a_g Phi T^{3/2}`` with ``Phi = rho_p nu^2 g0(nu)``; they derive from
:class:`ScalingClosure` and :meth:`Closure.scaling` returns their constants
(``None`` for a closure without the structure, e.g. the full Lun closure).
The solver has a fast path for this structure (the pressure is then an
unknown and nu is eliminated); see :mod:`granmc.flow.discrete`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError, InputError, WarningRecord
from ..theory.closed_forms import transport_coefficients
from ..theory.g0 import G0Model, get_g0, invert_increasing
from ..theory.state import check_real

__all__ = ["RHO_P", "COEFFICIENT_NAMES", "Closure", "ScalingClosure", "ClosureScaling",
           "ClosedFormClosure", "LunClosure", "LunCollisionalClosure", "MCClosure",
           "Perturbation", "CLOSURE_NAMES", "MFIX_ALPHA", "make_closure", "phi", "nu_from_phi",
           "richardson_derivative"]

RHO_P = 6.0 / math.pi   # particle material density in reduced units m = sigma = 1
COEFFICIENT_NAMES = ("pressure", "shear_viscosity", "conductivity", "dissipation")
from ..names import CLOSURE_NAMES, CLOSURES, MFIX_ALPHA  # noqa: E402
from ..names import DEFAULT_MC_RTOL as MC_RTOL_DEFAULT  # noqa: E402
_CS = get_g0()


def phi(nu, g0: G0Model | None = None):
    """Phi(nu) = rho_p nu^2 g0(nu), the density factor of every collisional coefficient."""
    return RHO_P * (g0 or _CS).nu2g0(nu)


def dphi_dnu(nu, g0: G0Model | None = None):
    """d Phi / d nu = rho_p (2 nu g0 + nu^2 g0')."""
    return RHO_P * (g0 or _CS).dnu2g0(nu)


def nu_from_phi(y, g0: G0Model | None = None) -> np.ndarray:
    """Invert Phi(nu) = y (vectorised, y > 0) for nu in (0, nu_max)."""
    y = np.asarray(y, dtype=float)
    if np.any(~np.isfinite(y)) or np.any(y <= 0):
        raise InputError("the local pressure function p/(a_p T) must be positive and finite")
    return (g0 or _CS).nu_from_nu2g0(y / RHO_P)


def richardson_derivative(f, x, h):
    """df/dx by Richardson-extrapolated central differences (error O(h^4)).

    ``D(h) = (f(x+h) - f(x-h))/(2h)``, result ``(4 D(h/2) - D(h))/3``.  With
    ``h`` one hundredth of the distance to the nearest end of f's domain the
    truncation error is ~1e-8 relative and the rounding error ~1e-13; the
    Newton iteration only needs its Jacobian to that accuracy (the residual,
    evaluated exactly, decides convergence).
    """
    d1 = (f(x + h) - f(x - h)) / (2.0 * h)
    d2 = (f(x + 0.5 * h) - f(x - 0.5 * h)) / h
    return (4.0 * d2 - d1) / 3.0


@dataclass(frozen=True)
class ClosureScaling:
    """The constants of the scaling structure (see module docstring).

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


@dataclass(frozen=True)
class Perturbation:
    """One independent uncertain input of a closure, for error propagation.

    The solver re-solves with ``plus`` and ``minus`` and adds
    ``(factor * (f(plus) - f(minus)) / 2)^2`` to each output's variance
    (``factor`` rescales a one-sided clipped step back to +-1 stderr).
    """

    name: str
    stderr: float
    plus: "Closure"
    minus: "Closure"
    factor: float = 1.0


_PROBES = ((0.05, 0.3), (0.3, 1.0), (0.45, 2.7), (0.58, 0.01))


class Closure:
    """Base class of every closure.

    Subclasses implement the four coefficient functions (vectorised in nu, T;
    reduced units).  Optional: ``second_viscosity`` and ``bulk_viscosity``
    (``None`` where the theory does not define them), analytic
    :meth:`derivatives`, ``T_EXPONENTS`` (exponents k with coefficient ~ T^k,
    making the T-derivatives analytic), :meth:`perturbations`.

    Parameters
    ----------
    e : float
        Restitution in [0, 1].
    alpha : float
        Anisotropy of (36), >= 0 (closures without it store ``None``).
    g0 : str or G0Model, optional
        Radial distribution model (default ``"carnahan-starling"``).
    nu_max : float, optional
        Divergence of ``lun-savage`` (see :func:`granmc.theory.g0.get_g0`).
    """

    name = "closure"
    T_EXPONENTS: dict | None = None
    warnings: tuple = ()

    def __init__(self, e: float, alpha: float | None = 1.0, *, g0=None, nu_max=None):
        self.e = check_real("e", e, lo=0.0, hi=1.0)
        self.alpha = None if alpha is None else check_real("alpha", alpha, lo=0.0)
        self.g0 = get_g0(g0, nu_max)

    # --- the four coefficients (vectorised in nu, T) -------------------------
    def pressure(self, nu, T):
        raise NotImplementedError

    def shear_viscosity(self, nu, T):
        raise NotImplementedError

    def conductivity(self, nu, T):
        raise NotImplementedError

    def dissipation(self, nu, T):
        raise NotImplementedError

    def second_viscosity(self, nu, T):
        """Coefficient lambda of (tr D) I in the stress -P (None if undefined)."""
        return None

    def bulk_viscosity(self, nu, T):
        """Isotropic stress per unit tr D, zeta = lambda + 2 mu/3 (None if undefined)."""
        lam = self.second_viscosity(nu, T)
        return None if lam is None else lam + 2.0 / 3.0 * self.shear_viscosity(nu, T)

    # --- evaluation ---------------------------------------------------------
    def coefficients(self, nu, T, *, sigma: float = 1.0, m: float = 1.0) -> dict:
        """All coefficients at (nu, T) in the units of ``sigma`` and ``m``
        (rho_p = m/(pi sigma^3/6)); keys of :data:`COEFFICIENT_NAMES` plus
        ``second_viscosity`` and ``bulk_viscosity`` where defined.

        Dimensions: p ~ m T/sigma^3; mu, kappa, lambda, zeta ~ m T^{1/2}/sigma^2;
        gamma ~ m T^{3/2}/sigma^4 (T is a squared speed).
        """
        nu = self.g0.check(nu)
        T = np.asarray(T, float)
        if np.any(~np.isfinite(T)) or np.any(T <= 0):
            raise InputError(f"T must be positive and finite, got {T}")
        sigma = check_real("sigma", sigma, lo=0.0, lo_open=True)
        m = check_real("m", m, lo=0.0, lo_open=True)
        # the closures are written with sigma = m = 1: T/sigma^2 is T in those
        # units, and every coefficient then carries the unit m/sigma (e.g.
        # p = 2(1+e) rho_p nu^2 g0 T with rho_p = 6 m/(pi sigma^3))
        Tr = T / sigma ** 2
        unit = m / sigma
        out = {k: getattr(self, k)(nu, Tr) * unit for k in COEFFICIENT_NAMES}
        for k in ("second_viscosity", "bulk_viscosity"):
            v = getattr(self, k)(nu, Tr)
            if v is not None:
                out[k] = v * unit
        return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in out.items()}

    def derivatives(self, nu, T) -> dict:
        """``{name: (d/dnu, d/dT)}`` for the four coefficients, as arrays.

        Generic route: Richardson-extrapolated central differences
        (:func:`richardson_derivative`) with steps 1e-2 of the distance to
        the nearer end of (0, nu_max), and 1e-2 T.  ``T_EXPONENTS`` makes
        the T-derivative analytic (k f/T).  Subclasses with analytic
        derivatives override this method.
        """
        nu = np.asarray(nu, float)
        T = np.asarray(T, float)
        hn = 1e-2 * np.minimum(nu, self.g0.nu_max - nu)
        hT = 1e-2 * T
        out = {}
        for name in COEFFICIENT_NAMES:
            f = getattr(self, name)
            d_nu = richardson_derivative(lambda x: f(x, T), nu, hn)
            if self.T_EXPONENTS is not None:
                d_T = self.T_EXPONENTS[name] * f(nu, T) / T
            else:
                d_T = richardson_derivative(lambda t: f(nu, t), T, hT)
            out[name] = (d_nu, d_T)
        return out

    def nu_from_pressure(self, p, T):
        """The solid fraction in (0, nu_max) with pressure(nu, T) = p.

        Requires p to rise strictly from 0 to infinity in nu (true for every
        closure here, since g0 diverges at nu_max)."""
        p = np.asarray(p, float)
        T = np.broadcast_to(np.asarray(T, float), p.shape)
        return invert_increasing(lambda x: self.pressure(x, T) / T,
                                 lambda x: self._dp_dnu(x, T) / T,
                                 p / T, self.g0.nu_max, what="the pressure")

    def _dp_dnu(self, nu, T):
        if type(self).derivatives is Closure.derivatives:    # generic: differentiate p only
            nu = np.asarray(nu, float)
            hn = 1e-2 * np.minimum(nu, self.g0.nu_max - nu)
            return richardson_derivative(lambda x: self.pressure(x, T), nu, hn)
        return self.derivatives(nu, T)["pressure"][0]

    def scaling(self) -> ClosureScaling | None:
        """Constants of the scaling structure, or ``None`` if the closure lacks it."""
        return None

    def perturbations(self) -> list:
        """The closure's independent uncertain inputs (empty: deterministic)."""
        return []

    def __repr__(self):
        return f"{type(self).__name__}(e={self.e:g}, alpha={self.alpha}, g0={self.g0!r})"


class ScalingClosure(Closure):
    """A closure of the form ``a Phi(nu) T^k`` (k = 1, 1/2, 1/2, 3/2), with
    analytic derivatives.  Subclasses set ``self.a`` (keys a_p, a_mu, a_k,
    a_g) and optionally ``self.a_lambda`` (second viscosity constant)."""

    T_EXPONENTS = {"pressure": 1.0, "shear_viscosity": 0.5, "conductivity": 0.5,
                   "dissipation": 1.5}
    _KEYS = {"pressure": "a_p", "shear_viscosity": "a_mu", "conductivity": "a_k",
             "dissipation": "a_g"}
    a_lambda = None

    def _eval(self, key, k, nu, T):
        return self.a[key] * phi(nu, self.g0) * np.asarray(T, float) ** k

    def pressure(self, nu, T):
        return self._eval("a_p", 1.0, nu, T)

    def shear_viscosity(self, nu, T):
        return self._eval("a_mu", 0.5, nu, T)

    def conductivity(self, nu, T):
        return self._eval("a_k", 0.5, nu, T)

    def dissipation(self, nu, T):
        return self._eval("a_g", 1.5, nu, T)

    def second_viscosity(self, nu, T):
        if self.a_lambda is None:
            return None
        return self.a_lambda * phi(nu, self.g0) * np.sqrt(np.asarray(T, float))

    def derivatives(self, nu, T) -> dict:
        nu = np.asarray(nu, float)
        T = np.asarray(T, float)
        F = phi(nu, self.g0)
        dF = dphi_dnu(nu, self.g0)
        out = {}
        for name, k in self.T_EXPONENTS.items():
            a = self.a[self._KEYS[name]]
            Tk = T ** k
            out[name] = (a * dF * Tk, k * a * F * Tk / T)
        return out

    def nu_from_pressure(self, p, T):
        return nu_from_phi(np.asarray(p, float) / (self.a["a_p"] * np.asarray(T, float)), self.g0)

    def scaling(self) -> ClosureScaling:
        return ClosureScaling(**{k: self.a[k] for k in ("a_p", "a_mu", "a_k", "a_g")})

    def _check_positive(self):
        a = self.a
        if not (a["a_p"] > 0 and a["a_mu"] > 0 and a["a_k"] > 0 and a["a_g"] >= 0):
            raise InputError(f"closure {self.name!r}: coefficients must be positive "
                             f"(gamma >= 0), got {a}")


class ClosedFormClosure(ScalingClosure):
    """Jenkins & Savage (1983) closed forms (40)-(42), collisional (as the paper derives them).

    p = 2 (1+e) rho_p nu^2 g0 T (47), mu = kappa (2+alpha)/5 (46),
    kappa = 2 rho_p nu^2 g0 (1+e) (T/pi)^{1/2} (below 40), gamma = 6 (1-e) kappa T (49);
    the second viscosity (coefficient of (tr D) I in -P, eq 42) is also
    kappa (2+alpha)/5, so the bulk viscosity is zeta = 5 mu/3.

    The constants are measured from
    :func:`granmc.theory.closed_forms.transport_coefficients` with the
    closure's own g0 model at four (nu, T) points (scaled below the model's
    nu_max), which also checks the structure a * Phi(nu) * T^k.
    """

    name = "closed"

    @classmethod
    def from_inputs(cls, e: float, *, alpha: float | None = None, g0=None, nu_max=None):
        """The closure ``closed`` of :data:`granmc.names.CLOSURES` (alpha defaults to 1)."""
        return cls(e, 1.0 if alpha is None else alpha, g0=g0, nu_max=nu_max)

    def __init__(self, e: float, alpha: float = 1.0, *, g0=None, nu_max=None):
        super().__init__(e, alpha, g0=g0, nu_max=nu_max)
        vals = {k: [] for k in ("a_p", "a_mu", "a_k", "a_g", "a_lambda")}
        shrink = min(1.0, 0.9 * self.g0.nu_max / max(nu for nu, _ in _PROBES))
        for nu, T in _PROBES:
            nu = nu * shrink
            tc = transport_coefficients(nu, self.e, self.alpha, T, g0=self.g0)
            F = RHO_P * self.g0.nu2g0(nu)
            vals["a_p"].append(tc.pressure / (F * T))
            vals["a_mu"].append(tc.shear_viscosity / (F * math.sqrt(T)))
            vals["a_k"].append(tc.conductivity / (F * math.sqrt(T)))
            vals["a_g"].append(tc.dissipation / (F * T ** 1.5))
            vals["a_lambda"].append(tc.bulk_viscosity / (F * math.sqrt(T)))
        a = {}
        for k, v in vals.items():
            v = np.asarray(v)
            if np.any(np.abs(v - v[1]) > 1e-10 * abs(v[1]) + 1e-300):
                raise ValueError(f"closed forms: {k} is not state independent ({v.tolist()})")
            a[k] = float(v[1])
        self.a_lambda = a.pop("a_lambda")
        self.a = a
        self._check_positive()


class LunCollisionalClosure(ScalingClosure):
    """Collisional (order Phi = rho_p nu^2 g0) part of Lun et al. (1984).

    The terms of the full closure (:class:`LunClosure`) of highest order in
    nu g0, as nu g0 -> infinity (reduced units, eta = (1+e)/2):

    * p     = 4 eta Phi T                          (= JS83 47)
    * mu    = Phi T^{1/2} pi^{1/2} [ 2 eta (3 eta - 2) / (15 (2 - eta)) + 8 eta / (5 pi) ]
    * kappa = Phi T^{1/2} [ 9 pi^{1/2} eta^2 (4 eta - 3) / (41 - 33 eta) + 4 eta / pi^{1/2} ]
    * gamma = 12 (1 - e^2) Phi T^{3/2} / pi^{1/2}   (= JS83 49)
    * bulk viscosity zeta = eta mu_b = 8 eta Phi T^{1/2} / (3 pi^{1/2}); second viscosity
      lambda = zeta - 2 mu/3.

    The second terms of mu and kappa are the JS83 values with alpha = 0; this
    theory has no ``alpha``.
    """

    name = "lun-collisional"

    @classmethod
    def from_inputs(cls, e: float, *, g0=None, nu_max=None):
        """The closure ``lun-collisional`` of :data:`granmc.names.CLOSURES`."""
        return cls(e, g0=g0, nu_max=nu_max)

    def __init__(self, e: float, *, g0=None, nu_max=None):
        super().__init__(e, None, g0=g0, nu_max=nu_max)
        eta = 0.5 * (1.0 + self.e)
        sp = math.sqrt(math.pi)
        self.a = dict(
            a_p=4.0 * eta,
            a_mu=sp * (2.0 * eta * (3.0 * eta - 2.0) / (15.0 * (2.0 - eta)) + 8.0 * eta / (5.0 * math.pi)),
            a_k=9.0 * sp * eta * eta * (4.0 * eta - 3.0) / (41.0 - 33.0 * eta) + 4.0 * eta / sp,
            a_g=12.0 * (1.0 - self.e ** 2) / sp)
        self.a_bulk = 8.0 * eta / (3.0 * sp)
        self.a_lambda = self.a_bulk - 2.0 / 3.0 * self.a["a_mu"]
        if self.a["a_mu"] <= 0 or self.a["a_k"] <= 0:
            raise InputError(f"e must be large enough for positive Lun collisional viscosity "
                             f"and conductivity, got e={self.e:g}")


class LunClosure(Closure):
    """Lun, Savage, Jeffrey & Chepurniy (1984), J. Fluid Mech. 140, 223: the full
    closure, kinetic (streaming) plus collisional, from dilute to dense.

    Reduced units m = sigma = 1 (rho_p = 6/pi), eta = (1+e)/2, x = nu g0(nu)
    (MFIX's ``SUM_EpsGo`` for one solids phase):

    * pressure      p = rho_p nu T (1 + 4 eta x)
      (Lun et al. 1984 eq 33: the 1 is streaming, 4 eta nu g0 collisional);
    * mu* = 5 rho_p sqrt(pi T)/96 = 5 sqrt(T)/(16 sqrt(pi)), the Chapman-Enskog
      viscosity of elastic spheres (Chapman & Cowling 1970, 10.21);
    * mu_b = 256 mu* nu x / (5 pi), Lun's bulk viscosity;
    * shear viscosity
      mu = c_v [ mu*/(eta (2-eta) g0) (1 + 8/5 eta x)(1 + 8/5 eta (3 eta - 2) x) + 3/5 eta mu_b ]
      (Lun et al. 1984 eqs 34-35: 1/g0 streaming, x mixed, x^2 collisional);
    * kappa* = 75 rho_p sqrt(pi T) / (48 eta (41 - 33 eta)); for e = 1 this is
      75 sqrt(T/pi)/64, the Chapman-Enskog conductivity (Chapman & Cowling 10.21);
    * conductivity
      kappa = kappa*/g0 [ (1 + 12/5 eta x)(1 + 12/5 eta^2 (4 eta - 3) x)
      + 64/(25 pi) (41 - 33 eta) eta^2 x^2 ]   (Lun et al. 1984 eq 36);
    * dissipation (tr D = 0) gamma = 48 eta (1 - eta) rho_p nu x T^{3/2}/sqrt(pi)
      = 12 (1 - e^2) rho_p nu^2 g0 T^{3/2}/sqrt(pi) (Lun et al. 1984 eq 37; = JS83 49);
    * bulk viscosity zeta = eta mu_b (isotropic stress -P per unit tr D);
      second viscosity lambda = eta mu_b - 2 mu/3 (MFIX's ``LAMBDA_s``).

    The formulas were transcribed as MFIX's ``GT_PDE_LUN`` (granular flow, no
    interstitial gas: ``Mu_star = Mu``, ``Kth_star = Kth``) writes them, and
    checked in ``tests/test_lun.py`` against an independent transcription of
    that routine, against the Chapman-Enskog dilute values, and against
    :class:`LunCollisionalClosure` in the dense limit.

    MFIX's factor: MFIX multiplies the whole shear viscosity by ``c_v = (2 + ALPHA)/3`` with
    its ``ALPHA = 1.6`` by default (an empirical correction; ``ALPHA = 1``,
    c_v = 1, recovers the original theory).  ``mfix_alpha`` sets it: ``None``
    gives the original Lun closure (``name = "lun"``), a value the MFIX
    variant (``name = "lun-mfix"``; 1 reproduces the original numbers); use ``make_closure("lun-mfix",
    e)`` for MFIX's default 1.6.  The factor also enters MFIX's second
    viscosity through mu (``LAMBDA_s = eta mu_b - 2 mu_s/3``).
    """

    T_EXPONENTS = {"pressure": 1.0, "shear_viscosity": 0.5, "conductivity": 0.5,
                   "dissipation": 1.5}

    @classmethod
    def from_inputs(cls, e: float, *, g0=None, nu_max=None):
        """The closure ``lun`` of :data:`granmc.names.CLOSURES`."""
        return cls(e, g0=g0, nu_max=nu_max)

    @classmethod
    def mfix(cls, e: float, *, g0=None, nu_max=None, mfix_alpha: float | None = None):
        """The closure ``lun-mfix`` (MFIX's ALPHA defaults to :data:`granmc.names.MFIX_ALPHA`)."""
        return cls(e, g0=g0, nu_max=nu_max, mfix_alpha=MFIX_ALPHA if mfix_alpha is None else mfix_alpha)

    def __init__(self, e: float, *, g0=None, nu_max=None, mfix_alpha: float | None = None):
        super().__init__(e, None, g0=g0, nu_max=nu_max)
        self.mfix_alpha = None if mfix_alpha is None else check_real("mfix_alpha", mfix_alpha, lo=-2.0,
                                                                      lo_open=True)
        self.c_v = 1.0 if self.mfix_alpha is None else (2.0 + self.mfix_alpha) / 3.0
        self.name = "lun" if self.mfix_alpha is None else "lun-mfix"
        eta = self.eta = 0.5 * (1.0 + self.e)
        # positivity of mu, kappa for every x = nu g0 in (0, inf): check on a log grid
        x = np.logspace(-6, 8, 2000)
        fm = (1 + 1.6 * eta * x) * (1 + 1.6 * eta * (3 * eta - 2) * x) / (eta * (2 - eta)) \
            + 0.6 * eta * 256 / (5 * math.pi) * x * x
        fk = (1 + 2.4 * eta * x) * (1 + 2.4 * eta * eta * (4 * eta - 3) * x) \
            + 64 / (25 * math.pi) * (41 - 33 * eta) * (eta * x) ** 2
        if np.any(fm <= 0) or np.any(fk <= 0):
            raise InputError(f"e must be large enough for a positive Lun viscosity and "
                             f"conductivity at every solid fraction, got e={self.e:g}")

    def _x(self, nu):
        nu = np.asarray(nu, float)
        if np.any(~(nu >= 0)) or np.any(nu >= self.g0.nu_max):
            self.g0.check(nu)               # raises InputError naming the range
        g = self.g0._value(nu)
        return nu, g, nu * g

    def derivatives(self, nu, T) -> dict:
        """Analytic: every coefficient is f(nu) T^k, so d/dT = k f/T, and d/dnu
        follows from x' = g0 + nu g0' term by term (tested against the
        generic Richardson route of :meth:`Closure.derivatives`)."""
        nu, g, x = self._x(nu)
        T = np.asarray(T, float)
        dg = self.g0._derivative(nu)
        dx = g + nu * dg
        eta = self.eta
        sT = np.sqrt(T)
        out = {}
        p = RHO_P * nu * T * (1.0 + 4.0 * eta * x)
        out["pressure"] = (RHO_P * T * (1.0 + 4.0 * eta * (x + nu * dx)), p / T)
        ms = self._mu_star(T)
        a1, a2 = 1.6 * eta, 1.6 * eta * (3.0 * eta - 2.0)
        A, B = 1.0 + a1 * x, 1.0 + a2 * x
        kb = 0.6 * eta * 256.0 / (5.0 * math.pi)
        mu = self.c_v * (ms / (eta * (2.0 - eta)) * A * B / g + kb * ms * nu * x)
        dAB_g = (a1 * dx * B + A * a2 * dx) / g - A * B * dg / (g * g)
        out["shear_viscosity"] = (self.c_v * (ms / (eta * (2.0 - eta)) * dAB_g
                                              + kb * ms * (x + nu * dx)), 0.5 * mu / T)
        K = 75.0 * RHO_P * np.sqrt(math.pi * T) / (48.0 * eta * (41.0 - 33.0 * eta))
        b1, b2 = 2.4 * eta, 2.4 * eta * eta * (4.0 * eta - 3.0)
        cq = 64.0 / (25.0 * math.pi) * (41.0 - 33.0 * eta) * eta * eta
        C = (1.0 + b1 * x) * (1.0 + b2 * x) + cq * x * x
        dC = b1 * dx * (1.0 + b2 * x) + (1.0 + b1 * x) * b2 * dx + 2.0 * cq * x * dx
        out["conductivity"] = (K * (dC / g - C * dg / (g * g)), 0.5 * K * C / g / T)
        cg = 12.0 * (1.0 - self.e ** 2) * RHO_P / math.sqrt(math.pi)
        out["dissipation"] = (cg * (x + nu * dx) * T * sT, 1.5 * cg * nu * x * sT)
        return out

    def pressure(self, nu, T):
        nu, g, x = self._x(nu)
        return RHO_P * nu * np.asarray(T, float) * (1.0 + 4.0 * self.eta * x)

    def _mu_star(self, T):
        return 5.0 * RHO_P * np.sqrt(math.pi * np.asarray(T, float)) / 96.0

    def _mu_b(self, nu, x, T):
        return 256.0 * self._mu_star(T) * nu * x / (5.0 * math.pi)

    def shear_viscosity(self, nu, T):
        nu, g, x = self._x(nu)
        eta = self.eta
        ms = self._mu_star(T)
        return self.c_v * (ms / (eta * (2.0 - eta) * g) * (1.0 + 1.6 * eta * x)
                           * (1.0 + 1.6 * eta * (3.0 * eta - 2.0) * x)
                           + 0.6 * eta * self._mu_b(nu, x, T))

    def conductivity(self, nu, T):
        nu, g, x = self._x(nu)
        eta = self.eta
        ks = 75.0 * RHO_P * np.sqrt(math.pi * np.asarray(T, float)) / (48.0 * eta * (41.0 - 33.0 * eta))
        return ks / g * ((1.0 + 2.4 * eta * x) * (1.0 + 2.4 * eta * eta * (4.0 * eta - 3.0) * x)
                         + 64.0 / (25.0 * math.pi) * (41.0 - 33.0 * eta) * (eta * x) ** 2)

    def dissipation(self, nu, T):
        nu, g, x = self._x(nu)
        return 12.0 * (1.0 - self.e ** 2) * RHO_P * nu * x * np.asarray(T, float) ** 1.5 / math.sqrt(math.pi)

    def bulk_viscosity(self, nu, T):
        nu, g, x = self._x(nu)
        return self.eta * self._mu_b(nu, x, T)

    def second_viscosity(self, nu, T):
        return self.bulk_viscosity(nu, T) - 2.0 / 3.0 * self.shear_viscosity(nu, T)

    def __repr__(self):
        return f"LunClosure(e={self.e:g}, g0={self.g0!r}, mfix_alpha={self.mfix_alpha})"


class MCClosure(ScalingClosure):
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
    info : dict, optional
        Estimator metadata (samples, seconds, converged, ...).
    g0, nu_max :
        g0 model of Phi (the MC integrals of (38) are proportional to g0).
    warnings : sequence of WarningRecord, optional
        Carried into every result solved with this closure.
    """

    name = "mc"

    def __init__(self, e: float, alpha: float, a_p: float, a_mu: float, a_k: float, a_g: float,
                 stderr: dict | None = None, info: dict | None = None, *, g0=None, nu_max=None,
                 warnings=()):
        super().__init__(e, alpha, g0=g0, nu_max=nu_max)
        self.a = dict(a_p=check_real("a_p", a_p, lo=0.0, lo_open=True),
                      a_mu=check_real("a_mu", a_mu, lo=0.0, lo_open=True),
                      a_k=check_real("a_k", a_k, lo=0.0, lo_open=True),
                      a_g=check_real("a_g", a_g, lo=0.0))
        se = dict(stderr or {})
        self.stderr = {k: check_real(f"stderr[{k}]", se.get(k, 0.0), lo=0.0) for k in self.a}
        self.info = dict(info or {})
        self.warnings = tuple(warnings)

    @classmethod
    def from_inputs(cls, e: float, *, alpha: float | None = None, g0=None, nu_max=None,
                    **estimator_kw) -> "MCClosure":
        """The closure ``mc`` of :data:`granmc.names.CLOSURES`: :meth:`from_estimator`
        (alpha defaults to 1)."""
        return cls.from_estimator(e, 1.0 if alpha is None else alpha, g0=g0, nu_max=nu_max,
                                  **estimator_kw)

    @classmethod
    def from_estimator(cls, e: float, alpha: float = 1.0, *, rtol: float = MC_RTOL_DEFAULT, seed: int = 0,
                       samples: int | None = None, threads: int | None = None,
                       nu: float = 0.3, T: float = 1.0, shear_rate: float = 0.1,
                       grad_T: float = 0.1, g0=None, nu_max=None,
                       max_samples: int | None = None,
                       allow_unconverged: bool = False) -> "MCClosure":
        """Estimate the coefficients with :func:`granmc.integrals.estimator.estimate`.

        Each coefficient comes from its own estimator run, on independent
        streams (seeds spawned from ``seed``), so that the four are statistically
        independent and the error propagation of the solver (which adds their
        effects in quadrature) is exact to first order:

        * ``a_p = P_zz / (Phi T)`` and ``a_g = gamma / (Phi T^{3/2})`` from two
          runs at rest;
        * ``a_mu = -P_xz / (shear_rate Phi T^{1/2})`` in simple shear ``u_x = shear_rate z``;
        * ``a_k = -q_z / (grad_T Phi T^{1/2})`` with ``T' = grad_T``.

        For the linearised f2 (38) the quotients are state independent (and
        independent of the g0 model, which (38) carries as a factor).

        A run that misses ``rtol`` (stopped by the estimator's sample cap) is
        refused with :class:`ConvergenceError` (reason ``"not_converged"``)
        unless ``allow_unconverged=True``; then the closure carries a
        ``not-converged`` warning into every result.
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
        if max_samples is not None:
            kw["max_samples"] = max_samples
        seeds = [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(4)]
        g0_model = get_g0(g0, nu_max)
        rest = FlowState(nu=nu, e=e, alpha=alpha, T=T, g0=g0_model)
        shear = FlowState.simple_shear(nu, e, alpha=alpha, T=T, G=shear_rate, g0=g0_model)
        cond = FlowState(nu=nu, e=e, alpha=alpha, T=T, grad_T=[0.0, 0.0, grad_T], g0=g0_model)
        # tilted MC: the perturbation factors assume normal (not t-distributed) SEs, and
        # the numbers stay those of 0.2.0.dev0 (the estimator's own default is auto)
        runs = [estimate(st, seed=sd, sampler="tilted", **kw)
                for st, sd in zip((rest, rest, shear, cond), seeds)]
        rp, rg, rm, rk = runs
        F = RHO_P * g0_model.nu2g0(rest.nu)
        sT = math.sqrt(rest.T)
        a = dict(a_p=rp.P[2, 2] / (F * rest.T), a_mu=-rm.P[0, 2] / (shear_rate * F * sT),
                 a_k=-rk.q[2] / (grad_T * F * sT), a_g=rg.gamma / (F * rest.T * sT))
        se = dict(a_p=rp.P_stderr[2, 2] / (F * rest.T), a_mu=rm.P_stderr[0, 2] / (shear_rate * F * sT),
                  a_k=rk.q_stderr[2] / (grad_T * F * sT), a_g=rg.gamma_stderr / (F * rest.T * sT))
        converged = all(r.converged for r in runs)
        info = dict(samples=sum(r.samples for r in runs), seconds=sum(r.seconds for r in runs),
                    rtol=rtol, seed=seed, nu=rest.nu, T=rest.T, converged=converged)
        warns = []
        if not converged:
            msg = (f"the Monte Carlo coefficients missed rtol={rtol:g} (estimator stopped at "
                   "its sample cap)")
            if not allow_unconverged:
                raise ConvergenceError(msg + "; pass allow_unconverged=True to use them anyway",
                                       "not_converged")
            warns.append(WarningRecord("not-converged", msg, limit=rtol))
        return cls(e, alpha, stderr={k: float(v) for k, v in se.items()}, info=info,
                   g0=g0_model, warnings=warns, **{k: float(v) for k, v in a.items()})

    def with_coefficients(self, **a) -> "MCClosure":
        """A copy with some coefficients replaced (for error propagation)."""
        d = dict(self.a)
        d.update(a)
        return MCClosure(self.e, self.alpha, stderr=self.stderr, info=self.info, g0=self.g0,
                         warnings=self.warnings, **d)

    def perturbations(self) -> list:
        """+-1 stderr in each coefficient (the minus side clipped at half the value)."""
        out = []
        for key, se in self.stderr.items():
            if se <= 0:
                continue
            a = self.a[key]
            lo = max(a - se, 0.5 * a)
            out.append(Perturbation(key, se, self.with_coefficients(**{key: a + se}),
                                    self.with_coefficients(**{key: lo}),
                                    factor=2.0 * se / ((a + se) - lo)))
        return out


def make_closure(kind: str, e: float, alpha: float | None = None, *, g0=None,
                 nu_max: float | None = None, mfix_alpha: float | None = None,
                 **mc_kw) -> Closure:
    """A closure from its name.

    Parameters
    ----------
    kind : str
        A name of :data:`granmc.names.CLOSURES` (``closed``, ``mc``, ``lun``,
        ``lun-collisional``, ``lun-mfix``); the entry says which builder is
        called and which of the inputs below it takes.
    e : float
        Restitution.
    alpha : float, optional
        Anisotropy of (36) for ``closed`` and ``mc`` (default 1); the Lun
        closures have none, and giving one is bad input.
    g0, nu_max :
        g0 model name (or object) and ``lun-savage`` divergence.
    mfix_alpha : float, optional
        MFIX's ALPHA of the (2 + ALPHA)/3 viscosity factor, ``lun-mfix`` only
        (default 1.6).
    **mc_kw :
        Passed to :meth:`MCClosure.from_estimator` (``mc`` only).
    """
    entry = CLOSURES.get(kind)

    def only(what, names):
        return f"{what} only to closure {', '.join(repr(n) for n in names)}"
    if mfix_alpha is not None and not entry.takes("mfix_alpha"):
        raise InputError(only("mfix_alpha applies", CLOSURES.with_param("mfix_alpha")) + f", not {kind!r}")
    if mc_kw and "estimator" not in entry.tags:
        raise InputError(only(f"{', '.join(mc_kw)} apply", CLOSURES.with_tag("estimator")))
    if alpha is not None and not entry.takes("alpha"):
        raise InputError(f"alpha is not a parameter of closure {kind!r} ({entry.help}); it has no "
                         "anisotropy alpha")
    kw = dict(g0=g0, nu_max=nu_max)
    for name, value in (("alpha", alpha), ("mfix_alpha", mfix_alpha)):
        if entry.takes(name):
            kw[name] = value
    return entry.load()(e, **kw, **mc_kw)
