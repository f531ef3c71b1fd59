"""The homogeneous-shear DEM case: :class:`DemShear` (its inputs are
:data:`granmc.dem.shear.problem.DEM_INPUTS`), the contact law it implies and the
closures it is compared with."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ...errors import InputError
from ...theory.g0 import get_g0
from ...theory.state import check_int, check_real
from ..contact import DEFAULT_STIFFNESS, SpringDashpot
from ...flow.homogeneous import LUN_CLOSURES, predict_shear

__all__ = ["DemShear", "V_REF_FACTOR", "LUN_CLOSURES"]

# v_ref = V_REF_FACTOR sqrt(T) for max_overlap: only exp(-4) ~ 2% of collisions
# of a Maxwellian gas at T (normal speed density ~ g exp(-g^2/4T)) come faster
V_REF_FACTOR = 4.0


#: the longest run accepted, in time steps (the default stiffness takes about 1.6e4 per unit strain)
MAX_STEPS = 1e10

@dataclass(frozen=True)
class DemShear:
    """A homogeneous simple shear u_x = shear_rate * z of frictionless inelastic spheres.

    Parameters
    ----------
    nu : float
        Solid fraction, 0 < nu <= 0.6.
    e : float
        Normal restitution of a binary collision, 0 < e < 1.
    particles : int
        Number of spheres (>= 50).
    strain : float
        Total shear strain shear_rate * t (> 0).
    stiffness : float, optional
        k_n (force per unit overlap).  Default ``DEFAULT_STIFFNESS * shear_rate**2``.
    max_overlap : float, optional
        Instead of ``stiffness``: the largest overlap (in sigma) of a binary
        collision at normal speed 4 sqrt(T_JS), T_JS the J&S prediction at
        alpha (:mod:`granmc.flow.homogeneous`).
    shear_rate : float
        gamma_dot (> 0), default 1.
    seed : int
        Seed of positions and initial velocities.
    alpha : float
        The J&S anisotropy used for the J&S prediction (default 1).
    g0 : str
        The g0 model of every closure prediction (default "carnahan-starling";
        :func:`granmc.theory.g0.get_g0`).
    nu_max : float, optional
        Divergence of the ``lun-savage`` g0 (only with that model).
    dt_fraction : float
        Time step = contact time / dt_fraction (default 50, >= 10).
    block_strain : float
        Strain per averaging block (default 0.05).
    replicas : int
        Independent LAMMPS runs R (>= 1, default 4).  Replica r is seeded by
        ``numpy.random.SeedSequence(seed, spawn_key=(r,))`` (= the r-th child of
        ``SeedSequence(seed).spawn``).  With R >= 2 every reported value is the
        mean of the R replica means and its SE the between-replica standard
        deviation / sqrt(R), Student t with R - 1 dof (``se_dof``): honest, as
        it sees each run's own offset that within-run SEs miss (docs/dem.md).
        With R = 1 the within-run SEs are reported (``se-lower-bound``).
    """

    nu: float
    e: float
    particles: int = 1000
    strain: float = 200.0
    stiffness: float | None = None
    max_overlap: float | None = None
    shear_rate: float = 1.0
    seed: int = 0
    alpha: float = 1.0
    g0: str = "carnahan-starling"
    nu_max: float | None = None
    dt_fraction: float = 50.0
    block_strain: float = 0.05
    replicas: int = 4

    def __post_init__(self):
        # the ranges are the inputs' own (granmc.dem.shear.problem.DEM_INPUTS), written once
        from .problem import DEM_INPUTS
        for inp in DEM_INPUTS:
            v = getattr(self, inp.dest, None)
            if v is None or inp.type not in ("float", "int"):
                continue
            if inp.type == "int":
                check_int(inp.dest, v, int(inp.lo))
            else:
                check_real(inp.dest, v, lo=inp.lo, hi=inp.hi, lo_open=inp.lo_open, hi_open=inp.hi_open)
        self.g0_model().check(self.nu)     # refuses an unknown model, a stray nu_max, nu >= nu_max
        if self.stiffness is not None and self.max_overlap is not None:
            raise InputError("give stiffness or max_overlap, not both")
        # the run's length in LAMMPS steps (its time step is a fraction of the contact time):
        # LAMMPS counts steps in a 64-bit integer, and a run of more than MAX_STEPS would
        # not end anyway
        steps = self.strain / (self.shear_rate * self.contact().contact_time / self.dt_fraction)
        if not steps <= MAX_STEPS:
            raise InputError(f"the run would take {steps:.3g} time steps (strain {self.strain:g} at "
                             f"shear rate {self.shear_rate:g}, time step = contact time/"
                             f"{self.dt_fraction:g}); at most {MAX_STEPS:.0e}: a softer stiffness "
                             "(or max_overlap) or a shorter strain")
        if self.block_strain * 8 > self.strain:
            raise InputError(f"strain must be at least 8 blocks of block_strain={self.block_strain:g}, "
                             f"got strain={self.strain:g}")

    def g0_model(self):
        """The g0 model object of this case."""
        return get_g0(self.g0, self.nu_max)

    def js_temperature(self) -> float:
        from ...flow.closures import make_closure
        clo = make_closure("closed", self.e, self.alpha, g0=self.g0, nu_max=self.nu_max)
        return predict_shear(clo, self.nu, self.shear_rate).T

    def contact(self) -> SpringDashpot:
        """The spring-dashpot this case uses."""
        if self.max_overlap is not None:
            v = V_REF_FACTOR * math.sqrt(self.js_temperature())
            return SpringDashpot.for_overlap(self.e, self.max_overlap, v)
        k = self.stiffness if self.stiffness is not None else DEFAULT_STIFFNESS * self.shear_rate ** 2
        return SpringDashpot(float(k), self.e)

    def to_dict(self) -> dict:
        return asdict(self)

    def replica_seeds(self) -> list:
        """The SeedSequence of each replica: ``SeedSequence(seed).spawn(replicas)``, i.e.
        replica r has ``spawn_key=(r,)``.  A single run (replicas = 1) uses ``seed`` itself."""
        if self.replicas == 1:
            return [self.seed]
        return np.random.SeedSequence(self.seed).spawn(self.replicas)



