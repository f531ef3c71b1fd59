"""The ``bumpy`` wall: one layer of fixed spheres (issue 17, section 1).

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
per geometry -- Chebyshev interpolation of the quadrature on
|s_hat| <= ``S_MAX`` (Sx/s_hat and D, both even, in even Chebyshev
polynomials, so the shear flips sign exactly with the slip), with the
measured maximum relative error stored in the table -- and
:meth:`BumpyWall.response` costs a few microseconds of numpy plus a Clenshaw
sum.  Beyond ``S_MAX`` (a slip 16 times the thermal speed) the response is
computed by the quadrature itself (exact, ~1 ms), never clipped.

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

Both are stated per wall, use only ``closure.g0`` and have analytic
nu-derivatives; the DEM shear cell measures the density at contact to decide.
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
from ..integrals.wall import LATTICES, PHI0, WallGeometry, reduced_integrals
from ..theory.state import check_real
from .closures import RHO_P, Closure
from .walls import JJ_SLIP_CONST, WALL_MODELS, WallModel, WallResponse

__all__ = ["BumpyWall", "WallTable", "wall_table", "CONTACT_FACTORS", "S_MAX", "TABLE_DEGREE"]

CONTACT_FACTORS = ("contact-theorem", "g0")
S_MAX = 16.0                 # |s_hat| covered by the table
TABLE_DEGREE = 64            # first Chebyshev degree in s_hat / S_MAX (even terms used) ...
TABLE_RTOL = 1e-11           # ... raised (x 1.5) until the checked error is below this
_ORDER = 48                  # cap quadrature order (converged to ~1e-14, docs/walls_bumpy.md)


@jit
def _clenshaw_even(c, x):
    """sum_k c_k T_{2k}(x) and its x-derivative (Clenshaw in T_k(y), y = 2x^2 - 1:
    T_{2k}(x) = T_k(2x^2 - 1))."""
    y = 2.0 * x * x - 1.0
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
    val = c[0] + y * b1 - b2
    dval_dy = b1 + y * d1 - d2
    return val, dval_dy * 4.0 * x


@jit
def _eval_pair(cx, cd, x):
    """Both fitted functions and their derivatives in one call (one dispatch)."""
    hx, dhx = _clenshaw_even(cx, x)
    D, dD = _clenshaw_even(cd, x)
    return hx, dhx, D, dD


@jit
def _eval_pair_array(cx, cd, x, out):
    for i in range(x.size):
        out[0, i], out[1, i], out[2, i], out[3, i] = _eval_pair(cx, cd, x[i])


@dataclass(frozen=True)
class WallTable:
    """Chebyshev fit of the reduced wall integrals of one geometry.

    ``hx(s) = Sx(s)/s`` and ``D(s)`` on |s| <= ``s_max``, both even, as sums of
    T_{2k}(s/s_max).  ``max_rel_error`` is the largest relative deviation of
    Sx, D and Sz (each relative to its own magnitude) from the quadrature,
    measured at build time at 200 points between the nodes; ``seconds`` the
    build time (quadrature + fit + check).
    """

    geometry: WallGeometry
    s_max: float
    cx: np.ndarray
    cd: np.ndarray
    cz: np.ndarray
    max_rel_error: float
    seconds: float

    def __call__(self, s):
        """(Sx, dSx/ds, D, dD/ds) at s (|s| <= s_max; scalar or array)."""
        s = np.asarray(s, dtype=float)
        x = s / self.s_max
        if s.ndim == 0:
            hx, dhx = _clenshaw_even(self.cx, float(x))
            D, dD = _clenshaw_even(self.cd, float(x))
        else:
            out = np.empty((4, x.size))
            _eval_pair_array(self.cx, self.cd, np.ascontiguousarray(x, dtype=float).ravel(), out)
            hx, dhx, D, dD = (o.reshape(s.shape) for o in out)
        dhx = dhx / self.s_max
        dD = dD / self.s_max
        return s * hx, hx + s * dhx, D, dD

    def normal(self, s):
        """Sz(s) (the normal traction per (1 + e_w) n_c T)."""
        x = np.asarray(s, dtype=float) / self.s_max
        return _cheb.chebval(2.0 * x * x - 1.0, self.cz)


def _fit_even(f_of_s, s_max, deg):
    """Coefficients c_k of sum_k c_k T_k(2x^2 - 1) interpolating the even
    function f at the Chebyshev points of y = 2x^2 - 1 on [-1, 1]."""
    n = deg // 2 + 1
    k = np.arange(n)
    y = np.cos(np.pi * (k + 0.5) / n)
    x = np.sqrt(0.5 * (y + 1.0))            # x >= 0 with 2x^2 - 1 = y
    vals = f_of_s(s_max * x)
    return {key: _cheb.chebfit(y, v, n - 1) for key, v in vals.items()}


@lru_cache(maxsize=32)
def wall_table(geom: WallGeometry, s_max: float = S_MAX, degree: int | None = None) -> WallTable:
    """The table of ``geom`` (cached: built once per geometry and process).

    With ``degree=None`` the degree starts at :data:`TABLE_DEGREE` and grows by
    half until the checked error is below :data:`TABLE_RTOL` (larger caps
    need more: sigma_w = 2, hexagonal, s = 2.4 takes 96); a given ``degree``
    is used as it is."""
    t0 = time.perf_counter()
    degs = [degree] if degree is not None else [TABLE_DEGREE, 96, 144, 216]
    for deg in degs:
        c, err = _build(geom, s_max, deg)
        if err <= TABLE_RTOL:
            break
    return WallTable(geometry=geom, s_max=float(s_max), cx=c["hx"], cd=c["D"], cz=c["Sz"],
                     max_rel_error=float(err), seconds=time.perf_counter() - t0)


def _build(geom, s_max, degree):
    def f(s):
        r = reduced_integrals(geom, s, _ORDER)
        # Sx/s is even and finite at 0 (the nodes avoid s = 0)
        return {"hx": r["Sx"] / s, "D": r["D"], "Sz": r["Sz"]}

    c = _fit_even(f, s_max, degree)
    # check between the nodes, including s = 0 and s = s_max
    sc = np.concatenate([[0.0], np.linspace(0.0, s_max, 200)[1:] - 0.5 * s_max / 199, [s_max]])
    ref = reduced_integrals(geom, sc, _ORDER)
    y = 2.0 * (sc / s_max) ** 2 - 1.0
    hx_fit = _cheb.chebval(y, c["hx"])
    D_fit = _cheb.chebval(y, c["D"])
    Sz_fit = _cheb.chebval(y, c["Sz"])
    # Sx/s at s = 0 is -2 phi0 Mxx (the closed form of docs/walls_bumpy.md)
    pos = sc > 0
    ref_hx = np.where(pos, ref["Sx"] / np.where(pos, sc, 1.0), -2.0 * PHI0 * geom.moments()["Mxx"])
    err = max(np.max(np.abs(hx_fit - ref_hx) / np.abs(ref_hx)),
              np.max(np.abs(D_fit - ref["D"]) / np.abs(ref["D"])),
              np.max(np.abs(Sz_fit - ref["Sz"]) / np.abs(ref["Sz"])))
    return c, float(err)


class BumpyWall(WallModel):
    """A wall of fixed spheres (the ``bumpy`` model of issue 17).

    Parameters
    ----------
    wall_diameter : float
        sigma_w > 0 (flow spheres have diameter 1).
    wall_spacing : float
        Centre-to-centre distance s of neighbouring wall spheres, in
        (0, s_max) with s_max = (1 + sigma_w)/sqrt(2) (square) or
        sqrt(3)(1 + sigma_w)/2 (hexagonal): at s_max a flow sphere passes.
    e_wall : float
        Flow-wall restitution e_w in (0, 1].
    wall_lattice : {"square", "hexagonal"}
    contact : {"contact-theorem", "g0"}
        The contact factor chi_w (module docstring).

    Notes
    -----
    The table (:func:`wall_table`) is built on the first response for the
    geometry and cached for the process.
    """

    name = "bumpy"

    def __init__(self, wall_diameter: float, wall_spacing: float, e_wall: float,
                 wall_lattice: str = "square", contact: str = "contact-theorem"):
        if wall_lattice not in LATTICES:
            raise InputError(f"wall_lattice must be one of {LATTICES}, got {wall_lattice!r}")
        if contact not in CONTACT_FACTORS:
            raise InputError(f"contact must be one of {CONTACT_FACTORS}, got {contact!r}")
        sw = check_real("wall_diameter", wall_diameter, lo=0.0, lo_open=True)
        smax = WallGeometry.spacing_max(sw, wall_lattice)
        s = check_real("wall_spacing", wall_spacing, lo=0.0, hi=smax, lo_open=True, hi_open=True)
        self.e_wall = check_real("e_wall", e_wall, lo=0.0, hi=1.0, lo_open=True)
        self.geometry = WallGeometry(sw, s, wall_lattice)
        self.contact = contact

    @property
    def wall_diameter(self) -> float:
        return self.geometry.sigma_w

    @property
    def wall_spacing(self) -> float:
        return self.geometry.spacing

    @property
    def wall_lattice(self) -> str:
        return self.geometry.lattice

    def params(self) -> dict:
        return {"wall_diameter": self.wall_diameter, "wall_spacing": self.wall_spacing,
                "e_wall": self.e_wall, "wall_lattice": self.wall_lattice, "contact": self.contact}

    def check_gap(self, L: float) -> None:
        """The gap between the planes of wall-sphere centres must exceed
        1 + sigma_w: the tops of the two walls' contact spheres, else no
        flow sphere fits between the walls' spheres."""
        check_real("L", L, lo=1.0 + self.wall_diameter, lo_open=True)

    @property
    def table(self) -> WallTable:
        return wall_table(self.geometry)

    # ------------------------------------------------------------ contact factor
    def contact_factor(self, nu, closure: Closure):
        """(chi_w, d chi_w / d nu) at nu: n_c = rho_p nu chi_w."""
        g0 = closure.g0
        nu = g0.check(nu)
        g = g0._value(nu)
        dg = g0._derivative(nu)
        if self.contact == "g0":
            return g, dg
        return 1.0 + 4.0 * nu * g, 4.0 * (g + nu * dg)

    def contact_density(self, nu, closure: Closure):
        """n_c = rho_p nu chi_w: the number density of flow centres at contact
        with the caps that the model assumes (for the DEM comparison)."""
        chi, _ = self.contact_factor(nu, closure)
        return RHO_P * np.asarray(nu, float) * chi

    # ------------------------------------------------------------ the response
    def _reduced(self, sh):
        """(Sx, dSx, D, dD) at s_hat: the table inside S_MAX, quadrature outside."""
        tab = self.table
        sh = np.asarray(sh, dtype=float)
        inside = np.abs(sh) <= tab.s_max
        if np.all(inside):
            return tab(sh)
        out = [np.empty(sh.shape) for _ in range(4)]
        if np.any(inside):
            vals = tab(sh[inside])
            for o, v in zip(out, vals):
                o[inside] = v
        r = reduced_integrals(self.geometry, sh[~inside], _ORDER)
        for o, v in zip(out, (r["Sx"], r["dSx"], r["D"], -3.0 * r["Sx"])):
            o[~inside] = v
        return tuple(float(o) if sh.ndim == 0 else o for o in out)

    def response(self, nu, T, slip, closure: Closure) -> WallResponse:
        """Traction and energy flux of the wall at (nu, T, slip), with the six
        partial derivatives (analytic from the table's Chebyshev derivative)."""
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
        e = self.e_wall
        sT = np.sqrt(T)
        sh = slip / sT
        Sx, dSx, D, dD = self._reduced(sh)
        nc = RHO_P * nu * chi
        dnc = RHO_P * (chi + nu * dchi)
        a = 1.0 + e
        b = 0.5 * (1.0 - e * e)
        tau = nc * a * T * Sx
        H = -a * sh * Sx - b * D                       # energy flux per n_c T^{3/2}
        dH = -a * (Sx + sh * dSx) - b * dD
        flux = nc * T * sT * H
        tab = self.table
        err = tab.max_rel_error if np.all(np.abs(sh) <= tab.s_max) else 1e-13
        resp = WallResponse(
            shear_stress=_f(tau), energy_flux=_f(flux),
            dshear_dnu=_f(dnc * a * T * Sx), dshear_dT=_f(nc * a * (Sx - 0.5 * sh * dSx)),
            dshear_dslip=_f(nc * a * sT * dSx),
            dflux_dnu=_f(dnc * T * sT * H), dflux_dT=_f(nc * sT * (1.5 * H - 0.5 * sh * dH)),
            dflux_dslip=_f(nc * T * dH),
            # a bound from the table's fit (slip work and dissipation separately), not an SE
            stderr={"shear_stress": _f(err * np.abs(tau)),
                    "energy_flux": _f(err * nc * T * sT * (np.abs(a * sh * Sx) + np.abs(b * D)))})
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
        tab = self.table
        if abs(sh) <= tab.s_max:
            x = sh / tab.s_max
            hx, dhx, D, dD = _eval_pair(tab.cx, tab.cd, x)
            Sx = sh * hx
            dSx = hx + sh * dhx / tab.s_max
            dD = dD / tab.s_max
            err = tab.max_rel_error
        else:
            Sx, dSx, D, dD = (float(v) for v in self._reduced(sh))
            err = 1e-13
        e = self.e_wall
        nc = RHO_P * nu * chi
        dnc = RHO_P * (chi + nu * dchi)
        a = 1.0 + e
        b = 0.5 * (1.0 - e * e)
        H = -a * sh * Sx - b * D
        dH = -a * (Sx + sh * dSx) - b * dD
        T32 = T * sT
        tau = nc * a * T * Sx
        return WallResponse(
            shear_stress=tau, energy_flux=nc * T32 * H,
            dshear_dnu=dnc * a * T * Sx, dshear_dT=nc * a * (Sx - 0.5 * sh * dSx),
            dshear_dslip=nc * a * sT * dSx,
            dflux_dnu=dnc * T32 * H, dflux_dT=nc * sT * (1.5 * H - 0.5 * sh * dH),
            dflux_dslip=nc * T * dH,
            stderr={"shear_stress": err * abs(tau),
                    "energy_flux": err * nc * T32 * (abs(a * sh * Sx) + abs(b * D))})

    def normal_stress(self, nu, T, slip, closure: Closure):
        """The normal traction the wall exerts on the flow (along +z for the
        bottom wall): n_c T (1 + e_w) Sz(s_hat)."""
        chi, _ = self.contact_factor(nu, closure)
        T = np.asarray(T, float)
        sh = np.asarray(slip, float) / np.sqrt(T)
        if np.any(np.abs(sh) > self.table.s_max):
            Sz = reduced_integrals(self.geometry, sh, _ORDER)["Sz"]
        else:
            Sz = self.table.normal(sh)
        return _f(RHO_P * np.asarray(nu, float) * chi * T * (1.0 + self.e_wall) * Sz)

    def equivalent_specularity(self, nu, closure: Closure, nu_w: float) -> float:
        """The Johnson-Jackson specularity phi whose slip stress equals this
        wall's at small slip: -(pi sqrt(3)/6) phi rho_p nu g0 sqrt(T) u_s/nu_w
        = -(1 + e_w) n_c sqrt(T) u_s 2 phi0 Mxx (docs/walls_bumpy.md), i.e.
        phi = 2 phi0 (1 + e_w) Mxx nu_w chi_w / (JJ_SLIP_CONST g0)."""
        chi, _ = self.contact_factor(nu, closure)
        Mxx = self.geometry.moments()["Mxx"]
        return _f(2.0 * PHI0 * (1.0 + self.e_wall) * Mxx * nu_w * chi
                  / (JJ_SLIP_CONST * closure.g0(nu)))


_SCALARS = (float, int, np.floating, np.integer)


def _scalar(x) -> bool:
    # isinstance, not np.ndim: np.ndim costs microseconds, the solver's hot path is scalars
    return isinstance(x, _SCALARS) and not isinstance(x, bool)


def _f(x):
    return float(x) if np.ndim(x) == 0 else np.asarray(x, float)


WALL_MODELS["bumpy"] = BumpyWall
