"""Discrete plane-Couette problems: residual and Jacobian, no solver.

A problem object describes one discretised boundary-value problem and knows
nothing about Newton's method or continuation (:mod:`granmc.flow.newton`).
Both classes here discretise the same balance laws (section 7):

* momentum (43), (50):  ``mu u' = S`` (S = -P_xz, constant), u eliminated;
* momentum (44):        ``P_zz' = -rho G`` (``mode``: ``"none"`` P_zz = N, eq 59;
  ``"mean"`` P_zz = N - rho_bar G z, eq 51; ``"full"`` rho = rho_p nu(z));
* energy (45), (52):    ``(kappa T')' + S^2/mu - gamma = 0`` (``(kappa T' + mu_n n')'``
  for a closure whose heat flux has a density-gradient term, as Garzó-Dufty's),

on a uniform vertex grid with half cells at the walls carrying the prescribed
energy fluxes, conservative fluxes
``F_{i+1/2} = (c_i + c_{i+1}) (w_{i+1} - w_i)/h`` with ``w = T^{1/2}`` and
``c = kappa T^{1/2}`` (so that ``kappa T' = 2 c w'``), the trapezoidal rule for
``U = int S/mu dz`` and for ``P' = -rho G``.  Second order.

* :class:`CouetteSystem` (general path): any closure.  Unknowns
  ``[ln T (n), s (n), S]`` with ``nu = nu_max / (1 + exp(-s))`` -- an iterate
  can have neither T <= 0 nor nu outside (0, nu_max) -- and n pressure rows
  ``p(nu, T) = P_zz`` (or the hydrostatic recursion for ``"full"``).
* :class:`ScalingCouetteSystem` (fast path): closures of the scaling form
  ``a Phi(nu) T^k`` (:meth:`Closure.scaling`), where kappa, mu and gamma are
  functions of the local pressure and T only; unknowns ``[ln T, S]`` (plus
  ``P_zz`` for ``"full"``), nu eliminated.  For such closures both classes
  discretise identically (c = k_hat P), so they have the same discrete solution.

The interface the solver uses: ``nunk``, ``n``, ``z``, ``h``, ``quad_w``
(trapezoid weights), ``residual(x, jac)``, ``scaled_norm``, ``merit``,
``admissible``, ``log_T(x)``, ``initial_guess()``, ``replace(**params)``,
``start_from_flat(x_flat)``, ``interpolate(other, x_other)``, ``fields(x)``.
A new geometry is a new class with this interface.
"""
from __future__ import annotations

import math

import numpy as np

from .closures import RHO_P, Closure, dphi_dnu, nu_from_phi
from ..errors import ConvergenceError

__all__ = ["CouetteSystem", "ScalingCouetteSystem", "PARAMS"]

PARAMS = ("gap", "n", "z0", "dU", "Qb", "Qt", "N", "gravity", "mode", "rho_bar", "branch")


