"""Plane Couette flow between two bumpy walls, run by LAMMPS: geometry and the run.

Set-up (units: LAMMPS ``lj`` with sigma = m = 1, flow spheres of diameter 1 and
mass 1):

* box periodic in x and y (``Lx``, ``Ly``), fixed (``f``) in z; two walls, each
  one layer of spheres of diameter sigma_w on a ``square`` or ``hexagonal``
  (triangular) lattice of spacing s, centres on the planes z = -L/2 (bottom)
  and z = +L/2 (top);
* the walls move at -U (bottom) and +U (top) in x by ``fix move linear``, so
  the nominal shear rate is 2U/L;
* **walls of infinite mass.**  ``fix move`` prescribes x and v but the pair
  style still forms the contact's effective mass m_i m_j/(m_i + m_j) from the
  atoms' masses: a wall atom of the flow's mass collides as an equal partner
  (effective mass 1/2), which turns a dashpot tuned for an immovable wall into
  a different restitution (e_w = 0.8 requested gives 0.897, measured).
  ``pair granular`` treats the ``fix freeze`` group as infinitely massive, but
  only one freeze fix may exist and it zeroes the wall forces before any
  compute can read them (its own vector sums both walls).  Here every wall
  atom instead gets the mass ``WALL_MASS`` = 1e12: the effective mass is
  1/(1 + 1e-12) of the flow sphere's, and the per-atom forces on each wall stay
  readable (``compute reduce sum fx``).  :func:`wall_restitution` measures e_w
  of one head-on collision of a resting flow sphere with a moving wall sphere
  (``tests/test_dem_couette.py``);
* contacts: the linear spring-dashpot of :mod:`granmc.dem.contact`, with
  per-type-pair coefficients: flow-flow tuned to e with m_eff = 1/2, flow-wall
  tuned to e_w with m_eff = 1 (``SpringDashpot(k, e_w, mass=2)``), the same
  k_n; wall-wall pairs are excluded from the neighbour list
  (``neigh_modify exclude type 2 2``);
* start: N flow spheres on randomly chosen sites of a stretched fcc lattice
  (nearest-neighbour distance >= 1.01) between the planes touching the tops of
  the wall spheres, placed by ``create_atoms`` from Python (no random
  insertion, which silently inserts fewer spheres above nu ~ 0.4); the count
  LAMMPS reports is checked against N; velocities: the linear profile
  u_x = 2 U z / L plus a Maxwellian at T0;
* integration: ``fix nve`` on the flow spheres only; dt = t_c / ``dt_fraction``
  with t_c the flow-flow contact time (the flow-wall one is sqrt(2) longer).

Measurement, sampled every ``nevery`` steps and averaged over blocks:

* profiles (``fix ave/chunk`` on z bins spanning [-L/2, L/2], ``norm all``):
  the count and the atom averages of v, v_i v_j and the per-atom pair virial
  (``compute stress/atom NULL virial``);
* the central region |z| <= z_c (``compute reduce/region``): the sums of
  v_x v_z, v_z^2, ... and of the per-atom virial, giving the stress by the
  volume average P = (sum m v v - sum W)/V_c (compressive positive; in the
  central region <v_z | z> = 0, so no local mean is subtracted for xz, zz);
* the layer next to each wall (the centres within one diameter above the
  lowest reachable height): count, sum v and sum v_i^2;
* the total force on each wall's atoms (``compute reduce sum fx fy fz``);
* the flow-wall contacts (``compute contact/atom`` of the flow spheres with the
  wall group): per wall, the number of contacts, of flow spheres touching the
  wall and of those touching two or more wall spheres at once, and the arrivals
  (flow spheres touching the wall that did not one sample before, the previous
  state kept per atom by ``fix store/state``);
* at the end of every block, a snapshot of the flow spheres near each wall
  (centres below ``layer_height`` above the wall-centre plane): their position
  in the wall's frame, height and velocity relative to the wall
  (:mod:`granmc.dem.cell.layer` analyses them).
"""
from __future__ import annotations

import math
import os
import tempfile
import time

import numpy as np

from ...errors import InputError
from ..contact import SpringDashpot

__all__ = ["WALL_MASS", "hole_radius", "lowest_centre_height", "wall_sites", "flow_sites",
           "lattice_commensurate", "run_lammps_couette", "wall_restitution", "build_cell"]

