"""Input parameters of a collision-integral case, and their validation.

Unit convention (used throughout granmc): reduced units with particle mass
``m = 1`` and diameter ``sigma = 1`` unless they are given.  Then the number
density is ``n = 6 nu / (pi sigma^3)`` and the mass density ``rho = m n``;
``T`` is the *specific* fluctuation energy, ``3T = <C^2>`` (a squared velocity),
as in Jenkins & Savage (1983).

Every public entry point funnels its inputs through :class:`FlowState`, so the
allowed ranges are decided here once.  Bad input raises ``ValueError`` naming
the parameter and its allowed range; nothing is clipped.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError

__all__ = ["FlowState", "check_real", "check_int", "as_matrix3", "as_vector3", "number_density"]


def check_real(name: str, value, *, lo=None, hi=None, lo_open=False, hi_open=False) -> float:
    """Return ``value`` as a finite float inside the given range, or raise.

    The error message names the parameter and its allowed range, e.g.
    ``nu must be in (0, 1), got 1.5``.
    """
    lb = "(" if (lo_open or lo is None) else "["
    rb = ")" if (hi_open or hi is None) else "]"
    rng = f"{lb}{'-inf' if lo is None else _fmt(lo)}, {'inf' if hi is None else _fmt(hi)}{rb}"
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a real number in {rng}, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite and in {rng}, got {x}")
    bad = (lo is not None and (x < lo or (lo_open and x == lo))) or (
        hi is not None and (x > hi or (hi_open and x == hi)))
    if bad:
        raise InputError(f"{name} must be in {rng}, got {x:g}")
    return x


def check_int(name: str, value, lo: int, hi: int | None = None, *, accept_float: bool = False) -> int:
    """Return ``value`` as an int in [lo, hi] (or >= lo), or raise ``ValueError``
    naming the parameter and the range.  ``accept_float`` also takes floats
    with an integral value (1e6 from a command line); bools are never ints here.
    """
    rng = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
    ok = not isinstance(value, bool) and (
        isinstance(value, (int, np.integer))
        or (accept_float and isinstance(value, (float, np.floating)) and math.isfinite(value)
            and float(value).is_integer()))
    if not ok or value < lo or (hi is not None and value > hi):
        raise InputError(f"{name} must be an integer {rng}, got {value!r}")
    return int(value)


def _fmt(v) -> str:
    return f"{v:g}"


def as_matrix3(name: str, value) -> np.ndarray:
    """A finite 3x3 float array, or ``ValueError`` naming ``name``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a 3x3 array of real numbers, got {value!r}") from None
    if a.shape != (3, 3):
        raise InputError(f"{name} must be 3x3, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite, got {a.tolist()}")
    return a


def as_vector3(name: str, value) -> np.ndarray:
    """A finite length-3 float array, or ``ValueError`` naming ``name``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be 3 real numbers, got {value!r}") from None
    if a.shape != (3,):
        raise InputError(f"{name} must have 3 components, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite, got {a.tolist()}")
    return a


def number_density(nu: float, sigma: float = 1.0) -> float:
    """n = 6 nu / (pi sigma^3), from nu = pi n sigma^3 / 6 (section 3)."""
    return 6.0 * nu / (math.pi * sigma**3)


@dataclass(frozen=True)
class FlowState:
    """The local mean fields at the contact point, and their gradients.

    Parameters
    ----------
    nu : float
        Solid volume fraction, in (0, 1).
    e : float
        Coefficient of restitution, in [0, 1] (eq 3).
    alpha : float
        Anisotropy of the pair distribution, >= 0 (eq 36).
    T : float
        Specific fluctuation energy ("granular temperature"), > 0; 3T = <C^2>.
    grad_u : array_like, shape (3, 3)
        Velocity gradient ``L[i][j] = du_i/dx_j``; simple shear u_x = G z is
        ``L[0][2] = G``.
    grad_T : array_like, shape (3,)
        Temperature gradient.
    grad_nu : array_like, shape (3,)
        Solid-fraction gradient.  It drops out of the linearised f2 (38) and is
        used only by the exact pair distribution (37).
    sigma, m : float
        Particle diameter and mass (> 0); 1 in reduced units.
    """

    nu: float
    e: float
    alpha: float = 1.0
    T: float = 1.0
    grad_u: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    grad_T: np.ndarray = field(default_factory=lambda: np.zeros(3))
    grad_nu: np.ndarray = field(default_factory=lambda: np.zeros(3))
    sigma: float = 1.0
    m: float = 1.0

    def __post_init__(self):
        s = object.__setattr__
        s(self, "nu", check_real("nu", self.nu, lo=0.0, hi=1.0, lo_open=True, hi_open=True))
        s(self, "e", check_real("e", self.e, lo=0.0, hi=1.0))
        s(self, "alpha", check_real("alpha", self.alpha, lo=0.0))
        s(self, "T", check_real("T", self.T, lo=0.0, lo_open=True))
        s(self, "sigma", check_real("sigma", self.sigma, lo=0.0, lo_open=True))
        s(self, "m", check_real("m", self.m, lo=0.0, lo_open=True))
        gu = as_matrix3("grad_u", self.grad_u)
        gT = as_vector3("grad_T", self.grad_T)
        gn = as_vector3("grad_nu", self.grad_nu)
        for a in (gu, gT, gn):
            a.setflags(write=False)
        s(self, "grad_u", gu)
        s(self, "grad_T", gT)
        s(self, "grad_nu", gn)

    @classmethod
    def simple_shear(cls, nu, e, alpha=1.0, T=1.0, G=0.0, **kw) -> "FlowState":
        """u_x = G z, i.e. ``grad_u[0][2] = G``."""
        L = np.zeros((3, 3))
        L[0, 2] = G
        return cls(nu=nu, e=e, alpha=alpha, T=T, grad_u=L, **kw)

    @property
    def n(self) -> float:
        """Number density n = 6 nu / (pi sigma^3)."""
        return number_density(self.nu, self.sigma)

    @property
    def rho(self) -> float:
        """Mass density rho = m n."""
        return self.m * self.n

    @property
    def D(self) -> np.ndarray:
        """Rate of deformation, 2D = grad u + (grad u)^T (below eq 40)."""
        return 0.5 * (self.grad_u + self.grad_u.T)

    def replace(self, **kw) -> "FlowState":
        d = dict(nu=self.nu, e=self.e, alpha=self.alpha, T=self.T, grad_u=self.grad_u,
                 grad_T=self.grad_T, grad_nu=self.grad_nu, sigma=self.sigma, m=self.m)
        d.update(kw)
        return FlowState(**d)

    def as_dict(self) -> dict:
        return dict(nu=self.nu, e=self.e, alpha=self.alpha, T=self.T,
                    grad_u=self.grad_u.tolist(), grad_T=self.grad_T.tolist(),
                    grad_nu=self.grad_nu.tolist(), sigma=self.sigma, m=self.m)
