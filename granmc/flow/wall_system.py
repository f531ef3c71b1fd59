"""The discrete plane-Couette problem between wall models (residual and Jacobian, no solver).

The gravity-free or gravity problem of :mod:`granmc.flow.discrete` (z in
[-L/2, L/2], walls moving at -U (bottom) and +U (top) in x), with each wall's
boundary conditions given by a wall model (:mod:`granmc.flow.walls`) instead of
the imposed u and q_z of eqs (57)-(58):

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
  (second order, the scheme of :mod:`granmc.flow.discrete`);
* load: pressure control (N given: P_zz = N (59), or N on the bottom wall
  with gravity) or volume control (``nu_mean``, the trapezoidal gap average
  of nu, given; ln N an unknown).

A wall that imposes the velocity (``SpecifiedWall``) sets its slip to zero.
The problems wrap those of :mod:`granmc.flow.discrete`, whose rows they reuse
with the wall fluxes, the velocity jump and N set from the current iterate,
and add the slip, wall and volume rows and their Jacobian entries:
:class:`WallCouetteSystem` (general path, any closure, gravity too) wraps
:class:`~granmc.flow.discrete.CouetteSystem`; the scaling path's
:class:`~granmc.flow.wall_scaling.WallScalingCouetteSystem` wraps
:class:`~granmc.flow.discrete.ScalingCouetteSystem`.  Derivation,
conventions and checks: ``docs/walls.md``.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp

from .closures import Closure
from .discrete import CouetteSystem, _logit
from .walls import WallModel
from ..errors import ConvergenceError

__all__ = ["WallSystem", "WallCouetteSystem"]


class WallSystem:
    """What both discretisations share: the slip, wall and volume rows, the
    norms and the lumped start (see the module docstring).

    Unknowns ``x = [core unknowns, s_b, s_t]`` plus ``ln N`` with volume
    control, where the core unknowns are those of the wrapped problem of
    :mod:`granmc.flow.discrete` (``[ln T, s, S]`` or ``[ln T, S]``).  Rows:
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
        closure = kw.pop("closure", self.closure)
        d.update(kw)
        return type(self)(closure, **d)

    def with_gap(self, gap):
        return self._with(gap=gap)

    def with_walls(self, bottom, top):
        return self._with(bottom=bottom, top=top)

    def with_gravity(self, gravity):
        return self._with(gravity=gravity)

    # --- the mirror symmetry and steps along a mode (granmc.flow.branches) -------
    def symmetric(self) -> bool:
        """Whether the problem is its own mirror image under the half-turn
        (x, z) -> (-x, -z): no gravity and the same wall model at both walls."""
        return self.gravity == 0.0 and self.bottom == self.top

    def mirror(self, x):
        """The mirror image of x: the core's profiles reversed, S kept, and the
        slips swapped with their signs (s = u_flow - u_wall: s_b' = -s_t)."""
        x = np.array(x, float)
        x[:self.ncore] = self.core.mirror(x[:self.ncore])
        sb, st = x[self.ncore], x[self.ncore + 1]
        x[self.ncore], x[self.ncore + 1] = -st, -sb
        return x

    def perturbed(self, x, dlnT, dnu):
        """x with its profiles moved by ``dlnT`` and ``dnu`` (the slips kept)."""
        x = np.array(x, float)
        x[:self.ncore] = self.core.perturbed(x[:self.ncore], dlnT, dnu)
        return x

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
        nc, iS = self.ncore, self.iS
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
        with np.errstate(over="ignore"):      # inf for a trial step far out: halved, quietly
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
        return self._root_state(i, f, nu, T, S, sb, st)

    def _root_state(self, i, f, nu, T, S, sb, st):
        """``(nu0, T0, S0, sb0, st0)`` at the sign change of f between scan
        states i and i + 1, interpolated linearly (T in ln T, nu in its logit:
        Newton makes them consistent)."""
        t = f[i] / (f[i] - f[i + 1])

        def lerp(a, log=False):
            if log:
                return math.exp(math.log(a[i]) + t * (math.log(a[i + 1]) - math.log(a[i])))
            return float(a[i] + t * (a[i + 1] - a[i]))
        T0 = lerp(T, log=True)
        if self.volume:
            nu0 = self.nu_mean
        else:
            lg = _logit(nu, self.nu_max)
            nu0 = float(self.nu_max / (1.0 + math.exp(-lerp(lg))))
        return nu0, T0, lerp(S), lerp(sb), lerp(st)

    def initial_guess(self, refine: bool = True):
        return self._start(*self.lumped_start(refine))

    def _start(self, nu0, T0, S0, sb0, st0):
        """The unknowns of the uniform state (nu0, T0) with shear stress S0 and slips."""
        self._warm(nu0)
        x = np.empty(self.nunk)
        x[:self.ncore] = self._core_start(nu0, T0)
        x[self.iS] = S0
        x[self.ncore] = sb0
        x[self.ncore + 1] = st0
        if self.volume:
            x[-1] = math.log(float(self.closure.pressure(np.array([nu0]), np.array([T0]))[0]))
        return x

    # --- the steady-state search's interface (granmc.flow.branches), as for the plates
    def lumped_starts(self, grid: int = 801) -> list:
        """Uniform starts at every sign change of the lumped balance along the scan
        of :meth:`WallSystem._scan_states` (``grid`` states), densest first,
        each interpolated linearly between its two scan states."""
        lo, hi = ((-40.0, 40.0) if self.volume else (24.0, -16.0))
        tt, nu, T = self._scan_states(np.linspace(lo, hi, grid))
        f, S, sb, st = self.lumped_balance(nu, T)
        ok = np.isfinite(f)
        idx = np.nonzero(ok[:-1] & ok[1:] & (np.sign(f[:-1]) * np.sign(f[1:]) < 0))[0]
        out = []
        for i in idx:
            state = self._root_state(i, f, nu, T, S, sb, st)
            out.append((state[0], self._start(*state)))
        out.sort(key=lambda a: -a[0])
        return [(f"lumped start {k + 1} of {len(out)} (nu = {nu0:.3g})", x)
                for k, (nu0, x) in enumerate(out)]

    def deflation_weights(self, r):
        """1/n on the profile unknowns (RMS differences), 1/S^2 on S and
        1/U_ref^2 on the slips (relative differences), 1 on ln N."""
        w = np.full(len(r), 1.0 / self.n)
        w[self.iS] = 1.0 / max(r[self.iS] * r[self.iS], 1e-300)
        w[self.ncore:self.ncore + 2] = 1.0 / (self.u_ref * self.u_ref)
        if self.volume:
            w[-1] = 1.0
        return w

    def from_grid(self, other, x):
        """The unknowns x of ``other`` (same walls and load) on this grid."""
        return np.concatenate([self.core.interpolate(other.core, x[:other.ncore]), x[other.ncore:]])

    def with_points(self, n):
        return self._with(n=n)


class WallCouetteSystem(WallSystem):
    """General path (any closure): wraps :class:`~granmc.flow.discrete.CouetteSystem`,
    unknowns ``[ln T (n), s (n), S, s_b, s_t (, ln N)]``."""

    path = "general"

    def _make_core(self, N):
        return CouetteSystem(self.closure, gap=self.gap, n=self.n, z0=-0.5 * self.gap,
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
