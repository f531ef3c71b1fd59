"""Point runners: what one sweep point computes, by base kind, and their registry.

A runner turns one :class:`~granmc.sweeps.grid.Point` (resolved parameters +
seed) into the output part of one row.  The engine knows nothing else about
the physics, so a new base kind (a scene, ``dem-shear``) is one call::

    from granmc.sweeps.runners import Runner, register

    class MySceneRunner(Runner):
        kind = "my-scene"
        def outputs(self, sweep): return [("S_over_N", float), ...]
        def run(self, point): return {"S_over_N": ..., "samples": ..., "method": ...}

    register("my-scene", MySceneRunner())

and, for ``granmc sweep SCENE.toml``, :func:`register_scene_loader` with a
function ``path -> (kind, base parameters dict)``.

A runner must be picklable (it is shipped to worker processes and Dask
workers; a module-level class with plain attributes is) and deterministic:
``run`` may depend only on ``point.params`` and ``point.seed``.

Two runners are built in:

* ``"state"``: a :class:`~granmc.theory.state.FlowState` exactly as
  ``granmc estimate`` takes it (its parameters are the ``estimate`` flags,
  built by :func:`granmc.scenes.commands.state_from_args`), estimated by
  :func:`granmc.integrals.estimator.estimate`;
* ``"couette"``: plane Couette flow (section 7) as ``granmc shear`` takes it,
  solved by :func:`granmc.flow.shear.solve_couette` or
  :func:`~granmc.flow.shear.solve_couette_gravity` with a closure from
  :func:`granmc.flow.closures.make_closure`.
"""
from __future__ import annotations

import argparse
import time
import warnings
from dataclasses import dataclass

from ..errors import ConvergenceError, GranmcWarning, InputError
from ..results import OUTPUT_NAMES
from .grid import COMPONENT_BASES, component_index, component_names

__all__ = ["Param", "Runner", "StateRunner", "CouetteRunner", "register", "get", "kinds",
           "DemShearRunner", "register_scene_loader", "scene_loader", "scene_base", "META_COLUMNS",
           "warning_codes"]

#: columns every row ends with, after the runner's outputs
META_COLUMNS = (("seed", int), ("samples", int), ("seconds", float), ("method", str),
                ("warnings", str), ("error", str))


@dataclass(frozen=True)
class Param:
    """One parameter of a base kind: its command-line flag, value type,
    default, allowed words (``choices``) and help."""

    name: str
    flag: str
    type: type = float
    default: object = None
    choices: tuple | None = None
    help: str = ""
    required: bool = False
    scalar: bool = True          # False: a whole vector/matrix, fixed only (its entries sweep)


class Runner:
    """Base class of point runners (see the module docstring)."""

    kind = ""

    def parameters(self) -> dict[str, Param]:
        """The parameters a sweep of this kind takes (name -> :class:`Param`);
        the CLI turns them into ``--flag SPEC`` options.  Default: none (a scene
        kind gets its parameters from the scene file)."""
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


def register_scene_loader(loader) -> None:
    """``loader(path) -> (kind, base dict)`` reads a scene file for ``granmc sweep SCENE``."""
    global _SCENE_LOADER
    _SCENE_LOADER = loader


def scene_loader():
    return _SCENE_LOADER


def scene_base(path) -> tuple[str, dict]:
    """The built-in scene loader of ``granmc sweep SCENE.toml``: the sweep's base
    kind and parameters of a scene file -- the values of its equivalent command's
    flags (the ``state`` and ``couette`` runners take the flags of ``granmc
    estimate`` / ``granmc shear``), parsed by
    :func:`granmc.scenes.commands.command_parser` as ``granmc`` parses them."""
    from ..scenes.commands import command_parser
    from ..scenes.load import SceneError, load_resolved
    from ..scenes.schema import get_kind
    sc = load_resolved(path)
    kind = get_kind(sc["kind"])
    try:
        names = [n for n in get(sc["kind"]).parameters() if "." not in n]
    except InputError:
        raise SceneError(str(path), "kind", f"scene kind {sc['kind']!r} has no sweep runner") from None
    if kind.command is None:     # no subcommand (dem-shear): the runner takes the scene's keys
        return sc["kind"], {n: sc.get(n) for n in names}
    ns = command_parser().parse_args(kind.command(sc))
    return sc["kind"], {n: getattr(ns, n) for n in names if hasattr(ns, n)}


_SCENE_LOADER = scene_base     # the scenes layer (imported when a scene is swept)


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------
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


