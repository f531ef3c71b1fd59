"""Collision integrals of flow spheres with a bumpy wall of fixed spheres.

The wall (the ``bumpy`` model) is one layer of immovable spheres of
diameter ``sigma_w`` whose centres lie in the plane z = 0 on a ``square`` or
``hexagonal`` lattice of spacing ``s`` (centre-to-centre distance; one lattice
vector along x, the direction of slip).  Flow spheres (sigma = m = 1) fill
z > 0.  A flow centre touches wall sphere j when it lies on the *contact
sphere* of radius d = (1 + sigma_w)/2 about the wall centre; with outward unit
normal n (from the wall centre to the flow centre) the collision is impending
when b = -c.n > 0.  The collision rule (5)-(6) with an immovable partner
(k = -n from the flow sphere to the wall sphere, the whole impulse on the flow
sphere) is

    c' = c - (1 + e_w)(c.k) k = c + (1 + e_w) b n.

Exposed caps.  Since every contact sphere has the same radius and its centre
in one plane, the upper envelope of the union of contact spheres over a point
rho of the plane belongs to the wall sphere nearest to rho: the exposed cap of
a wall sphere is its upper contact hemisphere over its Voronoi cell (a square
of side s, or a regular hexagon of apothem s/2).  It is reachable from above
(a vertical line meets it first) and nothing else is reachable as long as the
discs of radius d cover the plane, i.e. the covering radius of the lattice,
(s/2)/cos(pi/N) with N = 4 (square) or 6 (hexagonal) edges of the cell, is
below d: that is the no-passage criterion of :class:`WallGeometry`.

Integrals.  The flow at the wall is a Maxwellian about the slip velocity
u_s x (u_s = u_flow - u_wall, in the frame of the wall) at temperature T
(3T = <C^2>), with number density n_c of flow centres at contact.  Per unit wall
area (area per wall sphere A = s^2 or (sqrt 3/2) s^2), with s_hat = u_s/sqrt(T),

    traction on the flow   t   = n_c T (1 + e_w)  (1/A) int_cap n  J2(-s_hat n_x) dS
    dissipation            Gam = n_c T^{3/2} (1 - e_w^2)/2 (1/A) int_cap J3(-s_hat n_x) dS
    collision rate         R   = n_c T^{1/2}  (1/A) int_cap J1(-s_hat n_x) dS
    slip work              W   = -u_s t_x
    fluctuation-energy flux into the flow   Q = W - Gam

where J_p(m) = E[b^p; b > 0] for b ~ N(m, 1) is the p-th moment of the
approach speed (the Maxwellian integrated over velocities analytically).  The
energy flux is the rate of change of the flow's fluctuation energy (1/2)|C|^2,
C = c - u_s x, per unit area: per collision Delta(C^2/2) = Delta(c^2/2) - u_s
Delta c_x, and Delta(c^2/2) = -(1 - e_w^2) b^2/2 in the wall frame.  The
reduced, dimensionless integrals (per unit n_c and powers of T) depend only
on s_hat and the geometry; e_w enters through the exact factors (1 + e_w) and
(1 - e_w^2).  The derivation, the small-slip closed forms and their checks are
in docs/walls_bumpy.md.

Two routes:

* :func:`wall_mc` -- Monte Carlo of the collisions themselves (numba kernel,
  contact points uniform on the cap, velocities from the Maxwellian, the
  collision rule applied literally) on the package's Monte Carlo engine
  (:mod:`granmc.integrals.engine`: per-chunk random streams, thread-count
  independent, with standard errors, interruptible);
* :func:`wall_quadrature` -- the velocity moments in closed form and
  Gauss-Legendre quadrature over the caps (dS = d^2 sin(theta) dtheta dphi;
  panels: the two halves of each of the N edge wedges of the cell, theta
  scaled to the wedge's rim), spectrally convergent; error estimate =
  difference to half the order.

:func:`small_slip` gives the closed forms in the small-slip limit.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.special import erf, roots_legendre

from .._numba import jit
from ..errors import InputError
from ..names import DEFAULT_SAMPLES
from ..results import Result
from ..theory.state import check_int, check_real
from .engine import ChunkedMC, Sampling
from .rng import _normal, _uniform, run_streams

__all__ = ["WallGeometry", "LATTICES", "WALL_OUTPUTS", "WallIntegrals", "wall_mc", "wall_quadrature",
           "small_slip", "approach_moment", "reduced_integrals", "cap_nodes", "wall_collide", "ORDER",
           "check_spacing"]

LATTICES = ("square", "hexagonal")
_NEDGE = {"square": 4, "hexagonal": 6}
SQRT_2PI = math.sqrt(2.0 * math.pi)
PHI0 = 1.0 / SQRT_2PI            # standard normal density at 0

#: outputs of the two routes, reduced: tractions per (n_c T), energies per
#: (n_c T^{3/2}), rate per (n_c T^{1/2})
WALL_OUTPUTS = ("tau_x", "tau_y", "tau_z", "dissipation", "slip_work", "energy_flux", "rate")
#: default cap-quadrature order (converged to ~1e-13 for s_hat up to 1e4, docs/walls_bumpy.md)
ORDER = 32


# --------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class WallGeometry:
    """One layer of fixed wall spheres (the ``bumpy`` wall).

    Parameters
    ----------
    sigma_w : float
        Wall-sphere diameter (flow-sphere diameter = 1), > 0.
    spacing : float
        Centre-to-centre distance s of nearest wall spheres, in
        (0, s_max): s_max = 2 d cos(pi/N), d = (1 + sigma_w)/2, N = 4 (square)
        or 6 (hexagonal), i.e. (1 + sigma_w)/sqrt(2) or sqrt(3)(1 + sigma_w)/2.
        At s >= s_max the largest hole of the lattice admits a flow sphere
        and it passes through the wall.  (s < sigma_w, overlapping wall spheres,
        is allowed: the caps are then shallower; s -> 0 is a flat wall.)
    lattice : {"square", "hexagonal"}
        Square, or triangular (hexagonal close-packed layer); a nearest-neighbour
        direction along x (the slip direction) in both.
    """

    sigma_w: float
    spacing: float
    lattice: str = "square"

    def __post_init__(self):
        if self.lattice not in LATTICES:
            raise InputError(f"lattice must be one of {LATTICES}, got {self.lattice!r}")
        sw = check_real("sigma_w", self.sigma_w, lo=0.0, lo_open=True)
        object.__setattr__(self, "sigma_w", sw)
        object.__setattr__(self, "spacing", check_spacing("spacing", self.spacing, sw, self.lattice))

    @staticmethod
    def spacing_max(sigma_w: float, lattice: str) -> float:
        """The spacing at which a flow sphere (diameter 1) fits the largest hole
        of the lattice at the plane of the wall centres: covering radius
        (s/2)/cos(pi/N) = d."""
        return (1.0 + sigma_w) * math.cos(math.pi / _NEDGE[lattice])

    # derived quantities ------------------------------------------------------
    @property
    def d(self) -> float:
        """Contact distance (1 + sigma_w)/2 of a flow and a wall centre."""
        return 0.5 * (1.0 + self.sigma_w)

    @property
    def nedge(self) -> int:
        return _NEDGE[self.lattice]

    @property
    def cell_area(self) -> float:
        """Wall area per wall sphere: s^2 (square), (sqrt 3/2) s^2 (hexagonal)."""
        s = self.spacing
        return s * s if self.lattice == "square" else 0.5 * math.sqrt(3.0) * s * s

    @property
    def a(self) -> float:
        """Apothem of the Voronoi cell over d, s/(2d) (< cos(pi/N))."""
        return self.spacing / (2.0 * self.d)

    @property
    def nz_min(self) -> float:
        """Lowest n_z on the cap (at the cell corners)."""
        r = self.a / math.cos(math.pi / self.nedge)
        return math.sqrt(max(0.0, 1.0 - r * r))

    @property
    def cap_area(self) -> float:
        """Exposed area of one contact sphere (radius d), closed form:
        2N d^2 [pi/N - asin(t/b) + a atan(a t / sqrt(b^2 - t^2))],
        t = sin(pi/N), b^2 = 1 - a^2 (docs/walls_bumpy.md)."""
        N, a = self.nedge, self.a
        t = math.sin(math.pi / N)
        b2 = 1.0 - a * a
        b = math.sqrt(b2)
        f1 = math.asin(t / b) - a * math.atan(a * t / math.sqrt(b2 - t * t))
        return 2.0 * N * self.d ** 2 * (math.pi / N - f1)

    @property
    def exposed_fraction(self) -> float:
        """Exposed cap area over the whole contact sphere, cap_area/(4 pi d^2)."""
        return self.cap_area / (4.0 * math.pi * self.d ** 2)

    def edge_angles(self) -> np.ndarray:
        """Directions of the outward normals of the cell's edges (radians)."""
        N = self.nedge
        return np.arange(N) * (2.0 * math.pi / N)

    def to_dict(self) -> dict:
        return {"sigma_w": self.sigma_w, "spacing": self.spacing, "lattice": self.lattice}

    def closed_moments(self) -> dict:
        """The cap moments in elementary closed form (docs/walls_bumpy.md):
        with h = pi/N, a = s/(2d), b^2 = 1 - a^2, t = sin h, w = tan h,

        * I1 = asin(t/b) - a atan(a t / sqrt(b^2 - t^2)) = int_0^h n_z,min(psi) dpsi,
        * I3 = I1 - (a^2 w/2) sqrt(b^2 - a^2 w^2) - (a b^2/2) asin(a w/b)
          = int_0^h n_z,min(psi)^3 dpsi,
        * M0 = (2N d^2/A)(h - I1), Mzz = (2N d^2/(3A))(h - I3),
          Mxx = Myy = (M0 - Mzz)/2 (4- or 6-fold symmetry), Mz = 1,
          Mxxz = <x^2>_cell/d^2 = s^2/(12 d^2) (square), 5 s^2/(72 d^2) (hexagonal).
        """
        N, a, d = self.nedge, self.a, self.d
        h = math.pi / N
        b2 = 1.0 - a * a
        b = math.sqrt(b2)
        t, w = math.sin(h), math.tan(h)
        I1 = math.asin(t / b) - a * math.atan(a * t / math.sqrt(b2 - t * t))
        I3 = I1 - 0.5 * a * a * w * math.sqrt(b2 - a * a * w * w) - 0.5 * a * b2 * math.asin(a * w / b)
        k = 2.0 * N * d * d / self.cell_area
        M0 = k * (h - I1)
        Mzz = k * (h - I3) / 3.0
        s2 = self.spacing ** 2 / d ** 2
        return {"M0": M0, "Mz": 1.0, "Mxx": 0.5 * (M0 - Mzz), "Mzz": Mzz,
                "Mxxz": s2 / 12.0 if self.lattice == "square" else 5.0 * s2 / 72.0}

    def moments(self, order: int = 32) -> dict:
        """Geometric moments of the cap per unit wall area, (1/A) int_cap f dS,
        for f = 1 (M0), n_z (Mz, = 1 exactly: the caps project onto the cells),
        n_x^2 (Mxx), n_x^4 (Mxxxx), n_x^2 n_z (Mxxz), n_x^6 (Mx6), by the cap
        quadrature (spectral; ~1e-15 at the default order)."""
        return dict(_moments(self, order))


