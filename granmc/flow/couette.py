"""The ``couette`` problem (plane shear flow, section 7) and the transport
coefficients of a closure at one state, as typed problems.

:data:`COUETTE_SPEC` is the one definition of the inputs of ``granmc
shear``, of a ``kind = "couette"`` scene and of a ``couette`` sweep;
:data:`COEFFICIENTS_SPEC` those of ``granmc coefficients`` (the closure
inputs are the same :class:`~granmc.spec.Input` objects).  The closure is
built in one place (:func:`build_closure`), the solver called in one place
(:meth:`CouetteProblem.solve`) and the table printed by one function
(:func:`couette_text`).  Pure Python at import (no numpy): the command
line's ``--help`` reads the specs.
"""
from __future__ import annotations

from ..names import (CLOSURE_NAMES, CLOSURES, DEFAULT_MC_RTOL, G0_NAMES, GRAVITY_FOLLOW_PARAMETERS,
                     MFIX_ALPHA, PATHS, WALL_LATTICES, WALL_NAMES, WALLS)
from ..problem import Problem
from ..spec import ABSENT, REQUIRED, Input, Spec
from ..theory import inputs as _state

__all__ = ["COUETTE_SPEC", "COEFFICIENTS_SPEC", "CouetteProblem", "CoefficientsProblem",
           "MC_RTOL", "MFIX_ALPHA", "build_closure", "couette_text"]

# ---------------------------------------------------------------- the closure's inputs
CLOSURE = Input("closure", "str", "closed", "; ".join(f"{e.name}: {e.help}" for e in CLOSURES),
                choices=CLOSURE_NAMES)
E = Input("e", "float", REQUIRED, "coefficient of restitution", lo=0.0, hi=1.0)
ALPHA = Input("alpha", "float", ABSENT, "anisotropy alpha of closure closed|mc (default 1); the Lun "
              "closures have none", lo=0.0)
G0 = Input("g0", "str", _state.G0.default, "contact value g0(nu) of every coefficient",
           choices=G0_NAMES)
NU_MAX = _state.NU_MAX
MFIX = Input("mfix_alpha", "float", ABSENT, f"MFIX ALPHA of the (2+A)/3 viscosity factor, closure "
             f"lun-mfix only (default {MFIX_ALPHA:g}; A = 1 is the original theory)")
_ACC = "accuracy"
MC_RTOL = Input("rtol", "float", DEFAULT_MC_RTOL, "estimator rtol of closure mc", lo=0.0, hi=0.5, lo_open=True,
                table=_ACC, dest="mc_rtol")
MC_SEED = Input("seed", "int", 0, "estimator seed of closure mc", lo=0, table=_ACC, sweep=False)
MC_ALLOW = Input("allow_unconverged", "bool", False, "use MC coefficients that missed rtol (with a "
                 "not-converged warning) instead of failing (exit 3)", table=_ACC,
                 dest="mc_allow_unconverged")
CLOSURE_INPUTS = (CLOSURE, E, ALPHA, G0, NU_MAX, MFIX)
MC_INPUTS = (MC_RTOL, MC_SEED, MC_ALLOW)

# ---------------------------------------------------------------- the Couette problem's own
L = Input("L", "float", REQUIRED, "gap width", lo=0.0, lo_open=True, unit="sigma")
U = Input("U", "float", REQUIRED, "wall speed: u(+-L/2) = +-U, or u(L) = U with gravity "
          "between specified walls (physical walls move at -+U with or without gravity)",
          unit="sqrt(T) scale (reduced)")
Q = Input("Q", "float", ABSENT, "energy flux out through each wall, q_z(+-L/2) = +-Q (required "
          "without gravity)")
N = Input("N", "float", ABSENT, "normal stress (the bottom pressure with gravity); pressure "
          "control: give N or nu_mean", lo=0.0, lo_open=True)
NU_MEAN = Input("nu_mean", "float", ABSENT, "volume control: the gap-averaged solid fraction (N is "
                "then an output); physical walls only; below the densest packing of spheres 0.7405",
                lo=0.0, hi=_state.DENSEST_PACKING, lo_open=True, hi_open=True)
