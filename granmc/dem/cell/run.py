"""Running a shear-cell DEM case: :func:`run_dem_couette` (LAMMPS runs, one
per replica, each analysed by :mod:`granmc.dem.cell.analysis`, then combined)."""
from __future__ import annotations

import math
import warnings as _warnings

import numpy as np

from ...errors import InputError, ValidityWarning, WarningRecord
from .analysis import (MAX_ADVANCE, RELAX_CUTS, STEADINESS, STEADY_Z, _SCALARS, _analyse, _build,
                       DemCouetteResult, diffusion_time, relaxation, shear_series)
from .case import DemCouette
from .layer import GAP_EDGES

__all__ = ["run_dem_couette"]


def _pooled(done, key) -> tuple[float, float]:
    """(mean_r value_r, sqrt(sum_r se_r^2) / R): the replica mean of ``key`` with the
    replicas' within-run SEs pooled (``done``: the replicas' (values, stderrs, ...))."""
    R = len(done)
    return (sum(d[0][key] for d in done) / R,
            math.sqrt(sum(d[1][key] ** 2 for d in done)) / R)


def _pooled_z(done, key) -> float:
    m, s = _pooled(done, key)
    return m / s if s > 0 else 0.0


def layer_height(case: DemCouette) -> float:
    """Height above a wall-centre plane below which the run's snapshots keep the flow
    centres: the wall layer, and at least the gap bins of the density at contact
    above the highest contact point (:mod:`granmc.dem.cell.layer`)."""
    return max(case.wall_layer, 0.5 * (1.0 + case.wall_diameter) + float(GAP_EDGES[-1]))


def run_dem_couette(case: DemCouette, progress=None) -> DemCouetteResult:
    """Run the shear cell ``case`` (:func:`_run_once`), extended while it is not
    steady up to ``case.max_strain``: rerun with the same seeds (the same
    trajectories, longer) at the strain its measured relaxation asks for, at
    least twice the last; the result's ``steadiness["strains"]`` lists them."""
    import dataclasses
    strains = [case.strain]
    while True:
        with _warnings.catch_warnings(record=True) as caught:
            _warnings.simplefilter("always")
            r = _run_once(case, progress)
        if r.is_steady or case.max_strain is None or case.strain >= case.max_strain:
            for w in caught:          # the final run's warnings only
                _warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            break
        relax = r.steadiness.get("relaxation")
        need = 2 * case.strain
        tau = relax["tau"] if relax is not None else r.steadiness.get("diffusion_time")
        if tau is not None:
            need = max(need, 1.25 * 2 * RELAX_CUTS * tau)
        case = dataclasses.replace(case, strain=min(case.max_strain, need))
        strains.append(case.strain)
    r.steadiness["strains"] = strains
    return r


