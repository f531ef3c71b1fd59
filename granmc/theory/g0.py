"""The radial distribution function at contact, g0(nu) (eq 10).

Carnahan & Starling (1969):
    g0 = 1/(1-nu) + 3 nu / (2 (1-nu)^2) + nu^2 / (2 (1-nu)^3) = (1 - nu/2)/(1-nu)^3.
The two forms were checked equal symbolically and in ``tests/test_radial.py``.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError


__all__ = ["g0", "dg0_dnu", "nu2g0", "dnu2g0", "nu_from_nu2g0"]


def g0(nu):
    """Carnahan-Starling contact value g0(nu) of eq (10); nu in [0, 1)."""
    nu = np.asarray(nu, dtype=float)
    if np.any(~np.isfinite(nu)) or np.any((nu < 0) | (nu >= 1)):
        raise InputError(f"nu must be in [0, 1), got {nu}")
    out = (1.0 - 0.5 * nu) / (1.0 - nu) ** 3
    return float(out) if out.ndim == 0 else out


def dg0_dnu(nu):
    """d g0 / d nu = (5/2 - nu) / (1 - nu)^4."""
    nu = np.asarray(nu, dtype=float)
    out = (2.5 - nu) / (1.0 - nu) ** 4
    return float(out) if out.ndim == 0 else out


def nu2g0(nu):
    """nu^2 g0(nu): the density factor of the collisional pressure,
    p = 2 (1+e) rho_p nu^2 g0 T."""
    nu = np.asarray(nu, dtype=float)
    out = nu * nu * (1.0 - 0.5 * nu) / (1.0 - nu) ** 3
    return float(out) if out.ndim == 0 else out


def dnu2g0(nu):
    """d(nu^2 g0)/d nu = 2 nu g0 + nu^2 g0'."""
    nu = np.asarray(nu, dtype=float)
    out = 2.0 * nu * (1.0 - 0.5 * nu) / (1.0 - nu) ** 3 + nu * nu * (2.5 - nu) / (1.0 - nu) ** 4
    return float(out) if out.ndim == 0 else out


def nu_from_nu2g0(y):
    """Invert y = nu^2 g0(nu) for nu in (0, 1), vectorised over y > 0.

    nu^2 g0 is strictly increasing from 0 to infinity on (0, 1), so the root is
    unique.  Safeguarded Newton on a bracket, to ~1e-15 relative accuracy.
    Used to recover the solid fraction from a pressure.
    """
    y = np.asarray(y, dtype=float)
    scalar = y.ndim == 0
    y = np.atleast_1d(y)
    if np.any(~np.isfinite(y)) or np.any(y <= 0):
        raise InputError("nu^2 g0 must be positive and finite to give a solid fraction in (0, 1)")
    lo = np.zeros_like(y)
    hi = np.ones_like(y)
    # start: dilute nu ~ sqrt(y), dense 1 - (1/(2y))^{1/3}
    with np.errstate(over="ignore", invalid="ignore"):
        x = np.minimum(np.sqrt(y), 1.0 - (1.0 / (2.0 * y)) ** (1.0 / 3.0))
    x = np.clip(np.where(np.isfinite(x), x, 0.5), 1e-300, 1.0 - 1e-16)
    for _ in range(200):
        f = nu2g0(x) - y
        conv = np.abs(f) <= 2e-16 * y           # converged elements keep their x
        if np.all(conv):
            break
        lo = np.where(f < 0, x, lo)
        hi = np.where(f > 0, x, hi)
        xn = x - f / dnu2g0(x)
        bad = ~((xn > lo) & (xn < hi))
        xn = np.where(bad, 0.5 * (lo + hi), xn)
        xn = np.where(conv, x, xn)
        step_done = np.all(np.abs(xn - x) <= 1e-15 * np.maximum(x, 1e-300))
        x = xn
        if step_done:
            break
    return float(x[0]) if scalar else x
