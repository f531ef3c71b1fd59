"""A small LAMMPS homogeneous-shear run through the whole pipeline (a few seconds)."""
import json
import math
import warnings

import numpy as np
import pytest

from granmc.dem import SOFT_CONTACT_LIMIT, DemShear, run_dem_shear
from granmc.errors import InputError, ValidityWarning


@pytest.fixture(scope="module")
def small():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidityWarning)   # few-samples is expected this short
        return run_dem_shear(DemShear(nu=0.3, e=0.9, particles=300, strain=6, seed=4, replicas=1))


@pytest.mark.slow
def test_stresses_and_temperature(small):
    r = small
    assert r.T > 0 and math.isfinite(r.T_stderr) and r.T_stderr > 0
    assert np.all(np.isfinite(r.P_stderr)) and np.all(r.P_stderr > 0)
    assert np.allclose(r.P, r.P.T) and np.allclose(r.P, r.P_kinetic + r.P_collisional)
    # zero by the symmetry of simple shear: P_xy and P_yz within 4 SE of 0
    for i, j in ((0, 1), (1, 2)):
        assert abs(r.P[i, j]) < 4 * r.P_stderr[i, j]
    # compressive positive (J&S convention): N > 0, S = -P_xz > 0, both parts
    assert r.P[2, 2] > 0 and r.P[0, 2] < 0
    assert r.P_collisional[2, 2] > 0 and r.P_kinetic[2, 2] > 0
    assert 0.1 < r.S_over_N < 0.6 and r.S_over_N_stderr > 0
    assert abs(r.S_over_N - (-r.P[0, 2] / r.P[2, 2])) < 1e-12
    # kinetic stress consistent with T: tr P_kin = 3 n T, n = 6 nu / pi
    assert abs(np.trace(r.P_kinetic) / (3 * 6 * 0.3 / math.pi) - r.T) < 1e-9 * r.T


def test_homogeneous_shear_and_independent_temperature(small):
    r = small
    # the measured mean velocity profile has the imposed slope (Lees-Edwards + remap v)
    assert abs(r.profile_slope - 1) < max(0.03, 4 * r.profile_slope_stderr)
    # T from numpy on snapshots (v minus gamma_dot z) agrees with compute temp/deform
    ts, se = r.run["T_snapshot"], r.run["T_snapshot_stderr"]
    assert abs(ts - r.T) < 4 * math.hypot(se, r.T_stderr)


def test_result_record(small):
    d = small.to_dict()
    for k in ("P", "P_stderr", "T", "T_stderr", "S_over_N", "S_over_N_stderr", "overlap_max",
              "closures", "warnings", "inputs"):
        assert k in d
    json.dumps(d, allow_nan=False)
    assert 0 < d["overlap_max"] < 0.05 and 0 < d["overlap_mean"] < d["overlap_max"]
    assert d["steady"]["blocks_used"] > 0 and d["steady"]["n_eff"] > 1
    assert d["run"]["steps"] > 0 and d["run"]["seconds"] > 0
    assert d["inputs"]["stiffness"] == 2e4 and d["inputs"]["nu"] == 0.3
    assert set(d["closures"]) == {"closed(alpha=1)", "lun", "lun-collisional", "lun-mfix", "garzo-dufty",
                                  "closed(alpha=contact)"}     # J&S at the alpha measured at contact
    assert d["alpha_contact"] > 0 and d["g_contact"] > 1 and d["pairs"]["profile"]["r"]
    # the measured under-estimate of the T and stress SEs is stated on every result
    assert "se-lower-bound" in {w["code"] for w in d["warnings"]}
    for name, block in d["closures"].items():
        for obs in ("T", "S", "N", "S_over_N"):
            c = block[obs]
            assert c["predicted"] > 0 and c["dem"] > 0 and c["dem_stderr"] > 0
            assert abs(c["rel_dev"] - (c["predicted"] - c["dem"]) / c["dem"]) < 1e-12
            assert abs(c["z"] - (c["predicted"] - c["dem"]) / c["dem_stderr"]) < 1e-9
        # each DEM value and SE is the result's own
        for obs, v, se in (("T", d["T"], d["T_stderr"]), ("S_over_N", d["S_over_N"], d["S_over_N_stderr"]),
                           ("S", -d["P"][0][2], d["P_stderr"][0][2]), ("N", d["P"][2][2], d["P_stderr"][2][2])):
            assert block[obs]["dem"] == v and block[obs]["dem_stderr"] == se
    js = d["closures"]["closed(alpha=1)"]
    assert abs(js["T"]["predicted"] - 3 / (30 * 0.1)) < 1e-9       # (2 + alpha)/(30 (1 - e))


