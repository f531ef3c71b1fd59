"""The radial distribution function at contact, g0(nu) (eq 10).

Carnahan & Starling (1969):
    g0 = 1/(1-nu) + 3 nu / (2 (1-nu)^2) + nu^2 / (2 (1-nu)^3) = (1 - nu/2)/(1-nu)^3.
The two forms were checked equal symbolically and in ``tests/test_radial.py``.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .params import check_real

__all__ = ["g0", "dg0_dnu", "nu_from_pressure_function"]


def g0(nu):
    """Carnahan-Starling contact value g0(nu) of eq (10); nu in [0, 1)."""
    nu = np.asarray(nu, dtype=float)
    if np.any(~np.isfinite(nu)) or np.any((nu < 0) | (nu >= 1)):
        raise ValueError(f"nu must be in [0, 1), got {nu}")
    out = (1.0 - 0.5 * nu) / (1.0 - nu) ** 3
    return float(out) if out.ndim == 0 else out


def dg0_dnu(nu):
    """d g0 / d nu = (5/2 - nu) / (1 - nu)^4."""
    nu = np.asarray(nu, dtype=float)
    out = (2.5 - nu) / (1.0 - nu) ** 4
    return float(out) if out.ndim == 0 else out


def nu_from_pressure_function(y: float, nu_max: float = 1.0 - 1e-12) -> float:
    """Invert y = nu^2 g0(nu) for nu in (0, 1).

    ``nu^2 g0`` is strictly increasing from 0 to infinity on (0, 1), so the root
    is unique.  Used to recover the solid fraction from a pressure,
    p = 2 (1+e) rho_p nu^2 g0 T.
    """
    y = check_real("nu^2 g0", y, lo=0.0, lo_open=True)
    f = lambda x: x * x * (1.0 - 0.5 * x) / (1.0 - x) ** 3 - y
    # small-nu start: nu^2 g0 ~ nu^2 (1 + 5 nu/2)
    hi = min(math.sqrt(y), 0.5)
    while f(hi) < 0.0:
        hi = 0.5 * (hi + 1.0)
        if hi > nu_max:
            raise ValueError(f"nu^2 g0 = {y:g} needs nu above {nu_max}")
    return brentq(f, 0.0, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
