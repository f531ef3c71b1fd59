"""The ``dem-shear`` problem: homogeneous simple shear simulated by LAMMPS
(:mod:`granmc.dem.shear`), with every closure's prediction beside it.

:data:`DEM_SHEAR_SPEC` is the one definition of its inputs (the scene keys
and the sweep parameters); :class:`granmc.dem.DemShear` validates with the
same ranges.  There is no ``granmc`` subcommand: the scene is the interface.
Pure Python at import.
"""
from __future__ import annotations

from ...names import DEFAULT_G0, G0_NAMES, UNIFORM_SHEAR_F1
from ...problem import Problem
from ...spec import ABSENT, REQUIRED, Input, Spec

__all__ = ["DEM_SHEAR_SPEC", "DemShearProblem", "DEM_INPUTS"]

DEM_INPUTS = (
    # below 1e-3 a periodic cell of these spheres is mostly empty: its collisions are too rare
    # for a steady state within any strain LAMMPS can run (and n^2 g0 underflows at 1e-300)
    Input("nu", "float", REQUIRED, "solid fraction", lo=1e-3, hi=0.6),
    Input("e", "float", REQUIRED, "restitution of a binary collision", lo=0.0, hi=1.0, lo_open=True,
          hi_open=True),
    Input("particles", "int", 1000, "number of spheres", lo=50),
    Input("strain", "float", 200.0, "total shear strain shear_rate * t", lo=0.0, lo_open=True),
    Input("stiffness", "float", ABSENT, "k_n, force per unit overlap (default 2e4 shear_rate^2)",
          lo=0.0, lo_open=True),
    Input("max_overlap", "float", ABSENT, "instead of stiffness: the largest binary overlap (sigma) "
          "at normal speed 4 sqrt(T_JS)", lo=0.0, hi=0.2, lo_open=True),
    Input("shear_rate", "float", 1.0, "gamma_dot", lo=0.0, lo_open=True, unit="1/time"),
    Input("seed", "int", 0, "seed of positions and velocities (replica r: SeedSequence(seed).spawn)",
          lo=0, sweep=False),
    Input("alpha", "float", 1.0, "anisotropy of the J&S prediction, eq (36)", lo=0.0),
    Input("g0", "str", DEFAULT_G0, "g0 model of every closure prediction", choices=G0_NAMES),
    Input("nu_max", "float", ABSENT, "divergence of g0 'lun-savage' (default 0.64)", lo=0.0, hi=1.0,
          lo_open=True, hi_open=True),
    Input("dt_fraction", "float", 50.0, "time step = contact time / dt_fraction", lo=10.0),
    Input("block_strain", "float", 0.05, "strain per averaging block", lo=0.0, lo_open=True),
    Input("replicas", "int", 4, "independent runs (seeds spawned from seed); the SEs are their "
          "scatter / sqrt(replicas), Student t with replicas - 1 dof", lo=1),
    Input("hard_sphere_check", "bool", False, "also run x5 stiffness and 2N particles and compare "
          "(3 runs)"),
    Input("f1", "str", "grad", "f1 of the uniform-shear rheology predicted beside: grad (closed "
          "form, ~30 ms), gaussian (Monte Carlo, ~40 s), none", choices=UNIFORM_SHEAR_F1, sweep=False),
)
#: the problem's own inputs, not fields of DemShear
PROBLEM_FIELDS = ("hard_sphere_check", "f1")
#: the DemShear fields among the inputs
CASE_FIELDS = tuple(i.dest for i in DEM_INPUTS if i.dest not in PROBLEM_FIELDS)


def check_dem(sc, fail, given) -> None:
    from ...errors import InputError
    from ...integrals.problem import _check_g0
    _check_g0(sc, fail)
    try:
        make_case(sc)
    except InputError as exc:
        fail(None, str(exc))


def make_case(sc: dict, seed: int | None = None):
    """The :class:`granmc.dem.DemShear` of a resolved scene (``seed`` overrides)."""
    from .case import DemShear
    kw = {k: sc[k] for k in CASE_FIELDS if k in sc}
    if seed is not None:
        kw["seed"] = int(seed) % (2 ** 31)
    return DemShear(**kw)


class DemShearProblem(Problem):
    """A LAMMPS homogeneous shear and the closures' predictions (:data:`DEM_SHEAR_SPEC`)."""

    def case(self, seed: int | None = None):
        return make_case(self.scene, seed)

    def run(self, *, seed: int | None = None, progress=None):
        return _run_dem_shear(self, seed, progress)


