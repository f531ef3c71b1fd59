"""The equilibrium structure of hard spheres next to a bumpy wall: the first layer's
density, registry over the hollows, sunk fraction and density at contact, from
excluded volume alone and from the first-order (second-virial) density.

Geometry (:class:`~granmc.integrals.wall.WallGeometry`): wall centres on the plane
h = 0 at the lattice sites, contact distance d = (1 + sigma_w)/2.  A flow centre
at in-plane distance rho from the nearest site can sit no lower than the floor
h_lo = sqrt(d^2 - rho^2) (the lattice's covering radius is below d, so the floor
is positive); the region below the floor, E, holds no flow centre.

Excluded volume alone.  A uniform density n_b of centres above the floor.

First-order density.  The cluster expansion of the density of hard spheres
(diameter 1) about a fixed hard body, in powers of the bulk number density n_b
(e.g. Hansen & McDonald, *Theory of Simple Liquids*, the density expansion of
the one-body density), is

    n(r) = n_b e(r) [1 + n_b int f(|r - r'|) (e(r') - 1) dr' + O(n_b^2)],

with e = 1 above the floor and 0 in E, and the Mayer function f = -1 for
|r - r'| < 1.  The integral is the volume V(r) of the unit ball about r that lies
in E: a centre with part of its exclusion sphere inside the wall has that much
less volume excluded by other spheres.  Exponentiated (it is exact to the same
order), n(r) = n_b exp(n_b V(r)).  Two exact checks of V: a flat wall (s -> 0)
gives the volume of the ball's cap below the plane, 2 pi/3 at contact, hence
the contact density n_b (1 + 2 pi n_b/3), the contact theorem to second order;
and, for any wall, the normal force balance of an equilibrium fluid, whose wall
traction is T times the density at contact weighted by n_z over the exposed
caps (the hard-body contact theorem) and equals the pressure
n_b T (1 + 2 pi n_b/3 + ...), needs (1/A) int_cap V n_z dS = 2 pi/3 on every
lattice (tests/test_wall_layer.py checks both).  At nu = 0.3 the first-order
contact density of a flat wall is 16 % below the contact theorem's
(exp(0.573 * 2 pi/3) = 3.32 against 1 + 4 nu g0 = 3.97, Carnahan-Starling): the
expansion is a low-density one.

The observables are those of the shear cell's analysis
(:mod:`granmc.dem.cell.layer`), with the same definitions (this module holds
them): the first layer is the centres below ``layer_top`` (default one
diameter above the lowest reachable height), "sunk" the centres below
``d - SUNK_DEPTH``, the registry R = <psi>/psi_hollow with psi the mean of
cos(G.r) over the shortest reciprocal vectors, the density by gap to the
nearest wall sphere in the bins of :data:`GAP_EDGES`, and the density at contact
both as the DEM extrapolates it (a quadratic over the first :data:`GAP_FIT`
bins) and exactly (the area mean over the exposed caps).

Quadrature: a midpoint grid of ``columns`` x ``columns`` in-plane points over
the lattice cell; Gauss-Legendre in the height, on each gap bin and on the
layer split at the sunk depth (so every indicator is integrated exactly in h);
V(r) by Gauss-Legendre in the radius and the midpoint rule in the angle over the
unit disk of vertical chords.  The error estimate is the change to the same
computation at half the resolution.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .._numba import jit
from ..errors import InputError
from ..theory.state import check_int, check_real
from .wall import WallGeometry, cap_nodes

__all__ = ["GAP_EDGES", "GAP_FIT", "GAP_DEGREE", "SUNK_DEPTH", "LAYER_MODELS", "lattice_basis",
           "nearest_site_offset", "nearest_site_distance", "registry_phase", "contact_weights", "floor_height",
           "lowest_height", "excluded_overlap", "LayerStructure", "layer_structure"]

#: gap bins (sigma) of the density next to the wall spheres
GAP_EDGES = np.round(np.arange(0.0, 0.3001, 0.025), 10)
#: bins of the extrapolation of the density to contact, and its polynomial degree
GAP_FIT = 8
GAP_DEGREE = 2
#: a first-layer centre is sunk into a hollow when below (1 + sigma_w)/2 - SUNK_DEPTH
SUNK_DEPTH = 0.1
#: the density models of :func:`layer_structure`
LAYER_MODELS = ("excluded-volume", "first-order")


# --------------------------------------------------------------------------- lattice
def lattice_basis(spacing: float, lattice: str) -> np.ndarray:
    """(2, 2): the lattice vectors a1, a2 as columns (square: (s, 0), (0, s);
    hexagonal: (s, 0), (s/2, s sqrt(3)/2)): a nearest neighbour along x, as
    :class:`~granmc.integrals.wall.WallGeometry` has it."""
    if lattice == "square":
        return np.array([[spacing, 0.0], [0.0, spacing]])
    return np.array([[spacing, 0.5 * spacing], [0.0, 0.5 * math.sqrt(3.0) * spacing]])


def nearest_site_offset(f, spacing: float, lattice: str) -> np.ndarray:
    """(n, 2): the in-plane vector from the nearest site to each fractional
    position f in [0, 1)^2, in the frame of :func:`lattice_basis`.  The nearest
    site is one of the cell's four corners (the Voronoi cell of a square or
    triangular lattice's site is within the cells that share it); ties go to
    the first, as in the Monte Carlo's kernel (:func:`_nearest_offset`)."""
    B = lattice_basis(spacing, lattice)
    f = np.atleast_2d(np.asarray(f, float))
    best = np.full(len(f), np.inf)
    out = np.zeros((len(f), 2))
    for c in ((0, 0), (1, 0), (0, 1), (1, 1)):
        dv = (f - np.array(c, float)) @ B.T
        r2 = dv[:, 0] ** 2 + dv[:, 1] ** 2
        better = r2 < best
        best = np.where(better, r2, best)
        out[better] = dv[better]
    return out


