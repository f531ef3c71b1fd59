"""granmc.integrals.wall: the bumpy-wall collision integrals by three routes.

* Monte Carlo of the collisions (contact point, velocity, collision rule),
* quadrature (velocity moments J_p in closed form, Gauss-Legendre over the caps),
* small-slip closed forms (docs/walls_bumpy.md),

plus the cap geometry against a direct Monte Carlo of the lattice (points on
the contact sphere that overlap no neighbouring wall sphere).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from granmc.errors import InputError
from granmc.integrals.wall import (LATTICES, PHI0, WALL_OUTPUTS, WallGeometry, approach_moment,
                                   cap_nodes, reduced_integrals, small_slip, wall_collide, wall_mc,
                                   wall_quadrature)

GEOMS = [WallGeometry(1.0, 1.0, "square"), WallGeometry(1.0, 1.3, "square"),
         WallGeometry(1.0, 1.0, "hexagonal"), WallGeometry(2.0, 2.4, "hexagonal"),
         WallGeometry(0.5, 0.6, "square")]
K = 4.0    # z-score bound (fixed seeds)


def _lattice_points(geom, reach):
    """Wall-sphere centres (x, y) within ``reach`` of the origin (one at it)."""
    s = geom.spacing
    n = int(reach / s) + 3
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    if geom.lattice == "square":
        x, y = s * i, s * j
    else:
        x, y = s * (i + 0.5 * j), s * (math.sqrt(3) / 2) * j
    p = np.stack([x.ravel(), y.ravel()], axis=1)
    return p[np.hypot(p[:, 0], p[:, 1]) <= reach]


# ------------------------------------------------------------------ geometry
@pytest.mark.parametrize("geom", GEOMS, ids=str)
def test_exposed_fraction_against_direct_mc_of_the_lattice(geom):
    """A point of the contact sphere (radius d) is exposed if it is above the
    wall plane and no neighbouring contact sphere contains it -- a test that
    uses neither the Voronoi cell nor Archimedes' formula."""
    rng = np.random.default_rng(11)
    n = 400_000
    v = rng.normal(size=(n, 3))
    v *= geom.d / np.linalg.norm(v, axis=1)[:, None]
    nb = _lattice_points(geom, 2 * geom.d)
    nb = nb[np.hypot(nb[:, 0], nb[:, 1]) > 1e-9]
    free = v[:, 2] > 0
    for cx, cy in nb:
        free &= (v[:, 0] - cx) ** 2 + (v[:, 1] - cy) ** 2 + v[:, 2] ** 2 >= geom.d ** 2
    p_hat = free.mean()
    p = geom.exposed_fraction
    se = math.sqrt(p * (1 - p) / n)
    assert abs(p_hat - p) < K * se, (p_hat, p, se)


@pytest.mark.parametrize("geom", GEOMS, ids=str)
def test_cap_moments_closed_forms(geom):
    M = geom.moments()
    # the cap area in closed form equals the quadrature
    assert M["M0"] == pytest.approx(geom.cap_area / geom.cell_area, rel=1e-13)
    # the caps project onto the cells: (1/A) int n_z dS = 1
    assert M["Mz"] == pytest.approx(1.0, rel=1e-13)
    # n_z dS is the projected area: (1/A) int n_x^2 n_z dS = <x^2>_cell / d^2
    s, d = geom.spacing, geom.d
    second = s * s / 12 if geom.lattice == "square" else 5 * s * s / 72
    assert M["Mxx"] > 0 and M["Mxxz"] == pytest.approx(second / d ** 2, rel=1e-12)
    # 4- and 6-fold symmetry: isotropic second moment in the plane
    assert M["Myy"] == pytest.approx(M["Mxx"], rel=1e-12)
    # the elementary closed forms of M0, Mxx, Mxxz
    C = geom.closed_moments()
    for k in ("M0", "Mz", "Mxx", "Mxxz"):
        assert C[k] == pytest.approx(M[k], rel=1e-12), k


def test_flat_wall_limit():
    """s -> 0: the caps flatten to the cell, M0 -> 1, Mxx -> 0: the ideal-gas
    flat wall, tau_z = (1 + e_w)/2, dissipation = (1 - e_w^2) phi0, no shear."""
    g = WallGeometry(1.0, 1e-3, "square")
    q = wall_quadrature(g, 0.5, 0.8)
    assert q["tau_z"] == pytest.approx(0.9 * (1 + 0.5 ** 2 * g.moments()["Mxxz"]), rel=1e-9)
    assert q["dissipation"] == pytest.approx(0.36 * PHI0, rel=1e-5)
    assert abs(q["tau_x"]) < 1e-6


