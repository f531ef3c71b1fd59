"""The traced-flight bumpy-wall integrals (granmc.integrals.wall_traced) and their
table (granmc.flow.bumpy_traced): exact limits, the independent first-collision
route, symmetry, calibration, and the wall model built on them."""
import math

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.flow.bumpy import BumpyWall
from granmc.flow.bumpy_traced import traced_table
from granmc.flow.closures import make_closure
from granmc.flow.walls import finite_difference_response
from granmc.integrals.wall import PHI0, WallGeometry, wall_quadrature
from granmc.integrals.wall_traced import FIRST_OUTPUTS, wall_traced_mc, wall_visible_mc

K = 4.0
N = 2 ** 18
GEOMS = [WallGeometry(1.0, 1.0), WallGeometry(1.0, 1.2), WallGeometry(1.0, 1.5, "hexagonal"),
         WallGeometry(2.0, 2.4, "hexagonal")]
IDS = ["square-1", "square-1.2", "hex-1.5", "hex-sw2"]


@pytest.mark.parametrize("geom", GEOMS, ids=IDS)
def test_equilibrium_equals_the_one_collision_integrals(geom):
    """e_w = 1, no slip: equilibrium, every cap point sees the Maxwellian
    (Liouville), so the traced integrals are the one-collision ones: tau_z = 1,
    collisions per entry = M0, the energy change of every flight exactly 0."""
    r = wall_traced_mc(geom, 0.0, 1.0, samples=N, seed=11)
    q = wall_quadrature(geom, 0.0, 1.0)
    for k in ("tau_x", "tau_y", "tau_z", "rate"):
        assert abs(r[k] - q[k]) <= K * r.se(k), k
    assert r["tau_z"] == pytest.approx(1.0, abs=K * r.se("tau_z"))
    M0 = geom.moments()["M0"]
    assert abs(r.collisions_per_entry - M0) <= K * r.collisions_per_entry_se
    assert r["dissipation"] == 0.0
    assert abs(r["energy_flux"]) < 1e-12
    # a covered plane: every entering flight collides once at least
    m, se = r.first_collision("rate")
    assert m == pytest.approx(PHI0, rel=1e-12) and se < 1e-8


@pytest.mark.parametrize("geom", GEOMS, ids=IDS)
@pytest.mark.parametrize("s_hat, e_w", [(0.0, 0.8), (1.0, 0.8), (2.5, 0.95), (-4.0, 0.6)])
def test_first_collision_against_the_visible_set_route(geom, s_hat, e_w):
    """The first collision of the traced flights equals the one-collision sampler
    restricted to contact points whose backward ray is unobstructed."""
    r = wall_traced_mc(geom, s_hat, e_w, samples=N, seed=5)
    v, vse = wall_visible_mc(geom, s_hat, e_w, samples=4 * N, seed=6)
    for k, name in enumerate(FIRST_OUTPUTS):
        m, se = r.first_collision(name)
        assert abs(m - v[k]) <= K * math.hypot(se, vse[k]), (name, m, v[k])