@pytest.mark.filterwarnings("ignore::granmc.errors.ValidityWarning")
def test_soft_contact_warns():
    with pytest.warns(ValidityWarning, match="soft-contact"):
        r = run_dem_shear(DemShear(nu=0.3, e=0.9, particles=100, strain=1.0, stiffness=300.0, seed=1, replicas=1))
    assert "soft-contact" in r.warning_codes
    w = next(w for w in r.warnings if w.code == "soft-contact")
    assert w.value == r.overlap_mean and w.limit == SOFT_CONTACT_LIMIT


@pytest.mark.filterwarnings("ignore::granmc.errors.ValidityWarning")
def test_stiff_contact_does_not_warn():
    r = run_dem_shear(DemShear(nu=0.3, e=0.9, particles=100, strain=1.0, stiffness=2e5, seed=1, replicas=1))
    assert r.overlap_mean < SOFT_CONTACT_LIMIT and "soft-contact" not in r.warning_codes


@pytest.mark.parametrize("kw, name", [(dict(nu=0.7), "nu"), (dict(e=1.0), "e"),
                                      (dict(particles=10), "particles"),
                                      (dict(stiffness=1e4, max_overlap=0.01), "stiffness or max_overlap"),
                                      (dict(strain=0.1), "strain")])
def test_bad_input(kw, name):
    base = dict(nu=0.3, e=0.9)
    base.update(kw)
    with pytest.raises(InputError, match=name):
        DemShear(**base)


def test_max_overlap_sets_stiffness():
    c = DemShear(nu=0.3, e=0.9, max_overlap=0.01).contact()
    # J&S T = 1 at e = 0.9, alpha = 1: v_ref = 4
    assert abs(c.max_overlap(4.0) - 0.01) < 1e-12


@pytest.mark.slow
def test_missing_extra_says_how_to_install():
    import subprocess
    import sys
    code = ("import sys; sys.modules['lammps'] = None\n"
            "from granmc.dem import DemShear, DemUnavailable, run_dem_shear\n"
            "try:\n    run_dem_shear(DemShear(nu=0.3, e=0.9, particles=100, strain=1, replicas=1))\n"
            "except DemUnavailable as exc:\n    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert 'pip install ".[dem]"' in out.stdout and len(out.stdout.strip().splitlines()) == 1


@pytest.mark.filterwarnings("ignore::granmc.errors.ValidityWarning")
def test_hard_sphere_check_record():
    from granmc.dem import hard_sphere_check
    out = hard_sphere_check(DemShear(nu=0.3, e=0.9, particles=100, strain=1.0, seed=2, replicas=1))
    assert out["stiff"].inputs["stiffness"] == 5 * out["base"].inputs["stiffness"]
    assert out["large"].case.particles == 200
    for blk in ("stiffness", "size"):
        for d in out[blk].values():
            assert math.isfinite(d["z"]) and math.isfinite(d["rel_diff"])
    assert isinstance(out["agree"], bool)


def test_engine_starts_in_homogeneous_shear():
    # the streaming profile is set at the start: the first block already has the
    # imposed slope and the initial T (a wrong initial profile relaxes later, and
    # would hide in the steady-state averages)
    from granmc.dem.contact import SpringDashpot
    from granmc.dem.shear.engine import run_lammps_shear
    raw = run_lammps_shear(nu=0.3, n_particles=200, contact=SpringDashpot(2e4, 0.9), shear_rate=2.0,
                           strain=0.4, dt_fraction=50, T0=4.0, seed=3, block_strain=0.05)
    assert abs(raw["profile_slope"][0] - 1) < 0.05
    assert abs(raw["T"][0] / 4.0 - 1) < 0.2 and abs(raw["T_snapshot"][0] / 4.0 - 1) < 0.2
