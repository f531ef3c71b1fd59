"""Running a homogeneous-shear DEM case: :func:`run_dem_shear` (LAMMPS runs,
one per replica, then :mod:`granmc.dem.shear.analysis`)."""
from __future__ import annotations

import warnings as _warnings

from ...errors import InputError, ValidityWarning
from .analysis import DemShearResult, analyse, combine_replicas
from .case import DemShear

__all__ = ["run_dem_shear"]


def run_dem_shear(case: DemShear, progress=None) -> DemShearResult:
    """Run ``case`` with LAMMPS and analyse it.

    With ``case.replicas`` = R >= 2, R independent runs seeded by
    :meth:`DemShear.replica_seeds`, combined by :func:`combine_replicas`.
    ``progress(strain_done, strain_total)`` is called after every block
    (strain counted over all replicas).
    Raises :class:`~granmc.dem.DemUnavailable` (an ImportError) with the
    install command when lammps is missing.
    """
    from .engine import run_lammps_shear

    if not isinstance(case, DemShear):
        raise InputError(f"case must be a DemShear, got {type(case).__name__}")
    contact = case.contact()
    T0 = case.js_temperature()
    R = case.replicas
    reps = []
    for r, seed in enumerate(case.replica_seeds()):
        prog = None
        if progress is not None:
            prog = (lambda done, total, r=r: progress(r * total + done, R * total))
        raw = run_lammps_shear(nu=case.nu, n_particles=case.particles, contact=contact,
                               shear_rate=case.shear_rate, strain=case.strain,
                               dt_fraction=case.dt_fraction, T0=T0, seed=seed,
                               block_strain=case.block_strain, progress=prog)
        if R == 1:
            return analyse(case, raw)
        with _warnings.catch_warnings():     # issued once, merged, by combine_replicas
            _warnings.simplefilter("ignore", ValidityWarning)
            reps.append(analyse(case, raw, lower_bound_warning=False))
    return combine_replicas(case, reps)
