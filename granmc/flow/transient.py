"""Time-dependent plane-Couette flow: the balance laws integrated in time.

The semi-discrete system ``M(X) dX/dt = F(X)`` of
:class:`~granmc.flow.stability.TimeDependentCouette` (mass (26), momentum
(27) and fluctuation energy (31) on the steady solver's grid, under a vertical
control and between any wall models) is integrated by the variable-step,
second-order backward differentiation formula (BDF2), which is A- and
L-stable: the stiff conduction and acoustic modes are damped in one step
however long it is.  With step h and ratio w = h / h_prev,

    M(X) (X - a1 X_n + a2 X_{n-1}) = beta F(X),
    a1 = (1 + w)^2 / (1 + 2 w),  a2 = w^2 / (1 + 2 w),  beta = h (1 + w) / (1 + 2 w),

solved by Newton's method with the matrix ``M(X) - beta dF/dX`` (the coloured
finite-difference Jacobian of the stability test, kept for up to
``JACOBIAN_REUSE`` steps; the change of M with X and of the Jacobian along
the way are left out of the matrix, so the iteration converges linearly, and
is iterated to a thousandth of the tolerance).  The first step is backward Euler.  The constraint rows of
the reservoir control (zero rows of M) are solved exactly at every step
(an index-1 differential-algebraic system).

Local error: the corrector minus the quadratic extrapolation through the last
three points, times 2/11 (the constant-step ratio of BDF2's error constant
2/9 to the extrapolation's 1 plus 2/9); a step is accepted when its weighted
max norm ``|err| / (atol scale + rtol |X|)`` is at most 1 (the scales are
those of the Jacobian: nu, the wall speed, sqrt T, T), and the next step is
``h (0.9 / err)^(1/3)``, within a factor 0.2 to 4.

A steady state of the steady solver, given on its grid, is an exact
equilibrium of the system (``F = 0`` to rounding), so a perturbation's
evolution is integrated without drift of the base state.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import ConvergenceError, InputError

__all__ = ["Transient", "integrate_couette", "along_mode", "uniform_start", "ERROR_RATIO"]

#: steps a Jacobian serves before it is recomputed (sooner when Newton slows down)
JACOBIAN_REUSE = 8

#: BDF2's local error per (corrector - quadratic predictor) at constant steps: (2/9)/(1 + 2/9)
ERROR_RATIO = 2.0 / 11.0


@dataclass
class Transient:
    """The outcome of :func:`integrate_couette`.

    Attributes
    ----------
    t : ndarray
        Times of the stored states (every accepted step, or every ``store``-th).
    X : ndarray
        States at those times, one row each (``system.unpack`` splits a row).
    steady : bool
        The run stopped because the state had stopped changing (``steady_rate``).
    rate : float
        The last step's largest scaled rate of change, ``max |dX/dt| / scale``.
    steps, rejected, newton_iterations, jacobians : int
        Accepted and rejected steps, Newton iterations, Jacobian evaluations.
    seconds : float
        Wall time.
    """

    t: np.ndarray
    X: np.ndarray
    system: object = field(repr=False)
    steady: bool = False
    rate: float = float("nan")
    steps: int = 0
    rejected: int = 0
    newton_iterations: int = 0
    jacobians: int = 0
    seconds: float = 0.0

    def fields(self, k: int = -1) -> dict:
        """``nu, u, w, T`` (vertex profiles; w at the faces) of stored state k."""
        nu, u, w, T = self.system.unpack(self.X[k])
        return dict(nu=nu, u=u, w=w, T=T, t=float(self.t[k]))


def _newton_step(sys_, X, base, beta, tol_w, jac, max_iter):
    """Solve M(X) (X - base) = beta F(X); returns (X, iterations) or (None, it)."""
    import scipy.sparse as sps
    from scipy.sparse.linalg import splu
    m = sys_.mass_diagonal(X)
    K = (sps.diags(m) - beta * jac).tocsc()
    try:
        lu = splu(K)
    except RuntimeError:      # singular: the step is rejected and shortened
        return None, 0
    for it in range(1, max_iter + 1):
        m = sys_.mass_diagonal(X)
        G = m * (X - base) - beta * sys_.rhs(X)
        dX = -lu.solve(G)
        if not np.all(np.isfinite(dX)):
            return None, it
        X = X + dX
        nu, _, _, T = sys_.unpack(X)
        if np.any(T <= 0) or np.any(nu <= 0):
            return None, it
        if np.max(np.abs(dX) / tol_w(X)) < 1e-3:
            return X, it
    return None, max_iter


def integrate_couette(system, X0, t_end: float, *, rtol: float = 1e-6, atol: float = 1e-9,
              dt0: float | None = None, max_steps: int = 200_000, steady_rate: float | None = None,
              store: int = 1, newton_iter: int = 12, dt_max: float | None = None) -> Transient:
    """Integrate ``M(X) dX/dt = F(X)`` from X0 over [0, t_end] (module docstring).

    Parameters
    ----------
    system : TimeDependentCouette
        The semi-discrete system (its control and wall models included).
    X0 : ndarray
        Initial state (``system.pack(nu, u, T)``); with the reservoir control
        its nu is made consistent with the held pressure by the first step.
    t_end : float
        Final time (reduced units, sigma / sqrt(T) scale).
    rtol, atol : float
        Local error tolerances, relative to ``|X|`` and to the unknowns' scales.
    dt0 : float, optional
        First step (default 1e-6 of the shortest conduction time h^2 rho / kappa, at least 1e-12 t_end).
    steady_rate : float, optional
        Stop early once ``max |dX/dt| / scale`` falls below this (a steady state).
    store : int
        Keep every ``store``-th accepted state (and the last).
    dt_max : float, optional
        Longest step (default t_end / 10).

    Returns
    -------
    Transient

    Raises
    ------
    InputError
        A tolerance or time that is not positive.
    ConvergenceError
        The step fell below 1e-14 t_end (reason ``"step_underflow"``) or
        ``max_steps`` were taken (``"max_steps"``).
    """
    for name, v in (("t_end", t_end), ("rtol", rtol), ("atol", atol)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive number, got {v!r}")
    t0 = time.perf_counter()
    X = np.array(X0, float)
    sc0 = system.scales(X)

    def tol_w(Y):
        return atol * sc0 + rtol * np.abs(Y)

    if dt0 is None:
        dt0 = max(1e-12 * t_end, 1e-6 * _conduction_time(system, X))
    dt_max = t_end / 10.0 if dt_max is None else dt_max
    h = min(dt0, t_end)
    ts, Xs = [0.0], [X.copy()]
    t, Xprev, hprev, Xpp, hp2 = 0.0, None, None, None, None
    jac, age = None, 0
    out = Transient(t=np.array([]), X=np.array([]), system=system)
    k = 0
    while t < t_end * (1 - 1e-12):
        if out.steps >= max_steps:
            raise ConvergenceError(f"the time integration took {max_steps} steps without "
                                   f"reaching t = {t_end:g} (at t = {t:.4g})", "max_steps")
        h = min(h, t_end - t, dt_max)
        if h < 1e-14 * t_end:
            raise ConvergenceError(f"the time step fell to {h:.3g} at t = {t:.4g}: the "
                                   "integration cannot proceed (a state leaving the closure's "
                                   "range, or a singular system)", "step_underflow")
        if jac is None or age >= JACOBIAN_REUSE:
            jac, age = system.jacobian(X, sparse=True), 0
            out.jacobians += 1
        age += 1
        if Xprev is None:           # backward Euler, and the error from the Euler predictor
            base, beta, pred = X, h, X
        else:
            w = h / hprev
            a1, a2 = (1 + w) ** 2 / (1 + 2 * w), w * w / (1 + 2 * w)
            base, beta = a1 * X - a2 * Xprev, h * (1 + w) / (1 + 2 * w)
            pred = X + w * (X - Xprev)          # linear; quadratic when three points exist
            if Xpp is not None:
                # quadratic extrapolation through (t-hp2-hprev, Xpp), (t-hprev, Xprev), (t, X)
                tt = np.array([-(hprev + hp2), -hprev, 0.0])
                L = [np.prod([(h - tt[j]) / (tt[i] - tt[j]) for j in range(3) if j != i])
                     for i in range(3)]
                pred = L[0] * Xpp + L[1] * Xprev + L[2] * X
        Xn, it = _newton_step(system, pred.copy(), base, beta, tol_w, jac, newton_iter)
        out.newton_iterations += it
        if Xn is None and age > 1:      # an old Jacobian: refresh it before shortening the step
            jac, age = None, 0
            continue
        if Xn is None:
            out.rejected += 1
            h *= 0.25
            continue
        if it > 4:
            age = JACOBIAN_REUSE         # slow convergence: a fresh Jacobian next step
        # the second step has only the linear predictor, whose error is ~ as large as
        # the corrector's own: half the difference (the first, backward Euler, is kept)
        ratio = ERROR_RATIO if Xprev is not None and Xpp is not None else 0.5
        err = float(np.max(np.abs(Xn - pred) * ratio / tol_w(Xn)))
        if err > 1.0 and Xprev is not None:
            out.rejected += 1
            h *= max(0.2, 0.9 * err ** (-1.0 / 3.0))
            continue
        # accepted
        rate = float(np.max(np.abs(Xn - X) / h / sc0))
        Xpp, hp2 = Xprev, hprev
        Xprev, hprev, X, t = X, h, Xn, t + h
        out.steps += 1
        out.rate = rate
        k += 1
        if k % store == 0:
            ts.append(t)
            Xs.append(X.copy())
        if steady_rate is not None and out.steps > 2 and rate < steady_rate:
            out.steady = True
            break
        h *= min(4.0, max(0.2, 0.9 * max(err, 1e-12) ** (-1.0 / 3.0)))
    if ts[-1] != t:
        ts.append(t)
        Xs.append(X.copy())
    out.t, out.X = np.array(ts), np.array(Xs)
    out.seconds = time.perf_counter() - t0
    return out


def _conduction_time(system, X) -> float:
    """h^2 rho / kappa at the slowest-conducting vertex: the shortest diffusive time."""
    from .closures import RHO_P
    nu, _, _, T = system.unpack(X)
    kap = system.closure.conductivity(nu, T)
    return float(np.min(system.h ** 2 * RHO_P * nu / np.maximum(kap, 1e-300)))


def along_mode(stability, amplitude: float, mode: int = 0):
    """The steady state of ``stability`` moved along an eigenvector: X + a Re(v),
    v scaled so that ``max |dT/T|`` = ``amplitude`` (sign included).

    ``mode`` 0 is the leading eigenvector (``stability.vector["v"]``); k >= 1 the
    k-th unstable mode kept for branch switching (dense path: recomputed).
    """
    sys_, X, v = stability.vector["system"], stability.vector["X"], stability.vector["v"]
    if mode:
        from .stability import _eigvec
        A, m = sys_.jacobian(X, sparse=True), sys_.mass_diagonal(X)
        s_k = stability.vector["unstable"][mode][0]
        v = _eigvec(A, m, s_k, abs(s_k))
    T = X[sys_.blocks["T"]]
    k = int(np.argmax(np.abs(v[sys_.blocks["T"]] / T)))
    vr = np.real(v * np.conj(v[sys_.blocks["T"]][k]) / abs(v[sys_.blocks["T"]][k]))
    return X + amplitude * vr / float(np.max(np.abs(vr[sys_.blocks["T"]] / T)))


def uniform_start(system, nu: float, T: float):
    """A shear cell at rest in its bulk: uniform nu and T, u = 0 inside (the walls
    at their speeds), w = 0 -- the start-up of a cell whose walls set off at t = 0."""
    n = system.n
    u = np.zeros(n)
    u[0], u[-1] = system.ub, system.ut
    return system.pack(np.full(n, float(nu)), u, np.full(n, float(T)))
