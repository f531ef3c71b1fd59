"""The shear cell's steadiness tests (granmc.dem.cell.analysis: momentum balance and
drift, within-run SEs pooled over replicas): calibrated on stationary series, with
power at two replicas on a planted transient, and on real LAMMPS cells."""
import math

import numpy as np
import pytest

from conftest import reusing_lammps_runs
from granmc.dem.cell.analysis import STEADY_Z, drift
from granmc.dem.cell.run import _pooled_z


def _ar1(rng, n, phi=0.8, sd=1.0):
    e = rng.normal(0.0, sd * math.sqrt(1 - phi * phi), n)
    x = np.empty(n)
    x[0] = rng.normal(0.0, sd)
    for t in range(1, n):
        x[t] = phi * x[t - 1] + e[t]
    return x


def _pair(series):
    """Two replicas' drift as _analyse stores it, pooled as run_dem_couette pools it."""
    done = [({"d": v}, {"d": s}) for v, s in (drift(x) for x in series)]
    return _pooled_z(done, "d")


def test_pooled_drift_is_calibrated_on_stationary_series():
    rng = np.random.default_rng(3)
    z = np.array([_pair([_ar1(rng, 400), _ar1(rng, 400)]) for _ in range(400)])
    assert abs(z.mean()) < 0.2
    assert 0.7 < z.var() < 1.35
    assert np.mean(np.abs(z) > STEADY_Z) < 0.02


def test_pooled_drift_has_power_at_two_replicas():
    """A planted relaxation, e-folding over a third of the kept run, in AR(1) noise
    (0.8, sd 10 % of the level per block): measured power of the pooled test at two
    replicas 0.61 / 0.91 / 0.985 for amplitudes 25 / 40 / 60 % of the level at the
    cut; the between-replica t with one degree of freedom, on the same draws,
    reaches a normal-equivalent 3 in 1.5-2.5 % of them."""
    from granmc.integrals.estimator import normal_equivalent_z
    rng = np.random.default_rng(4)
    n = 200
    t = np.arange(n)
    for amp, lo in ((0.25, 0.45), (0.6, 0.95)):
        pooled = between = 0
        for _ in range(100):
            xs = [1.0 + amp * np.exp(-t / (n / 3)) + _ar1(rng, n, sd=0.1) for _ in range(2)]
            pooled += abs(_pair(xs)) > STEADY_Z
            d = [drift(x)[0] for x in xs]
            tb = np.mean(d) / (np.std(d, ddof=1) / math.sqrt(2))
            between += abs(normal_equivalent_z(tb, 1)) > STEADY_Z
        assert pooled >= 100 * lo and between <= 8, (amp, pooled, between)


def test_relaxation_time_is_measured_or_refused():
    """The exponential fit finds a planted tau within its SE (inflated for the
    autocorrelated residuals), and refuses pure noise."""
    from granmc.dem.cell.analysis import relaxation
    rng = np.random.default_rng(7)
    t = 0.1 * np.arange(1, 1601)                 # strain 0.1 per block, to 160
    hits = 0
    for _ in range(20):
        y = 1.0 + 0.8 * np.exp(-t / 19.0) + _ar1(rng, t.size, sd=0.08)
        r = relaxation(t, y)
        assert r is not None
        hits += abs(r["tau"] - 19.0) <= 3 * r["tau_stderr"]
    assert hits >= 18
    assert sum(relaxation(t, 1.0 + _ar1(rng, t.size, sd=0.08)) is None for _ in range(20)) >= 18


def test_drift_of_a_constant_plus_a_step():
    x = np.r_[np.zeros(50), np.ones(50)] + 1e-3 * np.random.default_rng(0).normal(size=100)
    d, s = drift(x)
    assert d == pytest.approx(1.0, abs=0.01) and d / s > 50


# ---------------------------------------------------------------- real cells
CELL = dict(nu_mean=0.3, e=0.8, e_wall=0.8, L=10.0, U=1.0, Lx=6.0, Ly=6.0, wall_spacing=1.0,
            replicas=2, seed=7)


@pytest.mark.slow
def test_a_transient_cell_is_flagged_at_two_replicas():
    """The cell of the walls table at strain 12: its central S is 25 % above the
    wall traction (the velocity profile is still relaxing).  The between-replica z
    could not see it; the pooled tests do."""
    pytest.importorskip("lammps")
    from granmc.dem import DemCouette, run_dem_couette
    with pytest.warns(Warning):
        r = run_dem_couette(DemCouette(**CELL, strain=12))
    assert not r.is_steady
    codes = {w.code for w in r.warnings}
    assert codes & {"momentum-imbalance", "not-steady"}
    b = r.momentum_balance["S"]
    assert abs(b["z_between"]) < STEADY_Z < abs(b["z"])