@pytest.mark.slow
@pytest.mark.parametrize("geom", GEOMS[:2], ids=IDS[:2])
def test_flat_wall_limit(geom):
    """s -> 0 at fixed sigma_w: no shadowing, one collision, the one-collision
    (flat-wall) integrals; sigma_w -> infinity at fixed s: the multiple
    collisions and the gap to the one-collision integrals shrink."""
    flat = WallGeometry(geom.sigma_w, 0.05 * geom.spacing)
    for s_hat in (0.0, 1.5):
        r = wall_traced_mc(flat, s_hat, 0.8, samples=N // 2, seed=2)
        q = wall_quadrature(flat, s_hat, 0.8)
        assert r.collisions_per_entry < 1.002
        for k in ("tau_x", "tau_z", "dissipation", "energy_flux"):
            assert abs(r[k] - q[k]) <= K * r.se(k) + 1e-3 * abs(q[k]), (k, r[k], q[k])
    excess = []
    for sw in (3.0, 12.0):
        g = WallGeometry(sw, geom.spacing)
        r = wall_traced_mc(g, 1.5, 0.8, samples=2 ** 17, seed=3)
        excess.append(r.collisions_per_entry - 1.0)
    assert excess[0] > 4 * excess[1] and excess[1] < 0.01      # ~1/sigma_w^2 (0.051, 0.0062)
    q = wall_quadrature(g, 1.5, 0.8)
    for k in ("tau_z", "dissipation"):
        assert abs(r[k] - q[k]) <= K * r.se(k) + 1e-3 * abs(q[k]), (k, r[k], q[k])


def test_energy_identity_and_symmetry():
    g = GEOMS[0]
    a = wall_traced_mc(g, 1.7, 0.8, samples=N, seed=1)
    b = wall_traced_mc(g, -1.7, 0.8, samples=N, seed=2)
    # Q = W - dissipation, sample by sample (the kernel's literal Q against its parts)
    assert a["energy_flux"] == pytest.approx(a["slip_work"] - a["dissipation"], abs=1e-12)
    # x -> -x and y -> -y map the lattice onto itself
    assert abs(a["tau_y"]) <= K * a.se("tau_y")
    assert abs(a["tau_x"] + b["tau_x"]) <= K * math.hypot(a.se("tau_x"), b.se("tau_x"))
    for k in ("tau_z", "dissipation", "energy_flux", "rate"):
        assert abs(a[k] - b[k]) <= K * math.hypot(a.se(k), b.se(k)), k


def test_same_numbers_any_thread_count():
    g = GEOMS[2]
    a = wall_traced_mc(g, 0.9, 0.8, samples=3 * 2 ** 15 + 7, seed=4, threads=1)
    b = wall_traced_mc(g, 0.9, 0.8, samples=3 * 2 ** 15 + 7, seed=4, threads=2)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.first, b.first)


def test_shadowing_lowers_the_one_collision_model_where_the_cells_run():
    """Measured (docs/walls_bumpy.md, section 9): at s_hat = 2, square s = sigma_w = 1,
    e_w = 0.8, the one-collision |tau_x| is 25 % above the traced and its energy
    flux 38 %; at s_hat = 4 about twice."""
    g = GEOMS[0]
    for s_hat, lo, hi in ((2.0, 1.2, 1.3), (4.0, 1.8, 2.0)):
        r = wall_traced_mc(g, s_hat, 0.8, samples=N, seed=9)
        q = wall_quadrature(g, s_hat, 0.8)
        assert lo < q["tau_x"] / r["tau_x"] < hi


def test_bad_inputs():
    with pytest.raises(InputError, match="e_w"):
        wall_traced_mc(GEOMS[0], 0.0, 1.2, samples=10)
    with pytest.raises(InputError, match="samples"):
        wall_traced_mc(GEOMS[0], 0.0, 0.9, samples=1)
    with pytest.raises(InputError, match="integrals"):
        BumpyWall(1.0, 1.0, 0.9, integrals="shadowed")


@pytest.mark.slow
def test_z_scores_are_standard_normal():
    g = GEOMS[1]
    ref = wall_traced_mc(g, 1.3, 0.8, samples=2 ** 23, seed=1000)
    z = []
    for seed in range(20):
        r = wall_traced_mc(g, 1.3, 0.8, samples=2 ** 16, seed=seed)
        z += [(r[k] - ref[k]) / math.hypot(r.se(k), ref.se(k)) for k in ("tau_x", "tau_z", "energy_flux")]
    z = np.asarray(z)
    assert abs(z.mean()) < 4 / math.sqrt(z.size) * 1.5
    assert 0.5 < z.var() < 1.6


# ---------------------------------------------------------------- the table and the wall model
@pytest.fixture(scope="module")
def table():
    return traced_table(WallGeometry(1.0, 1.0), 0.8)


def test_table_fits_pass_their_chi_square_and_match_fresh_flights(table):
    assert all(f["p"] >= 0.01 for f in table.fits.values())
    assert table.max_rel_se < 0.01
    for s in (0.37, 1.9, 4.4, 11.0, 23.0, 700.0):
        r = wall_traced_mc(table.geometry, s, 0.8, samples=2 ** 19, seed=77)
        tx, _, D, _, tz, _ = table(s)
        for got, k in ((tx, "tau_x"), (D, "dissipation"), (tz, "tau_z")):
            tol = K * math.hypot(r.se(k), table.max_rel_se * abs(got))
            assert abs(got - r[k]) <= tol, (s, k, got, r[k])
    # odd and even exactly
    a, b = table(2.3), table(-2.3)
    assert a[0] == -b[0] and a[2] == b[2] and a[4] == b[4]