def check_spacing(name: str, spacing, sigma_w: float, lattice: str) -> float:
    """``spacing`` as a float in (0, s_max(sigma_w, lattice)), or InputError
    naming ``name``, the range and why (a flow sphere passes the wall)."""
    smax = WallGeometry.spacing_max(sigma_w, lattice)
    form = "(1 + sigma_w)/sqrt(2)" if lattice == "square" else "sqrt(3)(1 + sigma_w)/2"
    try:
        return check_real(name, spacing, lo=0.0, hi=smax, lo_open=True, hi_open=True)
    except InputError as exc:
        got = str(exc).rsplit(", got ", 1)[-1]
        raise InputError(f"{name} must be in (0, {smax:g}) for a {lattice} wall of diameter "
                         f"{sigma_w:g}: at {form} a flow sphere passes between the wall spheres; "
                         f"got {got}") from None


@lru_cache(maxsize=64)
def _moments(geom: WallGeometry, order: int):
    nx, ny, nz, w = cap_nodes(geom, order)
    return (("M0", float(w.sum())), ("Mz", float(w @ nz)), ("Mxx", float(w @ nx**2)),
            ("Myy", float(w @ ny**2)), ("Mxxxx", float(w @ nx**4)),
            ("Mxxz", float(w @ (nx**2 * nz))), ("Mx6", float(w @ nx**6)))