def nearest_site_distance(f, spacing: float, lattice: str) -> np.ndarray:
    """In-plane distance to the nearest site of fractional positions f in [0, 1)^2
    (:func:`nearest_site_offset`)."""
    off = nearest_site_offset(f, spacing, lattice)
    return np.hypot(off[:, 0], off[:, 1])


def registry_phase(f, lattice: str):
    """cos(G.r) averaged over the shortest reciprocal vectors at fractional
    positions f, and its value at a hollow's centre (the registry's unit)."""
    ph = 2.0 * np.pi * np.asarray(f, float)
    if lattice == "square":
        return 0.5 * (np.cos(ph[:, 0]) + np.cos(ph[:, 1])), -1.0
    return (np.cos(ph[:, 0]) + np.cos(ph[:, 1]) + np.cos(ph[:, 0] + ph[:, 1])) / 3.0, -0.5


def contact_weights(edges=GAP_EDGES, fit: int = GAP_FIT, degree: int = GAP_DEGREE) -> np.ndarray:
    """Weights on the first ``fit`` bins' densities giving the intercept at gap 0 of
    their least-squares polynomial of ``degree`` in the bin midpoints (the
    extrapolation to contact; linear in the densities)."""
    g = 0.5 * (np.asarray(edges[1:], float) + np.asarray(edges[:-1], float))
    X = np.vander(g[:fit], degree + 1, increasing=True)
    return np.linalg.pinv(X)[0]


def floor_height(geom: WallGeometry, f) -> np.ndarray:
    """The lowest height of a flow centre over fractional positions f: sqrt(d^2 - rho^2)."""
    rho = nearest_site_distance(f, geom.spacing, geom.lattice)
    return np.sqrt(np.maximum(geom.d ** 2 - rho * rho, 0.0))


def lowest_height(geom: WallGeometry) -> float:
    """The lowest reachable height of a flow centre: over the covering radius's
    point, sqrt(d^2 - r_cov^2), r_cov = (s/2)/cos(pi/N)."""
    r = 0.5 * geom.spacing / math.cos(math.pi / geom.nedge)
    return math.sqrt(max(geom.d ** 2 - r * r, 0.0))


# --------------------------------------------------------------------------- V(r)
@jit(inline=True)
def _nearest_offset(fx, fy, B):
    """``(r2, ox, oy)``: the squared in-plane distance to the nearest site from the
    fractional position (fx, fy) in [0, 1)^2 (one of the cell's corners,
    :func:`nearest_site_distance`; ties to the first) and the vector from it."""
    best = 1e300
    ox = 0.0
    oy = 0.0
    for cx in range(2):
        for cy in range(2):
            a = fx - cx
            b = fy - cy
            px = B[0, 0] * a + B[0, 1] * b
            py = B[1, 0] * a + B[1, 1] * b
            r2 = px * px + py * py
            if r2 < best:
                best = r2
                ox = px
                oy = py
    return best, ox, oy


@jit(inline=True)
def _nearest_r2(fx, fy, B):
    """Squared in-plane distance to the nearest site (:func:`_nearest_offset`)."""
    return _nearest_offset(fx, fy, B)[0]


@jit(inline=True)
def _floor(x, y, B, Binv, d):
    fx = Binv[0, 0] * x + Binv[0, 1] * y
    fy = Binv[1, 0] * x + Binv[1, 1] * y
    fx -= math.floor(fx)
    fy -= math.floor(fy)
    q = d * d - _nearest_r2(fx, fy, B)
    return math.sqrt(q) if q > 0.0 else 0.0