def _run_dem_shear(problem, seed, progress):
    """Run the DEM case (and, on request, the hard-sphere check)."""
    import warnings as _warnings
    from ...errors import GranmcWarning
    from ...errors import merge_warnings
    from ...problem import progress_callback
    from ...results import Run
    from ...progress import progress_bar
    from .check import hard_sphere_check
    from .run import run_dem_shear
    sc = problem.scene
    case = problem.case(seed)
    progress = progress_callback(progress, True, progress_bar)
    check = None
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore", GranmcWarning)   # they are in the result's warnings
        if sc["hard_sphere_check"]:       # DemUnavailable, without the extra: an InputError
            check = hard_sphere_check(case, progress=progress)
            res = check["base"]
        else:
            res = run_dem_shear(case, progress)
    d = res.to_dict()
    rheology = _rheology(sc, case, res)
    if rheology is not None:
        d["closures"][rheology[0]] = rheology[1]
    recs = list(res.warnings)
    if check is not None:
        d["hard_sphere_check"] = {k: check[k] for k in ("stiffness", "size", "agree")}
        d["hard_sphere_check"]["runs"] = {k: check[k].to_dict() for k in ("stiff", "large")}
        recs = merge_warnings(recs, *(check[k].warnings for k in ("stiff", "large")))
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
                 "reason": f"{', '.join(k for k in d['closures'] if not k.startswith('uniform-shear'))}: "
                           f"production = dissipation at nu = {case.nu:g}"}]
    if rheology is not None:
        computed.append({"name": rheology[0], "kind": "prediction",
                         "reason": "the Enskog second-moment balance of uniform shear with "
                                   f"{sc['f1']} f1 (granmc.flow.uniform_shear)"})
    skipped = []
    if rheology is None:
        skipped.append({"name": "uniform-shear", "kind": "prediction", "reason": "f1 = 'none'"})
    if check is None:
        skipped.append({"name": "hard_sphere_check", "kind": "check",
                        "reason": "not requested (hard_sphere_check = true runs x5 stiffness and 2N)"})
    else:
        computed.append({"name": "hard_sphere_check", "kind": "check",
                         "reason": f"x5 stiffness and 2N runs: agree = {check['agree']}"})
    return Run(kind="dem-shear", result=res, payload=d, text=_text(res, d), method=method,
               computed=computed, skipped=skipped, warnings=recs, scene=sc, command=None)


def _rheology(sc, case, res):
    """(name, comparison) of the uniform-shear rheology with the scene's f1, or None."""
    from ...flow.uniform_shear import rheology_beside
    from .analysis import _compare
    dof = res.se_dof if res.replicas > 1 else None
    P, Pse = res.P, res.P_stderr
    measured = dict(T=(res.T, res.T_stderr), S=(-P[0, 2], Pse[0, 2]), N=(P[2, 2], Pse[2, 2]),
                    S_over_N=(res.S_over_N, res.S_over_N_stderr))
    return rheology_beside(sc["f1"], case, measured, lambda p, v, se: _compare(p, v, se, dof))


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
    w = max([18] + [len(k) + 1 for k in d["closures"]])
    lines.append(f"\n{'closure':<{w}} {'T':>9} {'dev':>7} {'S/N':>8} {'dev':>7} {'z':>7} "
                 f"{'N':>9} {'dev':>7}")
    for name, c in d["closures"].items():
        if "error" in c:
            lines.append(f"{name:<{w}} {c['error']}")
            continue
        t, s, n = c["T"], c["S_over_N"], c["N"]
        lines.append(f"{name:<{w}} {t['predicted']:9.4g} {t['rel_dev']:+7.1%} {s['predicted']:8.4f} "
                     f"{s['rel_dev']:+7.1%} {s['z']:+7.1f} {n['predicted']:9.4g} {n['rel_dev']:+7.1%}")
    if "hard_sphere_check" in d:
        hs = d["hard_sphere_check"]
        lines.append(f"\nhard-sphere check (agree = {hs['agree']}): relative difference (z)")
        for blk in ("stiffness", "size"):
            lines.append(f"  {blk:<9} " + "  ".join(f"{o} {v['rel_diff']:+.1%} ({v['z']:+.1f})"
                                                   for o, v in hs[blk].items()))
    return "\n".join(lines)


DEM_SHEAR_SPEC = Spec("dem-shear", DEM_INPUTS,
                      help="homogeneous simple shear simulated by LAMMPS (granmc.dem), next to every "
                           "closure", check=check_dem, build=lambda sc: DemShearProblem(sc))
DemShearProblem.spec = DEM_SHEAR_SPEC
