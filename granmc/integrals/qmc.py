"""Randomized quasi-Monte Carlo (RQMC) estimate of the reduced collision integrals.

The integrand is the one of the tilted symmetric sampler
(:func:`granmc.integrals.samplers._chunk_symmetric` with ``tilt=True``), written as a
function on the unit cube ``[0, 1)^d``.  Three parametrisations (``frame=``):

``"spherical"`` (default), d = 5 (+3 with grad T)
    g = sqrt(2) chi5^{-1}(u0) (inverse CDF of the chi distribution with 5
    degrees of freedom, :func:`_chi5_inv_fast`); the contact direction k at
    polar angle pi u1 and azimuth 2 pi u2; h (the direction of xi12) about k at
    polar angle (pi/2) u3, azimuth 2 pi u4, in the frame (e_theta, e_phi) of k;
    the Jacobians are weights.  Every factor is a
    smooth function of u (angles, not cosines, so that no sqrt(1 - c^2) appears)
    and the frame is smooth in (u1, u2); only the unbounded speed tail as
    u0 -> 1 is left.  See :func:`_point_value_spherical`.
``"axis"`` and ``"duff"``, d = 7 (+3)
    dims 0-4: ``n_i = ndtri(u_i)``; ``g = sqrt(2) |(n1..n5)|``, ``h = (n1, n2, n3)/|(n1, n2, n3)|``;
    last two dims: ``cos(theta) = sqrt(u)``, ``phi = 2 pi u'`` about h, with the
    frame of "Frame" below.

With grad T, ``xibar = sqrt(1/2) ndtri(u)`` in three more dims (otherwise
``xibar = 0``: P and gamma do not depend on it and q is zero by symmetry without
that term).  Then ``x1 = xibar + g h/2``, ``x2 = xibar - g h/2`` and the
per-sample value is :func:`granmc.integrals.samplers._symmetric_value` times the weights.

Measured orders of the standard error (simple shear, 32 scramblings, m = 8..16,
seeds 5, 9, 21): "spherical" P_xz 0.91, P_zz 1.17-1.26, gamma 1.14-1.19;
"axis" P_xz 0.82-0.90, P_zz 0.92-0.98, gamma 1.0-1.05.  Re-measured for the
estimator's 16 scramblings over m = 8..18 (seeds 5, 9, 21, 33), "spherical":
P_xz 0.95-1.00, P_zz 1.23-1.42, gamma 1.07-1.20; ``granmc.integrals.estimator``
sizes its rtol batches with ``RQMC_ORDER = 1.0`` (the slowest, P_xz), and
``benchmarks/speed_accuracy.py`` fits 1.05 for P_xz over its own range
(docs/performance.md).  At 16 x 2^18 points the
spherical map's relative SE is 1.8e-5 (P_xz), 1.8e-7 (P_zz), 4.4e-7 (gamma)
against 4.5e-5, 1.05e-5, 1.06e-6 for "axis"; it costs ~1.5x more per point
(4.5 vs 7 M points/s on 2 cores), so it wins on every component, by ~50x on the
diagonal of P.

Points.  For each of ``n_scramble`` independent randomizations, a scrambled
Sobol' point set of 2**m points: the one of ``scipy.stats.qmc.Sobol(d,
scramble=True, rng=SeedSequence(seed, spawn_key=(r,)))`` -- the r-th child of
``SeedSequence(seed)`` (LMS + digital shift, 30 bits).  Its scrambled direction
numbers and shift are built by :func:`_scrambled_tables_all` with scipy's own
construction but without its engine objects (16 of those cost ~20 ms, a fifth
of a 1e-3 run); ``tests/test_qmc.py`` checks them against scipy's engines bit
for bit.  The points are generated *inside* the numba kernel from them, in
scipy's own (Gray-code) order -- ``tests/test_qmc.py`` checks bit-equality with
``Sobol.random_base2`` -- because scipy's generator (~40 ns per coordinate,
single-threaded) would cost more than the integrand itself.  Coordinates are
taken at the centre of their 2**-30 cell, ``u = (int + 1/2) 2**-30``, so
``ndtri`` never sees 0 (the shift moves every point by 2**-31, far below any
error of interest).  ``ndtri`` is Wichura's AS 241 (PPND16, relative error
~1e-16) in numba.

Negative weights.  With the whole model's variables in the point (always, but
for a grad-T model run without its term), the kernel also tallies the
collision-rate-weighted fraction of points with W < 0 (as the MC kernels), so
no side run is needed.

Estimate: the mean over scramblings of the per-scrambling point means, and
``stderr = std(ddof=1) / sqrt(n_scramble)`` (as :func:`scipy.integrate.qmc_quad`).

Determinism.  Each point set is cut into fixed blocks of ``BLOCK`` points; the
blocks run in parallel (:func:`granmc._numba.parallel_for`), each summed serially, and block sums are
added in block order afterwards, so a seed gives bit-identical numbers for any
thread count.

Frame (7-dimensional maps).  ``k = ct h + st (cos(phi) e1 + sin(phi) e2)``
needs an orthonormal frame (e1, e2) about h.  Two are available:

``"axis"``
    e1 = z x h / |z x h|, e2 = h x e1: continuous except on the line h = +-z
    (n1 = n2 = 0, codimension 2), where it winds once.
``"duff"``
    :func:`granmc.integrals.samplers._cosine_direction` (Duff et al. 2017).  It jumps
    across h_z = 0, but with this parametrisation that is exactly n3 = 0, i.e.
    the axis-aligned dyadic hyperplane u_2 = 1/2, which every elementary
    interval of a Sobol' net respects; on each half the frame is smooth.  So
    the jump is much less harmful than a generic one.

"axis" gave 1.5-2.3x smaller errors than "duff" on the diagonal of P, at the
same order.

Performance of the 7-dimensional maps (2-core machine, after JIT warm-up, simple shear):
~6.2e6 points/s with the in-kernel points (the same points via
``Sobol.random_base2`` + the array kernel: 1.4e6-2e6/s, scipy's generator alone
costing ~0.1 s per 2**20 x 7 and AS 241 in numba ~30 ns per call).  Relative SE
1e-5 on P_xz needs about 2**22 points x 5 scramblings, ~3.3 s (m = 22, 8
scramblings: 7.8e-6 in 5.4 s); Monte Carlo (tilted) would need ~2.5e10 samples.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from ..errors import InputError
from .._numba import get_threads, jit, parallel_for
from ..theory.f2 import PairModel, weight_38_kernel
from ..theory.state import check_int
from ..results import NOUT
from .samplers import _cosine_direction, _count, _set_pair, _symmetric_value

# ndtri, chi5_inv, sobol_points are test helpers, not public API
__all__ = ["rqmc_integrals", "RQMCRun", "rqmc_dimension", "FRAMES", "BLOCK", "M_MIN", "M_MAX",
           "GROUP_POINTS"]

BITS = 30
BLOCK = 1 << 12            # points per parallel block (fixed: thread-count independence)
M_MIN, M_MAX = 4, 26
# points per kernel call of RQMCRun.extend (all scramblings together): ~0.05-0.1 s
# on one thread, so that a run returns to Python, and Ctrl-C is honoured, often
GROUP_POINTS = 1 << 17
FRAMES = {"spherical": 2, "axis": 1, "duff": 0}
# Sobol' coordinate of each variable of the spherical map (speed u0, k polar u1,
# k azimuth u2, polar u3 and azimuth u4 of h about k): reversed.  Any order gives
# an unbiased estimate with honest error bars; only the variance changes.  From
# a search over all 120 orders (simple shear, 6 seeds) the five best were
# compared on 48 other seeds and 3 states (benchmarks/rqmc_dimension_order.py,
# docs/performance.md): this one was best or within 10 % of the best on each,
# 1.0-1.6x smaller SE than the identity order at 16 x 2^12-2^13 points.  (The
# larger gain, 1.8-4x, is from drawing k first, see _point_value_spherical.)  Used for
# the 5-dimensional map only: with the grad-T term (8 dims) no order tried beat
# the identity (12 seeds).
SPHERICAL_DIMS = (4, 3, 2, 1, 0)
_SQRT2 = math.sqrt(2.0)
_SQRTH = math.sqrt(0.5)
_TWO_PI = 2.0 * math.pi
_SCALE = 1.0 / float(1 << BITS)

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


# ---------------------------------------------------------------- directions
@jit(inline=True)
def _axis_direction(u1, u2, h, k):
    """As :func:`granmc.integrals.samplers._cosine_direction`, frame built from the z axis:
    e1 = z x h / |z x h|, e2 = h x e1 (singular only at h = +-z)."""
    rho = math.sqrt(h[0] * h[0] + h[1] * h[1])
    if rho > 0.0:
        e10 = -h[1] / rho
        e11 = h[0] / rho
    else:
        e10 = 1.0
        e11 = 0.0
    # e2 = h x e1 with e1 = (e10, e11, 0)
    e20 = -h[2] * e11
    e21 = h[2] * e10
    e22 = h[0] * e11 - h[1] * e10
    ct = math.sqrt(u1)
    st = math.sqrt(1.0 - u1)
    phi = _TWO_PI * u2
    cp = st * math.cos(phi)
    sp = st * math.sin(phi)
    k[0] = ct * h[0] + cp * e10 + sp * e20
    k[1] = ct * h[1] + cp * e11 + sp * e21
    k[2] = ct * h[2] + sp * e22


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


@jit(inline=True)
def _pair_from_cube(u, j, g, h, use_T, x1, x2):
    """x1, x2 from g, h and, with grad T, xibar = sqrt(1/2) ndtri(u[j:j+3])."""
    if use_T:
        _set_pair(g, h, _SQRTH * _ndtri(u[j]), _SQRTH * _ndtri(u[j + 1]), _SQRTH * _ndtri(u[j + 2]),
                  x1, x2)
    else:
        _set_pair(g, h, 0.0, 0.0, 0.0, x1, x2)


@jit(inline=True)
def _point_value_spherical(u, e, alpha, Lam, tau, iso, use_L, use_T, x1, x2, h, k, c1p, c2p, v):
    """The tilted-symmetric integrand on a smooth 5-dimensional parametrisation
    (plus 3 for xibar with grad T):

    * g = sqrt(2) chi5^{-1}(u0), tilt weight 6/g^2 (as the tilted sampler);
    * the contact direction k at polar angle pi u1 and azimuth 2 pi u2, weight
      (pi/2) sin(pi u1) against the uniform sphere;
    * the direction h of xi12 about k at polar angle (pi/2) u3 and azimuth
      2 pi u4 in the frame (e_theta, e_phi) of k, weight pi cos(theta) sin(theta)
      against the cosine-weighted hemisphere about k.

    The per-sample value assumes h uniform and k | h with density (k.h)/pi on
    the hemisphere about h; that joint density, (k.h)_+ / (4 pi^2), is symmetric
    in h and k, so k uniform and h | k cosine-weighted about k is the same
    density.  Drawing k first in the lab frame gives the stress integrands
    (~ k_i k_j) a lower effective dimension: at equal points the largest
    relative SE is 1.8x smaller than with h first in simple shear and with a
    mixed velocity gradient, 4x in dilatation, 2x with grad T (16 seeds each;
    benchmarks/rqmc_dimension_order.py with and without --h-first,
    docs/performance.md).
    Angles rather than cosines make every factor (sines included) a smooth
    function of u, and the frame (e_theta, e_phi) is smooth in (u1, u2): the only
    non-smoothness left is the unbounded speed tail as u0 -> 1.
    """
    g = _SQRT2 * _chi5_inv_fast(u[0])
    sh, ch = _sincospi(u[1])
    sph, cph = _sincospi(2.0 * u[2])
    st, ct = _sincospi(0.5 * u[3])
    spk, cpk = _sincospi(2.0 * u[4])
    a = st * cpk
    b = st * spk
    wt = (6.0 / (g * g)) * (0.5 * math.pi * sh) * (math.pi * ct * st)
    k[0] = sh * cph
    k[1] = sh * sph
    k[2] = ch
    # e_theta = (ch cph, ch sph, -sh), e_phi = (-sph, cph, 0) of k
    h[0] = ct * k[0] + a * ch * cph - b * sph
    h[1] = ct * k[1] + a * ch * sph + b * cph
    h[2] = ct * k[2] - a * sh
    _pair_from_cube(u, 5, g, h, use_T, x1, x2)
    _symmetric_value(x1, x2, k, e, alpha, Lam, tau, iso, use_L, use_T, c1p, c2p, v)
    for i in range(NOUT):
        v[i] *= wt
    return math.pi * g * wt


@jit(inline=True)
def _point_value(u, e, alpha, Lam, tau, iso, use_L, use_T, frame, x1, x2, h, k, c1p, c2p, v):
    """Tilted-symmetric integrand at one point u of the unit cube (module docstring),
    into ``v``; leaves the pair and k in x1, x2, k and returns the point's share
    of the collision rate, pi g times its weight (as the MC kernels'
    :func:`granmc.integrals.samplers._count`)."""
    if frame == 2:
        return _point_value_spherical(u, e, alpha, Lam, tau, iso, use_L, use_T, x1, x2, h, k, c1p,
                                      c2p, v)
    n1 = _ndtri(u[0]); n2 = _ndtri(u[1]); n3 = _ndtri(u[2])
    n4 = _ndtri(u[3]); n5 = _ndtri(u[4])
    r3 = math.sqrt(n1 * n1 + n2 * n2 + n3 * n3)
    h[0] = n1 / r3; h[1] = n2 / r3; h[2] = n3 / r3
    g = _SQRT2 * math.sqrt(r3 * r3 + n4 * n4 + n5 * n5)
    wt = 6.0 / (g * g)
    _pair_from_cube(u, 5, g, h, use_T, x1, x2)
    j = 8 if use_T else 5
    if frame == 0:
        _cosine_direction(u[j], u[j + 1], h, k)
    else:
        _axis_direction(u[j], u[j + 1], h, k)
    _symmetric_value(x1, x2, k, e, alpha, Lam, tau, iso, use_L, use_T, c1p, c2p, v)
    for i in range(NOUT):
        v[i] *= wt
    return math.pi * g * wt


@jit(inline=True)
def _add_point(u, e, alpha, Lam, tau, iso, use_L, use_T, frame, count, has_L, has_T,
               x1, x2, h, k, c1p, c2p, v, acc, negs):
    """Add the integrand at u to ``acc`` and, with ``count``, its
    collision-rate-weighted tally of negative W of the whole model (``has_L``,
    ``has_T``) to ``negs`` (:func:`granmc.integrals.samplers._count`).  Every
    point is tallied: W is ~15 flops next to a point's ~400 ns."""
    rate = _point_value(u, e, alpha, Lam, tau, iso, use_L, use_T, frame, x1, x2, h, k, c1p, c2p, v)
    for c in range(NOUT):
        acc[c] += v[c]
    if count:
        _count(rate, weight_38_kernel(x1, x2, k, Lam, tau, alpha, has_L, has_T), negs)


