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

The measured orders of the standard error and the per-point costs of the
maps are in docs/performance.md ("RQMC: measured orders and costs").

The special functions live in :mod:`granmc.integrals.special` and the
scrambled Sobol' construction in :mod:`granmc.integrals.sobol`.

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

import math

import numpy as np

from ..errors import InputError
from .._numba import get_threads, jit, parallel_for
from ..theory.f2 import PairModel, weight_38_kernel
from ..theory.state import check_int
from ..results import NOUT
from .samplers import _cosine_direction, _count, _set_pair, _symmetric_value
from .special import _chi5_inv_fast, _ndtri, _sincospi
from .sobol import _ctz, _scrambled_tables_all, _sobol, _sobol_block_start

__all__ = ["rqmc_integrals", "RQMCRun", "rqmc_dimension", "FRAMES", "BLOCK", "M_MIN", "M_MAX",
           "GROUP_POINTS"]

from .sobol import BITS  # noqa: E402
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