@lru_cache(maxsize=64)
def _cap_nodes_cached(geom: WallGeometry, order: int):
    N, d, a = geom.nedge, geom.d, geom.a
    h = math.pi / N
    x, wx = roots_legendre(order)
    # each edge wedge split at its normal (psi = 0), so that the lines phi = k pi/N --
    # among them phi = +-pi/2, where n_x = 0 and the integrands have a boundary layer
    # of width 1/s_hat at large slip -- are ends of Gauss-Legendre panels
    psi = np.concatenate([0.5 * h * (x - 1.0), 0.5 * h * (x + 1.0)])
    wpsi = np.concatenate([0.5 * h * wx, 0.5 * h * wx])
    r = a / np.cos(psi)                           # rim: sin(theta_max) = a / cos(psi)
    thmax = np.arcsin(r)
    tau = 0.5 * (x + 1.0)                         # theta = theta_max * tau
    wtau = 0.5 * wx
    th = thmax[:, None] * tau[None, :]
    wt = (wpsi * thmax)[:, None] * wtau[None, :] * np.sin(th) * (d * d / geom.cell_area)
    nxs, nys, nzs, ws = [], [], [], []
    for phe in geom.edge_angles():
        phi = phe + psi[:, None] + 0.0 * th
        st = np.sin(th)
        nxs.append((st * np.cos(phi)).ravel())
        nys.append((st * np.sin(phi)).ravel())
        nzs.append(np.cos(th).ravel())
        ws.append(wt.ravel())
    out = tuple(np.concatenate(v) for v in (nxs, nys, nzs, ws))
    for v in out:
        v.setflags(write=False)
    return out


