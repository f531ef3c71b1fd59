"""Closed-form constitutive relations of Jenkins & Savage (1983), eqs (40)-(42).

All three were re-derived from the collision integrals (28), (30), (32) with the
pair distribution (38) (derivation in ``docs/derivation.md``) and are checked
against deterministic quadrature and the Monte Carlo estimator in the tests.
They are printed correctly in the seed; several neighbouring equations are not
(see ``docs/errata.md``).

With rho = m n, n = 6 nu / (pi sigma^3) (reduced units m = sigma = 1 by default):

    kappa = 2 rho nu g0 sigma (1+e) (T/pi)^{1/2}                       (below 40)
    gamma = kappa (1-e) / (2 sigma^2) [12 T - (3 pi + 4 alpha) sigma (T/pi)^{1/2} tr D]   (40)
    q     = -kappa grad T                                             (41)
    P     = pi^{1/2} kappa sigma^{-1} T^{1/2} I - (1/5) kappa (2+alpha) [(tr D) I + 2 D]  (42)

g0 is the model the state carries (``state.g0``) or the ``g0=`` argument
(a :class:`~granmc.theory.g0.G0Model` or its name; Carnahan-Starling eq (10)
by default).

Viscosities.  Written in the form a CFD code uses,

    P = (p - zeta tr D) I - 2 mu (D - (1/3)(tr D) I),

(42) has p = pi^{1/2} kappa T^{1/2}/sigma, mu = kappa (2+alpha)/5 and, since
its (tr D) I term has the coefficient lambda = mu and 2 mu D contributes
(2/3) mu tr D to the isotropic part,

    tr(P)/3 = p - (lambda + 2 mu/3) tr D,   zeta = lambda + 2 mu / 3 = (5/3) mu = kappa (2+alpha)/3.

``TransportCoefficients.second_viscosity`` is lambda, the coefficient of
(tr D) I in (42); ``bulk_viscosity`` is zeta, the bulk viscosity in the usual
sense (isotropic stress per unit tr D), the quantity every closure's
``bulk_viscosity`` and ``granmc coefficients`` report under that name.

Plain numpy, no numba: these are evaluated once per case.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..results import OUTPUT_NAMES, Result, flatten
from .state import FlowState
from .g0 import G0Model, get_g0

__all__ = ["ClosedForm", "TransportCoefficients", "transport_coefficients", "closed_form",
           "kappa"]


def kappa(nu: float, e: float, T: float, sigma: float = 1.0, m: float = 1.0,
          g0: G0Model | str | None = None) -> float:
    """Conductivity kappa = 2 rho nu g0 sigma (1+e) (T/pi)^{1/2} (defined below eq 40).

    Parameters are the solid fraction ``nu``, restitution ``e``, temperature ``T``,
    diameter ``sigma``, mass ``m`` and the g0 model (object or name, default
    Carnahan-Starling); ``rho = m 6 nu / (pi sigma^3)``.
    """
    rho = m * 6.0 * nu / (math.pi * sigma**3)
    return 2.0 * rho * nu * get_g0(g0)(nu) * sigma * (1.0 + e) * math.sqrt(T / math.pi)


@dataclass(frozen=True)
class TransportCoefficients:
    """The coefficients implied by (40)-(42) at one state (nu, e, alpha, T).

    Attributes
    ----------
    pressure : float
        Isotropic collisional pressure p = pi^{1/2} kappa T^{1/2} / sigma
        = 2 (1+e) rho nu g0 T.
    shear_viscosity : float
        mu with P_dev = -2 mu (D - (1/3) tr D I); mu = kappa (2+alpha) / 5.
    second_viscosity : float
        lambda, the coefficient of (tr D) I in (42): P = p I - lambda (tr D) I - 2 mu D,
        lambda = kappa (2+alpha)/5 (= mu).
    bulk_viscosity : float
        zeta, the bulk viscosity in the usual sense: tr(P)/3 = p - zeta tr D,
        zeta = lambda + 2 mu/3 = kappa (2+alpha)/3 (module docstring).
    conductivity : float
        kappa, with q = -kappa grad T (41).
    dissipation : float
        gamma at tr D = 0: gamma0 = 6 (1-e) kappa T / sigma^2 (eq 49).
    dissipation_dilatation : float
        gamma1 with gamma = gamma0 - gamma1 tr D;
        gamma1 = kappa (1-e) (3 pi + 4 alpha) (T/pi)^{1/2} / (2 sigma).
    """

    pressure: float
    shear_viscosity: float
    second_viscosity: float
    bulk_viscosity: float
    conductivity: float
    dissipation: float
    dissipation_dilatation: float


def transport_coefficients(nu: float, e: float, alpha: float, T: float,
                           sigma: float = 1.0, m: float = 1.0,
                           g0: G0Model | str | None = None) -> TransportCoefficients:
    """Transport coefficients of eqs (40)-(42) at solid fraction ``nu``,
    restitution ``e``, anisotropy ``alpha``, temperature ``T`` and with the g0
    model ``g0`` (object or name; default Carnahan-Starling)."""
    st = FlowState(nu=nu, e=e, alpha=alpha, T=T, sigma=sigma, m=m, g0=get_g0(g0))  # validates
    with np.errstate(over="ignore"):
        k = kappa(st.nu, st.e, st.T, st.sigma, st.m, st.g0)
    mu = k * (2.0 + st.alpha) / 5.0
    return TransportCoefficients(
        pressure=math.sqrt(math.pi) * k * math.sqrt(st.T) / st.sigma,
        shear_viscosity=mu,
        second_viscosity=mu,
        bulk_viscosity=k * (2.0 + st.alpha) / 3.0,
        conductivity=k,
        dissipation=6.0 * (1.0 - st.e) * k * st.T / st.sigma**2,
        dissipation_dilatation=k * (1.0 - st.e) * (3.0 * math.pi + 4.0 * st.alpha)
        * math.sqrt(st.T / math.pi) / (2.0 * st.sigma),
    )


@dataclass(frozen=True, repr=False)
class ClosedForm(Result):
    """P (3x3), q (3) and gamma from eqs (40)-(42) for one :class:`FlowState`.

    Follows :class:`granmc.results.Result`: ``components()`` gives
    ``{name: (value, None)}`` (a closed form has no stderr), ``inputs`` the
    state, ``warnings`` (empty) and ``to_dict()``.
    """

    P: np.ndarray
    q: np.ndarray
    gamma: float
    inputs: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)

    def flat(self) -> np.ndarray:
        """The 10 outputs in :data:`~granmc.results.OUTPUT_NAMES` order."""
        return flatten(self.P, self.q, self.gamma)

    def components(self) -> dict:
        return {name: (float(v), None) for name, v in zip(OUTPUT_NAMES, self.flat())}

    def _payload(self) -> dict:
        return {"P": self.P, "q": self.q, "gamma": self.gamma}


def closed_form(state: FlowState) -> ClosedForm:
    """Evaluate eqs (40), (41), (42) at ``state`` (with its g0 model).

    Only the symmetric part D of the velocity gradient enters (42); the
    antisymmetric part (rotation) drops out.
    """
    tc = transport_coefficients(state.nu, state.e, state.alpha, state.T, state.sigma, state.m,
                                g0=state.g0)
    D = state.D
    trD = float(np.trace(D))
    P = tc.pressure * np.eye(3) - tc.shear_viscosity * (trD * np.eye(3) + 2.0 * D)   # (42)
    q = -tc.conductivity * np.asarray(state.grad_T, dtype=float) + 0.0             # (41); +0.0: no -0
    gamma = tc.dissipation - tc.dissipation_dilatation * trD                       # (40)
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(q)) and math.isfinite(gamma)):
        raise InputError(f"the closed forms overflow float64 at nu={state.nu:g}, T={state.T:g}, "
                         f"sigma={state.sigma:g}, m={state.m:g} with these gradients; rescale the units")
    return ClosedForm(P=P, q=q, gamma=float(gamma), inputs=state.as_dict())
