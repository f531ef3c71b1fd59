"""The DEM shear cell between bumpy walls (granmc.dem.cell): infinite-mass
moving walls, the flow-wall restitution, the inserted count, bad input, and a
small run through the whole pipeline (symmetry and momentum balance)."""
import json
import math
import warnings

import numpy as np
import pytest

from granmc.dem.contact import e_from_zeta, zeta_from_e
from granmc.dem import DemCouette, run_dem_couette
from granmc.dem.cell.engine import build_cell, hole_radius, lowest_centre_height, wall_restitution, wall_sites
from granmc.errors import InputError, ValidityWarning

BASE = dict(e=0.9, e_wall=0.8, L=10.0, U=5.0, Lx=7.0, Ly=7.0)


# ---------------------------------------------------------------------------
# the wall: infinite mass while moving, e_w independent of e
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("e_wall", [0.5, 0.8, 1.0])
def test_moving_wall_sphere_restitution_fine_step(e_wall):
    # a wall sphere moved by fix move at U hits a resting flow sphere head-on: in the
    # wall's frame the flow sphere leaves at e_w U, i.e. the wall acts as an infinite
    # mass and the flow-wall pair coefficients give e_w (flow-flow e = 0.9 is different)
    r = wall_restitution(e_wall, 2e4, U=1.3, dt_fraction=1000, phases=6)
    assert np.all(np.abs(r - e_wall) < 1e-3)


def test_moving_wall_sphere_restitution_production_step():
    # at the cell's time step (flow-flow t_c / 50) the phase-averaged bias is < 1e-3;
    # a different wall diameter changes only the contact distance
    for sw in (1.0, 2.0):
        r = wall_restitution(0.7, 2e4, U=2.0, wall_diameter=sw, dt_fraction=50, phases=20)
        assert abs(r.mean() - 0.7) < 1e-3


def test_wall_of_flow_mass_is_not_a_wall():
    # the pitfall the set-up avoids: with the flow's mass, fix move still moves the wall
    # sphere at U (kinematically infinite mass), but the dashpot force DAMP m_eff v_n uses
    # m_eff = 1/2: on the flow sphere (mass 1) the damping ratio is zeta_w / 2, so the
    # restitution is e_from_zeta(zeta_from_e(e_w) / 2) ~ sqrt(e_w) (0.8 -> 0.8946)
    r = wall_restitution(0.8, 2e4, dt_fraction=200, phases=4, wall_mass=1.0)
    assert np.all(np.abs(r - e_from_zeta(zeta_from_e(0.8) / 2)) < 1e-3) and np.all(r - 0.8 > 0.09)


# ---------------------------------------------------------------------------
# geometry and insertion
# ---------------------------------------------------------------------------
def test_wall_geometry():
    assert abs(hole_radius(1.0, "square") - 1 / math.sqrt(2)) < 1e-15
    assert abs(hole_radius(1.0, "hexagonal") - 1 / math.sqrt(3)) < 1e-15
    # a flow sphere in a square hole of touching unit wall spheres sits 1/sqrt(2) above the plane
    assert abs(lowest_centre_height(1.0, 1.0, "square") - 1 / math.sqrt(2)) < 1e-12
    ws = wall_sites(6.0, 4 * math.sqrt(3), 1.0, "hexagonal")
    assert len(ws) == 6 * 8
    d = ws[:, None, :] - ws[None, :, :]
    d -= np.round(d / [6.0, 4 * math.sqrt(3)]) * [6.0, 4 * math.sqrt(3)]
    r = np.sqrt((d ** 2).sum(-1))
    r[np.diag_indices(len(ws))] = np.inf
    assert abs(r.min() - 1.0) < 1e-12 and np.all(np.sum(np.abs(r - 1.0) < 1e-9, axis=1) == 6)


