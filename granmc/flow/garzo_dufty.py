"""The Garzó & Dufty (1999) Enskog closure for strongly inelastic spheres: ``garzo-dufty``.

Garzó & Dufty, "Dense fluid transport for inelastic hard spheres",
Phys. Rev. E 59, 5895 (1999): the Chapman-Enskog solution of the Enskog
equation to Navier-Stokes order, with the homogeneous cooling state (not the
Maxwellian) as the reference and its fourth cumulant a2(e) kept, in the first
Sonine approximation.  Unlike the seed's closed forms and Lun et al. (1984),
which are first order in 1 - e, every coefficient is a rational function of e.

An entry of :data:`granmc.names.CLOSURES`; the interface is that of
:class:`granmc.flow.closures.Closure`, plus the two terms Fourier's law and the
tr D = 0 dissipation lack:

* the heat flux ``q = -kappa grad T - mu_n grad n`` (:meth:`density_conductivity`
  is ``mu_n``, Garzó & Dufty's mu; n = rho_p nu is the number density),
* the cooling rate's dilatational part, ``(3/2) n T zeta_U tr D``
  (:meth:`dilatational_cooling`).

Reduced units m = sigma = 1, T a squared speed (T = <C^2>/3), e the
restitution, nu the solid fraction (Garzó & Dufty's phi), chi = g0(nu).  The
reference values (Garzó & Dufty's units) are

    eta0 = (5/16) (T/pi)^{1/2},  nu0 = n T/eta0,  kappa0 = 15 eta0/4,

and the dimensionless ("starred") coefficients are those of
:func:`starred_coefficients`.  Checked in ``tests/test_garzo_dufty.py`` against
an independent transcription of MFIX's ``GT_PDE_GD`` (with the one
difference recorded in docs/errata.md), against the elastic Enskog values
that Lun et al. (1984) also reduce to at e = 1, against the dilute inelastic
Boltzmann values of Brey, Dufty, Kim & Santos (1998) as nu -> 0, and against
the seed's collisional transfer (40)-(42), whose Maxwellian parts it shares.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .closures import RHO_P, Closure

__all__ = ["GarzoDuftyClosure", "starred_coefficients", "cumulant_c"]


def cumulant_c(e: float) -> float:
    """c*(e) = 2 a2(e), Garzó & Dufty's Sonine coefficient of the homogeneous cooling state.

    c* = 32 (1 - e)(1 - 2 e^2) / (81 - 17 e + 30 e^2 (1 - e)); a2 is van Noije
    & Ernst's (1998) fourth cumulant in the first Sonine approximation.
    """
    return 32.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (81.0 - 17.0 * e + 30.0 * e * e * (1.0 - e))


def starred_coefficients(nu, chi, dchi, e: float) -> dict:
    """Garzó & Dufty's dimensionless coefficients (first Sonine, d = 3).

    Parameters
    ----------
    nu, chi, dchi : array_like
        Solid fraction phi, g0(phi) and d g0/d phi.
    e : float
        Restitution.

    Returns
    -------
    dict
        ``p`` (p* = p/(nT)), ``eta`` (eta/eta0), ``gamma`` (bulk viscosity over
        eta0), ``kappa`` (kappa/kappa0), ``mu`` (mu_n n/(T kappa0)), ``zeta0``
        (cooling rate over nu0), ``zeta_U`` (the cooling rate's tr D
        coefficient, dimensionless), and the kinetic parts ``eta_k``,
        ``kappa_k``, ``mu_k``.
    """
    f = np.asarray(nu, float)
    chi = np.asarray(chi, float)
    dlog = np.asarray(dchi, float) / chi        # d ln chi / d phi
    fc = f * chi
    c = cumulant_c(e)
    one_e, e2 = 1.0 + e, e * e
    p = 1.0 + 2.0 * one_e * fc
    zeta0 = 5.0 / 12.0 * chi * (1.0 - e2) * (1.0 + 3.0 * c / 32.0)
    nu_eta = chi * (1.0 - 0.25 * (1.0 - e) ** 2) * (1.0 - c / 64.0)
    gamma = 128.0 / (5.0 * math.pi) * f * fc * one_e * (1.0 - c / 32.0)
    eta_k = (1.0 - 0.4 * one_e * (1.0 - 3.0 * e) * fc) / (nu_eta - 0.5 * zeta0)
    eta = eta_k * (1.0 + 0.8 * fc * one_e) + 0.6 * gamma
    nu_kappa = chi / 3.0 * one_e * (1.0 + 33.0 / 16.0 * (1.0 - e) + (19.0 - 3.0 * e) / 1024.0 * c)
    kappa_k = 2.0 / 3.0 * (1.0 + 0.5 * (1.0 + p) * c + 0.6 * fc * one_e ** 2
                           * (2.0 * e - 1.0 + (0.5 * one_e - 5.0 / (3.0 * one_e)) * c)) \
        / (nu_kappa - 2.0 * zeta0)
    kappa = kappa_k * (1.0 + 1.2 * fc * one_e) + 256.0 / (25.0 * math.pi) * f * fc * one_e \
        * (1.0 + 7.0 * c / 32.0)
    # d ln chi / d phi, not MFIX's d chi / d phi (docs/errata.md): mu comes from
    # d(n chi)/dn = chi (1 + phi d ln chi/d phi)
    mu_k = 2.0 * ((1.0 + f * dlog) * zeta0 * kappa_k
                  + (p / 3.0 + 2.0 / 3.0 * f * one_e * chi * (1.0 + f * dlog)) * c
                  - 0.8 * fc * (1.0 + 0.5 * f * dlog) * one_e
                  * (e * (1.0 - e) + 0.25 * (4.0 / 3.0 + e * (1.0 - e)) * c)) \
        / (2.0 * nu_kappa - 3.0 * zeta0)
    mu = mu_k * (1.0 + 1.2 * fc * one_e)
    # zeta^(10) only: the Sonine correction zeta^(11) is not confirmed by a second source
    # (three MFIX routines disagree on its denominator) and is < 1 % of zeta^(10) at e >= 0.5
    zeta_U = -2.0 * (1.0 - e2) * fc
    return dict(p=p, eta=eta, gamma=gamma, kappa=kappa, mu=mu, zeta0=zeta0, zeta_U=zeta_U,
                eta_k=eta_k, kappa_k=kappa_k, mu_k=mu_k)


class GarzoDuftyClosure(Closure):
    """Garzó & Dufty (1999): Enskog Navier-Stokes coefficients for any restitution.

    In reduced units (n = rho_p nu, eta0 = (5/16)(T/pi)^{1/2}, starred values
    of :func:`starred_coefficients`):

    * pressure           p = n T p*,
    * shear viscosity    eta0 eta*,
    * bulk viscosity     zeta = eta0 gamma* (Garzó & Dufty's gamma),
    * conductivity       kappa = (15/4) eta0 kappa*,
    * density conductivity mu_n = T kappa0 mu*/n, q = -kappa grad T - mu_n grad n,
    * dissipation (tr D = 0) (3/2) n T zeta0, zeta0 = nu0 zeta0*,
      = 2 pi^{1/2} n^2 chi (1 - e^2)(1 + 3c*/32) T^{3/2}, Lun's (and J&S's (49))
      value times (1 + 3c*/32),
    * dilatational cooling (3/2) n T zeta_U per unit tr D.

    At e = 1 it is the elastic Enskog closure of Lun et al. (1984) at e = 1.

    Parameters
    ----------
    e : float
        Restitution in [0, 1].
    g0, nu_max :
        g0 model (default Carnahan-Starling) and ``lun-savage`` divergence.
    """

    name = "garzo-dufty"
    T_EXPONENTS = {"pressure": 1.0, "shear_viscosity": 0.5, "conductivity": 0.5,
                   "dissipation": 1.5, "density_conductivity": 1.5}

    @classmethod
    def from_inputs(cls, e: float, *, g0=None, nu_max=None):
        """The closure ``garzo-dufty`` of :data:`granmc.names.CLOSURES`."""
        return cls(e, g0=g0, nu_max=nu_max)

    def __init__(self, e: float, *, g0=None, nu_max=None):
        super().__init__(e, None, g0=g0, nu_max=nu_max)
        self.c_star = cumulant_c(self.e)
        # the viscosity, conductivity and the Sonine denominators stay positive on a
        # grid up to the g0 model's divergence (their kinetic parts may be negative)
        s = self._starred(self.g0.nu_max * (1.0 - np.geomspace(1.0 - 1e-9, 1e-6, 400)))
        if not (np.all(s["eta"] > 0) and np.all(s["kappa"] > 0)):
            raise InputError(f"the Garzó-Dufty viscosity or conductivity is not positive for "
                             f"e = {self.e:g} with g0 model {self.g0.name!r}")

    def _starred(self, nu):
        nu = np.asarray(nu, float)
        if np.any(~(nu > 0)) or np.any(nu >= self.g0.nu_max):
            if np.any(nu == 0):
                raise InputError("nu must be > 0 for closure 'garzo-dufty' (its density "
                                 "conductivity mu_n ~ 1/n diverges at nu = 0)")
            self.g0.check(nu)
        return starred_coefficients(nu, self.g0._value(nu), self.g0._derivative(nu), self.e)

    @staticmethod
    def _eta0(T):
        return 5.0 / 16.0 * np.sqrt(np.asarray(T, float) / math.pi)

    def pressure(self, nu, T):
        return RHO_P * np.asarray(nu, float) * np.asarray(T, float) * self._starred(nu)["p"]

    def shear_viscosity(self, nu, T):
        return self._eta0(T) * self._starred(nu)["eta"]

    def bulk_viscosity(self, nu, T):
        return self._eta0(T) * self._starred(nu)["gamma"]

    def second_viscosity(self, nu, T):
        return self.bulk_viscosity(nu, T) - 2.0 / 3.0 * self.shear_viscosity(nu, T)

    def conductivity(self, nu, T):
        return 3.75 * self._eta0(T) * self._starred(nu)["kappa"]

    def density_conductivity(self, nu, T):
        n = RHO_P * np.asarray(nu, float)
        return np.asarray(T, float) * 3.75 * self._eta0(T) * self._starred(nu)["mu"] / n

    def dissipation(self, nu, T):
        n = RHO_P * np.asarray(nu, float)
        T = np.asarray(T, float)
        nu0 = n * T / self._eta0(T)
        return 1.5 * n * T * nu0 * self._starred(nu)["zeta0"]

    def dilatational_cooling(self, nu, T):
        return 1.5 * RHO_P * np.asarray(nu, float) * np.asarray(T, float) * self._starred(nu)["zeta_U"]

    def __repr__(self):
        return f"GarzoDuftyClosure(e={self.e:g}, g0={self.g0!r})"