@jit
def _overlap_kernel(X, Y, H, B, Binv, d, dx, dy, half, dw, out):
    """V at each point: over the disk nodes (dx, dy) with half-chords ``half`` and
    weights ``dw``, the length of the vertical chord of the unit ball about the
    point that lies below the floor."""
    for i in range(X.size):
        acc = 0.0
        for k in range(dx.size):
            t = _floor(X[i] + dx[k], Y[i] + dy[k], B, Binv, d) - (H[i] - half[k])
            if t > 0.0:
                acc += dw[k] * min(t, 2.0 * half[k])
        out[i] = acc


def _disk(radial: int, angular: int):
    """Nodes of the unit disk (Gauss-Legendre in r, midpoint in the angle, offset
    by half a step so that no node lies on a lattice direction) with their half-chords
    sqrt(1 - r^2) and weights (sum = pi)."""
    x, w = np.polynomial.legendre.leggauss(radial)
    r = 0.5 * (x + 1.0)
    wr = 0.5 * w * r
    th = (np.arange(angular) + 0.5) * (2.0 * np.pi / angular)
    R, TH = np.meshgrid(r, th, indexing="ij")
    W = np.outer(wr, np.full(angular, 2.0 * np.pi / angular))
    R = R.ravel()
    return (R * np.cos(TH).ravel(), R * np.sin(TH).ravel(), np.sqrt(1.0 - R * R), W.ravel())


def excluded_overlap(geom: WallGeometry, points, *, radial: int = 16, angular: int = 48) -> np.ndarray:
    """V(r): the volume of the unit ball about each flow-centre position r = (x, y, h)
    (rows of ``points``, in the frame of :func:`lattice_basis` with a site at the
    origin) that lies below the floor (module docstring)."""
    radial = check_int("radial", radial, 2, 512)
    angular = check_int("angular", angular, 4, 4096)
    P = np.ascontiguousarray(np.atleast_2d(np.asarray(points, float)))
    if P.shape[1] != 3:
        raise InputError(f"points must have 3 columns (x, y, h), got shape {P.shape}")
    B = lattice_basis(geom.spacing, geom.lattice)
    dx, dy, half, dw = _disk(radial, angular)
    out = np.empty(len(P))
    _overlap_kernel(P[:, 0].copy(), P[:, 1].copy(), P[:, 2].copy(), B, np.linalg.inv(B), geom.d,
                    dx, dy, half, dw, out)
    return out


# --------------------------------------------------------------------------- the layer
@dataclass
class LayerStructure:
    """The first layer's equilibrium structure next to a bumpy wall
    (:func:`layer_structure`).  Densities are number densities of flow centres.

    Attributes
    ----------
    model, n_b, layer_top : the inputs (n_b the bulk number density, 6 nu/pi)
    registry : float
        R = <psi>/psi_hollow over the first layer.
    sunk_fraction : float
        Fraction of the first layer below d - SUNK_DEPTH.
    layer_density : float
        Mean number density over the first layer's accessible volume.
    density_by_gap : ndarray
        Mean density in each gap bin of :data:`GAP_EDGES`.
    shell_volumes : ndarray
        Volume of each gap bin per unit wall area.
    contact_density : float
        The extrapolation of ``density_by_gap`` to gap 0 (the DEM's estimator).
    contact_density_exact : float
        The area mean of the density at contact over the exposed caps.
    contact_density_normal : float
        (1/A) int_cap n_c n_z dS: the wall's normal traction over T at
        equilibrium (hard-body contact theorem).
    error : dict
        |change| of each scalar at half the resolution (the error estimate).
    seconds : float
    """

    model: str
    n_b: float
    layer_top: float
    registry: float
    sunk_fraction: float
    layer_density: float
    density_by_gap: np.ndarray
    shell_volumes: np.ndarray
    contact_density: float
    contact_density_exact: float
    contact_density_normal: float
    error: dict = field(default_factory=dict)
    seconds: float = 0.0

    SCALARS = ("registry", "sunk_fraction", "layer_density", "contact_density", "contact_density_exact",
               "contact_density_normal")

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("model", "n_b", "layer_top", "seconds") + self.SCALARS}
        d.update(density_by_gap=self.density_by_gap.tolist(), shell_volumes=self.shell_volumes.tolist(),
                 error=dict(self.error))
        return d


