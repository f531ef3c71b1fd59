"""The ``dsmc-cooling`` and ``dsmc-shear`` problems: homogeneous states solved
by DSMC of the Enskog equation (:mod:`granmc.dsmc`), theory beside them.

:data:`DSMC_COOLING_SPEC` and :data:`DSMC_SHEAR_SPEC` are the one definition
of their inputs (scene keys and sweep parameters); :class:`~granmc.dsmc.DsmcCase`
validates with the same ranges.  There is no ``granmc`` subcommand: the scene
is the interface (``granmc run``).  Pure Python at import.
"""
from __future__ import annotations

import math

from ..names import DEFAULT_G0, G0_NAMES, UNIFORM_SHEAR_F1
from ..problem import Problem
from ..spec import ABSENT, REQUIRED, Input, Spec

__all__ = ["DSMC_COOLING_SPEC", "DSMC_SHEAR_SPEC", "DsmcProblem"]


def _common(flow: str) -> tuple:
    hi_e = "1]" if flow == "cooling" else "1)"
    return (
        Input("nu", "float", REQUIRED, "solid fraction (below the g0 model's packing limit)", lo=0.0,
              hi=1.0, lo_open=True, hi_open=True),
        Input("e", "float", REQUIRED, f"restitution of a binary collision, (0, {hi_e}", lo=0.0, hi=1.0,
              lo_open=True, hi_open=flow == "shear"),
        Input("g0", "str", DEFAULT_G0, "g0 model: the Enskog collision rate carries g0(nu)",
              choices=G0_NAMES),
        Input("nu_max", "float", ABSENT, "divergence of g0 'lun-savage' (default 0.64)", lo=0.0, hi=1.0,
              lo_open=True, hi_open=True),
        Input("particles", "int", 1000, "simulated particles N", lo=20),
        Input("collisions", "float", 300.0, "run length in collisions per particle (transient "
              "included)", lo=0.0, lo_open=True),
        Input("replicas", "int", 4, "independent runs (streams spawned from seed); the SEs are their "
              "scatter / sqrt(replicas), Student t with replicas - 1 dof", lo=1),
        Input("seed", "int", 0, "the one seed (replica r: SeedSequence(seed).spawn)", lo=0, sweep=False),
        Input("time_step", "float", 0.05, "dt in mean free times 1/nu_c(T)", lo=0.0, hi=0.5,
              lo_open=True),
        Input("block_collisions", "float", 2.0, "collisions per particle per averaging block", lo=0.0,
              lo_open=True),
    )


COOLING_INPUTS = _common("cooling") + (
    Input("T", "float", 1.0, "temperature held by rescaling (the scaled cooling state)", lo=0.0,
          lo_open=True),
)
SHEAR_INPUTS = _common("shear") + (
    Input("shear_rate", "float", 1.0, "a = du_x/dz of the uniform shear flow", lo=0.0, lo_open=True,
          unit="1/time"),
    Input("alpha", "float", 1.0, "anisotropy of the J&S prediction beside it, eq (36)", lo=0.0),
    Input("f1", "str", "grad", "f1 of the uniform-shear rheology predicted beside: grad (closed "
          "form, ~30 ms), gaussian (Monte Carlo, ~40 s), none", choices=UNIFORM_SHEAR_F1, sweep=False),
)
#: the problem's own inputs, not fields of DsmcCase
PROBLEM_FIELDS = ("f1",)


def make_case(sc: dict, flow: str, seed: int | None = None):
    """The :class:`granmc.dsmc.DsmcCase` of a resolved scene (``seed`` overrides)."""
    from .case import DsmcCase
    names = [i.dest for i in (COOLING_INPUTS if flow == "cooling" else SHEAR_INPUTS)
             if i.dest not in PROBLEM_FIELDS]
    kw = {k: sc[k] for k in names if k in sc}
    if seed is not None:
        kw["seed"] = int(seed) % (2 ** 31)
    return DsmcCase(flow, **kw)


