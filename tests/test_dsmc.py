"""The Enskog DSMC (granmc.dsmc): exact identities, the elastic equilibrium,
the cooling state against its first-Sonine theory, uniform shear against the
energy balance and the e -> 1 closures, randomness, input checks.

Finite-N bias: measured in benchmarks/bench_dsmc.py (docs/dsmc.md) as about
+0.6/N on the collision rate and +1.4/N on zeta relative to the Sonine relation,
so the tolerances below are 4 SE plus that bias bound, never a fitted number.
"""
from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

from granmc.dsmc import DsmcCase, run_dsmc
from granmc.dsmc import run as dsmc_run
from granmc.errors import InputError
from granmc.theory.closed_forms import transport_coefficients
from granmc.theory.sonine import a2_sonine, collision_frequency, cooling_rate_maxwellian

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _run(**kw):
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_dsmc(DsmcCase(**kw))


@pytest.fixture(scope="module")
def elastic():
    return _run(flow="cooling", nu=0.25, e=1.0, particles=500, collisions=400, replicas=4, seed=1)


def test_elastic_equilibrium_rate_pressure_and_shape(elastic):
    r, c = elastic, elastic.case
    v, s = r.values, r.stderr
    T = v["T"]
    nuc = collision_frequency(c.nu, T, c.g0_value)
    assert abs(v["collision_rate"] / nuc - 1.0) <= 4 * s["collision_rate"] / nuc + 1.0 / c.particles
    # Enskog equilibrium: p = n T (1 + 4 nu g0), the collisional part isotropic
    pc = np.trace(v["P_collisional"]) / 3.0
    exact = c.n * T * 4.0 * c.nu * c.g0_value
    se = np.sqrt(np.sum(np.diag(s["P_collisional"]) ** 2)) / 3.0
    assert abs(pc - exact) <= 4 * se + exact / c.particles
    assert abs(v["P"][0, 2]) <= 4 * s["P"][0, 2]
    assert v["cooling_rate"] == 0.0
    # microcanonical N particles: a2 = -2/(3N + 2)
    assert abs(v["a2"] + 2.0 / (3 * c.particles + 2)) <= 4 * s["a2"]
    d = r.distribution
    mid = slice(12, 36)          # |V_k| < 3 sqrt(T): well-populated bins
    rel = d["marginals"][:, mid] / d["maxwellian"][mid] - 1.0
    assert np.max(np.abs(rel)) < 0.15


def test_the_cooling_rate_is_the_seeds_dissipation_over_the_energy():
    # zeta_0 = gamma (42) / ((3/2) n T): two routes to the Maxwellian cooling rate
    nu, e, T = 0.3, 0.8, 2.0
    from granmc.theory.g0 import g0
    gamma = transport_coefficients(nu, e, 1.0, T).dissipation
    n = 6 * nu / math.pi
    assert cooling_rate_maxwellian(nu, e, T, g0(nu)) == pytest.approx(gamma / (1.5 * n * T), rel=1e-12)


def test_a2_sonine_values():
    # van Noije & Ernst (1998), d = 3: zero at e = 1 and at e = 1/sqrt(2)
    assert a2_sonine(1.0) == 0.0
    assert abs(a2_sonine(1 / math.sqrt(2))) < 1e-15
    assert a2_sonine(0.9) == pytest.approx(-0.992 / 68.13, rel=1e-12)     # by hand
    assert a2_sonine(0.5) == pytest.approx(4.0 / 76.25, rel=1e-12)


@pytest.fixture(scope="module")
def cooling():
    return _run(flow="cooling", nu=0.3, e=0.8, particles=1000, collisions=400, replicas=4, seed=2)


def test_cooling_rate_obeys_the_sonine_relation(cooling):
    # zeta = zeta_M (1 + 3 a2/16) with the measured a2: exact to first order in a2
    r, c = cooling, cooling.case
    v, s = r.values, r.stderr
    zm = cooling_rate_maxwellian(c.nu, c.e, v["T"], c.g0_value)
    lhs = v["cooling_rate"] / zm - 1.0 - 3.0 * v["a2"] / 16.0
    se = math.hypot(s["cooling_rate"] / zm, 3.0 * s["a2"] / 16.0)
    assert abs(lhs) <= 4 * se + 2.0 / c.particles


def test_cooling_collisional_pressure_isotropic_and_enskog(cooling):
    # p_c = 2 (1 + e) nu g0 n T for a Maxwellian; the a2 correction is a fraction of a2
    r, c = cooling, cooling.case
    v, s = r.values, r.stderr
    Pc, se = v["P_collisional"], s["P_collisional"]
    for i in range(3):
        for j in range(i):
            assert abs(Pc[i, i] - Pc[j, j]) <= 4 * math.hypot(se[i, i], se[j, j])
            assert abs(Pc[i, j]) <= 4 * se[i, j]
    exact = c.n * v["T"] * 2 * (1 + c.e) * c.nu * c.g0_value
    assert abs(np.trace(Pc) / 3 - exact) <= 4 * se[0, 0] + exact * (abs(v["a2"]) / 4 + 1 / c.particles)


