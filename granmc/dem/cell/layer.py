"""The shear cell's flow-wall contacts and its first layer: what the wall model
assumes, measured.

From the contact counts of the run (:func:`granmc.dem.cell.engine.run_lammps_couette`,
``wall_contacts``) and its snapshots of the flow spheres next to each wall
(``layer``), per run:

* **collision rate** with the wall per unit wall area: the arrivals, flow
  spheres that touch the wall and did not one sample before (``wall_arrivals``,
  sampled at least ``ARRIVAL_SAMPLES_PER_CONTACT`` times per flow-wall
  contact), per unit time.  An arrival is a crossing of the surface the flow
  centres reach at contact, so this is the hard-sphere collision rate the wall
  model has; in an elastic gas at rest it
  is n_c sqrt(T/2 pi) times that surface's area to 1-2 % (docs/dem.md,
  "Measurement").  The **pair contact rate** ``pair_contact_rate``, the mean
  number of flow-wall contacts over the contact time t_cw (a contact lasts t_cw
  to 0.7 % at rest), is 4 % above it in the elastic gas and −2 % to +9 % off it
  in sheared cells (+30 % in the densest): during a soft contact a sphere
  pressed into one wall sphere's contact shell also reaches a neighbour's, a
  second contact in one collision (absent for hard spheres), while a contact
  sliding fast over the wall sphere ends early (an estimate).
  ``multiple_contact_fraction`` (the flow spheres touching two or more wall
  spheres at once, per sphere touching the wall) says how often;
* **impulse per collision**: the wall's normal traction over the collision rate;
* **density at contact** n_c: the number density of flow centres at a gap g
  (centre distance to the nearest wall sphere minus (1 + sigma_w)/2) in bins
  of :data:`GAP_EDGES`, each bin's volume exact (:func:`shell_volumes`),
  extrapolated to g = 0 by a quadratic over the first :data:`GAP_FIT` bins
  (the profile is convex: a straight line over 0.15 sigma fell 4-6 % short of
  the quadratic's intercept, and of a straight line over the first 0.075
  sigma, which agrees with it within 1 %); the extrapolation is linear in the
  counts, so its SE is a block average's;
* **the first layer** (centres below one diameter above the lowest reachable
  height, as the wall layer of the analysis): its registry over the hollows
  R = <psi>/psi_hollow with psi the mean of cos(G.r) over the lattice's
  shortest reciprocal vectors (1: every centre above a hollow's centre, 0: no
  order, < 0: above the tops), beside R_ideal, the registry of a uniform
  density in the same accessible volume (excluded volume alone); the fraction
  of its centres sunk into the hollows (below ``SUNK_DEPTH`` under the height
  of a sphere resting on a top), beside the uniform density's; and the
  distribution of v_x - u_w (a population locked into the hollows moves with
  the wall, a peak at 0);
* **where on the cap**: the contact shell's density per cap cell (band of n_z
  and side, upstream or downstream of the slip) over the whole shell's, the
  ``cap_profile`` of :mod:`granmc.integrals.wall_cap` (1 everywhere for the
  uniform density the one-collision wall model assumes); and
  ``shell_friction``, -sum b^2 n_x / sum b^2 n_z over the shell's spheres
  approaching their wall sphere (b = -c.n > 0): the one-collision friction
  coefficient with the cell's own positions *and* velocities at contact.

The top wall is mapped onto the bottom one by the cell's symmetry (a half turn
about the y axis: x -> -x, z -> -z), so both walls' samples pool.
"""
from __future__ import annotations

import math

import numpy as np

from ... import series as steady
from ...integrals.wall import WallGeometry
from ...integrals.wall_cap import CAP_CELLS, CAP_SHELL, cap_band_edges, cap_cell, cap_shell_volumes
from ...integrals.wall_layer import (GAP_EDGES, GAP_FIT, SUNK_DEPTH, contact_weights, lattice_basis,
                                     nearest_site_distance as _rho_min, nearest_site_offset,
                                     registry_phase as _phases)

__all__ = ["GAP_EDGES", "GAP_FIT", "SUNK_DEPTH", "VREL_EDGES", "lattice_basis", "fractional",
           "gap_to_wall", "shell_volumes", "ideal_layer", "wall_contact_values"]

