"""Linear stability of a steady plane-Couette state.

The time-dependent balance laws of the seed paper -- mass (26), momentum
(27) and fluctuation energy (31) -- restricted to plane Couette geometry
(every field a function of z and t only; velocity (u(z, t), 0, w(z, t))):

* mass        d rho/dt + d(rho w)/dz = 0,                         rho = rho_p nu
* x-momentum  rho (du/dt + w u_z) = d S/dz,                       S = -P_xz = mu u_z
* z-momentum  rho dw/dt = -d P_zz/dz - rho G,                     P_zz = p - (zeta + 4 mu/3) w_z
* energy      3/2 rho (dT/dt + w T_z) = S u_z - P_zz w_z + d(kappa T_z)/dz - gamma

(zeta the bulk viscosity where the closure defines one, else 0; gamma at
tr D = 0, the closures' (49)).  They are discretised on the vertex grid of the
steady solver (:mod:`granmc.flow.discrete`) so that a discrete steady state
of :class:`~granmc.flow.discrete.CouetteSystem` is an exact equilibrium of
the semi-discrete system ``M(X) dX/dt = F(X)``:

* nu, T at the vertices, cells of width h (h/2 at the walls);
* w at the faces (w = 0 at the walls: impermeable), mass flux rho_f w_f with
  rho_f the face mean;
* u at the interior vertices (u = wall speed at the walls), face stress
  S_f = mu_f (u_{i+1} - u_i)/h with mu_f the harmonic mean -- the steady
  solver's trapezoid U = int S/mu dz is exactly this;
* the vertex production S_i^2/mu_i with S_i the mean of the adjacent face
  stresses (the steady solver's S^2/mu);
* the conduction fluxes F_{i+1/2} = (c_i + c_{i+1})(w_{i+1} - w_i)/h of the
  steady solver, the prescribed fluxes in the wall half cells;
* z-momentum at the faces: (P_{i+1} - P_i)/h + rho_f G, the steady solver's
  hydrostatic recursion (``"full"``), rho_bar G for the paper's mean-density
  approximation (51), nothing for G = 0.

Three controls of the vertical direction (``control``), the ways a shear cell
is held:

``"lid"`` (default where N is given)
    The bottom wall fixed, the top wall a massless lid carrying the load N
    (the top value of the steady P_zz): mass is conserved and the gap L(t) is
    free, as in an annular cell under a dead load or a DEM cell with a servo
    wall.  The grid stretches with the gap, z = z0 + xi L(t) with xi fixed,
    so every advection is relative to it (w - xi dL/dt) and d(nu V)/dt picks
    up -nu V W / L; the lid's velocity W = dL/dt follows from its balance
    P_zz = N in the top half cell, P_zz = p - eta (W - w_{n-3/2}) / V_{n-1},
    eta = zeta + 4 mu / 3; the compression work -P_zz w_z is in the energy.
    A dilation widens the gap and lowers the shear rate (u' ~ 1/L), which the
    reservoir model misses.  Checked against the homogeneous dilation's
    closed form (tests/test_lid.py), to which the uniform mode tends as L^2.
``"volume"`` (default where nu_mean is given)
    Both plates fixed and impermeable: mass is conserved, N is an outcome.
    The state of a closed shear cell of gap L.  The linear system then has an
    exact zero eigenvalue whose eigenvector changes the total mass (the
    neighbouring steady state of another mass); it is not a motion of the
    closed cell and is discarded (every other eigenvector carries no mass).
    The lid control has the same mass mode, discarded the same way.
``"reservoir"``
    Every datum of the steady problem held fixed: the gap L, the wall speeds,
    the wall fluxes and the normal stress, which stays at its steady profile
    (P_zz = N, the hydrostatic profile, or (51)) at every instant; material is
    exchanged with a reservoir at that pressure (no mass equation, no w).  The
    pressure rows are constraints (zero rows of the mass matrix: infinite
    eigenvalues, discarded).  The uniform mode of this system is the
    one-line argument of docs/couette.md: a uniform state is stable to it
    where heating minus dissipation falls as nu grows along the isobar.  No
    real cell works this way; it is kept for comparison (it was called
    "pressure").

Left out: the vertical advection of vertical momentum, rho w w_z (second
order in w: no effect on the linear stability; in the time-dependent solver
an error of that order).

The Jacobian A = dF/dX at the steady state is computed by coloured central
differences (the stencil reaches one vertex; colours three apart), and the
generalised eigenproblem ``A v = s M v`` is solved densely (the reservoir's
constraint rows eliminated first; :func:`scipy.linalg.eigvals`).  Stable iff every kept eigenvalue has Re s < 0.
The derivation and the checks are in ``docs/couette.md`` ("Steady states and
their stability").
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
from scipy.sparse.linalg import eigs, splu

from .closures import RHO_P, Closure
from ..errors import InputError

__all__ = ["CONTROLS", "check_control", "Stability", "TimeDependentCouette", "linear_stability",
           "stability_of_state", "system_of_result", "mode_profiles"]

CONTROLS = ("lid", "volume", "reservoir")

# eigenvalues with |Re s| below this fraction of the spectral scale count as zero
# (neither stable nor unstable): reported, and treated as not stable
_ZERO_RTOL = 1e-12
_MARGINAL_RTOL = 1e-9


@dataclass
class Stability:
    """Outcome of :func:`linear_stability`.

    Attributes
    ----------
    stable : bool
        Every kept eigenvalue has Re s < 0.
    leading_eigenvalue : complex
        The kept eigenvalue of largest real part (units 1/time, reduced).
    leading_mode : str
        Which field dominates its eigenvector and how many nodes it has,
        e.g. ``"T, 0 nodes, real"``.
    eigenvalues : ndarray
        Kept eigenvalues, largest real part first.
    control : str
        ``"lid"``, ``"volume"`` or ``"reservoir"`` (module docstring).
    points : int
        Grid vertices of the eigenproblem.
    discarded : int
        Eigenvalues discarded (infinite ones of the constraint rows, the
        mass mode of the volume control).
    method : str
        ``"dense"`` (every eigenvalue), ``"sparse (k nearest 0)"`` or, on a
        grid check's refined grid, ``"tracked (k leading of the n-point grid)"``
        (only the eigenvalues continuing the coarser grid's k leading ones).
    """

    stable: bool
    leading_eigenvalue: complex
    leading_mode: str
    eigenvalues: np.ndarray
    control: str
    points: int
    discarded: int = 0
    method: str = "dense"
    vector: dict = field(default_factory=dict, repr=False)
    marginal: bool = False      # not stable, but the leading Re s is zero to rounding
    resolution: list = field(default_factory=list)    # (points, leading Re s) per grid checked
    settled: bool = True        # the verdict agreed on a refined grid (granmc.flow.branches)


#: the Jacobian's colouring of each layout of the unknowns (TimeDependentCouette._colouring)
_COLOURINGS: dict = {}


class TimeDependentCouette:
    """The semi-discrete time-dependent Couette system ``M(X) dX/dt = F(X)``.

    Parameters
    ----------
    closure : Closure
    z : ndarray
        Uniform vertex grid (the steady solution's).
    u_bottom, u_top : float
        Wall speeds.
    Qb, Qt : float
        Energy fluxes leaving through the bottom and the top wall.
    N : float
        Normal stress (at the bottom plate with gravity).
    gravity, mode, rho_bar :
        As :class:`~granmc.flow.discrete.CouetteSystem`.
    control : {"lid", "volume", "reservoir"}
    P_ref : ndarray, optional
        Steady P_zz profile (held by the ``"reservoir"`` control; its top value is
        the lid's load).
    lid_load : float, optional
        The load on the lid (default: the top value of ``P_ref``, else N).
    bottom, top : WallModel, optional
        Wall models (:mod:`granmc.flow.walls`) in place of the plates.  A wall
        that does not impose the velocity makes the velocity of its vertex an
        unknown, whose half cell feels the flow's face stress and the wall's
        traction ``tau(nu_w, T_w, u_w - u_wall)``:
        ``rho V du_0/dt = S_{1/2} + tau_b`` and
        ``rho V du_{n-1}/dt = -S_{n-3/2} + tau_t`` (the steady solver's wall
        rows tau_b = -S, tau_t = S); its energy flux into the flow replaces
        the prescribed one in the wall half cell.  ``u_bottom, u_top`` are
        then the walls' own speeds, and ``Qb, Qt`` are not used at a wall
        that has a model.
    """

    def __init__(self, closure: Closure, z, *, u_bottom, u_top, Qb, Qt, N, gravity=0.0,
                 mode="none", rho_bar=None, control="lid", P_ref=None, bottom=None,
                 top=None, lid_load=None):
        check_control("control", control)
        self.closure, self.control = closure, control
        self.bottom, self.top = bottom, top
        free_b = bottom is not None and not bottom.imposes_velocity
        free_t = top is not None and not top.imposes_velocity
        # the vertices whose velocity is an unknown
        self.u_lo, self.u_hi = (0 if free_b else 1), (len(z) if free_t else len(z) - 1)
        self.z = np.asarray(z, float)
        self.n = n = len(self.z)
        self.h = float(self.z[1] - self.z[0])
        self.ub, self.ut, self.Qb, self.Qt, self.N = u_bottom, u_top, Qb, Qt, N
        self.gravity, self.mode, self.rho_bar = gravity, mode, rho_bar
        V = np.full(n, self.h)
        V[0] = V[-1] = 0.5 * self.h
        self.V = V
        self.P_ref = None if P_ref is None else np.asarray(P_ref, float)
        self.moving = control in ("volume", "lid")     # w is an unknown, mass is conserved
        if control == "lid":
            if lid_load is None:
                if mode == "full" and self.P_ref is None:
                    raise InputError("the lid control with the full density needs lid_load, the "
                                     "steady P_zz at the top wall")
                lid_load = N if mode == "none" else float(self.P_ref[-1])
            self.lid_load = float(lid_load)
            self.gap0 = float(self.z[-1] - self.z[0])
            self.xi = (self.z - self.z[0]) / self.gap0       # the mapped coordinate, fixed
        # blocks of X: nu (n), u (interior vertices, and a wall's with a wall model),
        # [w (n-1) faces,] T (n) [, L (the gap, lid control)]
        nu_u = self.u_hi - self.u_lo
        sizes = ([("nu", n), ("u", nu_u)] + ([("w", n - 1)] if self.moving else []) + [("T", n)]
                 + ([("L", 1)] if control == "lid" else []))
        self.blocks, off = {}, 0
        for name, m in sizes:
            self.blocks[name] = slice(off, off + m)
            off += m
        self.size = off
        pos = np.empty(off, int)
        for name, m in sizes:
            pos[self.blocks[name]] = np.arange(m) + (self.u_lo if name == "u" else
                                                     n - 1 if name == "L" else 0)
        self.pos = pos      # vertex position of each unknown and of each equation row

    # ------------------------------------------------------------------
    def pack(self, nu, u, T, w=None, L=None):
        parts = [np.asarray(nu, float), np.asarray(u, float)[self.u_lo:self.u_hi]]
        if self.moving:
            parts.append(np.zeros(self.n - 1) if w is None else np.asarray(w, float))
        parts.append(np.asarray(T, float))
        if self.control == "lid":
            parts.append([self.gap0 if L is None else float(L)])
        return np.concatenate(parts)

    def gap(self, X) -> float:
        """The gap of state X (the lid's height above the bottom wall; fixed otherwise)."""
        return float(X[self.blocks["L"]][0]) if self.control == "lid" else float(self.z[-1] - self.z[0])

    def _geometry(self, X):
        """Cell width h and cell sizes V of state X (the lid stretches the grid uniformly)."""
        if self.control != "lid":
            return self.h, self.V
        L = self.gap(X)
        return L / (self.n - 1), self.V * (L / self.gap0)

    def unpack(self, X):
        b = self.blocks
        u = np.concatenate([[self.ub][:self.u_lo], X[b["u"]], [self.ut][:self.n - self.u_hi]])
        w = X[b["w"]] if "w" in b else np.zeros(self.n - 1)
        return X[b["nu"]], u, w, X[b["T"]]

    def mass_diagonal(self, X):
        """Diagonal of M(X): cell volume (mass), rho V (x-momentum), rho_f (z-momentum,
        per unit face length h), 3/2 rho V (energy); zero on the constraint rows."""
        nu, _, _, _ = self.unpack(X)
        h, V = self._geometry(X)
        rho = RHO_P * nu
        b, m = self.blocks, np.empty(self.size)
        m[b["nu"]] = V if self.moving else 0.0
        m[b["u"]] = (rho * V)[self.u_lo:self.u_hi]
        if "w" in b:
            m[b["w"]] = 0.5 * (rho[1:] + rho[:-1]) * h
        m[b["T"]] = 1.5 * rho * V
        if "L" in b:
            m[b["L"]] = 1.0
        return m

    def rhs(self, X):
        """F(X), the right-hand side of M dX/dt = F (integrated over each cell);
        X may be a batch of states, one per column (each column's F exactly as
        alone: the Jacobian's differences in one call)."""
        X = np.asarray(X, float)
        if X.ndim == 1:
            return self._rhs(X[:, None])[:, 0]
        return self._rhs(X)

    def _rhs(self, X):
        cl, n, k = self.closure, self.n, X.shape[1]
        b = self.blocks
        if self.control == "lid":
            L = X[b["L"]][0]
            h, V = L / (n - 1), self.V[:, None] * (L / self.gap0)
        else:
            h, V = self.h, self.V[:, None]
        nu, T = X[b["nu"]], X[b["T"]]
        u = np.concatenate([np.full((self.u_lo, k), self.ub), X[b["u"]],
                            np.full((n - self.u_hi, k), self.ut)])
        w = X[b["w"]] if "w" in b else np.zeros((n - 1, k))
        rho = RHO_P * nu
        sT = np.sqrt(T)
        # the closures see 1-D arrays, as everywhere else
        nf, Tf = nu.reshape(-1), T.reshape(-1)

        def field(a):
            return None if a is None else np.reshape(a, (n, k))
        p, mu, kap, gam, visc = map(field, cl.transport(nf, Tf, bulk=self.moving))
        rho_f = 0.5 * (rho[1:] + rho[:-1])
        # x-momentum: face stresses with the harmonic-mean viscosity
        mu_f = 2.0 / (1.0 / mu[1:] + 1.0 / mu[:-1])
        S_f = mu_f * (u[1:] - u[:-1]) / h
        S_v = np.empty((n, k))
        S_v[1:-1] = 0.5 * (S_f[1:] + S_f[:-1])
        S_v[0], S_v[-1] = S_f[0], S_f[-1]
        # vertical velocity: vertex mean and divergence (w = 0 at the bottom wall; at
        # the top, 0 or the lid's velocity W)
        if self.moving:
            eta = (0.0 if visc is None else visc) + 4.0 / 3.0 * mu
        W = np.zeros(k)
        if self.control == "lid":
            # the massless lid carries its load: P_zz = p - eta w_z = load in the top half
            # cell, w_z = (W - w_{n-3/2}) / V_{n-1}, so W follows explicitly
            W = w[-1] + V[-1] * (p[-1] - self.lid_load) / eta[-1]
        w_v = np.empty((n, k))
        w_v[1:-1] = 0.5 * (w[1:] + w[:-1])
        w_v[0], w_v[-1] = 0.0, W
        # d w/dz over each cell: (w_{i+1/2} - w_{i-1/2}) / V_i, wall half cells included
        wz = (np.concatenate([w, W[None]]) - np.concatenate([np.zeros((1, k)), w])) / V
        if self.moving:
            Pzz = p - eta * wz
        else:
            Pzz = p                  # w = 0: no viscous normal stress, no compression work
        # the lid stretches the grid (z = z0 + xi L): advection is relative to it
        wr_v = w_v - self.xi[:, None] * W if self.control == "lid" else w_v
        # the walls: traction and energy flux of a wall model at the wall vertex
        tau, Qout = [np.zeros(k), np.zeros(k)], [np.full(k, float(self.Qb)), np.full(k, float(self.Qt))]
        for m, (wall, i, uw) in enumerate(((self.bottom, 0, self.ub), (self.top, n - 1, self.ut))):
            if wall is not None:
                for j in range(k):
                    r = wall.response(float(nu[i, j]), float(T[i, j]), float(u[i, j] - uw), cl)
                    tau[m][j], Qout[m][j] = float(r.shear_stress), -float(r.energy_flux)
        # energy: conduction exactly as the steady solver
        c = kap * sT
        Fq = (c[:-1] + c[1:]) * (sT[1:] - sT[:-1]) / h
        if cl.has_density_flux:     # + mu_n n' at the faces, as the steady solver
            mn = field(cl.density_conductivity(nf, Tf))
            Fq = Fq + 0.5 * (mn[:-1] + mn[1:]) * (rho[1:] - rho[:-1]) / h
        cond = np.empty((n, k))
        cond[1:-1] = Fq[1:] - Fq[:-1]
        cond[0] = Fq[0] - Qout[0]
        cond[-1] = -Qout[1] - Fq[-1]
        Tz = np.zeros((n, k))
        Tz[1:-1] = (T[2:] - T[:-2]) / (2 * h)
        uz = np.zeros((n, k))
        uz[1:-1] = (u[2:] - u[:-2]) / (2 * h)
        out = np.empty((self.size, k))
        dil = field(cl.dilatational_cooling(nf, Tf))   # the cooling rate's tr D part, where it has one
        sink = gam if dil is None else gam + dil * wz
        out[b["T"]] = cond + V * (S_v * S_v / mu - sink - Pzz * wz - 1.5 * rho * wr_v * Tz)
        mom = np.empty((n, k))
        mom[1:-1] = S_f[1:] - S_f[:-1] - (V * rho * wr_v * uz)[1:-1]
        mom[0], mom[-1] = S_f[0] + tau[0], -S_f[-1] + tau[1]      # w = 0 at the walls
        out[b["u"]] = mom[self.u_lo:self.u_hi]
        if self.moving:
            # mass flux through the faces relative to the grid (zero at both walls)
            wr_f = w - 0.5 * (self.xi[1:] + self.xi[:-1])[:, None] * W if self.control == "lid" else w
            J = rho_f * wr_f
            Jw = np.concatenate([np.zeros((1, k)), J, np.zeros((1, k))])
            out[b["nu"]] = -(Jw[1:] - Jw[:-1]) / RHO_P
            if self.control == "lid":     # d(nu V)/dt = -dJ: V changes with the gap as V W / L
                out[b["nu"]] -= nu * V * W / L
                out[b["L"]] = W
            G = self.gravity
            body = (self.rho_bar if self.mode == "mean" else rho_f) * G
            out[b["w"]] = -(Pzz[1:] - Pzz[:-1]) - h * body
        else:
            if self.mode == "full":
                r = np.empty((n, k))
                r[0] = (p[0] - self.N) / self.N
                r[1:] = (p[1:] - p[:-1] + h * self.gravity * rho_f) / self.N
                out[b["nu"]] = r
            else:
                out[b["nu"]] = p / self.P_ref[:, None] - 1.0
        return out

    # ------------------------------------------------------------------
    def scales(self, X):
        nu, u, w, T = self.unpack(X)
        U = max(abs(self.ub), abs(self.ut), 1e-3)
        b, s = self.blocks, np.empty(self.size)
        s[b["nu"]] = nu
        s[b["u"]] = U
        if "w" in b:
            s[b["w"]] = np.sqrt(0.5 * (T[1:] + T[:-1]))
        s[b["T"]] = T
        if "L" in b:
            s[b["L"]] = self.gap(X)
        return s

    def _colouring(self):
        """The groups of columns perturbed together and, per group, the (row, column)
        entries its difference fills: the stencil of every row reaches one vertex,
        so unknowns three vertices apart share a group (computed once per layout)."""
        key = (self.n, self.control, self.u_lo, self.u_hi)
        if key not in _COLOURINGS:
            ncol, reach = 3, 1
            # with the lid, the unknowns that set the lid's velocity (the top vertex, the
            # last face, the gap) reach every row: their columns are differenced alone
            every = (self.pos >= self.n - 2) if self.control == "lid" else np.zeros(self.size, bool)
            all_rows = np.arange(self.size)
            groups = [[j] for j in np.nonzero(every)[0]]
            for name, sl in self.blocks.items():
                idx = np.arange(sl.start, sl.stop)
                idx = idx[~every[idx]]
                groups += [idx[self.pos[idx] % ncol == c] for c in range(ncol)]
            out = []
            for cols in groups:
                cols = np.asarray(cols, int)
                if not len(cols):
                    continue
                ri = [all_rows if every[j] else np.nonzero(np.abs(self.pos - self.pos[j]) <= reach)[0]
                      for j in cols]
                ci = [np.full(len(r), j) for r, j in zip(ri, cols)]
                out.append((cols, np.concatenate(ri), np.concatenate(ci)))
            _COLOURINGS[key] = out
        return _COLOURINGS[key]

    def jacobian(self, X, rel_step=1e-6, sparse=False):
        """dF/dX by central differences, coloured: the stencil of every row reaches
        one vertex (tested against :meth:`jacobian_dense_fd`), so unknowns three
        vertices apart are perturbed together."""
        X = np.asarray(X, float)
        step = rel_step * self.scales(X)
        A = np.zeros((self.size, self.size)) if not sparse else None
        ri, ci, vv = [], [], []
        groups = self._colouring()
        G = len(groups)
        # every perturbed state in one batch: +step in column g, -step in G + g
        Xb = np.repeat(X[:, None], 2 * G, axis=1)
        for g, (cols, _, _) in enumerate(groups):
            Xb[cols, g] += step[cols]
            Xb[cols, G + g] -= step[cols]
        F = self.rhs(Xb)
        for g, (cols, rows, colj) in enumerate(groups):
            dF = F[:, g] - F[:, G + g]
            vals = dF[rows] / (2.0 * step[colj])
            if sparse:
                ri.append(rows); ci.append(colj); vv.append(vals)
            else:
                A[rows, colj] = vals
        if sparse:
            return sps.csc_matrix((np.concatenate(vv), (np.concatenate(ri), np.concatenate(ci))),
                                  shape=(self.size, self.size))
        return A

    def jacobian_dense_fd(self, X, rel_step=1e-6):
        """Uncoloured central differences (a check of :meth:`jacobian`)."""
        X = np.asarray(X, float)
        step = rel_step * self.scales(X)
        A = np.zeros((self.size, self.size))
        for j in range(self.size):
            Xp, Xm = X.copy(), X.copy()
            Xp[j] += step[j]
            Xm[j] -= step[j]
            A[:, j] = (self.rhs(Xp) - self.rhs(Xm)) / (2.0 * step[j])
        return A

    # ------------------------------------------------------------------
    def describe(self, X, v, s) -> str:
        """Dominant field of eigenvector v (each block scaled) and its node count."""
        sc = self.scales(X)
        vr = v / sc
        best, amp = None, -1.0
        for name, sl in self.blocks.items():
            a = float(np.max(np.abs(vr[sl])))
            if a > amp:
                best, amp = name, a
        seg = vr[self.blocks[best]]
        k = int(np.argmax(np.abs(seg)))
        re = np.real(seg * np.conj(seg[k]) / abs(seg[k]))    # phase-aligned real part
        sig = re[np.abs(re) > 1e-3 * np.max(np.abs(re))]
        nodes = int(np.sum(np.sign(sig[1:]) != np.sign(sig[:-1])))
        kind = "real" if abs(s.imag) <= 1e-9 * max(abs(s), 1e-300) else "oscillatory"
        return f"{best}, {nodes} node{'s' if nodes != 1 else ''}, {kind}"


def _top_pressure(closure, nu, T) -> float:
    """The steady P_zz at the top wall (w = 0: the pressure there), the lid's load."""
    return float(closure.pressure(np.asarray(nu, float)[-1:], np.asarray(T, float)[-1:])[0])


def check_control(name: str, control) -> str:
    """``control`` if it is one of :data:`CONTROLS`; an InputError naming ``name`` otherwise
    (the former name of the reservoir control, ``"pressure"``, is answered with its new one)."""
    if control == "pressure":
        raise InputError(f"{name} 'pressure' is called 'reservoir' now (material exchanged with a "
                         "reservoir at the held pressure, the gap fixed); a loaded lid (N carried, "
                         "mass conserved, the gap free) is 'lid', the default where N is given")
    if control not in CONTROLS:
        raise InputError(f"{name} must be one of {', '.join(CONTROLS)}, got {control!r}")
    return control


def mode_profiles(tdc: TimeDependentCouette, X, v):
    """The real vertex profiles ``(dlnT, dnu)`` of eigenvector v (phase-aligned
    on its largest relative temperature entry), scaled to max |dlnT| = 1."""
    nu, _, _, T = tdc.unpack(X)
    dlnT = v[tdc.blocks["T"]] / T
    dnu = v[tdc.blocks["nu"]]
    k = int(np.argmax(np.abs(dlnT)))
    ph = np.conj(dlnT[k]) / abs(dlnT[k]) if abs(dlnT[k]) > 0 else 1.0
    dlnT, dnu = np.real(dlnT * ph), np.real(dnu * ph)
    a = float(np.max(np.abs(dlnT)))
    return (dlnT / a, dnu / a) if a > 0 else (dlnT, dnu)


#: at most this many unstable modes of a state are kept (with their profiles)
#: for the branch switching of granmc.flow.branches
UNSTABLE_MODES_KEPT = 3


def _unstable_modes(tdc, X, s, order, spec, vec_of):
    out = []
    for k in order[:UNSTABLE_MODES_KEPT]:
        if not s[k].real > _ZERO_RTOL * spec:
            break
        dlnT, dnu = mode_profiles(tdc, X, vec_of(k))
        out.append((complex(s[k]), dlnT, dnu))
    return out


def _mass_content(tdc: TimeDependentCouette, v, X=None) -> float:
    """|d(mass)| / sum |V dnu| of an eigenvector (1 for a uniform nu change at fixed
    gap): d(mass) = sum V dnu, plus sum nu V dL / L with the lid."""
    dn = v[tdc.blocks["nu"]]
    V = tdc.V if X is None else tdc._geometry(X)[1]
    dm = complex(np.sum(V * dn))
    den = float(np.sum(V * np.abs(dn)))
    if tdc.control == "lid" and X is not None:
        nu = X[tdc.blocks["nu"]]
        dL = complex(v[tdc.blocks["L"]][0])
        dm += complex(np.sum(nu * V)) * dL / tdc.gap(X)
        den += float(np.sum(nu * V)) * abs(dL) / tdc.gap(X)
    return abs(dm) / den if den > 0 else 0.0


DENSE_MAX = 1000
SPARSE_K = 16


def _sparse_stability(tdc, X, control):
    A = tdc.jacobian(X, sparse=True)
    m = tdc.mass_diagonal(X)
    pos = m > 0
    d = np.abs(A.diagonal())
    spec = float(np.max(d[pos] / m[pos])) if np.any(pos) else 1.0
    sigma = 1e-7 * spec        # A itself is singular (the mass mode) for the volume control
    k = min(SPARSE_K, tdc.size - 2)
    s, vecs = eigs(A, k=k, M=sps.diags(m).tocsc(), sigma=sigma, which="LM")
    keep = np.isfinite(s)
    discarded = 0
    if control in ("volume", "lid"):
        near = [j for j in np.nonzero(keep)[0] if abs(s[j]) < 1e-8 * spec]
        for j in sorted(near, key=lambda j: abs(s[j]))[:1]:     # one mass mode (dense path)
            if _mass_content(tdc, vecs[:, j], X) > 1e-6:
                keep[j] = False
                discarded += 1
    ks = np.nonzero(keep)[0]
    order = ks[np.argsort(-s[ks].real)]
    lead = order[0]
    s0 = complex(s[lead])
    return Stability(stable=bool(s0.real < -_ZERO_RTOL * spec), leading_eigenvalue=s0,
                     leading_mode=tdc.describe(X, vecs[:, lead], s0), eigenvalues=s[order],
                     control=control, points=tdc.n, discarded=discarded,
                     vector={"X": X, "v": vecs[:, lead],
                             "unstable": _unstable_modes(tdc, X, s, order, spec,
                                                         lambda j: vecs[:, j])},
                     method=f"sparse ({k} nearest 0)")


class _Pencil:
    """``A - sigma diag(m)`` factored for many shifts sigma.

    A is banded (the stencil reaches one vertex), so each sparse LU costs
    O(size).  The complex pattern of A, its whole diagonal included, is built
    once: a fresh scipy.sparse construction of ``A - sigma M`` costs more than
    the factorisation itself at these sizes.
    """

    def __init__(self, A, m):
        n = A.shape[0]
        C = sps.csc_matrix(A).tocoo()
        keep = C.data != 0.0          # stored zeros of the differenced Jacobian
        ar = np.arange(n)
        K = sps.csc_matrix((np.concatenate([C.data[keep].astype(complex), np.zeros(n, complex)]),
                            (np.concatenate([C.row[keep], ar]), np.concatenate([C.col[keep], ar]))),
                           shape=(n, n))
        K.sum_duplicates()
        col = np.repeat(ar, np.diff(K.indptr))
        self._diag = np.nonzero(K.indices == col)[0]        # one per column, in order
        self._a_diag = K.data[self._diag].copy()
        self.K, self.m = K, np.asarray(m, float)

    def lu(self, sigma):
        """The SuperLU factors of A - sigma diag(m)."""
        K = self.K.copy()
        K.data[self._diag] = self._a_diag - sigma * self.m
        return splu(K)


def _start_vector(n):
    # generic: no eigenvector of these systems is orthogonal to it
    return np.ones(n, complex) + 0.1j * np.arange(n) / n


def _eigvec(A, m, s0, scale, pencil: _Pencil | None = None):
    """Right eigenvector of A v = s0 diag(m) v by inverse iteration (s0 known to
    rounding); ``pencil``: A's, if already built."""
    # an offset far below the gaps between eigenvalues (a near-degenerate pair at a
    # bifurcation is 1e-9 of the scale apart), far above rounding
    pencil = pencil or _Pencil(A, m)
    lu = pencil.lu(complex(s0) + 1e-12 * max(scale, 1e-300) * (1 + 1j))
    v = _start_vector(A.shape[0])
    for _ in range(3):
        v = lu.solve(pencil.m * v)
        v /= np.linalg.norm(v)
    return v


def stability_of_state(closure: Closure, z, nu, u, T, *, Qb, Qt, N, gravity=0.0, mode="none",
                       rho_bar=None, P_zz=None, control="lid",
                       method: str = "auto", bottom=None, top=None,
                       wall_speeds=None, lid_load=None, near: Stability | None = None) -> Stability:
    """Linear stability of the steady fields (nu, u, T) on the uniform grid z.

    The fields must be a discrete steady state of the steady solver on that
    grid (u the trapezoid integral of S/mu, as :class:`CouetteResult` has it).
    Between wall models give ``bottom``, ``top`` and the walls' speeds
    ``wall_speeds = (u_bottom_wall, u_top_wall)`` (u[0], u[-1] then include
    the slips; :class:`TimeDependentCouette`).

    ``method``: ``"dense"`` computes every eigenvalue (LAPACK); ``"sparse"``
    the ``SPARSE_K`` nearest zero (ARPACK shift-invert), assuming the rightmost
    is among them -- true for the diffusive spectra met here, not proved;
    ``"auto"``: dense up to ``DENSE_MAX`` unknowns.  ``near``, the stability of
    the same state on a coarser grid: only the eigenvalues that continue its
    ``TRACKED_MODES`` leading ones are computed (shifted inverse iteration; the
    grid check of a verdict), every eigenvalue where one of them does not settle.
    """
    ub, ut = (float(u[0]), float(u[-1])) if wall_speeds is None else map(float, wall_speeds)
    tdc = TimeDependentCouette(closure, z, u_bottom=ub, u_top=ut, Qb=Qb, Qt=Qt,
                               N=N, gravity=gravity, mode=mode, rho_bar=rho_bar, control=control,
                               P_ref=P_zz, bottom=bottom, top=top,
                               lid_load=_top_pressure(closure, nu, T) if lid_load is None else lid_load)
    X = tdc.pack(nu, u, T)
    return _stability(tdc, X, control, method, near)


def _constrained_eigvals(A, m):
    """Eigenvalues of ``A v = s diag(m) v`` with zero rows of m (constraints): the
    constraints eliminated (Schur complement, s M_d v_d = (A_dd - A_dc A_cc^-1 A_cd) v_d),
    a standard eigenproblem three times cheaper than the QZ of the pencil; one
    infinite eigenvalue per constraint.  QZ when A_cc is singular."""
    c = m == 0
    if not np.any(c):
        return sla.eigvals(A / m[:, None])
    d = ~c
    try:
        with np.errstate(all="raise"):
            Y = sla.solve(A[np.ix_(c, c)], A[np.ix_(c, d)], check_finite=True)
    except (sla.LinAlgError, FloatingPointError, ValueError):
        return sla.eigvals(A, np.diag(m))
    Sd = A[np.ix_(d, d)] - A[np.ix_(d, c)] @ Y
    return np.concatenate([sla.eigvals(Sd / m[d][:, None]), np.full(int(c.sum()), np.inf)])


#: a refined grid of the verdict's grid check follows this many of the coarser
#: grid's leading eigenvalues (one of each conjugate pair; at least UNSTABLE_MODES_KEPT)
TRACKED_MODES = 3
_TRACK_ITERATIONS = 40


def _shifted_inverse_iteration(lu, m, sigma, v, scale):
    """The eigenvalue of ``A v = s diag(m) v`` nearest ``sigma`` and its eigenvector, by
    inverse iteration with ``lu`` the factors of A - sigma diag(m); None if it does not settle."""
    s_old = None
    for _ in range(_TRACK_ITERATIONS):
        w = lu.solve(m * v)
        ww = complex(np.vdot(w, w)).real
        if not np.isfinite(ww) or ww == 0.0:
            return None
        s = sigma + complex(np.vdot(w, v)) / ww        # v = (s - sigma) w for an eigenvector
        v = w / np.sqrt(ww)
        if s_old is not None and abs(s - s_old) <= 1e-10 * abs(s) + 1e-14 * scale:
            return s, v
        s_old = s
    return None


def _tracked_spectrum(tdc, X, control, near: Stability):
    """The stability on this grid from the eigenvalues that continue ``near``'s
    leading ones (its grid coarser): each found by shifted inverse iteration from
    the coarser grid's value, one sparse LU each, instead of every eigenvalue.
    None where one does not settle, lands on the mass mode or on another's
    eigenvalue: the caller then computes every eigenvalue."""
    guesses = []
    for g in near.eigenvalues:
        g = complex(g)
        if len(guesses) == TRACKED_MODES:
            break
        if not any(abs(g - np.conj(h)) <= 1e-8 * abs(g) for h in guesses):
            guesses.append(g)
    if not guesses:
        return None
    A = tdc.jacobian(X, sparse=True)
    m = tdc.mass_diagonal(X)
    pos = m > 0
    scale = float(np.max(np.abs(A.diagonal()[pos]) / m[pos])) if np.any(pos) else 1.0
    found = []
    pencil = _Pencil(A, m)
    for g in guesses:
        # off the eigenvalue itself (a grid-independent one would make A - sigma M singular)
        sigma = g + 1e-9 * max(abs(g), 1e-6 * scale) * (1 + 1j)
        try:
            lu = pencil.lu(sigma)
        except RuntimeError:
            return None
        got = _shifted_inverse_iteration(lu, pencil.m, sigma, _start_vector(tdc.size), scale)
        if got is None:
            return None
        s, v = got
        if control in ("volume", "lid") and abs(s) < 1e-8 * scale and _mass_content(tdc, v, X) > 1e-6:
            return None
        if any(abs(s - t) <= 1e-8 * max(abs(s), 1e-9 * scale) for t, _ in found):
            return None
        found.append((s, v))
    # conjugates of the complex ones (A is real): the same stability, listed as the dense path lists them
    s_all = [s for s, _ in found]
    vecs = [v for _, v in found]
    for s, v in found:
        if abs(s.imag) > 1e-9 * abs(s):
            s_all.append(np.conj(s))
            vecs.append(np.conj(v))
    s_all = np.array(s_all, complex)
    order = np.argsort(-s_all.real)
    lead = int(order[0])
    s0 = complex(s_all[lead])
    stable = bool(s0.real < -_ZERO_RTOL * scale)
    marginal = bool(not stable and s0.real <= _MARGINAL_RTOL * scale)
    return Stability(stable=stable, marginal=marginal, leading_eigenvalue=s0,
                     leading_mode=tdc.describe(X, vecs[lead], s0), eigenvalues=s_all[order],
                     control=control, points=tdc.n, discarded=0,
                     vector={"X": X, "v": vecs[lead],
                             "unstable": _unstable_modes(tdc, X, s_all, order, scale,
                                                         lambda j: vecs[j])},
                     method=f"tracked ({len(found)} leading of the {near.points}-point grid)")


def _stability(tdc, X, control, method, near=None):
    st = _tracked_spectrum(tdc, X, control, near) if near is not None else None
    if st is None:
        st = _spectrum(tdc, X, control, method)
    st.vector["system"] = tdc       # the time-dependent system (granmc.flow.transient)
    return st


def _spectrum(tdc, X, control, method):
    if method == "auto":
        method = "dense" if tdc.size <= DENSE_MAX else "sparse"
    if method == "sparse":
        return _sparse_stability(tdc, X, control)
    As = tdc.jacobian(X, sparse=True)     # the banded A for the eigenvectors' LUs
    A = As.toarray()
    m = tdc.mass_diagonal(X)
    pencil = _Pencil(As, m)
    if control in ("volume", "lid"):
        # M is diagonal and positive: a standard eigenproblem of M^{-1} A
        s = sla.eigvals(A / m[:, None])
        keep = np.isfinite(s)
    else:
        s = _constrained_eigvals(A, m)
        keep = np.isfinite(s)
        # constraint rows give infinite eigenvalues; LAPACK may return them as huge
        # finite numbers: drop anything beyond 1e8 x the largest finite M^-1 A scale
        scale = np.max(np.abs(A[m > 0][:, m > 0] / m[m > 0][:, None])) if np.any(m > 0) else 1.0
        keep &= np.abs(np.where(np.isfinite(s), s, 0.0)) < 1e8 * max(scale, 1e-300)
    discarded = int(np.sum(~keep))
    spec = float(np.max(np.abs(s[keep]))) if np.any(keep) else 1.0
    if control in ("volume", "lid"):
        # the mass mode: |s| ~ 0 with an eigenvector that carries mass; every
        # other eigenvector conserves it (sum_i V_i dnu_i = 0 since s != 0)
        # There is one mass mode; near a bifurcation a physical eigenvalue also
        # approaches 0 and inverse iteration mixes the two, so only the candidate
        # nearest 0 is tested (and discarded if it carries mass).
        cand = [k for k in np.nonzero(keep)[0] if abs(s[k]) < 1e-8 * spec]
        for k in sorted(cand, key=lambda k: abs(s[k]))[:1]:
            if _mass_content(tdc, _eigvec(As, m, s[k], spec, pencil), X) > 1e-6:
                keep[k] = False
                discarded += 1
    ks = np.nonzero(keep)[0]
    order = ks[np.argsort(-s[ks].real)]
    lead = order[0]
    s0 = complex(s[lead])
    stable = bool(s0.real < -_ZERO_RTOL * spec)
    # |Re s| within 1e-9 of the spectral scale: neutral to the discretisation's
    # rounding (e -> 1 with no wall flux: the temperature level is free)
    marginal = bool(not stable and s0.real <= _MARGINAL_RTOL * spec)
    v0 = _eigvec(As, m, s0, spec, pencil)
    modes = _unstable_modes(tdc, X, s, order, spec,
                            lambda j: v0 if j == lead else _eigvec(As, m, s[j], spec, pencil))
    return Stability(stable=stable, marginal=marginal, leading_eigenvalue=s0,
                     leading_mode=tdc.describe(X, v0, s0),
                     eigenvalues=s[order], control=control, points=tdc.n, discarded=discarded,
                     vector={"X": X, "v": v0, "unstable": modes})


def system_of_result(result, closure: Closure, *, control: str = "lid", walls=None):
    """``(TimeDependentCouette, X)``: the time-dependent system of a
    :class:`~granmc.flow.couette_plates.CouetteResult` and its steady state on
    the result's grid (an equilibrium: F(X) = 0 to rounding); arguments as
    :func:`linear_stability`."""
    inp = result.inputs
    kw = dict(N=result.N, gravity=result.gravity, mode=result.density or "none",
              rho_bar=result.rho_bar, control=control)
    if result.walls is not None:
        if walls is None:
            raise InputError("a solution between wall models needs walls=(bottom, top), the "
                             "models it was solved with")
        U = float(inp["U"])
        kw.update(Qb=0.0, Qt=0.0, bottom=walls[0], top=walls[1], u_bottom=-U, u_top=U)
    else:
        Qb, Qt = (inp["Q_bottom"], inp["Q_top"]) if result.gravity else (inp["Q"], inp["Q"])
        kw.update(Qb=Qb, Qt=Qt, u_bottom=float(result.u[0]), u_top=float(result.u[-1]))
    P = result.P_zz
    P_ref = None if kw["mode"] == "full" or P is None else np.asarray(P, float) * np.ones(len(result.z))
    tdc = TimeDependentCouette(closure, result.z, P_ref=P_ref,
                               lid_load=_top_pressure(closure, result.nu, result.T), **kw)
    return tdc, tdc.pack(result.nu, result.u, result.T)


def linear_stability(result, closure: Closure, *, control: str = "lid",
                     walls=None) -> Stability:
    """Linear stability of a :class:`~granmc.flow.couette_plates.CouetteResult` (on its own grid).

    Parameters
    ----------
    result : CouetteResult
        A steady state (any path; the fields are what matter).
    closure : Closure
        The closure it was solved with.
    control : {"lid", "volume", "reservoir"}
        Vertical control (module docstring).
    walls : (WallModel, WallModel), optional
        The bottom and top wall models of a solution between wall models
        (:func:`granmc.flow.couette_walls.solve_couette_walls`); required for one.
    """
    tdc, X = system_of_result(result, closure, control=control, walls=walls)
    return _stability(tdc, X, control, "auto")
