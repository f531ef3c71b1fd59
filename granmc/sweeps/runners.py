"""Point runners: what one sweep point computes, by base kind, and their registry.

A runner turns one :class:`~granmc.sweeps.grid.Point` (resolved parameters +
seed) into the output part of one row.  The built-in runners are
:class:`ProblemRunner` objects: a point's parameters are the given inputs of
the kind's typed problem (:mod:`granmc.problem`) with the swept ones replaced,
the runner builds the problem (validated exactly as the command line and a
scene are), calls ``problem.run(seed=point.seed)`` and reads its row off the
result.  No argument list is built or parsed.  The parameters of a sweep are
the inputs of the kind's :class:`~granmc.spec.Spec` (``Input.sweep``), plus
the gradient entries of a state.  A new base kind is one call::

    from granmc.sweeps.runners import Runner, register

    class MySceneRunner(Runner):
        kind = "my-scene"
        def outputs(self, sweep): return [("S_over_N", float), ...]
        def run(self, point): return {"S_over_N": ..., "samples": ..., "method": ...}

    register("my-scene", MySceneRunner())

A runner must be picklable (it is shipped to worker processes and Dask
workers; a module-level class with plain attributes is) and deterministic:
``run`` may depend only on ``point.params`` and ``point.seed``.

Built in: ``"state"`` (:class:`granmc.integrals.problem.StateProblem`),
``"couette"`` (:class:`granmc.flow.couette.CouetteProblem`),
``"dem-shear"`` (:class:`granmc.dem.shear.problem.DemShearProblem`) and
``"dem-couette"`` (:class:`granmc.dem.cell.problem.DemCouetteProblem`).
"""
from __future__ import annotations

import importlib
import time
import warnings
from dataclasses import dataclass

from ..errors import ConvergenceError, GranmcWarning, InputError
from ..results import OUTPUT_NAMES
from .grid import COMPONENT_BASES, component_index, component_names

__all__ = ["Param", "Runner", "ProblemRunner", "StateRunner", "CouetteRunner", "DemShearRunner",
           "register", "get", "kinds", "scene_base", "META_COLUMNS", "warning_codes",
           "point_values"]

#: columns every row ends with, after the runner's outputs
META_COLUMNS = (("seed", int), ("samples", int), ("seconds", float), ("method", str),
                ("warnings", str), ("error", str))


@dataclass(frozen=True)
class Param:
    """One sweep parameter of a base kind (generated from an input of its
    spec): its command-line flag, value type, default, allowed words and help."""

    name: str
    flag: str
    type: type = float
    default: object = None
    choices: tuple | None = None
    help: str = ""
    scalar: bool = True          # False: a whole vector/matrix, fixed only (its entries sweep)


class Runner:
    """Base class of point runners (see the module docstring)."""

    kind = ""

    def parameters(self) -> dict[str, Param]:
        """The parameters a sweep of this kind takes (name -> :class:`Param`)."""
        return {}

    def validate(self, sweep) -> None:
        """Raise :class:`~granmc.errors.InputError` before any work if a point is bad."""

    def outputs(self, sweep) -> list[tuple[str, type]]:
        """(column, type) of the outputs, in order."""
        raise NotImplementedError

    def warmup(self, sweep) -> None:
        """Compile / load the numba kernels this sweep needs (once per worker)."""

    def run(self, point) -> dict:
        """Outputs of one point, plus ``samples``, ``seconds``, ``method`` and
        ``warnings`` (a ``;``-joined string of warning codes); ``error`` for a
        point that has no answer (e.g. a :class:`ConvergenceError`)."""
        raise NotImplementedError


_RUNNERS: dict[str, Runner] = {}


def register(kind: str, runner: Runner, *, replace: bool = False) -> Runner:
    """Make ``runner`` the runner of base ``kind``.  Registering a taken kind
    needs ``replace=True``."""
    if not isinstance(runner, Runner):
        raise TypeError(f"runner must be a granmc.sweeps.runners.Runner, got {type(runner).__name__}")
    if kind in _RUNNERS and not replace:
        raise ValueError(f"a runner for {kind!r} is already registered")
    _RUNNERS[kind] = runner
    return runner


def get(kind: str) -> Runner:
    try:
        return _RUNNERS[kind]
    except KeyError:
        raise InputError(f"no sweep runner for base kind {kind!r}; known: {', '.join(kinds())}") from None


def kinds() -> list[str]:
    return sorted(_RUNNERS)