@pytest.mark.parametrize("lattice, Ly, nu", [("square", 7.0, 0.5), ("hexagonal", 6 * math.sqrt(3), 0.55)])
def test_every_flow_sphere_is_inserted(lattice, Ly, nu):
    # above nu ~ 0.4 random insertion with an overlap test silently inserts fewer spheres;
    # the lattice start places all of them, without overlap, and LAMMPS counts them
    case = DemCouette(**dict(BASE, Ly=Ly), nu_mean=nu, wall_lattice=lattice)
    out = build_cell(L=case.L, Lx=case.Lx, Ly=case.Ly, U=case.U, wall_diameter=case.wall_diameter,
                     spacing=case.wall_spacing, lattice=lattice, n_flow=case.n_flow, seed=1)
    assert out["flow"] == case.n_flow > 300
    assert out["wall_bottom"] == out["wall_top"] == out["wall_per_side"]
    assert out["natoms"] == case.n_flow + 2 * out["wall_per_side"]
    assert out["min_distance"] >= 1.0 and out["min_wall_gap"] >= 0.0
    assert abs(case.nu_actual - nu) < 0.5 * math.pi / 6 / case.flow_volume + 1e-12


# ---------------------------------------------------------------------------
# bad input
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kw, msg", [
    (dict(nu_mean=0.3, particles=200), "nu_mean or particles, not both"),
    (dict(), "give nu_mean or particles"),
    (dict(nu_mean=0.3, wall_spacing=1.5), r"wall_spacing=1.5 lets a flow sphere pass.*\(0, 1.34"),
    (dict(nu_mean=0.3, wall_spacing=1.7, wall_lattice="hexagonal", Lx=6.8, Ly=2 * 1.7 * math.sqrt(3)),
     "lets a flow sphere pass"),
    (dict(nu_mean=0.3, L=2.5), r"L=2.5 is too narrow.*at least wall_diameter \+ 2 = 3"),
    (dict(nu_mean=0.3, L=5.0), "central region is empty"),
    (dict(nu_mean=0.3, Lx=6.5), r"Lx=6.5 is not commensurate.*nearest valid values: 6, 7"),
    (dict(nu_mean=0.3, wall_lattice="hexagonal"), r"Ly=7 is not commensurate.*even multiple.*6.9282, 8.66"),
    (dict(nu_mean=0.3, e_wall=0.0), r"e_wall must be in \(0, 1\]"),
    (dict(nu_mean=0.3, e_wall=1.2), r"e_wall must be in \(0, 1\]"),
    (dict(nu_mean=0.3, e=1.0), r"e must be in \(0, 1\)"),
    (dict(nu_mean=0.3, wall_lattice="bcc"), "wall_lattice must be one of square, hexagonal"),
    (dict(nu_mean=0.7), r"nu_mean must be in \(0, 0.6\]"),
    (dict(particles=5), "particles must be an integer >= 20"),
    (dict(nu_mean=0.3, U=0.0), r"U must be in \(0, inf\)"),
    (dict(nu_mean=0.3, strain=0.5), "strain must be at least 8 blocks"),
    (dict(nu_mean=0.6, L=3.5, wall_band=0.5), r"do not fit the start lattice.*nu_mean must be at most 0.513"),
])
def test_bad_input(kw, msg):
    with pytest.raises(InputError, match=msg):
        DemCouette(**dict(BASE, **kw))


def test_good_input_and_derived():
    c = DemCouette(**BASE, nu_mean=0.3)
    assert c.n_flow == round(0.3 * 7 * 7 * 9 / (math.pi / 6))
    assert c.shear_rate == 1.0 and c.contact().stiffness == 2e4
    assert c.wall_contact().m_eff == 1.0 and c.wall_contact().e == 0.8
    assert c.z_central == 2.5
    assert DemCouette(**BASE, particles=100).n_flow == 100
    assert c.replicas == 4 and len(c.replica_seeds()) == 4
    DemCouette(**dict(BASE, e_wall=1.0), nu_mean=0.3)       # elastic walls are allowed


# ---------------------------------------------------------------------------
# a small run through the whole pipeline
# ---------------------------------------------------------------------------
SMALL = dict(e=0.9, e_wall=0.8, L=8.0, U=4.0, Lx=6.0, Ly=6.0, nu_mean=0.3)