@jit
def _sum_array_block(pts, i0, i1, e, alpha, Lam, tau, iso, use_L, use_T, frame, count, has_L,
                     has_T, out):
    """Sums of the integrand over rows i0..i1-1 of ``pts`` into ``out[:NOUT]``
    and, with ``count``, the negative-weight tally into ``out[NOUT:]`` (not
    inlined: one block is one task of granmc._numba.parallel_for)."""
    x1 = np.empty(3); x2 = np.empty(3); h = np.empty(3); k = np.empty(3)
    c1p = np.empty(3); c2p = np.empty(3); v = np.empty(NOUT)
    acc = np.zeros(NOUT)
    negs = np.zeros(2)
    for i in range(i0, i1):
        _add_point(pts[i], e, alpha, Lam, tau, iso, use_L, use_T, frame, count, has_L, has_T,
                   x1, x2, h, k, c1p, c2p, v, acc, negs)
    out[:NOUT] = acc
    out[NOUT:] = negs


def _sum_array(pts, e, alpha, Lam, tau, iso, use_L, use_T, frame, count, has_L, has_T, sums):
    """Per-block sums (and tallies) of the integrand over the rows of ``pts``
    (n, d) (uniforms), the blocks in parallel (:func:`granmc._numba.parallel_for`)."""
    n = pts.shape[0]

    def block(b):
        _sum_array_block(pts, b * BLOCK, min(n, (b + 1) * BLOCK), e, alpha, Lam, tau, iso, use_L,
                         use_T, frame, count, has_L, has_T, sums[b])

    parallel_for(block, sums.shape[0])


