"""Plane Couette flow between physical walls (issue 17): walls that slip and heat.

The gravity-free problem of :func:`granmc.flow.shear.solve_couette` (z in
[-L/2, L/2], walls moving at -U (bottom) and +U (top) in x), with each wall's
boundary conditions given by a wall model (:mod:`granmc.flow.walls`) instead of
the imposed u = +-U and q_z = +-Q of eqs (57)-(58):

* momentum: S = -P_xz is uniform (43); the momentum balance on the half cell
  next to a wall makes the flow's traction equal to the wall's.  With the
  outward normal n of the flow (n_z = -1 at the bottom, +1 at the top) the
  traction of the wall on the flow is ``-P_xz n_z = S n_z``, so
  ``tau_bottom(nu_0, T_0, s_b) = -S`` and ``tau_top(nu_n, T_n, s_t) = +S``,
  where the slips ``s = u_flow - u_wall`` are unknowns and
  ``int S/mu dz = u(L/2) - u(-L/2) = 2U + s_t - s_b`` (trapezoidal rule);
* energy (45): the flux from the wall into the flow is ``-q.n = kappa dT/dn``,
  i.e. ``kappa T'(-L/2) = -Q_in,bottom`` and ``kappa T'(L/2) = Q_in,top``,
  which enter the half-cell balances exactly where the prescribed fluxes did
  (second order, the scheme of :mod:`granmc.flow.problems`);
* load: pressure control (N given, P_zz = N, eq 59) or volume control
  (``nu_mean``, the trapezoidal gap average of nu, given; ln N an unknown).

A wall that imposes the velocity (``SpecifiedWall``) sets its slip to zero.
The discrete problems wrap those of :mod:`granmc.flow.problems`, whose rows
they reuse with the wall fluxes, the velocity jump and N set from the current
iterate, and add the slip, wall and volume rows and their Jacobian entries:
:class:`WallCouetteProblem` (general path, any closure) wraps
:class:`~granmc.flow.problems.CouetteProblem`; :class:`WallScalingCouetteProblem`
(closures of the scaling form) wraps
:class:`~granmc.flow.problems.ScalingCouetteProblem`.  The generic damped
Newton of :mod:`granmc.flow.newton` solves them: on the scaling path from the
exact discrete start (:meth:`WallScalingCouetteProblem.refine_start`, where the
energy rows are linear in T^{1/2}), else from a uniform start of the lumped
balance, with continuations in the specified walls' fluxes and in the gap as
fallbacks.  Derivation, conventions and checks: ``docs/walls.md``.
"""
from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp

from . import branches as _br
from .closures import RHO_P, Closure, dphi_dnu, phi
from .newton import NewtonPolicy, max_log_T_jump, newton
from .problems import CouetteProblem, ScalingCouetteProblem, _logit
from . import solution as _sol
from .shear import solve_couette
from .stability import CONTROLS, stability_of_state
from .solution import ShearResult
from .walls import SpecifiedWall, WallModel
from ..errors import ConvergenceError, InputError
from ..theory.state import check_real

__all__ = ["WallCouetteProblem", "WallScalingCouetteProblem", "solve_couette_walls"]


