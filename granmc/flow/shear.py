"""Finite-difference solver for plane Couette flow of a granular material (section 7).

The solver knows the balance laws only:

* momentum (43), (50):  ``mu u' = S`` (S = -P_xz, constant),
* momentum (44):        ``P_zz' = -rho G`` (gravity-free: P_zz = N, eq 59;
  mean density: P_zz = N - rho_bar G z, eq 51; full: rho = rho_p nu(z)),
* energy (45), (52):    ``(kappa T')' + S u' - gamma = 0``,

with the coefficients supplied by a closure object (:mod:`granmc.flow.closures`).
Unknowns are ``y = ln T`` on a uniform vertex grid (so an iterate can never
have T <= 0: only the positive-temperature branch is representable), the shear
stress S (an eigen-parameter fixed by the velocity boundary condition) and, for
the full variable-density problem, the pressure P_zz(z).  ``u`` is eliminated
with ``u' = S/mu`` and recovered by the trapezoidal rule.

Discretisation (second order): conservative fluxes
``F_{i+1/2} = (kappa T')_{i+1/2} = k_hat (P_i + P_{i+1}) (w_{i+1} - w_i)/h`` with
``w = T^{1/2}`` (using kappa = k_hat P T^{-1/2}, the closures' shared structure), half cells at the
walls carrying the prescribed energy fluxes, trapezoidal rule for
``U = int S/mu dz``, trapezoidal rule for ``P' = -rho G``.  Newton iteration
with a sparse Jacobian (``scipy.sparse`` + SuperLU), backtracking on the
residual norm, an iteration cap, and continuation in the boundary fluxes when
Newton from the lumped start fails.  Failure raises :class:`ConvergenceError`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, asdict

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from .closures import RHO_P, Closure, ClosureScaling, nu_from_phi, dphi_dnu, MCClosure
from ..errors import ConvergenceError, InputError
from ..theory.state import check_int, check_real

__all__ = ["ConvergenceError", "ShearResult", "solve_couette", "solve_couette_gravity",
           "lambda_parameter", "plot_profiles"]


@dataclass
class ShearResult:
    """Solution of the plane shear flow.

    Attributes
    ----------
    S, N, S_over_N : float
        Shear stress S = -P_xz (50), normal stress N (pressure at the bottom
        plate with gravity), their ratio.
    lam : float
        lambda of (61), generalised to any closure:
        ``lambda = L^2 [ (S/N)^2/mu_hat - g_hat ] / (2 k_hat)``, evaluated with N.
    z, u, T, nu, q_z : ndarray
        Grid and profiles; q_z = -kappa T' (48) by second-order differences.
    P_zz : ndarray
        Normal stress profile.
    converged : bool
    iterations : int
        Newton iterations (summed over continuation steps).
    residual : float
        Final max-norm of the scaled residual.
    rho_bar : float or None
        Mean density (gravity cases: the input for "mean", computed for "full").
    stderr : dict
        With an MC closure: "S_over_N", "S", "lambda", "T", "u", "nu" standard
        errors propagated from the coefficient standard errors.
    """

    S: float
    N: float
    S_over_N: float
    lam: float
    z: np.ndarray
    u: np.ndarray
    T: np.ndarray
    nu: np.ndarray
    q_z: np.ndarray
    P_zz: np.ndarray
    converged: bool
    iterations: int
    residual: float
    rho_bar: float | None = None
    gravity: float = 0.0
    density: str | None = None
    closure: str = ""
    seconds: float = 0.0
    stderr: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {"S": self.S, "N": self.N, "S_over_N": self.S_over_N, "lambda": self.lam,
             "z": self.z, "u": self.u, "T": self.T, "nu": self.nu, "q_z": self.q_z,
             "converged": self.converged, "iterations": self.iterations,
             "residual": self.residual, "closure": self.closure}
        if self.gravity:
            d.update(G=self.gravity, density=self.density, rho_bar=self.rho_bar, P_zz=self.P_zz)
        if self.stderr:
            d["S_over_N_stderr"] = self.stderr.get("S_over_N")
            d["stderr"] = {k: v for k, v in self.stderr.items() if k != "S_over_N"}
        return d


def lambda_parameter(sc: ClosureScaling, S_over_N: float, L: float) -> float:
    """lambda of (61) for a closure with constants ``sc``:
    ``L^2 [ (S/N)^2 / mu_hat - g_hat ] / (2 k_hat)``.  For (40)-(42) this is
    ``(L/sigma)^2 [5 pi/(2 (2+alpha)) (S/N)^2 - 3 (1-e)]``."""
    return L * L * (S_over_N ** 2 / sc.mu_hat - sc.g_hat) / (2.0 * sc.k_hat)


# --------------------------------------------------------------------------
# core
# --------------------------------------------------------------------------

class _Problem:
    """Discrete system on z in [z0, z0 + L] with n vertices."""

    def __init__(self, sc: ClosureScaling, L, n, z0, dU, Qb, Qt, N, G, mode, rho_bar):
        self.sc, self.L, self.n = sc, L, n
        self.z = z0 + np.linspace(0.0, L, n)
        self.h = L / (n - 1)
        self.dU, self.Qb, self.Qt, self.N, self.G = dU, Qb, Qt, N, G
        self.mode = mode   # "none" | "mean" | "full"
        w = np.full(n, self.h)
        w[0] = w[-1] = 0.5 * self.h
        self.w = w
        if mode == "none":
            self.Pfix = np.full(n, N)
        elif mode == "mean":
            self.Pfix = N - rho_bar * G * (self.z - z0)
        else:
            self.Pfix = None
        self.nunk = n + 1 if mode != "full" else 2 * n + 1

    # unknown vector: [y (n), S] or [y (n), P (n), S]
    def split(self, x):
        n = self.n
        y = x[:n]
        if self.mode == "full":
            return y, x[n:2 * n], x[-1]
        return y, self.Pfix, x[-1]

    def nu_of(self, P, T):
        return nu_from_phi(P / (self.sc.a_p * T))

    def residual(self, x, jac=False):
        sc, n, h = self.sc, self.n, self.h
        y, P, S = self.split(x)
        T = np.exp(y)
        rT = np.exp(-0.5 * y)
        kap = sc.k_hat * P * rT
        mu = sc.mu_hat * P * rT
        gam = sc.g_hat * P / rT
        prod = S * S / mu
        # kappa T' = 2 k_hat P w' with w = T^{1/2} (shared structure); at half points
        w = 1.0 / rT
        Kp = sc.k_hat * (P[:-1] + P[1:])
        dw = w[1:] - w[:-1]
        F = Kp * dw / h                           # F_{i+1/2} = (kappa T')_{i+1/2}
        div = np.empty(n)
        div[1:-1] = (F[1:] - F[:-1]) / h
        div[0] = (F[0] - self.Qb) / (0.5 * h)       # kappa T'(z0) = -q_z(z0) = Q_bottom
        div[-1] = (-self.Qt - F[-1]) / (0.5 * h)    # kappa T'(z1) = -q_z(z1) = -Q_top
        scale_e = np.maximum(np.abs(prod) + np.abs(gam), 1e-300)
        Re = (div + prod - gam)
        Ru = np.dot(self.w, S / mu) - self.dU
        parts = [Re]
        if self.mode == "full":
            nu = self.nu_of(P, T)
            rho = RHO_P * nu
            Rp = np.empty(n)
            Rp[0] = P[0] - self.N
            Rp[1:] = P[1:] - P[:-1] + 0.5 * h * self.G * (rho[1:] + rho[:-1])
            parts.append(Rp)
        parts.append([Ru])
        R = np.concatenate(parts)
        if not jac:
            return R, None, scale_e
        # ---- Jacobian ----
        rows, cols, vals = [], [], []

        def add(r, c, v):
            rows.append(r); cols.append(c); vals.append(v)

        i = np.arange(n - 1)
        # dF_{i+1/2}/dy_i and /dy_{i+1}
        dF_dyl = -0.5 * Kp * w[:-1] / h
        dF_dyr = 0.5 * Kp * w[1:] / h
        cdiv = np.full(n, 1.0 / h)
        cdiv[0] = cdiv[-1] = 2.0 / h
        # Re_i gets +F_{i+1/2} (i = 0..n-2) and -F_{i-1/2} (i = 1..n-1)
        add(i, i, cdiv[:-1] * dF_dyl)
        add(i, i + 1, cdiv[:-1] * dF_dyr)
        add(i + 1, i, -cdiv[1:] * dF_dyl)
        add(i + 1, i + 1, -cdiv[1:] * dF_dyr)
        ii = np.arange(n)
        add(ii, ii, 0.5 * prod - 0.5 * gam)
        iS = self.nunk - 1
        add(ii, np.full(n, iS), 2.0 * S / mu)
        add(np.full(n, iS), ii, self.w * 0.5 * S / mu)
        add(np.array([iS]), np.array([iS]), np.array([np.dot(self.w, 1.0 / mu)]))
        if self.mode == "full":
            jP = n + ii
            # d kappa/dP = kappa/P etc.
            dF_dPl = sc.k_hat * dw / h
            dF_dPr = dF_dPl
            add(i, n + i, cdiv[:-1] * dF_dPl)
            add(i, n + i + 1, cdiv[:-1] * dF_dPr)
            add(i + 1, n + i, -cdiv[1:] * dF_dPl)
            add(i + 1, n + i + 1, -cdiv[1:] * dF_dPr)
            add(ii, jP, (-prod - gam) / P)
            add(np.full(n, iS), jP, -self.w * S / (mu * P))
            # pressure rows
            dphi = dphi_dnu(nu)
            dnu_dP = 1.0 / (sc.a_p * T * dphi)
            dnu_dy = -P / (sc.a_p * T * dphi)
            r0 = n
            add(np.array([r0]), np.array([n]), np.array([1.0]))
            k = np.arange(1, n)
            c = 0.5 * h * self.G * RHO_P
            add(r0 + k, n + k, 1.0 + c * dnu_dP[1:])
            add(r0 + k, n + k - 1, -1.0 + c * dnu_dP[:-1])
            add(r0 + k, k, c * dnu_dy[1:])
            add(r0 + k, k - 1, c * dnu_dy[:-1])
        J = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.nunk, self.nunk))
        return R, J, scale_e

    def scaled_norm(self, R, scale_e):
        n = self.n
        re = np.max(np.abs(R[:n]) / scale_e)
        ru = abs(R[-1]) / max(abs(self.dU), self.L * 1e-300, 1e-300) if self.dU else abs(R[-1])
        out = max(re, ru)
        if self.mode == "full":
            out = max(out, np.max(np.abs(R[n:2 * n])) / self.N)
        return float(out)


def _newton(prob: _Problem, x0, *, tol, max_iter):
    x = x0.copy()
    R, J, se = prob.residual(x, jac=True)
    res = prob.scaled_norm(R, se)
    it = 0
    for it in range(1, max_iter + 1):
        try:
            with np.errstate(all="ignore"):
                dx = -spsolve(J, R)
        except Exception as exc:  # singular factorisation
            raise ConvergenceError(f"singular Jacobian at iteration {it}: {exc}", "singular") from None
        if not np.all(np.isfinite(dx)):
            raise ConvergenceError(f"singular Jacobian at iteration {it}", "singular")
        # limit the log-temperature step (factor e^3 per iteration)
        n = prob.n
        big = np.max(np.abs(dx[:n]))
        t = min(1.0, 3.0 / big) if big > 0 else 1.0
        f0 = np.linalg.norm(R / np.concatenate([se, np.ones(len(R) - n)]))
        accepted = False
        for _ in range(30):
            xt = x + t * dx
            if prob.mode == "full" and np.any(xt[n:2 * n] <= 0):
                t *= 0.5
                continue
            try:
                with np.errstate(all="ignore"):
                    Rt, _, set_ = prob.residual(xt, jac=False)
            except ValueError:
                t *= 0.5
                continue
            if not np.all(np.isfinite(Rt)):
                t *= 0.5
                continue
            ft = np.linalg.norm(Rt / np.concatenate([set_, np.ones(len(Rt) - n)]))
            if ft <= (1.0 - 1e-4 * t) * f0 or prob.scaled_norm(Rt, set_) < 1e-11:
                accepted = True
                break
            t *= 0.5
        if not accepted:
            if res < 1e-9:      # already converged to round-off
                return x, it - 1, res
            raise ConvergenceError("Newton line search failed (no descent)", "no_descent",
                                   iterations=it)
        Rt, Jt, set_ = prob.residual(xt, jac=True)
        step = t * dx
        x, R, J, se = xt, Rt, Jt, set_
        res = prob.scaled_norm(R, se)
        S = x[-1]
        small = (np.max(np.abs(step[:n])) < tol and abs(step[-1]) <= tol * max(abs(S), 1e-300)
                 and (prob.mode != "full" or np.max(np.abs(step[n:2 * n])) < tol * prob.N))
        if (small and res < 1e-8) or res < 1e-13:
            return x, it, res
    raise ConvergenceError(f"Newton did not converge in {max_iter} iterations "
                           f"(scaled residual {res:.3g})", "max_iter", iterations=it, residual=res)


def _lumped_start(prob: _Problem, Qb, Qt):
    """Uniform-T start from the global balances (lumped model).

    With mean pressure Pm: S = dU mu_hat Pm/(w L) and S dU = Qb + Qt + L g_hat Pm w
    give L g_hat Pm w^2 + (Qb+Qt) w - dU^2 mu_hat Pm / L = 0.
    """
    sc, L = prob.sc, prob.L
    Pm = float(np.mean(prob.Pfix)) if prob.Pfix is not None else 0.75 * prob.N
    a = L * sc.g_hat * Pm
    b = Qb + Qt
    c = -prob.dU ** 2 * sc.mu_hat * Pm / L
    if a > 0:
        disc = b * b - 4 * a * c
        w = (-b + math.sqrt(max(disc, 0.0))) / (2 * a) if disc > 0 else -b / (2 * a)
        if not w > 0:  # fluxes remove more than shear can supply: guess a small T
            w = math.sqrt(max(-c, 1e-30) / a) if c < 0 else math.sqrt(max(-b, 1e-30) / a)
    else:
        w = -c / b if b > 0 else max(abs(prob.dU) / L, 1e-3)
    w = max(w, 1e-12)
    S = prob.dU * sc.mu_hat * Pm / (w * L)
    return w, S


_COARSE = 101   # grid of the continuation in G when more points are asked for


def _run(sc: ClosureScaling, *, L, n, z0, dU, Qb, Qt, N, G, mode, rho_bar, tol, max_iter,
         x0=None):
    """Solve one problem; with gravity, by continuation in G from the gravity-free
    solution (the T > 0 branch connected to it).

    Grid sequencing: for n > _COARSE the continuation runs on _COARSE points and
    its solution, interpolated, starts a single Newton solve on the fine grid
    (one continuation step costs ~n; the fine solve then needs a few iterations).
    If that fails, the continuation is redone on the fine grid.
    """
    if G == 0.0:
        return _run_flat(sc, L=L, n=n, z0=z0, dU=dU, Qb=Qb, Qt=Qt, N=N, mode=mode, tol=tol,
                         max_iter=max_iter)
    if n > _COARSE:
        try:
            pc, xc, itc, _ = _run(sc, L=L, n=_COARSE, z0=z0, dU=dU, Qb=Qb, Qt=Qt, N=N, G=G,
                                  mode=mode, rho_bar=rho_bar, tol=tol, max_iter=max_iter)
            p = _Problem(sc, L, n, z0, dU, Qb, Qt, N, G, mode, rho_bar)
            yc, Pc, Sc = pc.split(xc)
            start = [np.interp(p.z, pc.z, yc)]
            if mode == "full":
                start.append(np.interp(p.z, pc.z, Pc))
            x, it, res = _newton(p, np.concatenate(start + [[Sc]]), tol=tol, max_iter=max_iter)
            if np.max(np.abs(np.diff(x[:n]))) <= 0.5:
                return p, x, itc + it, res
        except ConvergenceError:
            pass   # the fine-grid continuation below decides, and reports
    p0, x_flat, it_total, res = _run_flat(sc, L=L, n=n, z0=z0, dU=dU, Qb=Qb, Qt=Qt, N=N,
                                          mode="none", tol=tol, max_iter=max_iter)
    if mode == "full":
        x_flat = np.concatenate([x_flat[:n], np.full(n, N), x_flat[-1:]])
    xs = [(0.0, x_flat)]
    theta, dtheta = 0.0, 0.125
    while theta < 1.0:
        th = min(1.0, theta + dtheta)
        p = _Problem(sc, L, n, z0, dU, Qb, Qt, N, th * G, mode, rho_bar)
        if len(xs) >= 2:   # secant predictor
            (t1, x1), (t2, x2) = xs[-2], xs[-1]
            start = x2 + (th - t2) / (t2 - t1) * (x2 - x1)
            if mode == "full" and np.any(start[n:2 * n] <= 0):
                start = x2
        else:
            start = xs[-1][1]
        try:
            x, it, res = _newton(p, start, tol=tol, max_iter=max_iter)
            y = x[:n]
            if np.max(np.abs(np.diff(y))) > 0.5:
                raise ConvergenceError("under-resolved", "under_resolved")
        except ConvergenceError:
            dtheta *= 0.5
            if dtheta < 1e-3:
                y = xs[-1][1][:n]
                raise ConvergenceError(
                    "no positive-temperature solution: continuing from the gravity-free "
                    f"solution, the T > 0 branch ends near G = {theta * G:.4g} (requested "
                    f"G = {G:g}; min T -> {np.exp(y.min()):.3g})", "no_positive_solution",
                    G_reached=theta * G) from None
            continue
        it_total += it
        theta = th
        xs.append((th, x))
        dtheta = min(2.0 * dtheta, 0.5)
    return p, xs[-1][1], it_total, res


def _run_flat(sc: ClosureScaling, *, L, n, z0, dU, Qb, Qt, N, mode, tol, max_iter):
    prob = _Problem(sc, L, n, z0, dU, Qb, Qt, N, 0.0, mode, None)
    total_it = 0
    w, S = _lumped_start(prob, Qb, Qt)
    x0 = _initial_vector(prob, w, S)
    try:
        x, it, res = _newton(prob, x0, tol=tol, max_iter=max_iter)
        return prob, x, it, res
    except ConvergenceError as first:
        total_it += first.details.get("iterations", 0)
        first_err = first
    # continuation in the boundary fluxes, from theta = 0 (no flux)
    theta, dtheta = 0.0, 0.25
    xc = None
    last_ok = None
    while theta < 1.0:
        th = min(1.0, theta + dtheta) if xc is not None else 0.0
        p = _Problem(sc, L, n, z0, dU, th * Qb, th * Qt, N, 0.0, mode, None)
        if xc is None:
            w, S = _lumped_start(p, th * Qb, th * Qt)
            start = _initial_vector(p, w, S)
        else:
            start = xc
        try:
            xn, it, res = _newton(p, start, tol=tol, max_iter=max_iter)
        except ConvergenceError:
            if xc is None:
                raise ConvergenceError(
                    "no positive-temperature solution found: Newton failed from the lumped "
                    f"start ({first_err}) and at zero boundary flux",
                    "no_positive_solution") from None
            dtheta *= 0.5
            if dtheta < 1e-3:
                y, P, S = p.split(xc)
                lam = lambda_parameter(sc, S / N, L)
                raise ConvergenceError(
                    "no positive-temperature solution: the T > 0 branch ends near "
                    f"{theta:.4g} x the requested boundary fluxes (min T -> {np.exp(y.min()):.3g}"
                    f", lambda -> {lam:.4g}; pi^2 = {math.pi**2:.4g})",
                    "no_positive_solution", theta=theta, lam=lam) from None
            continue
        total_it += it
        xc = xn
        theta = th
        last_ok = (p, xn, total_it, res)
        if th >= 1.0:
            break
        dtheta = min(2 * dtheta, 0.5)
    p, x, it, res = last_ok
    return p, x, total_it, res


def _initial_vector(prob, w, S):
    n = prob.n
    y = np.full(n, 2.0 * math.log(w))
    if prob.mode == "full":
        # hydrostatic start with uniform T: integrate P' = -rho_p nu(P, T) G
        T = w * w
        P = np.empty(n)
        P[0] = prob.N
        for k in range(1, n):
            if P[k - 1] <= 0:
                P[k:] = P[k - 1]
                break
            nu = nu_from_phi(P[k - 1] / (prob.sc.a_p * T))
            P[k] = P[k - 1] - prob.h * prob.G * RHO_P * nu
        P = np.maximum(P, 1e-6 * prob.N)
        return np.concatenate([y, P, [S]])
    return np.concatenate([y, [S]])


def _finish(prob: _Problem, x, it, res, *, closure_name, u0, t0, rho_bar_in, N):
    y, P, S = prob.split(x)
    T = np.exp(y)
    sc = prob.sc
    if not (np.all(np.isfinite(T)) and np.all(T > 0) and math.isfinite(S)):
        raise ConvergenceError("solver produced a non-positive or non-finite temperature",
                               "no_positive_solution")
    P = np.asarray(P, float)
    lam = float(lambda_parameter(sc, S / N, prob.L))
    if prob.mode == "none" and lam >= math.pi ** 2 * (1.0 - 1e-9):
        # w'' + (lambda/L^2) w = 0 with the flux data has a positive solution only
        # for lambda < pi^2; a discrete solution beyond that is a grid artefact.
        raise ConvergenceError(
            f"no positive-temperature solution: lambda = {lam:.6g} >= pi^2 = {math.pi**2:.6g}; "
            "the temperature would vanish at the walls (reduce Q or L)",
            "no_positive_solution", lam=lam)
    jump = float(np.max(np.abs(np.diff(y)))) if prob.n > 1 else 0.0
    if jump > 0.5:
        raise ConvergenceError(
            f"under-resolved or no positive-temperature solution: T changes by a factor "
            f"{math.exp(jump):.3g} between neighbouring grid points (min T = {T.min():.3g}); "
            "increase points, or the T > 0 branch does not exist for these data",
            "under_resolved", lam=lam)
    mu = sc.mu_hat * P / np.sqrt(T)
    wv = np.sqrt(T)
    up = S / mu
    u = u0 + np.concatenate([[0.0], np.cumsum(0.5 * prob.h * (up[1:] + up[:-1]))])
    q = -2.0 * sc.k_hat * P * np.gradient(wv, prob.h, edge_order=2)
    q[0] = -prob.Qb
    q[-1] = prob.Qt
    nu = nu_from_phi(P / (sc.a_p * T))
    if prob.mode == "full":
        rho_bar = float(np.dot(prob.w, RHO_P * nu) / prob.L)
    else:
        rho_bar = rho_bar_in
    return ShearResult(S=float(S), N=N, S_over_N=float(S / N),
                       lam=lam, z=prob.z, u=u, T=T, nu=nu,
                       q_z=q, P_zz=P, converged=True, iterations=int(it), residual=float(res),
                       rho_bar=rho_bar, gravity=prob.G, density=None if prob.mode == "none" else prob.mode,
                       closure=closure_name, seconds=time.perf_counter() - t0)


def _check_common(closure, L, U, N, points, tol, max_iter):
    if not isinstance(closure, Closure):
        raise InputError(f"closure must be a granmc.flow.closures.Closure, got {type(closure).__name__}")
    L = check_real("L", L, lo=0.0, lo_open=True)
    U = check_real("U", U)
    N = check_real("N", N, lo=0.0, lo_open=True)
    pts = check_int("points", points, 5, 1_000_001, accept_float=True)
    tol = check_real("tol", tol, lo=0.0, hi=1e-3, lo_open=True)
    mi = check_int("max_iter", max_iter, 1, 10000, accept_float=True)
    return L, U, N, pts, tol, mi


def _with_stderr(closure, res: ShearResult, solve_again) -> ShearResult:
    """Propagate MC coefficient standard errors by re-solving at +-1 stderr."""
    if not isinstance(closure, MCClosure):
        return res
    var = {k: 0.0 for k in ("S_over_N", "S", "lambda")}
    prof = {k: np.zeros_like(res.T) for k in ("T", "u", "nu")}
    for key, se in closure.stderr.items():
        if se <= 0:
            continue
        a = closure.a[key]
        plus = solve_again(closure.with_coefficients(**{key: a + se}))
        minus = solve_again(closure.with_coefficients(**{key: max(a - se, 0.5 * a)}))
        dsc = (a + se) - max(a - se, 0.5 * a)
        f = 2 * se / dsc
        var["S_over_N"] += (f * 0.5 * (plus.S_over_N - minus.S_over_N)) ** 2
        var["S"] += (f * 0.5 * (plus.S - minus.S)) ** 2
        var["lambda"] += (f * 0.5 * (plus.lam - minus.lam)) ** 2
        for k in prof:
            prof[k] += (f * 0.5 * (getattr(plus, k) - getattr(minus, k))) ** 2
    res.stderr = {k: math.sqrt(v) for k, v in var.items()}
    res.stderr.update({k: np.sqrt(v) for k, v in prof.items()})
    return res


def solve_couette(closure: Closure, *, L: float, U: float, Q: float, N: float,
                  points: int = 201, tol: float = 1e-10, max_iter: int = 50,
                  propagate: bool = True) -> ShearResult:
    """Gravity-free plane Couette flow, eqs (57)-(61), on z in [-L/2, L/2].

    Boundary conditions u(+-L/2) = +-U (57) and q_z(+-L/2) = +-Q (58); the
    pressure P_zz = N is uniform (59).

    Parameters
    ----------
    closure : Closure
        Supplies p, mu, kappa, gamma (e.g. :class:`~granmc.flow.closures.ClosedFormClosure`).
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
    tol : float
        Newton step tolerance (relative for S, absolute for ln T).
    max_iter : int
        Newton iteration cap (per continuation step).
    propagate : bool
        With an :class:`~granmc.flow.closures.MCClosure`, propagate its standard
        errors into ``result.stderr`` (8 extra solves).

    Returns
    -------
    ShearResult

    Raises
    ------
    ValueError
        Bad input (message names the parameter and its range).
    ConvergenceError
        No positive-temperature solution (e.g. lambda >= pi^2) or no convergence.
    """
    L, U, N, n, tol, max_iter = _check_common(closure, L, U, N, points, tol, max_iter)
    Q = check_real("Q", Q)
    sc = closure.scaling()
    t0 = time.perf_counter()
    if U == 0 and Q >= 0:
        raise ConvergenceError(
            "no positive-temperature solution: with U = 0 there is no shear work, so energy "
            f"must enter through the walls (Q < 0); got Q = {Q:g}", "no_positive_solution")
    if sc.g_hat == 0 and Q <= 0 and U != 0:
        raise ConvergenceError(
            "no steady solution: elastic particles (e = 1) do not dissipate, so the shear "
            f"work must leave through the walls (Q > 0); got Q = {Q:g}", "no_positive_solution")
    if sc.g_hat == 0 and U == 0:
        raise ConvergenceError("no steady solution: e = 1 and U = 0 give no shear work and no "
                               "dissipation; Q < 0 would heat without bound",
                               "no_positive_solution")
    sgn = -1.0 if U < 0 else 1.0
    prob, x, it, res = _run(sc, L=L, n=n, z0=-0.5 * L, dU=2 * abs(U), Qb=Q, Qt=Q, N=N, G=0.0,
                            mode="none", rho_bar=None, tol=tol, max_iter=max_iter)
    r = _finish(prob, x, it, res, closure_name=closure.name, u0=-abs(U), t0=t0, rho_bar_in=None, N=N)
    if sgn < 0:
        r.u = -r.u
        r.S = -r.S
        r.S_over_N = -r.S_over_N
    if propagate:
        r = _with_stderr(closure, r, lambda c: solve_couette(c, L=L, U=U, Q=Q, N=N, points=n,
                                                             tol=tol, max_iter=max_iter,
                                                             propagate=False))
    r.seconds = time.perf_counter() - t0
    return r


def solve_couette_gravity(closure: Closure, *, L: float, U: float, N: float, G: float,
                          Q_bottom: float, Q_top: float, density: str = "mean",
                          rho_bar: float | None = None, points: int = 201, tol: float = 1e-10,
                          max_iter: int = 50, propagate: bool = True) -> ShearResult:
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
    Other parameters as :func:`solve_couette`.

    Raises
    ------
    ValueError, ConvergenceError
    """
    L, U, N, n, tol, max_iter = _check_common(closure, L, U, N, points, tol, max_iter)
    G = check_real("G", G, lo=0.0)
    Qb = check_real("Q_bottom", Q_bottom)
    Qt = check_real("Q_top", Q_top)
    if density not in ("mean", "full"):
        raise InputError(f"density must be 'mean' or 'full', got {density!r}")
    if density == "mean":
        if rho_bar is None:
            raise InputError("rho_bar is required with density='mean' (eq 51)")
        rho_bar = check_real("rho_bar", rho_bar, lo=0.0, hi=RHO_P, hi_open=True)
        if N - rho_bar * G * L <= 0:
            raise InputError(f"N must exceed rho_bar*G*L = {rho_bar * G * L:g} so that the "
                             f"pressure (51) stays positive at the top plate, got N={N:g}")
    else:
        if rho_bar is not None:
            raise InputError("rho_bar is an output with density='full'; do not give it")
    sc = closure.scaling()
    t0 = time.perf_counter()
    if U == 0 and Qb + Qt >= 0:
        raise ConvergenceError("no positive-temperature solution: with U = 0 energy must enter "
                               "through the plates (Q_bottom + Q_top < 0)", "no_positive_solution")
    if sc.g_hat == 0 and Qb + Qt <= 0:
        raise ConvergenceError("no steady solution: e = 1 needs Q_bottom + Q_top > 0",
                               "no_positive_solution")
    sgn = -1.0 if U < 0 else 1.0
    mode = "mean" if density == "mean" else "full"
    prob, x, it, res = _run(sc, L=L, n=n, z0=0.0, dU=abs(U), Qb=Qb, Qt=Qt, N=N, G=G,
                            mode=mode, rho_bar=rho_bar, tol=tol, max_iter=max_iter)
    r = _finish(prob, x, it, res, closure_name=closure.name, u0=0.0, t0=t0, rho_bar_in=rho_bar, N=N)
    if sgn < 0:
        r.u, r.S, r.S_over_N = -r.u, -r.S, -r.S_over_N
    if propagate:
        r = _with_stderr(closure, r, lambda c: solve_couette_gravity(
            c, L=L, U=U, N=N, G=G, Q_bottom=Qb, Q_top=Qt, density=density, rho_bar=rho_bar,
            points=n, tol=tol, max_iter=max_iter, propagate=False))
    r.seconds = time.perf_counter() - t0
    return r


def plot_profiles(res: ShearResult, path: str, title: str | None = None) -> None:
    """Draw the u, T and nu profiles of ``res`` side by side into ``path`` (matplotlib)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(10, 4), sharey=True)
    for a, v, lab in zip(ax, (res.u, res.T, res.nu), ("u", "T", r"$\nu$")):
        a.plot(v, res.z, lw=1.8)
        a.set_xlabel(lab)
        a.grid(alpha=0.3)
    ax[0].set_ylabel("z")
    fig.suptitle(title or (f"closure={res.closure}  S/N={res.S_over_N:.5g}  "
                           f"lambda={res.lam:.4g}" + (f"  G={res.gravity:g} ({res.density})"
                                                     if res.gravity else "")))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