BRANCHES = Input("branches", "str", "auto", "steady-state search: auto (uniform problems: every root; "
                 "otherwise deflated Newton within ~3x a solve), all (search longer), none (one solve)",
                 choices=("auto", "all", "none"))
STABILITY = Input("stability", "str", ABSENT, "vertical control of the stability test: lid (a loaded "
                  "lid, mass conserved, the gap free; default with N), volume (a closed cell; "
                  "default with nu_mean), reservoir (N held by exchange with a reservoir at a "
                  "fixed gap; for comparison)", choices=("lid", "volume", "reservoir"))
#: the inputs a branch under gravity can be followed in (the continuation's, G by its scene key)
_GRAVITY_FOLLOW = tuple("gravity" if p == "G" else p for p in GRAVITY_FOLLOW_PARAMETERS)
FOLLOW = Input("follow", "str", ABSENT, "follow every listed steady state in this input by "
               "pseudo-arclength continuation to the value 'to', locating folds, pitchforks and Hopf "
               "points (Q between plates, nu_mean between physical walls; under gravity between "
               f"plates: {', '.join(_GRAVITY_FOLLOW)})",
               choices=("Q", "N", "nu_mean", "U", "L", "gravity", "Q_bottom", "Q_top"), sweep=False)
TO = Input("to", "float", ABSENT, "the end value of the continuation in 'follow'", sweep=False)
FOLLOW_POINTS = Input("follow_points", "int", ABSENT, "grid of the continuation and its "
                      "eigenproblems (default 61)", lo=11, hi=2001, sweep=False)
BRANCH = Input("branch", "int", ABSENT, "return steady state number BRANCH of the list in "
               "'branches' (default: the stable one)", lo=0)


def _wall_inputs(table, prefix, where):
    """The inputs of one wall table ([wall], [wall.bottom], [wall.top])."""
    d = (lambda n: f"{prefix}{n}") if prefix else (lambda n: n)
    return (
        Input("model", "str", "specified" if not prefix else ABSENT,
              f"wall model {where}: {', '.join(WALL_NAMES)} (granmc list)",
              choices=WALL_NAMES, table=table, dest=d("wall")),
        Input("specularity", "float", ABSENT, f"specularity phi of johnson-jackson {where}", lo=0.0,
              hi=1.0, table=table, dest=d("specularity")),
        Input("e_wall", "float", ABSENT, f"particle-wall restitution e_w {where} (johnson-jackson, "
              "bumpy)", lo=0.0, hi=1.0, lo_open=True, table=table, dest=d("e_wall")),
        Input("diameter", "float", ABSENT, f"wall-sphere diameter sigma_w of bumpy {where}", lo=0.0,
              lo_open=True, table=table, dest=d("wall_diameter"), unit="sigma"),
        Input("spacing", "float", ABSENT, f"wall-sphere spacing s of bumpy {where} (centre to "
              "centre)", lo=0.0, lo_open=True, table=table, dest=d("wall_spacing"), unit="sigma"),
        Input("lattice", "str", ABSENT, f"lattice of bumpy {where} (default square)",
              choices=WALL_LATTICES, table=table, dest=d("wall_lattice")),
        Input("integrals", "str", ABSENT, f"collision integrals of bumpy {where}: one-collision "
              "(default; every exposed cap point sees the full Maxwellian) or traced (flights "
              "traced through every collision, shadowing included)",
              choices=("one-collision", "traced"), table=table, dest=d("wall_integrals")),
        Input("contact", "str", ABSENT, f"contact density of bumpy {where}: contact-theorem "
              "(default; n (1 + 4 nu g0)), g0 (n g0), normal-balance (the wall's normal traction "
              "equals the flow's pressure)", choices=("contact-theorem", "g0", "normal-balance"),
              table=table, dest=d("wall_contact")),
    )


WALL_INPUTS = (_wall_inputs("wall", "", "at both walls") + _wall_inputs("wall.bottom", "bottom_",
               "at the bottom wall (overrides [wall])") + _wall_inputs("wall.top", "top_",
               "at the top wall (overrides [wall])"))
POINTS = Input("points", "int", 201, "grid vertices", lo=5, hi=1_000_001)
PATH = Input("path", "str", "auto", "solver path (auto: scaling for closures of the form a Phi T^k)",
             choices=PATHS)