class _Base:
    """Geometry and data shared by the Couette problems (z in [z0, z0 + gap])."""

    def __init__(self, closure: Closure, *, gap, n, z0, dU, Qb, Qt, N, gravity=0.0, mode="none",
                 rho_bar=None, branch="dense"):
        self.closure = closure
        self.gap, self.n, self.z0, self.dU = gap, n, z0, dU
        self.Qb, self.Qt, self.N, self.gravity, self.mode, self.rho_bar = Qb, Qt, N, gravity, mode, rho_bar
        self.branch = branch    # "dense" | "dilute": which lumped root starts Newton
        self.z = z0 + np.linspace(0.0, gap, n)
        self.h = gap / (n - 1)
        w = np.full(n, self.h)
        w[0] = w[-1] = 0.5 * self.h
        self.quad_w = w
        if mode == "none":
            self.Pfix = np.full(n, float(N))
        elif mode == "mean":
            self.Pfix = N - rho_bar * gravity * (self.z - z0)
        else:
            self.Pfix = None

    def params(self) -> dict:
        return {k: getattr(self, k) for k in PARAMS}

    def replace(self, **kw):
        d = self.params()
        d.update(kw)
        return type(self)(self.closure, **d)

    def log_T(self, x):
        return x[:self.n]

    # --- the mirror symmetry and steps along a mode (granmc.flow.branches) -------
    def symmetric(self) -> bool:
        """Whether the problem is its own mirror image under the half-turn
        (x, z) -> (-x, -z): no gravity and equal fluxes through both plates
        (the plates then swap, u(z) -> -u(-z), and S, T(-z), nu(-z) solve it)."""
        return self.gravity == 0.0 and self.mode == "none" and self.Qb == self.Qt

    def mirror(self, x):
        """The mirror image of the unknowns x: every profile reversed, S kept."""
        x = np.array(x, float)
        for sl in self._profile_blocks():
            x[sl] = x[sl][::-1]
        return x

    def perturbed(self, x, dlnT, dnu):
        """x moved by the relative temperature change ``dlnT`` and the solid-fraction
        change ``dnu`` (vertex profiles on this grid), to first order."""
        x = np.array(x, float)
        x[:self.n] += dlnT
        return self._perturb_nu(x, dnu)

    def _divergence(self, F):
        n, h = self.n, self.h
        div = np.empty(n)
        div[1:-1] = (F[1:] - F[:-1]) / h
        div[0] = (F[0] - self.Qb) / (0.5 * h)       # kappa T'(z0) = -q_z(z0) = Q_bottom
        div[-1] = (-self.Qt - F[-1]) / (0.5 * h)    # kappa T'(z1) = -q_z(z1) = -Q_top
        return div

    def _cdiv(self):
        c = np.full(self.n, 1.0 / self.h)
        c[0] = c[-1] = 2.0 / self.h
        return c

    def mean_pressure(self):
        return float(np.mean(self.Pfix)) if self.Pfix is not None else 0.75 * self.N

    def _lumped(self, mu_hat, g_hat):
        """Uniform-T start from the global balances: with mean pressure Pm,
        S = dU mu_hat Pm/(w gap) and S dU = Qb + Qt + gap g_hat Pm w give
        gap g_hat Pm w^2 + (Qb+Qt) w - dU^2 mu_hat Pm / gap = 0."""
        gap, Pm = self.gap, self.mean_pressure()
        a = gap * g_hat * Pm
        b = self.Qb + self.Qt
        c = -self.dU ** 2 * mu_hat * Pm / gap
        if a > 0:
            disc = b * b - 4 * a * c
            w = (-b + math.sqrt(max(disc, 0.0))) / (2 * a) if disc > 0 else -b / (2 * a)
            if not w > 0:  # fluxes remove more than shear can supply: guess a small T
                w = math.sqrt(max(-c, 1e-30) / a) if c < 0 else math.sqrt(max(-b, 1e-30) / a)
        else:
            w = -c / b if b > 0 else max(abs(self.dU) / gap, 1e-3)
        w = max(w, 1e-12)
        return w, self.dU * mu_hat * Pm / (w * gap)

    def _hydrostatic(self, T, nu_of):
        """P with P' = -rho_p nu(P, T) G at uniform T (start of the full problem)."""
        n = self.n
        P = np.empty(n)
        P[0] = self.N
        for k in range(1, n):
            if P[k - 1] <= 0:
                P[k:] = P[k - 1]
                break
            P[k] = P[k - 1] - self.h * self.gravity * RHO_P * nu_of(P[k - 1], T)
        return np.maximum(P, 1e-6 * self.N)

    def scaled_norm(self, R, scale_e):
        n = self.n
        re = np.max(np.abs(R[:n]) / scale_e)
        ru = abs(R[-1]) / abs(self.dU) if self.dU else abs(R[-1])
        return float(max(re, ru, self._other_norm(R)))

    def merit(self, R, scale_e):
        """Line-search merit: 2-norm of the energy rows scaled by their terms, others raw
        (inf for a trial step far out: the line search then halves it, quietly)."""
        with np.errstate(over="ignore"):
            return float(np.linalg.norm(np.concatenate([R[:self.n] / scale_e, R[self.n:]])))