def test_no_passage_criterion():
    """A flow sphere (diameter 1) fits the largest hole exactly at s_max:
    square, the centre of 4 spheres at s/sqrt 2 from each; hexagonal, the
    centre of 3 at s/sqrt 3."""
    for sw in (0.5, 1.0, 3.0):
        d = (1 + sw) / 2
        assert WallGeometry.spacing_max(sw, "square") / math.sqrt(2) == pytest.approx(d)
        assert WallGeometry.spacing_max(sw, "hexagonal") / math.sqrt(3) == pytest.approx(d)
        for lat in LATTICES:
            smax = WallGeometry.spacing_max(sw, lat)
            WallGeometry(sw, smax * (1 - 1e-9), lat)
            with pytest.raises(InputError, match="spacing"):
                WallGeometry(sw, smax, lat)


@pytest.mark.parametrize("kw, word", [
    (dict(sigma_w=0.0, spacing=0.5), "sigma_w"), (dict(sigma_w=-1, spacing=0.5), "sigma_w"),
    (dict(sigma_w=math.nan, spacing=0.5), "sigma_w"), (dict(sigma_w=1.0, spacing=0.0), "spacing"),
    (dict(sigma_w=1.0, spacing=1.5), "spacing"), (dict(sigma_w=1.0, spacing=1.0, lattice="tri"), "lattice"),
])
def test_geometry_bad_input(kw, word):
    with pytest.raises(InputError, match=word):
        WallGeometry(**kw)


def test_bad_e_w_and_slip():
    g = GEOMS[0]
    for e in (0.0, -0.1, 1.01, math.nan):
        with pytest.raises(InputError, match="e_w"):
            wall_quadrature(g, 0.1, e)
        with pytest.raises(InputError, match="e_w"):
            wall_mc(g, 0.1, e, samples=10)
    with pytest.raises(InputError, match="slip_hat"):
        wall_mc(g, math.inf, 0.9, samples=10)


# ------------------------------------------------------------------ velocity moments
@pytest.mark.parametrize("m", [-3.0, -0.7, 0.0, 0.4, 2.5])
def test_approach_moments_against_numerical_integration(m):
    for p in range(4):
        ref, _ = integrate.quad(lambda b: b ** p * stats.norm.pdf(b - m), 0, np.inf,
                                epsabs=1e-14, epsrel=1e-13)
        assert approach_moment(p, m) == pytest.approx(ref, rel=1e-10, abs=1e-14)


