"""Running a resolved scene: the equivalent command's result plus the record.

:func:`execute` dispatches on the scene's kind (:data:`granmc.scenes.schema.KINDS`)
and returns a :class:`SceneRun`: ``payload`` is the JSON object of the
equivalent ``granmc estimate`` / ``granmc shear`` command (the same library
call, so the same numbers bit for bit for the same seed), ``text`` its table,
and the record -- ``scene``, ``method``, ``computed``, ``skipped`` (each entry
with its reason), ``warnings`` (the result's own and the validity report of
:mod:`granmc.theory.validity`) and ``command``.
"""
from __future__ import annotations

import shlex
import warnings as _warnings
from dataclasses import dataclass, field

from ..errors import GranmcWarning, WarningRecord
from .load import SceneError
from .schema import (COUETTE_ACCURACY, COUETTE_KEYS, STATE_ACCURACY, STATE_KEYS, Kind,
                     check_couette_scene, check_state_scene, couette_command, get_kind,
                     make_state, register_kind, state_command)

__all__ = ["SceneRun", "execute", "execute_state", "execute_couette"]


@dataclass
class SceneRun:
    """A scene's result: the command's JSON ``payload`` and ``text`` table, and the record."""

    scene: dict
    payload: dict
    text: str
    method: dict
    computed: list
    skipped: list
    warnings: list = field(default_factory=list)
    command: list = field(default_factory=list)
    result: object = None

    def record(self) -> dict:
        return {"scene": self.scene, "method": self.method, "computed": self.computed,
                "skipped": self.skipped, "warnings": [w.to_dict() for w in self.warnings],
                "command": "granmc " + shlex.join(self.command) if self.command else None}

    def to_dict(self) -> dict:
        """JSON-ready: the command's JSON object plus the record."""
        from ..results import jsonable
        d = dict(self.payload)
        d.update(self.record())
        return jsonable(d)

    def record_text(self) -> str:
        lines = [f"scene     kind {self.scene['kind']}",
                 "method    " + ", ".join(f"{k} {v}" for k, v in self.method.items() if v is not None)]
        for title, entries in (("computed", self.computed), ("skipped", self.skipped)):
            for i, e in enumerate(entries):
                lines.append(f"{title if i == 0 else '':<9} {e['name']}: {e['reason']}")
        lines.append(f"warnings  {len(self.warnings)}" + ("".join(f"\n          [{w.code}] {w.message}"
                                                                for w in self.warnings)))
        if self.command:
            lines.append("command   granmc " + shlex.join(self.command))
        return "\n".join(lines)


def _merge(*lists) -> list[WarningRecord]:
    seen, out = set(), []
    for lst in lists:
        for w in lst:
            if (w.code, w.message) not in seen:
                seen.add((w.code, w.message))
                out.append(w)
    return out


def execute(scene: dict) -> SceneRun:
    """Run a resolved scene (:func:`granmc.scenes.load.resolve`)."""
    kind = get_kind(scene["kind"])
    return kind.execute(scene)


# ------------------------------------------------------------------ kind "state"
def execute_state(sc: dict) -> SceneRun:
    """Estimate P, q, gamma of a homogeneous state: ``granmc estimate``."""
    from ..integrals.estimator import estimate
    from ..integrals.planning import resolve_method
    from ..theory.f2 import pair_model
    from ..theory.validity import check_state

    acc = sc["accuracy"]
    state = make_state(sc)
    outputs = sc.get("outputs")
    mode = {k: acc.get(k) for k in ("samples", "rtol", "time_budget")}
    method, plan = resolve_method(pair_model(state, sc["f2"]), acc["sampler"], outputs=outputs, **mode)
    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore", GranmcWarning)   # they are in r.warnings
        r = estimate(state, **mode, max_samples=acc["max_samples"], seed=acc["seed"],
                     threads=acc.get("threads"), sampler=acc["sampler"], f2=sc["f2"], outputs=outputs)
    recs = _merge(r.warnings, check_state(state, closure="closed", outputs=outputs, f2=sc["f2"]))
    return SceneRun(scene=sc, payload=r.to_dict(), text=r.table(), method=method.to_dict(),
                    computed=list(plan.computed), skipped=list(plan.skipped), warnings=recs,
                    command=state_command(sc), result=r)


# ------------------------------------------------------------------ kind "couette"
def _closure(sc):
    from ..flow.closures import make_closure
    kw = dict(g0=sc["g0"], nu_max=sc.get("nu_max"), mfix_alpha=sc.get("mfix_alpha"))
    if sc["closure"] == "mc":
        acc = sc["accuracy"]
        kw.update(rtol=acc["rtol"], seed=acc["seed"], allow_unconverged=acc["allow_unconverged"])
    return make_closure(sc["closure"], sc["e"], sc.get("alpha"), **kw)