@jit
def _ctz(i):
    """Number of trailing zero bits of i > 0."""
    c = 0
    while (i & 1) == 0:
        i >>= 1
        c += 1
    return c


@jit
def _sobol_block_start(sv, shift, i0, q):
    """Sobol' integers of point i0 in scipy's Gray-code order: shift XOR the
    direction numbers of the set bits of gray(i0) = i0 ^ (i0 >> 1)."""
    d = sv.shape[0]
    for j in range(d):
        q[j] = shift[j]
    gi = i0 ^ (i0 >> 1)
    b = 0
    while gi > 0:
        if gi & 1:
            for j in range(d):
                q[j] ^= sv[j, b]
        gi >>= 1
        b += 1


@jit
def _fill_points(sv, shift, n, out):
    """Points 0..n-1 of the scrambled Sobol' sequence, cell-centred (for tests)."""
    d = sv.shape[0]
    q = np.empty(d, dtype=np.int64)
    _sobol_block_start(sv, shift, 0, q)
    for i in range(n):
        for j in range(d):
            out[i, j] = (q[j] + 0.5) * _SCALE
        if i + 1 < n:
            c = _ctz(i + 1)
            for j in range(d):
                q[j] ^= sv[j, c]


@jit
def _sum_sobol_block(sv, shift, i0, i1, e, alpha, Lam, tau, iso, use_L, use_T, frame, count,
                     has_L, has_T, out):
    """Sums of the integrand over points i0..i1-1 of one scrambled Sobol'
    sequence (direction numbers sv, shift), generated on the fly, into
    ``out[:NOUT]``; with ``count``, the negative-weight tally into ``out[NOUT:]``
    (:func:`_add_point`)."""
    d = sv.shape[0]
    x1 = np.empty(3); x2 = np.empty(3); h = np.empty(3); k = np.empty(3)
    c1p = np.empty(3); c2p = np.empty(3); v = np.empty(NOUT)
    q = np.empty(d, dtype=np.int64)
    u = np.empty(d)
    acc = np.zeros(NOUT)
    negs = np.zeros(2)
    _sobol_block_start(sv, shift, i0, q)
    for i in range(i0, i1):
        for j in range(d):
            u[j] = (q[j] + 0.5) * _SCALE
        _add_point(u, e, alpha, Lam, tau, iso, use_L, use_T, frame, count, has_L, has_T,
                   x1, x2, h, k, c1p, c2p, v, acc, negs)
        if i + 1 < i1:
            cz = _ctz(i + 1)
            for j in range(d):
                q[j] ^= sv[j, cz]
    out[:NOUT] = acc
    out[NOUT:] = negs