GRAVITY = Input("gravity", "float", ABSENT, "gravitational acceleration G (not set: no gravity)",
                lo=0.0)
RHO_BAR = Input("rho_bar", "float", ABSENT, "mean density, density = mean (eq 51)", lo=0.0,
                lo_open=True)
Q_BOTTOM = Input("Q_bottom", "float", ABSENT, "q_z(0) = -Q_bottom (gravity)")
Q_TOP = Input("Q_top", "float", ABSENT, "q_z(L) = +Q_top (gravity)")
DENSITY = Input("density", "str", ABSENT, "mean or full density (gravity; default mean)",
                choices=("mean", "full"))
PLOT = Input("plot", "str", ABSENT, "write the u, T, nu profiles to this PNG file", sweep=False)
_WALL_KEYS = {i.name for i in WALL_INPUTS if i.table == "wall"} - {"model"}   # a [wall] table's keys


def check_closure(sc, fail, given) -> None:
    """The closure's rules (shared by couette and coefficients)."""
    from ..integrals.problem import _check_g0
    entry = CLOSURES.get(sc["closure"])
    if "estimator" not in entry.tags:
        mc = sorted(k for k in given if k.startswith(_ACC + "."))
        if mc:
            names = ", ".join(COUETTE_SPEC.by_key()[k].dest for k in mc)
            fail(_ACC, f"{names} appl{'y' if len(mc) > 1 else 'ies'} only to closure "
                       f"{', '.join(CLOSURES.with_tag('estimator'))} (the Monte Carlo closure), "
                       f"not {sc['closure']!r}")
        sc.pop(_ACC, None)
    if not entry.takes("alpha") and "alpha" in sc:
        fail("alpha", f"is not an input of closure {sc['closure']!r} ({entry.help}: it has no "
                      "alpha); remove it")
    if entry.takes("alpha") and "alpha" not in sc:
        sc["alpha"] = 1.0
    _check_g0(sc, fail)
    if "mfix_alpha" in sc and not entry.takes("mfix_alpha"):
        fail("mfix_alpha", f"applies only to closure {', '.join(CLOSURES.with_param('mfix_alpha'))}, "
                           f"not {sc['closure']!r}")


def wall_settings(sc) -> dict:
    """``{"bottom": (model, {param: value}), "top": ...}`` of a resolved scene:
    [wall.bottom]/[wall.top] override [wall] key by key."""
    base = sc.get("wall", {})
    out = {}
    for side in ("bottom", "top"):
        own = base.get(side, {})
        vals = {k: v for k, v in base.items() if k not in ("bottom", "top")}
        if "model" in own and own["model"] != vals.get("model"):
            vals = {"model": own["model"]}       # another model: inherit nothing
        vals.update(own)
        model = vals.pop("model", "specified")
        out[side] = (model, vals)
    return out


def _physical_walls(sc) -> bool:
    """Whether a wall model other than ``specified`` is at either end (no wall built)."""
    return any(m != "specified" for m, _ in wall_settings(sc).values())


