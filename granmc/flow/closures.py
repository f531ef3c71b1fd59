"""Closure objects for the shear-flow solver (:mod:`granmc.flow.couette_plates`).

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

Closures (each an entry of :data:`granmc.names.CLOSURES`)
---------------------------------------------------------
``closed``           :class:`ClosedFormClosure` (here), Jenkins & Savage (1983) (40)-(42), collisional.
``lun``              :class:`~granmc.flow.lun.LunClosure`, the full Lun et al. (1984) closure:
                     streaming + collisional.
``lun-collisional``  :class:`~granmc.flow.lun.LunCollisionalClosure`, its collisional (order
                     nu^2 g0) part.
``lun-mfix``         :class:`~granmc.flow.lun.LunClosure` with MFIX's viscosity factor
                     (2 + A)/3, A = 1.6.
``mc``               :class:`~granmc.flow.mc_closure.MCClosure`, Monte Carlo estimates of the
                     collision integrals.

This module holds what every closure shares (the base classes, Phi and its
inverse, the scaling constants, the builder :func:`make_closure`); a closure
of its own lives in its own module.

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

from ..errors import InputError
from ..theory.closed_forms import transport_coefficients
from ..theory.g0 import G0Model, get_g0, invert_increasing
from ..theory.state import check_real

__all__ = ["RHO_P", "COEFFICIENT_NAMES", "Closure", "ScalingClosure", "ClosureScaling",
           "ClosedFormClosure", "Perturbation", "CLOSURE_NAMES", "MFIX_ALPHA", "make_closure", "phi", "nu_from_phi",
           "richardson_derivative"]

RHO_P = 6.0 / math.pi   # particle material density in reduced units m = sigma = 1
COEFFICIENT_NAMES = ("pressure", "shear_viscosity", "conductivity", "dissipation")
from ..names import CLOSURE_NAMES, CLOSURES, MFIX_ALPHA  # noqa: E402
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

    def density_conductivity(self, nu, T):
        """Coefficient mu_n of the heat flux q = -kappa grad T - mu_n grad n, n = rho_p nu
        the number density (None: Fourier's law, as in the seed (41) and Lun et al.)."""
        return None

    @property
    def has_density_flux(self) -> bool:
        """True if the heat flux has a density-gradient term (:meth:`density_conductivity`)."""
        return type(self).density_conductivity is not Closure.density_conductivity

    def dilatational_cooling(self, nu, T):
        """Energy sink per unit volume and unit tr D beyond the work of the stress, the
        cooling rate's (3/2) n T zeta_U (None: none, as in the seed's (49))."""
        return None

    def transport(self, nu, T, *, bulk: bool = False) -> tuple:
        """``(p, mu, kappa, gamma, zeta)`` at (nu, T): the four coefficients and,
        with ``bulk``, the bulk viscosity (else None), each equal to its own
        method's value; the solvers' inner loops call this once where a closure
        shares work between them (g0 evaluated once)."""
        return (self.pressure(nu, T), self.shear_viscosity(nu, T), self.conductivity(nu, T),
                self.dissipation(nu, T), self.bulk_viscosity(nu, T) if bulk else None)

    # --- evaluation ---------------------------------------------------------
    def coefficients(self, nu, T, *, sigma: float = 1.0, m: float = 1.0) -> dict:
        """All coefficients at (nu, T) in the units of ``sigma`` and ``m``
        (rho_p = m/(pi sigma^3/6)); keys of :data:`COEFFICIENT_NAMES` plus
        ``second_viscosity``, ``bulk_viscosity``, ``density_conductivity`` and
        ``dilatational_cooling`` where defined.

        Dimensions: p ~ m T/sigma^3; mu, kappa, lambda, zeta ~ m T^{1/2}/sigma^2;
        gamma ~ m T^{3/2}/sigma^4 (T is a squared speed); where defined,
        ``density_conductivity`` ~ m T^{3/2} sigma and ``dilatational_cooling``
        ~ m T/sigma^3.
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
        with np.errstate(over="ignore", invalid="ignore"):   # overflow is refused below
            out = {k: getattr(self, k)(nu, Tr) * unit for k in COEFFICIENT_NAMES}
            for k, u in (("second_viscosity", unit), ("bulk_viscosity", unit),
                         ("density_conductivity", m * sigma ** 4), ("dilatational_cooling", unit)):
                v = getattr(self, k)(nu, Tr)
                if v is not None:
                    out[k] = v * u
        bad = [k for k, v in out.items() if not np.all(np.isfinite(v))]
        # the units' scales m T^k / sigma^(2k+1), in logarithms so that the check cannot
        # itself overflow: a coefficient that underflows to 0 is as wrong as an inf
        lg = [math.log(m) + k * math.log(float(t)) - (2 * k + 1) * math.log(sigma)
              for k in (0.5, 1.0, 1.5) for t in (np.min(T), np.max(T))]
        if bad or min(lg) < math.log(np.finfo(float).tiny) or max(lg) > math.log(np.finfo(float).max):
            what = f"{', '.join(bad)} overflow" if bad else "the coefficients' units leave"
            raise InputError(f"closure {self.name!r}: {what} float64 at T={np.max(T):g}, "
                             f"sigma={sigma:g}, m={m:g}; m T^k/sigma^(2k+1) (k = 1/2, 1, 3/2) must "
                             "be a normal float64; rescale the units")
        return {k: (float(v) if np.ndim(v) == 0 else v) for k, v in out.items()}

    def derivatives(self, nu, T) -> dict:
        """``{name: (d/dnu, d/dT)}`` for the four coefficients (and
        ``density_conductivity`` where the closure has one), as arrays.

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
        for name in COEFFICIENT_NAMES + (("density_conductivity",) if self.has_density_flux else ()):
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


def _inherits(obj, cls, names) -> bool:
    """Whether ``type(obj)`` takes every method in ``names`` from ``cls`` (a subclass
    that overrides one computes it its own way: a shared ``transport`` would not see it)."""
    return all(getattr(type(obj), k) is getattr(cls, k) for k in names)


#: what ScalingClosure.transport shares with the four coefficient methods
_SCALING_OWN = ("_eval", "_KEYS", "T_EXPONENTS") + COEFFICIENT_NAMES


class ScalingClosure(Closure):
    """A closure of the form ``a Phi(nu) T^k`` (k = 1, 1/2, 1/2, 3/2), with
    analytic derivatives.  Subclasses set ``self.a`` (keys a_p, a_mu, a_k,
    a_g) and optionally ``self.a_lambda`` (second viscosity constant)."""

    T_EXPONENTS = {"pressure": 1.0, "shear_viscosity": 0.5, "conductivity": 0.5,
                   "dissipation": 1.5}
    _KEYS = {"pressure": "a_p", "shear_viscosity": "a_mu", "conductivity": "a_k",
             "dissipation": "a_g"}
    a_lambda = None

    def _eval(self, key, k, nu, T, ph=None):
        return self.a[key] * (phi(nu, self.g0) if ph is None else ph) * np.asarray(T, float) ** k

    def transport(self, nu, T, *, bulk: bool = False) -> tuple:
        if not _inherits(self, ScalingClosure, _SCALING_OWN):
            return super().transport(nu, T, bulk=bulk)
        ph = phi(nu, self.g0)
        return tuple(self._eval(self._KEYS[name], self.T_EXPONENTS[name], nu, T, ph)
                     for name in COEFFICIENT_NAMES) + (self.bulk_viscosity(nu, T) if bulk else None,)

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
            vals["a_lambda"].append(tc.second_viscosity / (F * math.sqrt(T)))
        a = {}
        for k, v in vals.items():
            v = np.asarray(v)
            if np.any(np.abs(v - v[1]) > 1e-10 * abs(v[1]) + 1e-300):
                raise ValueError(f"closed forms: {k} is not state independent ({v.tolist()})")
            a[k] = float(v[1])
        self.a_lambda = a.pop("a_lambda")
        self.a = a
        self._check_positive()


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