def _checker(flow):
    def check(sc, fail, given) -> None:
        from ..errors import InputError
        try:
            make_case(sc, flow)
        except InputError as exc:
            fail(None, str(exc))
    return check


class DsmcProblem(Problem):
    """An Enskog DSMC of a homogeneous state and the theory beside it."""

    flow = "shear"

    def case(self, seed: int | None = None):
        return make_case(self.scene, self.flow, seed)

    def run(self, *, seed: int | None = None, progress=None):
        import warnings as _warnings
        from ..errors import GranmcWarning
        from ..problem import progress_callback
        from ..results import Run
        from ..progress import progress_bar
        from .run import run_dsmc
        case = self.case(seed)
        progress = progress_callback(progress, True,
                                     lambda: progress_bar(self.spec.kind, "collisions"))
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore", GranmcWarning)   # they are in the result's warnings
            res = run_dsmc(case, progress)
        rheology = _rheology(self.scene, case, res) if case.flow == "shear" else None
        if rheology is not None:
            res.theory[rheology[0]] = rheology[1]
        d = res.to_dict()
        method = {"engine": "DSMC of the Enskog equation (granmc.dsmc): exact thinning of the "
                            "collision process, Strang splitting of the shear streaming",
                  "g0": f"{case.g0} ({case.g0_value:.6g})", "steady": res.steady["rule"]}
        what = ("production = dissipation" if case.flow == "shear" else
                "the Maxwellian and first-Sonine cooling state")
        computed = [{"name": "dsmc", "kind": "simulation",
                     "reason": f"{case.replicas} x {case.particles} particles, {case.collisions:g} "
                               "collisions per particle"},
                    {"name": "theory", "kind": "prediction", "reason": what}]
        skipped = []
        if rheology is not None:
            computed.append({"name": rheology[0], "kind": "prediction",
                             "reason": "the Enskog second-moment balance of uniform shear with "
                                       f"{self.scene['f1']} f1 (granmc.flow.uniform_shear)"})
        elif case.flow == "shear":
            skipped.append({"name": "uniform-shear", "kind": "prediction", "reason": "f1 = 'none'"})
        return Run(kind=self.spec.kind, result=res, payload=d, text=text(res), method=method,
                   computed=computed, skipped=skipped, warnings=list(res.warnings), scene=self.scene,
                   command=None)


def _rheology(sc, case, res):
    """(name, comparison) of the uniform-shear rheology with the scene's f1, or None; N1 and
    N2 over the pressure, as the DSMC reports them."""
    from ..flow.uniform_shear import rheology_beside
    from .analysis import _compare
    f, g = res.values, res.stderr
    measured = {k: (f[k], g[k]) for k in ("T", "S_over_N", "N1", "N2")}
    measured.update(S=(-f["P"][0, 2], g["P"][0, 2]), N=(f["P"][2, 2], g["P"][2, 2]))
    return rheology_beside(sc["f1"], case, measured, lambda p, v, se: _compare(p, v, se, res.se_dof))


class DsmcCoolingProblem(DsmcProblem):
    flow = "cooling"


class DsmcShearProblem(DsmcProblem):
    flow = "shear"


def _pm(v, s, fmt=".6g"):
    return f"{v:{fmt}} +- {s:.2g}"


def _num(x, fmt, width=7) -> str:
    """``x`` in ``fmt``, or "n/a" in ``width`` where it is undefined (the relative
    deviation and z of a cooling rate that is zero in theory and run alike, at e = 1)."""
    return f"{x:{fmt}}" if math.isfinite(x) else f"{'n/a':>{width}}"