def scene_base(path) -> tuple[str, dict, int | None]:
    """``granmc sweep SCENE.toml``: the base kind, the base parameters (the
    inputs the scene gives, by their flat names) and the scene's seed (which
    becomes the sweep seed unless ``--seed`` is given: every point gets its own
    seed spawned from it).  A scene input that cannot be swept and is not a
    seed (``plot``) is refused."""
    from ..scenes.load import SceneError, load, resolve
    raw = load(path)
    sc = resolve(raw, str(path))
    kind = sc["kind"]
    try:
        runner = get(kind)
    except InputError:
        raise SceneError(str(path), "kind", f"scene kind {kind!r} has no sweep runner") from None
    spec = runner.spec
    given = spec.flatten(raw)
    seed = None
    for inp in spec.inputs:
        if inp.sweep or inp.dest not in given:
            continue
        if inp.name == "seed":
            seed = given.pop(inp.dest)
        elif inp.dest == "threads":
            given.pop(inp.dest)      # a worker's thread count is the sweep's --threads
        else:
            raise SceneError(str(path), inp.key, "cannot be used in a sweep (every point would "
                                                 "write it); remove it")
    return kind, given, seed


_CODE_OF = {"NegativeWeightWarning": "negative-weight", "ConvergenceWarning": "not-converged",
            "IgnoredInputWarning": "ignored-input"}


def warning_codes(result, caught=()) -> str:
    """``;``-joined warning codes of ``result``: its ``warnings`` records where
    it has them, else the granmc Python warnings caught while it ran."""
    recs = getattr(result, "warnings", None)
    if recs is not None:
        codes = [w.code for w in recs]
    else:
        codes = []
        for w in caught:
            if not issubclass(w.category, GranmcWarning):
                continue
            msg = str(w.message)
            if msg.startswith("[") and "]" in msg:
                codes.append(msg[1:msg.index("]")])
            else:
                codes.append(_CODE_OF.get(w.category.__name__, w.category.__name__))
    if getattr(result, "converged", True) is False and "not-converged" not in codes:
        codes.append("not-converged")
    return ";".join(dict.fromkeys(codes))



_PY_TYPE = {"float": float, "int": int, "count": float, "bool": str, "str": str,
            "vector3": str, "matrix3": str, "names": str}


def point_values(spec, params: dict) -> dict:
    """A point's parameters as the problem's input values: the gradient entries
    (``grad_u.xz``, ``grad_T.z``) written into their vector or matrix."""
    from ..spec import coerce

    def fail(key, reason):
        raise InputError(f"{key} {reason}")
    vals = {k: v for k, v in params.items() if "." not in k}
    comps = {k: v for k, v in params.items() if "." in k and v is not None}
    by = spec.by_dest()
    for base in COMPONENT_BASES:
        mine = {k: v for k, v in comps.items() if k.startswith(base + ".")}
        if not mine:
            continue
        if base == "grad_u" and vals.get("shear") is not None:
            raise InputError("give either shear or grad_u.ij entries, not both")
        inp = by[base]
        cur = vals.get(base)
        cur = coerce(inp, cur, fail, base) if cur is not None else [list(r) for r in inp.default] \
            if inp.type == "matrix3" else list(inp.default)
        for k, v in mine.items():
            idx = component_index(k)[1]
            if len(idx) == 2:
                cur[idx[0]][idx[1]] = float(v)
            else:
                cur[idx[0]] = float(v)
        vals[base] = cur
    return vals


class ProblemRunner(Runner):
    """A runner of a problem kind: ``problem`` is ``"module:Class"`` of a
    :class:`granmc.problem.Problem` subclass (imported when first needed, so
    that the runner is cheap to pickle)."""

    kind = ""
    problem = ""

    @property
    def problem_class(self):
        mod, cls = self.problem.split(":")
        return getattr(importlib.import_module(mod), cls)

    @property
    def spec(self):
        return self.problem_class.spec

    def parameters(self) -> dict[str, Param]:
        out = {}
        for inp in self.spec.inputs:
            if not inp.sweep:
                continue
            choices = inp.allowed() if inp.type == "str" else (
                ("true", "false") if inp.type == "bool" else None)
            out[inp.dest] = Param(inp.dest, inp.flag, _PY_TYPE[inp.type], None, choices, inp.help,
                                  inp.type not in ("vector3", "matrix3", "names"))
            if inp.dest in COMPONENT_BASES:
                for name in component_names(inp.dest):
                    out[name] = Param(name, "--" + name.replace("_", "-", 1), float, None,
                                      help=f"one entry of {inp.flag}")
        return out

    def build(self, params: dict):
        """The point's typed problem (InputError when a value is bad)."""
        return self.problem_class.from_values(**point_values(self.spec, params))

    def validate(self, sweep) -> None:
        for p in sweep.points():           # cheap checks, before any work
            self.build(p.params)