def _structure(geom, n_b, model, top, columns, radial, angular, heights, cap_order):
    g = (np.arange(columns) + 0.5) / columns
    fa, fb = np.meshgrid(g, g, indexing="ij")
    f = np.column_stack([fa.ravel(), fb.ravel()])
    B = lattice_basis(geom.spacing, geom.lattice)
    xy = f @ B.T
    rho = nearest_site_distance(f, geom.spacing, geom.lattice)
    d = geom.d
    h_lo = np.sqrt(np.maximum(d * d - rho * rho, 0.0))
    x, wx = np.polynomial.legendre.leggauss(heights)

    # height intervals per column: the layer below and above the sunk depth, then the gap bins
    h_s = d - SUNK_DEPTH
    lo = [h_lo, np.maximum(h_lo, np.minimum(h_s, top))]
    hi = [np.minimum(np.maximum(h_s, h_lo), top), np.maximum(top, h_lo)]
    for ga, gb in zip(GAP_EDGES[:-1], GAP_EDGES[1:]):
        lo.append(np.sqrt(np.maximum((d + ga) ** 2 - rho * rho, 0.0)))
        hi.append(np.sqrt(np.maximum((d + gb) ** 2 - rho * rho, 0.0)))
    lo, hi = np.array(lo), np.array(hi)                       # (intervals, columns)
    length = np.maximum(hi - lo, 0.0)
    H = lo[..., None] + length[..., None] * 0.5 * (x + 1.0)   # (intervals, columns, heights)
    W = length[..., None] * 0.5 * wx
    pts = np.column_stack([np.broadcast_to(xy[None, :, None, 0], H.shape).ravel(),
                           np.broadcast_to(xy[None, :, None, 1], H.shape).ravel(), H.ravel()])
    cx, cy, cz, cw = cap_nodes(geom, cap_order)
    cap_pts = np.column_stack([d * cx, d * cy, d * cz])
    if model == "first-order":
        wgt = np.exp(n_b * excluded_overlap(geom, pts, radial=radial, angular=angular)).reshape(H.shape)
        cap_w = np.exp(n_b * excluded_overlap(geom, cap_pts, radial=radial, angular=angular))
    else:
        wgt = np.ones(H.shape)
        cap_w = np.ones(len(cap_pts))
    col = np.sum(wgt * W, axis=2) / len(f)        # per unit wall area: the mean over the columns
    vol = np.sum(length, axis=1) / len(f)
    layer = col[0] + col[1]
    psi, hollow = registry_phase(f, geom.lattice)
    total = float(np.sum(layer))
    by_gap = n_b * np.sum(col[2:], axis=1) / vol[2:]
    return dict(registry=float(np.sum(layer * psi) / total / hollow), sunk_fraction=float(np.sum(col[0]) / total),
                layer_density=n_b * total / float(vol[0] + vol[1]), density_by_gap=by_gap, shell_volumes=vol[2:],
                contact_density=float(by_gap[:GAP_FIT] @ contact_weights()),
                contact_density_exact=n_b * float(cw @ cap_w / cw.sum()),
                contact_density_normal=n_b * float(cw @ (cz * cap_w)))


def layer_structure(geom: WallGeometry, n_b: float, *, model: str = "first-order",
                    layer_top: float | None = None, columns: int = 48, radial: int = 16,
                    angular: int = 48, heights: int = 6, cap_order: int = 24) -> LayerStructure:
    """The first layer's equilibrium structure next to the bumpy wall ``geom``.

    Parameters
    ----------
    geom : WallGeometry
        The wall.
    n_b : float
        Bulk number density of flow centres (6 nu/pi), >= 0.
    model : {"first-order", "excluded-volume"}
        The density above the floor: n_b exp(n_b V(r)), or uniform (module docstring).
    layer_top : float, optional
        Height of the first layer's top above the wall-centre plane; default
        one diameter above the lowest reachable height (the shear cell's wall layer).
    columns, radial, angular, heights, cap_order : int
        Resolution: the in-plane grid per lattice vector, the disk nodes of V,
        Gauss-Legendre nodes per height interval, the cap quadrature's order.

    Returns
    -------
    LayerStructure
        With ``error`` the change of each scalar at half of every resolution.
    """
    t0 = time.perf_counter()
    if model not in LAYER_MODELS:
        raise InputError(f"model must be one of {', '.join(LAYER_MODELS)}, got {model!r}")
    n_b = check_real("n_b", n_b, lo=0.0, hi=6.0 / math.pi * 0.7405)
    h_min = lowest_height(geom)
    top = h_min + 1.0 if layer_top is None else check_real("layer_top", layer_top, lo=h_min, lo_open=True)
    columns = check_int("columns", columns, 4, 2000)
    heights = check_int("heights", heights, 2, 64)
    fine = _structure(geom, n_b, model, top, columns, radial, angular, heights, cap_order)
    coarse = _structure(geom, n_b, model, top, max(columns // 2, 2), max(radial // 2, 2),
                        max(angular // 2, 4), max(heights // 2, 2), max(cap_order // 2, 2))
    err = {k: abs(fine[k] - coarse[k]) for k in LayerStructure.SCALARS}
    return LayerStructure(model=model, n_b=n_b, layer_top=top, error=err,
                          seconds=time.perf_counter() - t0, **fine)