def execute_couette(sc: dict) -> SceneRun:
    """Solve plane Couette flow: ``granmc shear``."""
    from ..flow.shear import solve_couette, solve_couette_gravity
    from ..theory.validity import check_shear_result

    with _warnings.catch_warnings():
        _warnings.simplefilter("ignore", GranmcWarning)   # they are in res.warnings
        closure = _closure(sc)
        grav = "gravity" in sc
        if grav:
            res = solve_couette_gravity(closure, L=sc["L"], U=sc["U"], N=sc["N"], G=sc["gravity"],
                                        Q_bottom=sc["Q_bottom"], Q_top=sc["Q_top"],
                                        density=sc["density"], rho_bar=sc.get("rho_bar"),
                                        points=sc["points"], path=sc["path"])
        else:
            res = solve_couette(closure, L=sc["L"], U=sc["U"], Q=sc["Q"], N=sc["N"],
                                points=sc["points"], path=sc["path"])
    d = res.to_dict()
    if "plot" in sc:
        from ..flow.plotting import plot_profiles
        plot_profiles(res, sc["plot"])
    recs = _merge(res.warnings, check_shear_result(res, e=sc["e"], closure=sc["closure"], g0=sc["g0"],
                                          nu_max=sc.get("nu_max")))
    if grav:
        problem = (f"gravity G = {sc['gravity']:g}, {sc['density']} density"
                   + (" (eq 51, rho_bar given)" if sc["density"] == "mean" else
                      " (local nu from P_zz, rho_bar reported)"))
    else:
        problem = "symmetric Couette flow without gravity, eqs (57)-(61) on [-L/2, L/2]"
    method = {"problem": problem, "closure": sc["closure"], "g0": sc["g0"], "points": sc["points"],
              "path": getattr(res, "path", None)}
    computed = [{"name": "closure", "kind": "coefficients",
                 "reason": f"{sc['closure']}: p, mu, kappa, gamma at the {sc['points']} grid "
                           "vertices, where the Newton solver needs them"}]
    skipped = []
    if sc["closure"] == "mc":
        computed.append({"name": "mc-estimate", "kind": "coefficients",
                         "reason": f"one estimator run per coefficient at rtol {sc['accuracy']['rtol']:g} "
                                   "(the T and nu scalings are exact)"})
    if not grav:
        skipped.append({"name": "gravity", "kind": "physics",
                        "reason": "gravity not given: the symmetric problem, P_zz = N uniform"})
    text = _couette_text(res, d)
    return SceneRun(scene=sc, payload=d, text=text, method=method, computed=computed,
                    skipped=skipped, warnings=recs, command=couette_command(sc), result=res)


def _couette_text(res, d) -> str:
    rows = [("closure", res.closure), ("S", f"{res.S:.10g}"), ("N", f"{res.N:.10g}"),
            ("S/N", f"{res.S_over_N:.10g}" + (f" +- {d['S_over_N_stderr']:.3g}"
                                            if d.get("S_over_N_stderr") else "")),
            ("lambda", "n/a" if res.lam is None else f"{res.lam:.10g}"),
            ("T", f"min {res.T.min():.6g}  max {res.T.max():.6g}"),
            ("nu", f"min {res.nu.min():.6g}  max {res.nu.max():.6g}")]
    if res.rho_bar is not None:
        rows.append(("rho_bar", f"{res.rho_bar:.10g}"))
    rows.insert(3, ("g0", res.g0))
    rows.append(("solved", f"in {res.iterations} Newton iterations ({res.path} path, "
                           f"residual {res.residual:.2e})"))
    return "\n".join(f"{a:<9} {b}" for a, b in rows)


register_kind(Kind("state", STATE_KEYS, {"accuracy": STATE_ACCURACY}, check_state_scene,
                   state_command, execute_state,
                   "a homogeneous state: P (28), q (30), gamma (32) by Monte Carlo (granmc estimate)"))
register_kind(Kind("couette", COUETTE_KEYS, {"accuracy": COUETTE_ACCURACY}, check_couette_scene,
                   couette_command, execute_couette,
                   "plane shear flow between plates, with or without gravity (granmc shear)"))


# ------------------------------------------------------------------ granmc sweep SCENE.toml
def sweep_base(path) -> tuple[str, dict]:
    """``granmc sweep SCENE.toml``: the sweep's base kind and parameters of a scene
    file -- the values of its equivalent command's flags (the sweep runners take
    the flags of ``granmc estimate`` / ``granmc shear``)."""
    from ..cli import build_parser
    from ..sweeps import runners
    from .load import load_resolved
    sc = load_resolved(path)
    kind = get_kind(sc["kind"])
    names = [n for n in runners.get(sc["kind"]).parameters() if "." not in n]
    if kind.command is None:     # no subcommand (dem-shear): the runner takes the scene's keys
        return sc["kind"], {n: sc.get(n) for n in names}
    ns = build_parser().parse_args(kind.command(sc))
    return sc["kind"], {n: getattr(ns, n) for n in names if hasattr(ns, n)}


def _register_sweep_loader() -> None:
    try:
        from ..sweeps import runners
    except ImportError:          # the sweeps layer is optional here
        return
    if runners.scene_loader() is None:
        runners.register_scene_loader(sweep_base)


_register_sweep_loader()
