"""Models of the radial distribution function at contact, g0(nu).

Jenkins & Savage (1983) use the Carnahan & Starling (1969) form, eq (10),

    g0 = 1/(1-nu) + 3 nu / (2 (1-nu)^2) + nu^2 / (2 (1-nu)^3) = (1 - nu/2)/(1-nu)^3,

which diverges at nu = 1, far above the packing of spheres.  The other models
here are the ones MFIX (``rdf_mod``) and OpenFOAM (``radialModel``) ship; they
diverge at (or stop being valid at) a packing fraction ``nu_max``:

=====================  ==============================================================  ===========
name                   g0(nu)                                                          nu_max
=====================  ==============================================================  ===========
``carnahan-starling``  (1 - nu/2)/(1 - nu)^3 (eq 10)                                   1
``lun-savage``         (1 - nu/nu_max)^(-2.5 nu_max) (Lun & Savage 1986)               0.64 [#]_
``torquato``           CS up to nu_f = 0.49, then g0(nu_f)(nu_c - nu_f)/(nu_c - nu)    nu_c = 0.64
                       (Torquato 1995)
``ma-ahmadi``          (1 + 2.5nu + 4.5904nu^2 + 4.515439nu^3)                         0.64356
                       / [1 - (nu/nu_max)^3]^0.67802 (Ma & Ahmadi 1986)
=====================  ==============================================================  ===========

.. [#] granmc's default for ``lun-savage`` is nu_max = 0.64, random close
   packing of monodisperse spheres; MFIX takes it from its packed-bed void
   fraction, so pass ``nu_max`` to reproduce a given MFIX case.

Every model is an immutable, hashable object carrying its value, its
derivative, ``nu^2 g0`` and its derivative (the density factor of every
collisional coefficient), the inverse ``nu`` of ``nu^2 g0`` that the shear
solver needs, ``nu_max``, a ``name`` and a ``source``.  A solid fraction at or
past ``nu_max`` is bad input (:class:`~granmc.errors.InputError`); nothing is
clipped.

The module-level functions :func:`g0`, :func:`dg0_dnu`, :func:`nu2g0`,
:func:`dnu2g0` and :func:`nu_from_nu2g0` are the Carnahan-Starling model, kept
for the callers (and the tests) of eq (10).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..names import DEFAULT_G0, G0
from .inputs import DENSEST_PACKING

__all__ = ["DENSEST_PACKING", "G0Model", "CarnahanStarling", "LunSavage", "Torquato", "MaAhmadi", "G0_MODELS",
           "DEFAULT_G0", "get_g0", "invert_increasing",
           "g0", "dg0_dnu", "nu2g0", "dnu2g0", "nu_from_nu2g0"]


def _out(a):
    return float(a) if np.ndim(a) == 0 else a


def invert_increasing(f, df, y, hi: float, *, what: str = "value"):
    """Solve ``f(x) = y`` for x in (0, hi), vectorised over ``y``.

    ``f`` must be strictly increasing from 0 (at x = 0) to +inf (at x = hi) and
    ``df`` its derivative.  Safeguarded Newton on a shrinking bracket, to about
    1e-15 relative accuracy; elements that have converged keep their iterate.
    """
    y = np.asarray(y, dtype=float)
    scalar = y.ndim == 0
    y = np.atleast_1d(y).copy()
    if np.any(~np.isfinite(y)) or np.any(y <= 0):
        raise InputError(f"{what} must be positive and finite to give a solid fraction in (0, {hi:g})")
    lo = np.zeros_like(y)
    up = np.full_like(y, hi)
    x = np.full_like(y, 0.5 * hi)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        # a start on the correct side in both limits: dilute sqrt(y), dense near hi
        xs = np.sqrt(np.maximum(y, 0.0))
        x = np.where(xs < 0.5 * hi, xs, x)
    for _ in range(400):
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            fx = f(x) - y
        conv = np.abs(fx) <= 4e-16 * y
        if np.all(conv):
            break
        lo = np.where(fx < 0, x, lo)
        up = np.where(fx > 0, x, up)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            xn = x - fx / df(x)
        bad = ~((xn > lo) & (xn < up)) | ~np.isfinite(xn)
        xn = np.where(bad, 0.5 * (lo + up), xn)
        xn = np.where(conv, x, xn)
        done = np.all(np.abs(xn - x) <= 1e-15 * np.maximum(x, 1e-300))
        x = xn
        if done:
            break
    return float(x[0]) if scalar else x


class G0Model:
    """A model of the contact value g0(nu) of the pair distribution.

    Attributes
    ----------
    name : str
        CLI name, e.g. ``"carnahan-starling"``.
    source : str
        Literature reference of the formula.
    nu_max : float
        Solid fraction at which g0 diverges (or stops being valid); inputs must
        satisfy ``0 <= nu < nu_max``.
    """

    name = "g0"
    source = ""
    nu_max = 1.0

    # subclasses implement these two on arrays already checked to be in range
    def _value(self, nu):
        raise NotImplementedError

    def _derivative(self, nu):
        raise NotImplementedError

    # ------------------------------------------------------------------ public
    def check(self, nu, name: str = "nu"):
        """Return ``nu`` as a float array, or raise :class:`InputError` if any
        value is outside [0, nu_max)."""
        a = np.asarray(nu, dtype=float)
        # one pass (NaN fails both comparisons, +inf the second): called on every closure evaluation
        if not ((a >= 0) & (a < self.nu_max)).all():
            bad = a[~(np.isfinite(a) & (a >= 0) & (a < self.nu_max))] if a.ndim else a
            first = float(np.ravel(bad)[0])
            raise InputError(f"{name} must be in [0, {self.nu_max:g}) for g0 model {self.name!r} "
                             f"(it diverges at {self.nu_max:g}), got {first:g}")
        return a

    def __call__(self, nu):
        """g0(nu)."""
        return _out(self._value(self.check(nu)))

    value = __call__

    def derivative(self, nu):
        """d g0 / d nu."""
        return _out(self._derivative(self.check(nu)))

    def nu2g0(self, nu):
        """nu^2 g0(nu), the density factor of every collisional coefficient."""
        a = self.check(nu)
        return _out(a * a * self._value(a))

    def dnu2g0(self, nu):
        """d(nu^2 g0)/d nu = 2 nu g0 + nu^2 g0'."""
        a = self.check(nu)
        return _out(2.0 * a * self._value(a) + a * a * self._derivative(a))

    def nu_from_nu2g0(self, y):
        """The solid fraction nu in (0, nu_max) with nu^2 g0(nu) = y (y > 0).

        nu^2 g0 rises strictly from 0 to infinity on (0, nu_max) for every
        model here, so the root is unique."""
        def f(x):
            return x * x * self._value(x)

        def df(x):
            return 2.0 * x * self._value(x) + x * x * self._derivative(x)
        return invert_increasing(f, df, y, self.nu_max, what="nu^2 g0")

    def to_dict(self) -> dict:
        return {"name": self.name, "nu_max": self.nu_max, "source": self.source}

    def _key(self):
        return (type(self).__name__, self.nu_max)

    def __eq__(self, other):
        return isinstance(other, G0Model) and self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __repr__(self):
        return f"{type(self).__name__}(nu_max={self.nu_max:g})"


