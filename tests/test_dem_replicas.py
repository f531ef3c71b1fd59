"""Independent replicas (DemShear(replicas=R)): honest between-replica SEs."""
import math
import warnings

import numpy as np
import pytest
from scipy import stats

from granmc.dem import DemShear, run_dem_shear
from granmc.errors import InputError

R = 3
SEED = 4


@pytest.fixture(scope="module")
def rep():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_dem_shear(DemShear(nu=0.3, e=0.9, particles=300, strain=6, seed=SEED, replicas=R))


@pytest.mark.slow
def test_value_is_mean_and_se_is_sd_over_sqrt_r(rep):
    reps = rep.replica_results
    assert len(reps) == R and rep.replicas == R and rep.se_dof == R - 1
    # computed here from the replica results themselves, not from replica_means
    for name, get, get_se in (("T", lambda r: r.T, lambda r: r.T_stderr),
                              ("pressure", lambda r: r.pressure, lambda r: r.pressure_stderr),
                              ("S_over_N", lambda r: r.S_over_N, lambda r: r.S_over_N_stderr),
                              ("P_zz", lambda r: r.P[2, 2], lambda r: r.P_stderr[2, 2]),
                              ("P_xz", lambda r: r.P[0, 2], lambda r: r.P_stderr[0, 2])):
        x = np.array([get(r) for r in reps])
        m = sum(x) / R
        sd = math.sqrt(sum((x - m) ** 2) / (R - 1))
        assert math.isclose(get(rep), m, rel_tol=1e-12), name
        assert math.isclose(get_se(rep), sd / math.sqrt(R), rel_tol=1e-12), name
    assert rep.replica_means["T"] == [r.T for r in reps]
    # within-run SE of the replica average kept for comparison
    assert math.isclose(rep.within_run_stderr["T"],
                        math.sqrt(sum(r.T_stderr ** 2 for r in reps)) / R, rel_tol=1e-12)
    assert np.allclose(rep.P, rep.P.T) and np.allclose(rep.P, rep.P_kinetic + rep.P_collisional)
    d = rep.to_dict()
    assert d["replicas"] == R and d["se_dof"] == R - 1 and len(d["replica_means"]["T"]) == R


@pytest.mark.slow
def test_replicas_are_spawned_independent_streams(rep):
    seeds = DemShear(nu=0.3, e=0.9, seed=SEED, replicas=R).replica_seeds()
    assert [s.spawn_key for s in seeds] == [(r,) for r in range(R)]
    assert all(s.entropy == SEED for s in seeds)
    states = {tuple(s.generate_state(4)) for s in seeds}
    assert len(states) == R
    assert len(set(rep.replica_means["T"])) == R     # distinct runs
    # replica 1 is exactly the run seeded by SeedSequence(seed, spawn_key=(1,))
    from granmc.dem.shear.engine import run_lammps_shear
    from granmc.dem.shear.analysis import analyse
    case = DemShear(nu=0.3, e=0.9, particles=300, strain=6, seed=SEED, replicas=1)
    raw = run_lammps_shear(nu=0.3, n_particles=300, contact=case.contact(), shear_rate=1.0, strain=6,
                           dt_fraction=50.0, T0=case.js_temperature(),
                           seed=np.random.SeedSequence(SEED, spawn_key=(1,)), block_strain=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        one = analyse(case, raw)
    assert one.T == rep.replica_means["T"][1]
    assert DemShear(nu=0.3, e=0.9, seed=SEED, replicas=1).replica_seeds() == [SEED]   # R = 1: the seed itself


@pytest.mark.slow
def test_se_lower_bound_only_without_replicas(rep):
    assert "se-lower-bound" not in {w.code for w in rep.warnings}
    codes = [w.code for w in rep.warnings]
    assert len(codes) == len(set(codes)) and all(w.where["replicas"] <= R for w in rep.warnings)
    # R = 1 keeps it (also asserted in test_dem_shear.py)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        one = run_dem_shear(DemShear(nu=0.3, e=0.9, particles=300, strain=6, seed=SEED, replicas=1))
    assert "se-lower-bound" in {w.code for w in one.warnings}
    assert one.se_dof is None and one.replicas == 1


def test_closure_z_is_normal_equivalent_of_t(rep):
    for name, block in rep.closures.items():
        for obs in ("T", "S", "N", "S_over_N"):
            c = block[obs]
            t = (c["predicted"] - c["dem"]) / c["dem_stderr"]
            z = math.copysign(stats.norm.isf(stats.t.sf(abs(t), R - 1)), t)
            assert c["z_dof"] == R - 1
            assert math.isclose(c["z"], z, rel_tol=1e-9, abs_tol=1e-12), (name, obs)
            assert abs(c["z"]) < abs(t) or abs(t) < 1e-9      # t tails are heavier
    assert rep.closures["lun"]["T"]["dem_stderr"] == rep.T_stderr


def test_replicas_validated():
    for bad in (0, -1, 1.5):
        with pytest.raises(InputError, match="replicas"):
            DemShear(nu=0.3, e=0.9, replicas=bad)