def test_cooling_a2_near_first_sonine(cooling):
    # the first Sonine approximation is good to ~10 % of a2 at e = 0.8 (docs/dsmc.md)
    v, s = cooling.values, cooling.stderr
    a2s = a2_sonine(0.8)
    assert abs(v["a2"] - a2s) <= 0.2 * abs(a2s) + 4 * s["a2"]
    assert v["a2"] < 0


@pytest.fixture(scope="module")
def shear():
    return _run(flow="shear", nu=0.2, e=0.8, particles=500, collisions=400, replicas=4, seed=3)


def test_shear_steady_energy_balance(shear):
    # steady uniform shear: viscous heating a S equals the dissipation gamma
    r, c = shear, shear.case
    v, s = r.values, r.stderr
    heat = -c.shear_rate * v["P"][0, 2]
    se = math.hypot(c.shear_rate * s["P"][0, 2], s["gamma"])
    assert abs(heat - v["gamma"]) <= 4 * se
    assert heat == pytest.approx(v["gamma"], rel=0.01)
    assert not r.warnings


def test_shear_stress_signs_and_normal_stresses(shear):
    v = shear.values
    assert v["P"][0, 2] < 0 < v["S_over_N"]
    assert v["N1"] > 0                          # P_xx > P_zz: the flow direction is hottest
    assert v["P"][0, 1] == pytest.approx(0.0, abs=4 * shear.stderr["P"][0, 1])
    assert shear.to_dict()["shear_parameter"] == pytest.approx(1.0 / math.sqrt(v["T"]))


def test_same_seed_same_numbers_whatever_the_threads():
    c = DsmcCase("shear", nu=0.2, e=0.8, particles=100, collisions=40, replicas=3, seed=7)
    a = dsmc_run.simulate(c, threads=1)
    b = dsmc_run.simulate(c, threads=2)
    assert np.array_equal(a["tallies"], b["tallies"])
    d = dsmc_run.simulate(DsmcCase("shear", nu=0.2, e=0.8, particles=100, collisions=40, replicas=3,
                                   seed=8), threads=2)
    assert not np.array_equal(a["tallies"], d["tallies"])
    # replicas are independent streams: no two alike
    assert not np.array_equal(a["tallies"][0], a["tallies"][1])


def test_a_transient_left_in_is_flagged(monkeypatch):
    monkeypatch.setattr(dsmc_run, "initial_temperature", lambda case: 200.0)
    with pytest.warns(Warning, match="not-steady"):
        r = run_dsmc(DsmcCase("shear", nu=0.2, e=0.95, particles=100, collisions=40, replicas=2))
    assert "not-steady" in r.warning_codes


@pytest.mark.parametrize("kw, match", [
    (dict(flow="shear", nu=0.3, e=1.0), "e must be in"),
    (dict(flow="cooling", nu=0.0, e=0.9), "nu must be in"),
    (dict(flow="cooling", nu=0.65, e=0.9, g0="lun-savage"), "nu must be in"),
    (dict(flow="shear", nu=0.3, e=0.9, particles=10), "particles"),
    (dict(flow="shear", nu=0.3, e=0.9, time_step=1.0), "time_step"),
    (dict(flow="shear", nu=0.3, e=0.9, collisions=5), "collisions must be at least"),
    (dict(flow="heated", nu=0.3, e=0.9), "flow must be"),
    (dict(flow="cooling", nu=0.3, e=0.9, time_step=1e-300), "time steps per block"),
    (dict(flow="cooling", nu=0.3, e=0.9, collisions=1e12), "blocks of block_collisions"),
])
def test_bad_input_refused(kw, match):
    with pytest.raises(InputError, match=match):
        DsmcCase(**kw)


