"""The shear cell's flow-wall contacts and first layer (granmc.dem.cell.layer):
the geometry against brute force over the engine's own wall sites, the exact
shell volumes against Monte Carlo, the pipeline on synthetic snapshots of known
density and order, and one LAMMPS cell (the snapshots really are in the wall's
frame; contacts, rate and impulse consistent with the wall's traction)."""
import math
import warnings

import numpy as np
import pytest

from granmc.dem.cell.engine import lowest_centre_height, wall_sites
from granmc.integrals.wall_cap import CAP_BANDS, CAP_CELLS, CAP_SHELL
from granmc.dem.cell.layer import (GAP_EDGES, SUNK_DEPTH, VREL_EDGES, fractional, gap_to_wall, ideal_layer,
                                   shell_volumes, wall_contact_values)

GEOMS = [(1.0, 1.0, "square", 6.0, 6.0), (1.0, 1.2, "square", 6.0, 6.0),
         (1.0, 1.0, "hexagonal", 6.0, 4 * math.sqrt(3)),
         (1.5, 1.3, "hexagonal", 6.5, 1.3 * math.sqrt(3) / 2 * 6)]


def _brute_gap(x, y, h, sw, s, lattice, Lx, Ly):
    """The gap from every site of the engine's wall, with the periodic images."""
    sites = wall_sites(Lx, Ly, s, lattice)
    best = np.full(len(x), np.inf)
    for ox in (-Lx, 0.0, Lx):
        for oy in (-Ly, 0.0, Ly):
            dx = x[:, None] - (sites[None, :, 0] + ox)
            dy = y[:, None] - (sites[None, :, 1] + oy)
            best = np.minimum(best, np.sqrt(dx * dx + dy * dy + h[:, None] ** 2).min(1))
    return best - 0.5 * (1 + sw)