@pytest.mark.slow
def test_the_same_cell_is_steady_at_strain_160():
    """tau = 18.8 +- 2.7 measured on the run: strain 160 keeps 4 tau out and as long
    again.  (At 120 the tests pass but the run is shorter than 8 tau and refused, its
    S/N within 0.3 % of this one: docs/walls.md, "Steady state".)"""
    pytest.importorskip("lammps")
    from granmc.dem import DemCouette, run_dem_couette
    with reusing_lammps_runs():      # its two replicas are the first two of dem_couette.toml's
        r = run_dem_couette(DemCouette(**CELL, strain=160.0))     # as the scene's TOML has it
    assert r.is_steady
    assert all(abs(t["z"]) <= STEADY_Z for t in r.steadiness["tests"].values())
    assert not {w.code for w in r.warnings} & {"momentum-imbalance", "not-steady"}
    tau = r.steadiness["relaxation"]["tau"]
    assert 12 < tau < 26
    assert min(i["cut_strain"] for i in r.steady["replicas"]) >= 4 * tau - 0.2
    assert 8 * tau < 160


@pytest.mark.slow
def test_max_strain_extends_the_same_trajectories():
    """A run extended by max_strain equals the longer run started at once (same seeds:
    LAMMPS repeats the trajectory bit for bit)."""
    pytest.importorskip("lammps")
    from granmc.dem import DemCouette, run_dem_couette
    with pytest.warns(Warning):
        a = run_dem_couette(DemCouette(**CELL, strain=12, max_strain=24))
    assert a.steadiness["strains"] == [12, 24]       # 12 is flagged (the test above)
    with pytest.warns(Warning):
        b = run_dem_couette(DemCouette(**CELL, strain=24))
    assert a.S == b.S and a.S_wall == b.S_wall and a.case.strain == 24


def test_diffusion_time_is_the_formula_and_a_floor_of_the_measured_relaxation():
    """tau_floor = (2U/L) rho (L - sigma_w)^2 / (pi^2 mu): and in every cell of the walls
    table where the fit measured the relaxation, the measured tau is 1-2.5 times it."""
    import json
    import os
    from granmc.dem import DemCouette
    from granmc.dem.cell.analysis import diffusion_time
    from granmc.flow.closures import make_closure
    c = DemCouette(**dict(CELL, strain=160))
    mu = float(make_closure("lun", 0.8).shear_viscosity(0.3, 0.05))
    assert diffusion_time(c, 0.3, 0.05) == pytest.approx(0.2 * (6 / math.pi) * 0.3 * 81 / (math.pi ** 2 * mu),
                                                        rel=1e-12)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    rows = [json.loads(x) for x in open(os.path.join(root, "docs", "walls_table.jsonl")) if x.strip()]
    ratios = []
    for r in rows:
        if r["relaxation"] is None:
            continue
        case = DemCouette(**dict(CELL, **r["point"], strain=160))
        ratios.append(r["relaxation"]["tau"] / diffusion_time(case, r["point"]["nu_mean"], r["dem"]["T_centre"][0]))
    assert len(ratios) >= 3 and all(1.0 < x < 2.5 for x in ratios)


@pytest.mark.slow
def test_a_run_too_short_to_measure_its_relaxation_is_refused():
    """At e = 0.95 the fit finds no transient; strain 30 passes every steadiness test,
    but it is shorter than 8 of the continuum's diffusion times (about 5 strain units;
    longer than 4): refused with the strain it needs."""
    pytest.importorskip("lammps")
    from granmc.dem import DemCouette, run_dem_couette
    case = DemCouette(**dict(CELL, e=0.95, strain=30, replicas=1))
    with pytest.warns(Warning, match="momentum-diffusion time"):
        r = run_dem_couette(case)
    assert r.steadiness["relaxation"] is None
    assert 30 / 8 < r.steadiness["diffusion_time"] < 30 / 4
    assert all(abs(t["z"]) <= STEADY_Z for t in r.steadiness["tests"].values())
    assert not r.is_steady and not r.steadiness["cut_ok"]
