"""Plane Couette flow between physical walls: the solver.

:func:`solve_couette_walls` validates the input, builds the discrete problem
between the two wall models (:class:`~granmc.flow.wall_system.WallCouetteSystem`,
or on the scaling path :class:`~granmc.flow.wall_scaling.WallScalingCouetteSystem`),
and hands it to the generic damped Newton of :mod:`granmc.flow.newton`: on
the scaling path from the exact discrete start, else from a uniform start of
the lumped balance, with continuations in the specified walls' fluxes and in
the gap as fallbacks, and with gravity by continuation in G from the
gravity-free solution.  The solution is tested for linear stability
(:func:`wall_stability`).  Derivation, conventions and checks: ``docs/walls.md``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import branches as _br
from . import solution as _sol
from .closures import RHO_P, Closure
from .newton import NewtonPolicy, max_log_T_jump, newton
from .couette_plates import solve_couette
from .solution import CouetteResult
from .stability import check_control, stability_of_state
from .walls import SpecifiedWall, WallModel
from ..errors import ConvergenceError, InputError
from ..theory.inputs import DENSEST_PACKING
from ..theory.state import check_real
from .wall_system import WallCouetteSystem, WallSystem
from .wall_scaling import WallScalingCouetteSystem

__all__ = ["solve_couette_walls", "wall_stability"]


def _continue(make, theta0, policy, what, start=None):
    """Continuation in a homotopy parameter theta from theta0 to 1:
    ``make(theta)`` is the problem at theta; Newton from the lumped start at
    theta0 (or ``start = (x, iterations)``, its solution there), then
    adaptive steps from the previous solution."""
    theta, dtheta = theta0, 0.25 * (1.0 - theta0)
    res = None
    if start is None:
        p = make(theta0)
        xn, it, res = newton(p, p.initial_guess(), policy)
        if max_log_T_jump(p, xn) > policy.log_T_jump_limit:
            raise ConvergenceError("under-resolved", "under_resolved")
        start = (xn, it)
    xc, total = start
    while theta < 1.0:
        th = min(1.0, theta + dtheta)
        p = make(th)
        try:
            xn, it, res = newton(p, xc, policy)
            if max_log_T_jump(p, xn) > policy.log_T_jump_limit:
                raise ConvergenceError("under-resolved", "under_resolved")
        except ConvergenceError as exc:
            dtheta *= 0.5
            if dtheta < policy.min_step * (1.0 - theta0):
                T = np.exp(p.log_T(xc))
                if exc.reason == "under_resolved":
                    raise ConvergenceError(
                        f"under-resolved: continuing in {what}, T changes by more than a factor "
                        f"{math.exp(policy.log_T_jump_limit):.3g} between neighbouring grid points "
                        f"beyond {theta:.4g} of the way (min T -> {T.min():.3g}); increase points",
                        "under_resolved", theta=theta) from None
                raise ConvergenceError(
                    f"no positive-temperature solution: continuing in {what}, the T > 0 branch "
                    f"ends near {theta:.4g} of the way (min T -> {T.min():.3g})",
                    "no_positive_solution", theta=theta) from None
            continue
        total += it
        xc, theta = xn, th
        dtheta = min(2.0 * dtheta, policy.max_step)
    return xc, total, res


def _solve_walls(prob: WallSystem, policy: NewtonPolicy):
    """Newton from the exact discrete start where the problem has one, else (or
    if that fails) from the lumped start; if that fails, continuation in the
    prescribed fluxes of specified walls (from zero flux), then in the gap
    (from a narrow gap, where the uniform start is nearly exact)."""
    if prob.has_reduced_start():
        # the exact discrete start (scaling path, pressure control, a wall that
        # is not specified), from the coarse lumped start; Newton from the
        # lumped start below if the reduced iteration or Newton fails
        xr = prob.refine_start(prob.initial_guess(refine=False))
        if xr is not None:
            try:
                x, it, res = newton(prob, xr, policy)
                if max_log_T_jump(prob, x) <= policy.log_T_jump_limit:
                    return x, it, res
            except ConvergenceError:
                pass
    x0 = prob.initial_guess()
    try:
        x, it, res = newton(prob, x0, policy)
        if max_log_T_jump(prob, x) <= policy.log_T_jump_limit:
            return x, it, res
        first = ConvergenceError("under-resolved", "under_resolved")
    except ConvergenceError as exc:
        first = exc

    def scaled(wall, th):
        return SpecifiedWall(th * wall.Q) if isinstance(wall, SpecifiedWall) else wall

    tries = []
    if any(isinstance(w, SpecifiedWall) and w.Q != 0 for w in (prob.bottom, prob.top)):
        tries.append((lambda th: prob.with_walls(scaled(prob.bottom, th), scaled(prob.top, th)),
                      0.0, "the specified wall fluxes"))
    tries.append((lambda th: prob.with_gap(th * prob.gap), 0.05, "the gap"))
    errors = [str(first)]
    for make, th0, what in tries:
        try:
            return _continue(make, th0, policy, what)
        except ConvergenceError as exc:
            if "continuing" in str(exc):        # the continuation started: its verdict stands
                raise
            errors.append(f"{what}: {exc}")
    raise ConvergenceError("no solution found: Newton failed from the uniform start and the "
                           "continuations failed to start (" + "; ".join(errors) + ")",
                           first.reason)


def _wall_record(wall: WallModel, closure, resp, slip, T, nu, traction, flux) -> dict:
    return {"model": wall.name, **wall.resolved_params(closure), "slip": float(slip), "T": float(T),
            "nu": float(nu), "shear_stress": float(traction), "energy_flux": float(flux),
            **({"stderr": dict(resp.stderr)} if resp is not None and resp.stderr else {})}


def solve_couette_walls(closure: Closure, *, L: float, U: float, bottom: WallModel,
                        top: WallModel | None = None, N: float | None = None,
                        nu_mean: float | None = None, points: int = 201, tol: float = 1e-10,
                        max_iter: int = 50, propagate: bool = True, path: str = "auto",
                        policy: NewtonPolicy | None = None, branch: str = "dense",
                        G: float = 0.0, density: str = "mean",
                        rho_bar: float | None = None,
                        stability: str | None = "auto",
                        branches: str = "none") -> CouetteResult:
    """Plane Couette flow between wall models, z in [-L/2, L/2], with or without gravity.

    Parameters
    ----------
    closure : Closure
        Any closure (:func:`granmc.flow.closures.make_closure`).
    L, U : float
        Gap (> 0) and wall speed: the bottom wall moves at -U, the top at +U.
    bottom, top : WallModel
        The walls' models (``top`` defaults to ``bottom``); e.g.
        ``JohnsonJacksonWall(0.5, 0.9)`` or ``SpecifiedWall(Q)``.
    N : float, optional
        Pressure control: the normal stress P_zz = N (59).
    nu_mean : float, optional
        Volume control: the gap average of nu (trapezoidal), in (0, nu_max);
        N is then an output.  Exactly one of ``N`` and ``nu_mean``.
    points, tol, max_iter, propagate, policy, branch :
        As :func:`granmc.flow.couette_plates.solve_couette`.
    path : {"auto", "scaling", "general"}
        ``"scaling"`` (:class:`WallScalingCouetteSystem`) needs a closure of
        the scaling form and no gravity; ``"auto"`` picks it where it applies.
    G : float
        Gravitational acceleration along -z (>= 0; default none).  The
        momentum balance (44) becomes ``P_zz' = -rho G`` with N = P_zz at the
        bottom wall, which must be given (pressure control): ``density="mean"``
        takes the seed's (51), rho = ``rho_bar`` given, ``"full"`` the exact
        rho = rho_p nu(z) (rho_bar reported).  The walls still move at -U and
        +U (the gravity solver of :mod:`granmc.flow.couette_plates` holds its bottom
        plate at rest instead).  Solved by continuation in G from the
        gravity-free solution between the same walls, on the general path.
    stability : {"auto", "lid", "volume", "reservoir"} or None
        Test the solution's linear stability under that vertical control
        (``"auto"``: the closed cell's, volume, where ``nu_mean`` is given, a
        loaded lid's where N is)
        (:mod:`granmc.flow.stability`, with the walls' traction and energy flux
        in the wall half cells), on the coarsest grid of 31, 61, ... points
        that resolves it (:func:`wall_stability`): ``result.branches`` holds
        the one state with its verdict, and a state that is not stable carries
        ``unstable-steady-state`` (or ``marginal-stability``).  The search for
        other steady states is not run unless ``branches`` asks for it.
        None: no test.
    branches : {"none", "auto", "all"}
        ``"auto"``/``"all"``: the deflated-Newton search for other steady
        states between the same walls (as between plates,
        :mod:`granmc.flow.branches`; starts at every root of the walls'
        lumped balance), each tested for stability under ``stability``
        (``stability=None``: as ``"auto"``): ``result.branches`` lists them densest
        first and the returned one is the single solve's if it is stable,
        else the densest stable one (``multiple-steady-states`` when there
        are several).  ``"none"`` (default): the single solve.

    Returns
    -------
    CouetteResult
        With ``walls = {"bottom": {...}, "top": {...}}`` (model, parameters,
        slip, T, nu, shear_stress, energy_flux) and ``nu_mean``.  With two
        ``SpecifiedWall`` of equal Q and pressure control this is
        :func:`~granmc.flow.couette_plates.solve_couette` bit for bit.

    Raises
    ------
    InputError
        Bad input (one line naming the parameter and its range).
    ConvergenceError
        ``"no_positive_solution"`` when no positive-temperature solution exists
        (e.g. walls that cannot shear the flow), ``"packing"``, or no convergence.
    """
    top = bottom if top is None else top
    gap, U, N, nu_mean, n, policy = _check_walls(closure, L, U, bottom, top, N, nu_mean, points,
                                                 tol, max_iter, path, policy, branch)
    G, rho_bar = _check_gravity(closure, G, density, rho_bar, N, gap, path)
    if stability == "auto":
        stability = "volume" if nu_mean is not None else "lid"
    if stability is not None:
        check_control("stability", stability)
    if branches not in ("none",) + _br.SEARCHES:
        raise InputError(f"branches must be one of none, {', '.join(_br.SEARCHES)}; got {branches!r}")
    t0 = time.perf_counter()
    if (N is not None and isinstance(bottom, SpecifiedWall) and isinstance(top, SpecifiedWall)
            and bottom.Q == top.Q and G == 0.0):
        # today's problem: the existing solver, bit for bit
        r = solve_couette(closure, L=gap, U=U, Q=bottom.Q, N=N, points=n, tol=tol,
                          max_iter=max_iter, propagate=propagate, path=path, policy=policy,
                          branch=branch)
        r.walls = {"bottom": _wall_record(bottom, closure, None, 0.0, r.T[0], r.nu[0], -r.S, -bottom.Q),
                   "top": _wall_record(top, closure, None, 0.0, r.T[-1], r.nu[-1], r.S, -top.Q)}
        r.nu_mean = _gap_mean(r.z, r.nu)
        r.inputs.update(bottom=bottom.to_dict(), top=top.to_dict(), nu_mean=None)
        return r
    inputs = dict(L=gap, U=U, N=N, nu_mean=nu_mean, points=n, branch=branch, closure=closure.name,
                  e=closure.e, alpha=closure.alpha, g0=closure.g0.name, nu_max=closure.g0.nu_max,
                  path=path, tol=policy.tol, max_iter=policy.max_iter,
                  bottom=bottom.to_dict(), top=top.to_dict())
    if G:
        inputs.update(G=G, density=density, rho_bar=rho_bar)
    if path == "scaling" and closure.scaling() is None:
        raise InputError(f"path='scaling' needs a closure of the form a Phi(nu) T^k; "
                         f"{closure.name!r} is not (use path='general' or 'auto')")
    scaling = path == "scaling" or (path == "auto" and closure.scaling() is not None and not G)
    Prob = WallScalingCouetteSystem if scaling else WallCouetteSystem
    prob = Prob(closure, gap=gap, n=n, U=U, bottom=bottom, top=top, N=N, nu_mean=nu_mean,
                branch=branch, gravity=G, density=density, rho_bar=rho_bar)
    x, it, res = _solve(prob, policy)
    r = _result(prob, x, it, res, policy, t0=t0, inputs=inputs)
    single = r
    if branches != "none":
        r, x = _search(r, prob, x, search=branches, control=stability or ("volume" if nu_mean is not None else "lid"),
                       policy=policy, t0=t0, inputs=inputs)
    elif stability is not None:
        r, x = _search(r, prob, x, search="none", control=stability, policy=policy, t0=t0,
                       inputs=inputs)
    if propagate and r is single:
        r = _sol.with_stderr(closure, r, lambda c: solve_couette_walls(
            c, L=gap, U=U, bottom=bottom, top=top, N=N, nu_mean=nu_mean, points=n,
            propagate=False, path=path, policy=policy, branch=branch, G=G, density=density,
            rho_bar=rho_bar, stability=None, branches="none"))
    elif propagate:
        r = _sol.with_stderr(closure, r, lambda c: _resolve_from(c, prob, x, policy, t0=t0,
                                                                 inputs=inputs))
    r.seconds = time.perf_counter() - t0
    return r


def _check_walls(closure, L, U, bottom, top, N, nu_mean, points, tol, max_iter, path, policy,
                 branch):
    """The walls, the load and the inputs every solver shares:
    ``(gap, U, N, nu_mean, points, policy)``."""
    for name, w in (("bottom", bottom), ("top", top)):
        if not isinstance(w, WallModel):
            raise InputError(f"{name} must be a granmc.flow.walls.WallModel, got {type(w).__name__}")
    if (N is None) == (nu_mean is None):
        raise InputError("give exactly one of N and nu_mean (N: pressure control, nu_mean: "
                         "volume control)" + ("; got both" if N is not None else "; got neither"))
    if not isinstance(closure, Closure):
        raise InputError(f"closure must be a granmc.flow.closures.Closure, got {type(closure).__name__}")
    if nu_mean is not None:
        # no steady state is denser than the densest packing of spheres (the solver refuses one)
        nu_mean = check_real("nu_mean", nu_mean, lo=0.0, hi=min(closure.g0.nu_max, DENSEST_PACKING),
                             lo_open=True, hi_open=True)
    gap, U, Nc, n, policy = _sol.check_common(closure, L, U, 1.0 if N is None else N, points, tol,
                                              max_iter, path, policy, branch)
    bottom.check_gap(gap)
    top.check_gap(gap)
    return gap, U, None if N is None else Nc, nu_mean, n, policy


def _solve(prob: WallSystem, policy: NewtonPolicy):
    """``(x, iterations, residual)``: gravity by continuation in G from the
    gravity-free solution; an iterate that ran into packing said so."""
    try:
        if prob.gravity:
            start = _solve_walls(prob.with_gravity(0.0), policy)[:2]
            G = prob.gravity
            return _continue(lambda th: prob.with_gravity(th * G), 0.0, policy,
                             "gravity from the gravity-free solution", start=start)
        return _solve_walls(prob, policy)
    except ConvergenceError as exc:
        xe = exc.details.get("x")
        try:
            with np.errstate(all="ignore"):
                nu = None if xe is None else prob.profile_nu(xe)
        except (InputError, ValueError):
            nu = None
        if nu is not None and np.max(nu) > prob.nu_max * (1.0 - 1e-6):
            raise ConvergenceError(
                f"no solution below the packing limit: the iterate reached nu = "
                f"{np.max(nu):.6g} at the g0 model's divergence nu_max = {prob.nu_max:g} "
                f"({prob.closure.g0.name}) ({exc})", "packing") from None
        raise


def _result(prob: WallSystem, x, it, res, policy, *, t0, inputs) -> CouetteResult:
    """The CouetteResult of the solution x, with the walls' records."""
    rb, rt = prob.wall_responses(x)
    prob.N = prob.N_of(x)
    prob.Qb, prob.Qt = -float(rb.energy_flux), -float(rt.energy_flux)
    sb, st = float(x[prob.ncore]), float(x[prob.ncore + 1])
    r = _sol.finish(prob, x, it, res, policy, u0=-prob.U + sb, t0=t0, inputs=inputs)
    r.path = prob.path
    S, cl = r.S, prob.closure
    r.walls = {
        "bottom": _wall_record(prob.bottom, cl, rb, sb, r.T[0], r.nu[0],
                               -S if prob.bottom.imposes_velocity else rb.shear_stress,
                               rb.energy_flux),
        "top": _wall_record(prob.top, cl, rt, st, r.T[-1], r.nu[-1],
                            S if prob.top.imposes_velocity else rt.shear_stress, rt.energy_flux)}
    r.nu_mean = _gap_mean(r.z, r.nu)
    return r


def wall_stability(prob: WallSystem, x, *, control: str = "lid",
                   policy: NewtonPolicy | None = None, points: int = _br.COARSE_POINTS,
                   settle: bool = True):
    """Linear stability of the solution x of a wall problem.

    As :func:`granmc.flow.branches.stability_on_grid` does for the plates: on
    the coarsest grid of ``points``, 2 points - 1, ... vertices on which
    Newton from the interpolated solution converges and resolves the profile
    (else on the problem's own grid), with the walls' models in the wall half
    cells of the time-dependent system (:class:`~granmc.flow.stability.TimeDependentCouette`),
    the verdict settled by grid refinement (:func:`granmc.flow.branches.settle_verdict`).
    """
    policy = policy or NewtonPolicy()
    pb, xb = _br.coarsest_resolved(prob, x, policy=policy, points=points,
                                   coarse=prob.with_points,
                                   interpolate=lambda pc: pc.from_grid(prob, x))
    st = _wall_stability(pb, xb, control)
    if not settle:
        return st

    def at(n, near):
        got = _br.solved_on(prob, x, n, policy=policy, coarse=prob.with_points,
                            interpolate=lambda pc: pc.from_grid(prob, x))
        return None if got is None else _wall_stability(*got, control, near)
    return _br.settle_verdict(st, at)


def _wall_stability(pb: WallSystem, xb, control, near=None):
    f = pb.fields(xb)
    T, nu, S = f["T"], f["nu"], f["S"]
    up = S / pb.closure.shear_viscosity(nu, T)
    u = -pb.U + float(xb[pb.ncore]) + np.concatenate(
        [[0.0], np.cumsum(0.5 * pb.h * (up[1:] + up[:-1]))])
    P = np.asarray(f["P"], float) * np.ones(pb.n)
    st = stability_of_state(pb.closure, pb.z, nu, u, T, Qb=0.0, Qt=0.0, N=pb.N_of(xb),
                            gravity=pb.gravity, mode=pb.mode, rho_bar=pb.rho_bar,
                            P_zz=P if pb.mode != "full" else None, control=control,
                            bottom=pb.bottom, top=pb.top, wall_speeds=(-pb.U, pb.U),
                            lid_load=float(P[-1]), near=near)
    st.vector.update(problem=pb, x=xb)     # the steady state the modes belong to
    return st


def _search(r: CouetteResult, prob: WallSystem, x, *, search: str, control: str, policy, t0,
            inputs):
    """Every steady state the deflated-Newton search finds between the walls
    (:func:`granmc.flow.branches.search_branches`, the acceptance rule of the
    plates: resolved, inside the continuum theory, not a listed state), each
    tested for stability; returns ``(result, x)`` of the one returned: the
    single solve's if it is stable, else the densest stable one, else the
    single solve's (with its warning).  ``search="none"``: the single solve's
    state alone, tested."""
    ts = time.perf_counter()
    info = (_br.BranchSearch(method="none", search="none", guarantee=(
        "no search: between wall models only the solution found is tested for stability"))
        if search == "none" else _br.BranchSearch(method="deflated Newton", search=search, guarantee=(
            "none: a deflation search is not a proof that no other steady state exists")))
    entries = [[x, r, "default solve"]]
    found = [] if search == "none" else _br.search_branches(prob, [x], search=search,
                                                            policy=policy, info=info)

    def add(xn, label):
        try:
            xn, it, res = newton(prob, xn, policy)
            info.newton_iterations += it
            rn = _result(prob, xn, it, res, policy, t0=t0, inputs=inputs)
        except ConvergenceError as exc:
            info.reject(f"{label}: refused by the solver ({exc.reason}: {exc})", exc.reason)
            return
        why = _br.outside_theory(prob, xn)
        d = min(_br.state_distance(prob, xn, e[0]) for e in entries)
        if why or d < _br.SAME_STATE_DISTANCE:
            info.reject(f"{label}: " + (why or f"the same state as one already listed (distance {d:.2g})"),
                        "outside the theory" if why else "known")
            return
        entries.append([xn, rn, label])

    for xn, label in found:
        add(xn, label)
    blist = _br.explore(prob, entries, add, lambda xe: wall_stability(
        prob, xe, control=control, policy=policy), policy=policy, info=info,
        switch=search != "none")
    branches = [b for b, _ in blist]
    default = next(i for i, b in enumerate(branches) if b.result is r)
    stable = [i for i, b in enumerate(branches) if b.stable]
    pick = default if branches[default].stable or not stable else stable[0]
    branches[pick].returned = True
    out = branches[pick].result
    out.branches = branches
    if search == "none":
        info.coarse_points = branches[0].stability_points
    info.seconds = time.perf_counter() - ts
    out.branch_search = info.to_dict()
    if len(branches) > 1:
        rule = ("the single solve's, linearly stable" if pick == default and branches[pick].stable
                else "the single solve's (none is stable)" if pick == default
                else "the densest linearly stable one")
        out.warnings = list(out.warnings) + [_sol.multiple_states_warning(branches, pick, rule,
                                                                          control)]
    out.warnings = list(out.warnings) + _sol.stability_warnings(branches[pick], control)
    return out, blist[pick][1]


def _resolve_from(closure, prob: WallSystem, x, policy, *, t0, inputs) -> CouetteResult:
    """The solution of ``prob`` with another closure, by Newton from x (the
    error propagation of a state the search picked)."""
    p = prob._with(closure=closure)
    xn, it, res = newton(p, x, policy)
    return _result(p, xn, it, res, policy, t0=t0, inputs=inputs)


def _check_gravity(closure, G, density, rho_bar, N, gap, path):
    """The gravity inputs of :func:`solve_couette_walls`: ``(G, rho_bar)``."""
    G = check_real("G", G, lo=0.0)
    if not G:
        if rho_bar is not None:
            raise InputError("rho_bar needs gravity (G > 0)")
        return 0.0, None
    if N is None:
        raise InputError("gravity needs pressure control: give N (the normal stress on the "
                         "bottom wall), not nu_mean")
    if path == "scaling":
        raise InputError("path='scaling' has no gravity: its unknowns assume P_zz = N uniform "
                         "(use path='general' or 'auto')")
    if density not in ("mean", "full"):
        raise InputError(f"density must be 'mean' or 'full', got {density!r}")
    if density == "full":
        if rho_bar is not None:
            raise InputError("rho_bar is an output with density='full'; do not give it")
        return G, None
    if rho_bar is None:
        raise InputError("rho_bar is required with density='mean' (eq 51)")
    rho_bar = check_real("rho_bar", rho_bar, lo=0.0, hi=RHO_P * closure.g0.nu_max, hi_open=True)
    if N - rho_bar * G * gap <= 0:
        raise InputError(f"N must exceed rho_bar*G*L = {rho_bar * G * gap:g} so that the pressure "
                         f"(51) stays positive at the top wall, got N={N:g}")
    return G, rho_bar


def _gap_mean(z, f) -> float:
    """Trapezoidal average of f over the gap (the nu_mean of volume control)."""
    h = np.diff(z)
    return float(np.sum(0.5 * h * (f[1:] + f[:-1])) / (z[-1] - z[0]))
