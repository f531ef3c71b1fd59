"""The DEM shear cell's case: :class:`DemCouette`, plane Couette flow of
frictionless inelastic spheres between two bumpy walls (its inputs are
:data:`granmc.dem.cell.problem.DEM_COUETTE_INPUTS`), and the contact laws it
implies.

Public API of the shear cell::

    from granmc.dem import DemCouette, run_dem_couette
    case = DemCouette(nu_mean=0.3, e=0.9, e_wall=0.8, L=10, U=5, Lx=7, Ly=7, strain=30)
    res = run_dem_couette(case)
    res.S, res.S_stderr, res.S_over_N, res.profiles["T"], res.walls["bottom"]["slip"]
    res.to_dict()

The set-up and the LAMMPS run are :mod:`granmc.dem.cell.engine`, the analysis
and the result :mod:`granmc.dem.cell.analysis`, the runner
:mod:`granmc.dem.cell.run`; the contact law and the steady-state statistics
are shared with the homogeneous engine (:mod:`granmc.dem.contact`,
:mod:`granmc.series`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ...errors import InputError
from ...theory.state import check_int, check_real
from ..contact import DEFAULT_STIFFNESS, SpringDashpot
from .engine import flow_sites, hole_radius, lattice_commensurate, lowest_centre_height

__all__ = ["DemCouette", "PASS_MARGIN"]

#: a spacing is refused when a flow sphere at the centre of a hole would overlap the
#: wall spheres around it by less than this (sigma): soft contacts overlap by a few
#: 0.01 sigma, so a smaller margin would let fast spheres squeeze through
PASS_MARGIN = 0.05

#: the most flow spheres a shear cell may hold (the docs' cells hold 100-400)
MAX_FLOW_SPHERES = 1e6

@dataclass(frozen=True)
class DemCouette:
    """Plane Couette flow of frictionless inelastic spheres (sigma = m = 1) between bumpy walls.

    Parameters
    ----------
    e : float
        Flow-flow normal restitution, 0 < e < 1.
    e_wall : float
        Flow-wall normal restitution e_w, 0 < e_w <= 1 (the wall spheres are
        immovable: infinite mass).
    L : float
        Gap between the wall-sphere centre planes (z = -L/2 and z = +L/2).
    U : float
        Wall speed: the bottom wall moves at -U, the top at +U in x (> 0).
    Lx, Ly : float
        Periodic lengths in x and y; commensurate with the wall lattice.
    nu_mean : float, optional
        Mean solid fraction N (pi/6) / (Lx Ly (L - wall_diameter)) (the volume
        between the centre planes less one wall radius at each side); N is
        rounded to the nearest integer (the exact value is ``nu_actual``).
    particles : int, optional
        Number of flow spheres N instead of ``nu_mean`` (give exactly one).
    wall_diameter : float
        sigma_w, in (0, 10].
    wall_spacing : float
        Lattice spacing s of the wall spheres (nearest-neighbour distance).
    wall_lattice : str
        ``"square"`` or ``"hexagonal"`` (triangular).
    stiffness : float, optional
        k_n of every contact; default ``DEFAULT_STIFFNESS * (2U/L)**2`` (the
        homogeneous engine's default at the nominal shear rate).
    strain : float
        Nominal strain 2 U t / L of the run.  The default is eight relaxation
        times of the central shear stress (tau = 19-21 measured at nu_mean 0.3,
        e 0.8, L 10; docs/walls.md, "Steady state"): four cut, four kept.
    max_strain : float, optional
        While the run is not steady (``DemCouetteResult.is_steady``), it is rerun
        with the same seeds -- an extension of the same trajectories -- at the
        strain its measured relaxation asks for (at least twice the last), up to
        this strain.
    replicas : int
        Independent runs R (default 4: the within-run SEs of N and of the slip
        are too small, docs/dem.md); seeds, SEs and Student-t dof as in ``DemShear``.
    seed : int
        Seed of the start positions and velocities.
    dt_fraction : float
        dt = t_c / dt_fraction, t_c the flow-flow contact time (>= 10).
    block_strain : float
        Nominal strain per averaging block.
    bin_width : float
        Width of the z bins of the profiles (the number of bins is L/bin_width rounded).
    wall_band : float
        The central region, where S and N are measured, is ``|z| <= (L - sigma_w)/2 - wall_band``.
    """

    e: float
    e_wall: float
    L: float
    U: float
    Lx: float
    Ly: float
    nu_mean: float | None = None
    particles: int | None = None
    wall_diameter: float = 1.0
    wall_spacing: float = 1.0
    wall_lattice: str = "square"
    stiffness: float | None = None
    strain: float = 160.0
    max_strain: float | None = None
    replicas: int = 4
    seed: int = 0
    dt_fraction: float = 50.0
    block_strain: float = 0.1
    bin_width: float = 0.25
    wall_band: float = 2.0

    def __post_init__(self):
        # the ranges are the inputs' own (granmc.dem.cell.problem.DEM_COUETTE_INPUTS), written once
        from .problem import DEM_COUETTE_INPUTS
        for inp in DEM_COUETTE_INPUTS:
            v = getattr(self, inp.dest)
            if v is None or inp.dest in ("nu_mean", "particles"):
                continue              # checked below, with the one-of rule
            if inp.type == "int":
                check_int(inp.dest, v, int(inp.lo))
            elif inp.type == "float":
                check_real(inp.dest, v, lo=inp.lo, hi=inp.hi, lo_open=inp.lo_open, hi_open=inp.hi_open)
            elif v not in inp.allowed():
                raise InputError(f"{inp.dest} must be one of {', '.join(inp.allowed())}, got {v!r}")
        if self.max_strain is not None and self.max_strain < self.strain:
            raise InputError(f"max_strain must be >= strain={self.strain:g}, got {self.max_strain:g}")
        if self.block_strain * 8 > self.strain:
            raise InputError(f"strain must be at least 8 blocks of block_strain={self.block_strain:g}, "
                             f"got strain={self.strain:g}")
        # the wall: no flow sphere may pass between wall spheres
        reach = 0.5 * (1.0 + self.wall_diameter)
        r = hole_radius(self.wall_spacing, self.wall_lattice)
        if r > reach - PASS_MARGIN:
            smax = (reach - PASS_MARGIN) * (math.sqrt(2.0) if self.wall_lattice == "square" else math.sqrt(3.0))
            raise InputError(
                f"wall_spacing={self.wall_spacing:g} lets a flow sphere pass between the wall spheres "
                f"(hole radius {r:.3g} sigma against the contact distance {reach:.3g} sigma, margin "
                f"{PASS_MARGIN:g}); wall_spacing must be in (0, {smax:.4g}] for a {self.wall_lattice} lattice "
                f"of wall_diameter={self.wall_diameter:g}")
        lattice_commensurate(self.Lx, self.Ly, self.wall_spacing, self.wall_lattice)
        # the gap
        if self.L - self.wall_diameter < 2.0:
            raise InputError(f"L={self.L:g} is too narrow for the flow spheres: L must be at least "
                             f"wall_diameter + 2 = {self.wall_diameter + 2:g} (two flow layers between the "
                             "wall-sphere tops)")
        if self.z_central < 0.5:
            raise InputError(f"the central region is empty: L={self.L:g} needs L >= wall_diameter + "
                             f"2 wall_band + 1 = {self.wall_diameter + 2 * self.wall_band + 1:g} "
                             f"(or a smaller wall_band, now {self.wall_band:g})")
        # the load
        if (self.nu_mean is None) == (self.particles is None):
            if self.nu_mean is None:
                raise InputError("give nu_mean or particles (the number of flow spheres)")
            raise InputError("give nu_mean or particles, not both: nu_mean fixes particles = "
                             "nu_mean Lx Ly (L - wall_diameter) / (pi/6)")
        if self.nu_mean is not None:
            check_real("nu_mean", self.nu_mean, lo=0.0, hi=0.6, lo_open=True)
        else:
            check_int("particles", self.particles, 20)
        # the cell's size in spheres, before anything is built for it (L = 1e300 spun the
        # start lattice's loop forever)
        n_est = (self.nu_mean * self.flow_volume / (math.pi / 6.0) if self.nu_mean is not None
                 else float(self.particles))
        if not n_est <= MAX_FLOW_SPHERES:
            raise InputError(f"this cell holds {n_est:.3g} flow spheres; at most {MAX_FLOW_SPHERES:.0e} "
                             "(a LAMMPS run of more would not end on this scale): a smaller Lx, Ly or L")
        if self.n_flow < 20:
            raise InputError(f"nu_mean={self.nu_mean:g} gives {self.n_flow} flow spheres in this cell; "
                             "at least 20 are needed (raise nu_mean, Lx, Ly or L)")
        flow_sites(self.n_flow, self.Lx, self.Ly, self.L, self.wall_diameter, None)   # fits the start lattice

    # -- derived ---------------------------------------------------------
    @property
    def flow_volume(self) -> float:
        """Lx Ly (L - sigma_w): the volume of the nu_mean definition."""
        return self.Lx * self.Ly * (self.L - self.wall_diameter)

    @property
    def n_flow(self) -> int:
        """The number of flow spheres."""
        if self.particles is not None:
            return int(self.particles)
        return int(round(self.nu_mean * self.flow_volume / (math.pi / 6.0)))

    @property
    def nu_actual(self) -> float:
        """N (pi/6) / (Lx Ly (L - sigma_w)) with the integer N."""
        return self.n_flow * math.pi / 6.0 / self.flow_volume

    @property
    def shear_rate(self) -> float:
        """The nominal shear rate 2U/L."""
        return 2.0 * self.U / self.L

    @property
    def z_central(self) -> float:
        """Half-width of the central region."""
        return 0.5 * (self.L - self.wall_diameter) - self.wall_band

    @property
    def n_bins(self) -> int:
        return max(4, int(round(self.L / self.bin_width)))

    @property
    def h_min(self) -> float:
        """Lowest height of a flow centre above a wall-centre plane."""
        return lowest_centre_height(self.wall_diameter, self.wall_spacing, self.wall_lattice)

    @property
    def wall_layer(self) -> float:
        """Height above a wall-centre plane below which a flow centre is in the wall layer
        (one diameter above the lowest reachable height)."""
        return self.h_min + 1.0

    def contact(self) -> SpringDashpot:
        """The flow-flow spring-dashpot (m_eff = 1/2)."""
        k = self.stiffness if self.stiffness is not None else DEFAULT_STIFFNESS * self.shear_rate ** 2
        return SpringDashpot(float(k), self.e)

    def wall_contact(self) -> SpringDashpot:
        """The flow-wall spring-dashpot: same k_n, tuned to e_w with m_eff = 1 (immovable wall)."""
        return SpringDashpot(self.contact().stiffness, self.e_wall, mass=2.0)

    def start_temperature(self) -> float:
        """T of the start: J&S's homogeneous-shear T (alpha = 1) at the nominal rate,
        (2 + 1) gamma_dot^2 / (30 (1 - e)); only shortens the transient."""
        return 3.0 * self.shear_rate ** 2 / (30.0 * (1.0 - self.e))

    def to_dict(self) -> dict:
        return asdict(self)

    def replica_seeds(self) -> list:
        """As :meth:`granmc.dem.DemShear.replica_seeds`."""
        if self.replicas == 1:
            return [self.seed]
        return np.random.SeedSequence(self.seed).spawn(self.replicas)
