"""Theory against the shear cell: the granmc Couette solution of a DEM cell.

For a :class:`~granmc.dem.DemCouette` result, :func:`predict_cell`
solves the same cell (:func:`granmc.flow.couette_walls.solve_couette_walls`)
for every closure and wall model and compares it with the DEM:

* ``bumpy`` walls (:class:`granmc.flow.bumpy.BumpyWall`, the cell's own
  geometry and e_w): **no fitted parameter**; with the one-collision integrals
  (``"<closure>/bumpy"``), with the traced ones (``"<closure>/bumpy-traced"``,
  shadowing and every collision), and with the traced ones and the normal
  balance as the contact condition (``"<closure>/bumpy-traced-balance"``), each
  with the wall friction coefficient ``|tau_x|/tau_z`` and the normal traction
  beside the DEM's, and the wall's collisions (``collisions``: density at
  contact, collision rate, rate per unit contact density, impulse per
  collision, :meth:`granmc.flow.bumpy.BumpyWall.collisions`) beside the
  cell's measured ones (:mod:`granmc.dem.cell.layer`), at the solution's wall
  state and at the DEM's own (``collisions_at_dem_state``: the wall model alone);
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

The predicted values are the DEM's observables computed from the continuum
profiles (:func:`pooled`), not point values:

* ``T_centre``: the DEM pools the temperature over the central region
  (``dem.centre["z_range"]``, |z| <= z_central), bin by bin, weighted by the
  bins' counts.  The prediction is the same average of the solution, weighted
  by its nu.  Where T varies across the region (walls that heat, e = 0.8),
  this is up to 28 % above T(0), the value compared before
  (docs/walls.md, "Theory against the shear cell").
* ``slip`` and ``T_wall``: the DEM measures them over the wall layer
  (``dem.walls[side]["z_range"]``, one diameter of flow centres above the lowest
  reachable height): the count-weighted mean u less the wall's, and the
  velocity variance about that mean, which includes the spread of u across
  the layer.  The prediction is the same average over the same layer.  The
  values at the continuum boundary are kept under ``at_boundary``.
"""
from __future__ import annotations

import math

import numpy as np

from ...errors import ConvergenceError, InputError
from ...names import CLOSURES as _FAMILY

__all__ = ["predict_cell", "CLOSURES", "cell_problem_gap", "pooled", "dem_wall_state", "dem_friction"]

#: every deterministic closure (the Monte Carlo one's noise would blur the comparison)
CLOSURES = _FAMILY.with_tag("estimator", present=False)


def cell_problem_gap(case) -> float:
    """The continuum gap of a DEM cell: ``L - wall_diameter`` (see the module docstring)."""
    return float(case.L - case.wall_diameter)


def _compare(pred, dem, se, dof):
    from ...integrals.estimator import normal_equivalent_z
    t = (pred - dem) / se if se and se > 0 else math.nan
    return dict(predicted=float(pred), dem=float(dem), dem_stderr=float(se),
                rel_dev=float((pred - dem) / dem) if dem else math.nan,
                z=float(normal_equivalent_z(t, dof)) if math.isfinite(t) else math.nan)


def _solve(closure, case, bottom, points):
    from ...flow.couette_walls import solve_couette_walls
    return solve_couette_walls(closure, L=cell_problem_gap(case), U=case.U, bottom=bottom, top=None,
                               nu_mean=case.nu_actual, points=points, propagate=False)