class CarnahanStarling(G0Model):
    """Carnahan & Starling (1969), eq (10): g0 = (1 - nu/2)/(1 - nu)^3."""

    name = "carnahan-starling"
    source = "Carnahan & Starling (1969), J. Chem. Phys. 51, 635; Jenkins & Savage (1983) eq (10)"
    nu_max = 1.0

    def _value(self, nu):
        return (1.0 - 0.5 * nu) / (1.0 - nu) ** 3

    def _derivative(self, nu):
        return (2.5 - nu) / (1.0 - nu) ** 4


class LunSavage(G0Model):
    """Lun & Savage (1986): g0 = (1 - nu/nu_max)^(-2.5 nu_max).

    Parameters
    ----------
    nu_max : float, default 0.64
        Packing fraction at which g0 diverges, in (0, 1).
    """

    name = "lun-savage"
    source = "Lun & Savage (1986), Acta Mech. 63, 15; MFIX rdf_mod (LUN_1984 option), OpenFOAM LunSavage"

    def __init__(self, nu_max: float = 0.64):
        nm = float(nu_max) if isinstance(nu_max, (int, float, np.floating)) else math.nan
        if not (math.isfinite(nm) and 0.0 < nm <= DENSEST_PACKING):
            raise InputError(f"nu_max must be in (0, {DENSEST_PACKING:.4f}] for g0 model 'lun-savage' "
                             f"(no packing of spheres is denser than pi/(3 sqrt 2)), got {nu_max!r}")
        self.nu_max = nm

    def _value(self, nu):
        return (1.0 - nu / self.nu_max) ** (-2.5 * self.nu_max)

    def _derivative(self, nu):
        return 2.5 * (1.0 - nu / self.nu_max) ** (-2.5 * self.nu_max - 1.0)