# GAP_EDGES, GAP_FIT, SUNK_DEPTH, the lattice and the registry's phase are the
# definitions the theory of the layer (granmc.integrals.wall_layer) shares
#: bins of (v_x - u_w)/U in the first layer
VREL_EDGES = np.round(np.linspace(-1.0, 3.0, 81), 10)
#: bins per lattice vector of the registry map
REGISTRY_BINS = 24
#: in-plane midpoint grid (per lattice vector) of the exact volumes
_GRID = 400


def _origin(spacing, lattice):
    """The origin site of :func:`granmc.dem.cell.engine.wall_sites` in the lattice's
    frame: (s/4, a2_y/2)."""
    B = lattice_basis(spacing, lattice)
    return np.array([0.25 * spacing, 0.5 * B[1, 1]])


def fractional(x, y, spacing: float, lattice: str) -> np.ndarray:
    """(n, 2) fractional coordinates in [0, 1) of in-plane positions in the wall's
    frame (the sites at the integer points)."""
    B = lattice_basis(spacing, lattice)
    d = np.column_stack([x, y]) - _origin(spacing, lattice)
    return np.mod(np.linalg.solve(B, d.T).T, 1.0)


def gap_to_wall(f, h, spacing: float, lattice: str, wall_diameter: float) -> np.ndarray:
    """Centre distance to the nearest wall sphere minus the contact distance
    (1 + sigma_w)/2, for fractional positions f and heights h above the
    wall-centre plane."""
    rho = _rho_min(np.asarray(f, float), spacing, lattice)
    return np.sqrt(rho * rho + np.asarray(h, float) ** 2) - 0.5 * (1.0 + wall_diameter)


def _grid(n=_GRID):
    g = (np.arange(n) + 0.5) / n
    a, b = np.meshgrid(g, g, indexing="ij")
    return np.column_stack([a.ravel(), b.ravel()])


def shell_volumes(spacing: float, lattice: str, wall_diameter: float, edges=GAP_EDGES) -> np.ndarray:
    """Volume per unit wall area of the region where a flow centre has its gap
    to the nearest wall sphere in each bin of ``edges``.

    Exact up to the in-plane midpoint rule: at fixed in-plane position the gap
    sqrt(rho_min^2 + h^2) - c (c = (1 + sigma_w)/2) grows with h, so the height
    below which it is under g is sqrt((c + g)^2 - rho_min^2) (0 where
    negative), and the volume below gap g per unit area is its mean over the
    cell.  (No centre lies below the wall-centre plane: the walls that let a
    sphere pass are refused.)"""
    c = 0.5 * (1.0 + wall_diameter)
    rho = _rho_min(_grid(), spacing, lattice)
    below = np.array([np.mean(np.sqrt(np.maximum((c + g) ** 2 - rho * rho, 0.0))) for g in edges])
    return np.diff(below)


def ideal_layer(spacing: float, lattice: str, wall_diameter: float, layer_top: float) -> dict:
    """Registry and sunk fraction of a uniform density of centres in the first
    layer's accessible volume (gap >= 0, height < ``layer_top``): what excluded
    volume alone gives."""
    c = 0.5 * (1.0 + wall_diameter)
    f = _grid()
    rho = _rho_min(f, spacing, lattice)
    h_lo = np.sqrt(np.maximum(c * c - rho * rho, 0.0))
    w = np.maximum(layer_top - h_lo, 0.0)
    sunk = np.maximum(np.minimum(c - SUNK_DEPTH, layer_top) - h_lo, 0.0)
    psi, hollow = _phases(f, lattice)
    return dict(registry=float(np.sum(w * psi) / np.sum(w) / hollow),
                sunk_fraction=float(np.sum(sunk) / np.sum(w)))


def _mirror(f, lattice):
    """The top wall's fractional positions under x -> -x (about a site)."""
    if lattice == "square":
        return np.mod(np.column_stack([-f[:, 0], f[:, 1]]), 1.0)
    return np.mod(np.column_stack([-f[:, 0] - f[:, 1], f[:, 1]]), 1.0)


def _ratio(a, b):
    """:func:`granmc.series.ratio_se`, NaN where the denominator never counts."""
    if not np.sum(np.asarray(b, float)) > 0:
        return steady.MeanSE(math.nan, math.nan, len(b), math.nan, math.nan)
    return steady.ratio_se(a, b)