@lru_cache(maxsize=64)
def _half_nodes_cached(geom: WallGeometry, order: int):
    # y -> -y maps both lattices (a nearest-neighbour direction along x) and the
    # panels onto themselves: for integrands of n_x, n_z only, the panels with
    # n_y > 0 carry half of every integral (no node lies on n_y = 0: phi = 0, pi
    # are panel ends)
    nx, ny, nz, w = _cap_nodes_cached(geom, order)
    keep = ny > 0
    out = (nx[keep], nz[keep], 2.0 * w[keep])
    for v in out:
        v.setflags(write=False)
    return out


def cap_nodes(geom: WallGeometry, order: int = ORDER):
    """Quadrature nodes on the exposed cap: (n_x, n_y, n_z, w) with
    sum w f(n) ~ (1/A) int_cap f dS.  Gauss-Legendre of ``order`` nodes in the
    angle psi on each half of each edge wedge and ``order`` in
    theta/theta_max(psi): 2 N order^2 nodes."""
    order = check_int("order", order, 2, 4096)
    return _cap_nodes_cached(geom, order)


# --------------------------------------------------------------------------- velocity moments
def approach_moment(p: int, m):
    """J_p(m) = E[b^p; b > 0] for b ~ N(m, 1), p = 0..3, in closed form
    (J_p' = p J_{p-1}, J_0' = phi): the velocity integrals of the wall
    collision with mean approach speed m = -s_hat n_x."""
    m = np.asarray(m, dtype=float)
    Phi = 0.5 * (1.0 + erf(m / math.sqrt(2.0)))
    ph = PHI0 * np.exp(-0.5 * m * m)
    if p == 0:
        return Phi
    if p == 1:
        return m * Phi + ph
    if p == 2:
        return (1.0 + m * m) * Phi + m * ph
    if p == 3:
        return (m ** 3 + 3.0 * m) * Phi + (m * m + 2.0) * ph
    raise InputError(f"p must be in [0, 3], got {p}")


