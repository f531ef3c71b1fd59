"""Generic damped Newton iteration and continuation for problem objects.

Nothing here knows physics: a problem (:mod:`granmc.flow.discrete`) supplies
``residual(x, jac)``, ``scaled_norm``, ``merit``, ``admissible``, ``step_small``,
``log_T``, ``initial_guess``, ``replace``, ``start_from_flat`` and
``interpolate``.  Every numerical constant of the iteration lives in one
frozen :class:`NewtonPolicy`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError

__all__ = ["NewtonPolicy", "DEFAULT_POLICY", "newton", "solve_flat", "solve_gravity", "max_log_T_jump"]


@dataclass(frozen=True)
class NewtonPolicy:
    """The solver's numerical policy, in one place.

    Attributes
    ----------
    tol : float
        Step tolerance (absolute for ln T and the other unknowns, relative for S).
    max_iter : int
        Newton iterations per solve (per continuation step).
    log_T_step_cap : float
        Largest change of ln T in one Newton step (a factor e^3 in T).
    line_search_halvings, armijo : int, float
        Backtracking: at most this many halvings; sufficient decrease
        ``merit <= (1 - armijo t) merit_0``.
    residual_converged, residual_roundoff, residual_accept : float
        Scaled-residual levels: converged with a small step; converged
        regardless of the step; a line-search trial accepted regardless of
        the merit decrease (round-off level).
    residual_stalled : float
        A failed line search from an iterate already below this residual
        counts as converged (round-off floor).
    log_T_jump_limit : float
        Largest |ln T_{i+1} - ln T_i| between neighbouring vertices accepted
        in a solution (a factor e^0.5 = 1.65): above it the grid under-resolves
        the profile, or the T > 0 branch does not exist.
    coarse_points : int
        Grid of the gravity continuation when more points are asked for (the
        fine solve then starts from the interpolated coarse solution).
    flux_step0, gravity_step0, max_step, min_step : float
        Continuation steps (fraction of the parameter range): first step of
        the continuation in the wall fluxes and in G, the largest step, and the
        floor below which the branch is declared ended.
    """

    tol: float = 1e-10
    max_iter: int = 50
    log_T_step_cap: float = 3.0
    line_search_halvings: int = 30
    armijo: float = 1e-4
    residual_converged: float = 1e-8
    residual_roundoff: float = 1e-13
    residual_accept: float = 1e-11
    residual_stalled: float = 1e-9
    log_T_jump_limit: float = 0.5
    coarse_points: int = 101
    flux_step0: float = 0.25
    gravity_step0: float = 0.125
    max_step: float = 0.5
    min_step: float = 1e-3


DEFAULT_POLICY = NewtonPolicy()


def max_log_T_jump(problem, x) -> float:
    y = problem.log_T(x)
    return float(np.max(np.abs(np.diff(y)))) if len(y) > 1 else 0.0


def newton(problem, x0, policy: NewtonPolicy = DEFAULT_POLICY):
    """Damped Newton from ``x0``; returns ``(x, iterations, scaled residual)``.

    Raises :class:`ConvergenceError` with reason ``"singular"``,
    ``"no_descent"`` or ``"max_iter"``.
    """
    from scipy.sparse.linalg import spsolve   # here, not at import: scipy.sparse is ~0.3 s
    x = np.array(x0, dtype=float)
    R, J, se = problem.residual(x, jac=True)
    res = problem.scaled_norm(R, se)
    n = problem.n
    it = 0
    for it in range(1, policy.max_iter + 1):
        try:
            with np.errstate(all="ignore"):
                dx = -spsolve(J, R)
        except Exception as exc:  # singular factorisation
            raise ConvergenceError(f"singular Jacobian at iteration {it}: {exc}", "singular") from None
        if not np.all(np.isfinite(dx)):
            raise ConvergenceError(f"singular Jacobian at iteration {it}", "singular")
        big = np.max(np.abs(dx[:n]))
        t = min(1.0, policy.log_T_step_cap / big) if big > 0 else 1.0
        f0 = problem.merit(R, se)
        accepted = False
        for _ in range(policy.line_search_halvings):
            xt = x + t * dx
            if not problem.admissible(xt):
                t *= 0.5
                continue
            try:
                with np.errstate(all="ignore"):
                    Rt, _, set_ = problem.residual(xt, jac=False)
            except ValueError:
                t *= 0.5
                continue
            if not np.all(np.isfinite(Rt)):
                t *= 0.5
                continue
            if (problem.merit(Rt, set_) <= (1.0 - policy.armijo * t) * f0
                    or problem.scaled_norm(Rt, set_) < policy.residual_accept):
                accepted = True
                break
            t *= 0.5
        if not accepted:
            if res < policy.residual_stalled:      # already converged to round-off
                return x, it - 1, res
            raise ConvergenceError("Newton line search failed (no descent)", "no_descent",
                                   iterations=it, x=x)
        step = t * dx
        x = xt
        # the accepted trial's residual is the residual at x (every problem
        # computes R alike with and without the Jacobian): test convergence
        # with it, and assemble the Jacobian only to go on
        res = problem.scaled_norm(Rt, set_)
        if ((problem.step_small(step, x, policy.tol) and res < policy.residual_converged)
                or res < policy.residual_roundoff):
            return x, it, res
        R, J, se = problem.residual(x, jac=True)
        res = problem.scaled_norm(R, se)
    raise ConvergenceError(f"Newton did not converge in {policy.max_iter} iterations "
                           f"(scaled residual {res:.3g})", "max_iter", iterations=it, residual=res, x=x)


def solve_flat(problem, policy: NewtonPolicy = DEFAULT_POLICY, describe_end=None):
    """Gravity-free problem: Newton from the problem's lumped start; if that
    fails, continuation in the wall fluxes from zero flux.

    ``describe_end(problem, x) -> (text, details)`` words the error when the
    branch ends.  Returns ``(problem, x, iterations, residual)``.
    """
    try:
        x, it, res = newton(problem, problem.initial_guess(), policy)
        return problem, x, it, res
    except ConvergenceError as first:
        total_it = first.details.get("iterations", 0)
        first_err = first
    theta, dtheta = 0.0, policy.flux_step0
    xc = None
    last_ok = None
    while theta < 1.0:
        th = min(1.0, theta + dtheta) if xc is not None else 0.0
        p = problem.replace(Qb=th * problem.Qb, Qt=th * problem.Qt)
        start = p.initial_guess() if xc is None else xc
        try:
            xn, it, res = newton(p, start, policy)
        except ConvergenceError:
            if xc is None:
                raise ConvergenceError(
                    "no positive-temperature solution found: Newton failed from the lumped "
                    f"start ({first_err}) and at zero boundary flux",
                    "no_positive_solution") from None
            dtheta *= 0.5
            if dtheta < policy.min_step:
                T = np.exp(p.log_T(xc))
                extra, details = describe_end(p, xc) if describe_end else ("", {})
                raise ConvergenceError(
                    "no positive-temperature solution: the T > 0 branch ends near "
                    f"{theta:.4g} x the requested boundary fluxes (min T -> {T.min():.3g}{extra})",
                    "no_positive_solution", theta=theta, **details) from None
            continue
        total_it += it
        xc = xn
        theta = th
        last_ok = (p, xn, res)
        if th >= 1.0:
            break
        dtheta = min(2 * dtheta, policy.max_step)
    p, x, res = last_ok
    return p, x, total_it, res


def solve_gravity(problem, policy: NewtonPolicy = DEFAULT_POLICY, describe_end=None):
    """Problem with gravity: continuation in G from the gravity-free solution
    (the T > 0 branch connected to it), secant predictor, adaptive step.

    Grid sequencing: for more than ``policy.coarse_points`` vertices the
    continuation runs on the coarse grid and its interpolated solution
    starts one Newton solve on the fine grid; if that fails (or
    under-resolves), the continuation is redone on the fine grid.
    """
    n, G = problem.n, problem.gravity
    if G == 0.0:
        return solve_flat(problem, policy, describe_end)
    if n > policy.coarse_points:
        try:
            pc, xc, itc, _ = solve_gravity(problem.replace(n=policy.coarse_points), policy, describe_end)
            x, it, res = newton(problem, problem.interpolate(pc, xc), policy)
            if max_log_T_jump(problem, x) <= policy.log_T_jump_limit:
                return problem, x, itc + it, res
        except ConvergenceError:
            pass   # the fine-grid continuation below decides, and reports
    flat = problem.replace(gravity=0.0, mode="none", rho_bar=None)
    _, x_flat, it_total, res = solve_flat(flat, policy, describe_end)
    xs = [(0.0, problem.start_from_flat(x_flat))]
    theta, dtheta = 0.0, policy.gravity_step0
    p = problem
    while theta < 1.0:
        th = min(1.0, theta + dtheta)
        p = problem.replace(gravity=th * G)
        if len(xs) >= 2:   # secant predictor
            (t1, x1), (t2, x2) = xs[-2], xs[-1]
            start = x2 + (th - t2) / (t2 - t1) * (x2 - x1)
            if not p.admissible(start):
                start = x2
        else:
            start = xs[-1][1]
        try:
            x, it, res = newton(p, start, policy)
            if max_log_T_jump(p, x) > policy.log_T_jump_limit:
                raise ConvergenceError("under-resolved", "under_resolved")
        except ConvergenceError:
            dtheta *= 0.5
            if dtheta < policy.min_step:
                T = np.exp(p.log_T(xs[-1][1]))
                raise ConvergenceError(
                    "no positive-temperature solution: continuing from the gravity-free "
                    f"solution, the T > 0 branch ends near G = {theta * G:.4g} (requested "
                    f"G = {G:g}; min T -> {T.min():.3g})", "no_positive_solution",
                    G_reached=theta * G) from None
            continue
        it_total += it
        theta = th
        xs.append((th, x))
        dtheta = min(2.0 * dtheta, policy.max_step)
    return p, xs[-1][1], it_total, res