def test_collision_rule_immovable_partner():
    """c' = c - (1 + e_w)(c.k)k with k = -n: the normal velocity reverses with
    factor e_w, the tangential one is kept."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        c = rng.normal(size=3)
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        cp = np.empty(3)
        e = rng.uniform(0.1, 1.0)
        b = wall_collide(c, n, e, cp)
        assert b == pytest.approx(-c @ n)
        assert cp @ n == pytest.approx(-e * (c @ n))
        np.testing.assert_allclose(cp - (cp @ n) * n, c - (c @ n) * n, atol=1e-14)


# ------------------------------------------------------------------ quadrature
@pytest.mark.parametrize("geom", GEOMS, ids=str)
def test_quadrature_converged(geom):
    s = np.array([0.0, 0.3, 1.7, 6.0, 20.0, 300.0, 1e4])
    a = reduced_integrals(geom, s, 32)          # the default order
    b = reduced_integrals(geom, s, 64)
    for k in ("Sz", "D"):
        np.testing.assert_allclose(a[k], b[k], rtol=1e-10)
    # the rate's boundary layer at n_x = 0 (width 1/s_hat) converges slowest: 2e-8 at s_hat = 300
    np.testing.assert_allclose(a["R"], b["R"], rtol=1e-7)
    np.testing.assert_allclose(a["Sx"], b["Sx"], rtol=1e-10, atol=1e-15)


def test_quadrature_nodes_integrate_a_polynomial_exactly():
    """sum w n_x^2 n_y^2 over the cap against a brute-force 2D integral over the
    Voronoi cell in the projected plane (dS = d/z dx dy)."""
    g = WallGeometry(1.0, 1.2, "square")
    nx, ny, nz, w = cap_nodes(g, 48)
    d, h = g.d, g.spacing / 2
    f = lambda y, x: (x / d) ** 2 * (y / d) ** 2 * d / math.sqrt(d * d - x * x - y * y)
    ref, _ = integrate.dblquad(f, -h, h, -h, h, epsabs=1e-13, epsrel=1e-12)
    assert w @ (nx ** 2 * ny ** 2) == pytest.approx(ref / g.cell_area, rel=1e-9)


def test_symmetry_slip_reversal_quadrature():
    """x -> -x maps each lattice onto itself: the shear traction is odd in the
    slip, the normal traction, dissipation and flux even, tau_y = 0."""
    for g in GEOMS:
        for s in (0.2, 1.5, 7.0):
            a = wall_quadrature(g, s, 0.8)
            b = wall_quadrature(g, -s, 0.8)
            assert b["tau_x"] == pytest.approx(-a["tau_x"], rel=1e-13)
            for k in ("tau_z", "dissipation", "slip_work", "energy_flux", "rate"):
                assert b[k] == pytest.approx(a[k], rel=1e-13)
            assert abs(a["tau_y"]) < 1e-14
            assert a["tau_x"] < 0 and a["slip_work"] > 0


def test_derivative_identities():
    g = GEOMS[1]
    h = 1e-5
    for s in (0.3, 2.0, 9.0):
        r = reduced_integrals(g, s)
        p, m = reduced_integrals(g, s + h), reduced_integrals(g, s - h)
        assert r["dSx"] == pytest.approx((p["Sx"] - m["Sx"]) / (2 * h), rel=1e-7)
        assert r["dSz"] == pytest.approx((p["Sz"] - m["Sz"]) / (2 * h), rel=1e-6)
        assert -3 * r["Sx"] == pytest.approx((p["D"] - m["D"]) / (2 * h), rel=1e-7)


# ------------------------------------------------------------------ closed forms
@pytest.mark.parametrize("geom", GEOMS, ids=str)
def test_small_slip_closed_forms_against_quadrature(geom):
    """The series is exact to its order: the remainder of each truncation
    scales with the next power of s_hat."""
    e = 0.85
    for s in (0.01, 0.02):
        q = wall_quadrature(geom, s, e)
        c1, c2, c3 = (small_slip(geom, s, e, terms=t) for t in (1, 2, 3))
        # leading terms: relative remainders O(s^2)
        for k in ("tau_x", "tau_z", "dissipation", "slip_work"):
            assert abs(c1[k] / q[k] - 1) < 0.5 * s * s + 1e-12, (k, s)
        # three terms: relative remainders O(s^6) for tau_x, O(s^6) for D, exact-ish tau_z
        for k in ("tau_x", "tau_z", "dissipation", "energy_flux"):
            assert c3[k] == pytest.approx(q[k], rel=1e-11), (k, s)
        assert c2["rate"] == pytest.approx(q["rate"], rel=1e-7)


def test_nearly_elastic_small_slip_adiabatic_temperature():
    """Leading order: Q = n_c sqrt(T) sqrt(2/pi) [2 Mxx u_s^2 - (1 - e_w) M0 T],
    so the wall with no conduction sits at T_w = 2 Mxx u_s^2 / ((1 - e_w) M0);
    at that T the quadrature's flux vanishes to O(1 - e_w) relative to the slip work."""
    g = GEOMS[0]
    M = g.moments()
    for e in (0.999, 0.9999):
        Tw = 2 * M["Mxx"] / ((1 - e) * M["M0"])          # u_s = 1
        q = wall_quadrature(g, 1 / math.sqrt(Tw), e)
        assert abs(q["energy_flux"]) < 5 * (1 - e) * q["slip_work"]


# ------------------------------------------------------------------ Monte Carlo
CASES = [(GEOMS[0], 0.0, 0.9, 1), (GEOMS[0], 0.7, 0.9, 2), (GEOMS[2], 1.5, 0.6, 3),
         (GEOMS[3], -0.4, 1.0, 4), (GEOMS[4], 3.0, 0.8, 5)]


@pytest.mark.parametrize("geom, s, e, seed", CASES)
def test_mc_against_quadrature(geom, s, e, seed):
    mc = wall_mc(geom, s, e, samples=1 << 20, seed=seed)
    q = wall_quadrature(geom, s, e)
    for k in WALL_OUTPUTS:
        if mc.se(k) == 0:                       # slip_work at s = 0, dissipation at e = 1
            assert mc[k] == 0 and abs(q[k]) < 1e-14, k
            continue
        z = (mc[k] - q[k]) / mc.se(k)
        assert abs(z) < K, (k, mc[k], q[k], z)
    # the literal fluctuation-energy change = slip work - dissipation, sample by sample
    assert mc["energy_flux"] == pytest.approx(mc["slip_work"] - mc["dissipation"], rel=1e-9, abs=1e-12)