class ScalingCouetteSystem(_Base):
    """Fast path for closures with the scaling structure (see module docstring)."""

    def __init__(self, closure, **kw):
        super().__init__(closure, **kw)
        self.sc = closure.scaling()
        if self.sc is None:
            raise TypeError(f"closure {closure.name!r} has no scaling structure")
        self.nunk = self.n + 1 if self.mode != "full" else 2 * self.n + 1

    def split(self, x):
        n = self.n
        if self.mode == "full":
            return x[:n], x[n:2 * n], x[-1]
        return x[:n], self.Pfix, x[-1]

    def _profile_blocks(self):
        n = self.n
        return [slice(0, n)] + ([slice(n, 2 * n)] if self.mode == "full" else [])

    def _perturb_nu(self, x, dnu):
        return x          # nu follows from P and T: a step in T carries it

    def nu_of(self, P, T):
        return nu_from_phi(P / (self.sc.a_p * T), self.closure.g0)

    def fields(self, x):
        y, P, S = self.split(x)
        T = np.exp(y)
        return dict(T=T, nu=self.nu_of(np.asarray(P, float), T), P=np.asarray(P, float), S=float(S))

    def admissible(self, x):
        return self.mode != "full" or bool(np.all(x[self.n:2 * self.n] > 0))

    def _other_norm(self, R):
        return float(np.max(np.abs(R[self.n:2 * self.n])) / self.N) if self.mode == "full" else 0.0

    def step_small(self, step, x, tol):
        n = self.n
        return (np.max(np.abs(step[:n])) < tol and abs(step[-1]) <= tol * max(abs(x[-1]), 1e-300)
                and (self.mode != "full" or np.max(np.abs(step[n:2 * n])) < tol * self.N))

    def initial_guess(self):
        w, S = self._lumped(self.sc.mu_hat, self.sc.g_hat)
        y = np.full(self.n, 2.0 * math.log(w))
        if self.mode == "full":
            P = self._hydrostatic(w * w, lambda P, T: self.nu_of(P, T))
            return np.concatenate([y, P, [S]])
        return np.concatenate([y, [S]])

    def start_from_flat(self, x_flat):
        if self.mode == "full":
            return np.concatenate([x_flat[:self.n], np.full(self.n, self.N), x_flat[-1:]])
        return x_flat.copy()

    def interpolate(self, other, x_other):
        y, P, S = other.split(x_other)
        parts = [np.interp(self.z, other.z, y)]
        if self.mode == "full":
            parts.append(np.interp(self.z, other.z, P))
        return np.concatenate(parts + [[S]])

    def residual(self, x, jac=False):
        sc, n, h = self.sc, self.n, self.h
        y, P, S = self.split(x)
        rT = np.exp(-0.5 * y)
        mu = sc.mu_hat * P * rT
        gam = sc.g_hat * P / rT
        prod = S * S / mu
        w = 1.0 / rT
        Kp = sc.k_hat * (P[:-1] + P[1:])          # c_i + c_{i+1}, c = kappa w = k_hat P
        dw = w[1:] - w[:-1]
        F = Kp * dw / h
        div = self._divergence(F)
        scale_e = np.maximum(np.abs(prod) + np.abs(gam), 1e-300)
        parts = [div + prod - gam]
        if self.mode == "full":
            nu = self.nu_of(P, w * w)
            rho = RHO_P * nu
            Rp = np.empty(n)
            Rp[0] = P[0] - self.N
            Rp[1:] = P[1:] - P[:-1] + 0.5 * h * self.gravity * (rho[1:] + rho[:-1])
            parts.append(Rp)
        parts.append([np.dot(self.quad_w, S / mu) - self.dU])
        R = np.concatenate(parts)
        if not jac:
            return R, None, scale_e
        rows, cols, vals = [], [], []

        def add(r, c, v):
            rows.append(r); cols.append(c); vals.append(v)

        i = np.arange(n - 1)
        dF_dyl = -0.5 * Kp * w[:-1] / h
        dF_dyr = 0.5 * Kp * w[1:] / h
        cdiv = self._cdiv()
        add(i, i, cdiv[:-1] * dF_dyl)
        add(i, i + 1, cdiv[:-1] * dF_dyr)
        add(i + 1, i, -cdiv[1:] * dF_dyl)
        add(i + 1, i + 1, -cdiv[1:] * dF_dyr)
        ii = np.arange(n)
        add(ii, ii, 0.5 * prod - 0.5 * gam)
        iS = self.nunk - 1
        add(ii, np.full(n, iS), 2.0 * S / mu)
        add(np.full(n, iS), ii, self.quad_w * 0.5 * S / mu)
        add(np.array([iS]), np.array([iS]), np.array([np.dot(self.quad_w, 1.0 / mu)]))
        if self.mode == "full":
            T = w * w
            dF_dP = sc.k_hat * dw / h
            add(i, n + i, cdiv[:-1] * dF_dP)
            add(i, n + i + 1, cdiv[:-1] * dF_dP)
            add(i + 1, n + i, -cdiv[1:] * dF_dP)
            add(i + 1, n + i + 1, -cdiv[1:] * dF_dP)
            add(ii, n + ii, (-prod - gam) / P)
            add(np.full(n, iS), n + ii, -self.quad_w * S / (mu * P))
            dphi = dphi_dnu(nu, self.closure.g0)
            dnu_dP = 1.0 / (sc.a_p * T * dphi)
            dnu_dy = -P / (sc.a_p * T * dphi)
            add(np.array([n]), np.array([n]), np.array([1.0]))
            k = np.arange(1, n)
            c = 0.5 * h * self.gravity * RHO_P
            add(n + k, n + k, 1.0 + c * dnu_dP[1:])
            add(n + k, n + k - 1, -1.0 + c * dnu_dP[:-1])
            add(n + k, k, c * dnu_dy[1:])
            add(n + k, k - 1, c * dnu_dy[:-1])
        import scipy.sparse as sp    # here, not at import (~0.3 s)
        J = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.nunk, self.nunk))
        return R, J, scale_e


