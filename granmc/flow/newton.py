"""Generic damped Newton iteration and continuation for problem objects.

Nothing here knows physics: a problem (:mod:`granmc.flow.discrete`) supplies
``residual(x, jac)``, ``scaled_norm``, ``merit``, ``admissible``, ``step_small``,
``log_T``, ``initial_guess``, ``replace``, ``start_from_flat`` and
``interpolate``.  Every numerical constant of the iteration lives in one
frozen :class:`NewtonPolicy`.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError

__all__ = ["NewtonPolicy", "DEFAULT_POLICY", "newton", "solve_linear", "solve_flat", "solve_gravity",
           "max_log_T_jump"]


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


#: systems up to this size are solved dense (LAPACK): below it SuperLU's set-up
#: costs more than the O(n^3) of the dense solve (0.045 against 0.10 ms at 63
#: unknowns, 0.15 against 0.25 ms at 123)
DENSE_SOLVE_MAX = 160
#: SuperLU's diagonal pivot threshold.  A Couette Jacobian (banded, with the one
#: dense row and column of the shear stress S) factored with full partial
#: pivoting under COLAMD picks off-band pivots and fills in: 3-5e4 non-zeros in
#: the factors instead of 2.4-4.3e3 at 403 unknowns, 1.0-1.5 ms a solve instead
#: of 0.25-0.4 (benchmarks/bench_linear_solve.py); 0.1 still fills in on some
#: (1.7e4 with gravity)
PIVOT_THRESHOLD = 0.01
#: fill-reducing orderings kept, one per sparsity pattern (a Newton solve
#: factors one pattern many times; the ordering is structural, so reusing it
#: changes no result)
ORDERINGS_KEPT = 16
_ORDERINGS: dict = {}
# threads of one process (a threaded sweep) share the store: an eviction racing an
# insertion would raise RuntimeError, which Newton would take for a singular matrix
_ORDERINGS_LOCK = threading.Lock()


def _ordering(J):
    """The minimum-degree ordering of J^T + J (SuperLU's MMD_AT_PLUS_A, after its
    elimination-tree postorder) of J's pattern, computed once per pattern: it
    costs as much as the factorisation at these sizes."""
    key = (J.shape[0], J.indptr.tobytes(), J.indices.tobytes())
    with _ORDERINGS_LOCK:
        p = _ORDERINGS.pop(key, None)
    if p is None:
        from scipy.sparse.linalg import splu
        p = np.argsort(splu(J, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=PIVOT_THRESHOLD).perm_c)
    with _ORDERINGS_LOCK:
        while len(_ORDERINGS) >= ORDERINGS_KEPT:
            _ORDERINGS.pop(next(iter(_ORDERINGS)))
        _ORDERINGS[key] = p          # most recently used last
    return p


def _permuted(J, p):
    """P J P^T (entry (i, j) is J[p[i], p[j]]) of a CSC matrix, as CSC."""
    import scipy.sparse as sp
    n = J.shape[0]
    q = np.empty(n, np.intp)
    q[p] = np.arange(n)
    counts = np.diff(J.indptr)[p]
    indptr = np.zeros(n + 1, J.indptr.dtype)
    np.cumsum(counts, out=indptr[1:])
    idx = np.repeat(J.indptr[p] - indptr[:-1], counts) + np.arange(indptr[-1])
    B = sp.csc_matrix((J.data[idx], q[J.indices[idx]], indptr), shape=J.shape)
    B.sort_indices()
    return B


def solve_linear(J, R):
    """x with J x = R: dense for small systems, else SuperLU with a minimum-degree
    ordering of J^T + J (:func:`_ordering`) and threshold pivoting
    (``PIVOT_THRESHOLD``).

    Raises ``numpy.linalg.LinAlgError`` or ``RuntimeError`` for a singular J;
    the result may be non-finite for a numerically singular one.
    """
    if J.shape[0] <= DENSE_SOLVE_MAX:
        Jd = J.toarray() if hasattr(J, "toarray") else np.asarray(J)
        return np.linalg.solve(Jd, R)
    from scipy.sparse.linalg import splu   # here, not at import: scipy.sparse is ~0.3 s
    J = J.tocsc()
    J.sum_duplicates()                      # the canonical pattern: one key per structure
    p = _ordering(J)
    x = np.empty(J.shape[0], np.result_type(J.dtype, R.dtype))
    x[p] = splu(_permuted(J, p), permc_spec="NATURAL", diag_pivot_thresh=PIVOT_THRESHOLD).solve(R[p])
    return x


def newton(problem, x0, policy: NewtonPolicy = DEFAULT_POLICY):
    """Damped Newton from ``x0``; returns ``(x, iterations, scaled residual)``.

    Raises :class:`ConvergenceError` with reason ``"singular"``,
    ``"no_descent"`` or ``"max_iter"``.
    """
    x = np.array(x0, dtype=float)
    R, J, se = problem.residual(x, jac=True)
    res = problem.scaled_norm(R, se)
    n = problem.n
    it = 0
    for it in range(1, policy.max_iter + 1):
        try:
            with np.errstate(all="ignore"):
                dx = -solve_linear(J, R)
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
                where = ("does not leave zero boundary flux: no step toward the requested fluxes "
                         "converges" if theta == 0.0 else
                         f"ends at {theta:.4g} times the requested boundary fluxes")
                raise ConvergenceError(
                    f"no positive-temperature solution: the T > 0 branch {where} "
                    f"(min T -> {T.min():.3g}{extra})",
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