def reduced_integrals(geom: WallGeometry, slip_hat, order: int = ORDER) -> dict:
    """The e_w-free integrals, (1/A) int_cap ... dS, at s_hat (array ok):

    * ``Sx`` = int n_x J2, ``Sz`` = int n_z J2 (tractions tau = (1 + e_w) S),
    * ``D`` = int J3 (dissipation = (1 - e_w^2) D / 2),
    * ``R`` = int J1 (collision rate),
    * ``dSx``, ``dSz``: their exact s_hat-derivatives, -2 int n_x^2 J1 and
      -2 int n_x n_z J1 (from J_p' = p J_{p-1}); dD/ds_hat = -3 Sx exactly.
    """
    order = check_int("order", order, 2, 4096)
    nx, nz, w = _half_nodes_cached(geom, order)
    sh = np.atleast_1d(np.asarray(slip_hat, dtype=float))
    m = -sh[:, None] * nx[None, :]
    Phi = 0.5 * (1.0 + erf(m * (1.0 / math.sqrt(2.0))))
    ph = PHI0 * np.exp(-0.5 * m * m)
    m2 = m * m
    j1 = m * Phi + ph
    j2 = (1.0 + m2) * Phi + m * ph
    j3 = (m2 + 3.0) * m * Phi + (m2 + 2.0) * ph
    out = {"Sx": j2 @ (w * nx), "Sz": j2 @ (w * nz), "D": j3 @ w, "R": j1 @ w,
           "dSx": -2.0 * (j1 @ (w * nx * nx)), "dSz": -2.0 * (j1 @ (w * nx * nz))}
    if np.ndim(slip_hat) == 0:
        out = {k: float(v[0]) for k, v in out.items()}
    return out


def _assemble(Sx, Sy, Sz, D, R, slip_hat, e_w):
    tx, ty, tz = (1.0 + e_w) * Sx, (1.0 + e_w) * Sy, (1.0 + e_w) * Sz
    diss = 0.5 * (1.0 - e_w * e_w) * D
    work = -slip_hat * tx
    return np.array([tx, ty, tz, diss, work, work - diss, R])


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, repr=False)
class WallIntegrals(Result):
    """The reduced wall integrals (:data:`WALL_OUTPUTS`) with uncertainties.

    ``values``/``stderr`` are length-7 arrays in :data:`WALL_OUTPUTS` order:
    tractions per n_c T, energies per n_c T^{3/2}, the rate per n_c T^{1/2}.
    ``stderr`` is the MC standard error, or for the quadrature the difference
    to half the order.  ``samples`` is 0 for the quadrature.
    """

    values: np.ndarray
    stderr: np.ndarray
    samples: int
    seconds: float
    method: str
    geometry: WallGeometry
    slip_hat: float
    e_w: float
    seed: int | None = None
    warnings: list = field(default_factory=list)

    @property
    def inputs(self) -> dict:
        return {**self.geometry.to_dict(), "slip_hat": self.slip_hat, "e_w": self.e_w,
                "method": self.method, "seed": self.seed}

    def __getitem__(self, name: str) -> float:
        return float(self.values[WALL_OUTPUTS.index(name)])

    def se(self, name: str) -> float:
        return float(self.stderr[WALL_OUTPUTS.index(name)])

    def components(self) -> dict:
        return {k: (float(v), float(s)) for k, v, s in zip(WALL_OUTPUTS, self.values, self.stderr)}

    def _payload(self) -> dict:
        return {"values": dict(zip(WALL_OUTPUTS, self.values.tolist())),
                "stderr": dict(zip(WALL_OUTPUTS, self.stderr.tolist())),
                "samples": self.samples, "seconds": self.seconds, "method": self.method}


def _check_common(slip_hat, e_w):
    slip_hat = check_real("slip_hat", slip_hat)
    e_w = check_real("e_w", e_w, lo=0.0, hi=1.0, lo_open=True)
    return slip_hat, e_w