def _logit(nu, nu_max):
    r = np.asarray(nu, float) / nu_max
    return np.log(r) - np.log1p(-r)


class CouetteSystem(_Base):
    """General path: any closure (see module docstring)."""

    # nu within this relative distance of nu_max counts as "at packing"
    PACKING_RTOL = 1e-12

    def __init__(self, closure, **kw):
        super().__init__(closure, **kw)
        self.nunk = 2 * self.n + 1
        self.nu_max = closure.g0.nu_max

    def split(self, x):
        n = self.n
        return x[:n], x[n:2 * n], x[-1]

    def _profile_blocks(self):
        return [slice(0, self.n), slice(self.n, 2 * self.n)]

    def _perturb_nu(self, x, dnu):
        nu = self.nu_of_s(x[self.n:2 * self.n])
        x[self.n:2 * self.n] += dnu / (nu * (1.0 - nu / self.nu_max))     # ds/dnu
        return x

    def nu_of_s(self, s):
        # exp(-s) overflows to inf for s << 0 (a Newton trial far on the dilute side):
        # the quotient is then the right limit, nu = 0, and not worth a warning
        with np.errstate(over="ignore"):
            return self.nu_max / (1.0 + np.exp(-s))

    def fields(self, x):
        y, s, S = self.split(x)
        T = np.exp(y)
        nu = self.nu_of_s(s)
        return dict(T=T, nu=nu, P=self.closure.pressure(nu, T), S=float(S))

    def admissible(self, x):
        nu = self.nu_of_s(x[self.n:2 * self.n])
        if np.any(nu >= self.nu_max * (1.0 - self.PACKING_RTOL)):
            return False
        return bool(np.all(nu > 0))

    def _other_norm(self, R):
        return float(np.max(np.abs(R[self.n:2 * self.n])))

    def step_small(self, step, x, tol):
        n = self.n
        return (np.max(np.abs(step[:2 * n])) < tol
                and abs(step[-1]) <= tol * max(abs(x[-1]), 1e-300))

    def _start_vector(self, T, P):
        T = np.broadcast_to(np.asarray(T, float), (self.n,)).copy()
        nu = self.closure.nu_from_pressure(P, T)
        return np.concatenate([np.log(T), _logit(nu, self.nu_max), [0.0]])

    def initial_guess(self):
        """Lumped start: uniform T at the mean pressure Pm solving the global
        balances S = dU mu/L and S dU = Qb + Qt + L gamma, i.e.
        f(T) = dU^2 mu(nu, T)/L - (Qb + Qt) - L gamma(nu, T) = 0 with
        p(nu, T) = Pm; scanned on a log grid of T (vectorised), refined
        linearly in ln T at a sign change (the |f| minimum if none).

        With streaming terms a given N can have two uniform solutions: a
        dense, cold one and a dilute, hot one (the dilute pressure rho_p nu T
        grows as nu -> 0 at fixed shear, since T ~ 1/nu^2).  ``branch``
        picks the sign change at the lowest T ("dense") or the highest
        ("dilute"); Newton and the continuation then follow that branch."""
        cl, Pm, gap = self.closure, self.mean_pressure(), self.gap
        lnT = np.linspace(-40.0, 40.0, 321)
        T = np.exp(lnT)
        with np.errstate(all="ignore"):
            nu = cl.nu_from_pressure(np.full(T.shape, Pm), T)
            f = (self.dU ** 2 * cl.shear_viscosity(nu, T) / gap - (self.Qb + self.Qt)
                 - gap * cl.dissipation(nu, T))
        ok = np.isfinite(f)
        idx = np.nonzero(ok[:-1] & ok[1:] & (np.sign(f[:-1]) != np.sign(f[1:])))[0]
        if len(idx):
            i = idx[0] if self.branch == "dense" else idx[-1]
            t = f[i] / (f[i] - f[i + 1])
            T0 = math.exp(lnT[i] + t * (lnT[i + 1] - lnT[i]))
        else:
            T0 = float(T[ok][np.argmin(np.abs(f[ok]))]) if np.any(ok) else 1.0
        nu0 = cl.nu_from_pressure(np.array([Pm]), np.array([T0]))
        S = self.dU * float(cl.shear_viscosity(nu0, T0)[0]) / gap
        P = self.Pfix if self.Pfix is not None else self._hydrostatic(
            T0, lambda P, T_: float(cl.nu_from_pressure(np.array([P]), np.array([T_]))[0]))
        x = self._start_vector(np.full(self.n, T0), P)
        x[-1] = S
        return x

    def start_from_flat(self, x_flat):
        return x_flat.copy()    # same unknowns for every mode

    def interpolate(self, other, x_other):
        f = other.fields(x_other)
        T = np.interp(self.z, other.z, f["T"])
        s = np.interp(self.z, other.z, other.split(x_other)[1])
        return np.concatenate([np.log(T), s, [f["S"]]])

    # --- the steady-state search's interface (granmc.flow.branches) -------------
    def with_points(self, n):
        return self.replace(n=n)

    def from_grid(self, other, x_other):
        return self.interpolate(other, x_other)

    def lumped_starts(self, grid: int = 801) -> list:
        """Uniform starts at every root of the lumped balance of
        :meth:`initial_guess`, dU^2 mu/L - (Qb + Qt) - L gamma = 0 at the mean
        pressure, scanned in s = logit(nu/nu_max) along the isobar (no
        pressure inversion: T = Pm/p(nu, 1) where p ~ T), densest first."""
        prob = self
        cl, gap, Pm = prob.closure, prob.gap, prob.mean_pressure()
        s = np.linspace(*S_RANGE, grid)
        nu = prob.nu_max / (1.0 + np.exp(-s))
        with np.errstate(all="ignore"):
            T = _T_on_isobar(cl, nu, Pm)
            mu = cl.shear_viscosity(nu, T)
            f = prob.dU ** 2 * mu / gap - (prob.Qb + prob.Qt) - gap * cl.dissipation(nu, T)
        ok = np.isfinite(f) & np.isfinite(T) & (T > 0)
        idx = np.nonzero(ok[:-1] & ok[1:] & (np.sign(f[:-1]) * np.sign(f[1:]) < 0))[0]
        out = []
        for k, i in enumerate(idx[::-1]):           # densest first
            t = f[i] / (f[i] - f[i + 1])
            si = s[i] + t * (s[i + 1] - s[i])
            Ti = math.exp(math.log(T[i]) + t * (math.log(T[i + 1]) - math.log(T[i])))
            nui = prob.nu_max / (1.0 + math.exp(-si))
            S = prob.dU * float(cl.shear_viscosity(np.array([nui]), np.array([Ti]))[0]) / gap
            x = np.concatenate([np.full(prob.n, math.log(Ti)), np.full(prob.n, si), [S]])
            out.append((f"lumped start {k + 1} of {len(idx)} (nu = {nui:.3g})", x))
        return out

    def deflation_weights(self, r):
        """1/n on ln T and s (RMS differences), 1/S^2 on S (a relative difference)."""
        w = np.full(len(r), 1.0 / self.n)
        w[-1] = 1.0 / max(r[-1] * r[-1], 1e-300)
        return w

    def residual(self, x, jac=False):
        cl, n, h = self.closure, self.n, self.h
        y, s, S = self.split(x)
        T = np.exp(y)
        nu = self.nu_of_s(s)
        w = np.sqrt(T)
        p, mu, kap, gam, _ = cl.transport(nu, T)
        c = kap * w
        Kp = c[:-1] + c[1:]
        dw = w[1:] - w[:-1]
        F = Kp * dw / h
        if cl.has_density_flux:        # -q_z = kappa T' + mu_n n', n = rho_p nu
            mn = cl.density_conductivity(nu, T)
            Mf = 0.5 * (mn[:-1] + mn[1:])
            dn = RHO_P * (nu[1:] - nu[:-1])
            F = F + Mf * dn / h
        div = self._divergence(F)
        prod = S * S / mu
        scale_e = np.maximum(np.abs(prod) + np.abs(gam), 1e-300)
        Rp = np.empty(n)
        cg = 0.5 * h * self.gravity * RHO_P
        if self.mode == "full":
            Rp[0] = (p[0] - self.N) / self.N
            Rp[1:] = (p[1:] - p[:-1] + cg * (nu[1:] + nu[:-1])) / self.N
        else:
            Rp[:] = p / self.Pfix - 1.0
        R = np.concatenate([div + prod - gam, Rp, [np.dot(self.quad_w, S / mu) - self.dU]])
        if not jac:
            return R, None, scale_e
        d = cl.derivatives(nu, T)
        dnu_ds = nu * (1.0 - nu / self.nu_max)

        def chain(name):          # d/dy and d/ds of a coefficient
            dn, dT = d[name]
            return dT * T, dn * dnu_ds

        ky, ks = chain("conductivity")
        my, ms = chain("shear_viscosity")
        gy, gs = chain("dissipation")
        py, ps = chain("pressure")
        cy = ky * w + 0.5 * kap * w
        cs = ks * w
        rows, cols, vals = [], [], []

        def add(r, cc, v):
            rows.append(r); cols.append(cc); vals.append(v)

        i = np.arange(n - 1)
        ii = np.arange(n)
        cdiv = self._cdiv()
        # F_{i+1/2} = (c_i + c_{i+1}) (w_{i+1} - w_i) / h
        dF = {"yl": (cy[:-1] * dw - Kp * 0.5 * w[:-1]) / h, "yr": (cy[1:] * dw + Kp * 0.5 * w[1:]) / h,
              "sl": cs[:-1] * dw / h, "sr": cs[1:] * dw / h}
        if cl.has_density_flux:
            mny, mns = chain("density_conductivity")
            dnds = RHO_P * dnu_ds
            dF["yl"] = dF["yl"] + 0.5 * mny[:-1] * dn / h
            dF["yr"] = dF["yr"] + 0.5 * mny[1:] * dn / h
            dF["sl"] = dF["sl"] + (0.5 * mns[:-1] * dn - Mf * dnds[:-1]) / h
            dF["sr"] = dF["sr"] + (0.5 * mns[1:] * dn + Mf * dnds[1:]) / h
        for key, off in (("y", 0), ("s", n)):
            add(i, off + i, cdiv[:-1] * dF[key + "l"])
            add(i, off + i + 1, cdiv[:-1] * dF[key + "r"])
            add(i + 1, off + i, -cdiv[1:] * dF[key + "l"])
            add(i + 1, off + i + 1, -cdiv[1:] * dF[key + "r"])
        a = -S * S / (mu * mu)
        add(ii, ii, a * my - gy)
        add(ii, n + ii, a * ms - gs)
        iS = self.nunk - 1
        add(ii, np.full(n, iS), 2.0 * S / mu)
        b = -self.quad_w * S / (mu * mu)
        add(np.full(n, iS), ii, b * my)
        add(np.full(n, iS), n + ii, b * ms)
        add(np.array([iS]), np.array([iS]), np.array([np.dot(self.quad_w, 1.0 / mu)]))
        if self.mode == "full":
            r0 = n
            add(np.array([r0]), np.array([0]), np.array([py[0] / self.N]))
            add(np.array([r0]), np.array([n]), np.array([ps[0] / self.N]))
            k = np.arange(1, n)
            add(r0 + k, k, py[1:] / self.N)
            add(r0 + k, k - 1, -py[:-1] / self.N)
            add(r0 + k, n + k, (ps[1:] + cg * dnu_ds[1:]) / self.N)
            add(r0 + k, n + k - 1, (-ps[:-1] + cg * dnu_ds[:-1]) / self.N)
        else:
            add(n + ii, ii, py / self.Pfix)
            add(n + ii, n + ii, ps / self.Pfix)
        import scipy.sparse as sp    # here, not at import (~0.3 s)
        J = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.nunk, self.nunk))
        return R, J, scale_e

    def check_packing(self, x):
        """Raise ConvergenceError(reason="packing") if nu has reached nu_max."""
        nu = self.nu_of_s(x[self.n:2 * self.n])
        if np.any(nu >= self.nu_max * (1.0 - self.PACKING_RTOL)):
            raise ConvergenceError(
                f"no solution below the packing limit: the solid fraction reaches the g0 model's "
                f"divergence nu_max = {self.nu_max:g} ({self.closure.g0.name})", "packing",
                nu_max=self.nu_max)


# the logistic variable s = logit(nu/nu_max) scanned by the uniform starts and roots
S_RANGE = (-40.0, 30.0)


def _T_on_isobar(closure: Closure, nu, N):
    """T with p(nu, T) = N (vectorised).  p = p(nu, 1) T for every closure with
    ``T_EXPONENTS["pressure"] == 1``; otherwise bisection in ln T."""
    nu = np.asarray(nu, float)
    ex = (closure.T_EXPONENTS or {}).get("pressure")
    if ex is not None:
        return (N / closure.pressure(nu, np.ones_like(nu))) ** (1.0 / ex)
    lo, hi = np.full(nu.shape, -60.0), np.full(nu.shape, 60.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        big = closure.pressure(nu, np.exp(mid)) > N
        hi = np.where(big, mid, hi)
        lo = np.where(big, lo, mid)
    return np.exp(0.5 * (lo + hi))
