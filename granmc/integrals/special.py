"""Special functions for the RQMC maps, in numba: the normal quantile
(Wichura's AS 241, PPND16, relative error ~1e-16), sin and cos of pi x by
exact reduction, and the inverse CDF of the chi distribution with 5 degrees of
freedom (a quintic Hermite table, accurate to 4e-15).  Used by
:mod:`granmc.integrals.qmc`; tests/test_qmc.py checks each against
scipy or mpmath."""
from __future__ import annotations

import math

import numpy as np

from .._numba import jit

__all__ = ["ndtri", "sincospi", "chi5_inv"]

_SQRT2 = math.sqrt(2.0)
_SQRTH = math.sqrt(0.5)
_TWO_PI = 2.0 * math.pi

# ---------------------------------------------------------------- AS 241 (PPND16)
_A0, _A1, _A2, _A3 = 3.3871328727963666080e0, 1.3314166789178437745e2, 1.9715909503065514427e3, 1.3731693765509461125e4
_A4, _A5, _A6, _A7 = 4.5921953931549871457e4, 6.7265770927008700853e4, 3.3430575583588128105e4, 2.5090809287301226727e3
_B1, _B2, _B3, _B4 = 4.2313330701600911252e1, 6.8718700749205790830e2, 5.3941960214247511077e3, 2.1213794301586595867e4
_B5, _B6, _B7 = 3.9307895800092710610e4, 2.8729085735721942674e4, 5.2264952788528545610e3
_C0, _C1, _C2, _C3 = 1.42343711074968357734e0, 4.63033784615654529590e0, 5.76949722146069140550e0, 3.64784832476320460504e0
_C4, _C5, _C6, _C7 = 1.27045825245236838258e0, 2.41780725177450611770e-1, 2.27238449892691845833e-2, 7.74545014278341407640e-4
_D1, _D2, _D3, _D4 = 2.05319162663775882187e0, 1.67638483018380384940e0, 6.89767334985100004550e-1, 1.48103976427480074590e-1
_D5, _D6, _D7 = 1.51986665636164571966e-2, 5.47593808499534494600e-4, 1.05075007164441684324e-9
_E0, _E1, _E2, _E3 = 6.65790464350110377720e0, 5.46378491116411436990e0, 1.78482653991729133580e0, 2.96560571828504891230e-1
_E4, _E5, _E6, _E7 = 2.65321895265761230930e-2, 1.24266094738807843860e-3, 2.71155556874348757815e-5, 2.01033439929228813265e-7
_F1, _F2, _F3, _F4 = 5.99832206555887937690e-1, 1.36929880922735805310e-1, 1.48753612908506148525e-2, 7.86869131145613259100e-4
_F5, _F6, _F7 = 1.84631831751005468180e-5, 1.42151175831644588870e-7, 2.04426310338993978564e-15


@jit
def _ndtri(p):
    """Inverse standard normal CDF for 0 < p < 1 (Wichura 1988, AS 241 PPND16)."""
    q = p - 0.5
    if abs(q) <= 0.425:
        r = 0.180625 - q * q
        return q * (((((((_A7 * r + _A6) * r + _A5) * r + _A4) * r + _A3) * r + _A2) * r + _A1) * r + _A0) / \
            (((((((_B7 * r + _B6) * r + _B5) * r + _B4) * r + _B3) * r + _B2) * r + _B1) * r + 1.0)
    r = p if q < 0.0 else 1.0 - p
    r = math.sqrt(-math.log(r))
    if r <= 5.0:
        r -= 1.6
        val = (((((((_C7 * r + _C6) * r + _C5) * r + _C4) * r + _C3) * r + _C2) * r + _C1) * r + _C0) / \
            (((((((_D7 * r + _D6) * r + _D5) * r + _D4) * r + _D3) * r + _D2) * r + _D1) * r + 1.0)
    else:
        r -= 5.0
        val = (((((((_E7 * r + _E6) * r + _E5) * r + _E4) * r + _E3) * r + _E2) * r + _E1) * r + _E0) / \
            (((((((_F7 * r + _F6) * r + _F5) * r + _F4) * r + _F3) * r + _F2) * r + _F1) * r + 1.0)
    return -val if q < 0.0 else val


@jit
def _ndtri_array(p, out):
    for i in range(p.size):
        out.flat[i] = _ndtri(p.flat[i])


def ndtri(p) -> np.ndarray:
    """Vectorised :func:`_ndtri` (for tests); ``p`` must lie in (0, 1)."""
    p = np.ascontiguousarray(p, dtype=float)
    out = np.empty_like(p)
    _ndtri_array(p, out)
    return out


