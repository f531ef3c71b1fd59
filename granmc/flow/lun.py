"""The Lun, Savage, Jeffrey & Chepurniy (1984) closures: ``lun``, ``lun-collisional``, ``lun-mfix``.

Entries of :data:`granmc.names.CLOSURES`; the interface is that of
:class:`granmc.flow.closures.Closure`.  Checked against MFIX's LUN_1984
(an independent transcription, docs/errata.md) in ``tests/test_lun.py``.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..names import MFIX_ALPHA
from ..theory.state import check_real
from .closures import RHO_P, Closure, ScalingClosure, _inherits

__all__ = ["LunClosure", "LunCollisionalClosure"]

#: the methods LunClosure.transport stands in for (their helpers it calls itself)
_LUN_OWN = ("pressure", "shear_viscosity", "conductivity", "dissipation", "bulk_viscosity")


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
        if not ((nu >= 0) & (nu < self.g0.nu_max)).all():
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

    # each coefficient from (nu, g0, x = nu g0): transport() evaluates g0 once for all
    def _p(self, nu, x, T):
        return RHO_P * nu * np.asarray(T, float) * (1.0 + 4.0 * self.eta * x)

    def _mu(self, nu, g, x, T):
        eta = self.eta
        ms = self._mu_star(T)
        return self.c_v * (ms / (eta * (2.0 - eta) * g) * (1.0 + 1.6 * eta * x)
                           * (1.0 + 1.6 * eta * (3.0 * eta - 2.0) * x)
                           + 0.6 * eta * self._mu_b(nu, x, T))

    def _kappa(self, g, x, T):
        eta = self.eta
        ks = 75.0 * RHO_P * np.sqrt(math.pi * np.asarray(T, float)) / (48.0 * eta * (41.0 - 33.0 * eta))
        return ks / g * ((1.0 + 2.4 * eta * x) * (1.0 + 2.4 * eta * eta * (4.0 * eta - 3.0) * x)
                         + 64.0 / (25.0 * math.pi) * (41.0 - 33.0 * eta) * (eta * x) ** 2)

    def _gamma(self, nu, x, T):
        return 12.0 * (1.0 - self.e ** 2) * RHO_P * nu * x * np.asarray(T, float) ** 1.5 / math.sqrt(math.pi)

    def pressure(self, nu, T):
        nu, g, x = self._x(nu)
        return self._p(nu, x, T)

    def _mu_star(self, T):
        return 5.0 * RHO_P * np.sqrt(math.pi * np.asarray(T, float)) / 96.0

    def _mu_b(self, nu, x, T):
        return 256.0 * self._mu_star(T) * nu * x / (5.0 * math.pi)

    def shear_viscosity(self, nu, T):
        nu, g, x = self._x(nu)
        return self._mu(nu, g, x, T)

    def conductivity(self, nu, T):
        nu, g, x = self._x(nu)
        return self._kappa(g, x, T)

    def dissipation(self, nu, T):
        nu, g, x = self._x(nu)
        return self._gamma(nu, x, T)

    def bulk_viscosity(self, nu, T):
        nu, g, x = self._x(nu)
        return self.eta * self._mu_b(nu, x, T)

    def transport(self, nu, T, *, bulk: bool = False):
        if not _inherits(self, LunClosure, _LUN_OWN):
            return super().transport(nu, T, bulk=bulk)
        nu, g, x = self._x(nu)
        return (self._p(nu, x, T), self._mu(nu, g, x, T), self._kappa(g, x, T), self._gamma(nu, x, T),
                self.eta * self._mu_b(nu, x, T) if bulk else None)

    def second_viscosity(self, nu, T):
        return self.bulk_viscosity(nu, T) - 2.0 / 3.0 * self.shear_viscosity(nu, T)

    def __repr__(self):
        return f"LunClosure(e={self.e:g}, g0={self.g0!r}, mfix_alpha={self.mfix_alpha})"
