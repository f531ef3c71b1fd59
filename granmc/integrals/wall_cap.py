"""Where on the wall spheres the flow centres touch: the density at contact over the
exposed cap, by band of n_z and by side, and the one-collision wall integrals with
that density instead of a uniform one.

The one-collision bumpy wall (:mod:`granmc.integrals.wall`) puts the same density
of flow centres at contact, n_c, on every exposed cap point.  A dense fluid does
not: its centres pack into the hollows, where the cap's normal is tilted
(:mod:`granmc.integrals.wall_layer`), and a sliding layer piles up on the
upstream faces.  This module measures the density at contact over the cap in
one set of cells, so that the equilibrium theory, the hard-sphere Monte Carlo
(:func:`granmc.integrals.wall_layer_mc.layer_mc`) and the shear cell
(:mod:`granmc.dem.cell.layer`) report the same thing, and it weights the wall
integrals by it.

Cells.  A flow centre at r, with r_j the nearest wall centre (nearest in the plane:
all wall centres lie in it), has the normal n = (r - r_j)/|r - r_j| and the gap
|r - r_j| - d.  The contact shell is the gap range [0, ``CAP_SHELL``), the first
gap bin of :data:`~granmc.integrals.wall_layer.GAP_EDGES`.  Its centres are
binned by n_z in ``CAP_BANDS`` bands of equal shell volume from the cap's rim, ``geom.nz_min``
(no centre of the shell lies lower: n_z = sqrt(1 - rho^2/|r - r_j|^2) with
rho <= the covering radius and |r - r_j| >= d), to 1, and by side: upstream
(n_x < 0, the faces the slipping flow runs into; the slip u_s = u_flow - u_wall
is along +x) or downstream.  Cell index ``side * CAP_BANDS + band``.

The density of a cell is its count over its volume, the part of the shell whose
normal lies in the cell (:func:`cap_shell_volumes`: exact in the height at each
in-plane point, the in-plane midpoint rule of ``shell_volumes``).  The *profile*
is the cells' densities over the whole shell's: 1 everywhere for a uniform
density.  A shell of 0.025 sigma stands for contact; the profile's change across
it is the one approximation.

Weighted integrals.  With the profile w(n) (piecewise constant over the cells,
normalised to area mean 1 over the exposed cap, so that n_c stays the cap's mean
density at contact), the one-collision integrals become (1/A) int_cap w(n) ...
dS (:func:`weighted_reduced_integrals`).  The wall friction coefficient
|tau_x|/tau_z = |S_x|/S_z depends on the profile and s_hat only, not on n_c.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .._numba import jit
from ..errors import InputError
from ..theory.state import check_int
from .wall import WallGeometry, approach_moment, cap_nodes
from .wall_layer import GAP_EDGES, excluded_overlap, lattice_basis, nearest_site_offset

__all__ = ["CAP_BANDS", "CAP_SHELL", "CAP_CELLS", "cap_band_edges", "cap_cell",
           "cap_shell_volumes", "cap_profile_first_order", "weighted_reduced_integrals", "friction_coefficient"]

#: bands of n_z between the cap's rim and its top
CAP_BANDS = 6
#: the contact shell's thickness (the first gap bin)
CAP_SHELL = float(GAP_EDGES[1])
#: cells: upstream bands, then downstream bands
CAP_CELLS = 2 * CAP_BANDS
# the resolution of the equal-volume band edges (n_z steps, in-plane columns)
_EDGE_RESOLUTION = 400
_EDGE_COLUMNS = 200


def cap_band_edges(geom: WallGeometry) -> np.ndarray:
    """The CAP_BANDS + 1 band edges of n_z, from ``geom.nz_min`` to 1, each band
    holding an equal share of the contact shell's volume (so that every cell is
    sampled alike; equal steps in n_z left the rim band 0.5 % of the shell)."""
    return _band_edges(geom).copy()


@lru_cache(maxsize=64)
def _band_edges(geom: WallGeometry) -> np.ndarray:
    fine = np.linspace(geom.nz_min, 1.0, _EDGE_RESOLUTION + 1)
    _, _, rho2 = _columns(geom, _EDGE_COLUMNS)
    cum = _shell_volume_below(geom, rho2, CAP_SHELL, fine)
    edges = np.interp(np.linspace(0.0, cum[-1], CAP_BANDS + 1), cum, fine)
    edges[0], edges[-1] = geom.nz_min, 1.0
    edges.setflags(write=False)
    return edges


def cap_cell(offset, h, edges) -> np.ndarray:
    """The cap cell of centres at in-plane ``offset`` (n, 2) from their nearest
    site and height h: ``side * CAP_BANDS + band`` (module docstring)."""
    offset = np.atleast_2d(np.asarray(offset, float))
    h = np.asarray(h, float)
    nz = h / np.sqrt(offset[:, 0] ** 2 + offset[:, 1] ** 2 + h * h)
    band = np.clip(np.searchsorted(edges, nz, side="right") - 1, 0, CAP_BANDS - 1)
    return np.where(offset[:, 0] < 0.0, 0, CAP_BANDS) + band


@jit(inline=True)
def _cap_cell_one(r2, ox, h, edges):
    """:func:`cap_cell` of one centre at height h whose nearest site is r2 (squared)
    away in the plane, ox along x (the Monte Carlo's kernel, from
    :func:`~granmc.integrals.wall_layer._nearest_offset`)."""
    nz = h / math.sqrt(r2 + h * h)
    nb = edges.size - 1
    band = nb - 1
    for k in range(nb):
        if nz < edges[k + 1]:
            band = k
            break
    return band if ox < 0.0 else nb + band


def _columns(geom: WallGeometry, columns: int):
    g = (np.arange(columns) + 0.5) / columns
    fa, fb = np.meshgrid(g, g, indexing="ij")
    f = np.column_stack([fa.ravel(), fb.ravel()])
    off = nearest_site_offset(f, geom.spacing, geom.lattice)
    return f, off, off[:, 0] ** 2 + off[:, 1] ** 2


def _shell_volume_below(geom: WallGeometry, rho2, shell: float, c):
    """Per n_z level c (increasing, from ``geom.nz_min`` to 1): the shell's height
    summed over the in-plane points ``rho2`` where its normal has n_z < c, the
    cumulative volume of :func:`_cell_intervals`' bands with edges c.

    At a point the normal's n_z is below c under the height t(c) rho, t = c/sqrt(1 - c^2),
    so its share is clip(t rho, h0, h1) - h0: zero until t = h0/rho, t rho - h0
    until t = h1/rho, h1 - h0 after.  Summed by prefix sums over the points sorted
    by the two thresholds, O(m log m) for m points instead of one pass over them per
    level (the same sums, rounded otherwise: to 1e-12 of the shell's volume)."""
    d = geom.d
    h0 = np.sqrt(np.maximum(d * d - rho2, 0.0))
    h1 = np.sqrt(np.maximum((d + shell) ** 2 - rho2, 0.0))
    rho = np.sqrt(rho2)
    live = h1 > h0
    h0, h1, rho = h0[live], h1[live], rho[live]
    with np.errstate(divide="ignore"):
        t0, t1 = h0 / rho, h1 / rho           # rho = 0: the whole column lies in the top band
    c = np.asarray(c, float)
    inner = c[1:-1]
    t = inner / np.sqrt(1.0 - inner * inner)

    def prefix(thresholds, *values):
        o = np.argsort(thresholds, kind="stable")
        k = np.searchsorted(thresholds[o], t, side="right")
        return [np.concatenate([[0.0], np.cumsum(v[o])])[k] for v in values]
    r0, a0 = prefix(t0, rho, h0)
    r1, a1, full = prefix(t1, rho, h0, h1 - h0)
    below = t * (r0 - r1) - (a0 - a1) + full
    return np.concatenate([[0.0], below, [float(np.sum(h1 - h0))]])


def _cell_intervals(geom: WallGeometry, rho2, shell: float, edges):
    """Per cap band and in-plane point: the height interval [lo, hi) of the shell
    whose normal lies in the band (n_z = c at height c rho/sqrt(1 - c^2))."""
    d = geom.d
    h0 = np.sqrt(np.maximum(d * d - rho2, 0.0))
    h1 = np.sqrt(np.maximum((d + shell) ** 2 - rho2, 0.0))
    rho = np.sqrt(rho2)
    lo, hi = [], []
    nb = len(edges) - 1
    for k in range(nb):
        # the rim band takes everything below its top edge, the top band everything above
        a = 0.0 if k == 0 else edges[k] * rho / math.sqrt(1.0 - edges[k] ** 2)
        b = np.inf if k == nb - 1 else edges[k + 1] * rho / math.sqrt(1.0 - edges[k + 1] ** 2)
        lo.append(np.maximum(h0, a))
        hi.append(np.minimum(h1, b))
    return np.array(lo), np.array(hi)


def _by_cell(x, off):
    """(CAP_CELLS,): the per-band, per-column ``x`` summed over each side's columns."""
    up = off[:, 0] < 0.0
    return np.concatenate([x[:, up].sum(1), x[:, ~up].sum(1)])


def cap_shell_volumes(geom: WallGeometry, *, columns: int = 400, shell: float = CAP_SHELL) -> np.ndarray:
    """(CAP_CELLS,): the volume per unit wall area of the contact shell's part in
    each cap cell (module docstring).  Their sum is the first gap bin's
    :func:`granmc.dem.cell.layer.shell_volumes`."""
    columns = check_int("columns", columns, 4, 4000)
    _, off, rho2 = _columns(geom, columns)
    lo, hi = _cell_intervals(geom, rho2, shell, cap_band_edges(geom))
    return _by_cell(np.maximum(hi - lo, 0.0), off) / len(rho2)


def cap_profile_first_order(geom: WallGeometry, n_b: float, *, columns: int = 64, heights: int = 3,
                            radial: int = 16, angular: int = 48) -> np.ndarray:
    """(CAP_CELLS,): the first-order density n_b exp(n_b V(r))
    (:mod:`granmc.integrals.wall_layer`) averaged over each cap cell's shell, over
    its mean over the whole shell (the profile; 1 everywhere at n_b = 0).
    Symmetric in the side at equilibrium."""
    if not (0.0 <= n_b < 6.0 / math.pi):
        raise InputError(f"n_b must be in [0, {6.0 / math.pi:.4g}), got {n_b!r}")
    f, off, rho2 = _columns(geom, columns)
    B = lattice_basis(geom.spacing, geom.lattice)
    xy = f @ B.T
    lo, hi = _cell_intervals(geom, rho2, CAP_SHELL, cap_band_edges(geom))
    length = np.maximum(hi - lo, 0.0)
    x, wx = np.polynomial.legendre.leggauss(heights)
    H = lo[..., None] + length[..., None] * 0.5 * (x + 1.0)   # (bands, columns, heights)
    W = length[..., None] * 0.5 * wx
    pts = np.column_stack([np.broadcast_to(xy[None, :, None, 0], H.shape).ravel(),
                           np.broadcast_to(xy[None, :, None, 1], H.shape).ravel(), H.ravel()])
    live = W.ravel() > 0
    dens = np.zeros(len(pts))
    dens[live] = np.exp(n_b * excluded_overlap(geom, pts[live], radial=radial, angular=angular))
    m = _by_cell(np.sum(dens.reshape(H.shape) * W, axis=2), off)
    v = _by_cell(length, off)
    return (m / v) / (m.sum() / v.sum())


def _node_weights(geom: WallGeometry, profile, order: int):
    """The cap's nodes (n_x, n_y, n_z, w) and the profile at each node, normalised
    to area mean 1 over the cap."""
    profile = np.asarray(profile, float)
    if profile.shape != (CAP_CELLS,) or not np.all(np.isfinite(profile)) or np.any(profile < 0):
        raise InputError(f"profile must be {CAP_CELLS} finite non-negative cell densities, got {profile!r}")
    nx, ny, nz, w = cap_nodes(geom, order)
    p = profile[cap_cell(np.column_stack([nx, ny]), nz, cap_band_edges(geom))]
    mean = float(w @ p) / float(w.sum())
    if mean <= 0:
        raise InputError("profile is zero over the whole cap")
    return nx, ny, nz, w, p / mean


def _check_covariance(covariance):
    if covariance is None:
        return None
    c = np.asarray(covariance, float)
    if c.shape != (4,) or not np.all(np.isfinite(c)):
        raise InputError(f"covariance must be 4 finite numbers (xx, yy, zz, xz over T), got {covariance!r}")
    M = np.array([[c[0], 0.0, c[3]], [0.0, c[1], 0.0], [c[3], 0.0, c[2]]])
    if np.min(np.linalg.eigvalsh(M)) <= 0:
        raise InputError(f"covariance must be positive definite, got {covariance!r}")
    return c


def weighted_reduced_integrals(geom: WallGeometry, slip_hat: float, profile, order: int = 96,
                               covariance=None) -> dict:
    """The one-collision integrals of :func:`granmc.integrals.wall.reduced_integrals`
    (``Sx``, ``Sz``, ``D``, ``R``) with the density at contact w(n) n_c over the
    cap, w the cell ``profile`` (module docstring); ``error``: the change of
    each at half the ``order`` (the profile's steps cost the quadrature its
    spectral convergence).  A profile of ones gives the unweighted integrals.

    ``covariance``: the velocities a Gaussian about the slip with this
    covariance over T, (xx, yy, zz, xz) (the kinetic stress's anisotropy, as
    Grad's Gaussian has it), instead of the Maxwellian's identity.  The approach
    speed b = -c.n is then normal with mean -s_hat n_x and variance
    sigma^2 = n.Sigma.n, and E[b^p; b > 0] = sigma^p J_p(-s_hat n_x / sigma)."""
    order = check_int("order", order, 4, 4096)
    cov = _check_covariance(covariance)

    def at(o):
        nx, ny, nz, w, p = _node_weights(geom, profile, o)
        m = -float(slip_hat) * nx
        if cov is None:
            sig = np.ones_like(m)
        else:
            sig = np.sqrt(cov[0] * nx * nx + cov[1] * ny * ny + cov[2] * nz * nz + 2.0 * cov[3] * nx * nz)
        j1, j2, j3 = (sig ** k * approach_moment(k, m / sig) for k in (1, 2, 3))
        wp = w * p
        return {"Sx": float(j2 @ (wp * nx)), "Sz": float(j2 @ (wp * nz)), "D": float(j3 @ wp),
                "R": float(j1 @ wp)}
    fine, coarse = at(order), at(max(order // 2, 2))
    fine["error"] = {k: abs(fine[k] - coarse[k]) for k in ("Sx", "Sz", "D", "R")}
    return fine


def friction_coefficient(geom: WallGeometry, slip_hat: float, profile=None, order: int = 96,
                         covariance=None) -> tuple:
    """``(|tau_x|/tau_z, error)``: the one-collision wall's friction coefficient at
    s_hat = u_s/sqrt(T) with the cap ``profile`` (uniform if None) and the
    velocity ``covariance`` over T (Maxwellian if None;
    :func:`weighted_reduced_integrals`)."""
    prof = np.ones(CAP_CELLS) if profile is None else profile
    r = weighted_reduced_integrals(geom, slip_hat, prof, order, covariance)
    mu = abs(r["Sx"]) / r["Sz"]
    err = mu * (r["error"]["Sx"] / max(abs(r["Sx"]), 1e-300) + r["error"]["Sz"] / r["Sz"])
    return mu, err