# ---------------------------------------------------------------- sin, cos of pi x
# Taylor coefficients of sin y and cos y: on |y| <= pi/4 the first omitted terms,
# y^17/17! and y^18/18!, are below 7e-17 of the value, so these are good to
# rounding (tests/test_qmc.py: within 2.3e-16 of mpmath's sinpi, cospi)
_SIN3, _SIN5, _SIN7, _SIN9 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
_SIN11, _SIN13, _SIN15 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0
_COS2, _COS4, _COS6, _COS8 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0
_COS10, _COS12, _COS14, _COS16 = (-1.0 / 3628800.0, 1.0 / 479001600.0, -1.0 / 87178291200.0,
                                  1.0 / 20922789888000.0)


@jit
def _sincospi(x):
    """(sin(pi x), cos(pi x)) for 0 <= x <= 2, to rounding.

    x = n/2 + r with n = round(2x) and |r| <= 1/4: the subtraction is exact
    (Sterbenz), so the reduction adds no error (pi x itself would round), then
    polynomials in y = pi r and the quadrant n mod 4.  ~4x cheaper than libm's
    sin and cos here, which were ~45 % of an RQMC point (docs/performance.md).
    """
    n = int(math.floor(2.0 * x + 0.5))
    y = math.pi * (x - 0.5 * n)
    y2 = y * y
    s = y + y * y2 * (_SIN3 + y2 * (_SIN5 + y2 * (_SIN7 + y2 * (_SIN9 + y2 * (
        _SIN11 + y2 * (_SIN13 + y2 * _SIN15))))))
    c = 1.0 + y2 * (_COS2 + y2 * (_COS4 + y2 * (_COS6 + y2 * (_COS8 + y2 * (_COS10 + y2 * (
        _COS12 + y2 * (_COS14 + y2 * _COS16)))))))
    # quadrant q = n mod 4: (s, c), (c, -s), (-s, -c), (-c, s), as selects and
    # sign flips (exact) rather than branches, which the random quadrants mispredict
    odd = (n & 1) == 1
    sin_v = c if odd else s
    cos_v = s if odd else c
    sin_v = -sin_v if (n & 2) else sin_v
    cos_v = -cos_v if ((n + 1) & 2) else cos_v
    return sin_v, cos_v


def sincospi(x) -> tuple:
    """Vectorised :func:`_sincospi` (for tests)."""
    x = np.ascontiguousarray(x, dtype=float)
    s = np.empty_like(x)
    c = np.empty_like(x)
    for i in range(x.size):
        s.flat[i], c.flat[i] = _sincospi(x.flat[i])
    return s, c


_SQ2PI = math.sqrt(2.0 / math.pi)


@jit
def _chi5_cdf(r, upper):
    """The chi_5 CDF F(r) (``upper``: the complement 1 - F) and density
    f(r) = sqrt(2/pi) r^4 exp(-r^2/2) / 3, each to full relative precision."""
    r2 = r * r
    ex = math.exp(-0.5 * r2)
    pdf = _SQ2PI * r2 * r2 * ex / 3.0
    if r < 1.0:
        # F = P(5/2, x), x = r^2/2, by its Kummer series: the closed form below
        # cancels catastrophically for small r
        x = 0.5 * r2
        term = 1.0
        acc = 1.0
        for n in range(1, 40):
            term *= x / (2.5 + n)
            acc += term
            if term < 1e-17 * acc:
                break
        F = x * x * math.sqrt(x) * ex * acc / 3.3233509704478426   # Gamma(7/2)
        return (1.0 - F if upper else F), pdf
    tail = _SQ2PI * r * ex * (1.0 + r2 / 3.0)
    if upper:
        return math.erfc(r / _SQRT2) + tail, pdf
    return math.erf(r / _SQRT2) - tail, pdf


@jit
def _chi5_solve(target, upper, z):
    """r with log F(r) = target (``upper``: log(1 - F(r)) = target), F the chi_5
    CDF, from the normal quantile z of the same probability.

    Newton on log F (log(1-F) in the upper half), which converges fast in the
    power-law lower tail and the Gaussian upper tail alike, from the
    Wilson-Hilferty start, safeguarded by a shrinking bracket.  3-4 steps
    typically; accurate to ~1e-13 relative (checked against scipy in
    ``tests/test_qmc.py``).  Taking the log-probability rather than u keeps the
    upper tail exact where 1 - u would round (the table below is built so).
    """
    c = 1.0 - 2.0 / 45.0 + z * math.sqrt(2.0 / 45.0)
    r = math.sqrt(5.0 * c * c * c) if c > 0.05 else 0.5
    lo = 0.0
    hi = 40.0
    for _ in range(100):
        F, pdf = _chi5_cdf(r, upper)
        if F <= 0.0:                 # far tail: bisect
            hi = r
            r = 0.5 * (lo + hi)
            continue
        d = math.log(F) - target     # increasing in r below, decreasing above
        if (d > 0.0) != upper:
            hi = r
        else:
            lo = r
        slope = (-pdf if upper else pdf) / F
        rn = r - d / slope if slope != 0.0 else 0.5 * (lo + hi)
        if not (lo < rn < hi):
            rn = 0.5 * (lo + hi)
        done = abs(rn - r) <= 1e-8 * r
        r = rn
        if done:
            # one more Newton step: quadratic convergence takes ~1e-8 to ~1e-16
            F, pdf = _chi5_cdf(r, upper)
            if F > 0.0 and pdf > 0.0:
                r -= (math.log(F) - target) / ((-pdf if upper else pdf) / F)
            return r
    return r