@jit
def _sum_sobol_tasks(sv3, shift2, start, n, t0, t1, e, alpha, Lam, tau, iso, use_L, use_T, frame,
                     count, has_L, has_T, sums3):
    """Tasks t0..t1-1 of :func:`_sum_sobol_all`, serially: task t is block
    b = t mod nb of scrambling r = t // nb."""
    nb = sums3.shape[1]
    for t in range(t0, t1):
        r = t // nb
        b = t - r * nb
        i0 = start + b * BLOCK
        _sum_sobol_block(sv3[r], shift2[r], i0, min(n, i0 + BLOCK), e, alpha, Lam, tau, iso,
                         use_L, use_T, frame, count, has_L, has_T, sums3[r, b])


def _sum_sobol_all(sv3, shift2, start, n, e, alpha, Lam, tau, iso, use_L, use_T, frame, count,
                   has_L, has_T, sums3):
    """Per-block sums (and tallies, :func:`_sum_sobol_block`) over points
    start..n-1 of every scrambling r (sv3[r], shift2[r] -> sums3[r]): the
    (scrambling, block) pairs are one task list, cut into 4 contiguous pieces
    per thread (:func:`granmc._numba.parallel_for`), so that small extensions,
    with few blocks per scrambling, still fill every thread.  Every block is
    summed on its own, so the sums do not depend on the thread count."""
    ntask = sums3.shape[0] * sums3.shape[1]
    npiece = min(ntask, 4 * get_threads())
    cuts = [ntask * i // npiece for i in range(npiece + 1)]

    def piece(i):
        _sum_sobol_tasks(sv3, shift2, start, n, cuts[i], cuts[i + 1], e, alpha, Lam, tau, iso,
                         use_L, use_T, frame, count, has_L, has_T, sums3)

    parallel_for(piece, npiece)


# ---------------------------------------------------------------- driver
def rqmc_dimension(use_T: bool, frame: str = "spherical") -> int:
    """Dimension of the unit cube: 5 ("spherical") or 7, plus 3 with the
    temperature-gradient term."""
    return (5 if frame == "spherical" else 7) + (3 if use_T else 0)


def _child(seed: int, r: int) -> np.random.SeedSequence:
    """A fresh copy of ``SeedSequence(seed).spawn(r + 1)[r]``."""
    return np.random.SeedSequence(seed, spawn_key=(r,))


def _sobol(d: int, seed: int, r: int):
    """The scrambled Sobol' engine of scrambling ``r`` of ``seed``."""
    from scipy.stats import qmc as _qmc   # ~1 s to import: only for this slow path
    sob = _qmc.Sobol(d, scramble=True, rng=_child(seed, r))
    if sob.bits != BITS:  # pragma: no cover - scipy's default has been 30 since 1.7
        raise RuntimeError(f"scipy Sobol' uses {sob.bits} bits, granmc.integrals.qmc assumes {BITS}")
    return sob


def _tables(sob):
    sv = np.ascontiguousarray(sob._sv, dtype=np.int64)
    shift = np.ascontiguousarray(sob._shift, dtype=np.int64)
    return sv, shift


def _joe_kuo(d: int) -> np.ndarray:
    """scipy's unscrambled Sobol' direction numbers ``Sobol(d, scramble=False)._sv``
    (int64, (d, BITS)), built as scipy's ``_sobol.initialize_v`` does from the
    Joe & Kuo (2008) table it ships (``scipy/stats/_sobol_direction_numbers.npz``)
    -- read directly, because importing ``scipy.stats`` costs ~1 s, ten times an
    rqmc run to 1e-3.  ``tests/test_startup.py`` checks equality with scipy."""
    import importlib.util
    import os
    spec = importlib.util.find_spec("scipy")
    path = os.path.join(os.path.dirname(spec.origin), "stats", "_sobol_direction_numbers.npz")
    with np.load(path) as tab:
        poly, vinit = tab["poly"][:d], tab["vinit"][:d]
    v = np.zeros((d, BITS), dtype=np.int64)
    v[0, :] = 1
    for j in range(1, d):
        p = int(poly[j])
        m = p.bit_length() - 1
        v[j, :m] = vinit[j, :m]
        for i in range(m, BITS):
            newv = int(v[j, i - m])
            pow2 = 1
            for k in range(m):
                pow2 <<= 1
                if (p >> (m - 1 - k)) & 1:
                    newv ^= pow2 * int(v[j, i - k - 1])
            v[j, i] = newv
    return v << (BITS - 1 - np.arange(BITS, dtype=np.int64))[None, :]


@functools.lru_cache(maxsize=None)
def _direction_bits(d: int) -> np.ndarray:
    """The unscrambled direction numbers of scipy's Sobol' engine in dimension d
    (Joe & Kuo), as bits: ``out[j, p, c]`` is bit p (most significant first) of
    column c of dimension j, as float64 for the GF(2) products below (exact:
    the sums are at most 30).  Read-only; cached, as scipy builds them anew for
    every engine."""
    sv = _joe_kuo(d)
    bits = ((sv[:, None, :] >> (BITS - 1 - np.arange(BITS))[None, :, None]) & 1).astype(float)
    bits.setflags(write=False)
    return bits


_POW = (np.int64(1) << (BITS - 1 - np.arange(BITS))).astype(np.int64)   # MSB-first place values
_POW_LSB = np.int64(1) << np.arange(BITS, dtype=np.int64)


def _scrambled_tables_all(d: int, seed: int, n_scramble: int):
    """(sv3, shift2) of scramblings 0..n_scramble-1 of ``seed``: the numbers of
    :func:`_tables` (``_sobol(d, seed, r)``) without building the scipy engines,
    which cost ~1.4 ms each, mostly Python overhead.

    The same construction as scipy's LMS + digital shift (Owen 2003): engine r
    draws from ``Generator(PCG64(child))``, ``child`` the first spawn of the
    seed sequence it is given (``SeedSequence(seed, spawn_key=(r, 0))``), first
    the shift bits (d x 30, least significant first), then d random 30 x 30
    lower-triangular bit matrices M (unit diagonal); each direction number's bit
    vector (most significant first) becomes M v over GF(2).
    ``tests/test_qmc.py`` checks bit-equality with scipy.
    """
    shift_bits = np.empty((n_scramble, d, BITS), dtype=np.uint32)
    ltm = np.empty((n_scramble, d, BITS, BITS), dtype=np.uint32)
    for r in range(n_scramble):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(r, 0))))
        shift_bits[r] = rng.integers(2, size=(d, BITS), dtype=np.uint32)
        ltm[r] = rng.integers(2, size=(d, BITS, BITS), dtype=np.uint32)
    m = np.tril(ltm).astype(float)                                # stacked: tril of the last two axes
    m[:, :, np.arange(BITS), np.arange(BITS)] = 1.0
    w = (m @ _direction_bits(d)).astype(np.int64) & 1            # (n, d, p, c), bits of M v
    sv3 = np.einsum("rjpc,p->rjc", w, _POW)
    shifts = shift_bits.astype(np.int64) @ _POW_LSB
    return np.ascontiguousarray(sv3), np.ascontiguousarray(shifts)