RHO_P = 6.0 / math.pi
WALL_MASS = 1.0e12
#: nearest-neighbour distance of the start lattice (no initial overlap)
START_SPACING = 1.01
#: clearance between the start lattice and the wall-sphere tops
START_CLEARANCE = 0.01


def hole_radius(spacing: float, lattice: str) -> float:
    """Largest distance, in the wall plane, from a point to the nearest wall-sphere
    centre: s/sqrt(2) (centre of a square cell), s/sqrt(3) (circumcentre of a triangle)."""
    return spacing / math.sqrt(2.0) if lattice == "square" else spacing / math.sqrt(3.0)


def lowest_centre_height(wall_diameter: float, spacing: float, lattice: str) -> float:
    """Lowest height above the wall-centre plane a flow sphere (sigma = 1) can reach
    without overlap: sqrt(((1 + sigma_w)/2)^2 - r_hole^2), in the middle of a hole."""
    c = 0.5 * (1.0 + wall_diameter)
    r = hole_radius(spacing, lattice)
    return math.sqrt(max(c * c - r * r, 0.0))


def lattice_commensurate(Lx: float, Ly: float, spacing: float, lattice: str) -> tuple[int, int]:
    """Cells (nx, ny) of the wall lattice in the periodic box, or ``InputError``
    with the nearest valid Lx / Ly.

    square: Lx = nx s, Ly = ny s; hexagonal (rows along x, spacing s, rows
    s sqrt(3)/2 apart, alternate rows shifted by s/2): Lx = nx s,
    Ly = ny s sqrt(3)/2 with ny even.
    """
    ax = spacing
    ay = spacing if lattice == "square" else spacing * math.sqrt(3.0) / 2.0
    step_y = 1 if lattice == "square" else 2
    out = []
    for name, length, a, step in (("Lx", Lx, ax, 1), ("Ly", Ly, ay, step_y)):
        n = length / a
        k = round(n / step) * step
        if k >= step and abs(n - k) <= 1e-9 * max(1.0, n):
            out.append(int(k))
            continue
        lo = max(step, math.floor(n / step) * step)
        hi = max(lo + step, math.ceil(n / step) * step)
        what = (f"a multiple of wall_spacing={spacing:g}" if (name == "Lx" or lattice == "square") else
                f"an even multiple of wall_spacing*sqrt(3)/2={ay:.6g}")
        raise InputError(f"{name}={length:g} is not commensurate with the {lattice} wall lattice "
                         f"({name} must be {what}); nearest valid values: {lo * a:.6g}, {hi * a:.6g}")
    return out[0], out[1]


def wall_sites(Lx: float, Ly: float, spacing: float, lattice: str) -> np.ndarray:
    """(n, 2) x, y of the wall-sphere centres of one wall."""
    nx, ny = lattice_commensurate(Lx, Ly, spacing, lattice)
    ay = spacing if lattice == "square" else spacing * math.sqrt(3.0) / 2.0
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    shift = 0.0 if lattice == "square" else 0.5 * (j % 2)
    x = (i + 0.25 + shift) * spacing
    y = (j + 0.5) * ay
    return np.stack([x.ravel(), y.ravel()], -1)


