"""Plane Couette flow of a granular material (Jenkins & Savage 1983, section 7).

The public solvers :func:`solve_couette` (gravity-free, eqs 57-66) and
:func:`solve_couette_gravity` (eqs 50-56, mean or full density) validate the
input, build a problem object (:mod:`granmc.flow.discrete`: residual and
Jacobian), hand it to the generic Newton iteration and continuation
(:mod:`granmc.flow.newton`), and turn the discrete solution into a
:class:`CouetteResult`.  Any closure (:mod:`granmc.flow.closures`) works:

* ``path="general"``: unknowns ln T, a logistic transform of nu (so that
  0 < nu < nu_max of the g0 model for every iterate) and S; any closure.
* ``path="scaling"``: closures of the form ``a Phi(nu) T^k`` only; unknowns
  ln T and S (plus P_zz for the full density), nu eliminated.  Same discrete
  solution as the general path (tested).
* ``path="auto"`` (default): scaling when the closure has the structure and
  the density is not "full"; measured in ``benchmarks/bench_shear.py`` (one
  run, closed forms): general/scaling time 1.5-1.8 without gravity, 1.8-1.9
  with the mean density, but 0.20-0.25 with the full density, where the
  scaling path pays for inverting nu(P, T) at every residual.

Every steady state: with ``branches="auto"`` (default) or ``"all"``
the solvers also look for the other steady states of the same data
(:mod:`granmc.flow.branches`), test each for linear stability
(:mod:`granmc.flow.stability`), list them in ``result.branches`` and return a
stable one; ``branches="none"`` is the single solve.

A closure's own uncertainty (``closure.perturbations()``, e.g. the Monte
Carlo closure) is propagated by re-solving at +-1 stderr of each input.
Failure raises :class:`~granmc.errors.ConvergenceError`; no profile ever has
T <= 0 or nu >= nu_max.
"""
from __future__ import annotations

import math
import time

import numpy as np

from .closures import RHO_P, Closure
from .newton import NewtonPolicy, newton, solve_flat, solve_gravity
from .discrete import CouetteSystem, ScalingCouetteSystem
from . import branches as _br
from . import solution as _sol
from .solution import CouetteResult, lambda_parameter
from ..errors import ConvergenceError, InputError
from ..theory.state import check_int, check_real

__all__ = ["ConvergenceError", "CouetteResult", "solve_couette", "solve_couette_gravity",
           "find_steady_states",
           "lambda_parameter", "PATHS", "BRANCH_MODES"]

#: how the library asks for steady state N; the command line and scenes say it their way
#: (:meth:`granmc.errors.ConvergenceError.in_terms_of`)
SELECT_HINT = "select=N"

from ..names import PATHS  # noqa: E402  (the words live in granmc.names)
BRANCH_MODES = ("auto", "all", "none")


# --------------------------------------------------------------------------
def _problem(closure: Closure, path: str, **params):
    if path == "auto":
        # measured (benchmarks/bench_shear.py): the scaling path is 1.5-1.9x faster
        # without gravity and with the mean density, but 4-5x slower with the full
        # density (it inverts nu from P at every residual); the general path there
        scaling = closure.scaling() is not None and params.get("mode", "none") != "full"
        path = "scaling" if scaling else "general"
    if path == "scaling":
        if closure.scaling() is None:
            raise InputError(f"path='scaling' needs a closure of the form a Phi(nu) T^k; "
                             f"{closure.name!r} is not (use path='general' or 'auto')")
        return ScalingCouetteSystem(closure, **params)
    return CouetteSystem(closure, **params)


def _describe_end(prob, x):
    sc = prob.closure.scaling()
    if sc is None:
        return "", {}
    lam = lambda_parameter(sc, x[-1] / prob.N, prob.gap)
    return f", lambda -> {lam:.4g}; pi^2 = {math.pi ** 2:.4g}", {"lam": lam}