def _per_block(block, n, weights=None):
    """Sum of ``weights`` (default: the count) per block 0..n-1."""
    return np.bincount(block, weights=weights, minlength=n)[:n].astype(float)


def wall_contact_values(case, raw: dict, sl: slice) -> dict:
    """``{name: (value, stderr)}`` (values may be arrays) of one run's kept blocks
    ``sl``: the module docstring's quantities, both walls pooled.  Names:
    ``collision_rate``, ``pair_contact_rate``, ``multiple_contact_fraction``, ``impulse``,
    ``contact_density``, ``density_by_gap`` (per :data:`GAP_EDGES` bin),
    ``registry``, ``sunk_fraction``, ``layer_slip`` (mean v_x - u_w of the first
    layer), ``layer_vx_sd``, ``slow_fraction`` (|v_x - u_w| < 0.05 U) and its
    Gaussian expectation ``slow_fraction_gauss``, ``sunk_slip`` (the mean
    v_x - u_w of the sunk centres), ``vrel_hist`` (density over
    :data:`VREL_EDGES` / U), ``registry_map`` (density over the lattice cell,
    REGISTRY_BINS^2, mean 1), ``cap_profile`` (per cap cell of
    :mod:`granmc.integrals.wall_cap`), ``shell_friction`` (the one-collision
    friction coefficient of the contact shell's own approaching spheres)."""
    out = {}
    A = case.Lx * case.Ly
    K = np.asarray(raw["wall_contacts"], float)[sl]
    n_blocks = len(raw["strain"])
    blocks = np.arange(n_blocks)[sl]
    nb = len(blocks)
    t_cw = case.wall_contact().contact_time
    contacts = K[:, 0] + K[:, 1]
    touching = K[:, 2] + K[:, 3]
    multi = K[:, 4] + K[:, 5]
    m = steady.mean_se(contacts / (2.0 * A * t_cw))
    out["pair_contact_rate"] = (m.mean, m.stderr)
    arrivals = np.asarray(raw["wall_arrivals"], float)[sl]
    rate = (arrivals[:, 0] + arrivals[:, 1]) / (2.0 * A * raw["arrival_every"] * raw["dt"])
    m = steady.mean_se(rate)
    out["collision_rate"] = (m.mean, m.stderr)
    r = _ratio(multi, touching)
    out["multiple_contact_fraction"] = (r.mean, r.stderr)
    Fz = 0.5 * (-raw["force_bottom"][sl, 2] + raw["force_top"][sl, 2]) / A   # the walls' normal traction
    r = _ratio(Fz, rate)
    out["impulse"] = (r.mean, r.stderr)
    # the snapshots of the kept blocks
    L = np.asarray(raw["layer"], float)
    L = L[(L[:, 0] >= blocks[0]) & (L[:, 0] <= blocks[-1])] if nb else L[:0]
    blk = L[:, 0].astype(int) - (blocks[0] if nb else 0)
    top = L[:, 1] == 1
    f = fractional(L[:, 2], L[:, 3], case.wall_spacing, case.wall_lattice)
    f[top] = _mirror(f[top], case.wall_lattice)
    h = L[:, 4]
    # velocities in the wall's frame, the top wall seen as the bottom one (a half turn
    # about y: v_x - u_w and v_z change sign)
    vel = np.asarray(L[:, 5:8], float).copy()
    vel[top, 0] *= -1.0
    vel[top, 2] *= -1.0
    vrel = vel[:, 0]
    gap = gap_to_wall(f, h, case.wall_spacing, case.wall_lattice, case.wall_diameter)
    # density at contact: per block, the count in each gap bin over its volume, then
    # the quadratic extrapolation's fixed weights
    dV = shell_volumes(case.wall_spacing, case.wall_lattice, case.wall_diameter)
    k = np.searchsorted(GAP_EDGES, gap, side="right") - 1
    ok = (k >= 0) & (k < len(dV))
    dens = np.zeros((nb, len(dV)))
    np.add.at(dens, (blk[ok], k[ok]), 1.0)
    dens /= 2.0 * A * dV
    m = steady.mean_se(dens[:, :GAP_FIT] @ contact_weights())
    out["contact_density"] = (m.mean, m.stderr)
    per_bin = [steady.mean_se(dens[:, j]) for j in range(len(dV))]
    out["density_by_gap"] = (np.array([p.mean for p in per_bin]), np.array([p.stderr for p in per_bin]))
    # where on the cap: the contact shell per cap cell, in the frame the top wall is mirrored into
    geom = WallGeometry(case.wall_diameter, case.wall_spacing, case.wall_lattice)
    shell = (gap >= 0.0) & (gap < CAP_SHELL)
    off, hs = nearest_site_offset(f[shell], case.wall_spacing, case.wall_lattice), h[shell]
    cell = cap_cell(off, hs, cap_band_edges(geom))
    cv = cap_shell_volumes(geom)
    per_cell = np.zeros((nb, CAP_CELLS))
    np.add.at(per_cell, (blk[shell], cell), 1.0)
    prof = [_ratio(per_cell[:, k] / cv[k], per_cell.sum(1) / cv.sum()) for k in range(CAP_CELLS)]
    out["cap_profile"] = (np.array([p.mean for p in prof]), np.array([p.stderr for p in prof]))
    # the one-collision friction coefficient of the shell's own approaching spheres: an
    # approach speed b = -c.n > 0 brings collisions at a rate ~ b, each an impulse ~ b n
    n = np.column_stack([off, hs]) / np.sqrt(off[:, 0] ** 2 + off[:, 1] ** 2 + hs * hs)[:, None]
    b = -np.sum(vel[shell] * n, axis=1)
    w = np.where(b > 0.0, b * b, 0.0)
    r = _ratio(_per_block(blk[shell], nb, -w * n[:, 0]), _per_block(blk[shell], nb, w * n[:, 2]))
    out["shell_friction"] = (r.mean, r.stderr)
    # the first layer
    c = 0.5 * (1.0 + case.wall_diameter)
    first = h < case.wall_layer
    cnt = _per_block(blk[first], nb)
    psi, hollow = _phases(f[first], case.wall_lattice)
    r = _ratio(_per_block(blk[first], nb, psi / hollow), cnt)
    out["registry"] = (r.mean, r.stderr)
    sunk = first & (h < c - SUNK_DEPTH)
    cnt_sunk = _per_block(blk[sunk], nb)
    r = _ratio(cnt_sunk, cnt)
    out["sunk_fraction"] = (r.mean, r.stderr)
    v1 = vrel[first]
    r = _ratio(_per_block(blk[first], nb, v1), cnt)
    out["layer_slip"] = (r.mean, r.stderr)
    mean_v = r.mean
    r = _ratio(_per_block(blk[first], nb, (v1 - mean_v) ** 2), cnt)
    sd = math.sqrt(max(r.mean, 0.0))
    out["layer_vx_sd"] = (sd, 0.5 * r.stderr / sd if sd > 0 else math.nan)
    # the first layer's velocity covariance about its mean: xx, yy, zz, xz
    C = vel[first] - (vel[first].mean(0) if first.any() else 0.0)
    cov = [_ratio(_per_block(blk[first], nb, C[:, i] * C[:, j]), cnt) for i, j in ((0, 0), (1, 1), (2, 2), (0, 2))]
    out["layer_covariance"] = (np.array([c.mean for c in cov]), np.array([c.stderr for c in cov]))
    slow = np.abs(v1) < 0.05 * case.U
    r = _ratio(_per_block(blk[first], nb, slow.astype(float)), cnt)
    out["slow_fraction"] = (r.mean, r.stderr)
    if sd > 0:
        a, b = (-0.05 * case.U - mean_v) / sd, (0.05 * case.U - mean_v) / sd
        gauss = 0.5 * (math.erf(b / math.sqrt(2)) - math.erf(a / math.sqrt(2)))
    else:
        gauss = math.nan
    out["slow_fraction_gauss"] = (gauss, math.nan)
    r = _ratio(_per_block(blk[sunk], nb, vrel[sunk]), cnt_sunk)
    out["sunk_slip"] = (r.mean, r.stderr)
    hist, _ = np.histogram(v1 / case.U, bins=VREL_EDGES)
    width = np.diff(VREL_EDGES)
    tot = max(len(v1), 1)
    out["vrel_hist"] = (hist / (tot * width), np.sqrt(hist) / (tot * width))
    H, _, _ = np.histogram2d(f[first, 0], f[first, 1], bins=REGISTRY_BINS, range=[[0, 1], [0, 1]])
    mean = H.mean() if H.size and H.mean() > 0 else 1.0
    out["registry_map"] = (H / mean, np.sqrt(H) / mean)
    return out