def _start_lattice(Lx: float, Ly: float, zlo: float, zhi: float) -> np.ndarray:
    """Sites of a layered lattice fitting Lx x Ly periodically, stacked from zlo to zhi,
    every nearest-neighbour distance >= d = START_SPACING.

    Each layer is a centred rectangular lattice (cells ax x ay, two sites per cell,
    ax, ay >= d, (ax^2 + ay^2)/4 >= d^2); successive layers are shifted by ax/2
    and spaced h = sqrt(d^2 - (min(ax, ay)/2)^2) >= d/2 apart (fcc for ax = ay = d sqrt 2).
    The cell counts (cx, cy) with the most sites are used.
    """
    d = START_SPACING
    best = None
    for cx in range(max(1, int(Lx // (2 * d))), int(Lx // d) + 1):
        for cy in range(max(1, int(Ly // (2 * d))), int(Ly // d) + 1):
            ax, ay = Lx / cx, Ly / cy
            if ax < d or ay < d or ax * ax + ay * ay < 4 * d * d:
                continue
            h = max(math.sqrt(max(d * d - (min(ax, ay) / 2) ** 2, 0.0)), d / 2)
            nlay = int(math.floor((zhi - zlo) / h)) + 1 if zhi >= zlo else 0
            if best is None or 2 * cx * cy * nlay > best[0]:
                best = (2 * cx * cy * nlay, cx, cy, h, nlay)
    if best is None:
        return np.empty((0, 3))
    _, cx, cy, h, nlay = best
    ax, ay = Lx / cx, Ly / cy
    zlo = 0.5 * (zlo + zhi) - 0.5 * (nlay - 1) * h      # the stack centred between the walls
    i, j = np.meshgrid(np.arange(cx), np.arange(cy), indexing="ij")
    i, j = i.ravel(), j.ravel()
    sites = []
    for k in range(nlay):
        off = 0.5 * (k % 2)
        z = np.full(i.size, zlo + k * h)
        sites.append(np.column_stack([((i + off) % cx) * ax, j * ay, z]))
        sites.append(np.column_stack([((i + 0.5 + off) % cx) * ax, (j + 0.5) * ay, z]))
    return np.concatenate(sites)


def flow_sites(n_flow: int, Lx: float, Ly: float, L: float, wall_diameter: float,
               rng: np.random.Generator | None) -> np.ndarray:
    """``n_flow`` distinct sites of the start lattice (random ones when ``rng`` is given;
    ``rng=None`` only checks the capacity).  ``InputError`` when they do not fit."""
    c = 0.5 * (1.0 + wall_diameter) + START_CLEARANCE
    sites = _start_lattice(Lx, Ly, -0.5 * L + c, 0.5 * L - c)
    if len(sites) < n_flow:
        raise InputError(f"{n_flow} flow spheres do not fit the start lattice of this cell "
                         f"({len(sites)} sites; nu_mean must be at most "
                         f"{len(sites) * math.pi / 6 / (Lx * Ly * (L - wall_diameter)):.3f} here)")
    if rng is None:
        return sites[:n_flow]
    pick = rng.choice(len(sites), size=n_flow, replace=False)
    return sites[np.sort(pick)]


def _contact_cmds(flow: SpringDashpot, wall: SpringDashpot):
    tail = "damping mass_velocity tangential linear_nohistory 0 0"
    return [
        "pair_style granular",
        f"pair_coeff 1 1 hooke {flow.stiffness!r} {flow.lammps_damp!r} {tail}",
        f"pair_coeff 1 2 hooke {wall.stiffness!r} {wall.lammps_damp!r} {tail}",
        f"pair_coeff 2 2 hooke {wall.stiffness!r} {wall.lammps_damp!r} {tail}",   # excluded below
        "neigh_modify exclude type 2 2",
    ]


def _create_cell(lmp, *, L, Lx, Ly, U, wall_diameter, spacing, lattice, n_flow, T0, rng):
    """Box, walls and flow spheres; returns (n_wall_per_side, flow positions)."""
    L, Lx, Ly, U, wall_diameter = (float(a) for a in (L, Lx, Ly, U, wall_diameter))
    ws = wall_sites(Lx, Ly, spacing, lattice)
    nw = len(ws)
    x = flow_sites(n_flow, Lx, Ly, L, wall_diameter, rng)
    v = rng.standard_normal((n_flow, 3)) * math.sqrt(T0)
    v[:, 0] += 2.0 * U * x[:, 2] / L
    # zero total momentum: the randomly picked sites have a mean z != 0, and a net
    # x momentum would decay only slowly through the walls, skewing u(z)
    v -= v.mean(axis=0)
    zb = 0.5 * L + 0.5 * wall_diameter + 0.5
    for cmd in ["units lj", "atom_style sphere", "dimension 3", "boundary p p f",
                "comm_modify vel yes", "atom_modify map array",
                f"region box block 0 {Lx!r} 0 {Ly!r} {-zb!r} {zb!r} units box",
                "create_box 2 box"]:
        lmp.command(cmd)
    # ids: bottom wall 1..nw, top wall nw+1..2nw, flow 2nw+1..
    wx = np.concatenate([np.column_stack([ws, np.full(nw, -0.5 * L)]),
                         np.column_stack([ws, np.full(nw, 0.5 * L)])])
    wv = np.zeros_like(wx)
    wv[:nw, 0], wv[nw:, 0] = -U, U
    lmp.create_atoms(2 * nw, list(range(1, 2 * nw + 1)), [2] * (2 * nw), wx.ravel().tolist(), wv.ravel().tolist())
    lmp.create_atoms(n_flow, list(range(2 * nw + 1, 2 * nw + n_flow + 1)), [1] * n_flow,
                     x.ravel().tolist(), v.ravel().tolist())
    for cmd in ["set type 1 diameter 1.0", f"set type 1 density {RHO_P!r}",
                f"set type 2 diameter {float(wall_diameter)!r}", f"set type 2 mass {WALL_MASS!r}",
                "group flow type 1", "group walls type 2",
                f"group wallb id 1:{nw}", f"group wallt id {nw + 1}:{2 * nw}"]:
        lmp.command(cmd)
    return nw, x


def _count(lmp, group: str) -> int:
    lmp.command(f"variable _n_{group} equal count({group})")
    return int(round(lmp.extract_variable(f"_n_{group}")))


def build_cell(*, L, Lx, Ly, U, wall_diameter, spacing, lattice, n_flow, seed=0, T0=0.0) -> dict:
    """Set the cell up in LAMMPS without running; return what LAMMPS counts.

    ``{"flow": N_flow, "wall_bottom": ..., "wall_top": ..., "natoms": ...,
    "min_distance": the smallest flow-flow centre distance, "min_wall_gap": the
    smallest flow-wall centre distance minus (1 + sigma_w)/2}``.
    """
    from .._lammps import new_lammps

    rng = np.random.default_rng(seed)
    lmp = new_lammps()
    try:
        nw, x = _create_cell(lmp, L=L, Lx=Lx, Ly=Ly, U=U, wall_diameter=wall_diameter, spacing=spacing,
                             lattice=lattice, n_flow=n_flow, T0=T0, rng=rng)
        out = dict(flow=_count(lmp, "flow"), wall_bottom=_count(lmp, "wallb"), wall_top=_count(lmp, "wallt"),
                   natoms=int(lmp.get_natoms()), wall_per_side=nw)
        xs = np.array(lmp.numpy.extract_atom("x")[: out["natoms"]])
        types = np.array(lmp.numpy.extract_atom("type")[: out["natoms"]])
    finally:
        lmp.close()
    box = np.array([Lx, Ly, np.inf])

    def mind(a, b, same):
        d = a[:, None, :] - b[None, :, :]
        d[..., :2] -= np.round(d[..., :2] / box[:2]) * box[:2]
        r = np.sqrt((d * d).sum(-1))
        if same:
            r[np.diag_indices(len(a))] = np.inf
        return float(r.min())

    f, w = xs[types == 1], xs[types == 2]
    out["min_distance"] = mind(f, f, True)
    out["min_wall_gap"] = mind(f, w, False) - 0.5 * (1.0 + wall_diameter)
    return out


# column layout of the profile fix and of the region sums
_PROF_VALUES = ("vx", "vy", "vz", "v_vxx", "v_vyy", "v_vzz", "v_vxy", "v_vxz", "v_vyz",
                "c_sa[1]", "c_sa[2]", "c_sa[3]", "c_sa[4]", "c_sa[5]", "c_sa[6]")
_MID_VALUES = ("v_one", "vx", "vy", "vz", "v_vxx", "v_vyy", "v_vzz", "v_vxy", "v_vxz", "v_vyz",
               "c_sa[1]", "c_sa[2]", "c_sa[3]", "c_sa[4]", "c_sa[5]", "c_sa[6]")
_WALL_VALUES = ("v_one", "vx", "vy", "vz", "v_vxx", "v_vyy", "v_vzz")
#: per wall (bottom, top): contacts, flow spheres touching the wall, those touching >= 2 wall spheres
_CONTACT_VALUES = ("v_kb", "v_kt", "v_ob", "v_ot", "v_mb", "v_mt")


def _run_cmds(contact, wall_contact, *, L, dt, skin, dz, nevery, nrep, block_steps, prof_file,
              z_central, wall_layer, U, arrival_every) -> list:
    """The LAMMPS commands after the cell is built: contacts, integration, the
    moving walls, and every running average the analysis reads."""
    avg = f"{nevery} {nrep} {block_steps}"
    zw = -0.5 * L + wall_layer
    return [*_contact_cmds(contact, wall_contact),
            f"neighbor {skin} bin", "neigh_modify delay 0 every 1 check yes",
            f"timestep {dt!r}",
            "fix integ flow nve",
            f"fix mvb wallb move linear {-U!r} 0 0", f"fix mvt wallt move linear {U!r} 0 0",
            "variable one atom 1.0",
            "variable vxx atom vx*vx", "variable vyy atom vy*vy", "variable vzz atom vz*vz",
            "variable vxy atom vx*vy", "variable vxz atom vx*vz", "variable vyz atom vy*vz",
            "compute sa flow stress/atom NULL virial",
            f"compute cb flow chunk/atom bin/1d z {-0.5 * L!r} {dz!r} "
            f"bound z {-0.5 * L!r} {0.5 * L!r} discard yes units box",
            # written to a file (full precision) and read at the end: fetching
            # n_bins x 17 global values one by one cost 20 % of the run
            f"fix prof flow ave/chunk {avg} cb {' '.join(_PROF_VALUES)} norm all ave one "
            f"format \" %.17g\" file {prof_file}",
            f"region mid block INF INF INF INF {-z_central!r} {z_central!r} units box",
            f"region wlb block INF INF INF INF INF {zw!r} units box",
            f"region wlt block INF INF INF INF {-zw!r} INF units box",
            f"compute smid flow reduce/region mid sum {' '.join(_MID_VALUES)}",
            f"compute swb flow reduce/region wlb sum {' '.join(_WALL_VALUES)}",
            f"compute swt flow reduce/region wlt sum {' '.join(_WALL_VALUES)}",
            "compute fwb wallb reduce sum fx fy fz", "compute fwt wallt reduce sum fx fy fz",
            f"fix amid all ave/time {avg} c_smid[*]",
            f"fix awb all ave/time {avg} c_swb[*]", f"fix awt all ave/time {avg} c_swt[*]",
            f"fix afb all ave/time {avg} c_fwb[*]", f"fix aft all ave/time {avg} c_fwt[*]",
            # flow-wall contacts; z < 0 is the bottom wall's half of the cell
            "compute kf flow contact/atom walls",
            "variable kb atom c_kf*(z<0)", "variable kt atom c_kf*(z>0)",
            "variable ob atom (c_kf>=1)*(z<0)", "variable ot atom (c_kf>=1)*(z>0)",
            "variable mb atom (c_kf>=2)*(z<0)", "variable mt atom (c_kf>=2)*(z>0)",
            f"compute skf flow reduce sum {' '.join(_CONTACT_VALUES)}",
            # sampled about every contact time: a flow-wall contact lasts sqrt(2) of one,
            # so the mean count is as sharp (the arrivals below invoke the compute more often)
            f"fix akf all ave/time {_contact_avg(nevery, nrep, block_steps)} c_skf[*]",
            # arrivals at each wall: flow spheres touching it now and not one sample ago
            # (the previous state kept by store/state, defined after the average so that
            # the average reads it before it is updated)
            "variable on atom c_kf>=1",
            "variable arb atom v_on*(f_kprev<1)*(z<0)", "variable art atom v_on*(f_kprev<1)*(z>0)",
            "compute sarr flow reduce sum v_arb v_art",
            f"fix aarr all ave/time {arrival_every} {block_steps // arrival_every} {block_steps} c_sarr[*]",
            f"fix kprev flow store/state {arrival_every} v_on",
            "compute pl flow pair/local dist",
            "compute dmin flow reduce min c_pl inputs local",
            "compute dave flow reduce ave c_pl inputs local",
            "thermo_modify lost error",
            "run 0 post no"]


#: the arrivals at the wall are sampled at least this many times per flow-wall contact
#: time: a sphere that leaves the wall and touches it again between two samples is
#: one arrival, and a sliding contact shorter than the interval can fall between two.
#: Measured: in an elastic gas at nu = 0.3 and T = 1, sampling 14, 3.5, 2 and 1.4
#: times per contact missed 0, 0.24, 0.58 and 0.95 % of the arrivals counted every
#: step; in the sheared cell nu_mean = 0.3, e = 0.95, 3.5 times missed 0.74 % of
#: those counted 14 times (at nu_mean = 0.15, e = 0.8 none)
ARRIVAL_SAMPLES_PER_CONTACT = 7.0


def arrival_interval(nevery: int, nrep: int, t_cw_steps: float) -> int:
    """Steps between the samples of the arrival count: the largest multiple k nevery
    (k dividing nrep, so that a block holds whole samples) at most
    t_cw / ``ARRIVAL_SAMPLES_PER_CONTACT``; nevery where none is."""
    ks = [k for k in range(1, nrep + 1)
          if nrep % k == 0 and k * nevery <= t_cw_steps / ARRIVAL_SAMPLES_PER_CONTACT]
    return nevery * max(ks, default=1)


def _contact_avg(nevery: int, nrep: int, block_steps: int) -> str:
    """Nevery Nrepeat Nfreq of the contact counts' average: every k nevery steps,
    k the largest divisor of nrep up to 10."""
    k = max(d for d in range(1, 11) if nrep % d == 0)
    return f"{k * nevery} {nrep // k} {block_steps}"


def run_lammps_couette(*, L: float, Lx: float, Ly: float, U: float, wall_diameter: float, spacing: float,
                       lattice: str, n_flow: int, contact: SpringDashpot, wall_contact: SpringDashpot,
                       strain: float, dt_fraction: float, T0: float, seed, block_strain: float,
                       n_bins: int, z_central: float, wall_layer: float, layer_height: float | None = None,
                       progress=None) -> dict:
    """Run one Couette simulation and return the raw block series.

    Returns a dict with, per block b (n blocks): ``prof_count`` (n, n_bins)
    mean count per bin, ``prof`` (n, n_bins, 15) the atom averages of
    (vx, vy, vz, vxx, vyy, vzz, vxy, vxz, vyz, W1..W6) in each bin (W the
    per-atom pair virial of ``compute stress/atom``, stress*volume, in LAMMPS's
    order xx, yy, zz, xy, xz, yz), ``mid`` (n, 16) the mean sums over the
    central region of (1, vx, vy, vz, vxx, ..., vyz, W1..W6), ``wall_bottom``
    and ``wall_top`` (n, 7) the mean sums over each wall layer of (1, vx, vy,
    vz, vxx, vyy, vzz), ``force_bottom`` and ``force_top`` (n, 3) the mean
    total force on each wall's atoms, ``overlap_max``/``overlap_mean``
    (flow-flow pairs, at each block end), ``strain`` (n,), and the run
    parameters.  ``wall_layer`` is the height above the wall-centre plane
    below which a flow centre counts as in the wall layer.  ``wall_contacts``
    (n, 6): the mean number of flow-wall contacts at the bottom and top wall,
    of flow spheres touching each wall, and of those touching two or more wall
    spheres.  ``wall_arrivals`` (n, 2): the mean number, per sample ``arrival_every``
    steps apart, of flow spheres that touch the bottom and the top wall and did
    not at the previous sample (arrivals: one per hard-sphere collision).
    ``layer``: the snapshots of :func:`_layer_snapshot` at each block
    end, rows (block, side, x, y, h, v_x, v_y, v_z) in the wall's frame (side 0
    bottom, 1 top); centres below ``layer_height`` (default ``wall_layer``).
    """
    from .._lammps import lammps_module, new_lammps, read_overlaps
    lmod = lammps_module()       # DemUnavailable (one line, exit 2) without the dem extra
    LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR = lmod.LMP_STYLE_GLOBAL, lmod.LMP_TYPE_VECTOR

    L, Lx, Ly, U, z_central, wall_layer = (float(a) for a in (L, Lx, Ly, U, z_central, wall_layer))
    rng = np.random.default_rng(seed)
    dt = contact.contact_time / dt_fraction
    nevery = max(1, int(round(dt_fraction / 10.0)))      # samples t_c/10 apart
    shear_rate = 2.0 * U / L
    steps_per_strain = 1.0 / (shear_rate * dt)
    block_steps = max(nevery, nevery * int(round(block_strain * steps_per_strain / nevery)))
    n_blocks = max(4, int(math.ceil(strain * steps_per_strain / block_steps)))
    nrep = block_steps // nevery
    dz = L / n_bins
    skin = 0.3
    arrival_every = arrival_interval(nevery, nrep, wall_contact.contact_time / dt)

    tmp = tempfile.TemporaryDirectory(prefix="granmc-couette-")
    prof_file = os.path.join(tmp.name, "profile.txt")
    lmp = new_lammps()
    t0 = time.perf_counter()
    try:
        nw, _ = _create_cell(lmp, L=L, Lx=Lx, Ly=Ly, U=U, wall_diameter=wall_diameter, spacing=spacing,
                             lattice=lattice, n_flow=n_flow, T0=T0, rng=rng)
        counted = _count(lmp, "flow")
        if counted != n_flow or _count(lmp, "wallb") != nw or _count(lmp, "wallt") != nw:
            raise RuntimeError(f"LAMMPS holds {counted} flow spheres, {n_flow} requested")
        for cmd in _run_cmds(contact, wall_contact, L=L, dt=dt, skin=skin, dz=dz, nevery=nevery,
                             nrep=nrep, block_steps=block_steps, prof_file=prof_file,
                             z_central=z_central, wall_layer=wall_layer, U=U,
                             arrival_every=arrival_every):
            lmp.command(cmd)
        nprof = len(_PROF_VALUES)
        mid = np.empty((n_blocks, len(_MID_VALUES)))
        wb = np.empty((n_blocks, len(_WALL_VALUES)))
        wt = np.empty((n_blocks, len(_WALL_VALUES)))
        fb = np.empty((n_blocks, 3))
        ft = np.empty((n_blocks, 3))
        ov_max = np.empty(n_blocks)
        ov_mean = np.empty(n_blocks)
        ncon = np.empty(n_blocks)
        kw = np.empty((n_blocks, len(_CONTACT_VALUES)))
        arrivals = np.empty((n_blocks, 2))
        snaps = []
        h_snap = wall_layer if layer_height is None else float(layer_height)

        def vec(fid, n):
            return [lmp.extract_fix(fid, LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR, i) for i in range(n)]

        for b in range(n_blocks):
            lmp.command(f"run {block_steps} post no" if b == 0 else f"run {block_steps} pre no post no")
            mid[b] = vec("amid", len(_MID_VALUES))
            wb[b] = vec("awb", len(_WALL_VALUES))
            wt[b] = vec("awt", len(_WALL_VALUES))
            fb[b] = vec("afb", 3)
            ft[b] = vec("aft", 3)
            ncon[b], ov_max[b], ov_mean[b] = read_overlaps(lmp)
            kw[b] = vec("akf", len(_CONTACT_VALUES))
            arrivals[b] = vec("aarr", 2)
            snaps.append(_layer_snapshot(lmp, b, (b + 1) * block_steps * dt, L=L, Lx=Lx, U=U, height=h_snap))
            if progress is not None:
                progress((b + 1) * block_steps / steps_per_strain, strain)
        counted_end = _count(lmp, "flow")
        if counted_end != n_flow:
            raise RuntimeError(f"{n_flow - counted_end} flow spheres were lost during the run")
    finally:
        wall = time.perf_counter() - t0
        lmp.close()
    arr = _read_chunk_file(prof_file, n_bins, 3 + nprof)
    tmp.cleanup()
    if arr.shape[0] != n_blocks:
        raise RuntimeError(f"the profile file holds {arr.shape[0]} blocks, {n_blocks} were run")
    # columns: chunk id, bin coordinate, Ncount, values
    z_bins = arr[0, :, 1].copy()
    prof_count = arr[:, :, 2].copy()
    prof = arr[:, :, 3:].copy()
    return dict(prof_count=prof_count, prof=prof, mid=mid, wall_bottom=wb, wall_top=wt,
                force_bottom=fb, force_top=ft, overlap_max=ov_max, overlap_mean=ov_mean, contacts=ncon,
                wall_contacts=kw, wall_arrivals=arrivals, arrival_every=arrival_every,
                layer=np.concatenate(snaps), layer_height=h_snap,
                strain=np.arange(1, n_blocks + 1) * block_steps / steps_per_strain, z_bins=z_bins,
                steps=n_blocks * block_steps, dt=dt, block_steps=block_steps, nevery=nevery,
                n_flow=counted, n_wall=2 * nw, seconds=wall, bin_width=dz)


def _layer_snapshot(lmp, block: int, t: float, *, L: float, Lx: float, U: float, height: float) -> np.ndarray:
    """Rows (block, side, x, y, h, v_x, v_y, v_z) of the flow spheres whose centres
    lie below ``height`` above a wall-centre plane, in that wall's frame: x
    shifted back by the wall's displacement u_w t (``fix move linear`` moves
    every wall sphere by exactly that, so the wall's sites are those of
    :func:`wall_sites`) and wrapped into [0, Lx); v_x - u_w; h the height above
    the wall-centre plane.  Side 0 is the bottom wall, 1 the top."""
    n = int(lmp.get_natoms())
    typ = np.asarray(lmp.numpy.extract_atom("type")[:n])
    x = np.asarray(lmp.numpy.extract_atom("x")[:n])[typ == 1]
    v = np.asarray(lmp.numpy.extract_atom("v")[:n])[typ == 1]
    out = []
    for side, uw, h in ((0, -U, x[:, 2] + 0.5 * L), (1, U, 0.5 * L - x[:, 2])):
        sel = h < height
        k = int(sel.sum())
        rows = np.empty((k, 8))
        rows[:, 0], rows[:, 1] = block, side
        rows[:, 2] = np.mod(x[sel, 0] - uw * t, Lx)
        rows[:, 3] = x[sel, 1]
        rows[:, 4] = h[sel]
        rows[:, 5] = v[sel, 0] - uw
        rows[:, 6:8] = v[sel, 1:3]
        out.append(rows)
    return np.concatenate(out)


def _read_chunk_file(path: str, n_chunks: int, n_cols: int) -> np.ndarray:
    """The blocks of a ``fix ave/chunk`` file: (n_blocks, n_chunks, n_cols) (comment lines
    skipped; each block is a 'timestep n_chunks total_count' line and n_chunks rows)."""
    rows = []
    with open(path) as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.startswith("#")]
    i = 0
    while i < len(lines):
        head = lines[i].split()
        if len(head) != 3 or int(head[1]) != n_chunks:
            raise RuntimeError(f"unexpected block header in {path}: {lines[i]!r}")
        block = np.loadtxt(lines[i + 1: i + 1 + n_chunks], ndmin=2)
        if block.shape != (n_chunks, n_cols):
            raise RuntimeError(f"unexpected block shape {block.shape} in {path}")
        rows.append(block)
        i += 1 + n_chunks
    return np.array(rows).reshape(-1, n_chunks, n_cols)


def wall_restitution(e_wall: float, stiffness: float, *, U: float = 1.0, wall_diameter: float = 1.0,
                     dt_fraction: float = 50.0, phases: int = 20, wall_mass: float = WALL_MASS,
                     e_flow: float = 0.9) -> np.ndarray:
    """Measured restitution of head-on collisions of a moving wall sphere with a resting flow sphere.

    ``phases`` pairs in separate lanes: a wall sphere (type 2, mass ``wall_mass``,
    moved by ``fix move linear U 0 0``, exactly as in :func:`run_lammps_couette`)
    runs at U along x into a resting flow sphere; pair i starts at a gap of
    U dt (5 + (i + 1/2)/phases), spreading the first contact over one step.
    The time step is the cell's: the flow-flow contact time at ``e_flow`` over
    ``dt_fraction``.  In the wall's frame the flow sphere comes in at -U and
    leaves at e_w U, so e_w = v'/U - 1 for each pair (returned, length ``phases``).
    With ``wall_mass`` = 1 the wall collides as an equal partner.
    """
    from .._lammps import new_lammps

    flow = SpringDashpot(stiffness, e_flow)
    wall = SpringDashpot(stiffness, e_wall, mass=2.0)
    dt = flow.contact_time / dt_fraction
    c = 0.5 * (1.0 + wall_diameter)
    lmp = new_lammps()
    try:
        for cmd in ["units lj", "atom_style sphere", "boundary f f f", "comm_modify vel yes",
                    "atom_modify map array",
                    f"region box block -5 {5 + 3 * U * dt_fraction * dt + 5!r} 0 {3 * phases} -5 5",
                    "create_box 2 box"]:
            lmp.command(cmd)
        xw, xf = [], []
        for i in range(phases):
            gap = U * dt * (5 + (i + 0.5) / phases)
            xw += [-(c + gap), 3 * i + 1.5, 0.0]
            xf += [0.0, 3 * i + 1.5, 0.0]
        lmp.create_atoms(phases, list(range(1, phases + 1)), [2] * phases, xw, [U, 0.0, 0.0] * phases)
        lmp.create_atoms(phases, list(range(phases + 1, 2 * phases + 1)), [1] * phases, xf, [0.0] * (3 * phases))
        for cmd in ["set type 1 diameter 1.0", f"set type 1 density {RHO_P!r}",
                    f"set type 2 diameter {float(wall_diameter)!r}", f"set type 2 mass {float(wall_mass)!r}",
                    "group flow type 1", "group walls type 2",
                    *_contact_cmds(flow, wall), "neighbor 0.5 bin", "fix integ flow nve",
                    f"fix mv walls move linear {U!r} 0 0", f"timestep {dt!r}",
                    f"run {int(6 + 3 * wall.contact_time / dt)}"]:
            lmp.command(cmd)
        n = 2 * phases
        ids = np.array(lmp.numpy.extract_atom("id")[:n])
        vx = np.array(lmp.numpy.extract_atom("v")[:n, 0])[np.argsort(ids)]
    finally:
        lmp.close()
    return vx[phases:] / U - 1.0