@pytest.mark.parametrize("sw, s, lattice, Lx, Ly", GEOMS)
def test_gap_against_brute_force_over_the_engines_sites(sw, s, lattice, Lx, Ly):
    rng = np.random.default_rng(1)
    n = 4000
    x, y, h = rng.uniform(0, Lx, n), rng.uniform(0, Ly, n), rng.uniform(0, 2.5, n)
    f = fractional(x, y, s, lattice)
    assert np.all((f >= 0) & (f < 1))
    g = gap_to_wall(f, h, s, lattice, sw)
    np.testing.assert_allclose(g, _brute_gap(x, y, h, sw, s, lattice, Lx, Ly), atol=1e-12)
    # the sites themselves are at the integer points
    st = wall_sites(Lx, Ly, s, lattice)
    fs = fractional(st[:, 0], st[:, 1], s, lattice)
    assert np.allclose(np.minimum(fs, 1 - fs), 0.0, atol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("sw, s, lattice, Lx, Ly", GEOMS)
def test_shell_volumes_against_monte_carlo(sw, s, lattice, Lx, Ly):
    """Uniform points in the box over the whole periodic wall, binned by their
    brute-force gap: the volume per unit area in each bin."""
    V = shell_volumes(s, lattice, sw)
    rng = np.random.default_rng(2)
    c = 0.5 * (1 + sw)
    H = c + GAP_EDGES[-1]
    n = 400_000
    x, y, h = rng.uniform(0, Lx, n), rng.uniform(0, Ly, n), rng.uniform(0, H, n)
    g = _brute_gap(x, y, h, sw, s, lattice, Lx, Ly)
    cnt, _ = np.histogram(g, bins=GAP_EDGES)
    mc = H * cnt / n
    se = H * np.sqrt(cnt) / n
    assert np.all(np.abs(V - mc) <= 4 * se + 1e-4 * V)


@pytest.mark.parametrize("sw, s, lattice", [(1.0, 1.0, "square"), (1.0, 1.0, "hexagonal")])
def test_ideal_layer_against_monte_carlo(sw, s, lattice):
    top = lowest_centre_height(sw, s, lattice) + 1.0
    ideal = ideal_layer(s, lattice, sw, top)
    rng = np.random.default_rng(3)
    n = 400_000
    f = rng.uniform(0, 1, (n, 2))
    h = rng.uniform(0, top, n)
    ok = gap_to_wall(f, h, s, lattice, sw) >= 0
    ph = 2 * np.pi * f[ok]
    if lattice == "square":
        psi, hollow = 0.5 * (np.cos(ph[:, 0]) + np.cos(ph[:, 1])), -1.0
    else:
        psi, hollow = (np.cos(ph[:, 0]) + np.cos(ph[:, 1]) + np.cos(ph[:, 0] + ph[:, 1])) / 3, -0.5
    assert ideal["registry"] == pytest.approx(psi.mean() / hollow, abs=4 * psi.std() / math.sqrt(ok.sum()))
    sunk = h[ok] < 0.5 * (1 + sw) - SUNK_DEPTH
    assert ideal["sunk_fraction"] == pytest.approx(sunk.mean(), abs=4 * sunk.std() / math.sqrt(ok.sum()))
    assert 0 < ideal["registry"] < 0.2 and 0 < ideal["sunk_fraction"] < 0.1


class _Case:
    """The attributes of a DemCouette that the layer analysis reads."""
    def __init__(self, sw=1.0, s=1.0, lattice="square", Lx=6.0, Ly=6.0, U=1.0):
        self.wall_diameter, self.wall_spacing, self.wall_lattice = sw, s, lattice
        self.Lx, self.Ly, self.U = Lx, Ly, U
        self.wall_layer = lowest_centre_height(sw, s, lattice) + 1.0

    def wall_contact(self):
        class _C:
            contact_time = 0.2
        return _C()


def _synthetic_raw(case, n0, blocks, rng, locked=0, slip=0.4, isotropic=False):
    """Snapshots of a uniform density n0 of centres (gap >= 0, below the snapshot
    height) at both walls, with ``locked`` more centres per wall sitting exactly in
    hollows and moving with the wall; the top wall's rows written as the engine
    writes them (its own frame, v_x - u_w of the unmirrored cell).  ``isotropic``:
    v_y and v_z Maxwellian too (a Maxwellian of T = 0.09 about the slip), else 0."""
    c = 0.5 * (1 + case.wall_diameter)
    H = max(case.wall_layer, c + GAP_EDGES[-1]) + 0.5      # centres above the first layer too
    A = case.Lx * case.Ly
    rows = []
    for b in range(blocks):
        for side in (0, 1):
            m = rng.poisson(n0 * A * H)
            x, y, h = rng.uniform(0, case.Lx, m), rng.uniform(0, case.Ly, m), rng.uniform(0, H, m)
            f = fractional(x, y, case.wall_spacing, case.wall_lattice)
            keep = gap_to_wall(f, h, case.wall_spacing, case.wall_lattice, case.wall_diameter) >= 0
            x, y, h = x[keep], y[keep], h[keep]
            v = slip + 0.3 * rng.standard_normal(len(x))
            if locked:
                sites = wall_sites(case.Lx, case.Ly, case.wall_spacing, case.wall_lattice)
                k = rng.choice(len(sites), locked, replace=False)
                hx = sites[k, 0] + 0.5 * case.wall_spacing
                hy = sites[k, 1] + 0.5 * case.wall_spacing
                x = np.concatenate([x, np.mod(hx, case.Lx)])
                y = np.concatenate([y, np.mod(hy, case.Ly)])
                h = np.concatenate([h, np.full(locked, lowest_centre_height(
                    case.wall_diameter, case.wall_spacing, case.wall_lattice))])
                v = np.concatenate([v, np.zeros(locked)])
            if side == 1:
                v = -v                  # the engine's top rows: v_x - U, negative for a slipping flow
            r = np.zeros((len(x), 8))
            r[:, 0], r[:, 1], r[:, 2], r[:, 3], r[:, 4], r[:, 5] = b, side, x, y, h, v
            if isotropic:
                r[:, 6:8] = 0.3 * rng.standard_normal((len(x), 2))
            rows.append(r)
    n = blocks
    return dict(strain=np.arange(1, n + 1, dtype=float), layer=np.concatenate(rows),
                wall_contacts=np.tile([10.0, 12.0, 9.0, 11.0, 1.0, 1.0], (n, 1)),
                wall_arrivals=np.tile([1.0, 1.1], (n, 1)), arrival_every=20, dt=0.01,
                force_bottom=np.tile([0.0, 0.0, -2.2], (n, 1)), force_top=np.tile([0.0, 0.0, 2.2], (n, 1)))


@pytest.mark.parametrize("geom", [dict(), dict(s=1.2), dict(lattice="hexagonal", Ly=3 * math.sqrt(3))])
def test_uniform_density_gives_its_density_at_contact_and_no_order(geom):
    case = _Case(**geom)
    n0 = 0.8
    raw = _synthetic_raw(case, n0, 400, np.random.default_rng(4))
    out = wall_contact_values(case, raw, slice(None))
    v, s = out["contact_density"]
    assert abs(v - n0) < 4 * s and s < 0.05 * n0
    dens, dse = out["density_by_gap"]
    assert np.all(np.abs(dens - n0) < 4 * dse)
    ideal = ideal_layer(case.wall_spacing, case.wall_lattice, case.wall_diameter, case.wall_layer)
    for k in ("registry", "sunk_fraction"):
        v, s = out[k]
        assert abs(v - ideal[k]) < 4 * s, k
    v, s = out["layer_slip"]
    assert abs(v - 0.4) < 4 * s           # both walls mapped onto one: the slip has one sign
    prof, pse = out["cap_profile"]         # a uniform density is uniform over the cap
    assert prof.shape == (CAP_CELLS,) and np.all(np.abs(prof - 1.0) < 4.5 * pse)
    f, _ = out["slow_fraction"]
    assert f == pytest.approx(out["slow_fraction_gauss"][0], abs=0.02)
    # the collision rate = arrivals per sample / (2 A x the sampling interval);
    # the pair contact rate = contacts / (2 A t_cw); impulse = traction / collision rate
    A = case.Lx * case.Ly
    assert out["collision_rate"][0] == pytest.approx(2.1 / (2 * A * 20 * 0.01), rel=1e-12)
    assert out["pair_contact_rate"][0] == pytest.approx(22.0 / (2 * A * 0.2), rel=1e-12)
    assert out["impulse"][0] == pytest.approx((2.2 / A) / (2.1 / (2 * A * 20 * 0.01)), rel=1e-12)
    assert out["multiple_contact_fraction"][0] == pytest.approx(2.0 / 20.0, rel=1e-12)


def test_a_locked_population_is_seen():
    """Four centres per wall sitting in hollows and moving with the wall: the registry
    rises above the ideal one, the slow fraction above its Gaussian value, and the
    sunk centres' mean slip falls below the layer's."""
    case = _Case()
    rng = np.random.default_rng(5)
    free = wall_contact_values(case, _synthetic_raw(case, 0.8, 200, rng), slice(None))
    lock = wall_contact_values(case, _synthetic_raw(case, 0.8, 200, rng, locked=8), slice(None))
    assert lock["registry"][0] > free["registry"][0] + 6 * lock["registry"][1]
    assert lock["slow_fraction"][0] > lock["slow_fraction_gauss"][0] + 0.05
    assert lock["sunk_slip"][0] < 0.5 * lock["layer_slip"][0]
    i0 = int(np.searchsorted(VREL_EDGES, 0.0, side="right")) - 1       # the bin holding v_x = u_w
    assert lock["vrel_hist"][0][i0] > 2 * free["vrel_hist"][0][i0]


def _on_faces(case, raw, sign_bottom, sign_top, per_block, rng):
    """``per_block`` more centres per wall in the contact shell, on the faces of the
    wall spheres whose normal has n_x of the given sign in the cell's frame."""
    sites = wall_sites(case.Lx, case.Ly, case.wall_spacing, case.wall_lattice)
    d = 0.5 * (1 + case.wall_diameter)
    rows = []
    for b in range(len(raw["strain"])):
        for side, sign in ((0, sign_bottom), (1, sign_top)):
            k = rng.choice(len(sites), per_block)
            th = rng.uniform(0.2, 0.5, per_block)           # well inside the cap
            ph = rng.uniform(-0.6, 0.6, per_block)
            r = d + 0.5 * CAP_SHELL
            x = sites[k, 0] + sign * r * np.sin(th) * np.cos(ph)
            y = sites[k, 1] + r * np.sin(th) * np.sin(ph)
            row = np.zeros((per_block, 8))
            row[:, 0], row[:, 1] = b, side
            row[:, 2], row[:, 3], row[:, 4] = np.mod(x, case.Lx), np.mod(y, case.Ly), r * np.cos(th)
            row[:, 5] = 0.4 if side == 0 else -0.4
            rows.append(row)
    return dict(raw, layer=np.concatenate([raw["layer"]] + rows))


@pytest.mark.parametrize("geom", [dict(s=1.2), dict(lattice="hexagonal", Ly=3 * math.sqrt(3))])
def test_a_maxwellian_at_a_uniform_density_has_the_models_friction(geom):
    """Uniform centres with a Maxwellian of T = 0.09 about the slip 0.4: the contact
    shell's own friction coefficient is the one-collision wall's at s_hat = 0.4/0.3
    (both walls pooled: the top's velocities seen through the half turn)."""
    from granmc.integrals.wall import WallGeometry
    from granmc.integrals.wall_cap import friction_coefficient
    case = _Case(**geom)
    raw = _synthetic_raw(case, 0.8, 3000, np.random.default_rng(9), isotropic=True)
    out = wall_contact_values(case, raw, slice(None))
    v, se = out["shell_friction"]
    want, _ = friction_coefficient(WallGeometry(case.wall_diameter, case.wall_spacing, case.wall_lattice),
                                   0.4 / 0.3)
    assert abs(v - want) < 4 * se and se < 0.1 * want, (v, se, want)
    cov, cse = out["layer_covariance"]          # xx, yy, zz, xz of the first layer
    assert np.all(np.abs(cov - [0.09, 0.09, 0.09, 0.0]) < 4 * cse) and np.all(cse < 0.003)


def test_upstream_faces_are_seen_at_both_walls():
    """The flow slips +x over the bottom wall and -x under the top one: centres
    piled on the bottom spheres' -x faces and the top spheres' +x faces are both
    upstream, and the mirror of the top wall puts them on one side; the same
    pile on the top spheres' -x faces is downstream there and cancels."""
    case = _Case()
    rng = np.random.default_rng(8)
    base = _synthetic_raw(case, 0.8, 100, rng)
    up = wall_contact_values(case, _on_faces(case, base, -1, +1, 6, rng), slice(None))["cap_profile"][0]
    mixed = wall_contact_values(case, _on_faces(case, base, -1, -1, 6, rng), slice(None))["cap_profile"][0]
    assert up[:CAP_BANDS].sum() > 1.5 * up[CAP_BANDS:].sum()
    assert mixed[:CAP_BANDS].sum() == pytest.approx(mixed[CAP_BANDS:].sum(), rel=0.1)


def test_the_kept_blocks_only():
    case = _Case()
    raw = _synthetic_raw(case, 0.8, 40, np.random.default_rng(6))
    raw["layer"][raw["layer"][:, 0] < 20, 4] = 0.5      # an impossible first half
    a = wall_contact_values(case, raw, slice(20, None))
    raw2 = dict(raw, layer=raw["layer"][raw["layer"][:, 0] >= 20])
    b = wall_contact_values(case, raw2, slice(20, None))
    assert a["contact_density"] == b["contact_density"] and a["registry"] == b["registry"]


@pytest.mark.slow
def test_a_lammps_cell_in_the_walls_frame():
    """A short LAMMPS cell: no snapshot centre lies inside a wall sphere by more than
    the soft contact's overlap (a wrong frame puts many deep inside), the rate and
    impulse multiply to the wall's mean normal traction, and the density at contact
    lies between the wall layer's mean density and the contact theorem's."""
    pytest.importorskip("lammps")
    from granmc.dem import DemCouette, run_dem_couette
    from granmc.errors import ValidityWarning
    case = DemCouette(e=0.95, e_wall=0.8, L=10.0, U=1.0, Lx=6.0, Ly=6.0, nu_mean=0.3, strain=10, replicas=1,
                      seed=7, block_strain=0.25)
    from granmc.dem.cell.engine import run_lammps_couette
    from granmc.dem.cell.run import layer_height
    raw = run_lammps_couette(
        L=case.L, Lx=case.Lx, Ly=case.Ly, U=case.U, wall_diameter=case.wall_diameter, spacing=case.wall_spacing,
        lattice=case.wall_lattice, n_flow=case.n_flow, contact=case.contact(), wall_contact=case.wall_contact(),
        strain=case.strain, dt_fraction=case.dt_fraction, T0=case.start_temperature(), seed=7,
        block_strain=case.block_strain, n_bins=case.n_bins, z_central=case.z_central, wall_layer=case.wall_layer,
        layer_height=layer_height(case))
    L = raw["layer"]
    f = fractional(L[:, 2], L[:, 3], case.wall_spacing, case.wall_lattice)
    g = gap_to_wall(f, L[:, 4], case.wall_spacing, case.wall_lattice, case.wall_diameter)
    assert len(g) > 1000 and g.min() > -0.05
    assert L[:, 4].max() < layer_height(case) and set(np.unique(L[:, 1])) == {0.0, 1.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)
        r = run_dem_couette(case)
    w = r.wall_contacts
    N_w = 0.5 * (r.walls["bottom"]["normal_stress"] - r.walls["top"]["normal_stress"])
    assert w["collision_rate"] * w["impulse"] == pytest.approx(N_w, rel=1e-9)
    # a soft contact reaching a second wall sphere is one arrival but two contacts
    assert 1.0 < w["pair_contact_rate"] / w["collision_rate"] < 1.15
    assert 0 < w["multiple_contact_fraction"] < 0.5
    n_layer = 6 / math.pi * 0.5 * (r.walls["bottom"]["nu"] + r.walls["top"]["nu"])
    assert n_layer < w["contact_density"] < 3.5


@pytest.mark.slow
def test_the_scene_reports_the_walls_collisions_and_first_layer(tmp_path, capsys):
    """granmc run on a dem-couette scene: the text has the contact and first-layer lines,
    and each bumpy prediction its impulse and n_c at the DEM's wall; the JSON the numbers."""
    pytest.importorskip("lammps")
    import json
    from granmc.cli import main
    scene = tmp_path / "cell.toml"
    scene.write_text('kind = "dem-couette"\nnu_mean = 0.3\ne = 0.9\ne_wall = 0.8\nL = 8.0\nU = 4.0\n'
                     'Lx = 6.0\nLy = 6.0\nwall_band = 1.5\nstrain = 2.0\nreplicas = 1\nseed = 3\n')
    rc = main(["run", str(scene)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "contacts  rate" in out and "layer 1   registry" in out
    assert "at the DEM's wall: impulse" in out
    rc = main(["run", str(scene), "--json"])
    d = json.loads(capsys.readouterr().out)
    c = d["wall_contacts"]
    assert c["collision_rate"] > 0 and c["impulse"] > 0 and c["contact_density"] > 0
    assert len(c["density_by_gap"]) == len(GAP_EDGES) - 1
    assert d["predictions"]["lun/bumpy"]["collisions_at_dem_state"]["impulse"]["dem"] == c["impulse"]


@pytest.mark.parametrize("sw, s, lattice", [(1.0, 1.0, "square"), (1.0, 1.2, "square"), (1.0, 1.0, "hexagonal"),
                                            (1.5, 1.1, "square"), (1.5, 1.3, "hexagonal")])
def test_the_models_rate_at_rest_is_the_exposed_area_times_the_maxwellian_flux(sw, s, lattice):
    """At zero slip the one-collision rate per unit contact density is the
    one-sided Maxwellian flux sqrt(T / 2 pi) through the exposed contact surface:
    its area per unit wall area from the layer module's exact shell volumes
    (dV/dgap at contact), an independent route to the wall quadrature's R(0)."""
    from granmc.flow.bumpy import BumpyWall
    from granmc.flow.closures import make_closure
    d = 1e-4
    area = float(shell_volumes(s, lattice, sw, edges=np.array([0.0, d]))[0]) / d
    T = 0.7
    got = BumpyWall(sw, s, 0.8, lattice).collisions(0.3, T, 0.0, make_closure("lun", 0.9))["rate_per_density"]
    assert got == pytest.approx(math.sqrt(T / (2 * math.pi)) * area, rel=2e-3)


@pytest.mark.slow
def test_an_elastic_gas_at_rest_gives_the_exact_collision_rate():
    """Calibration of the collision rate and the density at contact: an elastic
    gas (e = e_w = 1) between walls that barely move is at equilibrium, with
    Maxwellian velocities independent of the positions, so the rate of arrivals
    per unit contact density is exactly sqrt(T / 2 pi) times the exposed contact
    area.  The bound is 4 SE plus 0.3 % for the arrivals that the sampling
    can miss (ARRIVAL_SAMPLES_PER_CONTACT).  The pair contact count is the
    arrivals plus the soft contacts that reach a second wall sphere (about
    +4 %, docs/dem.md): it must lie above."""
    pytest.importorskip("lammps")
    import types
    from granmc.dem import DemCouette
    from granmc.dem.contact import SpringDashpot
    from granmc.dem.cell.engine import run_lammps_couette
    from granmc.dem.cell.run import layer_height
    base = DemCouette(e=0.9, e_wall=0.9, L=10.0, U=1.0, Lx=6.0, Ly=6.0, nu_mean=0.3, strain=20, replicas=1, seed=3)
    c = SpringDashpot.for_overlap(1.0, 0.01, 3.0)           # 1 % overlap at 3 sqrt(T)
    cw = SpringDashpot(c.stiffness, 1.0, mass=2.0)
    U, t_run, blocks = 1e-3, 300.0, 300
    strain = t_run * 2 * U / base.L
    raw = run_lammps_couette(L=base.L, Lx=base.Lx, Ly=base.Ly, U=U, wall_diameter=1.0, spacing=1.0,
                             lattice="square", n_flow=base.n_flow, contact=c, wall_contact=cw, strain=strain,
                             dt_fraction=50.0, T0=1.0, seed=11, block_strain=strain / blocks, n_bins=base.n_bins,
                             z_central=base.z_central, wall_layer=base.wall_layer, layer_height=layer_height(base))
    case = types.SimpleNamespace(Lx=base.Lx, Ly=base.Ly, wall_spacing=1.0, wall_lattice="square", wall_diameter=1.0,
                                 wall_layer=base.wall_layer, U=U, wall_contact=lambda: cw)
    n = len(raw["strain"])
    v = wall_contact_values(case, raw, slice(n // 4, n))
    lay = np.asarray(raw["layer"], float)
    lay = lay[lay[:, 0] >= n // 4]
    T = float(np.mean([lay[:, 5].var(), lay[:, 6].var(), lay[:, 7].var()]))
    assert T == pytest.approx(1.0, rel=0.02)             # no heating, no cooling: at rest
    (r, r_se), (nc, nc_se) = v["collision_rate"], v["contact_density"]
    rpd, se = r / nc, r / nc * math.hypot(r_se / r, nc_se / nc)
    area = float(shell_volumes(1.0, "square", 1.0, edges=np.array([0.0, 1e-4]))[0]) / 1e-4
    exact = math.sqrt(T / (2 * math.pi)) * area
    assert se < 0.05 * exact
    assert abs(rpd / exact - 1.0) < 4 * se / exact + 0.003, (rpd, se, exact)
    assert v["pair_contact_rate"][0] > r


@pytest.mark.slow
def test_the_arrival_count_does_not_depend_on_its_sampling_interval(monkeypatch):
    """The same trajectory (the computes change none) counted at the default
    interval and at every nevery steps (14 samples per contact, where the count
    equals an every-step count in this gas): the same arrivals to 0.5 %."""
    pytest.importorskip("lammps")
    from granmc.dem import DemCouette
    from granmc.dem.contact import SpringDashpot
    from granmc.dem.cell import engine
    base = DemCouette(e=0.9, e_wall=0.9, L=10.0, U=1.0, Lx=6.0, Ly=6.0, nu_mean=0.3, strain=20, replicas=1, seed=3)
    c = SpringDashpot.for_overlap(1.0, 0.01, 3.0)
    cw = SpringDashpot(c.stiffness, 1.0, mass=2.0)
    U, t_run = 1e-3, 30.0
    strain = t_run * 2 * U / base.L
    steps_per_strain = base.L / (2 * U * c.contact_time / 50.0)
    block_strain = 1000 / steps_per_strain       # 200 samples of 5 steps: the default takes 2 per interval

    def run():
        return engine.run_lammps_couette(
            L=base.L, Lx=base.Lx, Ly=base.Ly, U=U, wall_diameter=1.0, spacing=1.0, lattice="square",
            n_flow=base.n_flow, contact=c, wall_contact=cw, strain=strain, dt_fraction=50.0, T0=1.0, seed=11,
            block_strain=block_strain, n_bins=base.n_bins, z_central=base.z_central, wall_layer=base.wall_layer)
    a = run()
    monkeypatch.setattr(engine, "arrival_interval", lambda nevery, nrep, t_cw_steps: nevery)
    b = run()
    assert a["arrival_every"] > b["arrival_every"] == b["nevery"]
    assert np.array_equal(a["wall_contacts"], b["wall_contacts"])        # the same trajectory
    na = a["wall_arrivals"].sum() * a["block_steps"] / a["arrival_every"]     # the totals
    nb = b["wall_arrivals"].sum() * b["block_steps"] / b["arrival_every"]
    assert nb > 1000 and abs(na / nb - 1.0) < 0.005