def _solve(prob, policy: NewtonPolicy):
    try:
        if prob.gravity == 0.0:
            return solve_flat(prob, policy, _describe_end)
        return solve_gravity(prob, policy, _describe_end)
    except ConvergenceError as exc:
        x = exc.details.get("x")
        if isinstance(prob, CouetteSystem) and x is not None:
            nu = prob.nu_of_s(x[prob.n:2 * prob.n])
            if np.max(nu) > prob.nu_max * (1.0 - 1e-6):
                raise ConvergenceError(
                    f"no solution below the packing limit: the iterate reached "
                    f"nu = {np.max(nu):.6g} at the g0 model's divergence nu_max = "
                    f"{prob.nu_max:g} ({prob.closure.g0.name}) ({exc})", "packing") from None
        raise


def _check_branch_args(branches, select, stability):
    if branches not in BRANCH_MODES:
        raise InputError(f"branches must be one of {', '.join(BRANCH_MODES)}, got {branches!r}")
    if select is not None:
        if branches == "none":
            raise InputError("select needs branches='auto' or 'all' (got branches='none')")
        select = check_int("select", select, 0, 10_000)
    _br.check_search_args("auto", stability)
    return select


def _flip(r: CouetteResult) -> CouetteResult:
    r.u, r.S, r.S_over_N = -r.u, -r.S, -r.S_over_N
    return r


def _branch_select(closure, prob, x, r, *, search, control, select, policy, u0, t0, inputs, flip,
                   keep_start=False):
    """Find every steady state (:mod:`granmc.flow.branches`), test each for
    stability, and pick one: branch ``select`` if given; else, with an
    explicit ``branch`` start (``keep_start``), the single solve's solution
    (stable or not); else the single solve's solution if it is linearly
    stable; else the densest (largest mean nu) linearly stable one.  Returns ``(result, x, general problem)``."""
    ts = time.perf_counter()
    inputs.update(branches=search, select=select, stability=control)
    gen = prob if isinstance(prob, CouetteSystem) else CouetteSystem(closure, **prob.params())
    # the single solve's fields as finish computed them from x (not again: a scaling
    # closure's nu is an inversion, 2 ms on 201 points)
    f = dict(T=r.T, nu=r.nu, S=float(prob.split(x)[-1]))
    x_gen = x if gen is prob else _br._general_x(gen, f["T"], f["nu"], f["S"])
    uniform = prob.gravity == 0.0 and prob.Qb == 0.0 and prob.Qt == 0.0
    info = _br.BranchSearch(method="uniform root scan" if uniform else "deflated Newton",
                            search=search)
    entries = [[x_gen, r, "default solve"]]

    def add(xn, label):
        # The acceptance rule of a candidate (module docstring of branches):
        # solved on the requested grid, inside the continuum theory, and not a
        # known state again.  Each test is decided far from rounding, so the
        # list of states does not depend on the CPU.
        try:
            xn, it, res = newton(gen, xn, policy)
            info.newton_iterations += it
            rn = _sol.finish(gen, xn, it, res, policy, u0=u0, t0=t0, inputs=inputs)
        except ConvergenceError as exc:
            info.reject(f"{label}: refused by the solver ({exc.reason}: {exc})", exc.reason)
            return
        why = _br.outside_theory(gen, xn)
        if why:
            info.reject(f"{label}: {why}", "outside the theory")
            return
        d = min(_br.state_distance(gen, xn, e[0]) for e in entries)
        if d < _br.SAME_STATE_DISTANCE:
            info.reject(f"{label}: the same state as one already listed (distance {d:.2g})", "known")
            return
        entries.append([xn, _flip(rn) if flip else rn, label])

    if uniform:
        roots = _br.uniform_roots(closure, prob.dU / prob.gap, prob.N)
        info.uniform_scan_points = _br.UNIFORM_GRID
        info.guarantee = ("every uniform root farther than 0.0175 in logit(nu/nu_max) from the "
                          "next (a tangent double root is missed)")
        for k, rt in enumerate(roots):
            label = f"uniform root scan ({k + 1} of {len(roots)})"
            if abs(float(np.mean(f["nu"])) - rt["nu"]) <= 1e-6 * rt["nu"] and \
                    float(np.ptp(f["nu"])) <= 1e-9 * rt["nu"]:
                entries[0][2] = "default solve = " + label
                continue
            xn = np.concatenate([np.full(gen.n, math.log(rt["T"])),
                                 np.full(gen.n, float(_br._logit(rt["nu"], gen.nu_max))),
                                 [rt["S"]]])
            add(xn, label)
    if not uniform or search == "all":
        if not uniform:
            info.guarantee = ("none: a deflation search is not a proof that no other steady "
                              "state exists")
        found = _br.search_branches(gen, [e[0] for e in entries], search=search, policy=policy,
                                    info=info)
        for xn, label in found:
            add(xn, label)
    blist = _br.explore(gen, entries, add, lambda xe: _br.stability_on_grid(
        gen, xe, control=control, policy=policy, u0=u0), policy=policy, info=info)
    branches = [b for b, _ in blist]
    info.seconds = time.perf_counter() - ts
    start = next(i for i, b in enumerate(branches) if b.result is r)
    if select is None and keep_start:
        select = start
    if select is not None:
        if select >= len(branches):
            # said without the library's name for it: --branch and a scene's branch get here too
            raise InputError(f"there is no steady state {select}: {len(branches)} found, numbered "
                             f"0 to {len(branches) - 1}")
        pick = select
    else:
        stable = [i for i, b in enumerate(branches) if b.stable]
        today = [i for i in stable if branches[i].result is r]
        if not stable:      # a neutral state (Re s zero to rounding) is returned, with a warning
            stable = [i for i, b in enumerate(branches) if b.marginal]
            today = [i for i in stable if branches[i].result is r]
        if not stable:
            raise ConvergenceError(
                f"no linearly stable steady state: {len(branches)} steady state(s) found, none "
                f"stable under {control} control (largest Re s = " +
                ", ".join(f"{b.leading_eigenvalue.real:.3g}" for b in branches) +
                f"); searched: {_br.searched(info)}; {SELECT_HINT} returns state N anyway",
                "no_stable_state",
                branches=[b.to_dict() for b in branches], branch_objects=branches,
                hint=SELECT_HINT)
        pick = today[0] if today else stable[0]
    branches[pick].returned = True
    out = branches[pick].result
    out.branches = branches
    out.branch_search = info.to_dict()
    if len(branches) > 1:
        rule = ("the explicit branch start's" if keep_start and pick == start else
                "as selected" if select is not None else
                "the single solve's, linearly stable" if branches[pick].result is r else
                "the densest linearly stable one")
        out.warnings = list(out.warnings) + [_sol.multiple_states_warning(branches, pick, rule,
                                                                          control)]
    out.warnings = list(out.warnings) + _sol.stability_warnings(branches[pick], control)
    return out, blist[pick][1], gen