@jit
def _chi5_inv(u):
    """Inverse CDF of the chi distribution with 5 degrees of freedom, 0 < u < 1.

    F(r) = erf(r/sqrt 2) - sqrt(2/pi) r exp(-r^2/2) (1 + r^2/3) (the half-integer
    incomplete gamma in closed form; its Kummer series below r = 1; the
    complement with erfc for u >= 1/2), solved by :func:`_chi5_solve`.
    """
    upper = u >= 0.5
    return _chi5_solve(math.log1p(-u) if upper else math.log(u), upper, _ndtri(u))


# Quintic Hermite table of r(z) = chi5^{-1}(Phi(z)) on [-Z_TAB, Z_TAB], with r,
# dr/dz = phi(z)/f(r) and d2r/dz2 = (dr/dz)(-z - (4/r - r) dr/dz) at the nodes
# (f the chi_5 density, f'/f = 4/r - r).  r is smooth and nearly linear in z,
# so the interpolant is good to ~5e-15 relative (measured against _chi5_inv on
# 2e5 random and 4e3 tail points; tests/test_qmc.py holds it to 1e-14 against
# scipy) and needs no Newton polish (the cubic table it replaces did, at
# ~110 ns of a ~160 ns call).  Nodes with z > 0 are solved from
# log(1 - Phi(z)) = log_ndtr(-z): Phi(z) itself rounds there (the cubic table's
# nodes did, 3e-4 off at z > 5).  |z| <= 6.2 for every 30-bit Sobol' coordinate.
_Z_TAB = 8.0
_N_TAB = 2048


def _build_chi5_table():
    from scipy.special import log_ndtr
    z = np.linspace(-_Z_TAB, _Z_TAB, _N_TAB + 1)
    upper = z > 0.0
    target = np.where(upper, log_ndtr(-z), log_ndtr(z))
    r = np.array([_chi5_solve(t, bool(up), zz) for t, up, zz in zip(target, upper, z)])
    pdf_r = _SQ2PI * r**4 * np.exp(-0.5 * r * r) / 3.0
    d1 = np.exp(-0.5 * z * z) / math.sqrt(2.0 * math.pi) / pdf_r
    d2 = d1 * (-z - (4.0 / r - r) * d1)
    return r, d1, d2


_R_TAB, _D1_TAB, _D2_TAB = _build_chi5_table()
_H_TAB = 2.0 * _Z_TAB / _N_TAB


@jit
def _chi5_inv_fast(u):
    """chi5^{-1}(u) by the quintic Hermite table in z = ndtri(u); outside
    |z| < Z_TAB, the full iteration :func:`_chi5_inv`."""
    z = _ndtri(u)
    t = (z + _Z_TAB) / _H_TAB
    j = int(math.floor(t))
    if j < 0 or j >= _N_TAB:
        return _chi5_inv(u)
    x = t - j
    x2 = x * x
    x3 = x2 * x
    y = 1.0 - x
    y2 = y * y
    y3 = y2 * y
    h = _H_TAB
    # quintic Hermite basis in the symmetric form: node j weights in x, node j+1 in y = 1 - x
    return (y3 * ((1.0 + 3.0 * x + 6.0 * x2) * _R_TAB[j] + x * (1.0 + 3.0 * x) * h * _D1_TAB[j]
                  + 0.5 * x2 * h * h * _D2_TAB[j])
            + x3 * ((1.0 + 3.0 * y + 6.0 * y2) * _R_TAB[j + 1] - y * (1.0 + 3.0 * y) * h * _D1_TAB[j + 1]
                    + 0.5 * y2 * h * h * _D2_TAB[j + 1]))


def chi5_inv(u, fast: bool = True) -> np.ndarray:
    """Vectorised :func:`_chi5_inv_fast` (``fast``) or :func:`_chi5_inv` (for tests)."""
    u = np.ascontiguousarray(u, dtype=float)
    out = np.empty_like(u)
    f = _chi5_inv_fast if fast else _chi5_inv
    for i in range(u.size):
        out.flat[i] = f(u.flat[i])
    return out