def _check_walls(sc, fail, given) -> bool:
    """The wall rules; True when both walls are ``specified`` (today's problem)."""
    walls = wall_settings(sc)
    for side, (model, vals) in walls.items():
        entry = WALLS.get(model)
        need, extra = entry.params, tuple(p for p in entry.optional if p in _WALL_KEYS)
        table = "wall." + side if ("wall." + side + ".model") in given else "wall"
        for k in vals:
            if k not in need + extra:
                fail(f"{table}.{k}" if f"{table}.{k}" in given else f"wall.{k}",
                     f"is not a parameter of wall model {model!r} ({side} wall)")
        for k in need:
            if k not in vals:
                fail(f"{table}.{k}", f"is required for wall model {model!r} ({side} wall)")
    specified = all(m == "specified" for m, _ in walls.values())
    if not specified and "wall.model" not in given:
        for side in ("bottom", "top"):
            if walls[side][0] == "specified" and f"wall.{side}.model" not in given:
                other = "top" if side == "bottom" else "bottom"
                fail(f"wall.{side}.model", f"is not given while the {other} wall is "
                     f"{walls[other][0]!r}: give the {side} wall's model too (or one model for "
                     f"both); a {side} wall 'specified' here would be adiabatic (energy flux 0)")
    if not specified:
        if "gravity" in sc:
            if "nu_mean" in sc:
                fail("nu_mean", "gravity with physical walls needs pressure control: give N "
                                "(the normal stress on the bottom wall)")
            for k in ("Q_bottom", "Q_top"):
                if k in sc:
                    fail(k, "is not an input with physical walls: the wall model gives the "
                            "energy flux")
            sc.setdefault("density", "mean")
            if sc["density"] == "mean" and "rho_bar" not in sc:
                fail("rho_bar", "is required with density mean (eq 51)")
            if sc["density"] == "full" and "rho_bar" in sc:
                fail("rho_bar", "is not an input with density full (rho_bar is reported)")
        else:
            for k in ("rho_bar", "density"):
                if k in sc:
                    fail(k, "needs gravity")
        if "Q" in sc:
            fail("Q", "is not an input with physical walls: the wall model gives the energy flux")
        if ("N" in sc) == ("nu_mean" in sc):
            fail(None, "give exactly one of N (pressure control) and nu_mean (volume control)")
        if "branch" in sc:
            fail("branch", "(returning a chosen state of the list) is not available with physical "
                           "walls yet: the stable one is returned")
    else:
        if "nu_mean" in sc:
            fail("nu_mean", "needs physical walls (wall johnson-jackson or bumpy); with specified "
                            "walls give N")
        if "N" not in sc:
            fail("N", "is required (pressure control)")
    if "branch" in sc and sc["branches"] == "none":
        fail("branch", "needs branches auto or all")
    if "stability" in sc and sc["branches"] == "none" and specified:
        fail("stability", "needs branches auto or all (branches none solves once, untested)")
    if ("follow" in sc) != ("to" in sc):
        fail("to" if "follow" in sc else "follow", "is required with " + ("follow" if "follow" in sc else "to"))
    if "follow_points" in sc and "follow" not in sc:
        fail("follow_points", "needs follow")
    if "follow" in sc:
        sc.setdefault("follow_points", 61)
        if "gravity" in sc and not specified:
            fail("follow", "is available under gravity between plates only (not between physical walls)")
        elif "gravity" in sc and sc["follow"] not in _GRAVITY_FOLLOW:
            fail("follow", f"{sc['follow']} is not an input of this problem (under gravity: "
                           f"{', '.join(_GRAVITY_FOLLOW)})")
        elif sc["follow"] not in sc:
            fail("follow", f"{sc['follow']} is not an input of this problem "
                           f"({'between physical walls: N or nu_mean, U, L' if not specified else 'between plates: Q, N, U, L'})")
        elif sc["to"] == sc[sc["follow"]]:
            fail("to", f"must differ from the start value {sc['follow']} = {sc[sc['follow']]:g}")
        elif sc["follow"] in ("N", "L") and not sc["to"] > 0:
            fail("to", f"must be > 0 for {sc['follow']}")
        elif sc["follow"] == "gravity" and not sc["to"] >= 0:
            fail("to", "must be >= 0 for gravity")
        elif sc["follow"] == "nu_mean" and not 0 < sc["to"] < 1:
            fail("to", "must be in (0, 1) for nu_mean")
    return specified


def check_couette(sc, fail, given) -> None:
    """The Couette problem's rules: the closure's, the walls', then gravity,
    fluxes, density."""
    check_closure(sc, fail, given)
    if not _check_walls(sc, fail, given):
        return
    if "gravity" not in sc:
        for k in ("rho_bar", "Q_bottom", "Q_top", "density"):
            if k in sc:
                fail(k, "needs gravity")
        if "Q" not in sc:
            fail("Q", "is required without gravity")
        return
    if "Q" in sc:
        if "Q_bottom" in sc or "Q_top" in sc:
            fail("Q", "cannot be given with Q_bottom or Q_top (Q sets both plates)")
        sc["Q_bottom"] = sc["Q_top"] = sc.pop("Q")
    for k in ("Q_bottom", "Q_top"):
        if k not in sc:
            fail(k, "is required with gravity (or give Q for both plates)")
    sc.setdefault("density", "mean")
    if sc["density"] == "mean" and "rho_bar" not in sc:
        fail("rho_bar", "is required with density mean (eq 51)")
    if sc["density"] == "full" and "rho_bar" in sc:
        fail("rho_bar", "is not an input with density full (rho_bar is reported)")