def _resolve_from(closure, gen, x, policy, *, u0, flip):
    """A perturbed closure's solution on the branch of ``x`` (error propagation)."""
    p = CouetteSystem(closure, **gen.params())
    xn, it, res = newton(p, x, policy)
    r = _sol.finish(p, xn, it, res, policy, u0=u0, t0=time.perf_counter(), inputs={})
    return _flip(r) if flip else r


def _dissipates(closure) -> bool:
    return float(np.asarray(closure.dissipation(np.array([0.3 * closure.g0.nu_max]),
                                                np.array([1.0])))[0]) > 0.0


def solve_couette(closure: Closure, *, L: float, U: float, Q: float, N: float,
                  points: int = 201, tol: float = 1e-10, max_iter: int = 50,
                  propagate: bool = True, path: str = "auto",
                  policy: NewtonPolicy | None = None, branch: str | None = None,
                  branches: str = "auto", select: int | None = None,
                  stability: str = "lid") -> CouetteResult:
    """Gravity-free plane Couette flow, eqs (57)-(61), on z in [-L/2, L/2].

    Boundary conditions u(+-L/2) = +-U (57) and q_z(+-L/2) = +-Q (58); the
    pressure P_zz = N is uniform (59).

    Parameters
    ----------
    closure : Closure
        Any closure (:func:`granmc.flow.closures.make_closure`).
    L : float
        Gap width (> 0), in particle diameters.
    U : float
        Wall speed (u = +-U at z = +-L/2).  U = 0 needs Q < 0 (unless e = 1).
    Q : float
        Energy flux leaving through each wall (Q < 0: energy enters).
    N : float
        Normal stress (> 0).
    points : int
        Grid vertices (>= 5).
    tol, max_iter :
        Newton step tolerance and iteration cap (used when ``policy`` is None).
    propagate : bool
        Propagate the closure's uncertainty (``closure.perturbations()``) into
        ``result.stderr`` (two extra solves per uncertain input).
    path : {"auto", "scaling", "general"}
        Solver path (module docstring).
    policy : NewtonPolicy, optional
        The full numerical policy (overrides ``tol`` and ``max_iter``).
    branch : {"dense", "dilute"}, optional
        Default ``"dense"``.  With a closure that has streaming terms (``lun``, ``lun-mfix``) one N
        can admit a dense, cold and a dilute, hot solution; this picks the
        start of the iteration (:meth:`CouetteSystem.initial_guess`).
        Closures of the scaling form have a single uniform root, so both
        values give the same solution.  Given explicitly, the solution from
        that start is returned (stable or not; see ``branches``).
    branches : {"auto", "all", "none"}
        Look for every steady state (:mod:`granmc.flow.branches`) and test each
        for linear stability (:mod:`granmc.flow.stability`).  ``"auto"``: the
        uniform root scan where the problem is uniform (Q = 0 here), else a
        deflated-Newton search costing at most ~3x the single solve; ``"all"``:
        a longer search; ``"none"``: the single solve of the ``branch`` start
        (the solver without the search, bit for bit).  The result carries
        ``branches`` (densest first) and, with more than one, a
        ``multiple-steady-states`` warning.
    select : int, optional
        Return branch ``select`` of that list (stable or not).  By default:
        the solution the single solve finds from the ``branch`` start if it is
        linearly stable (so the default result is the single solve's), else
        the densest linearly stable branch.
    stability : {"lid", "volume", "reservoir"}
        Vertical control of the stability test (:mod:`granmc.flow.stability`):
        ``"lid"`` (default) a massless lid carrying N (mass conserved, the gap
        free); ``"volume"`` the closed cell of fixed gap (mass conserved, N
        free); ``"reservoir"`` holds every datum of the problem (L, U, Q, N)
        fixed, the material exchanging mass with a reservoir at the normal
        stress (for comparison: no real cell works so).

    Returns
    -------
    CouetteResult

    Raises
    ------
    InputError
        Bad input (message names the parameter and its range).
    ConvergenceError
        No positive-temperature solution (e.g. lambda >= pi^2), no solution below
        the g0 model's packing limit (reason "packing"), no convergence, or no
        linearly stable steady state (reason "no_stable_state", with ``branches``
        in its details; pass ``select`` to get one anyway).
    """
    explicit = branch is not None
    branch = "dense" if branch is None else branch
    gap, U, N, n, policy = _sol.check_common(closure, L, U, N, points, tol, max_iter, path, policy, branch)
    select = _check_branch_args(branches, select, stability)
    Q = check_real("Q", Q)
    t0 = time.perf_counter()
    dissipative = _dissipates(closure)
    if U == 0 and Q >= 0:
        raise ConvergenceError(
            "no positive-temperature solution: with U = 0 there is no shear work, so energy "
            f"must enter through the walls (Q < 0); got Q = {Q:g}", "no_positive_solution")
    if not dissipative and Q <= 0 and U != 0:
        raise ConvergenceError(
            "no steady solution: elastic particles (e = 1) do not dissipate, so the shear "
            f"work must leave through the walls (Q > 0); got Q = {Q:g}", "no_positive_solution")
    if not dissipative and U == 0:
        raise ConvergenceError("no steady solution: e = 1 and U = 0 give no shear work and no "
                               "dissipation; Q < 0 would heat without bound",
                               "no_positive_solution")
    inputs = dict(L=gap, U=U, Q=Q, N=N, points=n, branch=branch, closure=closure.name, e=closure.e,
                  alpha=closure.alpha, g0=closure.g0.name, nu_max=closure.g0.nu_max, path=path,
                  tol=policy.tol, max_iter=policy.max_iter)
    prob = _problem(closure, path, gap=gap, n=n, z0=-0.5 * gap, dU=2 * abs(U), Qb=Q, Qt=Q, N=N,
                    branch=branch)
    prob, x, it, res = _solve(prob, policy)
    r = _sol.finish(prob, x, it, res, policy, u0=-abs(U), t0=t0, inputs=inputs)
    if U < 0:
        r.u, r.S, r.S_over_N = -r.u, -r.S, -r.S_over_N
    if branches != "none":
        r0 = r
        r, xb, gen = _branch_select(closure, prob, x, r, search=branches, control=stability,
                                    select=select, policy=policy, u0=-abs(U), t0=t0,
                                    inputs=inputs, flip=U < 0, keep_start=explicit)
    if propagate and (branches == "none" or r is r0):
        r = _sol.with_stderr(closure, r, lambda c: solve_couette(
            c, L=gap, U=U, Q=Q, N=N, points=n, propagate=False, path=path, policy=policy,
            branch=branch, branches="none"))
    elif propagate:
        r = _sol.with_stderr(closure, r, lambda c: _resolve_from(c, gen, xb, policy, u0=-abs(U),
                                                             flip=U < 0))
    r.seconds = time.perf_counter() - t0
    return r