def _trap(y, x) -> float:
    """Trapezoidal rule (numpy >= 1.24 has no np.trapezoid yet)."""
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def pooled(sol, edges, sub: int = 64) -> tuple[float, float]:
    """The DEM's pooled observables of a continuum solution over bins.

    ``edges`` are the bin edges (increasing; one bin for a wall layer).  In each
    bin b, with weights nu (the count density), the mean velocity
    u_b = int nu u / int nu and the pooled temperature
    T_b = int nu (T + (u - u_b)^2 / 3) / int nu, which is what the DEM's
    per-bin velocity variance measures.  Returns the count-weighted means over
    the bins: (sum c_b u_b / sum c_b, sum c_b T_b / sum c_b), c_b = int_b nu.
    The bins are clipped to the solution's domain; ``sub`` points a bin
    (trapezoidal rule)."""
    edges = np.clip(np.asarray(edges, float), sol.z[0], sol.z[-1])
    C = U = E = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        zz = np.linspace(a, b, sub + 1)
        nu, u, T = (np.interp(zz, sol.z, getattr(sol, k)) for k in ("nu", "u", "T"))
        c = _trap(nu, zz)
        ub = _trap(nu * u, zz) / c
        Tb = _trap(nu * (T + (u - ub) ** 2 / 3.0), zz) / c
        C, U, E = C + c, U + c * ub, E + c * Tb
    if C <= 0:
        raise InputError(f"pooled: no part of the bins {edges[0]:g}..{edges[-1]:g} lies in the "
                         f"solution's domain [{sol.z[0]:g}, {sol.z[-1]:g}]")
    return U / C, E / C


def _observables(sol, dem) -> dict:
    """The continuum solution's values of the DEM's observables (see the module
    docstring): T over the central bins, slip and T over the bottom wall layer."""
    zc = dem.centre["z_range"]
    zb = np.asarray(dem.profiles["z"], float)
    width = float(zb[1] - zb[0])
    edges = np.arange(zc[0], zc[1] + 0.5 * width, width)
    _, T_c = pooled(sol, edges)
    w = dem.walls["bottom"]
    u_w, T_w = pooled(sol, w["z_range"])
    return dict(T_centre=T_c, slip=u_w - w["u_wall"], T_wall=T_w)


def dem_friction(dem):
    """The DEM wall's friction coefficient ``|tau_x|/tau_z`` (bottom wall) with its SE
    (the two SEs combined as if independent: an upper bound where the tractions
    fluctuate together)."""
    w = dem.walls["bottom"]
    tx, tz = abs(w["shear_stress"]), w["normal_stress"]
    f = tx / tz
    se = f * math.hypot(w["shear_stress_stderr"] / tx, w["normal_stress_stderr"] / tz)
    return f, se


def _entry(sol, dem, case, dof, wall=None, closure=None) -> dict:
    w = dem.walls["bottom"]
    z = sol.z
    ob = _observables(sol, dem)
    out = {"S_over_N": _compare(sol.S_over_N, dem.S_over_N, dem.S_over_N_stderr, dof),
           "N": _compare(sol.N, dem.N, dem.N_stderr, dof),
           "slip": _compare(ob["slip"], w["slip"], w["slip_stderr"], dof),
           "T_centre": _compare(ob["T_centre"], dem.centre["T"], dem.centre["T_stderr"], dof),
           "T_wall": _compare(ob["T_wall"], w["T"], w["T_stderr"], dof),
           "at_boundary": {"slip": float(sol.walls["bottom"]["slip"]),
                           "T": float(sol.walls["bottom"]["T"]),
                           "T_at_z0": float(np.interp(0.0, z, sol.T))}}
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
    if wall is not None and hasattr(wall, "normal_stress"):
        # the wall friction coefficient: independent of the contact factor
        b = sol.walls["bottom"]
        tz = float(wall.normal_stress(b["nu"], b["T"], b["slip"], closure))
        f, se = dem_friction(dem)
        out["friction"] = _compare(abs(b["shear_stress"]) / tz, f, se, dof)
        out["normal_traction"] = _compare(tz, w["normal_stress"], w["normal_stress_stderr"], dof)
    if wall is not None and hasattr(wall, "collisions") and getattr(dem, "wall_contacts", None):
        b = sol.walls["bottom"]
        out["collisions"] = _collisions(wall.collisions(b["nu"], b["T"], b["slip"], closure), dem, dof)
        st = dem_wall_state(dem)
        out["collisions_at_dem_state"] = _collisions(wall.collisions(st["nu"], st["T"], st["slip"], closure),
                                                     dem, dof)
    return out