@pytest.fixture(scope="module")
def small():
    # 144 flow spheres to strain 20 (about 20 s)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        return run_dem_couette(DemCouette(**SMALL, wall_band=1.5, strain=20, seed=5, replicas=1))


def _mirror(p, name, sign):
    """(a(z) + sign a(-z)) / SE over the occupied mirror pairs."""
    a, se = p[name], p[name + "_stderr"]
    n = len(a) // 2
    d = a[:n] + sign * a[::-1][:n]
    e = np.hypot(se[:n], se[::-1][:n])
    ok = np.isfinite(d) & (e > 0)
    return d[ok] / e[ok]


@pytest.mark.slow
def test_profiles_are_symmetric(small):
    p = small.profiles
    assert np.allclose(p["z"] + p["z"][::-1], 0.0, atol=1e-9)        # bins symmetric about z = 0
    for name, sign in (("u", +1), ("T", -1), ("nu", -1)):           # u antisymmetric, T and nu symmetric
        z = _mirror(p, name, sign)
        assert len(z) >= 12 and np.max(np.abs(z)) < 4.5 and np.mean(z * z) < 3.0, (name, z.round(2))
    occ = np.isfinite(p["u"])
    assert np.all(np.diff(p["u"][occ][::4]) > 0)                    # u rises from bottom to top


@pytest.mark.slow
def test_momentum_balance(small):
    # the wall tractions equal the central-region stress (steady, no gravity)
    r = small
    for k in ("S", "N"):
        b = r.momentum_balance[k]
        assert abs(b["z"]) < 3, (k, b)
        assert abs(b["diff"] - (getattr(r, k + "_wall") - getattr(r, k))) < 1e-9
    assert abs(r.S_over_N_wall - r.S_over_N) < 3 * math.hypot(r.S_over_N_wall_stderr, r.S_over_N_stderr)
    w = r.walls
    # each wall: the shear stress on the flow opposes the flow's slip; the walls push the flow apart
    assert w["bottom"]["shear_stress"] < 0 < w["top"]["shear_stress"]
    assert w["bottom"]["normal_stress"] > 0 > w["top"]["normal_stress"]
    for k in ("shear_stress", "normal_stress"):
        assert abs(w["bottom"][k] + w["top"][k]) < 3 * math.hypot(w["bottom"][k + "_stderr"], w["top"][k + "_stderr"])
    # the flow lags the walls: positive slip at the bottom (wall at -U), negative at the top
    assert w["bottom"]["slip"] > 0 > w["top"]["slip"]
    assert abs(w["bottom"]["slip"] + w["top"]["slip"]) < 3 * math.hypot(w["bottom"]["slip_stderr"],
                                                                       w["top"]["slip_stderr"])