def _scrambled_tables(d: int, seed: int, r: int):
    """(sv, shift) of scrambling r alone (:func:`_scrambled_tables_all`)."""
    sv3, shifts = _scrambled_tables_all(d, seed, r + 1)
    return sv3[r].copy(), shifts[r].copy()


def sobol_points(d: int, m: int, seed: int, r: int = 0) -> np.ndarray:
    """The 2**m cell-centred points the kernel uses for scrambling r (tests)."""
    sv, shift = _scrambled_tables(d, seed, r)
    out = np.empty((1 << m, d))
    _fill_points(sv, shift, 1 << m, out)
    return out


def rqmc_integrals(model: PairModel, *, m: int, n_scramble: int, seed: int, iso: bool = True,
                   use_L: bool | None = None, use_T: bool | None = None, frame: str = "spherical",
                   in_kernel_points: bool = True):
    """RQMC estimate of the reduced integrals of the tilted symmetric sampler.

    Parameters
    ----------
    model : PairModel
        Linear pair model (38) (:func:`granmc.theory.f2.pair_model`).
    m : int
        log2 of the points per scrambling, in [M_MIN, M_MAX] = [4, 26].
    n_scramble : int
        Independent scramblings (>= 2), for the standard error.
    seed : int
        Non-negative; scrambling r uses ``SeedSequence(seed, spawn_key=(r,))``
        (= ``SeedSequence(seed).spawn(n_scramble)[r]``).
    iso, use_L, use_T : bool
        Parts of W kept (as :func:`granmc.integrals.samplers.run_chunks`); ``use_L`` /
        ``use_T`` default to whether the model has that gradient.
    frame : {"spherical", "axis", "duff"}
        Parametrisation: ``"spherical"`` (default) is the smooth 5-dimensional
        map of :func:`_point_value_spherical`; ``"axis"`` and ``"duff"`` are the
        7-dimensional normal-variate maps with the two frames of the module
        docstring.
    in_kernel_points : bool
        Generate the Sobol' points inside the kernel (default) or take them from
        ``Sobol.random_base2`` (same points, slower; for tests and timing).

    Returns
    -------
    mean, stderr : (10,) ndarray
        Reduced integrals in :data:`granmc.results.OUTPUT_NAMES` order (multiply by
        ``model.scale_P`` / ``scale_q`` / ``scale_gamma`` for physical units), and
        std over scramblings (ddof=1) / sqrt(n_scramble).
    n_points : int
        Integrand evaluations, ``n_scramble * 2**m``.
    """
    m = check_int("m", m, M_MIN, M_MAX)
    run = RQMCRun(model, n_scramble=n_scramble, seed=seed, iso=iso, use_L=use_L, use_T=use_T,
                  frame=frame, in_kernel_points=in_kernel_points)
    run.extend(m)
    mean, stderr = run.result()
    return mean, stderr, run.points