class StateRunner(ProblemRunner):
    """One estimate per point (``granmc estimate``'s inputs).  Gradient entries
    are parameters of their own (``grad_u.xz``, ``grad_T.z``, ``grad_nu.x``;
    see :mod:`granmc.sweeps.grid`); ``time_budget`` is refused (not
    reproducible)."""

    kind = "state"
    problem = "granmc.integrals.problem:StateProblem"

    def validate(self, sweep) -> None:
        if sweep.base.get("time_budget") is not None or "time_budget" in sweep.swept_names:
            raise InputError("time_budget is not reproducible (the sample count depends on the "
                             "machine); use samples or rtol in a sweep")
        super().validate(sweep)

    def outputs(self, sweep):
        return [(f"{n}{s}", float) for n in OUTPUT_NAMES for s in ("", "_stderr", "_closed")]

    def warmup(self, sweep) -> None:
        from ..integrals.estimator import estimate
        seen = set()
        for p in sweep.points():
            pr = self.build(p.params)
            kw = pr.estimate_kwargs()
            key = (kw["sampler"], kw["f2"])
            if key in seen:
                continue
            seen.add(key)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                estimate(pr.state(), samples=1 << 16, seed=0, sampler=key[0], f2=key[1])
            if len(seen) == len(_choices(sweep, "sampler")) * len(_choices(sweep, "f2")):
                break

    def run(self, point) -> dict:
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                pr = self.build(point.params)
                r = pr.run(seed=point.seed).result
            except InputError as exc:      # e.g. overflow at this point only
                return dict(seconds=time.perf_counter() - t0, method=point.params.get("sampler") or "",
                            warnings=warning_codes(None, caught), error=f"input: {exc}")
        v, se, cf = r.flat()
        row = {}
        for name, a, b, c in zip(OUTPUT_NAMES, v, se, cf):
            row[name], row[name + "_stderr"], row[name + "_closed"] = float(a), float(b), float(c)
        row.update(samples=int(r.samples), seconds=float(r.seconds), method=r.sampler,
                   warnings=warning_codes(r, caught))
        return row


def _choices(sweep, name):
    vals = dict(sweep.axes).get(name)
    return vals if vals is not None else [sweep.base.get(name)]


COUETTE_OUTPUTS = ("S_over_N", "S_over_N_stderr", "lambda", "lambda_stderr", "S", "S_stderr",
                   "profile_nu_min", "profile_nu_max", "profile_T_min", "profile_T_max", "rho_bar",
                   "iterations",
                   "branches", "stable_branches", "nu_mean_output", "N_output")



class CouetteRunner(ProblemRunner):
    """One plane-Couette solve per point (``granmc couette``'s inputs; the MC
    closure takes the point's seed).  A point without a positive-temperature
    solution gets a row whose ``error`` is the solver's reason and message."""

    kind = "couette"
    problem = "granmc.flow.couette:CouetteProblem"

    def outputs(self, sweep):
        return [(c, int if c in ("iterations", "branches", "stable_branches") else float)
                for c in COUETTE_OUTPUTS]

    def warmup(self, sweep) -> None:
        if "mc" in _choices(sweep, "closure"):
            from ..integrals.estimator import estimate
            from ..theory.state import FlowState
            estimate(FlowState(nu=0.3, e=0.8), samples=1 << 16, seed=0)

    def run(self, point) -> dict:
        t0 = time.perf_counter()
        pr = self.build(point.params)
        mc = pr.scene["closure"] == "mc"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            closure = pr.closure(seed=point.seed)
            samples = closure.info["samples"] if mc else None
            try:
                res = pr.solve(closure)
            except (ConvergenceError, InputError) as exc:   # this point has no answer
                why = getattr(exc, "reason", "input")
                return dict(samples=samples, seconds=time.perf_counter() - t0, method=closure.name,
                            warnings=warning_codes(None, caught), error=f"{why}: {exc}")
        se = res.stderr or {}
        row = dict(S_over_N=res.S_over_N, S_over_N_stderr=se.get("S_over_N"), S=res.S,
                   S_stderr=se.get("S"), iterations=res.iterations, rho_bar=res.rho_bar,
                   profile_nu_min=float(res.nu.min()), profile_nu_max=float(res.nu.max()),
                   profile_T_min=float(res.T.min()), profile_T_max=float(res.T.max()))
        row["lambda"], row["lambda_stderr"] = res.lam, se.get("lambda")
        brs = getattr(res, "branches", None) or []
        row.update(branches=len(brs) if brs else None, stable_branches=sum(b.stable for b in brs) if brs else None,
                   nu_mean_output=getattr(res, "nu_mean", None), N_output=res.N)
        row.update(samples=samples, seconds=time.perf_counter() - t0, method=closure.name,
                   warnings=warning_codes(res, caught))
        return row