@pytest.mark.slow
def test_scene_bad_input_one_line_exit_2(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('kind = "dsmc-shear"\nnu = 0.7\ne = 0.8\ng0 = "lun-savage"\n')
    out = subprocess.run([sys.executable, "-m", "granmc", "run", str(p)], capture_output=True,
                         text=True, cwd=ROOT)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "nu" in out.stderr and "Traceback" not in out.stderr


@pytest.mark.slow
def test_e_to_one_approaches_the_lun_closure():
    # Lun et al. (1984) is the Enskog first-Sonine closure to first order in 1 - e:
    # its deviation from the DSMC shrinks as e -> 1
    devs = []
    for e in (0.98, 0.9):
        r = _run(flow="shear", nu=0.2, e=e, particles=500, collisions=1500, replicas=4, seed=4)
        lun = r.theory["lun"]
        devs.append(max(abs(lun["T"]["rel_dev"]), abs(lun["S_over_N"]["rel_dev"])))
    assert devs[0] < 0.02
    assert devs[1] > 2 * devs[0]


@pytest.mark.slow
def test_ctrl_c_stops_within_a_second(tmp_path):
    import signal
    import time
    p = tmp_path / "long.toml"
    p.write_text('kind = "dsmc-shear"\nnu = 0.3\ne = 0.7\nparticles = 20000\ncollisions = 5000\n'
                 'replicas = 2\n')
    proc = subprocess.Popen([sys.executable, "-m", "granmc", "run", str(p)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    time.sleep(3.0)
    assert proc.poll() is None, "the run ended before the interrupt"
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.perf_counter() - t0 < 1.5
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err


@pytest.mark.parametrize("f1", ["grad", "none"])
def test_shear_scene_prints_the_uniform_shear_rheology_its_f1_asks_for(f1):
    """The f1 key: 'grad' adds the Grad-f1 uniform-shear state beside the closures (its
    values are grad_uniform_shear's, compared with this DSMC), 'none' adds nothing and says
    it skipped it."""
    from granmc.flow.uniform_shear import grad_uniform_shear
    from granmc.scenes import problem, resolve
    run = problem(resolve({"kind": "dsmc-shear", "nu": 0.3, "e": 0.7, "particles": 300,
                           "collisions": 60, "replicas": 2, "f1": f1})).run()
    name = "uniform-shear(grad)"
    if f1 == "none":
        assert name not in run.payload["theory"] and name not in run.text
        assert any(s["name"] == "uniform-shear" for s in run.skipped)
        return
    entry = run.payload["theory"][name]
    g = grad_uniform_shear(0.3, 0.7)
    assert entry["T"]["predicted"] == g.T and entry["S_over_N"]["predicted"] == g.S_over_N
    p = g.N + (g.N1 - g.N2) / 3.0
    assert entry["N2"]["predicted"] == pytest.approx(g.N2 / p, rel=1e-12)
    assert name in run.text and any(c["name"] == name for c in run.computed)


def test_shear_scene_refuses_an_unknown_f1():
    from granmc.errors import InputError
    from granmc.scenes import resolve
    with pytest.raises(InputError, match="f1"):
        resolve({"kind": "dsmc-shear", "nu": 0.3, "e": 0.7, "f1": "sonine"})


@pytest.mark.parametrize("kw, fragment", [
    (dict(nu=1e-31), "steady temperature of order 1e+61"),          # hung in the kernel
    (dict(nu=0.3, shear_rate=1e300), "of order 1e+600"),            # was an OverflowError
    (dict(nu=0.3, shear_rate=1e-40), "of order 1e-80"),
])
def test_states_whose_speeds_leave_float64_are_refused(kw, fragment):
    """A temperature far outside 1e+-60 makes the kernel's squared speeds overflow (or a
    run loop never end): an input error that says how to rescale, not a hang or a crash."""
    with pytest.raises(InputError, match="rescale the units") as ei:
        DsmcCase("shear", e=0.9, **kw)
    assert fragment in str(ei.value)
    DsmcCase("shear", nu=1e-25, e=0.9)          # 1e+49: inside, accepted


def test_a_state_past_random_close_packing_is_flagged_dense():
    """However exactly the DSMC solves the Enskog equation, the equation's binary
    collisions and contact value g0 lose their meaning past random close packing: the
    result says so (it said nothing at nu = 0.7)."""
    r = run_dsmc(DsmcCase("shear", nu=0.7, e=0.9, particles=100, collisions=16, replicas=2))
    dense = [w for w in r.warnings if w.code == "dense"]
    assert len(dense) == 1 and dense[0].value == 0.7 and dense[0].limit == 0.64
    r = run_dsmc(DsmcCase("shear", nu=0.3, e=0.9, particles=100, collisions=16, replicas=2))
    assert "dense" not in r.warning_codes


def test_an_elastic_cooling_state_prints_no_nan():
    """At e = 1 the cooling rate is zero in theory and in the run: its relative
    deviation and z are undefined and print as n/a (null in JSON), not as nan."""
    from granmc.dsmc.problem import text
    r = run_dsmc(DsmcCase("cooling", nu=0.2, e=1.0, particles=100, collisions=40, replicas=2))
    assert r.values["cooling_rate"] == 0.0
    out = text(r)
    assert "nan" not in out.lower() and "n/a" in out