def _run_once(case: DemCouette, progress=None) -> DemCouetteResult:
    """Run the shear cell ``case`` with LAMMPS and analyse it.

    With ``case.replicas`` = R >= 2, R independent runs seeded by
    :meth:`DemCouette.replica_seeds`; every value (profiles included) is the
    mean of the R replica values and its SE the between-replica sd/sqrt(R)
    (Student t with R - 1 dof, ``se_dof``).  Warnings of the single runs
    (``not-steady``, ``few-samples``, ``soft-contact``) are merged, each code
    once with ``where.replicas`` = the number of replicas that raised it;
    ``layering``, ``inhomogeneous`` are judged on the final profiles.
    ``progress(strain_done, strain_total)`` is called after every block.
    Raises :class:`~granmc.dem.DemUnavailable` when lammps is missing.
    """
    from .engine import run_lammps_couette

    if not isinstance(case, DemCouette):
        raise InputError(f"case must be a DemCouette, got {type(case).__name__}")
    R = case.replicas
    runs = []
    for r, seed in enumerate(case.replica_seeds()):
        prog = None
        if progress is not None:
            prog = (lambda done, total, r=r: progress(r * total + done, R * total))
        raw = run_lammps_couette(
            L=case.L, Lx=case.Lx, Ly=case.Ly, U=case.U, wall_diameter=case.wall_diameter,
            spacing=case.wall_spacing, lattice=case.wall_lattice, n_flow=case.n_flow,
            contact=case.contact(), wall_contact=case.wall_contact(), strain=case.strain,
            dt_fraction=case.dt_fraction, T0=case.start_temperature(), seed=seed,
            block_strain=case.block_strain, n_bins=case.n_bins, z_central=case.z_central,
            wall_layer=case.wall_layer, layer_height=layer_height(case), progress=prog)
        runs.append(raw)
    # the relaxation time of the central S, measured on the replicas' mean series:
    # the cut keeps RELAX_CUTS of them out
    relax = relaxation(runs[0]["strain"], np.mean([shear_series(case, raw)[0] for raw in runs], axis=0))
    min_cut = 0
    if relax is not None:
        min_cut = int(np.searchsorted(runs[0]["strain"], RELAX_CUTS * relax["tau"]))
    # then the cut moves on while the pooled drift tests fail (the MSER cut can fall
    # inside the velocity profile's slow relaxation): the same advance for every replica
    for advance in range(MAX_ADVANCE + 1):
        done = [_analyse(case, raw, advance, min_cut) for raw in runs]
        if all(abs(_pooled_z(done, k)) <= STEADY_Z for k in ("drift_S", "drift_S_wall")):
            break
    runs = [(val, se, dict(info, z_bins=raw["z_bins"]), warns, raw)
            for (val, se, info, warns), raw in zip(done, runs)]
    # where the fit finds no transient, the continuum's diffusion time is the floor
    tau_floor = None
    if relax is None:
        nu_c = float(np.mean([r[0]["nu_centre"] for r in runs]))
        T_c = float(np.mean([r[0]["T_centre"] for r in runs]))
        if nu_c > 0 and T_c > 0:
            tau_floor = diffusion_time(case, nu_c, T_c)
    if R == 1:
        val, se, info, warns, raw = runs[0]
        return _build(case, val, se, [info], list(warns), R=1, series=raw, relax=relax, tau_floor=tau_floor)
    vals = {k: np.array([r[0][k] for r in runs], dtype=float) for k in runs[0][0]}
    val = {k: v.mean(axis=0) for k, v in vals.items()}
    se = {k: v.std(axis=0, ddof=1) / math.sqrt(R) for k, v in vals.items()}
    se["overlap_mean"] = se["overlap_max"] = math.nan
    val["overlap_max"] = float(vals["overlap_max"].max())
    warnings, firsts, counts = [], {}, {}
    for r in runs:
        for w in r[3]:
            firsts.setdefault(w.code, w)
            counts[w.code] = counts.get(w.code, 0) + 1
    for code, w in firsts.items():
        warnings.append(WarningRecord(code, f"in {counts[code]} of {R} replicas: {w.message}", value=w.value,
                                      limit=w.limit, where=dict(w.where or {}, replicas=counts[code])))
    means = {k: vals[k].tolist() for k in _SCALARS}
    reps = None
    with _warnings.catch_warnings():     # the replicas' own records, without re-issuing them
        _warnings.simplefilter("ignore", ValidityWarning)
        reps = [_build(case, r[0], r[1], [r[2]], list(r[3]), R=1) for r in runs]
    within = {k: np.sqrt(np.sum(np.array([r[1]["profile_" + k] for r in runs]) ** 2, axis=0)) / R
              for k in ("nu", "u")}
    # the steadiness tests pool the replicas' within-run SEs (many blocks each): a
    # between-replica SE has R - 1 dof, no power for a 3-SE test at R = 2
    within_scalar = {k: _pooled(runs, k)[1] for k in STEADINESS}
    return _build(case, val, se, [r[2] for r in runs], warnings, R=R, dof=R - 1, replica_means=means, reps=reps,
                  relax=relax, tau_floor=tau_floor,
                  within=within, within_scalar=within_scalar)
