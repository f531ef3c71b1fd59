"""Every steady state of a plane-Couette problem, and which ones are stable.

Two searches, by problem type:

* **Uniform problems** (no gravity, no wall flux: Q = 0).  A uniform profile
  has zero conduction flux, so it solves the boundary-value problem exactly
  when the scalar uniform-shear balance holds,

      mu(nu, T) u'^2 = gamma(nu, T)   on   p(nu, T) = N,   u' = 2U/L,

  (the energy equation (45) with T' = 0, the momentum equations (43), (44) with
  P_xz, P_zz uniform).  :func:`uniform_roots` brackets every sign change of
  (mu u'^2 - gamma)/(mu u'^2 + gamma) on a grid of ``UNIFORM_GRID`` points
  uniform in s = logit(nu/nu_max) (nu from ~1e-17 nu_max to nu_max (1 - 1e-13))
  and polishes each with :func:`scipy.optimize.brentq` to rounding.  It finds
  every uniform root whose neighbours are farther apart than the grid spacing
  (0.0175 in s); a double (tangent) root is missed.  Non-uniform solutions of
  the same data are looked for only with ``search="all"`` (below).
* **The general boundary-value problem.**  Deflated Newton (Farrell, Birkisson
  & Funke, SIAM J. Sci. Comput. 37 (2015) A2026): Newton's method on
  ``G(x) = m(x) F(x)`` with the deflation ``m(x) = prod_r (||x - r||^-2 + 1)``
  over the solutions r already known, so that Newton is repelled from them.
  The deflated step is the undeflated Newton step times
  ``tau = 1 / (1 - grad(ln m) . dx)`` (Sherman-Morrison), so the existing
  residual and Jacobian of :class:`~granmc.flow.discrete.CouetteSystem` are
  reused unchanged.  The norm is the RMS difference of ln T and of the logistic
  variable s of nu plus the relative difference of S.  Starts: a uniform
  state at every root of the lumped balance of
  :meth:`CouetteSystem.initial_guess` (scanned along the isobar in nu, so
  both its "dense" and "dilute" roots and any other);
  ``search="auto"`` skips a start that lies within ``AUTO_SKIP_DISTANCE`` of a
  known solution (Newton from it would only return that solution, and the
  deflated iteration from there is the expensive exploratory one) and allows
  one deflated run of at most 15 iterations per start; ``search="all"`` runs
  from every start and adds uniform-T starts on a grid of 13 temperatures
  (a factor e^1 apart around the known solution), up to 4 deflations per
  start, 60 iterations each.  The search runs on a coarse grid (``COARSE_POINTS``); a new
  coarse solution is refined on the requested grid by Newton from its
  interpolation.  **A deflation search is not a proof** that no other steady
  state exists; what was tried is reported (``BranchSearch``).

**Which candidates count as steady states.**  A candidate from either search
is listed only if (1) Newton converges on it on the requested grid and the
profile is resolved there (the solver's own checks: positive T, below the
packing limit, no jump of ln T above ``log_T_jump_limit`` between neighbours);
(2) it lies inside the continuum theory: its Knudsen number, the largest
Enskog mean free path over the gap, is below
:data:`~granmc.theory.validity.RAREFIED_KN` = 1 (a state whose particles cross
the gap without colliding is not one the balance laws describe; uniform
states at nu ~ 1e-4 in a gap of 20 are what the lumped dilute start finds);
(3) it is not a state already listed: its distance from each (the deflation
norm below, on the requested grid) is at least ``SAME_STATE_DISTANCE`` =
1e-4.  Each refused candidate is named, with the reason, in
``BranchSearch.rejected``.  The three tests are decided far from rounding (two
CPUs' solutions of one state differ by ~1e-12 in that norm; distinct states
by O(0.1)), so whether a candidate that is found counts does not depend on
the CPU; whether a deflated run reaches a candidate at all can (its path
passes through near-singular iterates), which is why states outside the
theory are refused rather than reported beside the others.

Every steady state found is then tested for linear stability
(:mod:`granmc.flow.stability`) on the coarse grid (the steady state re-solved
there), and the list is ordered densest first (largest mean nu).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .closures import Closure
from .newton import NewtonPolicy, max_log_T_jump, newton, solve_linear
from .discrete import S_RANGE as _S_RANGE, CouetteSystem, _T_on_isobar, _logit
from .stability import Stability, check_control, stability_of_state
from ..errors import ConvergenceError, InputError
from ..theory.validity import RAREFIED_KN, knudsen_number

__all__ = ["Branch", "BranchSearch", "SEARCHES", "uniform_roots", "search_branches",
           "state_distance", "COARSE_POINTS", "UNIFORM_GRID",
           "SAME_STATE_DISTANCE"]

SEARCHES = ("auto", "all")
COARSE_POINTS = 31      # grid of the deflation search and of the eigenproblem
UNIFORM_GRID = 4001     # points of the uniform-root scan in s = logit(nu/nu_max)
AUTO_SKIP_DISTANCE = 0.3   # "auto" skips a start this close (deflation norm) to a known solution
SAME_STATE_DISTANCE = 1e-4  # a candidate this close (deflation norm) to a listed state is that state


@dataclass
class Branch:
    """One steady state (see :func:`find_steady_states`).

    Attributes
    ----------
    S, N, S_over_N : float
        Shear stress, normal stress, their ratio.
    nu_min, nu_max, T_min, T_max : float
        Profile extremes.
    stable : bool
        Linearly stable (every eigenvalue of the linearised balance laws has a
        negative real part; :mod:`granmc.flow.stability`).
    leading_eigenvalue : complex
        Eigenvalue of largest real part.
    leading_mode : str
        Its dominant field and node count.
    found_by : str
        How it was found ("default solve", "uniform root scan", "deflated Newton
        from the dilute lumped start", ...).
    result : CouetteResult
        The full solution on the requested grid.
    control : str
        Vertical control of the stability test ("lid", "volume" or "reservoir").
    index : int
        Position in the list (0 = densest; a mirror pair side by side, the state
        denser at the bottom first).
    resolution : list of (int, float)
        The grid-convergence check of the verdict: (points, leading Re s) on each
        grid tried (:func:`settle_verdict`); ``stability_points`` is the grid
        whose verdict is reported.
    settled : bool
        Two successive grids agreed on the verdict (if not: ``marginal``).
    symmetry : str
        With a mirror-symmetric problem (no gravity, the same conditions at both
        walls): ``"symmetric"`` or ``"asymmetric, mirror image of [k]"``; ``""``
        otherwise.
    """

    S: float
    N: float
    S_over_N: float
    nu_min: float
    nu_max: float
    T_min: float
    T_max: float
    stable: bool
    leading_eigenvalue: complex
    leading_mode: str
    found_by: str
    result: object = field(repr=False)
    control: str = "lid"
    index: int = 0
    marginal: bool = False
    stability_points: int = 0
    returned: bool = False
    symmetry: str = ""
    resolution: list = field(default_factory=list)
    settled: bool = True

    @property
    def nu_mean(self) -> float:
        r = self.result
        return float(np.dot(_trap_w(r.z), r.nu) / (r.z[-1] - r.z[0]))

    def to_dict(self) -> dict:
        return {"index": self.index, "S": self.S, "N": self.N, "S_over_N": self.S_over_N,
                "nu_min": self.nu_min, "nu_max": self.nu_max, "nu_mean": self.nu_mean,
                "T_min": self.T_min, "T_max": self.T_max, "stable": self.stable, "marginal": self.marginal,
                "leading_eigenvalue_real": float(self.leading_eigenvalue.real),
                "leading_eigenvalue_imag": float(self.leading_eigenvalue.imag),
                "leading_mode": self.leading_mode, "found_by": self.found_by,
                "control": self.control, "stability_points": self.stability_points,
                "returned": self.returned, "symmetry": self.symmetry,
                "resolution": [[int(n), float(r)] for n, r in self.resolution],
                "settled": self.settled}


@dataclass
class BranchSearch:
    """What the search tried (reported in ``CouetteResult.branch_search``)."""

    method: str
    search: str
    uniform_scan_points: int = 0
    starts: int = 0
    deflated_runs: int = 0
    newton_iterations: int = 0
    candidates_rejected: int = 0
    coarse_points: int = 0
    seconds: float = 0.0
    guarantee: str = ""
    rejected: list = field(default_factory=list)
    reasons: dict = field(default_factory=dict)

    def reject(self, what: str, why: str = "other"):
        """Record a refused candidate: ``what`` in words, ``why`` a short reason code."""
        self.candidates_rejected += 1
        self.rejected.append(what)
        self.reasons[why] = self.reasons.get(why, 0) + 1

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["rejected"] = list(self.rejected)
        d["reasons"] = dict(self.reasons)
        return d


def searched(info: BranchSearch) -> str:
    """What a search tried, in a few words (for a message)."""
    parts = [info.method if not info.uniform_scan_points else
             f"uniform root scan on {info.uniform_scan_points} points"]
    if info.deflated_runs:
        parts.append(f"{info.deflated_runs} deflated Newton runs from {info.starts} starts "
                     "(lumped starts and steps along every symmetry-breaking unstable mode)")
    if info.candidates_rejected:
        why = ", ".join(f"{k} {v}" for k, v in sorted(info.reasons.items()))
        parts.append(f"{info.candidates_rejected} candidate(s) refused ({why}; each in "
                     "branch_search.rejected)")
    return ", ".join(parts)


def _trap_w(z):
    h = np.diff(z)
    w = np.zeros(len(z))
    w[:-1] += 0.5 * h
    w[1:] += 0.5 * h
    return w


# --------------------------------------------------------------------------
# Uniform problems
# --------------------------------------------------------------------------
def uniform_roots(closure: Closure, shear_rate: float, N: float, *,
                  grid: int = UNIFORM_GRID) -> list[dict]:
    """Every uniform steady state of plane shear at shear rate u' and normal stress N.

    Roots of ``f = mu(nu, T) u'^2 - gamma(nu, T)`` along ``p(nu, T) = N``
    (module docstring), bracketed on ``grid`` points in s = logit(nu/nu_max)
    and polished with brentq to rounding.

    Returns
    -------
    list of dict
        ``nu, T, S = mu u', S_over_N`` and ``slope`` = sign of df/dnu at the
        root (+1: heating minus dissipation goes from negative to positive as
        nu grows), ordered by increasing nu.
    """
    nmax = closure.g0.nu_max
    up = float(shear_rate)

    def g(s):
        s = np.atleast_1d(np.asarray(s, float))
        nu = nmax / (1.0 + np.exp(-s))
        with np.errstate(all="ignore"):
            T = _T_on_isobar(closure, nu, N)
            heat = closure.shear_viscosity(nu, T) * up * up
            diss = closure.dissipation(nu, T)
            return (heat - diss) / (heat + diss)

    s = np.linspace(*_S_RANGE, grid)
    f = g(s)
    ok = np.isfinite(f)
    idx = np.nonzero(ok[:-1] & ok[1:] & (np.sign(f[:-1]) * np.sign(f[1:]) < 0))[0]
    out = []
    for i in idx:
        r = brentq(lambda t: float(g(t)[0]), s[i], s[i + 1], xtol=1e-14, rtol=1e-15, maxiter=200)
        nu = nmax / (1.0 + math.exp(-r))
        T = float(_T_on_isobar(closure, np.array([nu]), N)[0])
        S = float(closure.shear_viscosity(np.array([nu]), np.array([T]))[0]) * up
        out.append(dict(nu=nu, T=T, s=r, S=S, S_over_N=S / N, slope=int(np.sign(f[i + 1] - f[i]))))
    return out


# --------------------------------------------------------------------------
# Deflated Newton
# --------------------------------------------------------------------------
class _Deflation:
    """m(x) = prod_r (d(x, r)^-p + shift) and grad ln m."""

    def __init__(self, prob, power=2.0, shift=1.0):
        self._w = prob.deflation_weights
        self.p, self.shift, self.roots = power, shift, []

    def add(self, x):
        self.roots.append(np.array(x, float))

    def distance(self, x, r):
        return float(math.sqrt(np.sum(self._w(r) * (x - r) ** 2)))

    def log_m_and_grad(self, x):
        lm, grad = 0.0, np.zeros_like(x)
        for r in self.roots:
            w = self._w(r)
            d = max(math.sqrt(np.sum(w * (x - r) ** 2)), 1e-300)
            a = d ** (-self.p)
            lm += math.log(a + self.shift)
            # d ln(a + shift)/dx = -p d^{-p-1} (w (x - r)/d) / (a + shift)
            grad += -self.p * a / (a + self.shift) * w * (x - r) / (d * d)
        return lm, grad


#: a deflated run of the default search stops once this many successive steps
#: each needed at least STAGNATION_HALVINGS halvings of the line search (steps
#: below 1/256 of Newton's): its steps shrink geometrically, and it does not
#: converge (measured on the cases of benchmarks/bench_branches.py and of the
#: tests: no run that found a state needed more than 4 halvings, every run that
#: stalled so failed; docs/couette.md)
STAGNATION_HALVINGS = 8
STAGNATION_STEPS = 3
#: the default search's line search stops here (steps below 2^-12 of Newton's):
#: a step that needs more ends the run.  Measured over the steady-state tests'
#: 98 default-search runs: the 47 that found a state needed at most 4 halvings;
#: a failed one had spent 30 residual evaluations (the policy's limit) on a last
#: step it then refused, and 38 % of the failed runs' evaluations are saved
STAGNATION_MAX_HALVINGS = 12


def _deflated_newton(prob, x0, defl: _Deflation, policy: NewtonPolicy, max_iter: int,
                     stop_stagnant: bool = False):
    """Damped deflated Newton; returns (x or None, iterations).  ``stop_stagnant``:
    give up after ``STAGNATION_STEPS`` successive steps shortened by the line
    search ``STAGNATION_HALVINGS`` times or more, or one step that needs more
    than ``STAGNATION_MAX_HALVINGS``."""
    x = np.array(x0, float)
    stagnant = 0
    if not prob.admissible(x):
        return None, 0
    n = prob.n
    R, J, se = prob.residual(x, jac=True)
    for it in range(1, max_iter + 1):
        res = prob.scaled_norm(R, se)
        if res < policy.residual_converged:
            return x, it - 1
        try:
            with np.errstate(all="ignore"):
                dx = -solve_linear(J, R)
        except Exception:
            return None, it
        if not np.all(np.isfinite(dx)):
            return None, it
        lm, gl = defl.log_m_and_grad(x)
        den = 1.0 - float(np.dot(gl, dx))
        tau = 1.0 / den if abs(den) > 1e-12 else 1.0
        step = tau * dx
        big = np.max(np.abs(step[:n]))
        t = min(1.0, policy.log_T_step_cap / big) if big > 0 else 1.0
        f0 = math.exp(lm) * prob.merit(R, se)
        accepted = False
        for halvings in range(min(policy.line_search_halvings, STAGNATION_MAX_HALVINGS + 1)
                              if stop_stagnant else policy.line_search_halvings):
            xt = x + t * step
            if prob.admissible(xt):
                with np.errstate(all="ignore"):
                    try:
                        Rt, _, set_ = prob.residual(xt, jac=False)
                    except ValueError:
                        Rt = None
                if Rt is not None and np.all(np.isfinite(Rt)):
                    lmt, _ = defl.log_m_and_grad(xt)
                    if (math.exp(lmt) * prob.merit(Rt, set_) < f0
                            or prob.scaled_norm(Rt, set_) < policy.residual_accept):
                        accepted = True
                        break
            t *= 0.5
        if not accepted:
            return None, it
        stagnant = stagnant + 1 if halvings >= STAGNATION_HALVINGS else 0
        if stop_stagnant and stagnant >= STAGNATION_STEPS:
            return None, it
        x = xt
        R, J, se = prob.residual(x, jac=True)
    return None, max_iter


def outside_theory(prob: CouetteSystem, x) -> str:
    """Why the solution x of ``prob`` lies outside the continuum theory ("" if it
    does not): its Knudsen number is at least ``RAREFIED_KN`` (module docstring)."""
    nu = prob.fields(x)["nu"]
    kn, _ = knudsen_number(prob.z, nu, prob.closure.g0)
    if kn < RAREFIED_KN:
        return ""
    return (f"outside the continuum theory (nu {float(np.min(nu)):.3g}-{float(np.max(nu)):.3g}: "
            f"the mean free path is {kn:.3g} gap widths, Knudsen number >= {RAREFIED_KN:g})")


def state_distance(prob: CouetteSystem, x, r) -> float:
    """The deflation norm between two solutions of ``prob`` (module docstring)."""
    return _Deflation(prob).distance(np.asarray(x, float), np.asarray(r, float))


def _general_x(prob: CouetteSystem, T, nu, S):
    return np.concatenate([np.log(T), _logit(nu, prob.nu_max), [S]])


def search_branches(gen, known: list, *, search: str, policy: NewtonPolicy,
                    coarse_points: int = COARSE_POINTS, info: BranchSearch | None = None) -> list:
    """Deflated-Newton search for further solutions of ``gen`` (module docstring).

    Parameters
    ----------
    gen : problem
        The problem on the requested grid: any discrete Couette problem with
        the interface of :mod:`granmc.flow.newton` plus ``with_points(n)``
        (the problem on n vertices), ``from_grid(other, x)`` (a solution of
        ``other`` on its grid), ``lumped_starts()`` (labelled uniform starts)
        and ``deflation_weights(r)`` (the weights of the deflation norm);
        :class:`~granmc.flow.discrete.CouetteSystem` between plates,
        :class:`~granmc.flow.wall_system.WallSystem` between wall models.
    known : list of ndarray
        Solutions already known (unknown vectors of ``gen``).
    search : {"auto", "all"}

    Returns
    -------
    list of (x, found_by)
        New solutions on the requested grid, each polished by Newton.
    """
    info = info or BranchSearch(method="deflated Newton", search=search)
    nc = min(gen.n, coarse_points)
    pc = gen.with_points(nc) if nc < gen.n else gen
    defl = _Deflation(pc)
    for x in known:
        xc = pc.from_grid(gen, x) if pc is not gen else x
        try:
            xc, it, _ = newton(pc, xc, policy)
            info.newton_iterations += it
        except ConvergenceError:
            pass
        defl.add(xc)
    starts = []
    starts += pc.lumped_starts()
    max_iter, per_start = (15, 1) if search == "auto" else (60, 4)
    if search == "all":
        y_ref = np.mean(known[0][:gen.n]) if known else 0.0
        x_ref = pc.from_grid(gen, known[0]) if known and pc is not gen else (
            known[0] if known else starts[0][1])
        for k in range(-6, 7):
            x = x_ref.copy()
            x[:pc.n] = y_ref + k
            starts.append((f"a uniform start at T = {math.exp(y_ref + k):.3g}", x))
    info.starts += len(starts)
    info.coarse_points = pc.n
    found = []
    for label, x0 in starts:
        if search == "auto" and min((defl.distance(x0, r) for r in defl.roots),
                                    default=1.0) < AUTO_SKIP_DISTANCE:
            continue     # auto: this start already lies by a known solution
        for _ in range(per_start):
            info.deflated_runs += 1
            xs, it = _deflated_newton(pc, x0, defl, policy, max_iter, stop_stagnant=search == "auto")
            info.newton_iterations += it
            if xs is None:
                break
            why = outside_theory(pc, xs)
            if why:     # refused as found: its fate must not hinge on a near-singular polish
                info.reject(f"{label}: {why}", "outside the theory")
                defl.add(xs)
                continue
            try:
                xs, it, _ = newton(pc, xs, policy)
                info.newton_iterations += it
            except ConvergenceError as exc:
                info.reject(f"{label}: coarse polish failed ({exc.reason})", exc.reason)
                break
            if min((defl.distance(xs, r) for r in defl.roots), default=1.0) < 1e-6:
                info.reject(f"{label}: converged to a known solution", "known")
                break
            defl.add(xs)
            # refine on the requested grid
            if pc is not gen:
                try:
                    xf, it, _ = newton(gen, gen.from_grid(pc, xs), policy)
                    info.newton_iterations += it
                except ConvergenceError as exc:
                    fc = pc.fields(xs)
                    info.reject(f"{label}: a solution on {pc.n} points (nu {fc['nu'].min():.3g}"
                                f"-{fc['nu'].max():.3g}, T {fc['T'].min():.3g}-{fc['T'].max():.3g}) "
                                f"that Newton does not converge on {gen.n} points ({exc.reason})", exc.reason)
                    continue
            else:
                xf = xs
            found.append((xf, f"deflated Newton from {label} ({len(defl.roots) - 1} deflated)"))
    return found


# --------------------------------------------------------------------------
def coarsest_resolved(prob, x, *, policy: NewtonPolicy, points: int, coarse, interpolate):
    """``(problem, solution)`` on the coarsest grid of ``points``, 2 points - 1,
    ... vertices (``coarse(n)`` the problem there, ``interpolate(pc)`` the
    solution x interpolated onto it) on which Newton converges and resolves
    the profile (log-T jump within the solver's limit); ``(prob, x)`` if none
    coarser than ``prob`` does."""
    n = points
    while n < prob.n:
        pc = coarse(n)
        try:
            xc, _, _ = newton(pc, interpolate(pc), policy)
            if max_log_T_jump(pc, xc) <= policy.log_T_jump_limit:
                return pc, xc
        except ConvergenceError:
            pass
        n = 2 * n - 1
    return prob, x


def solved_on(prob, x, n: int, *, policy: NewtonPolicy, coarse, interpolate):
    """``(problem, solution)`` on exactly n vertices (Newton from the interpolated
    solution x of ``prob``), or None if Newton fails or does not resolve it there."""
    if n == prob.n:
        return prob, x
    pc = coarse(n)
    try:
        xc, _, _ = newton(pc, interpolate(pc), policy)
    except ConvergenceError:
        return None
    return (pc, xc) if max_log_T_jump(pc, xc) <= policy.log_T_jump_limit else None


#: the finest grid of the verdict's refinement (the eigenproblem goes sparse past
#: DENSE_MAX unknowns, ~330 points)
RESOLUTION_MAX_POINTS = 481


def _agree(a: Stability, b: Stability) -> bool:
    """Two grids' verdicts agree: both neutral to rounding, or the leading Re s of
    the same sign with a change between the grids below the finer one's |Re s|
    (so that the Richardson extrapolation, second order, keeps the sign)."""
    if a.marginal and b.marginal:
        return True
    s1, s2 = a.leading_eigenvalue.real, b.leading_eigenvalue.real
    return bool(np.sign(s1) == np.sign(s2) != 0 and abs(s2 - s1) < abs(s2))


def _with_every_eigenvalue(st: Stability, at_points) -> Stability:
    """``st``, recomputed with every eigenvalue if a refined grid tracked only its
    leading ones (the verdict reported from a refined grid: near a threshold)."""
    if not st.method.startswith("tracked"):
        return st
    full = at_points(st.points, None)
    return st if full is None else full


def settle_verdict(first: Stability, at_points) -> Stability:
    """The stability verdict with its grid-convergence check.

    The verdict of ``first`` (on its grid of n points) is settled when the grid
    of 2n - 1 points agrees (:func:`_agree`); otherwise the grid is refined
    (4n - 3, ...) until two successive grids agree, up to
    ``RESOLUTION_MAX_POINTS``.  ``at_points(m, near)`` is the stability on m
    points (None if the state cannot be solved there), ``near`` the coarser
    grid's: the refined grids compute only the eigenvalues that continue its
    leading ones (:func:`granmc.flow.stability.stability_of_state`), every
    eigenvalue where ``near`` is None.  The Stability returned is the coarser
    of the agreeing pair (with every eigenvalue), with ``resolution`` (the
    leading Re s on each grid tried) and ``settled``; a verdict that no pair
    settles is returned from the finest grid as not stable and ``marginal``,
    with the numbers.
    """
    hist = [(first.points, first.leading_eigenvalue.real)]
    cur = first
    while True:
        m = 2 * cur.points - 1
        nxt = at_points(m, cur) if m <= RESOLUTION_MAX_POINTS else None
        if nxt is None:
            break
        hist.append((nxt.points, nxt.leading_eigenvalue.real))
        if _agree(cur, nxt):
            cur = _with_every_eigenvalue(cur, at_points)
            cur.resolution, cur.settled = hist, True
            return cur
        cur = nxt
    cur = _with_every_eigenvalue(cur, at_points)
    cur.resolution, cur.settled = hist, False
    if len(hist) > 1:
        cur.stable, cur.marginal = False, True
    return cur


def stability_on_grid(gen: CouetteSystem, x, *, control: str, policy: NewtonPolicy,
                      points: int = COARSE_POINTS, u0: float = 0.0, settle: bool = True) -> Stability:
    """Linear stability of the solution x of ``gen``, on ``points`` vertices
    (the steady state re-solved there by Newton from its interpolation; the
    requested grid if that fails or is not coarser), with the verdict settled
    by grid refinement (:func:`settle_verdict`) unless ``settle=False``."""
    prob, xs = coarsest_resolved(gen, x, policy=policy, points=points,
                                 coarse=lambda n: gen.replace(n=n),
                                 interpolate=lambda pc: pc.interpolate(gen, x))
    st = _plate_stability(prob, xs, control, u0)
    if not settle:
        return st

    def at(n, near):
        got = solved_on(gen, x, n, policy=policy, coarse=lambda m: gen.replace(n=m),
                        interpolate=lambda pc: pc.interpolate(gen, x))
        return None if got is None else _plate_stability(*got, control, u0, near)
    return settle_verdict(st, at)


def _plate_stability(prob, xs, control, u0, near=None) -> Stability:
    f = prob.fields(xs)
    T, nu, S = f["T"], f["nu"], f["S"]
    mu = prob.closure.shear_viscosity(nu, T)
    up = S / mu
    u = u0 + np.concatenate([[0.0], np.cumsum(0.5 * prob.h * (up[1:] + up[:-1]))])
    P = np.asarray(f["P"], float) * np.ones(prob.n)
    st = stability_of_state(prob.closure, prob.z, nu, u, T, Qb=prob.Qb, Qt=prob.Qt, N=prob.N,
                            gravity=prob.gravity, mode=prob.mode, rho_bar=prob.rho_bar,
                            P_zz=P if prob.mode != "full" else None, control=control,
                            lid_load=float(P[-1]), near=near)
    st.vector.update(problem=prob, x=xs)    # the steady state the modes belong to
    return st


# --------------------------------------------------------------------------
# Branch switching and the mirror symmetry
# --------------------------------------------------------------------------
SWITCH_STEPS = (0.1, 1.0)   # steps along an unstable mode (max |d ln T| of the start), tried in turn
SWITCH_ITERATIONS = 60


def is_symmetric_state(prob, x) -> bool:
    """Whether the solution x of a mirror-symmetric problem is its own mirror image
    (deflation norm below ``SAME_STATE_DISTANCE``)."""
    return state_distance(prob, prob.mirror(x), x) < SAME_STATE_DISTANCE


SWITCH_ROUNDS = 2   # states found by switching are followed once more


def explore(gen, entries: list, add, stability, *, policy: NewtonPolicy, info: BranchSearch,
            switch: bool = True) -> list:
    """Test every entry for stability, switch branches from the unstable ones
    (:func:`switch_branches`), test the new ones, and list them all.

    ``entries``: ``[x, result, label]`` lists, extended in place by ``add(x, label)``
    (the caller's acceptance rule); ``stability(x)`` the caller's stability test.
    Returns ``[(Branch, x)]`` in the order of :func:`ordered_branches`.
    """
    stabs = [stability(e[0]) for e in entries]
    follow = 0
    for _ in range(SWITCH_ROUNDS if switch else 0):
        states = [(e[0], e[2], st if i >= follow else None)
                  for i, (e, st) in enumerate(zip(entries, stabs))]
        follow = len(entries)
        for xn, label in switch_branches(gen, states, policy=policy, info=info):
            add(xn, label)
        stabs += [stability(e[0]) for e in entries[len(stabs):]]
        if len(entries) == follow:
            break
    return ordered_branches(gen, entries, stabs)


def ordered_branches(gen, entries: list, stabs: list) -> list:
    """``[(Branch, x)]`` densest first (largest mean nu); the two states of a
    mirror pair (equal mean nu) side by side, the one denser at the bottom
    first, so the order does not hang on rounding; each marked with its symmetry."""
    xs = [e[0] for e in entries]
    sym = gen.symmetric()
    partner = [None] * len(xs)
    if sym:
        for i, x in enumerate(xs):
            xm = gen.mirror(x)
            d = [state_distance(gen, xm, r) for r in xs]
            j = int(np.argmin(d))
            partner[i] = j if d[j] < SAME_STATE_DISTANCE else -1
    bl = [make_branch(e[1], st, e[2]) for e, st in zip(entries, stabs)]
    key = []
    for i, b in enumerate(bl):
        j = partner[i]
        pair = j is not None and j >= 0
        group = max(b.nu_mean, bl[j].nu_mean) if pair else b.nu_mean
        nu = b.result.nu
        # mean nu to 9 digits (under volume control every state has the same one, to
        # rounding), then the pair kept together, the state denser at the bottom first
        key.append((-round(group, 9), min(i, j) if pair else i, 0 if nu[0] >= nu[-1] else 1))
    order = sorted(range(len(bl)), key=lambda i: key[i])
    where = {i: k for k, i in enumerate(order)}
    out = []
    for k, i in enumerate(order):
        b = bl[i]
        b.index = k
        j = partner[i]
        b.symmetry = ("" if j is None else "symmetric" if j == i else
                      "asymmetric (its mirror image was not found)" if j < 0 else
                      f"asymmetric, mirror image of [{where[j]}]")
        out.append((b, xs[i]))
    return out


def breaks_mirror_symmetry(dlnT, dnu, rtol: float = 0.1) -> bool:
    """Whether a mode of a symmetric state is antisymmetric under the mirror
    (its profiles change sign when reversed, to ``rtol`` of their size): the modes
    that break the symmetry.  Not to rounding: under the loaded lid the top wall
    moves and the bottom does not, so the linear problem is a mirror image of
    itself only without the vertical inertia (the bumpy-wall case's unstable
    mode is odd to 2e-6 of its size); 0.1 tells an odd mode from an even one."""
    def odd(a):
        a = np.asarray(a, float)
        scale = float(np.max(np.abs(a)))
        return scale == 0 or float(np.max(np.abs(a + a[::-1]))) <= rtol * scale
    return odd(dlnT) and odd(dnu)


def switch_branches(gen, states: list, *, policy: NewtonPolicy, info: BranchSearch) -> list:
    """New steady states beside the known ones, from their unstable modes and mirror images.

    Parameters
    ----------
    gen : problem
        The problem on the requested grid (the interface of :func:`search_branches`
        plus ``symmetric()``, ``mirror(x)`` and ``perturbed(x, dlnT, dnu)``).
    states : list of (x, label, Stability or None)
        Known solutions of ``gen`` and their stability (from
        :func:`stability_on_grid`: the Stability carries the grid problem, its
        solution and the unstable modes' profiles); None: a state whose modes
        are not followed (again).

    With a mirror-symmetric problem, each unstable mode of a symmetric state
    that breaks the symmetry (:func:`breaks_mirror_symmetry`) is followed both
    ways: Newton, deflated by every known state, from the state moved by
    ``SWITCH_STEPS[0]`` along the mode on its stability grid (by the next step
    where that fails: between bumpy walls the asymmetric states lie far) (branch switching at
    a symmetry-breaking bifurcation reached from the unstable side: the
    unstable manifold leads to the states the symmetric one lost its stability
    to).  The mirror image of every asymmetric state is a state too.
    Symmetric unstable modes, and the modes of a problem without the
    symmetry, are not followed (the deflated search covers those states; a
    step along them costs a failed deflated run of up to
    ``SWITCH_ITERATIONS`` iterations where, as in the uniform problems, no
    other state lies there).

    Returns
    -------
    list of (x, found_by)
        Candidates on the requested grid (the caller applies the acceptance rule).
    """
    found = []
    known = [x for x, _, _ in states]

    def new(x):
        return min((state_distance(gen, x, r) for r in known), default=1.0) >= SAME_STATE_DISTANCE

    for x, label, st in states:
        if st is None:
            continue
        pb, xb = st.vector.get("problem"), st.vector.get("x")
        if pb is None or not gen.symmetric() or not is_symmetric_state(pb, xb):
            continue
        modes = [m for m in st.vector.get("unstable") or [] if breaks_mirror_symmetry(*m[1:])]
        if not modes:
            continue
        defl = _Deflation(pb)
        for r in known:
            defl.add(pb.from_grid(gen, r) if pb is not gen else r)
        for k, (s0, dlnT, dnu) in enumerate(modes):
            mirrored = False
            for sign in (1.0, -1.0):
                if sign < 0 and mirrored:
                    # the symmetric state moved the other way is the mirror image of the
                    # move just followed: its state is the mirror image (listed below)
                    break
                for step in SWITCH_STEPS:       # a longer step where the short one fails
                    x0 = pb.perturbed(xb, sign * step * dlnT, sign * step * dnu)
                    info.deflated_runs += 1
                    info.starts += 1
                    xs, it = _deflated_newton(pb, x0, defl, policy, SWITCH_ITERATIONS)
                    info.newton_iterations += it
                    if xs is not None:
                        break
                if xs is None:
                    continue
                try:
                    xs, it, _ = newton(pb, xs, policy)
                    info.newton_iterations += it
                except ConvergenceError:
                    continue
                if min(defl.distance(xs, r) for r in defl.roots) < 1e-6:
                    continue
                defl.add(xs)
                if not is_symmetric_state(pb, xs):
                    defl.add(pb.mirror(xs))
                    mirrored = True
                try:
                    xf = xs if pb is gen else newton(gen, gen.from_grid(pb, xs), policy)[0]
                except ConvergenceError:
                    continue
                if new(xf):
                    what = f"unstable mode {k + 1} (Re s = {s0.real:.3g})" if len(modes) > 1 else \
                        f"the unstable mode (Re s = {s0.real:.3g})"
                    found.append((xf, f"branch switching along {what} of the state found by {label}"))
                    known.append(xf)
    if gen.symmetric():
        for x, label in [(x, lab) for x, lab, _ in states] + list(found):
            xm = gen.mirror(x)
            if new(xm):
                found.append((xm, f"mirror image of the state found by {label}"))
                known.append(xm)
    return found


def make_branch(result, st: Stability, found_by: str) -> Branch:
    return Branch(S=result.S, N=result.N, S_over_N=result.S_over_N,
                  nu_min=float(np.min(result.nu)), nu_max=float(np.max(result.nu)),
                  T_min=float(np.min(result.T)), T_max=float(np.max(result.T)),
                  stable=st.stable, leading_eigenvalue=st.leading_eigenvalue,
                  leading_mode=st.leading_mode, found_by=found_by, result=result,
                  control=st.control, stability_points=st.points,
                  marginal=getattr(st, "marginal", False),
                  resolution=list(st.resolution), settled=st.settled)


def check_search_args(search: str, control: str):
    if search not in SEARCHES:
        raise InputError(f"branches must be one of auto, all, none; got {search!r}")
    check_control("stability", control)
