"""The scene schema: kinds, their keys, types, ranges and defaults.

A *kind* (``kind = "state"``, ``kind = "couette"``, ...) is one
:class:`Kind` in the registry :data:`KINDS`: its top-level keys, its tables
(e.g. ``[accuracy]``), a cross-key ``check``, the equivalent CLI ``command``
and an ``execute`` function (:mod:`granmc.scenes.execute`).  A new kind is
added by building a :class:`Kind` and calling :func:`register_kind`; nothing
in the other kinds changes.  Modules listed in :data:`PLUGIN_MODULES` are
imported on the first lookup of a kind that is not registered yet, so a layer
above (e.g. ``granmc.dem``) can register its kind from its own module.

Keys are named as the Python parameters; every default is the CLI's default.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["Key", "Kind", "KINDS", "register_kind", "get_kind", "REQUIRED", "ABSENT",
           "PLUGIN_MODULES", "kind_names"]


class _Marker:
    def __init__(self, name):
        self.name = name

    def __repr__(self):
        return self.name


REQUIRED = _Marker("REQUIRED")   # no default: the scene must give it
ABSENT = _Marker("ABSENT")       # optional: absent unless given (no default value)

TYPES = ("float", "int", "count", "bool", "str", "vector3", "matrix3", "names")


@dataclass(frozen=True)
class Key:
    """One key of a scene.

    ``type`` is one of ``float`` (TOML float or integer), ``int`` (integer),
    ``count`` (integer, or a float with an integral value such as ``1e6``),
    ``bool``, ``str``, ``vector3`` (3 numbers), ``matrix3`` (3 rows of 3
    numbers) or ``names`` (a list of strings).  ``lo``/``hi`` bound numbers
    (open with ``lo_open``/``hi_open``); ``choices`` bounds strings (and the
    entries of ``names`` when given).
    """

    name: str
    type: str
    default: Any = ABSENT
    help: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | Callable[[], tuple] | None = None

    def __post_init__(self):
        if self.type not in TYPES:
            raise ValueError(f"unknown key type {self.type!r}")

    def allowed(self) -> tuple | None:
        c = self.choices
        return tuple(c()) if callable(c) else c

    def range_text(self) -> str:
        lb = "(" if (self.lo_open or self.lo is None) else "["
        rb = ")" if (self.hi_open or self.hi is None) else "]"
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{lb}{lo}, {hi}{rb}"


@dataclass
class Kind:
    """A kind of scene.

    Attributes
    ----------
    name : str
        The value of ``kind``.
    keys : dict
        Top-level :class:`Key` objects, in the order ``--dry-run`` writes them.
    tables : dict
        ``{table name: {key name: Key}}``, e.g. ``{"accuracy": {...}}``.
    check : callable(resolved, fail)
        Cross-key validation of a resolved scene; calls ``fail(key, reason)``
        (which raises) on bad input.  May fill derived defaults in place.
    command : callable(resolved) -> list of str, optional
        The equivalent ``granmc`` command line (without ``--json``).
    execute : callable(resolved) -> SceneRun
        Runs the scene (:class:`granmc.scenes.execute.SceneRun`).
    help : str
        One line for ``--help`` and the docs.
    """

    name: str
    keys: dict
    tables: dict = field(default_factory=dict)
    check: Callable | None = None
    command: Callable | None = None
    execute: Callable | None = None
    help: str = ""

    def all_keys(self) -> dict:
        """``{dotted name: Key}`` over the top level and every table."""
        d = dict(self.keys)
        for t, ks in self.tables.items():
            d.update({f"{t}.{k}": v for k, v in ks.items()})
        return d


KINDS: dict[str, Kind] = {}
# modules imported on the first lookup of an unregistered kind (they call register_kind)
PLUGIN_MODULES: list[str] = ["granmc.scenes.dem"]


def register_kind(kind: Kind, *, replace: bool = False) -> Kind:
    """Add ``kind`` to the registry (``replace=True`` to redefine one)."""
    if kind.name in KINDS and not replace:
        raise ValueError(f"scene kind {kind.name!r} is already registered")
    for k in list(kind.keys) + [k for t in kind.tables.values() for k in t]:
        if k == "kind":
            raise ValueError("'kind' is reserved")
    KINDS[kind.name] = kind
    return kind


def _load_plugins() -> None:
    import importlib
    for mod in list(PLUGIN_MODULES):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod and not mod.startswith(f"{exc.name}."):
                raise


def get_kind(name: str) -> Kind | None:
    if name not in KINDS:
        _load_plugins()
    return KINDS.get(name)


def kind_names() -> list[str]:
    _load_plugins()
    return list(KINDS)


# ====================================================================== built-in kinds
# Keys of the built-in kinds; defaults are the CLI's (granmc estimate / granmc shear).
def _g0_names():
    from ..theory.g0 import G0_MODELS
    return tuple(G0_MODELS)


def _f2_kinds():
    from ..theory.f2 import F2_KINDS
    return F2_KINDS


def _samplers():
    from ..integrals.estimator import SAMPLER_CHOICES
    return SAMPLER_CHOICES


def _output_names():
    from ..integrals.planning import OUTPUT_ALIASES
    from ..results import OUTPUT_NAMES
    return tuple(OUTPUT_NAMES) + tuple(OUTPUT_ALIASES)


def _closure_names():
    from ..flow import closures
    return tuple(getattr(closures, "CLOSURE_NAMES", ("closed", "mc", "lun")))


_ZERO3 = (0.0, 0.0, 0.0)
DEFAULT_SAMPLES = 1 << 22      # the estimator's fixed count when no accuracy target is given

STATE_KEYS = {
    "nu": Key("nu", "float", 0.3, "solid fraction", lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    "e": Key("e", "float", 0.8, "coefficient of restitution", lo=0.0, hi=1.0),
    "alpha": Key("alpha", "float", 1.0, "anisotropy of g, eq (36)", lo=0.0),
    "T": Key("T", "float", 1.0, "fluctuation energy", lo=0.0, lo_open=True),
    "grad_u": Key("grad_u", "matrix3", (_ZERO3, _ZERO3, _ZERO3),
                  "velocity gradient rows, L[i][j] = du_i/dx_j"),
    "grad_T": Key("grad_T", "vector3", _ZERO3, "temperature gradient"),
    "grad_nu": Key("grad_nu", "vector3", _ZERO3, "solid-fraction gradient (f2 = 'exact' only)"),
    "sigma": Key("sigma", "float", 1.0, "particle diameter", lo=0.0, lo_open=True),
    "mass": Key("mass", "float", 1.0, "particle mass", lo=0.0, lo_open=True),
    "f2": Key("f2", "str", "linear", "pair distribution (38) or (37)", choices=_f2_kinds),
    "g0": Key("g0", "str", "carnahan-starling", "radial distribution model", choices=_g0_names),
    "nu_max": Key("nu_max", "float", ABSENT, "divergence of g0 'lun-savage' (default 0.64)",
                  lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    "outputs": Key("outputs", "names", ABSENT, "outputs to compute, default all",
                   choices=_output_names),
}
STATE_ACCURACY = {
    "rtol": Key("rtol", "float", ABSENT, "target relative SE of every requested non-zero output",
                lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    "samples": Key("samples", "count", ABSENT, f"fixed sample count (default {DEFAULT_SAMPLES})", lo=2),
    "time_budget": Key("time_budget", "float", ABSENT, "seconds to sample for", lo=0.0, lo_open=True),
    "max_samples": Key("max_samples", "count", 2_000_000_000, "cap for rtol/time_budget", lo=2),
    "sampler": Key("sampler", "str", "auto", "Monte Carlo method", choices=_samplers),
    "seed": Key("seed", "int", 0, "random seed", lo=0),
    "threads": Key("threads", "int", ABSENT, "numba threads (default all; numbers do not change)", lo=1),
}


def _flowstate_has_g0() -> bool:
    import dataclasses
    from ..theory.state import FlowState
    return "g0" in {f.name for f in dataclasses.fields(FlowState)}


def _check_g0(sc, fail):
    """Fill nu_max for lun-savage, reject it for the others (as get_g0 does)."""
    from ..errors import InputError
    from ..theory.g0 import get_g0
    try:
        model = get_g0(sc["g0"], sc.get("nu_max"))
    except InputError as exc:
        fail("nu_max" if "nu_max" in sc else "g0", str(exc))
    if sc["g0"] == "lun-savage":
        sc["nu_max"] = float(model.nu_max)
    return model


def check_state_scene(sc, fail, raw) -> None:
    from ..errors import InputError
    acc = sc["accuracy"]
    modes = [k for k in ("rtol", "samples", "time_budget") if k in acc]
    if len(modes) > 1:
        fail("accuracy", f"give at most one of rtol, samples, time_budget, got {', '.join(modes)}")
    if not modes:
        acc["samples"] = DEFAULT_SAMPLES
    _check_g0(sc, fail)
    if sc["g0"] != "carnahan-starling" and not _flowstate_has_g0():
        fail("g0", "this granmc has no g0 models in the estimator yet (carnahan-starling only)")
    if sc["f2"] == "exact" and acc["sampler"] not in ("auto", "plain"):
        fail("accuracy.sampler", f"the exact f2 (37) has only the plain sampler (or auto), got "
                                 f"{acc['sampler']!r}")
    if sc["f2"] == "linear" and any(x != 0.0 for x in sc["grad_nu"]):
        fail("grad_nu", "has no effect with f2 = 'linear' (the density gradient drops out of "
                        "(38)); use f2 = 'exact' (37), or remove it")
    try:   # the physics checks of the estimator (state, reduced gradients), before any work
        from ..theory.f2 import pair_model
        pair_model(make_state(sc), sc["f2"])
    except InputError as exc:
        fail(None, str(exc))


def make_state(sc):
    """The :class:`~granmc.theory.state.FlowState` of a resolved state scene."""
    from ..theory.state import FlowState
    kw = dict(nu=sc["nu"], e=sc["e"], alpha=sc["alpha"], T=sc["T"], grad_u=sc["grad_u"],
              grad_T=sc["grad_T"], grad_nu=sc["grad_nu"], sigma=sc["sigma"], m=sc["mass"])
    if _flowstate_has_g0():
        kw.update(g0=sc["g0"], nu_max=sc.get("nu_max"))
    return FlowState(**kw)


def _num(x) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return ",".join(_num(a) for a in v)


def state_command(sc) -> list[str]:
    """The ``granmc estimate`` command line of a resolved state scene."""
    acc = sc["accuracy"]
    argv = ["estimate"] + [f"--{k}={_num(sc[k])}" for k in ("nu", "e", "alpha", "T")]
    argv += [f"--grad-u={';'.join(_vec(r) for r in sc['grad_u'])}", f"--grad-T={_vec(sc['grad_T'])}",
             f"--grad-nu={_vec(sc['grad_nu'])}", f"--sigma={_num(sc['sigma'])}",
             f"--mass={_num(sc['mass'])}", f"--f2={sc['f2']}"]
    if _flowstate_has_g0():
        argv.append(f"--g0={sc['g0']}")
        if "nu_max" in sc:
            argv.append(f"--nu-max={_num(sc['nu_max'])}")
    for k, flag in (("rtol", "--rtol"), ("samples", "--samples"), ("time_budget", "--time-budget")):
        if k in acc:
            argv.append(f"{flag}={acc[k]!r}")
    argv += [f"--max-samples={acc['max_samples']}", f"--sampler={acc['sampler']}", f"--seed={acc['seed']}"]
    if "threads" in acc:
        argv.append(f"--threads={acc['threads']}")
    if "outputs" in sc:
        argv.append(f"--outputs={','.join(sc['outputs'])}")
    return argv


COUETTE_KEYS = {
    "e": Key("e", "float", REQUIRED, "coefficient of restitution in [0, 1]", lo=0.0, hi=1.0),
    "alpha": Key("alpha", "float", ABSENT, "anisotropy of closure closed|mc (default 1)", lo=0.0),
    "L": Key("L", "float", REQUIRED, "gap width", lo=0.0, lo_open=True),
    "U": Key("U", "float", REQUIRED, "wall speed: u(+-L/2) = +-U, or u(L) = U with gravity"),
    "Q": Key("Q", "float", ABSENT, "energy flux out through each wall (required without gravity)"),
    "N": Key("N", "float", REQUIRED, "normal stress (bottom pressure with gravity)"),
    "points": Key("points", "int", 201, "grid vertices", lo=3),
    "closure": Key("closure", "str", "closed", "closure", choices=_closure_names),
    "g0": Key("g0", "str", "carnahan-starling", "radial distribution model", choices=_g0_names),
    "nu_max": Key("nu_max", "float", ABSENT, "divergence of g0 'lun-savage' (default 0.64)",
                  lo=0.0, hi=1.0, lo_open=True, hi_open=True),
    "mfix_alpha": Key("mfix_alpha", "float", ABSENT, "MFIX ALPHA of the (2+A)/3 viscosity factor, "
                      "closure = 'lun-mfix' only (default 1.6)"),
    "path": Key("path", "str", "auto", "solver path", choices=("auto", "scaling", "general")),
    "gravity": Key("gravity", "float", ABSENT, "gravitational acceleration G (omit: no gravity)", lo=0.0),
    "rho_bar": Key("rho_bar", "float", ABSENT, "mean density, density = 'mean' (eq 51)",
                   lo=0.0, lo_open=True),
    "Q_bottom": Key("Q_bottom", "float", ABSENT, "q_z(0) = -Q_bottom (gravity)"),
    "Q_top": Key("Q_top", "float", ABSENT, "q_z(L) = +Q_top (gravity)"),
    "density": Key("density", "str", ABSENT, "mean or full density (gravity; default mean)",
                   choices=("mean", "full")),
    "plot": Key("plot", "str", ABSENT, "write the u, T, nu profiles to this PNG"),
}
COUETTE_ACCURACY = {
    "rtol": Key("rtol", "float", 2e-3, "estimator rtol of closure = 'mc'", lo=0.0, hi=0.5, lo_open=True),
    "seed": Key("seed", "int", 0, "estimator seed of closure = 'mc'", lo=0),
    "allow_unconverged": Key("allow_unconverged", "bool", False,
                             "use MC coefficients that missed rtol (with a not-converged warning)"),
}


def _shear_has_g0() -> bool:
    import inspect
    from ..flow.closures import make_closure
    return "g0" in inspect.signature(make_closure).parameters


def check_couette_scene(sc, fail, raw) -> None:
    grav = "gravity" in sc
    if sc["closure"] != "mc":
        if "accuracy" in raw:
            fail("accuracy", f"applies only to closure = 'mc' (the Monte Carlo closure), "
                             f"not {sc['closure']!r}")
        sc.pop("accuracy", None)
    lun = sc["closure"].startswith("lun")
    if lun and "alpha" in sc:
        fail("alpha", f"the Lun closures have no alpha; remove it for closure = {sc['closure']!r}")
    if not lun and "alpha" not in sc:
        sc["alpha"] = 1.0
    _check_g0(sc, fail)
    if (sc["g0"] != "carnahan-starling" or "nu_max" in sc) and not _shear_has_g0():
        fail("g0", "this granmc has no g0 models in the shear solver yet (carnahan-starling only)")
    if "mfix_alpha" in sc and sc["closure"] != "lun-mfix":
        fail("mfix_alpha", f"applies only to closure = 'lun-mfix', not {sc['closure']!r}")
    if not grav:
        for k in ("rho_bar", "Q_bottom", "Q_top", "density"):
            if k in sc:
                fail(k, "needs gravity (set gravity = G)")
        if "Q" not in sc:
            fail("Q", "is required without gravity")
        return
    if "Q" in sc:
        if "Q_bottom" in sc or "Q_top" in sc:
            fail("Q", "give either Q (both plates) or Q_bottom and Q_top with gravity")
        sc["Q_bottom"] = sc["Q_top"] = sc.pop("Q")
    for k in ("Q_bottom", "Q_top"):
        if k not in sc:
            fail(k, "is required with gravity (or give Q for both plates)")
    sc.setdefault("density", "mean")
    if sc["density"] == "mean" and "rho_bar" not in sc:
        fail("rho_bar", "is required with density = 'mean' (eq 51)")
    if sc["density"] == "full" and "rho_bar" in sc:
        fail("rho_bar", "is not an input with density = 'full' (rho_bar is reported)")


def couette_command(sc) -> list[str]:
    """The ``granmc shear`` command line of a resolved couette scene."""
    argv = ["shear", f"--e={_num(sc['e'])}"]
    if "alpha" in sc:
        argv.append(f"--alpha={_num(sc['alpha'])}")
    argv += [f"--L={_num(sc['L'])}", f"--U={_num(sc['U'])}"]
    if "Q" in sc:
        argv.append(f"--Q={_num(sc['Q'])}")
    argv += [f"--N={_num(sc['N'])}", f"--points={sc['points']}", f"--closure={sc['closure']}"]
    if _shear_has_g0():
        argv.append(f"--g0={sc['g0']}")
        if "nu_max" in sc:
            argv.append(f"--nu-max={_num(sc['nu_max'])}")
    if "mfix_alpha" in sc:
        argv.append(f"--mfix-alpha={_num(sc['mfix_alpha'])}")
    if "path" in sc:
        argv.append(f"--path={sc['path']}")
    if "accuracy" in sc:
        argv += [f"--mc-rtol={_num(sc['accuracy']['rtol'])}", f"--seed={sc['accuracy']['seed']}"]
        if sc["accuracy"].get("allow_unconverged"):
            argv.append("--mc-allow-unconverged")
    for k, flag in (("gravity", "--gravity"), ("rho_bar", "--rho-bar"), ("Q_bottom", "--Q-bottom"),
                    ("Q_top", "--Q-top")):
        if k in sc:
            argv.append(f"{flag}={_num(sc[k])}")
    if "density" in sc:
        argv.append(f"--density={sc['density']}")
    if "plot" in sc:
        argv.append(f"--plot={sc['plot']}")
    return argv
