"""Bumpy-wall collision integrals with the geometry complete: traced flights.

The one-collision integrals of :mod:`granmc.integrals.wall` let every exposed
cap point see the full Maxwellian from every direction.  Two things are
missing there: a flight aimed at a cap point from a direction that a
neighbouring wall sphere blocks (shadowing), and the second, third, ...
collision of a sphere that leaves one wall sphere towards another before it
escapes.  Here both are in, by following particles:

* a flow centre enters the wall region, the half space below the plane
  z = d = (1 + sigma_w)/2 that touches the tops of the contact spheres,
  from the half-space Maxwellian about the slip (flux-weighted: c_z < 0 with
  density |c_z| exp(-c_z^2/2), c_x - s_hat and c_y standard normal), at a
  point uniform over a lattice cell; the rate of entries per unit wall area
  is the half-space flux n sqrt(T/(2 pi)), i.e. PHI0 per n T^{1/2};
* it flies in a straight line to its first contact with the union of the
  contact spheres (the nearest entry over all wall spheres: shadowing is
  the geometry itself, nothing is modelled), collides by the
  immovable-partner rule c' = c + (1 + e_w) b n, and flies on, through every
  further collision, until it is above z = d moving up: it then leaves.

Between entry and exit the particle meets no other flow particle (molecular
chaos at the wall: the distribution entering the wall region is the
Maxwellian of the flow next to it, with density ``n`` at the plane z = d).
Everything per entering particle -- its total momentum change, its
fluctuation-energy change (1/2)(|C_out|^2 - |C_in|^2), C = c - s_hat x, the
dissipation sum (1 - e_w^2)/2 sum b_k^2 over its collisions, and its number
of collisions -- is one Monte Carlo sample; the same outputs of the first
collision alone are kept beside them.

Reduced outputs are those of :data:`granmc.integrals.wall.WALL_OUTPUTS`, per
unit density n of the incoming Maxwellian instead of the one-collision
model's n_c: tractions per n T, energies per n T^{3/2}, the collision rate
(every collision counted) per n T^{1/2}.

The first-collision term has an independent route, :func:`wall_visible_mc`:
the one-collision sampler (contact point on the cap, velocity from the
Maxwellian) with each sample kept only if the ray traced *backwards* from the
contact point reaches the plane z = d without meeting another contact sphere.
The two sample different variables (entry point and velocity against contact
point and velocity) and share only the ray-sphere routine.

Exact checks (tests/test_wall_traced.py): at e_w = 1 and no slip the flow is
in equilibrium and Liouville makes every cap point see the Maxwellian, so the
traced integrals equal the one-collision ones (tau_z = 1, rate = PHI0 M0,
energy flux identically zero); tau_y = 0 and tau_x odd in the slip by the
lattices' mirror symmetries; the flat-wall limit; Q = W - dissipation sample
by sample.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._numba import jit
from ..errors import ConvergenceError
from ..names import DEFAULT_SAMPLES
from ..theory.state import check_int
from .engine import ChunkedMC, Sampling
from .rng import _normal, _uniform, run_streams
from .wall import PHI0, WALL_OUTPUTS, WallGeometry, WallIntegrals, _check_common

__all__ = ["wall_traced_mc", "wall_visible_mc", "TracedWallIntegrals", "MAX_COLLISIONS",
           "FIRST_OUTPUTS"]

#: a flight with more wall collisions than this is not followed further: it is
#: tallied and the estimate refused (never met in the tests' geometries)
MAX_COLLISIONS = 10000
#: the first-collision outputs kept beside the traced ones
FIRST_OUTPUTS = ("tau_x", "tau_z", "dissipation", "energy_flux", "rate")
_SQ3H = 0.8660254037844386     # sqrt(3)/2
_NO_HIT = 1e300
_NOUT = 12                     # 7 traced (WALL_OUTPUTS order, slot 4 unused), 5 first
_NTALLY = 4                    # truncated chains, passages, start-inside events, collisions^2


@jit(inline=True)
def _centre(i, j, hexagonal, s):
    """Centre of wall sphere (i, j): (i s, j s) square; ((i + j/2) s, j s sqrt3/2) hexagonal."""
    if hexagonal:
        return (i + 0.5 * j) * s, j * s * _SQ3H
    return i * s, j * s


@jit
def _next_hit(px, py, pz, cx, cy, cz, skip_i, skip_j, hexagonal, s, d, t_end):
    """First entry of the ray p + c t (0 < t <= t_end) into a contact sphere of
    radius d about a wall centre other than (skip_i, skip_j).

    The horizontal track is cut into pieces of length s; a sphere entered
    during a piece has its centre within d + s of the piece's start, so the
    pieces are searched in order and the search stops at the first piece that
    holds the earliest entry found.  Returns (t, i, j, inside): t = _NO_HIT if
    none; ``inside`` counts spheres the start point lies inside (rounding at a
    seam), whose entry is ignored."""
    vh = math.sqrt(cx * cx + cy * cy)
    dt = s / vh if vh > 0.0 else _NO_HIT
    R = d + s
    c2 = cx * cx + cy * cy + cz * cz
    best, bi, bj = _NO_HIT, 0, 0
    inside = 0
    t0 = 0.0
    dy = s * _SQ3H if hexagonal else s
    while t0 < t_end:
        t1 = min(t0 + dt, t_end)
        x0 = px + cx * t0
        y0 = py + cy * t0
        j_lo = int(math.floor((y0 - R) / dy))
        j_hi = int(math.ceil((y0 + R) / dy))
        for j in range(j_lo, j_hi + 1):
            sh = 0.5 * j if hexagonal else 0.0
            i_lo = int(math.floor((x0 - R) / s - sh))
            i_hi = int(math.ceil((x0 + R) / s - sh))
            for i in range(i_lo, i_hi + 1):
                if i == skip_i and j == skip_j:
                    continue
                X, Y = _centre(i, j, hexagonal, s)
                rx, ry, rz = px - X, py - Y, pz
                B = rx * cx + ry * cy + rz * cz
                Cq = rx * rx + ry * ry + rz * rz - d * d
                disc = B * B - c2 * Cq
                if disc <= 0.0:
                    continue
                sq = math.sqrt(disc)
                t = (-B - sq) / c2
                if t <= 0.0:
                    if (-B + sq) / c2 > 0.0 and Cq < 0.0:
                        inside += 1
                    continue
                if t < best:
                    best, bi, bj = t, i, j
        if best <= t1:
            return best, bi, bj, inside
        t0 = t1
    return _NO_HIT, 0, 0, inside


@jit
def _chunk_traced(rng, nsamp, hexagonal, s, d, slip_hat, e_w, acc, acc2, tally):
    """``nsamp`` traced flights (module docstring); per sample the traced
    outputs (tau_x, tau_y, tau_z, dissipation, -, energy flux, rate) and the
    first collision's (tau_x, tau_z, dissipation, energy flux, rate), times the
    entry rate PHI0."""
    v = np.zeros(_NOUT)
    for _ in range(nsamp):
        u1 = _uniform(rng)
        u2 = _uniform(rng)
        if hexagonal:
            px, py = (u1 + 0.5 * u2) * s, u2 * s * _SQ3H
        else:
            px, py = u1 * s, u2 * s
        pz = d
        cx = slip_hat + _normal(rng)
        cy = _normal(rng)
        cz = -math.sqrt(-2.0 * math.log(1.0 - _uniform(rng)))     # flux-weighted, downward
        cx0, cy0, cz0 = cx, cy, cz
        si, sj = -(1 << 40), -(1 << 40)
        ncoll = 0
        b2sum = 0.0
        for i in range(_NOUT):
            v[i] = 0.0
        while True:
            if cz > 0.0:
                t_end = (d - pz) / cz          # above the caps, moving up: it leaves
            elif cz < 0.0:
                t_end = (pz + d) / (-cz)       # a covered plane is met before z = -d
            else:
                t_end = 1e6 * (d + s) / max(math.sqrt(cx * cx + cy * cy), 1e-300)
            t, hi, hj, ins = _next_hit(px, py, pz, cx, cy, cz, si, sj, hexagonal, s, d, t_end)
            tally[2] += ins
            if t >= _NO_HIT:
                if cz <= 0.0:
                    tally[1] += 1              # through the wall: the geometry admits passage
                break
            if ncoll >= MAX_COLLISIONS:
                tally[0] += 1
                break
            px += cx * t
            py += cy * t
            pz += cz * t
            X, Y = _centre(hi, hj, hexagonal, s)
            nx, ny, nz = (px - X) / d, (py - Y) / d, pz / d
            b = -(cx * nx + cy * ny + cz * nz)
            if b <= 0.0:                        # grazing to rounding: no impulse
                b = 0.0
            jmp = (1.0 + e_w) * b
            dcx, dcz = jmp * nx, jmp * nz
            if ncoll == 0:
                a0 = cx - slip_hat
                a1 = cx + dcx - slip_hat
                v[7] = dcx
                v[8] = dcz
                v[9] = 0.5 * (1.0 - e_w * e_w) * b * b
                # fluctuation energy change of this collision, literal
                v[10] = 0.5 * (a1 * a1 - a0 * a0 + (cy + jmp * ny) ** 2 - cy * cy
                               + (cz + dcz) ** 2 - cz * cz)
                v[11] = 1.0
            cx += dcx
            cy += jmp * ny
            cz += dcz
            b2sum += b * b
            ncoll += 1
            si, sj = hi, hj
        v[0] = cx - cx0
        v[1] = cy - cy0
        v[2] = cz - cz0
        v[3] = 0.5 * (1.0 - e_w * e_w) * b2sum
        a0 = cx0 - slip_hat
        a1 = cx - slip_hat
        v[5] = 0.5 * (a1 * a1 - a0 * a0 + cy * cy - cy0 * cy0 + cz * cz - cz0 * cz0)
        v[6] = ncoll
        tally[3] += ncoll * ncoll
        for i in range(_NOUT):
            x = PHI0 * v[i]
            acc[i] += x
            acc2[i] += x * x


@jit
def _chunk_visible(rng, nsamp, hexagonal, s, d, nz_lo, weight, slip_hat, e_w, acc, acc2, tally):
    """The one-collision sampler of :mod:`granmc.integrals.wall` (contact point
    uniform on the band n_z in [nz_lo, 1] of the hemisphere over the cell of
    sphere (0, 0), velocity from the Maxwellian about the slip), each
    impending sample kept only if the backward ray from the contact point
    reaches z = d without entering another contact sphere: the
    first-collision integrals (tau_x, tau_z, dissipation, energy flux, rate)."""
    half = 0.5 * s
    v = np.zeros(5)
    for _ in range(nsamp):
        for i in range(5):
            v[i] = 0.0
        nz = nz_lo + (1.0 - nz_lo) * _uniform(rng)
        ph = 2.0 * math.pi * _uniform(rng)
        st = math.sqrt(max(0.0, 1.0 - nz * nz))
        nx, ny = st * math.cos(ph), st * math.sin(ph)
        cx = slip_hat + _normal(rng)
        cy = _normal(rng)
        cz = _normal(rng)
        px, py = d * nx, d * ny
        if hexagonal:
            inc = (abs(px) <= half and abs(0.5 * px + _SQ3H * py) <= half
                   and abs(0.5 * px - _SQ3H * py) <= half)
        else:
            inc = abs(px) <= half and abs(py) <= half
        b = -(cx * nx + cy * ny + cz * nz)
        if inc and b > 0.0:
            pz = d * nz
            ok = True
            if -cz <= 0.0:
                ok = False                     # arrived moving up: it came from a collision
            else:
                t_end = (d - pz) / (-cz)
                t, _i, _j, ins = _next_hit(px, py, pz, -cx, -cy, -cz, 0, 0, hexagonal, s, d,
                                           t_end)
                tally[2] += ins
                ok = t >= _NO_HIT
            if ok:
                f = weight * b
                jmp = (1.0 + e_w) * b
                v[0] = f * jmp * nx
                v[1] = f * jmp * nz
                v[2] = f * 0.5 * (1.0 - e_w * e_w) * b * b
                a0 = cx - slip_hat
                a1 = cx + jmp * nx - slip_hat
                v[3] = f * 0.5 * (a1 * a1 - a0 * a0 + (cy + jmp * ny) ** 2 - cy * cy
                                  + (cz + jmp * nz) ** 2 - cz * cz)
                v[4] = f
        for i in range(5):
            acc[i] += v[i]
            acc2[i] += v[i] * v[i]


@dataclass(frozen=True, repr=False)
class TracedWallIntegrals(WallIntegrals):
    """:class:`~granmc.integrals.wall.WallIntegrals` of the traced flights,
    per unit density n of the incoming Maxwellian, with the first collision's
    outputs (:data:`FIRST_OUTPUTS`, ``first`` / ``first_stderr``) and the mean
    number of wall collisions per entering particle (``collisions_per_entry``,
    with its standard error)."""

    first: np.ndarray = None
    first_stderr: np.ndarray = None
    collisions_per_entry: float = 0.0
    collisions_per_entry_se: float = 0.0

    def first_collision(self, name: str) -> tuple[float, float]:
        k = FIRST_OUTPUTS.index(name)
        return float(self.first[k]), float(self.first_stderr[k])

    def _payload(self) -> dict:
        p = super()._payload()
        p["first_collision"] = {k: [float(a), float(b)] for k, a, b in
                                zip(FIRST_OUTPUTS, self.first, self.first_stderr)}
        p["collisions_per_entry"] = [self.collisions_per_entry, self.collisions_per_entry_se]
        return p


def _refuse(tally, what):
    if tally[1] > 0:
        raise ConvergenceError(f"{what}: {int(tally[1])} flight(s) passed through the wall "
                               "(the geometry check should have refused this spacing)",
                               reason="passage")
    if tally[0] > 0:
        raise ConvergenceError(f"{what}: {int(tally[0])} flight(s) exceeded {MAX_COLLISIONS} wall "
                               "collisions; the estimate would be biased", reason="max-collisions")


def wall_traced_mc(geom: WallGeometry, slip_hat: float, e_w: float, *,
                   samples: int = DEFAULT_SAMPLES, seed: int = 0,
                   threads: int | None = None) -> TracedWallIntegrals:
    """Traced-flight Monte Carlo of the bumpy wall (module docstring).

    Parameters
    ----------
    geom : WallGeometry
    slip_hat : float
        u_s / sqrt(T), the slip of the incoming Maxwellian over the wall.
    e_w : float
        Flow-wall restitution in (0, 1].
    samples : int
        Entering particles, >= 2.
    seed : int
        The one seed; chunk j draws from stream (seed, j): the numbers do not
        depend on ``threads``.
    threads : int, optional
        numba threads for this call.

    Returns
    -------
    TracedWallIntegrals
        Per unit density of the incoming Maxwellian.  ``energy_flux`` is the
        literal fluctuation-energy change of each particle, ``slip_work`` is
        -s_hat tau_x of the same samples, so Q = W - dissipation is a check.

    Raises
    ------
    ConvergenceError
        If a flight passes the wall or exceeds :data:`MAX_COLLISIONS`.
    """
    slip_hat, e_w = _check_common(slip_hat, e_w)
    samples = check_int("samples", samples, 2, accept_float=True)
    seed = check_int("seed", seed, 0, accept_float=True)
    args = (geom.lattice == "hexagonal", geom.spacing, geom.d, slip_hat, e_w)

    def kernel(states, counts):
        return run_streams(_chunk_traced, states, counts, args, (_NOUT, _NOUT, _NTALLY))

    acc = ChunkedMC(kernel, seed, 0, nout=_NOUT, ntally=_NTALLY)
    with Sampling(threads) as run:
        run.sample([acc], samples=samples)
    _refuse(acc.tally, "wall_traced_mc")
    mean, se = acc.mean_se()
    vals = np.array([mean[0], mean[1], mean[2], mean[3], -slip_hat * mean[0], mean[5], mean[6]])
    ses = np.array([se[0], se[1], se[2], se[3], abs(slip_hat) * se[0], se[5], se[6]])
    n = acc.n
    k_mean = mean[6] / PHI0
    k_var = max(acc.tally[3] / n - k_mean * k_mean, 0.0) * n / max(n - 1, 1)
    return TracedWallIntegrals(values=vals, stderr=ses, samples=samples, seconds=run.seconds,
                               method="traced", geometry=geom, slip_hat=slip_hat, e_w=e_w,
                               seed=seed, first=mean[7:12].copy(), first_stderr=se[7:12].copy(),
                               collisions_per_entry=float(k_mean),
                               collisions_per_entry_se=float(math.sqrt(k_var / n)))


def wall_visible_mc(geom: WallGeometry, slip_hat: float, e_w: float, *,
                    samples: int = DEFAULT_SAMPLES, seed: int = 0,
                    threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The first-collision integrals by the independent route: contact points on
    the caps, Maxwellian velocities, kept when the backward ray is unobstructed.

    Returns ``(values, stderr)`` in :data:`FIRST_OUTPUTS` order, per unit density
    of the incoming Maxwellian (they estimate ``TracedWallIntegrals.first``).
    """
    slip_hat, e_w = _check_common(slip_hat, e_w)
    samples = check_int("samples", samples, 2, accept_float=True)
    seed = check_int("seed", seed, 0, accept_float=True)
    nz_lo = max(0.0, geom.nz_min - 1e-12)
    weight = 2.0 * math.pi * geom.d ** 2 * (1.0 - nz_lo) / geom.cell_area
    args = (geom.lattice == "hexagonal", geom.spacing, geom.d, nz_lo, weight, slip_hat, e_w)

    def kernel(states, counts):
        return run_streams(_chunk_visible, states, counts, args, (5, 5, _NTALLY))

    acc = ChunkedMC(kernel, seed, 0, nout=5, ntally=_NTALLY)
    with Sampling(threads) as run:
        run.sample([acc], samples=samples)
    return acc.mean_se()


assert WALL_OUTPUTS[4] == "slip_work"     # slot 4 of the traced kernel is left for it