def solve_couette_gravity(closure: Closure, *, L: float, U: float, N: float, G: float,
                          Q_bottom: float, Q_top: float, density: str = "mean",
                          rho_bar: float | None = None, points: int = 201, tol: float = 1e-10,
                          max_iter: int = 50, propagate: bool = True, path: str = "auto",
                          policy: NewtonPolicy | None = None, branch: str | None = None,
                          branches: str = "auto", select: int | None = None,
                          stability: str = "lid") -> CouetteResult:
    """Plane shear flow under gravity, eqs (50)-(56), on z in [0, L].

    u(0) = 0, u(L) = U; N = P_zz(0); q_z(0) = -Q_bottom, q_z(L) = +Q_top.

    Parameters
    ----------
    density : {"mean", "full"}
        ``"mean"``: the paper's approximation (51), P_zz = N - rho_bar G z with the
        given ``rho_bar``.  ``"full"``: P_zz' = -rho_p nu(z) G exactly, nu from
        P_zz = p(nu, T); ``rho_bar`` must not be given and is reported.
    G : float
        Gravitational acceleration (>= 0).
    closure, L, U, N, points, tol, max_iter, propagate, path, policy, branch, branches, select, stability
        As in :func:`solve_couette`.  With gravity the problem is never uniform,
        so ``branches="auto"`` runs the deflated-Newton search.
    Q_bottom, Q_top : float
        The energy fluxes from the flow into the bottom and the top plate (a
        negative value heats the flow): the work of the top plate, S U, equals
        Q_bottom + Q_top plus the dissipation.

    Raises
    ------
    InputError, ConvergenceError
    """
    explicit = branch is not None
    branch = "dense" if branch is None else branch
    gap, U, N, n, policy = _sol.check_common(closure, L, U, N, points, tol, max_iter, path, policy, branch)
    select = _check_branch_args(branches, select, stability)
    gravity = check_real("G", G, lo=0.0)
    Qb = check_real("Q_bottom", Q_bottom)
    Qt = check_real("Q_top", Q_top)
    if density not in ("mean", "full"):
        raise InputError(f"density must be 'mean' or 'full', got {density!r}")
    if density == "mean":
        if rho_bar is None:
            raise InputError("rho_bar is required with density='mean' (eq 51)")
        rho_max = RHO_P * closure.g0.nu_max
        rho_bar = check_real("rho_bar", rho_bar, lo=0.0, hi=rho_max, hi_open=True)
        if N - rho_bar * gravity * gap <= 0:
            raise InputError(f"N must exceed rho_bar*G*L = {rho_bar * gravity * gap:g} so that the "
                             f"pressure (51) stays positive at the top plate, got N={N:g}")
    elif rho_bar is not None:
        raise InputError("rho_bar is an output with density='full'; do not give it")
    t0 = time.perf_counter()
    if U == 0 and Qb + Qt >= 0:
        raise ConvergenceError("no positive-temperature solution: with U = 0 energy must enter "
                               "through the plates (Q_bottom + Q_top < 0)", "no_positive_solution")
    if not _dissipates(closure) and Qb + Qt <= 0:
        raise ConvergenceError("no steady solution: e = 1 needs Q_bottom + Q_top > 0",
                               "no_positive_solution")
    inputs = dict(L=gap, U=U, N=N, G=gravity, Q_bottom=Qb, Q_top=Qt, density=density,
                  rho_bar=rho_bar, points=n, branch=branch, closure=closure.name, e=closure.e,
                  alpha=closure.alpha, g0=closure.g0.name, nu_max=closure.g0.nu_max, path=path,
                  tol=policy.tol, max_iter=policy.max_iter)
    prob = _problem(closure, path, gap=gap, n=n, z0=0.0, dU=abs(U), Qb=Qb, Qt=Qt, N=N,
                    gravity=gravity, mode=density, rho_bar=rho_bar, branch=branch)
    prob, x, it, res = _solve(prob, policy)
    r = _sol.finish(prob, x, it, res, policy, u0=0.0, t0=t0, inputs=inputs)
    if U < 0:
        r.u, r.S, r.S_over_N = -r.u, -r.S, -r.S_over_N
    if branches != "none":
        r0 = r
        r, xb, gen = _branch_select(closure, prob, x, r, search=branches, control=stability,
                                    select=select, policy=policy, u0=0.0, t0=t0,
                                    inputs=inputs, flip=U < 0, keep_start=explicit)
    if propagate and (branches == "none" or r is r0):
        r = _sol.with_stderr(closure, r, lambda c: solve_couette_gravity(
            c, L=gap, U=U, N=N, G=gravity, Q_bottom=Qb, Q_top=Qt, density=density,
            rho_bar=rho_bar, points=n, propagate=False, path=path, policy=policy, branch=branch,
            branches="none"))
    elif propagate:
        r = _sol.with_stderr(closure, r, lambda c: _resolve_from(c, gen, xb, policy, u0=0.0,
                                                             flip=U < 0))
    r.seconds = time.perf_counter() - t0
    return r


