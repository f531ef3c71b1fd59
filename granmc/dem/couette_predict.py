"""Theory against the shear cell: the granmc Couette solution of a DEM cell.

For a :class:`~granmc.dem.couette.DemCouette` result, :func:`predict_cell`
solves the same cell (:func:`granmc.flow.couette_walls.solve_couette_walls`)
for every closure and wall model and compares it with the DEM:

* ``bumpy`` walls (:class:`granmc.flow.bumpy.BumpyWall`, the cell's own
  geometry and e_w): **no fitted parameter**;
* ``johnson-jackson`` walls with the specularity phi fitted to the DEM slip
  (``"<closure>/johnson-jackson-fit"``, phi and its SE reported), and with the
  phi the bumpy model predicts at the DEM's wall density
  (``"<closure>/johnson-jackson-bumpy-phi"``).

Geometry: the DEM's ``L`` is the gap between the wall spheres' centre planes
and its ``nu_mean`` is taken over ``L - wall_diameter`` (a wall radius less at
each side); the continuum gap is that same ``L - wall_diameter``, so that the
two mean solid fractions are the same number.  The walls move at +-U.

Each entry holds ``S_over_N``, ``N``, ``slip``, ``T_centre`` and ``T_wall`` as
``{predicted, dem, dem_stderr, rel_dev, z}`` (z on the normal scale, Student t
normal-equivalent with the DEM's replica dof) and ``profile_rms`` (RMS
deviations of nu, u/U and T/T_centre over the bins outside the layered band).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConvergenceError, InputError

__all__ = ["predict_cell", "CLOSURES", "cell_problem_gap"]

CLOSURES = ("closed", "lun", "lun-collisional", "lun-mfix")


def cell_problem_gap(case) -> float:
    """The continuum gap of a DEM cell: ``L - wall_diameter`` (see the module docstring)."""
    return float(case.L - case.wall_diameter)


def _compare(pred, dem, se, dof):
    from ..integrals.estimator import normal_equivalent_z
    t = (pred - dem) / se if se and se > 0 else math.nan
    return dict(predicted=float(pred), dem=float(dem), dem_stderr=float(se),
                rel_dev=float((pred - dem) / dem) if dem else math.nan,
                z=float(normal_equivalent_z(t, dof)) if math.isfinite(t) else math.nan)


def _solve(closure, case, bottom, points):
    from ..flow.couette_walls import solve_couette_walls
    return solve_couette_walls(closure, L=cell_problem_gap(case), U=case.U, bottom=bottom, top=None,
                               nu_mean=case.nu_actual, points=points, propagate=False)


def _entry(sol, dem, case, dof) -> dict:
    w = dem.walls["bottom"]
    z = sol.z
    T_c = float(np.interp(0.0, z, sol.T))
    out = {"S_over_N": _compare(sol.S_over_N, dem.S_over_N, dem.S_over_N_stderr, dof),
           "N": _compare(sol.N, dem.N, dem.N_stderr, dof),
           "slip": _compare(sol.walls["bottom"]["slip"], w["slip"], w["slip_stderr"], dof),
           "T_centre": _compare(T_c, dem.centre["T"], dem.centre["T_stderr"], dof),
           "T_wall": _compare(sol.walls["bottom"]["T"], w["T"], w["T_stderr"], dof)}
    prof = dem.profiles
    zd = np.asarray(prof["z"], float)
    band = max(dem.walls["bottom"]["layered_band"], dem.walls["top"]["layered_band"])
    half = 0.5 * case.L
    keep = (np.abs(zd) <= half - band) & (np.abs(zd) <= 0.5 * cell_problem_gap(case))
    rms = {}
    if keep.any():
        for k, scale in (("nu", 1.0), ("u", case.U), ("T", dem.centre["T"])):
            pred = np.interp(zd[keep], z, getattr(sol, k))
            d = (pred - np.asarray(prof[k], float)[keep]) / scale
            rms[k] = float(np.sqrt(np.mean(d * d)))
    out["profile_rms"] = rms
    return out


def _fit_phi(closure, case, dem, e_w, points):
    """phi of a Johnson-Jackson wall whose bottom slip equals the DEM's; its SE
    from the DEM slip's SE through d(slip)/d(phi)."""
    from scipy.optimize import brentq
    from ..flow.walls import JohnsonJacksonWall
    target = dem.walls["bottom"]["slip"]

    def slip(phi):
        return _solve(closure, case, JohnsonJacksonWall(phi, e_w), points).walls["bottom"]["slip"]
    lo, hi = 1e-3, 1.0
    f_lo, f_hi = slip(lo) - target, slip(hi) - target
    if f_lo * f_hi > 0:
        raise ConvergenceError(f"no specularity in [{lo:g}, {hi:g}] gives the DEM slip {target:.4g} "
                               f"(slip {f_lo + target:.4g} .. {f_hi + target:.4g})", "no_fit")
    phi = brentq(lambda p: slip(p) - target, lo, hi, xtol=1e-6, rtol=1e-8)
    h = max(1e-4, 1e-3 * phi)
    dslip = (slip(min(phi + h, 1.0)) - slip(max(phi - h, 1e-4))) / (min(phi + h, 1.0) - max(phi - h, 1e-4))
    se = abs(dem.walls["bottom"]["slip_stderr"] / dslip) if dslip else math.nan
    return phi, se


def predict_cell(case, dem, *, closures=CLOSURES, points: int = 121) -> dict:
    """Every closure's Couette solution of the DEM cell ``case`` beside the DEM
    result ``dem`` (a :class:`~granmc.dem.couette.DemCouetteResult`); keys
    ``"<closure>/<wall model>"``.  An entry whose solve fails holds ``error``."""
    from ..flow.bumpy import BumpyWall
    from ..flow.closures import make_closure
    from ..flow.walls import JohnsonJacksonWall
    dof = dem.se_dof if getattr(dem, "replicas", 1) > 1 else None
    e_w = case.e_wall
    out = {}
    for name in closures:
        cl = make_closure(name, case.e)
        bumpy = BumpyWall(case.wall_diameter, case.wall_spacing, e_w, case.wall_lattice)
        try:
            out[f"{name}/bumpy"] = _entry(_solve(cl, case, bumpy, points), dem, case, dof)
        except (ConvergenceError, InputError) as exc:
            out[f"{name}/bumpy"] = {"error": str(exc)}
        try:
            phi, se = _fit_phi(cl, case, dem, e_w, points)
            e = _entry(_solve(cl, case, JohnsonJacksonWall(phi, e_w), points), dem, case, dof)
            e["specularity"], e["specularity_stderr"] = phi, se
            out[f"{name}/johnson-jackson-fit"] = e
        except (ConvergenceError, InputError) as exc:
            out[f"{name}/johnson-jackson-fit"] = {"error": str(exc)}
        try:
            jj = JohnsonJacksonWall(0.5, e_w)
            nu_w = jj.resolved_params(cl)["nu_max"]
            phi_b = float(bumpy.equivalent_specularity(dem.walls["bottom"]["nu"], cl, nu_w))
            e = _entry(_solve(cl, case, JohnsonJacksonWall(min(phi_b, 1.0), e_w), points), dem, case, dof)
            e["specularity"] = phi_b
            out[f"{name}/johnson-jackson-bumpy-phi"] = e
        except (ConvergenceError, InputError) as exc:
            out[f"{name}/johnson-jackson-bumpy-phi"] = {"error": str(exc)}
    return out
