"""Pseudo-arclength continuation of steady states in one input, with the
bifurcations located from the eigenvalues along the way.

Nothing here knows the physics: a branch is followed through the discrete
problems ``make(lam)`` (one per value of the input, all with the same
unknowns; :mod:`granmc.flow.discrete`, :mod:`granmc.flow.wall_system`), and
a point's stability comes from the caller's ``stability(prob, x)``.

**Predictor-corrector** (Keller's pseudo-arclength).  The branch is the curve
y(s) = (x(s), lam(s)) with F(x, lam) = 0, s its arclength in the weighted norm
``|dy|^2 = sum w_x dx^2 + dlam^2 / lam_ref^2`` (w_x the problem's deflation
weights: RMS changes of ln T and logit nu, relative change of S).  From a point
y0 with unit tangent t0 the predictor is y0 + ds t0; the corrector is Newton
on the bordered system

    [ J     F_lam ] [dx  ]     [ F                      ]
    [ w t0^T     ] [dlam] = - [ <t0, y - y0>_w - ds    ],

whose matrix stays regular at a fold (where J alone is singular).  F_lam is a
central difference in lam.  The tangent at the new point solves the same
matrix with right-hand side (0, 1), oriented along the old one.  Steps grow by
1.3 after an easy corrector (<= 4 iterations) and halve after a failed one.

**Detection.**  At every point the number of eigenvalues with Re s > 0 is
counted.  Where it changes between two points, the eigenvalue that crossed is
the one of rank k (k = the smaller count, eigenvalues by decreasing real part):
complex: a **Hopf** point; real, with the tangent's lam component changing
sign: a **fold**; real otherwise: a **branch point** (a **pitchfork** where
the state is mirror-symmetric and the mode breaks the symmetry).  A fold with
no change of stability is found from the tangent alone; on an asymmetric branch,
a fold at a symmetric state is the pitchfork it was born at.  Each is located by
bisection in the arclength between the two points, re-solving by the
corrector, until lam is known to ``lam_tol`` (relative).  The value is the
one of the discrete problem on its grid: refine the grid for the continuum's.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..names import GRAVITY_FOLLOW_PARAMETERS
from .solution import state_refusal

#: a state this close to its mirror image (deflation norm) is symmetric
SYMMETRIC_BELOW = 1e-4

__all__ = ["Point", "Bifurcation", "Continuation", "continue_branch", "follow_couette",
           "follow_couette_walls", "PARAMETERS", "WALL_PARAMETERS"]


@dataclass
class Point:
    """One steady state on the branch."""

    lam: float
    x: np.ndarray = field(repr=False)
    unstable: int = 0                 # eigenvalues with Re s > 0
    leading: complex = 0j             # the eigenvalue of largest real part
    eigenvalues: np.ndarray = field(default=None, repr=False)
    tangent: np.ndarray = field(default=None, repr=False)
    symmetric: bool | None = None
    asymmetry: float = float("nan")   # distance to the mirror image (deflation norm)
    summary: dict = field(default_factory=dict)


@dataclass
class Bifurcation:
    """A special point of the branch, located to the stated tolerance."""

    kind: str                   # "fold", "pitchfork", "branch point", "hopf"
    lam: float
    lam_tol: float
    eigenvalue: complex = 0j    # the crossing eigenvalue at the located point
    frequency: float = 0.0      # Im s at a Hopf point
    summary: dict = field(default_factory=dict)
    bracket: tuple = ()


@dataclass
class Continuation:
    """The branch followed by :func:`continue_branch`."""

    parameter: str
    points: list
    bifurcations: list
    steps: int = 0
    rejected: int = 0
    newton_iterations: int = 0
    seconds: float = 0.0
    stopped: str = ""

    @property
    def lam(self) -> np.ndarray:
        return np.array([p.lam for p in self.points])


def _weights(prob, x, lam_ref):
    return np.concatenate([prob.deflation_weights(x), [1.0 / lam_ref ** 2]])


def _F_lam(make, x, lam, dlam):
    Rp, _, _ = make(lam + dlam).residual(x, jac=False)
    Rm, _, _ = make(lam - dlam).residual(x, jac=False)
    return (Rp - Rm) / (2.0 * dlam)


def _bordered(J, Fl, row):
    import scipy.sparse as sp
    return sp.bmat([[J, sp.csc_matrix(Fl.reshape(-1, 1))],
                    [sp.csc_matrix(row[:-1].reshape(1, -1)), sp.csc_matrix([[row[-1]]])]],
                   format="csc")


def _tangent(make, x, lam, t_prev, w, dlam):
    from .newton import solve_linear
    prob = make(lam)
    _, J, _ = prob.residual(x, jac=True)
    Fl = _F_lam(make, x, lam, dlam)
    K = _bordered(J, Fl, w * t_prev)
    rhs = np.zeros(len(x) + 1)
    rhs[-1] = 1.0
    t = solve_linear(K, rhs)
    t /= math.sqrt(float(np.sum(w * t * t)))
    if float(np.sum(w * t * t_prev)) < 0:
        t = -t
    return t


def _correct(make, y0, t0, ds, w, dlam, tol, max_iter=12):
    """Newton on the bordered system from the predictor; (y, iterations) or (None, it)."""
    from .newton import solve_linear
    y = y0 + ds * t0
    n = len(y) - 1
    for it in range(1, max_iter + 1):
        x, lam = y[:n], float(y[-1])
        prob = make(lam)
        if not prob.admissible(x):
            return None, it
        with np.errstate(all="ignore"):
            R, J, se = prob.residual(x, jac=True)
        if not np.all(np.isfinite(R)):
            return None, it
        g = float(np.sum(w * t0 * (y - y0))) - ds
        Fl = _F_lam(make, x, lam, dlam)
        K = _bordered(J, Fl, w * t0)
        try:
            with np.errstate(all="ignore"):
                d = -solve_linear(K, np.concatenate([R, [g]]))
        except Exception:
            return None, it
        if not np.all(np.isfinite(d)):
            return None, it
        big = np.max(np.abs(d[:prob.n]))
        if big > 1.0:                     # a step of e in T: too far, the step is shortened
            return None, it
        y = y + d
        if prob.scaled_norm(R, se) < tol and math.sqrt(float(np.sum(w * d * d))) < 1e-9:
            return y, it
    return None, max_iter


def continue_branch(make, x0, lam0: float, lam_end: float, *, stability, parameter: str = "lam",
                    asymmetry=None, ds0: float | None = None, ds_max: float | None = None,
                    max_steps: int = 400, lam_tol: float = 1e-6, tol: float = 1e-9,
                    lam_bounds: tuple | None = None, summary=None, physical=None) -> Continuation:
    """Follow the steady state x0 of ``make(lam0)`` toward ``lam_end`` (module docstring).

    Parameters
    ----------
    make : callable
        ``make(lam)`` -> the discrete problem at input value lam.
    x0 : ndarray
        A converged solution of ``make(lam0)``.
    lam0, lam_end : float
        Start and end of the input's range (the branch may fold back: the run
        stops when lam leaves [min, max] of the two, or of ``lam_bounds``).
    stability : callable
        ``stability(prob, x)`` -> a Stability (its ``eigenvalues``, largest real
        part first; :mod:`granmc.flow.stability`).
    asymmetry : callable, optional
        ``asymmetry(prob, x)`` -> the distance of the state from its mirror image
        (below ``SYMMETRIC_BELOW`` it is symmetric, and a real crossing there is a
        pitchfork).
    summary : callable, optional
        ``summary(prob, x)`` -> a dict stored with each point (S/N, mean nu, ...).
    physical : callable, optional
        ``physical(prob, x)`` -> why the steady solver would refuse the state ("" if
        it would not: :func:`granmc.flow.solution.state_refusal`).  The run stops at
        the first point refused, which is not listed: a branch is not followed
        into states the solver itself would not return (past the densest packing,
        a temperature at zero).
    """
    if lam_end == lam0:
        raise InputError("the continuation's end value must differ from its start")
    t_start = time.perf_counter()
    lam_ref = abs(lam_end - lam0)
    lo, hi = lam_bounds or (min(lam0, lam_end), max(lam0, lam_end))
    dlam = 1e-7 * max(abs(lam0), abs(lam_end), lam_ref)
    prob0 = make(lam0)
    w = _weights(prob0, x0, lam_ref)
    ds = ds0 if ds0 is not None else 0.02
    ds_max = ds_max if ds_max is not None else 0.1
    t0 = np.zeros(len(x0) + 1)
    t0[-1] = lam_ref if lam_end > lam0 else -lam_ref       # unit in the weighted norm
    t0 = _tangent(make, x0, lam0, t0, w, dlam)
    out = Continuation(parameter=parameter, points=[], bifurcations=[])

    def evaluate(y, t):
        n = len(y) - 1
        prob = make(float(y[-1]))
        return _point(prob, y, t, stability(prob, y[:n]), asymmetry, summary)

    y = np.concatenate([x0, [lam0]])
    out.points.append(evaluate(y, t0))
    while out.steps < max_steps:
        yn, it = _correct(make, y, t0, ds, w, dlam, tol)
        out.newton_iterations += it
        if yn is None:
            out.rejected += 1
            ds *= 0.5
            if ds < 1e-8:
                out.stopped = f"the corrector failed down to a step of {ds:.2g} at {parameter} = {y[-1]:.6g}"
                break
            continue
        out.steps += 1
        why = physical(make(float(yn[-1])), yn[:-1]) if physical is not None else ""
        if why:
            out.stopped = (f"the branch leaves the states the solver accepts beyond {parameter} = "
                           f"{y[-1]:.6g}, the last point listed (at {parameter} = {yn[-1]:.6g}: {why})")
            break
        tn = _tangent(make, yn[:-1], float(yn[-1]), t0, w, dlam)
        pt = evaluate(yn, tn)
        prev = out.points[-1]
        out.points.append(pt)
        _detect(out, prev, pt, make, y, t0, w, dlam, tol, lam_tol, stability, asymmetry, summary)
        y, t0 = yn, tn
        if not (lo - 1e-12 * lam_ref <= y[-1] <= hi + 1e-12 * lam_ref):
            out.stopped = f"{parameter} left [{lo:g}, {hi:g}]"
            break
        ds = min(ds * 1.3, ds_max) if it <= 4 else ds
    else:
        out.stopped = f"max_steps = {max_steps} reached"
    out.seconds = time.perf_counter() - t_start
    return out


def _crossing_value(pt: Point, rank: int) -> complex:
    ev = pt.eigenvalues
    return complex(ev[rank]) if rank < len(ev) else complex(ev[-1])


def _point(prob, y, t, st, asymmetry, summary) -> Point:
    n = len(y) - 1
    ev = np.asarray(st.eigenvalues)
    asym = float("nan") if asymmetry is None else float(asymmetry(prob, y[:n]))
    return Point(lam=float(y[-1]), x=y[:n].copy(), unstable=int(np.sum(ev.real > 0)),
                 leading=complex(ev[0]), eigenvalues=ev, tangent=t,
                 symmetric=None if asymmetry is None else asym < SYMMETRIC_BELOW, asymmetry=asym,
                 summary={} if summary is None else summary(prob, y[:n]))


def _detect(out, a: Point, b: Point, make, y0, t0, w, dlam, tol, lam_tol, stability, asymmetry,
            summary):
    """Bifurcations between consecutive points a and b (module docstring)."""
    fold = a.tangent[-1] * b.tangent[-1] < 0
    if a.unstable == b.unstable and not fold:
        return
    rank = min(a.unstable, b.unstable)
    ca, cb = _crossing_value(a, rank), _crossing_value(b, rank)
    complex_pair = abs(ca.imag) > 1e-9 * max(abs(ca), 1e-300) and abs(cb.imag) > 1e-9 * max(abs(cb), 1e-300)
    if a.unstable != b.unstable:
        kind = "hopf" if complex_pair else ("fold" if fold else
                                             ("pitchfork" if a.symmetric else "branch point"))
        f = (lambda p: _crossing_value(p, rank).real)
    else:
        kind = "fold"
        f = (lambda p: p.tangent[-1])
    # bisection in arclength between a (s = 0) and b (s = ds_ab)
    n = len(y0) - 1
    ds_ab = float(math.sqrt(np.sum(w * (np.concatenate([b.x, [b.lam]]) - y0) ** 2)))
    fa = f(a)
    s_lo, s_hi, best = 0.0, ds_ab, b
    lam_lo, lam_hi = a.lam, b.lam
    for _ in range(60):
        if abs(lam_hi - lam_lo) <= lam_tol * max(abs(lam_lo), abs(lam_hi), 1e-300):
            break
        s_mid = 0.5 * (s_lo + s_hi)
        ym, _ = _correct(make, y0, t0, s_mid, w, dlam, tol)
        if ym is None:
            break
        tm = _tangent(make, ym[:n], float(ym[-1]), t0, w, dlam)
        prob = make(float(ym[-1]))
        pm = _point(prob, ym, tm, stability(prob, ym[:n]), asymmetry, summary)
        if np.sign(f(pm)) == np.sign(fa):
            s_lo, lam_lo = s_mid, pm.lam
        else:
            s_hi, lam_hi, best = s_mid, pm.lam, pm
    cv = _crossing_value(best, rank)
    if kind == "fold" and best.asymmetry < 0.1 * max(a.asymmetry, b.asymmetry):
        # an asymmetric branch turning at a symmetric state: the pitchfork, seen from
        # the branch born there (its Q goes as Q_c + c a^2 in the asymmetry a)
        kind = "pitchfork"
    out.bifurcations.append(Bifurcation(
        kind=kind, lam=0.5 * (lam_lo + lam_hi), lam_tol=abs(lam_hi - lam_lo) / 2, eigenvalue=cv,
        frequency=abs(cv.imag) if kind == "hopf" else 0.0, summary=best.summary,
        bracket=(a.lam, b.lam)))


#: inputs of the plane-Couette problem a branch can be followed in
PARAMETERS = ("Q", "N", "U", "L")


def follow_couette(closure, *, L: float, U: float, Q: float, N: float, parameter: str, to: float,
                   start=None, control: str = "lid", points: int = 61, **kw) -> Continuation:
    """Follow a steady state of the gravity-free plate problem of
    :func:`~granmc.flow.couette_plates.solve_couette` in one input.

    Parameters
    ----------
    parameter : {"Q", "N", "U", "L"}
        The input that varies, from its value in (L, U, Q, N) to ``to``.
    start : CouetteResult, optional
        The steady state to start from (interpolated onto ``points``); default:
        the solver's returned state at the start values.
    control : {"lid", "volume", "reservoir"}
        The stability test's control along the branch.
    points : int
        Grid of the continuation and of its eigenproblems (the located values are
        this grid's: a second-order error, see docs/couette.md).
    kw
        Passed to :func:`continue_branch` (``max_steps``, ``lam_tol``, ``ds_max``, ...).
    """
    from . import branches as br
    from .couette_plates import solve_couette
    from .discrete import CouetteSystem
    if parameter not in PARAMETERS:
        raise InputError(f"parameter must be one of {', '.join(PARAMETERS)}, got {parameter!r}")
    base = dict(L=float(L), U=float(U), Q=float(Q), N=float(N))
    lam0 = base[parameter]
    if parameter in ("N", "L") and not to > 0:
        raise InputError(f"to must be > 0 for {parameter}, got {to!r}")

    def make(lam, n=points):
        d = dict(base, **{parameter: lam})
        return CouetteSystem(closure, gap=d["L"], n=n, z0=-0.5 * d["L"], dU=2.0 * abs(d["U"]),
                             Qb=d["Q"], Qt=d["Q"], N=d["N"])
    r = start if start is not None else solve_couette(closure, stability=control, **base)
    return _follow_plates(make, lam0, to, r, parameter=parameter, control=control,
                          u0=lambda prob: -0.5 * prob.dU,
                          asymmetry=lambda prob, x: br.state_distance(prob, prob.mirror(x), x), **kw)


def _follow_plates(make, lam0, to, r, *, parameter, control, u0, asymmetry=None, **kw) -> Continuation:
    """The continuation of a plate problem (``make(lam, n)`` its discrete system)
    from the steady state ``r`` (interpolated onto ``make(lam0)``'s grid);
    ``u0(prob)`` the bottom plate's speed."""
    from . import branches as br
    from .newton import NewtonPolicy, newton
    policy = NewtonPolicy()
    big = make(lam0, len(r.z))
    p0 = make(lam0)
    x0, _, _ = newton(p0, p0.interpolate(big, br._general_x(big, r.T, r.nu, abs(r.S))), policy)

    def stability(prob, x):
        return br.stability_on_grid(prob, x, control=control, policy=policy, points=prob.n, u0=u0(prob),
                                    settle=False)

    def summary(prob, x):
        f = prob.fields(x)
        return dict(S_over_N=float(f["S"]) / prob.N, nu_mean=float(np.dot(prob.quad_w, f["nu"]) / prob.gap),
                    nu_bottom=float(f["nu"][0]), nu_top=float(f["nu"][-1]))

    return continue_branch(make, x0, lam0, float(to), stability=stability, parameter=parameter,
                           asymmetry=asymmetry, summary=summary,
                           physical=lambda prob, x: state_refusal(prob, x, policy), **kw)


#: inputs of the plate problem under gravity a branch can be followed in
GRAVITY_PARAMETERS = GRAVITY_FOLLOW_PARAMETERS


def follow_couette_gravity(closure, *, L: float, U: float, N: float, G: float, Q_bottom: float,
                           Q_top: float, density: str = "mean", rho_bar: float | None = None,
                           parameter: str, to: float, start=None, control: str = "lid",
                           points: int = 61, **kw) -> Continuation:
    """As :func:`follow_couette`, under gravity: the problem of
    :func:`~granmc.flow.couette_plates.solve_couette_gravity` (eqs 50-56; u = 0
    at the bottom plate, N = P_zz there), followed in ``parameter``: G, N, U, L,
    Q_bottom or Q_top.  Gravity breaks the mirror symmetry, so no crossing is a
    pitchfork; folds and Hopf points are located as without gravity.  With
    ``density="mean"`` the pressure at the top plate, N - rho_bar G L, must stay
    positive along the way: the run stops where a step cannot be solved."""
    from .couette_plates import solve_couette_gravity
    from .discrete import CouetteSystem
    if parameter not in GRAVITY_PARAMETERS:
        raise InputError(f"parameter must be one of {', '.join(GRAVITY_PARAMETERS)}, got {parameter!r}")
    base = dict(L=float(L), U=float(U), N=float(N), G=float(G), Q_bottom=float(Q_bottom),
                Q_top=float(Q_top))
    lam0 = base[parameter]
    if parameter in ("N", "L") and not to > 0:
        raise InputError(f"to must be > 0 for {parameter}, got {to!r}")
    if parameter == "G" and not to >= 0:
        raise InputError(f"to must be >= 0 for G, got {to!r}")

    def make(lam, n=points):
        d = dict(base, **{parameter: lam})
        return CouetteSystem(closure, gap=d["L"], n=n, z0=0.0, dU=abs(d["U"]), Qb=d["Q_bottom"],
                             Qt=d["Q_top"], N=d["N"], gravity=d["G"], mode=density, rho_bar=rho_bar)
    r = start if start is not None else solve_couette_gravity(
        closure, density=density, rho_bar=rho_bar, stability=control, **base)
    return _follow_plates(make, lam0, to, r, parameter=parameter, control=control, u0=lambda prob: 0.0, **kw)


#: inputs of the problem between wall models a branch can be followed in
WALL_PARAMETERS = ("N", "nu_mean", "U", "L")


def follow_couette_walls(closure, *, L: float, U: float, bottom, top, parameter: str, to: float,
                         N: float | None = None, nu_mean: float | None = None, start=None,
                         control: str | None = None, points: int = 61, **kw) -> Continuation:
    """As :func:`follow_couette`, between wall models (no gravity): the problem of
    :func:`~granmc.flow.couette_walls.solve_couette_walls` under its load (N) or
    its mass (``nu_mean``), followed in ``parameter`` (N with N given, nu_mean with
    nu_mean given, U or L).  ``control``: default the lid with N, the closed cell
    with nu_mean."""
    from . import branches as br
    from .couette_walls import solve_couette_walls, wall_stability
    from .newton import NewtonPolicy, newton
    from .wall_system import WallCouetteSystem
    if parameter not in WALL_PARAMETERS:
        raise InputError(f"parameter must be one of {', '.join(WALL_PARAMETERS)}, got {parameter!r}")
    if (N is None) == (nu_mean is None):
        raise InputError("give exactly one of N and nu_mean")
    if parameter in ("N", "nu_mean") and (N if parameter == "N" else nu_mean) is None:
        raise InputError(f"{parameter} is followed only where it is given")
    control = control or ("volume" if nu_mean is not None else "lid")
    base = dict(L=float(L), U=float(U), N=N, nu_mean=nu_mean)
    lam0 = float(base[parameter])

    def make(lam, n=points):
        d = dict(base, **{parameter: lam})
        return WallCouetteSystem(closure, gap=d["L"], n=n, U=d["U"], bottom=bottom, top=top,
                                 N=d["N"], nu_mean=d["nu_mean"])
    policy = NewtonPolicy()
    r = start if start is not None else solve_couette_walls(
        closure, L=L, U=U, bottom=bottom, top=top, N=N, nu_mean=nu_mean, branches="auto",
        stability=control)
    big = make(lam0, len(r.z))
    xb = np.concatenate([np.log(r.T), br._logit(r.nu, big.nu_max), [abs(r.S)],
                         [r.walls["bottom"]["slip"], r.walls["top"]["slip"]]]
                        + ([[math.log(r.N)]] if nu_mean is not None else []))
    p0 = make(lam0)
    x0, _, _ = newton(p0, p0.from_grid(big, xb), policy)

    def stability(prob, x):
        return wall_stability(prob, x, control=control, policy=policy, points=prob.n, settle=False)

    def summary(prob, x):
        f = prob.fields(x)
        return dict(S_over_N=float(f["S"]) / prob.N_of(x),
                    nu_mean=float(np.dot(prob.quad_w, f["nu"]) / prob.gap),
                    nu_bottom=float(f["nu"][0]), nu_top=float(f["nu"][-1]), N=prob.N_of(x))

    return continue_branch(make, x0, lam0, float(to), stability=stability, parameter=parameter,
                           asymmetry=lambda prob, x: br.state_distance(prob, prob.mirror(x), x),
                           summary=summary, physical=lambda prob, x: state_refusal(prob, x, policy),
                           **kw)