def test_mc_against_small_slip_closed_form():
    g = GEOMS[2]
    mc = wall_mc(g, 0.3, 0.9, samples=1 << 21, seed=21)
    cf = small_slip(g, 0.3, 0.9, terms=2)
    for k in ("tau_x", "tau_z", "dissipation", "rate"):
        assert abs(mc[k] - cf[k]) < K * mc.se(k), k


@pytest.mark.slow
def test_mc_z_scores_are_standard_normal():
    """Over 20 seeds the z-scores of tau_x and the flux have mean ~0, variance ~1."""
    g, s, e = GEOMS[1], 1.0, 0.8
    q = wall_quadrature(g, s, e)
    zs = np.array([[(r[k] - q[k]) / r.se(k) for k in ("tau_x", "energy_flux", "tau_z")]
                   for r in (wall_mc(g, s, e, samples=1 << 17, seed=100 + i) for i in range(20))])
    assert np.all(np.abs(zs.mean(axis=0)) < 4 / math.sqrt(20))
    assert np.all(np.abs(zs.var(axis=0, ddof=1) - 1) < 5 * math.sqrt(2 / 19))


def test_mc_same_seed_any_thread_count():
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads to compare thread counts (NUMBA_NUM_THREADS < 2 here)")
    g = GEOMS[2]
    a = wall_mc(g, 0.8, 0.9, samples=200_000, seed=7, threads=1)
    b = wall_mc(g, 0.8, 0.9, samples=200_000, seed=7, threads=2)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.stderr, b.stderr)
    c = wall_mc(g, 0.8, 0.9, samples=200_000, seed=8, threads=1)
    assert c["tau_x"] != a["tau_x"]


def test_result_protocol():
    r = wall_mc(GEOMS[0], 0.5, 0.9, samples=1000, seed=1)
    d = r.to_dict()
    assert set(d["values"]) == set(WALL_OUTPUTS) and d["samples"] == 1000 and d["warnings"] == []
    assert d["inputs"]["lattice"] == "square" and r.seconds >= 0
    assert set(r.components()) == set(WALL_OUTPUTS)


@pytest.mark.parametrize("integrals", ["one-collision", "traced"])
@pytest.mark.parametrize("contact", ["contact-theorem", "normal-balance"])
def test_bumpy_wall_collisions(integrals, contact):
    """BumpyWall.collisions: rate x impulse is the wall's normal traction; the
    impulse does not depend on n_c; the rate per unit density is the integrals'
    rate (quadrature, or the traced flights' own estimate) times T^1/2."""
    from granmc.flow.bumpy import BumpyWall
    from granmc.flow.closures import make_closure
    from granmc.integrals.wall import reduced_integrals
    cl = make_closure("lun", 0.9)
    w = BumpyWall(1.0, 1.2, 0.8, integrals=integrals, contact=contact)
    nu, T, slip = 0.3, 0.05, 0.25
    c = w.collisions(nu, T, slip, cl)
    tz = float(w.normal_stress(nu, T, slip, cl))
    if integrals == "one-collision" and contact == "contact-theorem":
        assert c["rate"] * c["impulse"] == pytest.approx(tz, rel=1e-9)
        R = reduced_integrals(w.geometry, slip / math.sqrt(T))["R"]
        assert c["rate_per_density"] == pytest.approx(math.sqrt(T) * R, rel=1e-12)
        assert c["rate_stderr"] == 0.0
    elif integrals == "traced" and contact == "contact-theorem":
        # the table's normal traction against the flights' own rate x impulse
        assert c["rate"] * c["impulse"] == pytest.approx(tz, rel=4 * c["impulse_stderr"] / c["impulse"] + 2e-3)
        assert 0 < c["rate_stderr"] < 1e-2 * c["rate"]
    assert c["contact_density"] == pytest.approx(float(w.contact_density(nu, cl, T, slip)), rel=1e-12)
    assert c["rate"] == pytest.approx(c["contact_density"] * c["rate_per_density"], rel=1e-12)
    other = BumpyWall(1.0, 1.2, 0.8, integrals=integrals,
                      contact="g0" if contact == "contact-theorem" else "contact-theorem").collisions(nu, T, slip, cl)
    assert other["impulse"] == c["impulse"] and other["contact_density"] != c["contact_density"]
    with pytest.raises(InputError, match="T must be > 0"):
        w.collisions(nu, 0.0, slip, cl)