def text(res) -> str:
    """The terminal summary of a :class:`~granmc.dsmc.DsmcResult`."""
    v, s, c = res.values, res.stderr, res.case
    rows = [("T", _pm(v["T"], s["T"]))]
    if c.flow == "shear":
        rows += [("S/N", _pm(v["S_over_N"], s["S_over_N"], ".5f")),
                 ("a/T^1/2", f"{c.shear_rate / v['T'] ** 0.5:.4g} (sigma u'/T^1/2 of the seed)"),
                 ("P_xz", _pm(v["P"][0, 2], s["P"][0, 2])),
                 ("P_zz", _pm(v["P"][2, 2], s["P"][2, 2]) + f" (kinetic {v['P_kinetic'][2, 2]:.4g})"),
                 ("N1, N2", f"(P_xx - P_zz)/p {v['N1']:.4f} +- {s['N1']:.1g}, "
                            f"(P_zz - P_yy)/p {v['N2']:.4f} +- {s['N2']:.1g}")]
    rows += [("pressure", _pm(v["pressure"], s["pressure"])),
             ("zeta", _pm(v["cooling_rate"], s["cooling_rate"]) + " (cooling rate, dT/dt = -zeta T)"),
             ("a2", _pm(v["a2"], s["a2"], ".5f") + " (fourth cumulant)"),
             ("coll rate", _pm(v["collision_rate"], s["collision_rate"]) + " per particle"),
             ("steady", f"cut at {max(res.steady['cut_collisions']):g} collisions per particle"),
             ("run", f"{res.run['collisions_per_particle']:.0f} collisions per particle, "
                     f"{res.run['seconds']:.3g} s wall, {res.run['cpu_seconds']:.3g} s CPU, "
                     f"{res.run['collisions_per_second']:.3g} collisions per CPU second")]
    if res.se_dof is not None:
        rows.append(("replicas", f"{res.replicas}: SE = scatter / sqrt({res.replicas}), t with "
                                 f"{res.se_dof} dof; z normal-equivalent"))
    lines = [f"{a:<9} {b}" for a, b in rows]
    if c.flow == "shear":
        w = max([18] + [len(k) + 1 for k in res.theory])
        lines.append(f"\n{'closure':<{w}} {'T':>9} {'dev':>7} {'S/N':>8} {'dev':>7} {'z':>7}")
        for name, d in res.theory.items():
            if "error" in d:
                lines.append(f"{name:<{w}} {d['error']}")
                continue
            t, sn = d["T"], d["S_over_N"]
            lines.append(f"{name:<{w}} {t['predicted']:9.4g} {t['rel_dev']:+7.1%} "
                         f"{sn['predicted']:8.4f} {sn['rel_dev']:+7.1%} {sn['z']:+7.1f}")
    else:
        lines.append(f"\n{'theory':<11} {'zeta':>9} {'dev':>7} {'z':>7} {'a2':>9} {'z':>7}")
        for name, d in res.theory.items():
            z, a = d["cooling_rate"], d["a2"]
            lines.append(f"{name:<11} {z['predicted']:9.5g} {_num(z['rel_dev'], '+7.2%')} "
                         f"{_num(z['z'], '+7.1f')} {a['predicted']:9.5f} {_num(a['z'], '+7.1f')}")
    return "\n".join(lines)


DSMC_COOLING_SPEC = Spec("dsmc-cooling", COOLING_INPUTS,
                         help="the homogeneous cooling state solved by DSMC of the Enskog equation "
                              "(granmc.dsmc), next to the Maxwellian and first-Sonine theory",
                         check=_checker("cooling"), build=lambda sc: DsmcCoolingProblem(sc))
DSMC_SHEAR_SPEC = Spec("dsmc-shear", SHEAR_INPUTS,
                       help="uniform shear flow solved by DSMC of the Enskog equation "
                            "(granmc.dsmc), next to every closure",
                       check=_checker("shear"), build=lambda sc: DsmcShearProblem(sc))
DsmcCoolingProblem.spec = DSMC_COOLING_SPEC
DsmcShearProblem.spec = DSMC_SHEAR_SPEC