class Torquato(G0Model):
    """Torquato (1995): Carnahan-Starling up to the freezing point nu_f = 0.49,
    then g0(nu_f) (nu_c - nu_f)/(nu_c - nu) up to random close packing nu_c = 0.64.

    g0 is continuous at nu_f; its derivative jumps there (from 29.7 to 37.9).
    """

    name = "torquato"
    source = "Torquato (1995), Phys. Rev. E 51, 3170"
    nu_f = 0.49
    nu_max = 0.64

    def _value(self, nu):
        nf, nc = self.nu_f, self.nu_max
        gf = (1.0 - 0.5 * nf) / (1.0 - nf) ** 3
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = gf * (nc - nf) / (nc - nu)
        return np.where(nu <= nf, (1.0 - 0.5 * nu) / (1.0 - nu) ** 3, hi)

    def _derivative(self, nu):
        nf, nc = self.nu_f, self.nu_max
        gf = (1.0 - 0.5 * nf) / (1.0 - nf) ** 3
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = gf * (nc - nf) / (nc - nu) ** 2
        return np.where(nu <= nf, (2.5 - nu) / (1.0 - nu) ** 4, hi)


class MaAhmadi(G0Model):
    """Ma & Ahmadi (1986): g0 = (1 + 2.5 nu + 4.5904 nu^2 + 4.515439 nu^3)
    / [1 - (nu/nu_max)^3]^0.67802, nu_max = 0.64356."""

    name = "ma-ahmadi"
    source = "Ma & Ahmadi (1986), J. Chem. Phys. 84, 3449; MFIX rdf_mod, OpenFOAM SinclairJackson/MaAhmadi"
    nu_max = 0.64356
    _c = (1.0, 2.5, 4.5904, 4.515439)
    _a = 0.67802

    def _value(self, nu):
        c = self._c
        num = c[0] + nu * (c[1] + nu * (c[2] + nu * c[3]))
        return num / (1.0 - (nu / self.nu_max) ** 3) ** self._a

    def _derivative(self, nu):
        c, a, nm = self._c, self._a, self.nu_max
        num = c[0] + nu * (c[1] + nu * (c[2] + nu * c[3]))
        dnum = c[1] + nu * (2.0 * c[2] + nu * 3.0 * c[3])
        d = 1.0 - (nu / nm) ** 3
        return dnum / d ** a + num * a * 3.0 * nu * nu / nm**3 / d ** (a + 1.0)


#: name -> class, derived from the family :data:`granmc.names.G0`
G0_MODELS = {e.name: e.load() for e in G0}


def get_g0(model=None, nu_max: float | None = None) -> G0Model:
    """Resolve a g0 model from its name (or pass a :class:`G0Model` through).

    ``nu_max`` is accepted only by ``lun-savage`` (default 0.64); the other
    models have a fixed divergence, and giving one is bad input rather than
    being ignored.
    """
    if isinstance(model, G0Model):
        if nu_max is not None and float(nu_max) != model.nu_max:
            raise InputError(f"nu_max={nu_max!r} contradicts the given g0 model {model!r}")
        return model
    name = DEFAULT_G0 if model is None else model
    if name not in G0:
        raise InputError(f"g0 must be one of {', '.join(G0.names)}, got {model!r}")
    entry = G0.get(name)
    if nu_max is not None and not entry.takes("nu_max"):
        raise InputError(f"nu_max applies only to g0 {', '.join(repr(n) for n in G0.with_param('nu_max'))}; "
                         f"{name!r} diverges at its own fixed {entry.load().nu_max:g}")
    return entry.load()() if nu_max is None else entry.load()(nu_max)


_CS = CarnahanStarling()


def g0(nu):
    """Carnahan-Starling contact value g0(nu) of eq (10); nu in [0, 1)."""
    return _CS(nu)


def dg0_dnu(nu):
    """d g0 / d nu = (5/2 - nu) / (1 - nu)^4 (Carnahan-Starling)."""
    return _CS.derivative(nu)


def nu2g0(nu):
    """nu^2 g0(nu) (Carnahan-Starling): the density factor of the collisional
    pressure, p = 2 (1+e) rho_p nu^2 g0 T."""
    return _CS.nu2g0(nu)


def dnu2g0(nu):
    """d(nu^2 g0)/d nu = 2 nu g0 + nu^2 g0' (Carnahan-Starling)."""
    return _CS.dnu2g0(nu)


def nu_from_nu2g0(y):
    """Invert y = nu^2 g0(nu) (Carnahan-Starling) for nu in (0, 1), y > 0."""
    return _CS.nu_from_nu2g0(y)
