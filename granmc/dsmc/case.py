"""One Enskog DSMC case: the homogeneous state, its inputs and their ranges."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from ..errors import InputError
from ..theory.g0 import get_g0
from ..theory.inputs import DENSEST_PACKING
from ..theory.state import check_int, check_real

__all__ = ["DsmcCase", "FLOWS"]

#: the homogeneous states the DSMC solves
FLOWS = ("shear", "cooling")


#: the decades either side of 1 that a run's temperature may span (speeds ~ 1e+-30)
TEMPERATURE_DECADES = 60
#: a run's blocks (each holds its tallies and histograms: about 0.5 kB per replica)
MAX_BLOCKS = 100_000
#: time steps per block (a step of time_step mean free times: 1e7 steps is days of a run)
MAX_BLOCK_STEPS = 10_000_000

@dataclass(frozen=True)
class DsmcCase:
    """A homogeneous state of inelastic hard spheres, solved by DSMC of the
    Enskog equation (docs/dsmc.md).  Reduced units m = sigma = 1.

    Parameters
    ----------
    flow : {"shear", "cooling"}
        ``shear``: uniform shear flow u_x = shear_rate * z, steady when viscous
        heating balances collisional cooling.  ``cooling``: the homogeneous
        cooling state, kept at temperature ``T`` by rescaling the velocities
        after every step (its scaled, stationary form).
    nu : float
        Solid fraction, below the g0 model's packing limit.
    e : float
        Normal restitution, 0 < e <= 1 (e = 1 only for ``cooling``: the
        elastic equilibrium, a check).
    g0 : str
        The contact value model (:mod:`granmc.theory.g0`); the Enskog
        collision rate carries g0(nu).
    nu_max : float, optional
        Divergence of the ``lun-savage`` g0.
    shear_rate : float
        a = du_x/dz (``shear``).
    T : float
        The temperature of the cooling state (``cooling``).
    particles : int
        Simulated particles N (>= 20).
    collisions : float
        Run length, in collisions per particle (the transient included).
    replicas : int
        Independent runs (streams spawned from ``seed``).
    seed : int
        The one seed.
    time_step : float
        dt in mean free times 1/nu_c(T) (nu_c the Maxwellian Enskog collision
        frequency, 4 sqrt(pi) n g0 sqrt(T)); 0 < time_step <= 0.5.
    block_collisions : float
        Collisions per particle per averaging block.
    alpha : float
        The anisotropy of the J&S prediction beside the DSMC (eq 36).
    """

    flow: str
    nu: float
    e: float
    g0: str = "carnahan-starling"
    nu_max: float | None = None
    shear_rate: float = 1.0
    T: float = 1.0
    particles: int = 1000
    collisions: float = 300.0
    replicas: int = 4
    seed: int = 0
    time_step: float = 0.05
    block_collisions: float = 2.0
    alpha: float = 1.0

    def __post_init__(self):
        if self.flow not in FLOWS:
            raise InputError(f"flow must be one of {', '.join(FLOWS)}, got {self.flow!r}")
        model = get_g0(self.g0, self.nu_max)
        check_real("nu", self.nu, lo=0.0, hi=min(model.nu_max, DENSEST_PACKING), lo_open=True,
                   hi_open=True)
        check_real("e", self.e, lo=0.0, hi=1.0, lo_open=True, hi_open=self.flow == "shear")
        check_real("shear_rate", self.shear_rate, lo=0.0, lo_open=True)
        check_real("T", self.T, lo=0.0, lo_open=True)
        check_int("particles", self.particles, lo=20)
        check_real("collisions", self.collisions, lo=0.0, lo_open=True)
        check_int("replicas", self.replicas, lo=1)
        check_int("seed", self.seed, lo=0)
        check_real("time_step", self.time_step, lo=0.0, hi=0.5, lo_open=True)
        check_real("block_collisions", self.block_collisions, lo=0.0, lo_open=True)
        check_real("alpha", self.alpha, lo=0.0)
        # speeds must stay far inside float64 (the kernel squares and sums them): the steady
        # temperature of shear is of order (shear_rate / (n g0))^2, a mean free path times
        # the shear rate, squared; the cooling state's is T
        lg = (2.0 * (math.log10(self.shear_rate) - math.log10(self.n * self.g0_value))
              if self.flow == "shear" else math.log10(self.T))
        if not -TEMPERATURE_DECADES <= lg <= TEMPERATURE_DECADES:
            what = (f"nu={self.nu:g} and shear_rate={self.shear_rate:g} give a steady temperature "
                    f"of order 1e{lg:+.0f}" if self.flow == "shear" else f"T={self.T:g}")
            fix = (f"a shear_rate near n g0 = {self.n * self.g0_value:.3g} makes it of order 1"
                   if self.flow == "shear" else "T = 1 sets the unit of speed")
            raise InputError(f"{what}, outside 1e-{TEMPERATURE_DECADES} .. 1e+{TEMPERATURE_DECADES}: "
                             f"rescale the units ({fix})")
        if self.block_collisions / self.time_step > MAX_BLOCK_STEPS:
            raise InputError(f"time_step={self.time_step:g} gives {self.block_collisions / self.time_step:.3g} "
                             f"time steps per block of block_collisions={self.block_collisions:g}; at most "
                             f"{MAX_BLOCK_STEPS:.0e} (time_step >= {self.block_collisions / MAX_BLOCK_STEPS:.3g})")
        if self.collisions / self.block_collisions > MAX_BLOCKS:
            raise InputError(f"collisions={self.collisions:g} gives {self.collisions / self.block_collisions:.3g} "
                             f"blocks of block_collisions={self.block_collisions:g}; at most {MAX_BLOCKS} "
                             "(raise block_collisions)")
        if self.collisions < 8 * self.block_collisions:
            raise InputError(f"collisions must be at least 8 blocks of block_collisions="
                             f"{self.block_collisions:g}, got {self.collisions:g}: too few blocks to "
                             "find the steady state")

    @property
    def n(self) -> float:
        """Number density 6 nu / pi."""
        return 6.0 * self.nu / math.pi

    @property
    def g0_value(self) -> float:
        return float(get_g0(self.g0, self.nu_max)(self.nu))

    def collision_frequency(self, T: float) -> float:
        """nu_c = 4 sqrt(pi) n g0 sqrt(T), the Enskog collision frequency per
        particle of a Maxwellian at T."""
        return 4.0 * math.sqrt(math.pi) * self.n * self.g0_value * math.sqrt(T)

    def to_dict(self) -> dict:
        d = asdict(self)
        if d["nu_max"] is None:
            del d["nu_max"]
        del d["T" if self.flow == "shear" else "shear_rate"]
        return d