def build_closure(sc: dict, *, seed: int | None = None):
    """The closure of a resolved couette/coefficients scene (the one builder).
    ``seed`` overrides the MC closure's seed (a sweep point's own seed)."""
    from ..flow.closures import make_closure
    kw = dict(g0=sc["g0"], nu_max=sc.get("nu_max"), mfix_alpha=sc.get("mfix_alpha"))
    if sc["closure"] == "mc":
        acc = sc["accuracy"]
        kw.update(rtol=acc["rtol"], seed=acc["seed"] if seed is None else seed,
                  allow_unconverged=acc["allow_unconverged"])
    return make_closure(sc["closure"], sc["e"], sc.get("alpha"), **kw)


def couette_text(res, d: dict) -> str:
    """The text table of a :class:`~granmc.flow.couette_plates.CouetteResult`."""
    lam = ("n/a (closure without scaling structure)" if res.lam is None else f"{res.lam:.10g}")
    rows = [("closure", res.closure), ("S", f"{res.S:.10g}"), ("N", f"{res.N:.10g}"),
            ("g0", res.g0),
            ("S/N", f"{res.S_over_N:.10g}" + (f" +- {d['S_over_N_stderr']:.3g}"
                                            if d.get("S_over_N_stderr") else "")),
            ("lambda", lam),
            ("T", f"min {res.T.min():.6g}  max {res.T.max():.6g}"),
            ("nu", f"min {res.nu.min():.6g}  max {res.nu.max():.6g}")]
    if res.rho_bar is not None:
        rows.append(("rho_bar", f"{res.rho_bar:.10g}"))
    if getattr(res, "walls", None):
        if res.nu_mean is not None:
            rows.append(("nu_mean", f"{res.nu_mean:.10g}"))
        for side in ("bottom", "top"):
            w = res.walls[side]
            rows.append((side, f"{w['model']}: slip {w['slip']:.6g}  T {w['T']:.6g}  nu {w['nu']:.6g}  "
                               f"shear_stress {w['shear_stress']:.6g}  energy_flux {w['energy_flux']:.6g}"))
    if getattr(res, "branches", None):
        nst = sum(b.stable for b in res.branches)
        nb = len(res.branches)
        rows.append(("branches", f"{nb} steady state{'s' if nb != 1 else ''}, {nst} stable"))
        for b in res.branches:
            ev = b.leading_eigenvalue
            sym = f" {b.symmetry}" if b.symmetry and b.symmetry != "symmetric" else ""
            rows.append(("", f"[{b.index}] S/N {b.S_over_N:.10g}  nu {b.nu_min:.4g}..{b.nu_max:.4g}{sym}  "
                             f"{'stable' if b.stable else 'unstable'} (max Re {ev.real:.3g})  {b.found_by}"))
    its = f"{res.iterations} Newton iteration{'s' if res.iterations != 1 else ''}"
    rows.append(("solved", f"in {its} ({res.path} path, "
                           f"residual {res.residual:.2e})"))
    return "\n".join(f"{a:<9} {b}" for a, b in rows)


def continuation_dict(c, points: int, control: str) -> dict:
    """The JSON of a :class:`~granmc.flow.continuation.Continuation`."""
    return {"parameter": c.parameter, "points": points, "control": control, "steps": c.steps,
            "rejected": c.rejected, "stopped": c.stopped, "seconds": c.seconds,
            "branch": [dict(value=p.lam, unstable=p.unstable, leading_real=p.leading.real,
                            leading_imag=p.leading.imag, symmetric=p.symmetric, **p.summary)
                       for p in c.points],
            "bifurcations": [dict(kind=b.kind, value=b.lam, tolerance=b.lam_tol,
                                  eigenvalue_real=b.eigenvalue.real, eigenvalue_imag=b.eigenvalue.imag,
                                  frequency=b.frequency, **b.summary) for b in c.bifurcations]}


