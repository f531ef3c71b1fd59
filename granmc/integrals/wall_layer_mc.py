"""Hard spheres at equilibrium between two bumpy walls, by Metropolis Monte Carlo:
the first layer's structure at any density, exactly (no softness, no expansion).

The same observables as :func:`granmc.integrals.wall_layer.layer_structure` and
the shear cell's analysis (registry, sunk fraction, density by gap and at
contact, with that module's definitions), for N hard spheres (diameter 1) in a
box Lx x Ly (periodic, commensurate with the lattice) between two walls of
fixed spheres on the same lattice, their centre planes at z = 0 and z = L.  A
flow centre at height h above a wall plane may not sit below that wall's floor
(:func:`~granmc.integrals.wall_layer.floor_height`), nor closer than 1 to
another.  Moves: one sphere displaced uniformly in a cube of side 2 delta,
accepted if it overlaps nothing (the hard-sphere Metropolis rule); delta is
tuned during the equilibration sweeps (to ``TARGET_ACCEPTANCE``) and then
fixed.  Each replica is one chain on its own random stream
(:func:`granmc.integrals.rng.run_streams`: the same seed gives the same
numbers whatever the thread count); its blocks give the series, and the
standard errors pool the replicas' autocorrelation-corrected ones
(:mod:`granmc.series`).  The bulk density is the centre's (the middle
``centre_fraction`` of the gap), measured, not imposed.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import series as steady
from .._numba import jit
from ..errors import ConvergenceError, InputError
from ..theory.state import check_int, check_real
from .rng import _uniform, chunk_states, run_streams
from .wall import WallGeometry
from .wall_cap import CAP_CELLS, _cap_cell_one, cap_band_edges, cap_shell_volumes
from .wall_layer import (GAP_EDGES, GAP_FIT, SUNK_DEPTH, _floor, _nearest_offset, contact_weights, lattice_basis,
                         layer_structure, lowest_height)

__all__ = ["LayerMC", "layer_mc"]

#: quantities per block of the chain: first-layer count, sunk count, registry sum,
#: centre count, accepted moves, then the gap bins' counts, then the contact
#: shell's counts per cap cell (:mod:`granmc.integrals.wall_cap`)
_NQ = 5 + len(GAP_EDGES) - 1 + CAP_CELLS
#: a chain whose spheres moved less than this (rms, diameters) over its production run
#: sampled a cage, not the fluid: a jammed or crystallised layer, or too short a run
MIN_RMS_DISPLACEMENT = 1.0
#: the acceptance the equilibration sweeps tune the step to
TARGET_ACCEPTANCE = 0.4


@jit(inline=True)
def _fits(pos, i, x, y, z, n, Lx, Ly, L, B, Binv, d):
    """Whether sphere i may sit at (x, y, z): above both walls' floors, and at
    least 1 from every other centre (nearest images in x, y)."""
    h_lo = _floor(x, y, B, Binv, d)       # the same lattice under both walls
    if z < h_lo or L - z < h_lo:
        return False
    for j in range(n):
        if j == i:
            continue
        dx = pos[j, 0] - x
        dx -= Lx * math.floor(dx / Lx + 0.5)
        dz = pos[j, 2] - z
        if dz * dz >= 1.0:
            continue
        dy = pos[j, 1] - y
        dy -= Ly * math.floor(dy / Ly + 0.5)
        if dx * dx + dy * dy + dz * dz < 1.0:
            return False
    return True


@jit
def _chain(rng, sweeps, pos0, Lx, Ly, L, B, Binv, d, equil, blocks, delta0, layer_top, sunk_h, hex_lattice,
           hollow, z_lo, z_hi, edges, cap_edges, out):
    """``equil`` sweeps (delta tuned), then ``sweeps`` production sweeps in ``blocks``
    blocks; ``out[b * _NQ + q]`` the block means of the quantities (module docstring)."""
    pos = pos0.copy()
    n = pos.shape[0]
    nq = 5 + edges.size - 1 + 2 * (cap_edges.size - 1)
    cap0 = 5 + edges.size - 1
    delta = delta0
    acc = 0
    moved = np.zeros((n, 3))        # each sphere's unwrapped displacement over the production run
    for s in range(equil + sweeps):
        for _ in range(n):
            i = int(_uniform(rng) * n)
            x = pos[i, 0] + delta * (2.0 * _uniform(rng) - 1.0)
            y = pos[i, 1] + delta * (2.0 * _uniform(rng) - 1.0)
            z = pos[i, 2] + delta * (2.0 * _uniform(rng) - 1.0)
            x -= Lx * math.floor(x / Lx)
            y -= Ly * math.floor(y / Ly)
            if _fits(pos, i, x, y, z, n, Lx, Ly, L, B, Binv, d):
                if s >= equil:
                    ddx = x - pos[i, 0]
                    ddy = y - pos[i, 1]
                    moved[i, 0] += ddx - Lx * math.floor(ddx / Lx + 0.5)
                    moved[i, 1] += ddy - Ly * math.floor(ddy / Ly + 0.5)
                    moved[i, 2] += z - pos[i, 2]
                pos[i, 0] = x
                pos[i, 1] = y
                pos[i, 2] = z
                acc += 1
        if s < equil:
            if (s + 1) % 20 == 0:      # tune delta to the target acceptance (equilibration only)
                rate = acc / (20.0 * n)
                delta *= min(max(rate / TARGET_ACCEPTANCE, 0.5), 2.0)
                delta = min(delta, 0.5)
                acc = 0
            if s == equil - 1:
                acc = 0
            continue
        b = (s - equil) * blocks // sweeps
        base = b * nq
        out[base + 4] += acc
        acc = 0
        for i in range(n):
            fx = Binv[0, 0] * pos[i, 0] + Binv[0, 1] * pos[i, 1]
            fy = Binv[1, 0] * pos[i, 0] + Binv[1, 1] * pos[i, 1]
            fx -= math.floor(fx)
            fy -= math.floor(fy)
            if z_lo <= pos[i, 2] <= z_hi:
                out[base + 3] += 1.0
            for side in range(2):
                h = pos[i, 2] if side == 0 else L - pos[i, 2]
                if h >= layer_top + edges[edges.size - 1] + d:
                    continue
                r2, ox, _ = _nearest_offset(fx, fy, B)
                gap = math.sqrt(r2 + h * h) - d    # to the nearest wall sphere
                for k in range(edges.size - 1):
                    if edges[k] <= gap < edges[k + 1]:
                        out[base + 5 + k] += 1.0
                        break
                if 0.0 <= gap < edges[1]:
                    # the contact shell by cap cell (at rest no side is upstream: the top
                    # wall needs no mirror, as the shear cell's analysis gives it)
                    out[base + cap0 + _cap_cell_one(r2, ox, h, cap_edges)] += 1.0
                if h < layer_top:
                    out[base] += 1.0
                    if h < sunk_h:
                        out[base + 1] += 1.0
                    if hex_lattice:
                        psi = (math.cos(2 * math.pi * fx) + math.cos(2 * math.pi * fy)
                               + math.cos(2 * math.pi * (fx + fy))) / 3.0
                    else:
                        psi = 0.5 * (math.cos(2 * math.pi * fx) + math.cos(2 * math.pi * fy))
                    out[base + 2] += psi / hollow
    per = sweeps // blocks
    for b in range(blocks):
        for q in range(nq):
            out[b * nq + q] /= per
        out[b * nq + 4] /= n
    ms = 0.0
    for i in range(n):
        ms += moved[i, 0] ** 2 + moved[i, 1] ** 2 + moved[i, 2] ** 2
    out[blocks * nq] = math.sqrt(ms / n)


def _start(n, Lx, Ly, L, d):
    """N centres spread over a rectangular grid of spacings >= 1 filling the box above
    both floors (z in [d, L - d], where every floor is met), evenly thinned to N."""
    H = L - 2 * d
    a = (Lx * Ly * H / n) ** (1.0 / 3.0)
    while True:
        nx, ny, nz = max(int(Lx // a), 1), max(int(Ly // a), 1), int(H // a) + 1
        ax, ay, az = Lx / nx, Ly / ny, H / max(nz - 1, 1)
        if min(ax, ay, az if nz > 1 else math.inf) < 1.0:
            raise InputError(f"n={n} hard spheres do not fit a start grid of this box: fewer spheres "
                             "or a larger box")
        if nx * ny * nz >= n:
            break
        a *= 0.98
    g = np.array([(i * ax + 0.5 * ax, j * ay + 0.5 * ay, d + k * az)
                  for k in range(nz) for j in range(ny) for i in range(nx)])
    keep = np.unique(np.round(np.linspace(0, len(g) - 1, n)).astype(int))
    return np.ascontiguousarray(g[keep])


@dataclass
class LayerMC:
    """The first layer between bumpy walls at equilibrium (:func:`layer_mc`); each
    observable with its standard error (``*_stderr``).

    Attributes
    ----------
    nu_b : float
        The centre's solid fraction (the bulk the layer is in equilibrium with).
    nu_layer : float
        The first layer's (its count per unit wall area times pi/6: a layer one
        diameter thick, as the shear cell's wall layer).
    registry, sunk_fraction : float
        As :class:`~granmc.integrals.wall_layer.LayerStructure`.
    density_by_gap : ndarray
        Number density per gap bin of :data:`~granmc.integrals.wall_layer.GAP_EDGES`.
    contact_density : float
        Its extrapolation to contact (the shear cell's estimator).
    cap_profile : ndarray
        The contact shell's density per cap cell over the whole shell's
        (:mod:`granmc.integrals.wall_cap`; both walls pooled; at rest the two
        sides are alike).
    acceptance : float
        Of the production moves.
    extra : dict
        ``rms_displacement``: each chain's rms sphere displacement over its
        production run (a chain that moved less than ``MIN_RMS_DISPLACEMENT`` is
        refused with :class:`~granmc.errors.ConvergenceError`).
    n, sweeps, replicas, seed, seconds : the run.
    """

    nu_b: float
    nu_b_stderr: float
    nu_layer: float
    nu_layer_stderr: float
    registry: float
    registry_stderr: float
    sunk_fraction: float
    sunk_fraction_stderr: float
    density_by_gap: np.ndarray
    density_by_gap_stderr: np.ndarray
    contact_density: float
    contact_density_stderr: float
    cap_profile: np.ndarray
    cap_profile_stderr: np.ndarray
    acceptance: float
    n: int
    sweeps: int
    replicas: int
    seed: int
    seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def _check_box(Lx, Ly, geom: WallGeometry):
    ay = geom.spacing if geom.lattice == "square" else geom.spacing * math.sqrt(3.0)
    for name, length, a in (("Lx", Lx, geom.spacing), ("Ly", Ly, ay)):
        k = round(length / a)
        if k < 1 or abs(length / a - k) > 1e-9 * max(1.0, length / a):
            raise InputError(f"{name}={length:g} must be a multiple of {a:.6g} (periodic with the "
                             f"{geom.lattice} wall lattice)")


def _pooled(series_by_replica):
    """Mean over replicas of the block means, and the pooled SE of the mean."""
    ms = [steady.mean_se(s) for s in series_by_replica]
    R = len(ms)
    se = math.sqrt(sum((m.stderr if np.isfinite(m.stderr) else 0.0) ** 2 for m in ms)) / R
    return sum(m.mean for m in ms) / R, se


def _pooled_ratio(a_by, b_by):
    rs = [steady.ratio_se(a, b) for a, b in zip(a_by, b_by)]
    R = len(rs)
    return sum(r.mean for r in rs) / R, math.sqrt(sum(r.stderr ** 2 for r in rs)) / R


def layer_mc(geom: WallGeometry, n: int, *, Lx: float, Ly: float, L: float, sweeps: int = 20_000,
             equilibration: int = 2_000, blocks: int = 100, replicas: int = 2, seed: int = 0,
             centre_fraction: float = 0.2) -> LayerMC:
    """Equilibrium hard spheres between two bumpy walls ``geom`` (module docstring).

    Parameters
    ----------
    geom : WallGeometry
        Both walls.
    n : int
        Number of flow spheres.
    Lx, Ly : float
        The periodic box (multiples of the lattice's repeat: s, and s or s sqrt 3).
    L : float
        Distance between the two wall-centre planes.
    sweeps, equilibration : int
        Production and equilibration sweeps (n moves each) per replica.
    blocks : int
        Blocks of the production run (the series of the standard errors).
    replicas : int
        Independent chains (streams spawned from ``seed``).
    seed : int
        The one seed.
    centre_fraction : float
        The middle fraction of the gap whose density is the bulk's.

    Returns
    -------
    LayerMC
    """
    t0 = time.perf_counter()
    n = check_int("n", n, 2, 20_000)
    sweeps = check_int("sweeps", sweeps, 10, 10 ** 8, accept_float=True)
    equilibration = check_int("equilibration", equilibration, 20, 10 ** 8, accept_float=True)
    blocks = check_int("blocks", blocks, 2, sweeps)
    if sweeps % blocks:
        raise InputError(f"sweeps={sweeps} must be a multiple of blocks={blocks}")
    replicas = check_int("replicas", replicas, 1, 1000)
    Lx = check_real("Lx", Lx, lo=0.0, lo_open=True)
    Ly = check_real("Ly", Ly, lo=0.0, lo_open=True)
    _check_box(Lx, Ly, geom)
    d = geom.d
    L = check_real("L", L, lo=2 * d + 1.0)
    centre_fraction = check_real("centre_fraction", centre_fraction, lo=0.0, hi=1.0, lo_open=True)
    layer_top = lowest_height(geom) + 1.0
    B = lattice_basis(geom.spacing, geom.lattice)
    pos0 = _start(n, Lx, Ly, L, d)
    half = 0.5 * centre_fraction * L
    z_lo, z_hi = 0.5 * L - half, 0.5 * L + half
    states = chunk_states(seed, 0, replicas)
    (out,) = run_streams(_chain, states, np.full(replicas, sweeps),
                         (pos0, Lx, Ly, L, B, np.linalg.inv(B), d, equilibration, blocks, 0.1, layer_top,
                          d - SUNK_DEPTH, geom.lattice == "hexagonal",
                          -1.0 if geom.lattice == "square" else -0.5, z_lo, z_hi, GAP_EDGES,
                          cap_band_edges(geom)),
                         (blocks * _NQ + 1,))
    rms = out[:, -1]
    if np.min(rms) < MIN_RMS_DISPLACEMENT:
        raise ConvergenceError(
            f"the hard spheres did not leave their cages: rms displacement {np.min(rms):.3g} diameters over "
            f"the production run (at least {MIN_RMS_DISPLACEMENT:g} is needed to sample the fluid); the "
            f"layer is jammed or crystallised at this density (n={n}), or the run is too short: more sweeps",
            "not_converged", rms_displacement=rms.tolist())
    q = out[:, :-1].reshape(replicas, blocks, _NQ)
    A = Lx * Ly
    nu_b, nu_se = _pooled([q[r, :, 3] * (math.pi / 6.0) / (A * 2 * half) for r in range(replicas)])
    nu_layer, nu_layer_se = _pooled([q[r, :, 0] * (math.pi / 6.0) / (2.0 * A) for r in range(replicas)])
    reg, reg_se = _pooled_ratio([q[r, :, 2] for r in range(replicas)], [q[r, :, 0] for r in range(replicas)])
    sunk, sunk_se = _pooled_ratio([q[r, :, 1] for r in range(replicas)], [q[r, :, 0] for r in range(replicas)])
    dV = layer_structure(geom, 0.0, model="excluded-volume", columns=200, heights=4, cap_order=4).shell_volumes
    dens = q[:, :, 5:5 + len(dV)] / (2.0 * A * dV)
    by_gap = [_pooled([dens[r, :, k] for r in range(replicas)]) for k in range(dens.shape[2])]
    w = contact_weights()
    nc, nc_se = _pooled([dens[r, :, :GAP_FIT] @ w for r in range(replicas)])
    # the contact shell's density per cap cell over the whole shell's
    cv = cap_shell_volumes(geom)
    c0 = 5 + len(GAP_EDGES) - 1
    cap = q[:, :, c0:c0 + CAP_CELLS]
    prof = [_pooled_ratio([cap[r, :, k] / cv[k] for r in range(replicas)],
                          [cap[r].sum(1) / cv.sum() for r in range(replicas)]) for k in range(CAP_CELLS)]
    return LayerMC(nu_b=nu_b, nu_b_stderr=nu_se, nu_layer=nu_layer, nu_layer_stderr=nu_layer_se, registry=reg, registry_stderr=reg_se, sunk_fraction=sunk,
                   sunk_fraction_stderr=sunk_se, density_by_gap=np.array([b[0] for b in by_gap]),
                   density_by_gap_stderr=np.array([b[1] for b in by_gap]), contact_density=nc,
                   contact_density_stderr=nc_se, cap_profile=np.array([p[0] for p in prof]),
                   cap_profile_stderr=np.array([p[1] for p in prof]), acceptance=float(np.mean(q[:, :, 4])), n=n, sweeps=sweeps,
                   replicas=replicas, seed=int(seed), seconds=time.perf_counter() - t0,
                   extra=dict(rms_displacement=rms.tolist()))