def wall_quadrature(geom: WallGeometry, slip_hat: float, e_w: float, order: int = ORDER) -> WallIntegrals:
    """Deterministic route: closed-form velocity moments J_p and Gauss-Legendre
    over the caps (``order`` nodes per direction and edge wedge).  The error
    estimate is |value(order) - value(order // 2)|."""
    slip_hat, e_w = _check_common(slip_hat, e_w)
    order = check_int("order", order, 4, 4096)
    t0 = time.perf_counter()
    vals = []
    for o in (order, order // 2):
        r = reduced_integrals(geom, slip_hat, o)
        nx, ny, _, w = cap_nodes(geom, o)
        Sy = float(approach_moment(2, -slip_hat * nx) @ (w * ny))
        vals.append(_assemble(r["Sx"], Sy, r["Sz"], r["D"], r["R"], slip_hat, e_w))
    return WallIntegrals(values=vals[0], stderr=np.abs(vals[0] - vals[1]), samples=0,
                         seconds=time.perf_counter() - t0, method="quadrature", geometry=geom,
                         slip_hat=slip_hat, e_w=e_w)


# --------------------------------------------------------------------------- Monte Carlo
NOUT_MC = 7


@jit(inline=True)
def wall_collide(c, n, e_w, cp):
    """The collision rule (5)-(6) with an immovable partner: write
    c' = c - (1 + e_w)(c.k) k, k = -n (flow sphere -> wall sphere), into ``cp``.
    Returns the approach speed b = c.k = -c.n (impending when > 0)."""
    b = -(c[0] * n[0] + c[1] * n[1] + c[2] * n[2])
    j = (1.0 + e_w) * b
    for i in range(3):
        cp[i] = c[i] + j * n[i]
    return b


@jit(inline=True)
def _in_cell(px, py, hexagonal, half):
    """Is the projection (px, py) inside the Voronoi cell (apothem ``half``)?"""
    if hexagonal:
        c = 0.8660254037844386
        return (abs(px) <= half and abs(0.5 * px + c * py) <= half
                and abs(0.5 * px - c * py) <= half)
    return abs(px) <= half and abs(py) <= half


@jit
def _chunk_wall(rng, nsamp, hexagonal, half, d, nz_lo, weight, slip_hat, e_w, acc, acc2):
    """``nsamp`` samples: contact point uniform on the hemisphere band
    n_z in [nz_lo, 1] (kept if over the cell), velocity from the Maxwellian
    about (slip_hat, 0, 0); the collision rule applied; integrands times the
    flux b (impending only) times ``weight`` = band area / cell area."""
    c = np.empty(3)
    n = np.empty(3)
    cp = np.empty(3)
    v = np.zeros(NOUT_MC)
    for _ in range(nsamp):
        for i in range(NOUT_MC):
            v[i] = 0.0
        nz = nz_lo + (1.0 - nz_lo) * _uniform(rng)
        ph = 2.0 * math.pi * _uniform(rng)
        st = math.sqrt(max(0.0, 1.0 - nz * nz))
        n[0] = st * math.cos(ph)
        n[1] = st * math.sin(ph)
        n[2] = nz
        c[0] = slip_hat + _normal(rng)
        c[1] = _normal(rng)
        c[2] = _normal(rng)
        if _in_cell(d * n[0], d * n[1], hexagonal, half):
            b = wall_collide(c, n, e_w, cp)
            if b > 0.0:
                f = weight * b
                # momentum given to the flow sphere (the wall's traction)
                v[0] = f * (cp[0] - c[0])
                v[1] = f * (cp[1] - c[1])
                v[2] = f * (cp[2] - c[2])
                # dissipation / (1 - e_w^2): minus the energy change of the
                # e_w = 0 collision (Delta E(e) = (1 - e^2) Delta E(0) exactly),
                # from its post-collision velocity c + b n
                e0 = 0.0
                for i in range(3):
                    p0 = c[i] + b * n[i]
                    e0 += p0 * p0 - c[i] * c[i]
                v[3] = -0.5 * f * e0
                # fluctuation energy change (1/2)(|c' - u_s|^2 - |c - u_s|^2), literal
                q = 0.0
                for i in range(3):
                    a1 = cp[i] - (slip_hat if i == 0 else 0.0)
                    a0 = c[i] - (slip_hat if i == 0 else 0.0)
                    q += a1 * a1 - a0 * a0
                v[4] = 0.5 * f * q
                v[5] = f
        for i in range(NOUT_MC):
            acc[i] += v[i]
            acc2[i] += v[i] * v[i]


def wall_mc(geom: WallGeometry, slip_hat: float, e_w: float, *, samples: int = DEFAULT_SAMPLES,
            seed: int = 0, threads: int | None = None) -> WallIntegrals:
    """Monte Carlo route: contact points uniform on the exposed caps, velocities
    from the Maxwellian about the slip, the immovable-partner collision rule.

    Parameters
    ----------
    geom : WallGeometry
    slip_hat : float
        u_s / sqrt(T).
    e_w : float
        Flow-wall restitution in (0, 1].
    samples : int
        Number of (contact point, velocity) samples, >= 2.
    seed : int
        The one seed; chunk j of 2^15 samples draws from stream (seed, j)
        (:mod:`granmc.integrals.engine`), so the numbers do not depend on
        ``threads``.
    threads : int, optional
        numba threads for this call (restored on return).

    Returns
    -------
    WallIntegrals
        ``slip_work`` is -s_hat tau_x of the same samples; ``energy_flux`` is
        the literal fluctuation-energy change (not W - dissipation), so the
        identity Q = W - Gam is a check of the kernel.
    """
    slip_hat, e_w = _check_common(slip_hat, e_w)
    samples = check_int("samples", samples, 2, accept_float=True)
    seed = check_int("seed", seed, 0, accept_float=True)
    # the band n_z in [nz_lo, 1] contains the whole cap (nz_lo = its corners)
    nz_lo = max(0.0, geom.nz_min - 1e-12)
    weight = 2.0 * math.pi * geom.d ** 2 * (1.0 - nz_lo) / geom.cell_area
    args = (geom.lattice == "hexagonal", 0.5 * geom.spacing, geom.d, nz_lo, weight, slip_hat, e_w)

    def kernel(states, counts):
        return run_streams(_chunk_wall, states, counts, args, (NOUT_MC, NOUT_MC)) + (None,)

    acc = ChunkedMC(kernel, seed, 0, nout=NOUT_MC)
    with Sampling(threads) as run:
        run.sample([acc], samples=samples)
    mean, se = acc.mean_se()
    # kernel slots: tau_x, tau_y, tau_z, D/(1-e^2)... -> WALL_OUTPUTS
    g = 1.0 - e_w * e_w
    vals = np.array([mean[0], mean[1], mean[2], g * mean[3], -slip_hat * mean[0], mean[4], mean[5]])
    ses = np.array([se[0], se[1], se[2], g * se[3], abs(slip_hat) * se[0], se[4], se[5]])
    return WallIntegrals(values=vals, stderr=ses, samples=samples, seconds=run.seconds, method="mc",
                         geometry=geom, slip_hat=slip_hat, e_w=e_w, seed=seed)


# --------------------------------------------------------------------------- closed forms
def small_slip(geom: WallGeometry, slip_hat, e_w: float, *, terms: int = 2) -> dict:
    """Closed forms of the reduced integrals for small s_hat (docs/walls_bumpy.md).

    With the cap moments M0, Mxx, Mxxxx, Mxxz, Mx6 (:meth:`WallGeometry.moments`):

    * tau_x = -(1 + e_w) phi0 [2 Mxx s + (1/3) Mxxxx s^3 - (1/60) Mx6 s^5],
    * tau_z = (1 + e_w) [1/2 + (1/2) Mxxz s^2]            (+ O(s^6)),
    * dissipation = (1 - e_w^2) phi0 [M0 + (3/2) Mxx s^2 + (1/8) Mxxxx s^4],
    * slip_work = -s tau_x, energy_flux = slip_work - dissipation,
    * rate = phi0 [M0 + (1/2) Mxx s^2 + ...],

    phi0 = 1/sqrt(2 pi); ``terms`` = 1 keeps the leading term of each (the
    nearly elastic, small-slip limit), 2 or 3 the next ones.
    """
    terms = check_int("terms", terms, 1, 3)
    e_w = check_real("e_w", e_w, lo=0.0, hi=1.0, lo_open=True)
    s = np.asarray(slip_hat, dtype=float)
    M = geom.moments()
    c = [1.0, 1.0 if terms >= 2 else 0.0, 1.0 if terms >= 3 else 0.0]
    tx = -(1 + e_w) * PHI0 * (2 * M["Mxx"] * s + c[1] * M["Mxxxx"] * s**3 / 3
                              - c[2] * M["Mx6"] * s**5 / 60)
    tz = (1 + e_w) * (0.5 * M["Mz"] + c[1] * 0.5 * M["Mxxz"] * s**2)
    diss = (1 - e_w**2) * PHI0 * (M["M0"] + c[1] * 1.5 * M["Mxx"] * s**2
                                  + c[2] * M["Mxxxx"] * s**4 / 8)
    rate = PHI0 * (M["M0"] + c[1] * 0.5 * M["Mxx"] * s**2)
    work = -s * tx
    return {"tau_x": tx, "tau_y": 0.0 * s, "tau_z": tz, "dissipation": diss, "slip_work": work,
            "energy_flux": work - diss, "rate": rate}