def continuation_text(c, points: int, control: str, start: int = 0) -> str:
    """The text of a continuation: the branch and its bifurcations."""
    lines = [f"{'follow':<9} [{start}] in {c.parameter} on {points} points ({control} control): "
             f"{c.steps} steps, {len(c.bifurcations)} bifurcation(s); stopped: {c.stopped}"]
    lines.append(f"{'':<9} {c.parameter:>12} {'S/N':>12} {'nu_mean':>9} {'nu_bottom':>9} {'nu_top':>9} "
                 f"{'unstable':>8} {'max Re s':>10}")
    for p in c.points:
        s = p.summary
        lines.append(f"{'':<9} {p.lam:12.6g} {s['S_over_N']:12.8g} {s['nu_mean']:9.5g} "
                     f"{s['nu_bottom']:9.5g} {s['nu_top']:9.5g} {p.unstable:8d} {p.leading.real:10.3g}")
    for b in c.bifurcations:
        extra = f", frequency {b.frequency:.4g}" if b.kind == "hopf" else ""
        lines.append(f"{'critical':<9} {b.kind} at {c.parameter} = {b.lam:.8g} +- {b.lam_tol:.2g} "
                     f"({points}-point grid{extra})")
    return "\n".join(lines)


def _control(sc) -> str:
    """The stability test's control: as given, else a closed cell's where nu_mean is
    given, a loaded lid's where N is."""
    return sc.get("stability") or ("volume" if sc.get("nu_mean") is not None else "lid")


def _specified(sc):
    from ..flow.walls import SpecifiedWall
    return SpecifiedWall(sc.get("Q", 0.0))