def test_traced_wall_model(table):
    cl = make_closure("lun", 0.9)
    w = BumpyWall(1.0, 1.0, 0.8, integrals="traced")
    assert w.params()["integrals"] == "traced"
    for nu, T, slip in ((0.3, 0.5, 0.7), (0.1, 0.02, -0.4), (0.45, 2.0, 30.0)):
        r = w.response(nu, T, slip, cl)
        fd = finite_difference_response(w, nu, T, slip, cl)
        for k in r.DERIVATIVES:
            assert getattr(r, k) == pytest.approx(getattr(fd, k), rel=1e-5, abs=1e-10), k
        ra = w.response(np.array([nu]), np.array([T]), np.array([slip]), cl)
        assert ra.shear_stress[0] == pytest.approx(r.shear_stress, rel=1e-14)
        assert ra.energy_flux[0] == pytest.approx(r.energy_flux, rel=1e-14)
        assert r.shear_stress * slip < 0


@pytest.mark.slow
def test_elastic_wall_at_rest_carries_the_contact_density_times_T():
    """e_w = 1, no slip: the normal traction is n_c T (the contact theorem) for
    both integrals (traced: to the table's standard error)."""
    cl = make_closure("lun", 0.9)
    for integ in ("one-collision", "traced"):
        we = BumpyWall(1.0, 1.0, 1.0, integrals=integ)
        n_c = float(we.contact_density(0.3, cl))
        tol = 4 * we._table_error() if integ == "traced" else 1e-10
        assert float(we.normal_stress(0.3, 0.5, 0.0, cl)) == pytest.approx(n_c * 0.5, rel=tol)


@pytest.mark.parametrize("integrals", ["one-collision", "traced"])
def test_normal_balance_contact(integrals, table):
    """contact="normal-balance": the wall's normal traction is the closure's pressure
    at every wall state, the traction is p times the friction coefficient A_x/A_z of
    the contact-theorem wall, and the six derivatives are central differences."""
    cl = make_closure("lun", 0.9)
    nb = BumpyWall(1.0, 1.0, 0.8, integrals=integrals, contact="normal-balance")
    ct = BumpyWall(1.0, 1.0, 0.8, integrals=integrals)
    for nu, T, slip in ((0.3, 0.5, 0.7), (0.1, 0.02, -0.4), (0.45, 2.0, 30.0)):
        p = float(cl.pressure(np.array([nu]), np.array([T]))[0])
        assert float(nb.normal_stress(nu, T, slip, cl)) == pytest.approx(p, rel=1e-12)
        # the density it implies carries p through the contact-theorem wall's A_z
        Az = float(ct.normal_stress(nu, T, slip, cl)) / (float(ct.contact_density(nu, cl)) * T)
        assert float(nb.contact_density(nu, cl, T, slip)) * T * Az == pytest.approx(p, rel=1e-12)
        r, rc = nb.response(nu, T, slip, cl), ct.response(nu, T, slip, cl)
        mu_w = rc.shear_stress / float(ct.normal_stress(nu, T, slip, cl))
        assert r.shear_stress == pytest.approx(p * mu_w, rel=1e-10)
        assert r.energy_flux / r.shear_stress == pytest.approx(rc.energy_flux / rc.shear_stress, rel=1e-10)
        fd = finite_difference_response(nb, nu, T, slip, cl)
        for k in r.DERIVATIVES:
            assert getattr(r, k) == pytest.approx(getattr(fd, k), rel=1e-5, abs=1e-10), k
    ra = nb.response(np.array([0.3, 0.1]), np.array([0.5, 0.02]), np.array([0.7, -0.4]), cl)
    assert ra.shear_stress[1] == pytest.approx(nb.response(0.1, 0.02, -0.4, cl).shear_stress, rel=1e-14)
    with pytest.raises(InputError, match="T and slip"):
        nb.contact_factor(0.3, cl)


