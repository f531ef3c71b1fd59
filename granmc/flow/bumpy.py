"""The ``bumpy`` wall: one layer of fixed spheres.

The wall's traction and energy flux are the collision integrals of
:mod:`granmc.integrals.wall` (derivation: docs/walls_bumpy.md).  With
n = rho_p nu (rho_p = 6/pi), s_hat = slip / sqrt(T) and the contact density
n_c = n chi_w(nu),

    shear_stress = n_c T (1 + e_w) Sx(s_hat)                     (opposes the slip)
    energy_flux  = n_c T^{3/2} [-(1 + e_w) s_hat Sx(s_hat) - (1 - e_w^2) D(s_hat)/2]
                 = slip work - dissipation at the wall,

with Sx(s) = (1/A) int_cap n_x J2(-s n_x) dS and D(s) = (1/A) int_cap
J3(-s n_x) dS.  These two functions of one variable depend on the geometry
only (e_w enters through exact factors), so :class:`WallTable` fits them once
per geometry -- Chebyshev interpolation of the quadrature on |s_hat| <= ``S_MAX``
(Sx/s_hat, D, Sz, all even, in even Chebyshev polynomials, so the shear flips
sign exactly with the slip) and, beyond, of Sx/s_hat^2, D/|s_hat|^3, Sz/s_hat^2
in u = S_MAX/|s_hat| in (0, 1] (u = 0 is T -> 0), with the measured maximum
relative error stored in the table -- and :meth:`BumpyWall.response` costs
float arithmetic plus one jitted Clenshaw call for every real s_hat: nothing
is clipped and the sampler or quadrature is never called in a solve.

Contact factor chi_w (``contact=``):

``"contact-theorem"`` (default)
    chi_w = 1 + 4 nu g0(nu), i.e. n_c = p/T with the elastic hard-sphere
    pressure p = n T (1 + 4 nu g0) of the flow's g0 model.  For an elastic
    flow at rest against ANY impermeable wall of fixed spheres the wall's
    normal force per unit area is the pressure, and by
    :mod:`granmc.integrals.wall` it is (1/A) int_cap n_c T n_z dS, whose
    n_z-weighted mean contact density is therefore exactly p/T (the contact
    theorem; the caps project onto the cells, (1/A) int n_z dS = 1).  It
    tends to n as nu -> 0.
``"g0"``
    chi_w = g0(nu), the contact value of two flow spheres (the choice of
    Jenkins & Richman 1986 and Richman 1988, who treat a wall sphere as a
    flow sphere).  It is smaller than the contact theorem's by a factor
    g0/(1 + 4 nu g0) (0.53 at nu = 0.4).

``"normal-balance"``
    n_c such that the wall's normal traction n_c T A_z(s_hat) equals the
    flow's normal stress at the wall, the closure's p(nu, T) (the steady
    shear flow has no viscous normal stress): n_c = p / (T A_z(s_hat)).
    The normal momentum balance at the wall is then part of the boundary
    condition, and the traction and the energy flux are p times the wall's
    friction coefficient A_x/A_z and p T^{1/2} (slip work - dissipation)/A_z:
    what the wall does per unit load, which the contact factor cannot
    change.  At e_w = 1 and no slip it is the contact theorem's n_c for a
    closure whose p is the elastic hard-sphere pressure.

The first two are stated per wall, use only ``closure.g0`` and have analytic
nu-derivatives; the third uses the closure's pressure.  The DEM shear cell
measures the normal traction and the friction coefficient to decide.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial import chebyshev as _cheb

from .._numba import jit
from ..errors import InputError
from ..integrals.wall import LATTICES, ORDER, PHI0, WallGeometry, check_spacing, reduced_integrals
from ..theory.state import check_real
from .closures import RHO_P, Closure
from .walls import JJ_SLIP_CONST, WallModel, WallResponse

__all__ = ["BumpyWall", "WallTable", "wall_table", "CONTACT_FACTORS", "INTEGRALS", "S_MAX",
           "TABLE_DEGREE", "TABLE_RTOL"]

CONTACT_FACTORS = ("contact-theorem", "g0", "normal-balance")
#: the wall integrals: the one-collision quadrature (every exposed cap point sees
#: the full Maxwellian) or the traced flights (shadowing and every collision,
#: :mod:`granmc.flow.bumpy_traced`)
INTEGRALS = ("one-collision", "traced")
S_MAX = 16.0                 # |s_hat| of the inner table; the outer one covers 1/|s_hat| <= 1/S_MAX
TABLE_DEGREE = 64            # first Chebyshev degree of the inner table (even terms used) ...
OUTER_DEGREE = 24            # ... and of the outer one ...
TABLE_RTOL = 1e-11           # ... raised until the checked error is below this
_ORDER = ORDER               # cap quadrature order (docs/walls_bumpy.md)


@jit
def _clenshaw(c, y):
    """sum_k c_k T_k(y) and its y-derivative (Clenshaw)."""
    b1 = 0.0
    b2 = 0.0
    d1 = 0.0
    d2 = 0.0
    for k in range(c.size - 1, 0, -1):
        # derivative recurrence of Clenshaw: d_k = 2 b_{k+1} + 2 y d_{k+1} - d_{k+2}
        dn = 2.0 * b1 + 2.0 * y * d1 - d2
        bn = c[k] + 2.0 * y * b1 - b2
        b2, b1 = b1, bn
        d2, d1 = d1, dn
    return c[0] + y * b1 - b2, b1 + y * d1 - d2


@jit
def _reduced_kernel(cx, cd, ox, od, s_max, s):
    """(Sx, dSx/ds, D, dD/ds) at s from the two tables.

    Inner, |s| <= s_max: Sx = s hx, D from even Chebyshev sums in x = s/s_max
    (T_{2k}(x) = T_k(2x^2 - 1)).  Outer, |s| > s_max: u = s_max/|s|,
    Sx = sign(s) s^2 gx(u), D = |s|^3 gD(u), Chebyshev in 2u - 1."""
    a = abs(s)
    if a <= s_max:
        x = s / s_max
        hx, dh = _clenshaw(cx, 2.0 * x * x - 1.0)
        D, dD = _clenshaw(cd, 2.0 * x * x - 1.0)
        # d/ds of f(2x^2 - 1) = f' 4 x / s_max
        q = 4.0 * x / s_max
        return s * hx, hx + s * dh * q, D, dD * q
    u = s_max / a
    gx, dgx = _clenshaw(ox, 2.0 * u - 1.0)
    gD, dgD = _clenshaw(od, 2.0 * u - 1.0)
    dgx *= 2.0                                # d/du
    dgD *= 2.0
    sg = 1.0 if s > 0 else -1.0
    # du/ds = -u/s (s > 0): d(s^2 g)/ds = 2 s g - s_max g', d(s^3 g)/ds = 3 s^2 g - s_max s g'
    Sx = sg * a * a * gx
    dSx = 2.0 * a * gx - s_max * dgx
    D = a * a * a * gD
    dD = sg * (3.0 * a * a * gD - s_max * a * dgD)
    return Sx, dSx, D, dD


@jit
def _reduced_array(cx, cd, ox, od, s_max, s, out):
    for i in range(s.size):
        out[0, i], out[1, i], out[2, i], out[3, i] = _reduced_kernel(cx, cd, ox, od, s_max, s[i])


@dataclass(frozen=True)
class WallTable:
    """Chebyshev fits of the reduced wall integrals of one geometry, for every s_hat.

    Inner table, |s| <= ``s_max``: hx(s) = Sx(s)/s, D(s), Sz(s), all even, as
    sums of T_{2k}(s/s_max) (``cx``, ``cd``, ``cz``).  Outer table,
    |s| > s_max: Sx/s^2, D/|s|^3, Sz/s^2 as Chebyshev series in 2u - 1,
    u = s_max/|s| in (0, 1) (``ox``, ``od``, ``oz``; u = 0 is s_hat -> infinity,
    where the three tend to finite limits).  ``max_rel_error`` is the largest
    relative deviation of Sx, D and Sz from the quadrature, checked at build
    time at points between the nodes of both tables; ``seconds`` the build time.
    """

    geometry: WallGeometry
    s_max: float
    cx: np.ndarray
    cd: np.ndarray
    cz: np.ndarray
    ox: np.ndarray
    od: np.ndarray
    oz: np.ndarray
    max_rel_error: float
    seconds: float

    def __call__(self, s):
        """(Sx, dSx/ds, D, dD/ds) at s (scalar or array, any real s)."""
        s = np.asarray(s, dtype=float)
        if s.ndim == 0:
            return _reduced_kernel(self.cx, self.cd, self.ox, self.od, self.s_max, float(s))
        out = np.empty((4, s.size))
        _reduced_array(self.cx, self.cd, self.ox, self.od, self.s_max,
                       np.ascontiguousarray(s, dtype=float).ravel(), out)
        return tuple(o.reshape(s.shape) for o in out)

    def normal_and_slope(self, s):
        """(Sz, dSz/ds) at s, scalar or array (the fit and its Chebyshev derivative)."""
        s = np.asarray(s, dtype=float)
        a = np.abs(s)
        S = self.s_max
        inner = a <= S
        x = np.where(inner, a / S, 0.0)
        y = 2.0 * x * x - 1.0
        t = np.where(inner, 1.0, 2.0 * S / np.maximum(a, S) - 1.0)
        g = _cheb.chebval(t, self.oz)
        Sz = np.where(inner, _cheb.chebval(y, self.cz), a * a * g)
        d = np.where(inner, _cheb.chebval(y, _cheb.chebder(self.cz)) * 4.0 * x / S,
                     2.0 * a * g - 2.0 * S * _cheb.chebval(t, _cheb.chebder(self.oz)))
        return _f(Sz), _f(np.where(s < 0, -d, d))

    def normal(self, s):
        """Sz(s) (the normal traction per (1 + e_w) n_c T)."""
        return self.normal_and_slope(s)[0]


def _cheb_points(n):
    return np.cos(np.pi * (np.arange(n) + 0.5) / n)


def _fit_inner(geom, s_max, deg):
    """Even functions of s at the Chebyshev points of y = 2 (s/s_max)^2 - 1."""
    n = deg // 2 + 1
    y = _cheb_points(n)
    s = s_max * np.sqrt(0.5 * (y + 1.0))       # s > 0 with 2 (s/s_max)^2 - 1 = y
    r = reduced_integrals(geom, s, _ORDER)
    # Sx/s is even and finite at 0 (the nodes avoid s = 0)
    return {k: _cheb.chebfit(y, v, n - 1) for k, v in
            (("hx", r["Sx"] / s), ("D", r["D"]), ("Sz", r["Sz"]))}


def _fit_outer(geom, s_max, deg):
    t = _cheb_points(deg + 1)
    u = 0.5 * (t + 1.0)
    s = s_max / u
    r = reduced_integrals(geom, s, _ORDER)
    return {k: _cheb.chebfit(t, v, deg) for k, v in
            (("gx", r["Sx"] / s**2), ("gD", r["D"] / s**3), ("gz", r["Sz"] / s**2))}


def _rel(a, b):
    return float(np.max(np.abs(a - b) / np.abs(b)))


def _check(geom, s_max, c, o):
    """Largest relative error of Sx, D, Sz of the fits against the quadrature,
    at points between the nodes: 202 in [0, s_max], 60 in s_max / (0, 1]."""
    sc = np.concatenate([[0.0], np.linspace(0.0, s_max, 200)[1:] - 0.5 * s_max / 199, [s_max]])
    ref = reduced_integrals(geom, sc, _ORDER)
    y = 2.0 * (sc / s_max) ** 2 - 1.0
    pos = sc > 0
    # Sx/s at s = 0 is -2 phi0 Mxx (the closed form of docs/walls_bumpy.md)
    ref_hx = np.where(pos, ref["Sx"] / np.where(pos, sc, 1.0), -2.0 * PHI0 * geom.moments()["Mxx"])
    err_in = max(_rel(_cheb.chebval(y, c["hx"]), ref_hx), _rel(_cheb.chebval(y, c["D"]), ref["D"]),
                 _rel(_cheb.chebval(y, c["Sz"]), ref["Sz"]))
    u = (np.arange(60) + 0.5) / 60
    so = s_max / u
    ref = reduced_integrals(geom, so, _ORDER)
    t = 2.0 * u - 1.0
    err_out = max(_rel(_cheb.chebval(t, o["gx"]) * so**2, ref["Sx"]),
                  _rel(_cheb.chebval(t, o["gD"]) * so**3, ref["D"]),
                  _rel(_cheb.chebval(t, o["gz"]) * so**2, ref["Sz"]))
    return err_in, err_out


@lru_cache(maxsize=32)
def wall_table(geom: WallGeometry, s_max: float = S_MAX, degree: int | None = None,
               outer_degree: int | None = None) -> WallTable:
    """The table of ``geom`` (cached: built once per geometry and process).

    With ``degree=None`` the inner degree starts at :data:`TABLE_DEGREE` and
    grows by half until its checked error is below :data:`TABLE_RTOL` (larger
    caps need more: sigma_w = 2, hexagonal, s = 2.4 takes 96); likewise the
    outer degree from ``OUTER_DEGREE``.  A given degree is used as it is."""
    t0 = time.perf_counter()
    ins = [degree] if degree is not None else [TABLE_DEGREE, 96, 144, 216]
    outs = [outer_degree] if outer_degree is not None else [OUTER_DEGREE, 36, 54, 81]
    i = j = 0
    c, o = _fit_inner(geom, s_max, ins[0]), _fit_outer(geom, s_max, outs[0])
    while True:
        e_in, e_out = _check(geom, s_max, c, o)
        grow_in = e_in > TABLE_RTOL and i + 1 < len(ins)
        grow_out = e_out > TABLE_RTOL and j + 1 < len(outs)
        if not (grow_in or grow_out):
            break
        if grow_in:
            i += 1
            c = _fit_inner(geom, s_max, ins[i])
        if grow_out:
            j += 1
            o = _fit_outer(geom, s_max, outs[j])
    return WallTable(geometry=geom, s_max=float(s_max), cx=c["hx"], cd=c["D"], cz=c["Sz"],
                     ox=o["gx"], od=o["gD"], oz=o["gz"], max_rel_error=max(e_in, e_out),
                     seconds=time.perf_counter() - t0)


class BumpyWall(WallModel):
    """A wall of fixed spheres (the ``bumpy`` wall model).

    Parameters
    ----------
    diameter : float
        sigma_w > 0 (flow spheres have diameter 1).
    spacing : float
        Centre-to-centre distance s of neighbouring wall spheres, in
        (0, s_max) with s_max = (1 + sigma_w)/sqrt(2) (square) or
        sqrt(3)(1 + sigma_w)/2 (hexagonal): at s_max a flow sphere passes.
    e_wall : float
        Flow-wall restitution e_w in (0, 1].
    lattice : {"square", "hexagonal"}
    contact : {"contact-theorem", "g0"}
        The contact factor chi_w (module docstring).
    integrals : {"one-collision", "traced"}
        The collision integrals: the one-collision quadrature table (every
        exposed cap point sees the full Maxwellian; exact in equilibrium) or
        the traced flights, with the flights a neighbouring wall sphere blocks
        removed and every further collision of a particle before it leaves
        (:mod:`granmc.flow.bumpy_traced`, docs/walls_bumpy.md section 8).
        With ``"traced"`` n_c is the density of the incoming Maxwellian at
        the tops of the contact spheres, given by the same contact factor.

    The names are a scene's [wall] keys (``diameter``, ``spacing``,
    ``e_wall``, ``lattice``): one name from scene to object.

    Notes
    -----
    The table (:func:`wall_table`) is built on the first response for the
    geometry and cached for the process.
    """

    name = "bumpy"

    def __init__(self, diameter: float, spacing: float, e_wall: float,
                 lattice: str = "square", contact: str = "contact-theorem",
                 integrals: str = "one-collision"):
        if lattice not in LATTICES:
            raise InputError(f"lattice must be one of {LATTICES}, got {lattice!r}")
        if contact not in CONTACT_FACTORS:
            raise InputError(f"contact must be one of {CONTACT_FACTORS}, got {contact!r}")
        if integrals not in INTEGRALS:
            raise InputError(f"integrals must be one of {INTEGRALS}, got {integrals!r}")
        self.integrals = integrals
        sw = check_real("diameter", diameter, lo=0.0, lo_open=True)
        s = check_spacing("spacing", spacing, sw, lattice)
        self.e_wall = check_real("e_wall", e_wall, lo=0.0, hi=1.0, lo_open=True)
        self.geometry = WallGeometry(sw, s, lattice)
        self.contact = contact

    @property
    def diameter(self) -> float:
        return self.geometry.sigma_w

    @property
    def spacing(self) -> float:
        return self.geometry.spacing

    @property
    def lattice(self) -> str:
        return self.geometry.lattice

    def params(self) -> dict:
        return {"diameter": self.diameter, "spacing": self.spacing,
                "e_wall": self.e_wall, "lattice": self.lattice, "contact": self.contact,
                "integrals": self.integrals}

    def check_gap(self, L: float) -> None:
        """The gap between the planes of wall-sphere centres must exceed
        1 + sigma_w: the tops of the two walls' contact spheres, else no
        flow sphere fits between the walls' spheres."""
        check_real("L", L, lo=1.0 + self.diameter, lo_open=True)

    @property
    def table(self):
        """The :class:`WallTable` (one-collision) or the
        :class:`~granmc.flow.bumpy_traced.TracedTable` of this wall."""
        if self.integrals == "traced":
            from .bumpy_traced import traced_table
            return traced_table(self.geometry, self.e_wall)
        return wall_table(self.geometry)

    def _table_error(self) -> float:
        tab = self.table
        return tab.max_rel_se if self.integrals == "traced" else tab.max_rel_error

    def reduced(self, s_hat):
        """(A_x, dA_x/ds, A_D, dA_D/ds) at s_hat: the traction per n_c T and the
        dissipation per n_c T^{3/2} with the e_w factors in (one-collision:
        A_x = (1 + e_w) Sx, A_D = (1 - e_w^2) D/2)."""
        tab = self.table
        if self.integrals == "traced":
            from .bumpy_traced import _traced_kernel
            if np.ndim(s_hat) == 0:
                r = _traced_kernel(tab.ci, tab.di, tab.zi, tab.co, tab.do, tab.zo, tab.s_max,
                                   float(s_hat))
            else:
                r = tab(s_hat)
            return r[0], r[1], r[2], r[3]
        a, b = 1.0 + self.e_wall, 0.5 * (1.0 - self.e_wall ** 2)
        if np.ndim(s_hat) == 0:
            Sx, dSx, D, dD = _reduced_kernel(tab.cx, tab.cd, tab.ox, tab.od, tab.s_max, float(s_hat))
        else:
            Sx, dSx, D, dD = tab(s_hat)
        return a * Sx, a * dSx, b * D, b * dD

    def reduced_normal(self, s_hat):
        """(A_z, dA_z/ds) at s_hat (scalar or array): the normal traction per n_c T."""
        tab = self.table
        if self.integrals == "traced":
            r = tab(s_hat)
            return r[4], r[5]
        Sz, dSz = tab.normal_and_slope(s_hat)
        a = 1.0 + self.e_wall
        return a * Sz, a * dSz

    # ------------------------------------------------------------ contact factor
    def contact_factor(self, nu, closure: Closure, T=None, slip=None):
        """(chi_w, d chi_w / d nu) at nu: n_c = rho_p nu chi_w.  With
        ``contact="normal-balance"`` chi_w depends on T and the slip too (give
        them; the derivative is then at fixed T and slip)."""
        if self.contact == "normal-balance":
            if T is None or slip is None:
                raise InputError("the normal-balance contact factor needs T and slip")
            shape = np.broadcast(np.asarray(nu), np.asarray(T), np.asarray(slip)).shape
            n, t, u = (np.broadcast_to(np.asarray(x, float), shape).ravel() for x in (nu, T, slip))
            Az = np.asarray(self.reduced_normal(u / np.sqrt(t))[0], float)
            p = np.asarray(closure.pressure(n, t), float) * np.ones(n.shape)
            dp = np.asarray(closure._dp_dnu(n, t), float) * np.ones(n.shape)
            chi = p / (RHO_P * n * t * Az)
            dchi = (dp * n - p) / (RHO_P * n * n * t * Az)
            return _f(chi.reshape(shape)), _f(dchi.reshape(shape))
        g0 = closure.g0
        nu = g0.check(nu)
        g = g0._value(nu)
        dg = g0._derivative(nu)
        if self.contact == "g0":
            return g, dg
        return 1.0 + 4.0 * nu * g, 4.0 * (g + nu * dg)

    def contact_density(self, nu, closure: Closure, T=None, slip=None):
        """n_c = rho_p nu chi_w: the number density of flow centres at contact
        with the caps that the model assumes (for the DEM comparison)."""
        chi, _ = self.contact_factor(nu, closure, T, slip)
        return RHO_P * np.asarray(nu, float) * chi

    def _response_balance(self, nu, T, slip, closure: Closure) -> WallResponse:
        """The response with ``contact="normal-balance"``: traction p F_x(s),
        F_x = A_x/A_z, and flux p T^{1/2} G(s), G = (-s A_x - A_D)/A_z, with
        p = closure.pressure(nu, T) and s = slip/T^{1/2}."""
        shape = np.broadcast(np.asarray(nu), np.asarray(T), np.asarray(slip)).shape
        nu_a, T_a, sl_a = (np.array(np.broadcast_to(np.asarray(x, float), shape)).ravel()
                           for x in (nu, T, slip))
        if np.any(~np.isfinite(T_a)) or np.any(T_a <= 0):
            raise InputError(f"T must be > 0 at a bumpy wall, got {np.min(T_a):g}")
        if np.any(~np.isfinite(sl_a)):
            raise InputError("slip must be finite")
        closure.g0.check(nu_a)
        p = np.asarray(closure.pressure(nu_a, T_a), float) * np.ones(nu_a.shape)
        p_nu = np.asarray(closure._dp_dnu(nu_a, T_a), float) * np.ones(nu_a.shape)
        h = 1e-6 * T_a              # p is linear in T for the closures here; differenced anyway
        p_T = (np.asarray(closure.pressure(nu_a, T_a + h), float)
               - np.asarray(closure.pressure(nu_a, T_a - h), float)) / (2 * h)
        err = self._table_error()
        sT = np.sqrt(T_a)
        s_ = sl_a / sT
        Ax, dAx, AD, dAD = (np.asarray(v, float) for v in self.reduced(s_))
        Az, dAz = (np.asarray(v, float) for v in self.reduced_normal(s_))
        F, dF = Ax / Az, (dAx * Az - Ax * dAz) / (Az * Az)      # the friction coefficient
        H = -s_ * Ax - AD
        dH = -(Ax + s_ * dAx) - dAD
        G, dG = H / Az, (dH * Az - H * dAz) / (Az * Az)
        ds_dT = -0.5 * s_ / T_a
        g = (lambda a: float(a[0])) if shape == () else (lambda a: a.reshape(shape))
        return WallResponse(
            shear_stress=g(p * F), energy_flux=g(p * sT * G),
            dshear_dnu=g(p_nu * F), dshear_dT=g(p_T * F + p * dF * ds_dT), dshear_dslip=g(p * dF / sT),
            dflux_dnu=g(p_nu * sT * G),
            dflux_dT=g(p_T * sT * G + p * G / (2 * sT) + p * sT * dG * ds_dT),
            dflux_dslip=g(p * dG),
            # the fits' errors of the numerator and of A_z, added
            stderr={"shear_stress": g(2 * err * np.abs(p * F)),
                    "energy_flux": g(2 * err * p * sT * (np.abs(s_ * Ax) + np.abs(AD)) / Az)})

    # ------------------------------------------------------------ the response
    def response(self, nu, T, slip, closure: Closure) -> WallResponse:
        """Traction and energy flux of the wall at (nu, T, slip), with the six
        partial derivatives (analytic from the table's Chebyshev derivative)."""
        if self.contact == "normal-balance":
            return self._response_balance(nu, T, slip, closure)
        if _scalar(nu) and _scalar(T) and _scalar(slip):
            return self._response_scalar(float(nu), float(T), float(slip), closure)
        chi, dchi = self.contact_factor(nu, closure)
        nu = np.asarray(nu, float)
        T = np.asarray(T, float)
        slip = np.asarray(slip, float)
        if np.any(~np.isfinite(T)) or np.any(T <= 0):
            raise InputError(f"T must be > 0 at a bumpy wall, got {np.min(T):g}")
        if np.any(~np.isfinite(slip)):
            raise InputError("slip must be finite")
        sT = np.sqrt(T)
        sh = slip / sT
        Ax, dAx, AD, dAD = self.reduced(sh)
        nc = RHO_P * nu * chi
        dnc = RHO_P * (chi + nu * dchi)
        tau = nc * T * Ax
        H = -sh * Ax - AD                              # energy flux per n_c T^{3/2}
        dH = -(Ax + sh * dAx) - dAD
        flux = nc * T * sT * H
        err = self._table_error()
        resp = WallResponse(
            shear_stress=_f(tau), energy_flux=_f(flux),
            dshear_dnu=_f(dnc * T * Ax), dshear_dT=_f(nc * (Ax - 0.5 * sh * dAx)),
            dshear_dslip=_f(nc * sT * dAx),
            dflux_dnu=_f(dnc * T * sT * H), dflux_dT=_f(nc * sT * (1.5 * H - 0.5 * sh * dH)),
            dflux_dslip=_f(nc * T * dH),
            # one-collision: a bound from the table's fit; traced: the fit's largest
            # relative standard error (slip work and dissipation separately)
            stderr={"shear_stress": _f(err * np.abs(tau)),
                    "energy_flux": _f(err * nc * T * sT * (np.abs(sh * Ax) + np.abs(AD)))})
        return resp

    def _response_scalar(self, nu: float, T: float, slip: float, closure: Closure) -> WallResponse:
        """:meth:`response` for floats (the solver's case): the same formulas
        in scalar arithmetic, a few microseconds."""
        g0 = closure.g0
        if not (0.0 <= nu < g0.nu_max):
            g0.check(nu)                                  # raises the InputError
        if not (T > 0.0 and math.isfinite(T)):
            raise InputError(f"T must be > 0 at a bumpy wall, got {T:g}")
        if not math.isfinite(slip):
            raise InputError("slip must be finite")
        g = float(g0._value(nu))
        dg = float(g0._derivative(nu))
        if self.contact == "g0":
            chi, dchi = g, dg
        else:
            chi, dchi = 1.0 + 4.0 * nu * g, 4.0 * (g + nu * dg)
        sT = math.sqrt(T)
        sh = slip / sT
        Ax, dAx, AD, dAD = self.reduced(sh)
        err = self._table_error()
        nc = RHO_P * nu * chi
        dnc = RHO_P * (chi + nu * dchi)
        H = -sh * Ax - AD
        dH = -(Ax + sh * dAx) - dAD
        T32 = T * sT
        tau = nc * T * Ax
        return WallResponse(
            shear_stress=tau, energy_flux=nc * T32 * H,
            dshear_dnu=dnc * T * Ax, dshear_dT=nc * (Ax - 0.5 * sh * dAx),
            dshear_dslip=nc * sT * dAx,
            dflux_dnu=dnc * T32 * H, dflux_dT=nc * sT * (1.5 * H - 0.5 * sh * dH),
            dflux_dslip=nc * T * dH,
            stderr={"shear_stress": err * abs(tau),
                    "energy_flux": err * nc * T32 * (abs(sh * Ax) + abs(AD))})

    def normal_stress(self, nu, T, slip, closure: Closure):
        """The normal traction the wall exerts on the flow (along +z for the
        bottom wall): n_c T A_z(s_hat) (one-collision: A_z = (1 + e_w) Sz; with
        ``contact="normal-balance"`` the closure's pressure by construction)."""
        if self.contact == "normal-balance":
            shape = np.broadcast(np.asarray(nu), np.asarray(T), np.asarray(slip)).shape
            n, t = (np.broadcast_to(np.asarray(x, float), shape).ravel() for x in (nu, T))
            return _f(np.asarray(closure.pressure(n, t), float).reshape(shape))
        chi, _ = self.contact_factor(nu, closure)
        T = np.asarray(T, float)
        Az = self.reduced_normal(np.asarray(slip, float) / np.sqrt(T))[0]
        return _f(RHO_P * np.asarray(nu, float) * chi * T * Az)

    #: flights of the traced estimate of :meth:`collisions`
    TRACED_COLLISION_SAMPLES = 1 << 18

    def collisions(self, nu: float, T: float, slip: float, closure: Closure) -> dict:
        """The wall's collisions at the state (nu, T, slip), scalars: for the
        comparison with a shear cell's contact counts.

        Returns ``contact_density`` n_c (section 4 of docs/walls_bumpy.md),
        ``rate``: collisions per unit wall area and time, n_c T^{1/2} R(s_hat)
        (one-collision: R the quadrature's; traced: every collision of the
        traced flights, per unit density of the incoming Maxwellian), ``rate_per_density``
        = rate / n_c and ``impulse`` per collision = normal traction / rate =
        T^{1/2} A_z / R, which n_c does not enter; each with ``*_stderr``
        (0 for the quadrature; the traced flights': ``TRACED_COLLISION_SAMPLES``,
        seed 0)."""
        T, nu, slip = float(T), float(nu), float(slip)
        if not (math.isfinite(T) and T > 0):
            raise InputError(f"T must be > 0 at a bumpy wall, got {T:g}")
        s_hat = abs(slip) / math.sqrt(T)
        if self.integrals == "traced":
            R, R_se, Az, Az_se = _traced_rate_and_normal(self.geometry, s_hat, self.e_wall,
                                                         self.TRACED_COLLISION_SAMPLES)
            # the impulse's SE: R and A_z from the same flights, combined as if
            # independent (an upper bound: they are positively correlated)
            imp_rel = math.hypot(R_se / R, Az_se / Az)
        else:
            red = reduced_integrals(self.geometry, s_hat)
            R, R_se = red["R"], 0.0
            Az, imp_rel = (1.0 + self.e_wall) * red["Sz"], 0.0
        n_c = float(np.asarray(self.contact_density(nu, closure, T, slip), float))
        sT = math.sqrt(T)
        return dict(contact_density=n_c, contact_density_stderr=0.0,
                    rate=n_c * sT * R, rate_stderr=n_c * sT * R_se,
                    rate_per_density=sT * R, rate_per_density_stderr=sT * R_se,
                    impulse=sT * Az / R, impulse_stderr=sT * Az / R * imp_rel)

    def equivalent_specularity(self, nu, closure: Closure, nu_w: float) -> float:
        """The Johnson-Jackson specularity phi whose slip stress equals this
        wall's at small slip: -(pi sqrt(3)/6) phi rho_p nu g0 sqrt(T) u_s/nu_w
        = -(1 + e_w) n_c sqrt(T) u_s 2 phi0 Mxx (docs/walls_bumpy.md), i.e.
        phi = 2 phi0 (1 + e_w) Mxx nu_w chi_w / (JJ_SLIP_CONST g0)."""
        chi, _ = self.contact_factor(nu, closure, 1.0, 0.0)     # at s_hat = 0 (chi is T-free there)
        if self.integrals == "traced":
            slope = -float(self.reduced(0.0)[1])        # -dA_x/ds at s = 0, from the fit
        else:
            slope = 2.0 * PHI0 * (1.0 + self.e_wall) * self.geometry.moments()["Mxx"]
        return _f(slope * nu_w * chi / (JJ_SLIP_CONST * closure.g0(nu)))


_SCALARS = (float, int, np.floating, np.integer)


@lru_cache(maxsize=256)
def _traced_rate_and_normal(geom: WallGeometry, s_hat: float, e_w: float, samples: int):
    """(rate, its SE, tau_z, its SE) of the traced flights at s_hat (seed 0): kept,
    since a shear cell's predictions ask for the same wall state once per closure."""
    from ..integrals.wall_traced import wall_traced_mc
    r = wall_traced_mc(geom, s_hat, e_w, samples=samples)
    return r["rate"], r.se("rate"), r["tau_z"], r.se("tau_z")


def _scalar(x) -> bool:
    # isinstance, not np.ndim: np.ndim costs microseconds, the solver's hot path is scalars
    return isinstance(x, _SCALARS) and not isinstance(x, bool)


def _f(x):
    return float(x) if np.ndim(x) == 0 else np.asarray(x, float)