def dem_wall_state(dem) -> dict:
    """The DEM's wall-layer state, both walls pooled by the cell's symmetry: the
    mean nu, T and |slip| of the two wall layers."""
    w = dem.walls
    return dict(nu=0.5 * (w["bottom"]["nu"] + w["top"]["nu"]), T=0.5 * (w["bottom"]["T"] + w["top"]["T"]),
                slip=0.5 * (abs(w["bottom"]["slip"]) + abs(w["top"]["slip"])))


def _collisions(model: dict, dem, dof) -> dict:
    """The wall model's collisions (:meth:`granmc.flow.bumpy.BumpyWall.collisions`)
    against the shear cell's (``dem.wall_contacts``, :mod:`granmc.dem.cell.layer`):
    the density at contact, the collision rate, the rate per unit contact density
    (kinematics alone) and the impulse per collision (n_c-free)."""
    c = dem.wall_contacts
    n, ns = c["contact_density"], c["contact_density_stderr"]
    r, rs = c["collision_rate"], c["collision_rate_stderr"]
    rpd = r / n
    rpd_se = rpd * math.hypot(rs / r, ns / n)
    return {"contact_density": _compare(model["contact_density"], n, ns, dof),
            "collision_rate": _compare(model["rate"], r, rs, dof),
            "rate_per_density": _compare(model["rate_per_density"], rpd, rpd_se, dof),
            "impulse": _compare(model["impulse"], c["impulse"], c["impulse_stderr"], dof)}


def _fit_phi(closure, case, dem, e_w, points):
    """phi of a Johnson-Jackson wall whose bottom slip equals the DEM's; its SE
    from the DEM slip's SE through d(slip)/d(phi)."""
    from scipy.optimize import brentq
    from ...flow.walls import JohnsonJacksonWall
    target = dem.walls["bottom"]["slip"]

    def slip(phi):          # the DEM's observable: the wall layer's mean slip
        return _observables(_solve(closure, case, JohnsonJacksonWall(phi, e_w), points), dem)["slip"]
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
    result ``dem`` (a :class:`~granmc.dem.DemCouetteResult`); keys
    ``"<closure>/<wall model>"``.  An entry whose solve fails holds ``error``."""
    from ...flow.bumpy import BumpyWall
    from ...flow.closures import make_closure
    from ...flow.walls import JohnsonJacksonWall
    dof = dem.se_dof if getattr(dem, "replicas", 1) > 1 else None
    e_w = case.e_wall
    out = {}
    for name in closures:
        cl = make_closure(name, case.e)
        geo = (case.wall_diameter, case.wall_spacing, e_w, case.wall_lattice)
        bumpy = BumpyWall(*geo)
        for key, wall in (("bumpy", bumpy),
                          ("bumpy-traced", BumpyWall(*geo, integrals="traced")),
                          ("bumpy-traced-balance", BumpyWall(*geo, integrals="traced",
                                                             contact="normal-balance"))):
            try:
                out[f"{name}/{key}"] = _entry(_solve(cl, case, wall, points), dem, case, dof, wall, cl)
            except (ConvergenceError, InputError) as exc:
                out[f"{name}/{key}"] = {"error": str(exc)}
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
            if phi_b > 1.0:           # not clipped: the JJ model has no such wall
                raise InputError(f"the bumpy wall's equivalent specularity {phi_b:.4g} is above 1, "
                                 "outside the Johnson-Jackson model's [0, 1]")
            e = _entry(_solve(cl, case, JohnsonJacksonWall(phi_b, e_w), points), dem, case, dof)
            e["specularity"] = phi_b
            out[f"{name}/johnson-jackson-bumpy-phi"] = e
        except (ConvergenceError, InputError) as exc:
            out[f"{name}/johnson-jackson-bumpy-phi"] = {"error": str(exc)}
    return out