@pytest.mark.slow
def test_result_record(small):
    r = small
    c = r.case
    # every flow sphere is in some bin at every sample: sum nu dz A / (pi/6) = N exactly
    dz = r.profiles["z"][1] - r.profiles["z"][0]
    tot = np.nansum(r.profiles["nu"]) * dz * c.Lx * c.Ly / (math.pi / 6)
    assert abs(tot - c.n_flow) < 1e-8 * c.n_flow
    # tr P_kinetic = 3 n T in each occupied bin (the same pooled means)
    p = r.profiles
    ok = np.isfinite(p["T"])
    n = p["nu"][ok] / (math.pi / 6)
    assert np.allclose(p["P_kinetic"][ok][:, :3].sum(1), 3 * n * p["T"][ok], rtol=1e-9, atol=1e-12)
    # the central stress is the sum of its parts; S/N the ratio within its SE
    ce = r.centre
    assert abs(ce["S_kinetic"] + ce["S_collisional"] - r.S) < 1e-9
    assert abs(ce["N_kinetic"] + ce["N_collisional"] - r.N) < 1e-9
    assert abs(r.S / r.N - r.S_over_N) < 2 * r.S_over_N_stderr
    assert r.S > 0 and r.N > 0 and ce["T"] > 0 and 0.2 < ce["nu"] < 0.4
    # two LAMMPS routes to the central collisional stress agree: the region sums
    # (compute reduce/region) and the profile bins (fix ave/chunk) over |z| <= z_c, to the
    # rounding of ave/chunk's per-atom normalisation (a lost half or a lost atom is >= 1e-3)
    inside = np.abs(p["z"]) <= c.z_central
    Vb, Vc = dz * c.Lx * c.Ly, 2 * c.z_central * c.Lx * c.Ly
    assert inside.sum() * dz == pytest.approx(2 * c.z_central)
    assert abs(ce["S_collisional"] + p["P_collisional"][inside, 4].sum() * Vb / Vc) < 1e-6 * r.S
    assert abs(ce["N_collisional"] - p["P_collisional"][inside, 2].sum() * Vb / Vc) < 1e-6 * r.N
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    for k in ("S", "S_stderr", "N", "N_stderr", "S_over_N", "S_over_N_stderr", "S_wall", "N_wall",
              "profiles", "walls", "warnings", "inputs", "centre", "momentum_balance"):
        assert k in d
    for k in ("z", "nu", "u", "T", "P_kinetic", "P_collisional", "nu_stderr", "u_stderr", "T_stderr",
              "P_kinetic_stderr", "P_collisional_stderr"):
        assert k in d["profiles"]
    for side in ("bottom", "top"):
        for k in ("slip", "slip_stderr", "T", "T_stderr", "nu", "nu_stderr"):
            assert k in d["walls"][side]
    assert d["run"]["n_flow"] == c.n_flow and d["inputs"]["n_flow"] == c.n_flow
    assert "se-lower-bound" in r.warning_codes


