"""Input parameters of a collision-integral case, and their validation.

Unit convention (used throughout granmc): reduced units with particle mass
``m = 1`` and diameter ``sigma = 1`` unless they are given.  Then the number
density is ``n = 6 nu / (pi sigma^3)`` and the mass density ``rho = m n``;
``T`` is the *specific* fluctuation energy, ``3T = <C^2>`` (a squared velocity),
as in Jenkins & Savage (1983).

Every public entry point funnels its inputs through :class:`FlowState`, so the
allowed ranges are decided here once.  Bad input raises
:class:`~granmc.errors.InputError` (a ``ValueError``) naming the parameter and
its allowed range; nothing is clipped.  The state also carries the g0 model
(:mod:`granmc.theory.g0`) that every consumer of g0 uses.
"""
from __future__ import annotations

import math
from dataclasses import InitVar, dataclass, field

import numpy as np

from ..errors import InputError
from . import inputs as _in
from .g0 import DEFAULT_G0, G0Model, get_g0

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
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be a real number in {rng}, got {value!r}") from None
    if not math.isfinite(x):
        raise InputError(f"{name} must be finite and in {rng}, got {x}")
    bad = (lo is not None and (x < lo or (lo_open and x == lo))) or (
        hi is not None and (x > hi or (hi_open and x == hi)))
    if bad:
        raise InputError(f"{name} must be in {rng}, got {x:g}")
    return x


def check_int(name: str, value, lo: int, hi: int | None = None, *, accept_float: bool = False) -> int:
    """Return ``value`` as an int in [lo, hi] (or >= lo), or raise ``InputError``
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
    """A finite 3x3 float array, or ``InputError`` naming ``name``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be a 3x3 array of real numbers, got {value!r}") from None
    if a.shape != (3, 3):
        raise InputError(f"{name} must be 3x3, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite, got {a.tolist()}")
    return a


def as_vector3(name: str, value) -> np.ndarray:
    """A finite length-3 float array, or ``InputError`` naming ``name``."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be 3 real numbers, got {value!r}") from None
    if a.shape != (3,):
        raise InputError(f"{name} must have 3 components, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite, got {a.tolist()}")
    return a


_LN_TINY = math.log(2.2250738585072014e-308)     # smallest normal float64
_LN_HUGE = math.log(1.7976931348623157e308)


def _check_densities(nu: float, sigma: float, m: float) -> None:
    """Refuse sigma, m for which n = 6 nu/(pi sigma^3) or rho = m n is not a
    normal float64: sigma^3 would overflow or underflow (a stray exception), and a
    subnormal density keeps only a few digits (a silently imprecise result).
    Checked in logarithms, so the check itself cannot overflow."""
    ln_n = math.log(6.0 * nu / math.pi) - 3.0 * math.log(sigma)
    for what, ln in (("number density 6 nu/(pi sigma^3)", ln_n), ("mass density m n", ln_n + math.log(m))):
        if not (_LN_TINY < ln < _LN_HUGE) or not (_LN_TINY < 3.0 * math.log(sigma) < _LN_HUGE):
            raise InputError(f"sigma={sigma:g}, m={m:g} (nu={nu:g}) put the {what} outside the normal "
                             f"float64 range [2.2e-308, 1.8e308]; rescale the units")


def number_density(nu: float, sigma: float = 1.0) -> float:
    """n = 6 nu / (pi sigma^3), from nu = pi n sigma^3 / 6 (section 3)."""
    return 6.0 * nu / (math.pi * sigma**3)


@dataclass(frozen=True, eq=False)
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
    g0 : G0Model or str, default ``"carnahan-starling"``
        The radial distribution at contact (eq 10 by default); a name is
        resolved by :func:`granmc.theory.g0.get_g0` together with ``nu_max``.
        After construction ``state.g0`` is always a :class:`G0Model`, and
        ``nu`` must lie below its ``nu_max``.
    nu_max : float, optional (init only)
        Divergence of the ``lun-savage`` model (default 0.64); bad input for a
        model with a fixed divergence.

    Notes
    -----
    Equality is value equality over every field, arrays included (``-0.0 ==
    0.0``), and the hash is consistent with it, so states can key dicts and
    caches.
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
    g0: G0Model | str = DEFAULT_G0
    nu_max: InitVar[float | None] = None

    def __post_init__(self, nu_max):
        set_field = object.__setattr__       # the dataclass is frozen
        # the ranges are the inputs' own (granmc.theory.inputs), written once
        for name, inp in (("nu", _in.NU), ("e", _in.E), ("alpha", _in.ALPHA), ("T", _in.T),
                          ("sigma", _in.SIGMA), ("m", _in.MASS)):
            set_field(self, name, check_real(name, getattr(self, name), **_in.bounds(inp)))
        _check_densities(self.nu, self.sigma, self.m)
        model = get_g0(self.g0, nu_max)
        model.check(self.nu, "nu")            # nu < nu_max of the g0 model, message names it
        set_field(self, "g0", model)
        gu = as_matrix3("grad_u", self.grad_u)
        gT = as_vector3("grad_T", self.grad_T)
        gn = as_vector3("grad_nu", self.grad_nu)
        for a in (gu, gT, gn):
            a += 0.0                          # -0.0 -> 0.0, so equal states hash equally
            a.setflags(write=False)
        set_field(self, "grad_u", gu)
        set_field(self, "grad_T", gT)
        set_field(self, "grad_nu", gn)

    def _key(self) -> tuple:
        return (self.nu, self.e, self.alpha, self.T, self.sigma, self.m, self.g0,
                tuple(self.grad_u.ravel()), tuple(self.grad_T), tuple(self.grad_nu))

    def __eq__(self, other):
        if not isinstance(other, FlowState):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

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
        """A copy with some fields changed (validated again)."""
        d = dict(nu=self.nu, e=self.e, alpha=self.alpha, T=self.T, grad_u=self.grad_u,
                 grad_T=self.grad_T, grad_nu=self.grad_nu, sigma=self.sigma, m=self.m, g0=self.g0)
        d.update(kw)
        return FlowState(**d)

    def as_dict(self) -> dict:
        """JSON-ready inputs; ``g0`` is the model's name and ``nu_max`` its divergence."""
        return dict(nu=self.nu, e=self.e, alpha=self.alpha, T=self.T,
                    grad_u=self.grad_u.tolist(), grad_T=self.grad_T.tolist(),
                    grad_nu=self.grad_nu.tolist(), sigma=self.sigma, m=self.m,
                    g0=self.g0.name, nu_max=self.g0.nu_max)
