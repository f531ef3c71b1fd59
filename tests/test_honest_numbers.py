"""Issue 7, section 1: unreliable numbers are loud; the result protocol.

Every test here would fail on the code before the warnings channel: no
``warnings`` attribute, stop_reason "time_budget" for a capped time-budget run,
raw t ratios reported as z for rqmc, no stop_rule to test directly.
"""
import json
import warnings

import numba
import numpy as np
import pytest

import granmc as g
from granmc.errors import (ConvergenceWarning, IgnoredInputWarning, NegativeWeightWarning,
                           WarningRecord)
from granmc.integrals import estimator as est
from granmc.integrals.estimator import normal_equivalent_z, stop_rule
from granmc.results import OUTPUT_NAMES, flatten
from granmc.theory.validity import VALIDITY_CODES


def _own(ws):
    """The estimator's own records: the validity report (dense, dilute,
    strong-gradient) is tested in tests/test_validity.py."""
    return [w for w in ws if (w["code"] if isinstance(w, dict) else w.code) not in VALIDITY_CODES]

from conftest import state


# ----------------------------------------------------------------- the stop rule
@pytest.mark.parametrize("factor", [0.5, 1.0])
def test_stop_rule_stops_at_rtol(factor):
    assert stop_rule(10_000, 10**9, rel=factor * 1e-3, rtol=1e-3) == "rtol"


@pytest.mark.parametrize("factor", [1.0 + 1e-12, 1.01, 1.5, 1.99, 2.0])
def test_stop_rule_goes_on_above_rtol(factor):
    # a rule that stopped at 2*rtol (or any slack) fails here
    assert stop_rule(10_000, 10**9, rel=factor * 1e-3, rtol=1e-3) is None


def test_stop_rule_max_samples_and_budget():
    assert stop_rule(10**6, 10**6, rel=0.1, rtol=1e-3) == "max_samples"
    assert stop_rule(10**6 - 1, 10**6, rel=0.1, rtol=1e-3) == "max_samples"   # < 2 left
    assert stop_rule(10**6 - 2, 10**6, rel=0.1, rtol=1e-3) is None
    assert stop_rule(10**6, 10**6, rel=1e-4, rtol=1e-3) == "rtol"            # reached wins
    assert stop_rule(100, 10**6, elapsed=1.0, budget=1.0) == "time_budget"
    assert stop_rule(100, 10**6, elapsed=0.5, budget=1.0) is None
    # a time-budget run that runs into the cap says so
    assert stop_rule(10**6, 10**6, elapsed=0.5, budget=1.0) == "max_samples"


# ----------------------------------------------------------------- not converged
def test_rtol_not_reached_warns_and_records():
    with pytest.warns(ConvergenceWarning, match="not-converged"):
        r = g.estimate(state("mixed"), rtol=1e-5, max_samples=200_000, seed=3, sampler="tilted")
    assert not r.converged and r.stop_reason == "max_samples"
    (rec,) = [w for w in r.warnings if w.code == "not-converged"]
    assert rec.value == r.rel_stderr and rec.limit == 1e-5
    d = r.to_dict()
    (wd,) = [w for w in d["warnings"] if w["code"] == "not-converged"]
    assert wd["value"] == r.rel_stderr and wd["limit"] == 1e-5 and wd["message"]
    json.dumps(d, allow_nan=False)


def test_rtol_reached_has_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error", g.GranmcWarning)
        r = g.estimate(state("shear"), rtol=2e-2, seed=3)
    assert r.converged and _own(r.warnings) == [] and _own(r.to_dict()["warnings"]) == []


def test_time_budget_stopped_by_max_samples():
    r = g.estimate(state("shear"), time_budget=60.0, max_samples=100_000, seed=3)
    assert r.stop_reason == "max_samples" and r.samples == 100_000
    assert r.converged and _own(r.warnings) == []     # no accuracy target was missed


# ----------------------------------------------------------------- other records
def test_negative_weight_record():
    st = g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=5.0)
    with pytest.warns(NegativeWeightWarning):
        r = g.estimate(st, samples=100_000, seed=1)
    (rec,) = _own(r.warnings)
    assert rec.code == "negative-weight"
    assert rec.value == r.negative_weight_fraction and rec.limit == 1e-3


def test_grad_nu_with_linear_f2_is_reported():
    st = g.FlowState(0.3, 0.8, grad_nu=[0.0, 0.0, 0.2])
    with pytest.warns(IgnoredInputWarning, match="grad_nu"):
        r = g.estimate(st, samples=50_000, seed=1)
    assert [w.code for w in _own(r.warnings)] == ["ignored-input"]
    # with the exact f2 it is used, and nothing is reported
    with warnings.catch_warnings():
        warnings.simplefilter("error", g.GranmcWarning)
        r2 = g.estimate(st, samples=50_000, seed=1, f2="exact")
    assert _own(r2.warnings) == []


# ----------------------------------------------------------------- result protocol
def _check_protocol(r, stderr_is_none):
    comps = r.components()
    assert tuple(comps) == OUTPUT_NAMES
    for name, (v, se) in comps.items():
        assert np.isfinite(v)
        assert (se is None) if stderr_is_none else (np.isfinite(se) and se >= 0)
    d = r.to_dict()
    assert _own(d["warnings"]) == [] and d["inputs"] == r.inputs
    assert d["inputs"]["g0"] == "carnahan-starling"
    json.dumps(d, allow_nan=False)
    return comps


