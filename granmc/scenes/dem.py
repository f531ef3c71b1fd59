"""Scene kind ``dem-shear``: homogeneous simple shear simulated by LAMMPS
(:mod:`granmc.dem`), with every closure's prediction beside it.

Needs the ``dem`` extra; without it ``granmc run`` prints the install command
on one line and exits 2.  There is no equivalent ``granmc`` subcommand (the
scene is the interface), so ``command`` is None.
"""
from __future__ import annotations

import warnings as _warnings

from ..errors import GranmcWarning, InputError
from .execute import SceneRun, _merge
from .schema import ABSENT, REQUIRED, Key, Kind, _check_g0, _g0_names, register_kind

__all__ = ["DEM_KEYS", "make_case", "execute_dem_shear"]

DEM_KEYS = {
    "nu": Key("nu", "float", REQUIRED, "solid fraction", lo=0.0, hi=0.6, lo_open=True),
    "e": Key("e", "float", REQUIRED, "restitution of a binary collision", lo=0.0, hi=1.0,
             lo_open=True, hi_open=True),
    "particles": Key("particles", "int", 1000, "number of spheres", lo=50),
    "strain": Key("strain", "float", 200.0, "total shear strain shear_rate * t", lo=0.0, lo_open=True),
    "stiffness": Key("stiffness", "float", ABSENT, "k_n, force per unit overlap (default 2e4 "
                     "shear_rate^2)", lo=0.0, lo_open=True),
    "max_overlap": Key("max_overlap", "float", ABSENT, "instead of stiffness: the largest binary "
                       "overlap (sigma) at normal speed 4 sqrt(T_JS)", lo=0.0, hi=0.2, lo_open=True),
    "shear_rate": Key("shear_rate", "float", 1.0, "gamma_dot", lo=0.0, lo_open=True),
    "seed": Key("seed", "int", 0, "seed of positions and velocities", lo=0),
    "alpha": Key("alpha", "float", 1.0, "anisotropy of the J&S prediction, eq (36)", lo=0.0),
    "g0": Key("g0", "str", "carnahan-starling", "g0 model of every closure prediction",
              choices=_g0_names),
    "nu_max": Key("nu_max", "float", ABSENT, "divergence of g0 'lun-savage' (default 0.64)",
                  lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    "dt_fraction": Key("dt_fraction", "float", 50.0, "time step = contact time / dt_fraction", lo=10.0),
    "block_strain": Key("block_strain", "float", 0.05, "strain per averaging block", lo=0.0,
                        lo_open=True),
    "replicas": Key("replicas", "int", 4, "independent runs (seeds spawned from seed); the SEs are "
                    "their scatter / sqrt(replicas), Student t with replicas - 1 dof", lo=1),
    "hard_sphere_check": Key("hard_sphere_check", "bool", False,
                             "also run x5 stiffness and 2N particles and compare (3 runs)"),
}
CASE_FIELDS = ("nu", "e", "particles", "strain", "stiffness", "max_overlap", "shear_rate", "seed",
               "alpha", "g0", "nu_max", "dt_fraction", "block_strain", "replicas")


def make_case(sc: dict):
    """The :class:`granmc.dem.DemShear` of a resolved scene."""
    from ..dem import DemShear
    return DemShear(**{k: sc[k] for k in CASE_FIELDS if k in sc})


def check_dem_scene(sc, fail, raw) -> None:
    _check_g0(sc, fail)
    try:
        make_case(sc)
    except InputError as exc:
        fail(None, str(exc))


def execute_dem_shear(sc: dict) -> SceneRun:
    """Run the DEM case (and, on request, the hard-sphere check)."""
    from ..dem import DemUnavailable, hard_sphere_check, progress_bar, run_dem_shear
    case = make_case(sc)
    check = None
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore", GranmcWarning)   # they are in the result's warnings
        try:
            if sc["hard_sphere_check"]:
                check = hard_sphere_check(case, progress=progress_bar())
                res = check["base"]
            else:
                res = run_dem_shear(case, progress_bar())
        except DemUnavailable as exc:     # one line with the install command, exit 2
            raise InputError(str(exc)) from None
    d = res.to_dict()
    recs = list(res.warnings)
    if check is not None:
        d["hard_sphere_check"] = {k: check[k] for k in ("stiffness", "size", "agree")}
        d["hard_sphere_check"]["runs"] = {k: check[k].to_dict() for k in ("stiff", "large")}
        recs = _merge(recs, *(check[k].warnings for k in ("stiff", "large")))
    c = case.contact()
    method = {"engine": "LAMMPS (granular, Lees-Edwards: fix deform remap v)",
              "contact": f"linear spring-dashpot k_n = {c.stiffness:g}, restitution {case.e:g}",
              "steady": d["steady"]["rule"], "g0": case.g0}
    computed = [{"name": "dem", "kind": "simulation",
                 "reason": f"{case.particles} spheres to strain {case.strain:g}: P, T, S/N with "
                           "autocorrelation-corrected SEs after the MSER cut" if case.replicas == 1 else
                           f"{case.replicas} x {case.particles} spheres to strain {case.strain:g}: P, T, S/N "
                           f"means of the replicas, SEs from their scatter (t, {case.replicas - 1} dof)"},
                {"name": "closures", "kind": "prediction",
                 "reason": f"{', '.join(d['closures'])}: production = dissipation at nu = {case.nu:g}"}]
    skipped = []
    if check is None:
        skipped.append({"name": "hard_sphere_check", "kind": "check",
                        "reason": "not requested (hard_sphere_check = true runs x5 stiffness and 2N)"})
    else:
        computed.append({"name": "hard_sphere_check", "kind": "check",
                         "reason": f"x5 stiffness and 2N runs: agree = {check['agree']}"})
    return SceneRun(scene=sc, payload=d, text=_text(res, d), method=method, computed=computed,
                    skipped=skipped, warnings=recs, command=[], result=res)


def _text(res, d) -> str:
    rows = [("T", f"{res.T:.6g} +- {res.T_stderr:.2g}"),
            ("S/N", f"{res.S_over_N:.6g} +- {res.S_over_N_stderr:.2g}"),
            ("pressure", f"{res.pressure:.6g} +- {res.pressure_stderr:.2g}"),
            ("P_xz", f"{res.P[0, 2]:.6g} +- {res.P_stderr[0, 2]:.2g}"),
            ("P_zz", f"{res.P[2, 2]:.6g} +- {res.P_stderr[2, 2]:.2g} (kinetic {res.P_kinetic[2, 2]:.4g})"),
            ("overlap", f"max {res.overlap_max:.3g}  mean {res.overlap_mean:.3g} sigma"),
            ("steady", f"cut at strain {d['steady']['cut_strain']:.3g}, "
                       f"{d['steady']['n_eff']:.1f} effective samples"),
            ("run", f"{d['run']['steps']} steps, {d['run']['seconds']:.1f} s")]
    if res.replicas > 1:
        rows.append(("replicas", f"{res.replicas} independent runs: SE = scatter / sqrt({res.replicas}), "
                                    f"t with {res.se_dof} dof; z normal-equivalent"))
    lines = [f"{a:<9} {b}" for a, b in rows]
    lines.append(f"\n{'closure':<18} {'T':>9} {'dev':>7} {'S/N':>8} {'dev':>7} {'z':>7} "
                 f"{'N':>9} {'dev':>7}")
    for name, c in d["closures"].items():
        if "error" in c:
            lines.append(f"{name:<18} {c['error']}")
            continue
        t, s, n = c["T"], c["S_over_N"], c["N"]
        lines.append(f"{name:<18} {t['predicted']:9.4g} {t['rel_dev']:+7.1%} {s['predicted']:8.4f} "
                     f"{s['rel_dev']:+7.1%} {s['z']:+7.1f} {n['predicted']:9.4g} {n['rel_dev']:+7.1%}")
    if "hard_sphere_check" in d:
        hs = d["hard_sphere_check"]
        lines.append(f"\nhard-sphere check (agree = {hs['agree']}): relative difference (z)")
        for blk in ("stiffness", "size"):
            lines.append(f"  {blk:<9} " + "  ".join(f"{o} {v['rel_diff']:+.1%} ({v['z']:+.1f})"
                                                   for o, v in hs[blk].items()))
    return "\n".join(lines)


register_kind(Kind("dem-shear", DEM_KEYS, {}, check_dem_scene, None, execute_dem_shear,
                   "homogeneous simple shear simulated by LAMMPS (granmc.dem), next to every closure"))