class RQMCRun:
    """A randomized QMC run that can be extended: the first 2**m points of a
    scrambled Sobol' sequence are a (t, m, d)-net for every m, so going from
    2**m to 2**m' points per scrambling only evaluates the new ones.

    Parameters are those of :func:`rqmc_integrals`.  ``extend(m)`` grows every
    scrambling to 2**m points; ``result()`` gives (mean, stderr) of the reduced
    integrals; ``points`` counts the evaluations; ``negative_tally`` is the
    collision-rate-weighted tally (negative-weight part, all) of W of the whole
    model over every point, or ``None`` where the points lack a variable W
    needs (grad T present but its term not run: no xibar).  The same seed and
    the same sequence of ``extend`` calls give identical numbers for any thread
    count.
    """

    def __init__(self, model: PairModel, *, n_scramble: int, seed: int, iso: bool = True,
                 use_L: bool | None = None, use_T: bool | None = None, frame: str = "spherical",
                 in_kernel_points: bool = True):
        if not isinstance(model, PairModel):
            raise TypeError("model must be a granmc.theory.f2.PairModel")
        if model.kind != "linear":
            raise InputError(f"rqmc_integrals needs the linear pair model (38), got f2={model.kind!r}")
        self.n_scramble = check_int("n_scramble", n_scramble, 2)
        self.seed = check_int("seed", seed, 0)
        if frame not in FRAMES:
            raise InputError(f"frame must be one of {tuple(FRAMES)}, got {frame!r}")
        if use_L is None:
            use_L = model.has_velocity_gradient
        if use_T is None:
            use_T = model.has_temperature_gradient
        iso, use_L, use_T = bool(iso), bool(use_L), bool(use_T)
        self.d = rqmc_dimension(use_T, frame)
        self.in_kernel_points = bool(in_kernel_points)
        has_L, has_T = bool(model.has_velocity_gradient), bool(model.has_temperature_gradient)
        self._count = not (has_T and not use_T)
        self._args = (float(model.e), float(model.alpha), np.ascontiguousarray(model.Lam, dtype=float),
                      np.ascontiguousarray(model.tau, dtype=float), iso, use_L, use_T, FRAMES[frame],
                      self._count, has_L, has_T)
        # variable j of the map reads Sobol' coordinate self._dims[j] (the
        # identity with the grad-T term, see SPHERICAL_DIMS)
        self._dims = np.array(SPHERICAL_DIMS if (frame == "spherical" and self.d == 5)
                              else range(self.d))
        if self.in_kernel_points:
            sv3, shift2 = _scrambled_tables_all(self.d, self.seed, self.n_scramble)
            self._sv3 = np.ascontiguousarray(sv3[:, self._dims, :])
            self._shift2 = np.ascontiguousarray(shift2[:, self._dims])
        else:
            self._engines = [_sobol(self.d, self.seed, r) for r in range(self.n_scramble)]
        self.n = 0                                   # points per scrambling so far
        self._sums = np.zeros((self.n_scramble, NOUT))
        self._negs = np.zeros(2)

    @property
    def points(self) -> int:
        return self.n_scramble * self.n

    @property
    def negative_tally(self) -> np.ndarray | None:
        return self._negs.copy() if self._count else None

    def extend(self, m: int, tick=None) -> None:
        """Grow every scrambling to 2**m points.  The kernel runs in pieces of
        about :data:`GROUP_POINTS` points that return to Python in between (so
        Ctrl-C stops it within about a second); ``tick(points)`` is called after
        each piece.  The pieces are whole blocks, summed in the same order
        as in one call: the numbers do not depend on the piece size."""
        m = check_int("m", m, M_MIN, M_MAX)
        n = 1 << m
        if n <= self.n:
            return
        nb = -(-(n - self.n) // BLOCK)
        if self.in_kernel_points:
            sums3 = np.empty((self.n_scramble, nb, NOUT + 2))
            step = max(1, GROUP_POINTS // (self.n_scramble * BLOCK))
            for b0 in range(0, nb, step):
                b1 = min(nb, b0 + step)
                part = np.empty((self.n_scramble, b1 - b0, NOUT + 2))
                lo, hi = self.n + b0 * BLOCK, min(n, self.n + b1 * BLOCK)
                _sum_sobol_all(self._sv3, self._shift2, lo, hi, *self._args, part)
                sums3[:, b0:b1] = part
                if tick is not None:
                    tick(self.n_scramble * (hi - lo))
        for r in range(self.n_scramble):
            if self.in_kernel_points:
                sums = sums3[r]
            else:
                sums = np.empty((nb, NOUT + 2))
                pts = np.ascontiguousarray(self._engines[r].random(n - self.n)[:, self._dims]
                                           + 0.5 * _SCALE)
                _sum_array(pts, *self._args, sums)
                if tick is not None:
                    tick(n - self.n)
            for b in range(nb):                      # fixed order: thread-count independent
                self._sums[r] += sums[b, :NOUT]
                self._negs += sums[b, NOUT:]
        self.n = n

    def result(self):
        est = self._sums / self.n
        return est.mean(axis=0), est.std(axis=0, ddof=1) / math.sqrt(self.n_scramble)