def test_the_solver_with_the_normal_balance_carries_N_at_the_wall(table):
    """Between traced bumpy walls with the normal balance the wall's normal traction is
    the solution's N to rounding; with the contact theorem it is not (the model's own
    wall state carries 1.22 N here, the one-collision one 1.28 N)."""
    from granmc.flow.couette_walls import solve_couette_walls
    cl = make_closure("lun", 0.8)
    ratio = {}
    for contact in ("normal-balance", "contact-theorem"):
        w = BumpyWall(1.0, 1.0, 0.8, integrals="traced", contact=contact)
        sol = solve_couette_walls(cl, L=9.0, U=1.0, bottom=w, top=None, nu_mean=0.3, points=121,
                                  propagate=False)
        b = sol.walls["bottom"]
        ratio[contact] = float(w.normal_stress(b["nu"], b["T"], b["slip"], cl)) / sol.N
    assert ratio["normal-balance"] == pytest.approx(1.0, abs=1e-8)
    assert abs(ratio["contact-theorem"] - 1.0) > 0.05


@pytest.mark.parametrize("hexagonal, s, sw", [(False, 1.0, 1.0), (False, 1.2, 1.0), (True, 1.5, 1.0),
                                              (False, 0.4, 1.0), (True, 2.4, 2.0)])
def test_next_hit_against_brute_force(hexagonal, s, sw):
    """The piecewise search of the first entry equals the earliest entry (t <= t_end)
    over every wall sphere near the track, vectorised, for downward rays from z = d:
    random directions, and nearly grazing ones (slope 1e-4 .. 1e-1) along the
    lattice's valleys, where a search that stopped at the first piece holding any
    entry returned a later one in 54 of 12000 rays."""
    from granmc.integrals.wall_traced import _NO_HIT, _centre, _next_hit
    d = 0.5 * (1.0 + sw)
    rng = np.random.default_rng(1)
    dy = s * np.sqrt(3) / 2 if hexagonal else s
    for k in range(800):
        px, py = rng.uniform(0, s, 2)
        if k % 2:
            ang = rng.uniform(0, 2 * np.pi)
            slope = 10.0 ** rng.uniform(-1.5, 1.0)
        else:
            ang = rng.choice([0, np.pi / 2, np.pi / 3, np.pi / 6, np.pi / 4]) + rng.normal(0, 0.02)
            slope = 10.0 ** rng.uniform(-4, -1)
        c = np.array([np.cos(ang), np.sin(ang), -slope])
        t_end = min(2 * d / slope, 60.0)
        t, i, j, _ = _next_hit(px, py, d, c[0], c[1], c[2], -(1 << 40), -(1 << 40), hexagonal, s, d, t_end)
        x1, y1 = px + c[0] * t_end, py + c[1] * t_end
        jj = np.arange(int(np.floor((min(py, y1) - d) / dy)) - 2, int(np.ceil((max(py, y1) + d) / dy)) + 3)
        m = int(np.max(np.abs(jj))) // 2 + 3
        I, J = np.meshgrid(np.arange(int(np.floor((min(px, x1) - d) / s)) - m,
                                     int(np.ceil((max(px, x1) + d) / s)) + m + 1), jj)
        X, Y = _centre(I.ravel().astype(float), J.ravel().astype(float), hexagonal, s)
        rx, ry, rz = px - X, py - Y, d
        B = rx * c[0] + ry * c[1] + rz * c[2]
        C = rx * rx + ry * ry + rz * rz - d * d
        disc = B * B - (c @ c) * C
        tt = np.where(disc > 0, (-B - np.sqrt(np.maximum(disc, 0))) / (c @ c), np.inf)
        tt = tt[(tt > 0) & (tt <= t_end)]
        best = float(tt.min()) if tt.size else _NO_HIT
        assert t == pytest.approx(best, rel=1e-12), (k, t, best)


def test_table_disk_cache_round_trip(table, tmp_path, monkeypatch):
    """The table kept on disk is the table (arrays, fits, error); a damaged file is
    rebuilt, not read; the key changes with e_w."""
    from granmc.flow import bumpy_traced as bt
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    path = bt._cache_path(table.geometry, table.e_w, bt.TABLE_SAMPLES, bt.TABLE_SEED)
    assert path.startswith(str(tmp_path))
    assert path != bt._cache_path(table.geometry, 0.81, bt.TABLE_SAMPLES, bt.TABLE_SEED)
    bt._save(path, table)
    back = bt._load(path, table.geometry, table.e_w)
    for k in bt._ARRAYS:
        assert np.array_equal(getattr(back, k), getattr(table, k))
    assert back.fits == table.fits and back.max_rel_se == table.max_rel_se
    with open(path, "wb") as f:
        f.write(b"not a table")
    assert bt._load(path, table.geometry, table.e_w) is None