def _params_from_cli(register_fn, skip) -> dict[str, Param]:
    """The parameters of a ``granmc`` subcommand, read from its own parser, so a
    sweep takes exactly the flags (names, types, defaults, choices) it does."""
    from ..scenes.commands import Parser
    sub = Parser().add_subparsers(parser_class=Parser)
    register_fn(sub)
    (parser,) = sub.choices.values()
    out = {}
    for act in parser._actions:
        if not act.option_strings or act.dest in skip or isinstance(
                act, (argparse._HelpAction, argparse._StoreTrueAction)):
            continue
        flag = max(act.option_strings, key=len)
        kind = act.type if act.type in (int, float) else str
        out[act.dest] = Param(act.dest, flag, kind, act.default,
                              tuple(act.choices) if act.choices else None, act.help or "",
                              bool(act.required), act.dest not in COMPONENT_BASES)
    return out


def _resolved(p: dict) -> dict:
    return {k: v for k, v in p.items() if "." not in k}


# --------------------------------------------------------------------------
# state: granmc estimate
# --------------------------------------------------------------------------
class StateRunner(Runner):
    """One ``granmc estimate`` per point.  Gradient entries are parameters of
    their own (``grad_u.xz``, ``grad_T.z``, ``grad_nu.x``; see
    :mod:`granmc.sweeps.grid`); ``time_budget`` is refused (not reproducible)."""

    kind = "state"

    def parameters(self) -> dict[str, Param]:
        from ..scenes.commands import add_estimate_parser
        ps = _params_from_cli(add_estimate_parser, skip={"seed", "threads", "json"})
        for base in COMPONENT_BASES:
            for name in component_names(base):
                ps[name] = Param(name, "--" + name.replace("_", "-", 1), float, None,
                                 help=f"one entry of --{base.replace('_', '-', 1)}")
        return ps

    def namespace(self, params: dict) -> argparse.Namespace:
        """The ``granmc estimate`` namespace of a point: the base flags, with the
        addressed gradient entries written into ``grad_u``/``grad_T``/``grad_nu``."""
        from ..scenes.commands import UsageError, parse_matrix, parse_vector
        if getattr(self, "_defaults", None) is None:
            self._defaults = {n: p.default for n, p in self.parameters().items() if "." not in n}
        ns = argparse.Namespace(**{**self._defaults, **_resolved(params)})
        comps = {k: v for k, v in params.items() if "." in k and v is not None}
        for base in COMPONENT_BASES:
            mine = {k: v for k, v in comps.items() if k.startswith(base + ".")}
            if not mine:
                continue
            if base == "grad_u" and ns.shear is not None:
                raise UsageError("give either --shear or --grad-u.ij entries, not both")
            cur = getattr(ns, base)
            flag = "--" + base.replace("_", "-", 1)
            if base == "grad_u":
                m = [list(r) for r in (parse_matrix(flag, cur) if cur is not None else [[0.0] * 3] * 3)]
                for k, v in mine.items():
                    i, j = component_index(k)[1]
                    m[i][j] = float(v)
                setattr(ns, base, ";".join(",".join(repr(x) for x in r) for r in m))
            else:
                vec = list(parse_vector(flag, cur))
                for k, v in mine.items():
                    vec[component_index(k)[1][0]] = float(v)
                setattr(ns, base, ",".join(repr(x) for x in vec))
        return ns

    def state(self, params: dict):
        from ..scenes.commands import state_from_args
        return state_from_args(self.namespace(params))

    def validate(self, sweep) -> None:
        if sweep.base.get("time_budget") is not None or "time_budget" in sweep.swept_names:
            raise InputError("--time-budget is not reproducible (the sample count depends on the "
                             "machine); use --samples or --rtol in a sweep")
        from ..theory.state import check_int, check_real
        for p in sweep.points():           # cheap checks, before any work
            self.state(p.params)
            q = p.params
            for name in ("samples", "max_samples"):
                if q.get(name) is not None:
                    check_int(name, q[name], 2, accept_float=True)
            if q.get("rtol") is not None:
                check_real("rtol", q["rtol"], lo=0.0, hi=1.0, lo_open=True, hi_open=True)

    def outputs(self, sweep):
        return [(f"{n}{s}", float) for n in OUTPUT_NAMES for s in ("", "_stderr", "_closed")]

    def warmup(self, sweep) -> None:
        from ..integrals.estimator import estimate
        seen = set()
        for p in sweep.points():
            key = (p.params.get("sampler"), p.params.get("f2"))
            if key in seen:
                continue
            seen.add(key)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                estimate(self.state(p.params), samples=1 << 16, seed=0, sampler=key[0], f2=key[1])
            if len(seen) == len(_choices(sweep, "sampler")) * len(_choices(sweep, "f2")):
                break

    def run(self, point) -> dict:
        from ..integrals.estimator import estimate
        ns = self.namespace(point.params)
        from ..scenes.commands import state_from_args
        st = state_from_args(ns)
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                r = estimate(st, samples=ns.samples, rtol=ns.rtol, time_budget=ns.time_budget,
                             max_samples=ns.max_samples, seed=point.seed, sampler=ns.sampler,
                             f2=ns.f2, outputs=getattr(ns, "outputs", None))
            except InputError as exc:      # e.g. overflow at this point only
                return dict(seconds=time.perf_counter() - t0, method=ns.sampler or "",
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


# --------------------------------------------------------------------------
# couette: granmc shear
# --------------------------------------------------------------------------
COUETTE_OUTPUTS = ("S_over_N", "S_over_N_stderr", "lambda", "lambda_stderr", "S", "S_stderr",
                   "profile_nu_min", "profile_nu_max", "profile_T_min", "profile_T_max", "rho_bar",
                   "iterations")


class CouetteRunner(Runner):
    """One plane-Couette solve per point, with the ``granmc shear`` parameters.
    A point without a positive-temperature solution gets a row whose ``error``
    is the solver's reason and message (outputs empty)."""

    kind = "couette"

    def parameters(self) -> dict[str, Param]:
        from ..scenes.commands import add_shear_parser
        return _params_from_cli(add_shear_parser, skip={"seed", "json", "plot"})

    @staticmethod
    def solver_args(p: dict) -> tuple[str, dict]:
        """(solver name, keyword arguments) of a point; InputError for bad combinations
        (:func:`granmc.scenes.commands.shear_solver_args`, as ``granmc shear``)."""
        from ..scenes.commands import shear_solver_args
        return shear_solver_args(p)

    def validate(self, sweep) -> None:
        for name in ("e", "L", "U", "N"):
            if sweep.base.get(name) is None and name not in sweep.swept_names:
                raise InputError(f"--{name} is required for a couette sweep")
        from ..theory.state import check_int, check_real
        for p in sweep.points():
            q = p.params
            self.solver_args(q)
            if q["closure"] != "mc":
                self.closure(q, None)             # e, alpha, g0, nu_max, mfix_alpha ranges
            elif q.get("mc_rtol") is not None:
                check_real("mc-rtol", q["mc_rtol"], lo=0.0, hi=0.5, lo_open=True)
            check_real("L", q["L"], lo=0.0, lo_open=True)
            check_real("N", q["N"], lo=0.0, lo_open=True)
            check_int("points", q["points"], 5, 1_000_001)

    def outputs(self, sweep):
        return [(c, int if c == "iterations" else float) for c in COUETTE_OUTPUTS]

    def warmup(self, sweep) -> None:
        if "mc" in _choices(sweep, "closure"):
            from ..integrals.estimator import estimate
            from ..theory.state import FlowState
            estimate(FlowState(nu=0.3, e=0.8), samples=1 << 16, seed=0)

    @staticmethod
    def closure(p: dict, seed):
        """The point's closure, built exactly as ``granmc shear`` builds it
        (:func:`granmc.scenes.commands.shear_closure`: g0, nu_max, mfix_alpha and
        the MC options all reach it; the MC closure takes the point's seed)."""
        from types import SimpleNamespace
        from ..scenes.commands import shear_closure
        q = {k: p.get(k) for k in ("closure", "e", "alpha", "g0", "nu_max", "mfix_alpha", "mc_rtol")}
        q["mc_allow_unconverged"] = bool(p.get("mc_allow_unconverged"))
        q["seed"] = seed if p["closure"] == "mc" else None
        return shear_closure(SimpleNamespace(**q))

    def run(self, point) -> dict:
        from ..flow import shear
        p = point.params
        t0 = time.perf_counter()
        name, kw = self.solver_args(p)
        mc = p["closure"] == "mc"
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            closure = self.closure(p, point.seed)
            samples = closure.info["samples"] if mc else None
            try:
                res = getattr(shear, name)(closure, **kw, path=p.get("path") or "auto")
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
        row.update(samples=samples, seconds=time.perf_counter() - t0, method=closure.name,
                   warnings=warning_codes(res, caught))
        return row


# --------------------------------------------------------------------------
# dem-shear: a LAMMPS homogeneous shear (granmc.dem)
# --------------------------------------------------------------------------
DEM_PARAMS = (("nu", float, None, "solid fraction", True), ("e", float, None, "restitution", True),
              ("particles", int, 1000, "number of spheres", False),
              ("strain", float, 200.0, "total shear strain", False),
              ("stiffness", float, None, "k_n (default 2e4 shear_rate^2)", False),
              ("max_overlap", float, None, "instead of stiffness: the largest binary overlap", False),
              ("shear_rate", float, 1.0, "gamma_dot", False),
              ("alpha", float, 1.0, "alpha of the J&S prediction", False),
              ("g0", str, "carnahan-starling", "g0 model of the closure predictions", False),
              ("nu_max", float, None, "divergence of g0 'lun-savage'", False),
              ("dt_fraction", float, 50.0, "time step = contact time / dt_fraction", False),
              ("block_strain", float, 0.05, "strain per averaging block", False),
              ("replicas", int, 4, "independent runs; SEs from their scatter (t, replicas-1 dof)", False))
DEM_OBSERVABLES = ("T", "S", "N", "S_over_N")


def _dem_label(name: str) -> str:
    """Column prefix of a closure of :func:`granmc.dem.closure_set`."""
    return "closed" if name.startswith("closed(") else name.replace("-", "_")


class DemShearRunner(Runner):
    """One LAMMPS homogeneous-shear run per point (:func:`granmc.dem.run_dem_shear`),
    seeded by the point's seed.  Columns: the P components, T, S_over_N and the
    pressure with their ``_stderr`` (between-replica with ``replicas`` >= 2, Student t
    with ``se_dof`` = replicas - 1; ``T_within_stderr``, ``S_over_N_within_stderr``
    and ``pressure_within_stderr`` are the within-run SEs for comparison), the overlaps, the effective sample count,
    and per closure (``closed`` at the point's alpha, ``lun``,
    ``lun_collisional``, ``lun_mfix``) the predicted T, S, N and S/N."""

    kind = "dem-shear"

    def parameters(self) -> dict[str, Param]:
        from ..theory.g0 import G0_MODELS
        return {n: Param(n, "--" + n.replace("_", "-"), t, d, tuple(G0_MODELS) if n == "g0" else None,
                         h, req) for n, t, d, h, req in DEM_PARAMS}

    def case(self, params: dict, seed: int = 0):
        from ..dem import DemShear
        kw = {n: params[n] for n, *_ in DEM_PARAMS if params.get(n) is not None}
        for n in ("particles", "replicas"):
            if n in kw:
                kw[n] = int(kw[n])
        return DemShear(seed=int(seed) % (2 ** 31), **kw)

    def validate(self, sweep) -> None:
        for p in sweep.points():        # DemShear checks every key and combination
            self.case(p.params)

    def outputs(self, sweep):
        from ..dem.result import _COMP, LUN_CLOSURES
        cols = [f"P_{c}" for c in _COMP] + ["T", "S_over_N", "pressure"]
        out = [(f"{c}{s}", float) for c in cols for s in ("", "_stderr")]
        out += [(f"{c}_within_stderr", float) for c in ("T", "S_over_N", "pressure")]
        out += [(c, float) for c in ("overlap_max", "overlap_mean", "n_eff", "cut_strain")]
        out += [("replicas", int), ("se_dof", int)]
        for name in ("closed",) + LUN_CLOSURES:
            out += [(f"{_dem_label(name)}_{o}", float) for o in DEM_OBSERVABLES]
        return out

    def run(self, point) -> dict:
        from ..dem import run_dem_shear
        t0 = time.perf_counter()
        case = self.case(point.params, point.seed)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = run_dem_shear(case)       # DemUnavailable propagates: no point can run
        row = {}
        for name, (v, se) in res.components().items():
            row[name], row[name + "_stderr"] = v, se
        row.update(overlap_max=res.overlap_max, overlap_mean=res.overlap_mean,
                   n_eff=res.steady["n_eff"], cut_strain=res.steady["cut_strain"],
                   replicas=res.replicas, se_dof=res.se_dof)
        for c in ("T", "S_over_N", "pressure"):
            row[f"{c}_within_stderr"] = (res.within_run_stderr[c] if res.within_run_stderr
                                         else row[f"{c}_stderr"])
        for name, block in res.closures.items():
            for o in DEM_OBSERVABLES:
                row[f"{_dem_label(name)}_{o}"] = block[o]["predicted"] if o in block else None
        row.update(samples=int(res.run["steps"]), seconds=time.perf_counter() - t0, method="lammps",
                   warnings=warning_codes(res, caught))
        return row


register("state", StateRunner())
register("couette", CouetteRunner())
register("dem-shear", DemShearRunner())