DEM_OBSERVABLES = ("T", "S", "N", "S_over_N")


def _dem_label(name: str) -> str:
    """Column prefix of a closure of :func:`granmc.flow.homogeneous.closure_set`
    (``closed(alpha=contact)``, J&S at the alpha a DEM measured, is ``closed_contact``)."""
    if name == "closed(alpha=contact)":
        return "closed_contact"
    return "closed" if name.startswith("closed(") else name.replace("-", "_")


class _DemRunner(ProblemRunner):
    """A runner of LAMMPS points: refuses the sweep before its file is made when
    the ``dem`` extra is missing (no point could run)."""

    def validate(self, sweep) -> None:
        super().validate(sweep)
        from ..dem._lammps import lammps_module
        lammps_module()         # DemUnavailable (an InputError) without the extra


class DemShearRunner(_DemRunner):
    """One LAMMPS homogeneous-shear run per point (:func:`granmc.dem.run_dem_shear`),
    seeded by the point's seed.  Columns: the P components, T, S_over_N and the
    pressure with their ``_stderr`` (between-replica with ``replicas`` >= 2, Student t
    with ``se_dof`` = replicas - 1; ``T_within_stderr``, ``S_over_N_within_stderr``
    and ``pressure_within_stderr`` are the within-run SEs for comparison), the
    overlaps, the effective sample count, and per closure (``closed`` at the
    point's alpha, ``lun``, ``lun_collisional``, ``lun_mfix``) the predicted T,
    S, N and S/N."""

    kind = "dem-shear"
    problem = "granmc.dem.shear.problem:DemShearProblem"

    def outputs(self, sweep):
        from ..dem.shear.analysis import _COMP
        from ..dem.shear.case import LUN_CLOSURES
        cols = [f"P_{c}" for c in _COMP] + ["T", "S_over_N", "pressure"]
        out = [(f"{c}{s}", float) for c in cols for s in ("", "_stderr")]
        out += [(f"{c}_within_stderr", float) for c in ("T", "S_over_N", "pressure")]
        out += [(c, float) for c in ("overlap_max", "overlap_mean", "n_eff", "cut_strain")]
        out += [("replicas", int), ("se_dof", int)]
        out += [(f"{c}{s}", float) for c in ("alpha_contact", "g_contact") for s in ("", "_stderr")]
        for name in ("closed",) + LUN_CLOSURES + ("closed(alpha=contact)",):
            out += [(f"{_dem_label(name)}_{o}", float) for o in DEM_OBSERVABLES]
        return out

    def run(self, point) -> dict:
        from ..dem import run_dem_shear
        t0 = time.perf_counter()
        case = self.build(point.params).case(point.seed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = run_dem_shear(case)       # DemUnavailable propagates: no point can run
        row = {}
        for name, (v, se) in res.components().items():
            row[name], row[name + "_stderr"] = v, se
        row.update(overlap_max=res.overlap_max, overlap_mean=res.overlap_mean,
                   n_eff=res.steady["n_eff"], cut_strain=res.steady["cut_strain"],
                   replicas=res.replicas, se_dof=res.se_dof)
        for c in ("alpha_contact", "g_contact"):
            row[c], row[c + "_stderr"] = getattr(res, c), getattr(res, c + "_stderr")
        for c in ("T", "S_over_N", "pressure"):
            row[f"{c}_within_stderr"] = (res.within_run_stderr[c] if res.within_run_stderr
                                         else row[f"{c}_stderr"])
        for name, block in res.closures.items():
            for o in DEM_OBSERVABLES:
                row[f"{_dem_label(name)}_{o}"] = block[o]["predicted"] if o in block else None
        row.update(samples=int(res.run["steps"]), seconds=time.perf_counter() - t0, method="lammps",
                   warnings=warning_codes(res, caught))
        return row


DEM_COUETTE_COLUMNS = ("S", "N", "S_over_N", "S_wall", "N_wall", "S_over_N_wall", "bottom_slip",
                       "top_slip", "bottom_T", "top_T", "bottom_nu", "top_nu")


class DemCouetteRunner(_DemRunner):
    """One LAMMPS shear cell per point (:func:`granmc.dem.run_dem_couette`), seeded
    by the point's seed: S, N, S/N in the central region and from the wall forces,
    the wall slip, T and nu, each with its ``_stderr``."""

    kind = "dem-couette"
    problem = "granmc.dem.cell.problem:DemCouetteProblem"

    def outputs(self, sweep):
        return [(f"{c}{s}", float) for c in DEM_COUETTE_COLUMNS for s in ("", "_stderr")] + \
            [("replicas", int)]

    def run(self, point) -> dict:
        from ..dem import run_dem_couette
        t0 = time.perf_counter()
        case = self.build(point.params).case(point.seed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = run_dem_couette(case)
        d = res.to_dict()
        row = {}
        for c in DEM_COUETTE_COLUMNS:
            if c in d:
                row[c], row[c + "_stderr"] = d[c], d[c + "_stderr"]
            else:
                side, k = c.split("_", 1)
                row[c], row[c + "_stderr"] = d["walls"][side][k], d["walls"][side][k + "_stderr"]
        row.update(replicas=res.replicas, samples=int(d["run"].get("steps", 0) or 0),
                   seconds=time.perf_counter() - t0, method="lammps", warnings=warning_codes(res, caught))
        return row


class DsmcRunner(ProblemRunner):
    """One Enskog DSMC per point (:func:`granmc.dsmc.run_dsmc`), seeded by the
    point's seed.  Columns: T, S_over_N, pressure, cooling_rate, a2, N1, N2,
    collision_rate, gamma and the P components with their ``_stderr``
    (between-replica, Student t with ``se_dof`` = replicas - 1), the collisions
    per particle, and per closure (shear) the predicted T and S/N, or the
    first-Sonine a2 and cooling rate (cooling)."""

    def __init__(self, kind: str):
        self.kind = kind
        self.problem = ("granmc.dsmc.problem:DsmcShearProblem" if kind == "dsmc-shear"
                        else "granmc.dsmc.problem:DsmcCoolingProblem")

    def outputs(self, sweep):
        from ..dsmc.analysis import SCALARS
        from ..flow.homogeneous import LUN_CLOSURES
        cols = list(SCALARS) + [f"P_{c}" for c in ("xx", "yy", "zz", "xy", "xz", "yz")]
        out = [(f"{c}{s}", float) for c in cols for s in ("", "_stderr")]
        out += [("collisions_per_particle", float), ("replicas", int), ("se_dof", int)]
        if self.kind == "dsmc-shear":
            for name in ("closed",) + LUN_CLOSURES:
                out += [(f"{_dem_label(name)}_{o}", float) for o in ("T", "S_over_N")]
        else:
            out += [("sonine_a2", float), ("sonine_cooling_rate", float),
                    ("maxwellian_cooling_rate", float)]
        return out

    def run(self, point) -> dict:
        from ..dsmc import run_dsmc
        from ..dsmc.analysis import SCALARS
        t0 = time.perf_counter()
        case = self.build(point.params).case(point.seed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = run_dsmc(case)
        row = {}
        for name, (v, se) in res.components().items():
            if name in SCALARS or (name.startswith("P_") and name.count("_") == 1):
                row[name], row[name + "_stderr"] = v, se
        row.update(collisions_per_particle=res.run["collisions_per_particle"], replicas=res.replicas,
                   se_dof=res.se_dof)
        if case.flow == "shear":
            for name, block in res.theory.items():
                for o in ("T", "S_over_N"):
                    row[f"{_dem_label(name)}_{o}"] = block[o]["predicted"] if o in block else None
        else:
            row.update(sonine_a2=res.theory["sonine"]["a2"]["predicted"],
                       sonine_cooling_rate=res.theory["sonine"]["cooling_rate"]["predicted"],
                       maxwellian_cooling_rate=res.theory["maxwellian"]["cooling_rate"]["predicted"])
        row.update(samples=int(res.run["collisions"]), seconds=time.perf_counter() - t0, method="dsmc",
                   warnings=warning_codes(res, caught))
        return row


register("state", StateRunner())
register("couette", CouetteRunner())
register("dem-shear", DemShearRunner())
register("dem-couette", DemCouetteRunner())
register("dsmc-cooling", DsmcRunner("dsmc-cooling"))
register("dsmc-shear", DsmcRunner("dsmc-shear"))