class CouetteProblem(Problem):
    """Plane Couette flow between plates (:data:`COUETTE_SPEC`): section 7,
    gravity-free (57)-(61) or with gravity (50)-(56)."""

    def closure(self, *, seed: int | None = None):
        return build_closure(self.scene, seed=seed)

    def walls(self):
        """``(bottom, top)`` wall-model objects, or None for specified walls."""
        from ..flow.walls import make_wall
        if not _physical_walls(self.scene):
            return None
        w = wall_settings(self.scene)
        return tuple(make_wall(m, **vals) if m != "specified" else _specified(self.scene)
                     for m, vals in (w["bottom"], w["top"]))

    def solve(self, closure=None, *, seed: int | None = None):
        """The :class:`~granmc.flow.couette_plates.CouetteResult` (ConvergenceError when
        there is none)."""
        from ..flow.couette_plates import solve_couette, solve_couette_gravity
        sc = self.scene
        closure = closure if closure is not None else self.closure(seed=seed)
        walls = self.walls()
        if walls is not None:
            from ..flow.couette_walls import solve_couette_walls
            return solve_couette_walls(closure, L=sc["L"], U=sc["U"], bottom=walls[0], top=walls[1],
                                       N=sc.get("N"), nu_mean=sc.get("nu_mean"),
                                       points=sc["points"], path=sc["path"],
                                       G=sc.get("gravity", 0.0), density=sc.get("density", "mean"),
                                       rho_bar=sc.get("rho_bar"),
                                       # a closed cell (nu_mean given) keeps its mass: test it so
                                       stability=None if sc["branches"] == "none" else
                                       _control(sc),
                                       branches=sc["branches"])
        branch = dict(branches=sc["branches"], select=sc.get("branch"), stability=_control(sc))
        if "gravity" in sc:
            return solve_couette_gravity(closure, L=sc["L"], U=sc["U"], N=sc["N"], G=sc["gravity"],
                                         Q_bottom=sc["Q_bottom"], Q_top=sc["Q_top"],
                                         density=sc["density"], rho_bar=sc.get("rho_bar"),
                                         points=sc["points"], path=sc["path"], **branch)
        return solve_couette(closure, L=sc["L"], U=sc["U"], Q=sc["Q"], N=sc["N"],
                             points=sc["points"], path=sc["path"], **branch)

    def follow(self, res, *, seed: int | None = None):
        """The continuation of the returned state ``res`` in ``follow`` to ``to``."""
        from ..flow.continuation import follow_couette, follow_couette_gravity, follow_couette_walls
        sc = self.scene
        walls = self.walls()
        if "gravity" in sc and walls is None:
            return follow_couette_gravity(
                self.closure(seed=seed), L=sc["L"], U=sc["U"], N=sc["N"], G=sc["gravity"],
                Q_bottom=sc["Q_bottom"], Q_top=sc["Q_top"], density=sc["density"], rho_bar=sc.get("rho_bar"),
                parameter="G" if sc["follow"] == "gravity" else sc["follow"], to=sc["to"], start=res,
                control=_control(sc), points=sc["follow_points"])
        if walls is not None:
            return follow_couette_walls(self.closure(seed=seed), L=sc["L"], U=sc["U"], bottom=walls[0],
                                        top=walls[1], N=sc.get("N"), nu_mean=sc.get("nu_mean"),
                                        parameter=sc["follow"], to=sc["to"], start=res,
                                        control=_control(sc), points=sc["follow_points"])
        return follow_couette(self.closure(seed=seed), L=sc["L"], U=sc["U"], Q=sc["Q"], N=sc["N"],
                              parameter=sc["follow"], to=sc["to"], start=res, control=_control(sc),
                              points=sc["follow_points"])

    def run(self, *, seed: int | None = None, progress=None):
        """Solve (and plot when ``plot`` is set); a :class:`granmc.results.Run`."""
        import warnings as _warnings
        from ..errors import GranmcWarning
        from ..results import Run
        sc = self.scene
        if "plot" in sc:
            from ..paths import check_figure_path
            check_figure_path("plot", sc["plot"])
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore", GranmcWarning)   # they are in res.warnings
            res = self.solve(seed=seed)
        d = res.to_dict()
        text_more = ""
        if "follow" in sc:
            # every steady state listed at the start value is followed
            starts = [(b.index, b.result) for b in res.branches] if getattr(res, "branches", None) \
                else [(0, res)]
            conts = [(k, self.follow(r, seed=seed)) for k, r in starts]
            d["continuation"] = [dict(start=k, **continuation_dict(c, sc["follow_points"], _control(sc)))
                                 for k, c in conts]
            text_more = "".join(f"\n{continuation_text(c, sc['follow_points'], _control(sc), k)}"
                                for k, c in conts)
        if "plot" in sc:
            from ..flow.plotting import plot_profiles
            plot_profiles(res, sc["plot"], flag="plot")
        grav = "gravity" in sc
        if grav:
            problem = (f"gravity G = {sc['gravity']:g}, {sc['density']} density"
                       + (" (eq 51, rho_bar given)" if sc["density"] == "mean" else
                          " (local nu from P_zz, rho_bar reported)"))
        else:
            problem = "symmetric Couette flow without gravity, eqs (57)-(61) on [-L/2, L/2]"
        method = {"problem": problem, "closure": sc["closure"], "g0": sc["g0"],
                  "points": sc["points"], "path": res.path}
        computed = [{"name": "closure", "kind": "coefficients",
                     "reason": f"{sc['closure']}: p, mu, kappa, gamma at the {sc['points']} grid "
                               "vertices, where the Newton solver needs them"}]
        if sc["closure"] == "mc":
            computed.append({"name": "mc-estimate", "kind": "coefficients",
                             "reason": f"one estimator run per coefficient at rtol "
                                       f"{sc['accuracy']['rtol']:g} (the T and nu scalings are exact)"})
        skipped = [] if grav else [{"name": "gravity", "kind": "physics",
                                    "reason": "gravity not given: the symmetric problem, P_zz = N "
                                              "uniform"}]
        if _physical_walls(sc) and sc["branches"] == "none":
            skipped.append({"name": "branch search", "kind": "method",
                            "reason": "branches none: one Newton solve, no stability test"})
        return Run(kind="couette", result=res, payload=d, text=couette_text(res, d) + text_more,
                   method=method,
                   computed=computed, skipped=skipped, warnings=list(res.warnings), scene=sc,
                   command=self.spec.command_line(sc))


COUETTE_SPEC = Spec(
    "couette", (E, ALPHA, L, U, Q, N, NU_MEAN, POINTS, CLOSURE, G0, NU_MAX, MFIX, PATH, GRAVITY,
                RHO_BAR, Q_BOTTOM, Q_TOP, DENSITY, BRANCHES, BRANCH, STABILITY, FOLLOW, TO,
                FOLLOW_POINTS, PLOT) + MC_INPUTS
    + WALL_INPUTS,
    help="plane shear flow between plates, with or without gravity (granmc couette)",
    check=check_couette, build=lambda sc: CouetteProblem(sc), command="couette")