def test_result_protocol_estimate_quadrature_closed_form():
    st = state("mixed")
    r = g.estimate(st, samples=50_000, seed=2)
    comps = _check_protocol(r, False)
    assert comps["P_xz"] == (r.P[0, 2], r.P_stderr[0, 2]) and comps["gamma"][1] == r.gamma_stderr
    q = g.reference(st)
    comps = _check_protocol(q, False)
    assert comps["q_z"][0] == q.q[2]
    cf = g.closed_form(st)
    comps = _check_protocol(cf, True)
    assert comps["P_yz"][0] == cf.P[1, 2]
    # the quadrature error is per component now
    assert len(q.to_dict()["error"]) == 10


def test_warning_record_dict():
    d = WarningRecord("x", "m", value=float("inf"), limit=2.0).to_dict()
    assert d == {"code": "x", "message": "m", "value": None, "limit": 2.0}


# ----------------------------------------------------------------- rqmc z
def test_normal_equivalent_z_mapping():
    t = np.linspace(-12, 12, 2001)
    z = normal_equivalent_z(t, 15)
    assert np.all(np.diff(z) > 0)                       # monotone
    np.testing.assert_array_equal(np.sign(z), np.sign(t))
    assert np.all(np.abs(z[t != 0]) < np.abs(t[t != 0]))    # t_15 tails are heavier
    np.testing.assert_allclose(normal_equivalent_z(t, 10**8), t, atol=1e-5)
    np.testing.assert_allclose(normal_equivalent_z(t[np.abs(t) < 3], 10**8), t[np.abs(t) < 3], atol=1e-7)
    np.testing.assert_array_equal(normal_equivalent_z(t, None), t)
    assert normal_equivalent_z(np.inf, 15) == np.inf and normal_equivalent_z(-np.inf, 15) == -np.inf
    # one value by hand: P(t_15 > 2.131) = 0.025 -> z = 1.95996
    assert float(normal_equivalent_z(2.131449545559323, 15)) == pytest.approx(1.959964, abs=1e-5)


def test_rqmc_z_are_normal_equivalents_with_unit_variance():
    st = state("shear")
    zs, ts = [], []
    # 128 seeds x 4 correlated components: the variance of 48 seeds scattered
    # by +-0.15 (0.73 for seeds 0-47 of the k-first map, 0.91 over 200 seeds)
    for seed in range(128):
        r = g.estimate(st, samples=16 * 2**6, seed=seed, sampler="rqmc")
        assert r.z_dof == 15 and r.to_dict()["z_dof"] == 15
        v, se, cf = r.flat()
        zflat = flatten(r.z["P"], r.z["q"], r.z["gamma"])
        for i in (0, 2, 4, 9):                          # P_xx, P_zz, P_xz, gamma
            zs.append(zflat[i])
            ts.append((v[i] - cf[i]) / se[i])
    zs, ts = np.array(zs), np.array(ts)
    np.testing.assert_allclose(zs, normal_equivalent_z(ts, 15), rtol=1e-12)
    assert 0.75 < np.var(zs) < 1.3, np.var(zs)
    # and MC z stay raw (asymptotically normal)
    r = g.estimate(st, samples=50_000, seed=1)
    assert r.z_dof is None


# ----------------------------------------------------------------- threads
def test_threads_are_restored():
    n_all = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(n_all)
    g.estimate(state("shear"), samples=50_000, seed=1, threads=1)
    assert numba.get_num_threads() == n_all
    g.estimate(state("shear"), rtol=5e-2, seed=1, threads=1)
    assert numba.get_num_threads() == n_all


def test_threads_are_restored_after_an_error(monkeypatch):
    n_all = numba.config.NUMBA_NUM_THREADS
    numba.set_num_threads(n_all)
    seen = []

    def boom(*a, **k):
        seen.append(numba.get_num_threads())
        raise RuntimeError("boom")
    monkeypatch.setattr(est._s, "run_chunks", boom)
    with pytest.raises(RuntimeError, match="boom"):
        g.estimate(state("shear"), samples=50_000, seed=1, threads=1)
    assert seen == [1] and numba.get_num_threads() == n_all


# ----------------------------------------------------------------- SE vs spread (issue 7, section 6)
@pytest.mark.parametrize("sampler", ["plain", "tilted", "rqmc"])
def test_stderr_matches_the_spread_of_independent_seeds(sampler):
    """A bloated (or shrunken) SE passes |MC - exact| <= k SE tests; this one
    compares the reported SE with the spread of 40 independent seeds."""
    st = state("mixed")
    runs = [g.estimate(st, samples=16 * 2**8 if sampler == "rqmc" else 20_000, seed=100 + s,
                       sampler=sampler) for s in range(40)]
    v = np.array([r.flat()[0] for r in runs])
    se = np.array([r.flat()[1] for r in runs])
    for i in (0, 2, 4, 9):                                # P_xx, P_zz, P_xz, gamma
        ratio = np.std(v[:, i], ddof=1) / np.sqrt(np.mean(se[:, i] ** 2))
        assert 0.7 < ratio < 1.4, (OUTPUT_NAMES[i], ratio)