def find_steady_states(closure: Closure, *, L: float, U: float, N: float, Q: float | None = None,
                       G: float = 0.0, Q_bottom: float | None = None, Q_top: float | None = None,
                       density: str = "mean", rho_bar: float | None = None, points: int = 201,
                       search: str = "auto", stability: str = "lid", path: str = "auto",
                       policy: NewtonPolicy | None = None) -> list:
    """Every steady state found for a plane-Couette problem, with its stability.

    Gravity-free (``G = 0``, give ``Q``): the problem of :func:`solve_couette`;
    with gravity (give ``Q_bottom``, ``Q_top``, ``density``, ``rho_bar``): that
    of :func:`solve_couette_gravity`.  The search and the stability test are
    those of :mod:`granmc.flow.branches`.

    Parameters
    ----------
    search : {"auto", "all"}
        ``"auto"``: the uniform root scan (uniform problems), or the deflated
        Newton search from the lumped starts (at most 3x the single solve);
        ``"all"``: more starts, deflations and iterations (module docstring).
    stability : {"lid", "volume", "reservoir"}
        Vertical control of the stability test (:mod:`granmc.flow.stability`).

    Returns
    -------
    list of Branch
        Densest first; the one the solver would return has ``returned=True``.
        A steady state that exists but is not linearly stable is listed too.
    """
    kw = dict(points=points, path=path, policy=policy, branches=search, stability=stability,
              propagate=False)
    try:
        if G:
            r = solve_couette_gravity(closure, L=L, U=U, N=N, G=G, Q_bottom=Q_bottom,
                                            Q_top=Q_top, density=density, rho_bar=rho_bar, **kw)
        else:
            if Q is None:
                raise InputError("Q is required without gravity (G = 0)")
            r = solve_couette(closure, L=L, U=U, Q=Q, N=N, **kw)
    except ConvergenceError as exc:
        if exc.reason == "no_stable_state":
            return exc.details["branch_objects"]
        raise
    return r.branches