CouetteProblem.spec = COUETTE_SPEC

# ---------------------------------------------------------------- coefficients at one state
_NU = Input("nu", "float", REQUIRED, "solid fraction, below the g0 model's divergence and the "
            "densest packing of spheres, pi/(3 sqrt 2) = 0.7405", lo=0.0, hi=_state.DENSEST_PACKING, hi_open=True)
_ORDER = ("pressure", "shear_viscosity", "conductivity", "dissipation", "second_viscosity",
          "bulk_viscosity", "density_conductivity", "dilatational_cooling")


def coefficient_values(closure, nu: float, T: float, sigma: float = 1.0, m: float = 1.0) -> dict:
    """The coefficients of ``closure`` at (nu, T), with MC standard errors."""
    vals = closure.coefficients(nu, T, sigma=sigma, m=m)
    out = {k: vals[k] + 0.0 for k in _ORDER if k in vals}      # + 0.0: no -0 (a rate that is 0 at e = 1)
    if closure.name == "mc":
        # the closure's constants are a_* = coefficient / (Phi T^k): relative errors carry over
        keys = {"pressure": "a_p", "shear_viscosity": "a_mu", "conductivity": "a_k",
                "dissipation": "a_g"}
        for k, a in keys.items():
            out[k + "_stderr"] = vals[k] * closure.stderr[a] / closure.a[a] if closure.a[a] else 0.0
        lam_rel = closure.stderr["a_mu"] / closure.a["a_mu"]
        for k in ("second_viscosity", "bulk_viscosity"):
            if k in vals:
                out[k + "_stderr"] = abs(vals[k]) * lam_rel
    return out


class CoefficientsProblem(Problem):
    """The transport coefficients of a closure at one state (:data:`COEFFICIENTS_SPEC`)."""

    def run(self, *, seed: int | None = None, progress=None):
        from ..results import Run
        from ..theory.validity import check_fields
        sc = self.scene
        cl = build_closure(sc, seed=seed)
        vals = coefficient_values(cl, sc["nu"], sc["T"], sc["sigma"], sc["mass"])
        recs = list(cl.warnings) + check_fields(sc["nu"], sc["T"], sc["e"], closure=cl.name, g0=cl.g0)
        d = dict(closure=cl.name, g0=cl.g0.to_dict(), **vals,
                 inputs=dict(closure=sc["closure"], nu=sc["nu"], e=sc["e"], alpha=cl.alpha,
                             T=sc["T"], sigma=sc["sigma"], mass=sc["mass"], g0=cl.g0.name,
                             nu_max=cl.g0.nu_max, mfix_alpha=getattr(cl, "mfix_alpha", None)))
        width = max([17] + [len(k) for k in _ORDER if k in vals])
        lines = [f"{'closure':<{width}} {cl.name}", f"{'g0':<{width}} {cl.g0.name} (nu_max {cl.g0.nu_max:g})"]
        for k in _ORDER:
            if k in vals:
                se = f" +- {vals[k + '_stderr']:.3g}" if k + "_stderr" in vals else ""
                lines.append(f"{k:<{width}} {vals[k]:.12g}{se}")
        return Run(kind="coefficients", result=cl, payload=d, text="\n".join(lines), warnings=recs,
                   scene=sc, command=self.spec.command_line(sc))


COEFFICIENTS_SPEC = Spec(
    "coefficients", (Input("closure", "str", REQUIRED, CLOSURE.help, choices=CLOSURE_NAMES), _NU, E,
                     ALPHA, _state.T, _state.SIGMA, _state.MASS, G0, NU_MAX, MFIX) + MC_INPUTS,
    help="the transport coefficients of a closure at one state (granmc coefficients)",
    check=lambda sc, fail, given: (check_closure(sc, fail, given),
                                   _check_nu(sc, fail)),
    build=lambda sc: CoefficientsProblem(sc), command="coefficients")
CoefficientsProblem.spec = COEFFICIENTS_SPEC


def _check_nu(sc, fail):
    from ..errors import InputError
    from ..theory.g0 import get_g0
    try:
        get_g0(sc["g0"], sc.get("nu_max")).check(sc["nu"], "nu")
    except InputError as exc:
        fail(None, str(exc))