class _WallProblem:
    """What both discretisations share: the slip, wall and volume rows, the
    norms and the lumped start (see the module docstring).

    Unknowns ``x = [core unknowns, s_b, s_t]`` plus ``ln N`` with volume
    control, where the core unknowns are those of the wrapped problem of
    :mod:`granmc.flow.problems` (``[ln T, s, S]`` or ``[ln T, S]``).  Rows:
    the core rows (energy, pressure where the core has them, the velocity
    jump), the bottom and top wall rows (``(tau_b + S)/N``, ``(tau_t - S)/N``,
    or ``slip/U_ref`` for a wall that imposes the velocity), and
    ``<nu> - nu_mean`` with volume control.
    """

    path = ""

    def __init__(self, closure: Closure, *, gap: float, n: int, U: float, bottom: WallModel,
                 top: WallModel, N: float | None = None, nu_mean: float | None = None,
                 branch: str = "dense", gravity: float = 0.0, density: str = "mean",
                 rho_bar: float | None = None):
        self.closure = closure
        self.gap, self.n, self.U = gap, n, U
        self.bottom, self.top = bottom, top
        self.N_given, self.nu_mean = N, nu_mean
        self.volume = nu_mean is not None
        self.branch = branch
        # gravity along -z: the core's pressure rows (44) take it, N = P_zz at the bottom wall
        self.gravity, self.density, self.rho_bar = gravity, density, rho_bar
        self.mode = "none" if gravity == 0.0 else density
        self.core = self._make_core(N)
        c = self.core
        self.z, self.h, self.quad_w = c.z, c.h, c.quad_w
        self.nu_max = closure.g0.nu_max
        self.N = 1.0 if N is None else N
        self.Qb = self.Qt = 0.0            # set from the solution (read by shear._finish)
        self.ncore = c.nunk
        self.iS = c.nunk - 1               # S is the core's last unknown
        self.nunk = self.ncore + 2 + (1 if self.volume else 0)
        self.u_ref = abs(2.0 * U) if U != 0 else 1.0

    def _with(self, **kw):
        d = dict(gap=self.gap, n=self.n, U=self.U, bottom=self.bottom, top=self.top,
                 N=self.N_given, nu_mean=self.nu_mean, branch=self.branch, gravity=self.gravity,
                 density=self.density, rho_bar=self.rho_bar)
        d.update(kw)
        return type(self)(self.closure, **d)

    def with_gap(self, gap):
        return self._with(gap=gap)

    def with_walls(self, bottom, top):
        return self._with(bottom=bottom, top=top)

    def with_gravity(self, gravity):
        return self._with(gravity=gravity)

    # --- the interface of granmc.flow.newton ---------------------------------
    def log_T(self, x):
        return x[:self.n]

    def N_of(self, x):
        return math.exp(x[-1]) if self.volume else self.N_given

    def _warm(self, nu0):
        """Hook: a first guess of nu for problems that invert nu (scaling path)."""

    def has_reduced_start(self) -> bool:
        """Hook: whether :meth:`refine_start` applies (no: general path)."""
        return False

    def _set_core(self, x, rb, rt):
        c = self.core
        c.Qb, c.Qt = -float(rb.energy_flux), -float(rt.energy_flux)
        c.dU = 2.0 * self.U + x[self.ncore + 1] - x[self.ncore]
        if c.mode == "none":        # with gravity the core's pressure follows from N itself
            c.Pfix[:] = self.N_of(x)

    def admissible(self, x):
        if self.volume and not abs(x[-1]) < 700:
            return False
        return self._core_admissible(x)

    def step_small(self, step, x, tol):
        n, nc, iS = self.n, self.ncore, self.iS
        S = x[iS]
        ok = (np.max(np.abs(step[:iS])) < tol
              and abs(step[iS]) <= tol * max(abs(S), 1e-12 * self.N_of(x))
              and np.all(np.abs(step[nc:nc + 2]) <= tol * max(abs(self.U), np.max(np.abs(x[nc:nc + 2])),
                                                              1e-300)))
        return bool(ok and (not self.volume or abs(step[-1]) < tol))

    def _rest(self, R):
        rest = R[self.iS:].copy()         # velocity row, wall rows, volume row
        rest[0] /= self.u_ref * self.GLOBAL_ROW_SCALE
        if self.volume:
            rest[-1] /= self.nu_mean * self.GLOBAL_ROW_SCALE
        return rest

    def scaled_norm(self, R, scale_e):
        n = self.n
        parts = [np.max(np.abs(R[:n]) / scale_e), np.max(np.abs(self._rest(R)))]
        if self.iS > n:
            parts.append(np.max(np.abs(R[n:self.iS])))
        return float(max(parts))

    def merit(self, R, scale_e):
        n = self.n
        return float(np.linalg.norm(np.concatenate([R[:n] / scale_e, R[n:self.iS], self._rest(R)])))

    def wall_nu(self, x):
        """nu at the two walls (array of 2) at the iterate x."""
        raise NotImplementedError

    def wall_responses(self, x):
        """The two WallResponse objects at the iterate x."""
        n, nc, cl = self.n, self.ncore, self.closure
        T0, T1 = math.exp(x[0]), math.exp(x[n - 1])
        nu = self.wall_nu(x)
        rb = self.bottom.response(float(nu[0]), T0, float(x[nc]), cl)
        rt = self.top.response(float(nu[1]), T1, float(x[nc + 1]), cl)
        return rb, rt

    def residual(self, x, jac=False):
        nc, iS = self.ncore, self.iS
        S = x[iS]
        sb, st = x[nc], x[nc + 1]
        N = self.N_of(x)
        rb, rt = self.wall_responses(x)
        self._set_core(x, rb, rt)
        Rc, Jc, scale_e = self.core.residual(x[:nc], jac=jac)
        extra = [sb / self.u_ref if self.bottom.imposes_velocity else (float(rb.shear_stress) + S) / N,
                 st / self.u_ref if self.top.imposes_velocity else (float(rt.shear_stress) - S) / N]
        nu = self.profile_nu(x) if self.volume else None
        if self.volume:
            extra.append(float(np.dot(self.quad_w, nu)) / self.gap - self.nu_mean)
        R = np.concatenate([Rc, extra])
        if not jac:
            return self._scale_rows(R), None, scale_e
        rows, cols, vals = [], [], []

        def add(r, cc, v):
            rows.append(np.atleast_1d(np.asarray(r, dtype=np.int64)))
            cols.append(np.atleast_1d(np.asarray(cc, dtype=np.int64)))
            vals.append(np.atleast_1d(np.asarray(v, dtype=float)))

        self._wall_jacobian(x, R, rb, rt, N, nu, add)
        rows, vals = np.concatenate(rows), np.concatenate(vals)
        for r in self._global_rows():
            vals[rows == r] *= self.GLOBAL_ROW_SCALE
        Jc = Jc.tocsc()
        data = Jc.data.copy()
        data[Jc.indices == self.iS] *= self.GLOBAL_ROW_SCALE
        return self._scale_rows(R), self._assemble(Jc, data, rows, np.concatenate(cols), vals), scale_e

    def _assemble(self, Jc, data, rows, cols, vals):
        """The core's CSC matrix (values ``data``) padded to nunk columns plus
        the new entries, as ``csc(core) + csc(new entries)`` gives it, bit for
        bit (tests/test_walls_speed.py), at a tenth of the cost of building
        and adding two scipy matrices (~0.1 ms instead of ~1 ms, most of it
        scipy's index checks).  The new entries are summed per position
        first (at most two per position, so in any order the same bits),
        then each sum is added to the core's entry there, and zero results
        are dropped, as scipy's sum does."""
        m = self.nunk
        ncol = np.diff(Jc.indptr)
        kc = np.repeat(np.arange(self.ncore, dtype=np.int64), ncol) * m + Jc.indices
        kw, inv = np.unique(cols * m + rows, return_inverse=True)
        vw = np.bincount(inv.ravel(), weights=vals, minlength=len(kw))
        k = np.concatenate([kc, kw])
        v = np.concatenate([data, vw])
        order = np.argsort(k, kind="stable")          # the core's entry first at a shared position
        k, v = k[order], v[order]
        first = np.concatenate([[True], k[1:] != k[:-1]])
        starts = np.flatnonzero(first)
        v = np.add.reduceat(v, starts)
        k = k[starts]
        keep = v != 0
        k, v = k[keep], v[keep]
        indptr = np.zeros(m + 1, dtype=np.int64)
        np.cumsum(np.bincount(k // m, minlength=m), out=indptr[1:])
        return sp.csc_matrix((v, (k % m).astype(np.int32), indptr.astype(np.int32)), shape=(m, m))

    # The velocity-jump row (and the volume row) couple every vertex.  Their
    # entries in the slip columns (+-1) are larger than the wall rows' there,
    # so SuperLU's partial pivoting picked them early and filled the factors
    # (|U| 14000 instead of 800 nonzeros at n = 201, 5x the solve time).
    # Scaling these rows by 1e-3 leaves the Newton step unchanged (row
    # scaling) and keeps the pivots local; the norms undo it (_rest).
    GLOBAL_ROW_SCALE = 1e-3

    def _global_rows(self):
        return (self.iS, self.nunk - 1) if self.volume else (self.iS,)

    def _scale_rows(self, R):
        for r in self._global_rows():
            R[r] *= self.GLOBAL_ROW_SCALE
        return R

    def _common_jacobian(self, x, R, rb, rt, N, dnu, add):
        """Entries shared by both discretisations.  ``dnu[k]`` maps the
        column index to d nu_wall/d x for the bottom (k=0) and top (k=1)
        wall: a list of (column, derivative) pairs."""
        n, nc, iS, h = self.n, self.ncore, self.iS, self.h
        ib, it = nc, nc + 1
        g = 2.0 / h                                  # the half cell's 1/(h/2)
        T = (math.exp(x[0]), math.exp(x[n - 1]))
        for k, (row, resp, scol) in enumerate(((0, rb, ib), (n - 1, rt, it))):
            # energy rows 0 and n-1: + (2/h) Q_in of the wall
            add(row, row, g * float(resp.dflux_dT) * T[k])
            add(row, scol, g * float(resp.dflux_dslip))
            for col, d in dnu[k]:
                add(row, col, g * float(resp.dflux_dnu) * d)
        add([iS, iS], [ib, it], [1.0, -1.0])        # velocity row: ... - (2U + s_t - s_b)
        for k, (r, resp, wall, sign, tcol) in enumerate(((ib, rb, self.bottom, 1.0, 0),
                                                         (it, rt, self.top, -1.0, n - 1))):
            if wall.imposes_velocity:
                add(r, r, 1.0 / self.u_ref)
                continue
            add([r, r, r], [tcol, iS, r],
                np.array([float(resp.dshear_dT) * T[k], sign, float(resp.dshear_dslip)]) / N)
            for col, d in dnu[k]:
                add(r, col, float(resp.dshear_dnu) * d / N)
            if self.volume:
                add(r, nc + 2, -R[r])

    # --- the lumped start -------------------------------------------------------
    def _lumped_slips(self, nu, T, mu):
        """For uniform states (arrays nu, T, mu), the S, s_b, s_t with
        ``tau_b = -S``, ``tau_t = S`` and ``S gap/mu = 2U + s_t - s_b`` (a
        vectorised Newton on the three equations; one step for linear walls)."""
        m = T.shape[0]
        cl, L = self.closure, self.gap
        S = 2.0 * self.U * mu / L
        sb = np.zeros(m)
        st = np.zeros(m)
        for _ in range(12):
            A = np.zeros((m, 3, 3))
            b = np.zeros((m, 3))
            for row, wall, sl, sign in ((0, self.bottom, sb, 1.0), (1, self.top, st, -1.0)):
                if wall.imposes_velocity:
                    A[:, row, 1 + row] = 1.0
                    b[:, row] = -sl
                else:
                    r = wall.response(nu, T, sl, cl)
                    A[:, row, 0] = sign
                    A[:, row, 1 + row] = r.dshear_dslip
                    b[:, row] = -(r.shear_stress + sign * S)
            # S - mu (2U + s_t - s_b)/gap = 0, scaled so that all rows are O(1)
            A[:, 2, 0] = 1.0
            A[:, 2, 1] = mu / L
            A[:, 2, 2] = -mu / L
            b[:, 2] = -(S - mu * (2.0 * self.U + st - sb) / L)
            with np.errstate(all="ignore"):
                try:
                    d = np.linalg.solve(A, b[..., None])[..., 0]
                except np.linalg.LinAlgError:   # e.g. two frictionless walls: slips undetermined
                    d = np.array([np.linalg.lstsq(A[k], b[k], rcond=None)[0] for k in range(m)])
            S, sb, st = S + d[:, 0], sb + d[:, 1], st + d[:, 2]
            if np.all(np.abs(d) <= 1e-13 * (np.abs(S) + abs(self.U))[:, None] + 1e-300):
                break
        return S, sb, st

    def lumped_balance(self, nu, T):
        """The uniform-state energy balance at the states (nu, T):
        ``f = S^2 gap/mu + Q_in,b + Q_in,t - gap gamma``, and S, s_b, s_t."""
        cl = self.closure
        with np.errstate(all="ignore"):
            mu = cl.shear_viscosity(nu, T)
            gam = cl.dissipation(nu, T)
            S, sb, st = self._lumped_slips(nu, T, mu)
            qb = self.bottom.response(nu, T, sb, cl).energy_flux
            qt = self.top.response(nu, T, st, cl).energy_flux
            f = S * S * self.gap / mu + qb + qt - self.gap * gam
        return f, S, sb, st

    def _scan_states(self, t=None):
        """Uniform states to scan, ordered by increasing T, at the scan
        parameters ``t`` (default: the whole range).  Volume control: nu =
        nu_mean, t = ln T.  Pressure control: t = the logit of nu/nu_max
        (decreasing: dense to dilute), T from p(nu, T) = N, linear in T for
        every closure here; otherwise t = ln T and nu from the pressure.
        Returns (t, nu, T)."""
        cl = self.closure
        linear = (cl.T_EXPONENTS or {}).get("pressure") == 1.0
        if t is None:
            t = (np.linspace(-40.0, 40.0, 81) if self.volume else
                 np.linspace(24.0, -16.0, 81) if linear else np.linspace(-40.0, 40.0, 161))
        if self.volume:
            T = np.exp(t)
            return t, np.full(T.shape, self.nu_mean), T
        if linear:
            nu = self.nu_max / (1.0 + np.exp(-t))
            keep = nu < self.nu_max
            t, nu = t[keep], nu[keep]
            return t, nu, self.N_given / cl.pressure(nu, np.ones_like(nu))
        T = np.exp(t)
        return t, cl.nu_from_pressure(np.full(T.shape, self.N_given), T), T

    def _bracket(self, f):
        ok = np.isfinite(f)
        both = ok[:-1] & ok[1:]
        # stable roots: the energy input exceeds the losses below, falls short above
        idx = np.nonzero(both & (f[:-1] > 0) & (f[1:] <= 0))[0]
        if not len(idx):
            idx = np.nonzero(both & (np.sign(f[:-1]) != np.sign(f[1:])))[0]
        if not len(idx):
            return None
        return idx[0] if self.branch == "dense" else idx[-1]

    def lumped_start(self, refine: bool = True):
        """The uniform state (nu, T, S, s_b, s_t) of the lumped balance: the
        sign change of f from + to - (a stable balance; any sign change if
        there is none) at the lowest T for ``branch="dense"``, the highest
        for ``"dilute"``, linearly interpolated in ln T; raises
        ConvergenceError("no_positive_solution") when f has one sign at every
        state of the scan."""
        tt, nu, T = self._scan_states()
        f, S, sb, st = self.lumped_balance(nu, T)
        i = self._bracket(f)
        if i is None:
            ok = np.isfinite(f)
            fo = f[ok]
            if len(fo) and np.all(fo < 0):
                raise ConvergenceError(
                    "no positive-temperature solution: at every uniform temperature the walls "
                    "and the shear work supply less energy than the flow and the walls dissipate "
                    f"(walls {self.bottom.name}/{self.top.name}, U = {self.U:g}); e.g. a wall "
                    "without friction (specularity 0) cannot shear the flow",
                    "no_positive_solution")
            if len(fo) and np.all(fo > 0):
                raise ConvergenceError(
                    "no steady positive-temperature solution: at every uniform state scanned "
                    f"(T from {np.min(T):.3g} to {np.max(T):.3g}) the shear work and the walls "
                    "supply more energy than the flow and the walls dissipate (as with elastic "
                    "particles and elastic walls, e = e_w = 1)", "no_positive_solution")
            raise ConvergenceError("no uniform start: the lumped energy balance is not finite",
                                   "no_positive_solution")
        # refine inside the bracket (one more vectorised scan), then interpolate;
        # refine=False: the start of refine_start, which needs no more
        if refine:
            tr, nur, Tr = self._scan_states(np.linspace(tt[i], tt[i + 1], 17))
            fr, Sr, sbr, str_ = self.lumped_balance(nur, Tr)
            j = self._bracket(fr)
            if j is not None:
                tt, nu, T, f, S, sb, st, i = tr, nur, Tr, fr, Sr, sbr, str_, j
        t = f[i] / (f[i] - f[i + 1])

        def lerp(a, log=False):
            if log:
                return math.exp(math.log(a[i]) + t * (math.log(a[i + 1]) - math.log(a[i])))
            return float(a[i] + t * (a[i + 1] - a[i]))
        T0 = lerp(T, log=True)
        if self.volume:
            nu0 = self.nu_mean
        else:   # interpolated in the logit of nu (Newton makes it consistent with T0)
            lg = _logit(nu, self.nu_max)
            nu0 = float(self.nu_max / (1.0 + math.exp(-lerp(lg))))
        return nu0, T0, lerp(S), lerp(sb), lerp(st)

    def initial_guess(self, refine: bool = True):
        nu0, T0, S0, sb0, st0 = self.lumped_start(refine)
        self._warm(nu0)
        x = np.empty(self.nunk)
        x[:self.ncore] = self._core_start(nu0, T0)
        x[self.iS] = S0
        x[self.ncore] = sb0
        x[self.ncore + 1] = st0
        if self.volume:
            x[-1] = math.log(float(self.closure.pressure(np.array([nu0]), np.array([T0]))[0]))
        return x


class WallCouetteProblem(_WallProblem):
    """General path (any closure): wraps :class:`~granmc.flow.problems.CouetteProblem`,
    unknowns ``[ln T (n), s (n), S, s_b, s_t (, ln N)]``."""

    path = "general"

    def _make_core(self, N):
        return CouetteProblem(self.closure, gap=self.gap, n=self.n, z0=-0.5 * self.gap,
                              dU=2.0 * self.U, Qb=0.0, Qt=0.0, N=1.0 if N is None else N,
                              branch=self.branch, gravity=self.gravity, mode=self.mode,
                              rho_bar=self.rho_bar if self.mode == "mean" else None)

    def nu_of_s(self, s):
        return self.core.nu_of_s(s)

    def fields(self, x):
        return self.core.fields(x[:self.ncore])

    def _core_admissible(self, x):
        return self.core.admissible(x[:self.ncore])

    def _core_start(self, nu0, T0):
        n = self.n
        return np.concatenate([np.full(n, math.log(T0)), np.full(n, float(_logit(nu0, self.nu_max))),
                               [0.0]])

    def wall_nu(self, x):
        n = self.n
        return self.nu_of_s(np.array([x[n], x[2 * n - 1]]))

    def profile_nu(self, x):
        return self.nu_of_s(x[self.n:2 * self.n])

    def _wall_jacobian(self, x, R, rb, rt, N, nu, add):
        n = self.n
        nuw = self.wall_nu(x)
        dnu_ds = nuw * (1.0 - nuw / self.nu_max)
        self._common_jacobian(x, R, rb, rt, N, ([(n, dnu_ds[0])], [(2 * n - 1, dnu_ds[1])]), add)
        if self.volume:
            iN = self.ncore + 2
            y = x[:n]
            p = self.closure.pressure(nu, np.exp(y))
            add(np.arange(n, 2 * n), np.full(n, iN), -p / N)
            add(np.full(n, iN), np.arange(n, 2 * n), self.quad_w * nu * (1.0 - nu / self.nu_max) / self.gap)


class WallScalingCouetteProblem(_WallProblem):
    """Fast path for closures of the scaling form ``a Phi(nu) T^k``: wraps
    :class:`~granmc.flow.problems.ScalingCouetteProblem` (P_zz = N uniform, nu
    eliminated through ``Phi(nu) = N/(a_p T)``), unknowns
    ``[ln T (n), S, s_b, s_t (, ln N)]``.  Same discrete solution as
    :class:`WallCouetteProblem` (tested)."""

    path = "scaling"

    def _make_core(self, N):
        if self.gravity:
            # nu is eliminated through the uniform P_zz = N: the path has no pressure profile
            raise InputError("path='scaling' has no gravity: its unknowns assume P_zz = N "
                             "uniform (use path='general' or 'auto')")
        self._nu_cache = {}
        self._wall_nu_memo = None
        self._nu_w = [None, None]          # the walls' last nu (warm starts of _nu_scalar)
        return ScalingCouetteProblem(self.closure, gap=self.gap, n=self.n, z0=-0.5 * self.gap,
                                     dU=2.0 * self.U, Qb=0.0, Qt=0.0, N=1.0 if N is None else N,
                                     branch=self.branch)

    def _warm(self, nu0):
        self._nu_cache = {(2,): np.full(2, nu0), (self.n,): np.full(self.n, nu0)}
        self._nu_w = [float(nu0), float(nu0)]

    def fields(self, x):
        N = self.N_of(x)
        self.core.Pfix[:] = N
        T = np.exp(x[:self.n])
        return dict(T=T, nu=self.profile_nu(x), P=np.full(self.n, N), S=float(x[self.iS]))

    def _core_admissible(self, x):
        return bool(np.all(np.isfinite(x[:self.n])))

    def _core_start(self, nu0, T0):
        return np.concatenate([np.full(self.n, math.log(T0)), [0.0]])

    def _nu(self, N, y):
        """nu with Phi(nu) = N/(a_p T): safeguarded Newton on ln Phi, warm-started
        from the previous call (the generic inverter of :mod:`granmc.theory.g0`
        costs ~10 ms per call here, more than the rest of a residual)."""
        g0, nm = self.closure.g0, self.nu_max
        target = np.log(N / (self.core.sc.a_p * np.exp(y)) / RHO_P)   # ln(nu^2 g0)
        key = target.shape
        nu = self._nu_cache.get(key)
        if nu is None or not np.all(np.isfinite(nu)):
            nu = g0.nu_from_nu2g0(np.exp(target))
            self._nu_cache[key] = nu
            return nu
        nu = nu.copy()
        lo = np.zeros_like(nu)
        hi = np.full_like(nu, nm)
        for _ in range(100):
            g = g0._value(nu)
            f = np.log(nu * nu * g) - target
            lo = np.where(f < 0, nu, lo)
            hi = np.where(f > 0, nu, hi)
            step = f / (2.0 / nu + g0._derivative(nu) / g)
            new = nu - step
            bad = ~((new > lo) & (new < hi))
            new = np.where(bad, 0.5 * (lo + hi), new)
            done = (np.abs(new - nu) <= 4e-16 * nu) | (np.abs(f) <= 1e-15)
            nu = np.where(done, nu, new)
            if np.all(done):
                break
        else:
            nu = g0.nu_from_nu2g0(np.exp(target))
        self._nu_cache[key] = nu
        return nu

    def wall_nu(self, x):
        key = (self.N_of(x), x[0], x[self.n - 1])
        if self._wall_nu_memo is None or self._wall_nu_memo[0] != key:   # once per residual
            # in floats (~20x cheaper than the array iteration on two values);
            # the walls' nu enters only the wall models' responses
            nus = [self._nu_scalar(k, key[0], float(key[1 + k])) for k in (0, 1)]
            nu = (np.array(nus) if None not in nus else self._nu(key[0], np.array(key[1:])))
            self._wall_nu_memo = (key, nu)
        return self._wall_nu_memo[1]

    def profile_nu(self, x):
        return self._nu(self.N_of(x), x[:self.n])

    # --- the exact discrete start ----------------------------------------------
    # With P_zz = N uniform, c = kappa w = k_hat N and S^2/mu - gamma = c_e w
    # (c_e = S^2/(mu_hat N) - g_hat N), so for given (S, N) the discrete energy
    # rows are LINEAR in w = T^{1/2}: with K = 2 k_hat N, beta = c_e h^2/K and
    # rho = 1 - beta/2 the interior rows are w_{i+1} - 2 rho w_i + w_{i-1} = 0,
    # row 0 is w_1 - rho w_0 = q_b = Q_b h/K and row m = n-1 is
    # w_{m-1} - rho w_m = q_t = Q_t h/K (Q_b, Q_t: the core's flux data).  The
    # interior rows give w_i = w_0 p_i + w_m p_{m-i} with p_i =
    # sin((m-i) theta)/sin(m theta), rho = cos(theta) (sinh for beta < 0,
    # (m-i)/m for beta = 0): a basis that interpolates the wall values, >= 0
    # and without cancellation however steep the profile.  The discrete
    # problem thus reduces to z = (ln T_0, ln T_m, S, s_b, s_t[, ln N]) and
    # the rows 0 and m, the wall rows, the velocity row and the volume row,
    # solved by a small Newton iteration.  Its solution is the discrete
    # solution up to rounding, so the full Newton (which keeps every check)
    # converges in one step from it, as it does from the exact uniform start
    # of specified walls with Q = 0.
    REDUCED_TOL = 1e-13
    REDUCED_ROUNDOFF = 1e-14     # max |R| of the reduced rows at rounding level
    REDUCED_LOG_T_CAP = 3.0      # largest change of ln T_0, ln T_m in one reduced step
    REDUCED_MAX_ITER = 40

    def _reduced_angle(self, beta):
        """The basis's angle: theta with 1 - cos theta = beta/2 (beta > 0), eta
        with cosh eta - 1 = -beta/2 (beta < 0), 0.0 at beta = 0; None where
        m theta >= pi (no positive profile, the lambda >= pi^2 limit)."""
        if beta > 0.0:
            if not beta < 4.0:
                return None
            th = 2.0 * math.asin(0.5 * math.sqrt(beta))       # 1 - cos th = beta/2, exactly
            return th if th * (self.n - 1) < math.pi else None
        if beta < 0.0:
            return 2.0 * math.asinh(0.5 * math.sqrt(-beta))
        return 0.0

    def _reduced_basis(self, beta):
        """p on the vertices for beta (None where theta m >= pi)."""
        i = self._idx
        m = self.n - 1
        ang = self._reduced_angle(beta)
        if ang is None:
            return None
        if beta > 0.0:
            return np.sin((m - i) * ang) / math.sin(m * ang)
        if beta < 0.0:
            # sinh((m-i) et)/sinh(m et), written with decaying exponentials
            return np.exp(-ang * i) * (-np.expm1(-2.0 * ang * (m - i))) / (-math.expm1(-2.0 * ang * m))
        return (m - i) / float(m)

    def _reduced_coeffs(self, beta):
        """(p_1, p_{m-1}, int p dz) in closed form (floats; None where m theta >= pi).
        The trapezoidal integral: sum_j' sin(j theta) = (1 - cos m theta)/(2 tan(theta/2)),
        so int p = h tan(m theta/2)/(2 tan(theta/2)) (tanh for beta < 0, h m/2 at 0)."""
        m, h = self.n - 1, self.h
        ang = self._reduced_angle(beta)
        if ang is None:
            return None
        if beta > 0.0:
            th = ang
            s = math.sin(m * th)
            return (math.sin((m - 1) * th) / s, math.sin(th) / s,
                    h * math.tan(0.5 * m * th) / (2.0 * math.tan(0.5 * th)))
        if beta < 0.0:
            et = ang
            d = -math.expm1(-2.0 * m * et)
            return (math.exp(-et) * -math.expm1(-2.0 * (m - 1) * et) / d,
                    math.exp(-(m - 1) * et) * -math.expm1(-2.0 * et) / d,
                    h * math.tanh(0.5 * m * et) / (2.0 * math.tanh(0.5 * et)))
        return (m - 1) / m, 1.0 / m, 0.5 * h * m

    def _reduced_state(self, z, N_fixed=None):
        """(N, beta) at z."""
        sc, h = self.core.sc, self.h
        vol = self.volume and N_fixed is None
        N = math.exp(float(z[5])) if vol else (self.N_given if N_fixed is None else N_fixed)
        S = float(z[2])
        K = 2.0 * sc.k_hat * N
        return N, (S * S / (sc.mu_hat * N) - sc.g_hat * N) * h * h / K

    def _reduced_profile(self, z, N_fixed=None):
        """w on the vertices at z (None if not positive)."""
        _, beta = self._reduced_state(z, N_fixed)
        p = self._reduced_basis(beta)
        if p is None:
            return None
        w = math.exp(0.5 * float(z[0])) * p + math.exp(0.5 * float(z[1])) * p[::-1]
        return w if np.all(w > 0) and np.all(np.isfinite(w)) else None

    def _reduced_residual(self, z, jac=False, N_fixed=None):
        """Residuals of the reduced problem at z = [ln T_0, ln T_m, S, s_b, s_t(, ln N)]
        and (jac=True) the Jacobian d R/d z; (None, None) where z is
        inadmissible.  In floats: the profile enters rows 0, m and the velocity
        row only through p_1, p_{m-1} and int p (:meth:`_reduced_coeffs`; the
        basis is symmetric, p_{m-i} of the top value), the volume row through
        the vector.  The row scales are those of the first call
        (``self._rscale``), so that R is a fixed row scaling of the equations.
        ``N_fixed``: the pressure-controlled problem at that N (no volume row)."""
        sc, cl, h = self.core.sc, self.closure, self.h
        vol = self.volume and N_fixed is None
        y0, ym, S, sb, st = (float(v) for v in z[:5])
        lnN = float(z[5]) if vol else 0.0
        bad = None, None
        if not (abs(y0) < 700 and abs(ym) < 700 and abs(lnN) < 700):
            return bad
        N, beta = self._reduced_state(z, N_fixed)
        T0, Tm = math.exp(y0), math.exp(ym)
        nu0, num = self._nu_scalar(0, N, y0), self._nu_scalar(1, N, ym)
        if nu0 is None or num is None:
            return bad
        c = self._reduced_coeffs(beta)
        if c is None:
            return bad
        p1, pm1, P = c
        rb = self.bottom.response(nu0, T0, sb, cl)
        rt = self.top.response(num, Tm, st, cl)
        K = 2.0 * sc.k_hat * N
        a = S / (sc.mu_hat * N)
        ce = a * S - sc.g_hat * N
        rho = 1.0 - 0.5 * beta
        Qb, Qt = -float(rb.energy_flux), -float(rt.energy_flux)
        w0, wm = math.sqrt(T0), math.sqrt(Tm)
        w1, wm1 = w0 * p1 + wm * pm1, w0 * pm1 + wm * p1          # w_1, w_{m-1}
        if self._rscale is None:
            e = (self.gap * abs(ce) * 0.5 * (w0 + wm) + abs(Qb) + abs(Qt)) * h / K
            self._rscale = (e if e > 0 else 1.0, N)
        es, Ns = self._rscale
        hk = h / K
        r = [(w1 - rho * w0 - Qb * hk) / es,
             (wm1 - rho * wm - Qt * hk) / es,
             sb / self.u_ref if self.bottom.imposes_velocity else (float(rb.shear_stress) + S) / Ns,
             st / self.u_ref if self.top.imposes_velocity else (float(rt.shear_stress) - S) / Ns,
             (a * (w0 + wm) * P - (2.0 * self.U + st - sb)) / self.u_ref]
        if vol:
            p = self._reduced_basis(beta)
            w = w0 * p + wm * p[::-1]
            if not (np.all(w > 0) and np.all(np.isfinite(w))):
                return bad
            nu = self._nu(N, 2.0 * np.log(w))
            r.append(float(np.dot(self.quad_w, nu)) / self.gap / self.nu_mean - 1.0)
        R = np.array(r)
        if not np.all(np.isfinite(R)):
            return bad
        if not jac:
            return R, None
        # d/d beta of p_1, p_{m-1}, int p by a central difference of the closed
        # forms (the Newton iteration needs its Jacobian to ~1e-8)
        db = 1e-5 * max(abs(beta), 1e-10)
        cp, cm = self._reduced_coeffs(beta + db), self._reduced_coeffs(beta - db)
        if cp is None or cm is None:
            return bad
        dp1, dpm1, dP = ((u - v) / (2.0 * db) for u, v in zip(cp, cm))
        k = len(z)
        J = np.zeros((len(R), k))
        iS = 2
        dbeta = np.zeros(k)
        dbeta[iS] = 2.0 * a * h * h / K
        if vol:
            dbeta[5] = (-a * S - sc.g_hat * N - ce) * h * h / K
        rate = (self._rate_scalar(nu0), self._rate_scalar(num))
        for row, resp, wk, wo, Tk, Q, dwk in ((0, rb, w0, wm, T0, Qb, w0 * dp1 + wm * dpm1),
                                               (1, rt, wm, w0, Tm, Qt, w0 * dpm1 + wm * dp1)):
            # row 0: w_1 - rho w_0 - Q_b h/K; row m: w_{m-1} - rho w_m - Q_t h/K; in both
            # the own wall value has the coefficient p_1, the other one p_{m-1}
            dQ_dy = -(float(resp.dflux_dT) * Tk - float(resp.dflux_dnu) * rate[row])
            J[row, row] = ((p1 - rho) * 0.5 * wk - dQ_dy * hk) / es
            J[row, 1 - row] = pm1 * 0.5 * wo / es
            J[row, 3 + row] = float(resp.dflux_dslip) * hk / es
            J[row] += (dwk + 0.5 * wk) * dbeta / es
            if vol:
                J[row, 5] += (float(resp.dflux_dnu) * rate[row] + Q) * hk / es   # h/K ~ 1/N
        for row, resp, wall, yk, Tk, sgn in ((2, rb, self.bottom, 0, T0, 1.0), (3, rt, self.top, 1, Tm, -1.0)):
            if wall.imposes_velocity:
                J[row, row + 1] = 1.0 / self.u_ref
                continue
            J[row, yk] = (float(resp.dshear_dT) * Tk - float(resp.dshear_dnu) * rate[yk]) / Ns
            J[row, iS] = sgn / Ns
            J[row, row + 1] = float(resp.dshear_dslip) / Ns
            if vol:
                J[row, 5] = float(resp.dshear_dnu) * rate[yk] / Ns
        J[4] = a * (w0 + wm) * dP * dbeta / self.u_ref
        J[4, 0] += a * 0.5 * w0 * P / self.u_ref
        J[4, 1] += a * 0.5 * wm * P / self.u_ref
        J[4, iS] += (w0 + wm) * P / (sc.mu_hat * N) / self.u_ref
        J[4, 3] = 1.0 / self.u_ref
        J[4, 4] = -1.0 / self.u_ref
        if vol:
            J[4, 5] += -a * (w0 + wm) * P / self.u_ref
            pp, pm = self._reduced_basis(beta + db), self._reduced_basis(beta - db)
            if pp is None or pm is None:
                return bad
            dp = (pp - pm) / (2.0 * db)
            rp = self._rate(nu)                        # d nu/d ln(N/T)
            cw_ = self.quad_w * rp * (-2.0 / w) / (self.gap * self.nu_mean)   # d row/d w_i
            J[5, 0] = float(np.dot(cw_, p)) * 0.5 * w0
            J[5, 1] = float(np.dot(cw_, p[::-1])) * 0.5 * wm
            J[5] += float(np.dot(cw_, w0 * dp + wm * dp[::-1])) * dbeta
            J[5, 5] += float(np.dot(self.quad_w, rp)) / (self.gap * self.nu_mean)
        return R, J

    def _rate_scalar(self, nu):
        """Phi/Phi' = nu g0/(2 g0 + nu g0') in floats (d nu/d ln(N/T))."""
        g0 = self.closure.g0
        g = float(g0._value(nu))
        return nu * g / (2.0 * g + nu * float(g0._derivative(nu)))

    def _nu_scalar(self, k, N, y):
        """nu with Phi(nu) = N/(a_p e^y) in floats (the walls' nu in the reduced
        iteration; the safeguarded Newton of :meth:`_nu`, warm-started from
        the last value at wall k), or None."""
        g0, nm = self.closure.g0, self.nu_max
        try:
            target = math.log(N / (self.core.sc.a_p * math.exp(y)) / RHO_P)
        except (ValueError, OverflowError, ZeroDivisionError):
            return None
        nu = self._nu_w[k]
        if nu is None or not 0.0 < nu < nm:
            nu = float(g0.nu_from_nu2g0(np.array([math.exp(target)]))[0])
            self._nu_w[k] = nu
            return nu
        lo, hi = 0.0, nm
        for _ in range(100):
            g = float(g0._value(nu))
            f = math.log(nu * nu * g) - target
            if f < 0:
                lo = nu
            elif f > 0:
                hi = nu
            new = nu - f / (2.0 / nu + float(g0._derivative(nu)) / g)
            if not lo < new < hi:
                new = 0.5 * (lo + hi)
            if abs(new - nu) <= 4e-16 * nu or abs(f) <= 1e-15:
                self._nu_w[k] = nu
                return nu
            nu = new
        return None

    def has_reduced_start(self) -> bool:
        # two specified walls: their solve stays the one before (bit for bit)
        return not (self.bottom.imposes_velocity and self.top.imposes_velocity)

    def refine_start(self, x0):
        """The exact discrete start (see above) from the lumped start x0, or
        None if the reduced iteration does not converge (the solver then
        starts from the lumped start).  Volume control: Newton on ln N for
        the volume row, the other rows solved at each ln N (nonlinear
        elimination; the lumped state can lie beyond lambda = pi^2 at fixed
        volume, where the 6-unknown iteration cannot start)."""
        n, nc, iS = self.n, self.ncore, self.iS
        self._idx = np.arange(n)
        z = np.array([x0[0], x0[n - 1], x0[iS], x0[nc], x0[nc + 1]])
        scale = np.array([1.0, 1.0, max(abs(z[2]), 1e-300), max(abs(self.U), 1e-300),
                          max(abs(self.U), 1e-300)])
        if not self.volume:
            z = self._reduced_newton(z, scale, None)
            return None if z is None else self._reduced_x(z)
        # the derivative of the volume row along the solution of the other rows
        # is the Schur complement of the reduced Jacobian (invariant to the
        # other rows' scaling)
        lnN = float(x0[-1])
        for _ in range(self.REDUCED_MAX_ITER):
            z = self._reduced_newton(z, scale, math.exp(lnN))
            if z is None:
                return None
            self._rscale = None
            zf = np.append(z, lnN)
            R, J = self._reduced_residual(zf, True)
            if R is None:
                return None
            g = float(R[5])
            if abs(g) < self.REDUCED_ROUNDOFF:
                return self._reduced_x(zf)
            try:
                dg = float(J[5, 5] - J[5, :5] @ np.linalg.solve(J[:5, :5], J[:5, 5]))
            except np.linalg.LinAlgError:
                return None
            dl = -g / dg
            if not math.isfinite(dl):
                return None
            dl = max(-0.5, min(0.5, dl))          # at most a factor e^0.5 in N per step
            lnN += dl
            if abs(dl) < self.REDUCED_TOL:
                z = self._reduced_newton(z, scale, math.exp(lnN))
                return None if z is None else self._reduced_x(np.append(z, lnN))
        return None

    def _reduced_newton(self, z, scale, N_fixed):
        """Damped Newton on the reduced problem (at N_fixed, see
        :meth:`_reduced_residual`) from z; the solution z or None."""
        self._rscale = None
        R, J = self._reduced_residual(z, True, N_fixed)
        if R is None:
            # e.g. a lumped state beyond lambda = pi^2 (no positive profile at
            # its S): start from the S that balances production and
            # dissipation (c_e = 0, a linear profile) instead
            sc = self.core.sc
            N = self._reduced_state(z, N_fixed)[0]
            z = z.copy()
            z[2] = math.copysign(N * math.sqrt(sc.mu_hat * sc.g_hat), z[2])
            R, J = self._reduced_residual(z, True, N_fixed)
            if R is None:
                return None
        for _ in range(self.REDUCED_MAX_ITER):
            if np.max(np.abs(R)) < self.REDUCED_ROUNDOFF:
                return z
            try:
                d = -np.linalg.solve(J, R)
            except np.linalg.LinAlgError:
                return None
            if not np.all(np.isfinite(d)):
                return None
            f0 = float(np.linalg.norm(R))
            big = float(np.max(np.abs(d[:2])))        # ln T steps capped as in Newton
            t = min(1.0, self.REDUCED_LOG_T_CAP / big) if big > 0 else 1.0
            for _ in range(30):
                Rt, Jt = self._reduced_residual(z + t * d, True, N_fixed)
                if Rt is not None and float(np.linalg.norm(Rt)) <= (1.0 - 1e-4 * t) * f0:
                    break
                t *= 0.5
            else:
                return z if f0 < 1e-13 else None
            step = t * d
            z, R, J = z + step, Rt, Jt
            if np.max(np.abs(step) / scale) < self.REDUCED_TOL or np.max(np.abs(R)) < self.REDUCED_ROUNDOFF:
                return z
        return None

    def _reduced_x(self, z):
        """The full unknowns of the reduced solution z (None if its profile is not positive)."""
        w = self._reduced_profile(z)
        if w is None:
            return None
        x = np.empty(self.nunk)
        x[:self.n] = 2.0 * np.log(w)
        x[self.iS] = z[2]
        x[self.ncore], x[self.ncore + 1] = z[3], z[4]
        if self.volume:
            x[-1] = z[5]
        return x

    def _rate(self, nu):
        """d nu / d ln(N/T) at fixed ..., = Phi/Phi' (Phi(nu) = N/(a_p T))."""
        g0 = self.closure.g0
        return phi(nu, g0) / dphi_dnu(nu, g0)

    def _wall_jacobian(self, x, R, rb, rt, N, nu, add):
        n, nc, h = self.n, self.ncore, self.h
        nuw = self.wall_nu(x)
        r = self._rate(nuw)
        dnu = [[(0, -r[0])], [(n - 1, -r[1])]]       # d nu/d ln T = -Phi/Phi'
        if self.volume:
            iN = nc + 2
            dnu[0].append((iN, r[0]))                 # d nu/d ln N = +Phi/Phi'
            dnu[1].append((iN, r[1]))
        self._common_jacobian(x, R, rb, rt, N, dnu, add)
        if not self.volume:
            return
        sc = self.core.sc
        y, S = x[:n], x[self.iS]
        w = np.exp(0.5 * y)
        prod = S * S * w / (sc.mu_hat * N)
        gam = sc.g_hat * N * w
        b = np.zeros(n)
        b[0] = 2.0 / h * float(rb.energy_flux)
        b[-1] = 2.0 / h * float(rt.energy_flux)
        Fpart = R[:n] - prod + gam - b               # the conduction part, proportional to N
        add(np.arange(n), np.full(n, iN), Fpart - prod - gam)
        add(self.iS, iN, -(R[self.iS] + self.core.dU))   # int S/mu ~ 1/N
        rp = self._rate(nu)
        add(np.full(n, iN), np.arange(n), -self.quad_w * rp / self.gap)
        add(iN, iN, float(np.dot(self.quad_w, rp)) / self.gap)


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


def _solve_walls(prob: _WallProblem, policy: NewtonPolicy):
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
                        stability: str | None = "pressure") -> ShearResult:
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
        As :func:`granmc.flow.shear.solve_couette`.
    path : {"auto", "scaling", "general"}
        ``"scaling"`` (:class:`WallScalingCouetteProblem`) needs a closure of
        the scaling form and no gravity; ``"auto"`` picks it where it applies.
    G : float
        Gravitational acceleration along -z (>= 0; default none).  The
        momentum balance (44) becomes ``P_zz' = -rho G`` with N = P_zz at the
        bottom wall, which must be given (pressure control): ``density="mean"``
        takes the seed's (51), rho = ``rho_bar`` given, ``"full"`` the exact
        rho = rho_p nu(z) (rho_bar reported).  The walls still move at -U and
        +U (the gravity solver of :mod:`granmc.flow.shear` holds its bottom
        plate at rest instead).  Solved by continuation in G from the
        gravity-free solution between the same walls, on the general path.
    stability : {"pressure", "volume"} or None
        Test the solution's linear stability under that vertical control
        (:mod:`granmc.flow.stability`, with the walls' traction and energy flux
        in the wall half cells), on the coarsest grid of 31, 61, ... points
        that resolves it (:func:`wall_stability`): ``result.branches`` holds
        the one state with its verdict, and a state that is not stable carries
        ``unstable-steady-state`` (or ``marginal-stability``).  The search for
        other steady states is not run between wall models.  None: no test.

    Returns
    -------
    ShearResult
        With ``walls = {"bottom": {...}, "top": {...}}`` (model, parameters,
        slip, T, nu, shear_stress, energy_flux) and ``nu_mean``.  With two
        ``SpecifiedWall`` of equal Q and pressure control this is
        :func:`~granmc.flow.shear.solve_couette` bit for bit.

    Raises
    ------
    InputError
        Bad input (one line naming the parameter and its range).
    ConvergenceError
        ``"no_positive_solution"`` when no positive-temperature solution exists
        (e.g. walls that cannot shear the flow), ``"packing"``, or no convergence.
    """
    if top is None:
        top = bottom
    for name, w in (("bottom", bottom), ("top", top)):
        if not isinstance(w, WallModel):
            raise InputError(f"{name} must be a granmc.flow.walls.WallModel, got {type(w).__name__}")
    if (N is None) == (nu_mean is None):
        raise InputError("give exactly one of N and nu_mean (N: pressure control, nu_mean: "
                         "volume control)" + ("; got both" if N is not None else "; got neither"))
    if not isinstance(closure, Closure):
        raise InputError(f"closure must be a granmc.flow.closures.Closure, got {type(closure).__name__}")
    if nu_mean is not None:
        nu_mean = check_real("nu_mean", nu_mean, lo=0.0, hi=closure.g0.nu_max, lo_open=True,
                             hi_open=True)
    gap, U, Nc, n, policy = _sol.check_common(closure, L, U, 1.0 if N is None else N, points, tol,
                                          max_iter, path, policy, branch)
    N = None if N is None else Nc
    bottom.check_gap(gap)
    top.check_gap(gap)
    G, rho_bar = _check_gravity(closure, G, density, rho_bar, N, gap, path)
    if stability is not None and stability not in CONTROLS:
        raise InputError(f"stability must be one of {', '.join(CONTROLS)} or None; got {stability!r}")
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
    Prob = WallScalingCouetteProblem if scaling else WallCouetteProblem
    prob = Prob(closure, gap=gap, n=n, U=U, bottom=bottom, top=top, N=N, nu_mean=nu_mean,
                branch=branch, gravity=G, density=density, rho_bar=rho_bar)
    try:
        if G:
            flat = prob.with_gravity(0.0)
            start = _solve_walls(flat, policy)[:2]
            x, it, res = _continue(lambda th: prob.with_gravity(th * G), 0.0, policy,
                                   "gravity from the gravity-free solution", start=start)
        else:
            x, it, res = _solve_walls(prob, policy)
    except ConvergenceError as exc:
        xe = exc.details.get("x")
        try:
            with np.errstate(all="ignore"):
                nu = None if xe is None else prob.profile_nu(xe)
        except (InputError, ValueError):
            nu = None
        if nu is not None:
            if np.max(nu) > prob.nu_max * (1.0 - 1e-6):
                raise ConvergenceError(
                    f"no solution below the packing limit: the iterate reached nu = "
                    f"{np.max(nu):.6g} at the g0 model's divergence nu_max = {prob.nu_max:g} "
                    f"({closure.g0.name}) ({exc})", "packing") from None
        raise
    rb, rt = prob.wall_responses(x)
    prob.N = prob.N_of(x)
    prob.Qb, prob.Qt = -float(rb.energy_flux), -float(rt.energy_flux)
    sb, st = float(x[prob.ncore]), float(x[prob.ncore + 1])
    r = _sol.finish(prob, x, it, res, policy, u0=-U + sb, t0=t0, inputs=inputs)
    r.path = prob.path
    S = r.S
    r.walls = {
        "bottom": _wall_record(bottom, closure, rb, sb, r.T[0], r.nu[0],
                               -S if bottom.imposes_velocity else rb.shear_stress, rb.energy_flux),
        "top": _wall_record(top, closure, rt, st, r.T[-1], r.nu[-1],
                            S if top.imposes_velocity else rt.shear_stress, rt.energy_flux)}
    r.nu_mean = _gap_mean(r.z, r.nu)
    if stability is not None:
        _attach_stability(r, prob, x, stability, policy)
    if propagate:
        r = _sol.with_stderr(closure, r, lambda c: solve_couette_walls(
            c, L=gap, U=U, bottom=bottom, top=top, N=N, nu_mean=nu_mean, points=n,
            propagate=False, path=path, policy=policy, branch=branch, G=G, density=density,
            rho_bar=rho_bar, stability=None))
    r.seconds = time.perf_counter() - t0
    return r


def _interpolate(to: _WallProblem, frm: _WallProblem, x):
    """The unknowns x of ``frm`` on the grid of ``to`` (same walls and load)."""
    return np.concatenate([to.core.interpolate(frm.core, x[:frm.ncore]), x[frm.ncore:]])


def wall_stability(prob: _WallProblem, x, *, control: str = "pressure",
                   policy: NewtonPolicy | None = None, points: int = _br.COARSE_POINTS):
    """Linear stability of the solution x of a wall problem.

    As :func:`granmc.flow.branches.stability_on_grid` does for the plates: on
    the coarsest grid of ``points``, 2 points - 1, ... vertices on which
    Newton from the interpolated solution converges and resolves the profile
    (else on the problem's own grid), with the walls' models in the wall half
    cells of the time-dependent system (:class:`~granmc.flow.stability.TimeDependentCouette`).
    """
    policy = policy or NewtonPolicy()
    pb, xb = _br.coarsest_resolved(prob, x, policy=policy, points=points,
                                   coarse=lambda n: prob._with(n=n),
                                   interpolate=lambda pc: _interpolate(pc, prob, x))
    f = pb.fields(xb)
    T, nu, S = f["T"], f["nu"], f["S"]
    up = S / pb.closure.shear_viscosity(nu, T)
    u = -pb.U + float(xb[pb.ncore]) + np.concatenate(
        [[0.0], np.cumsum(0.5 * pb.h * (up[1:] + up[:-1]))])
    P = np.asarray(f["P"], float) * np.ones(pb.n)
    return stability_of_state(pb.closure, pb.z, nu, u, T, Qb=0.0, Qt=0.0, N=pb.N_of(xb),
                              gravity=pb.gravity, mode=pb.mode, rho_bar=pb.rho_bar,
                              P_zz=P if pb.mode != "full" else None, control=control,
                              bottom=pb.bottom, top=pb.top, wall_speeds=(-pb.U, pb.U))


def _attach_stability(r: ShearResult, prob: _WallProblem, x, control: str, policy) -> None:
    ts = time.perf_counter()
    st = wall_stability(prob, x, control=control, policy=policy)
    b = _br.make_branch(r, st, "default solve")
    b.returned = True
    r.branches = [b]
    info = _br.BranchSearch(method="none", search="none", guarantee=(
        "no search: between wall models only the solution found is tested for stability"))
    info.coarse_points = st.points
    info.seconds = time.perf_counter() - ts
    r.branch_search = info.to_dict()
    r.warnings = list(r.warnings) + _sol.stability_warnings(b, control)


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