@pytest.mark.filterwarnings("ignore::granmc.errors.ValidityWarning")
def test_replicas_combine():
    # two very short replicas: values are the replica means, SEs their sd / sqrt(R)
    calls = []
    r = run_dem_couette(DemCouette(**SMALL, wall_band=1.5, strain=0.8, replicas=2, seed=2),
                        progress=lambda done, total: calls.append((done, total)))
    assert calls[-1][1] == 1.6 and abs(calls[-1][0] - 1.6) < 0.05 and calls[0][0] < 0.8
    d = r.to_dict()
    assert d["replicas"] == 2 and d["se_dof"] == 1 and len(d["replica_means"]["S"]) == 2
    for k in ("S", "N", "S_wall"):
        m = np.array(d["replica_means"][k])
        assert abs(d[k] - m.mean()) < 1e-12 and abs(d[k + "_stderr"] - m.std(ddof=1) / math.sqrt(2)) < 1e-12
    a, b = (x.profiles["T"] for x in r.replica_results)
    ok = np.isfinite(a)
    assert np.allclose(r.profiles["T"][ok], 0.5 * (a + b)[ok])
    assert r.replica_results[0].case.seed == r.replica_results[1].case.seed == 2
    assert "se-lower-bound" not in r.warning_codes
    assert d["run"]["seeds"] == [dict(entropy=2, spawn_key=[0]), dict(entropy=2, spawn_key=[1])]


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::granmc.errors.GranmcWarning")
def test_predictions_beside_the_cell(small):
    # every wall model's prediction of the same cell, each
    # quantity as {predicted, dem, dem_stderr, rel_dev, z}; the predicted side is
    # the DEM's own observable (pooled over the central bins / the wall layer)
    from granmc.dem.cell.predict import pooled, predict_cell
    r = small
    pred = predict_cell(r.case, r, closures=("lun",), points=61)
    assert set(pred) == {"lun/bumpy", "lun/bumpy-traced", "lun/bumpy-traced-balance",
                         "lun/johnson-jackson-fit", "lun/johnson-jackson-bumpy-phi"}
    # the normal balance: the model wall's normal traction is the solution's N
    nb = pred["lun/bumpy-traced-balance"]
    assert nb["normal_traction"]["predicted"] == pytest.approx(nb["N"]["predicted"], rel=1e-8)
    assert nb["friction"]["dem"] == pytest.approx(
        abs(r.walls["bottom"]["shear_stress"]) / r.walls["bottom"]["normal_stress"], rel=1e-12)
    # the wall's collisions beside the cell's, at the solution's wall state and at the DEM's
    for key in ("lun/bumpy", "lun/bumpy-traced", "lun/bumpy-traced-balance"):
        for where in ("collisions", "collisions_at_dem_state"):
            col = pred[key][where]
            assert set(col) == {"contact_density", "collision_rate", "rate_per_density", "impulse"}
            assert col["collision_rate"]["dem"] == r.wall_contacts["collision_rate"]
            assert col["impulse"]["dem"] == r.wall_contacts["impulse"]
            assert col["rate_per_density"]["dem"] == pytest.approx(
                r.wall_contacts["collision_rate"] / r.wall_contacts["contact_density"], rel=1e-12)
            assert col["rate_per_density"]["predicted"] * col["contact_density"]["predicted"] == pytest.approx(
                col["collision_rate"]["predicted"], rel=1e-12)
    a = pred["lun/bumpy-traced"]["collisions_at_dem_state"]
    b = pred["lun/bumpy-traced-balance"]["collisions_at_dem_state"]
    assert a["impulse"]["predicted"] == b["impulse"]["predicted"]          # n_c does not enter
    assert a["contact_density"]["predicted"] != b["contact_density"]["predicted"]
    fit = pred["lun/johnson-jackson-fit"]
    assert 0.0 < fit["specularity"] <= 1.0 and fit["specularity_stderr"] > 0
    # phi is fitted to the layer's slip: the fitted slip is the DEM's
    assert fit["slip"]["predicted"] == pytest.approx(r.walls["bottom"]["slip"], rel=1e-5)
    for key in ("lun/bumpy", "lun/johnson-jackson-fit"):
        e = pred[key]
        for q in ("S_over_N", "N", "slip", "T_centre", "T_wall"):
            d = e[q]
            assert set(d) == {"predicted", "dem", "dem_stderr", "rel_dev", "z"}
            assert d["rel_dev"] == pytest.approx((d["predicted"] - d["dem"]) / d["dem"], rel=1e-12)
        assert e["T_centre"]["dem"] == r.centre["T"] and e["slip"]["dem"] == r.walls["bottom"]["slip"]
        assert set(e["profile_rms"]) == {"nu", "u", "T"}
    # the bumpy prediction has no fitted parameter: re-solving gives the same pooled values
    from granmc.dem.cell.predict import _solve
    from granmc.flow.bumpy import BumpyWall
    from granmc.flow.closures import make_closure
    c = r.case
    sol = _solve(make_closure("lun", c.e), c, BumpyWall(c.wall_diameter, c.wall_spacing, c.e_wall,
                                                         c.wall_lattice), 61)
    uw, Tw = pooled(sol, r.walls["bottom"]["z_range"])
    assert pred["lun/bumpy"]["slip"]["predicted"] == uw - r.walls["bottom"]["u_wall"]
    assert pred["lun/bumpy"]["T_wall"]["predicted"] == Tw
    # the wall model alone, at the DEM's own wall state (both walls pooled by the symmetry)
    from granmc.dem.cell.predict import dem_wall_state
    st = dem_wall_state(r)
    assert st["slip"] == pytest.approx(0.5 * (r.walls["bottom"]["slip"] - r.walls["top"]["slip"]), rel=1e-12)
    assert st["slip"] > 0 and st["nu"] == pytest.approx(0.5 * (r.walls["bottom"]["nu"] + r.walls["top"]["nu"]))
    m = BumpyWall(c.wall_diameter, c.wall_spacing, c.e_wall, c.wall_lattice).collisions(
        st["nu"], st["T"], st["slip"], make_closure("lun", c.e))
    at = pred["lun/bumpy"]["collisions_at_dem_state"]
    assert at["impulse"]["predicted"] == m["impulse"] and at["collision_rate"]["predicted"] == m["rate"]
