"""The validity report: each code on a case that trips it
and on one that does not; the worst point of a profile; the thresholds
against an independent quadrature measurement of (37) vs (38)."""
import json

import numpy as np
import pytest

import granmc as g
from granmc.integrals.quadrature import reference
from granmc.theory import validity as V


def codes(recs):
    return [r.code for r in recs]


def shear(nu=0.5, e=0.8, G=0.1, **kw):
    return g.FlowState.simple_shear(nu, e, G=G, **kw)


# ------------------------------------------------------------- dense
def test_dense_trips_at_random_close_packing():
    assert "dense" in codes(V.check_state(shear(nu=0.64)))
    assert "dense" not in codes(V.check_state(shear(nu=0.63)))
    r = [x for x in V.check_state(shear(nu=0.7)) if x.code == "dense"][0]
    assert r.value == 0.7 and r.limit == V.DENSE_NU


def test_dense_at_the_g0_models_own_limit():
    recs = V.check_fields(0.55, 1.0, 0.8, g0="lun-savage", nu_max=0.55)
    assert "dense" in codes(recs) and [r for r in recs if r.code == "dense"][0].limit == 0.55
    assert "dense" not in codes(V.check_fields(0.54, 1.0, 0.8, g0="lun-savage", nu_max=0.55))
    # a model that diverges above 0.64 is capped by random close packing
    assert [r.limit for r in V.check_fields(0.645, 1.0, 0.8, g0="ma-ahmadi") if r.code == "dense"] == [0.64]


# ------------------------------------------------------------- dilute
def _ratio(nu, e):
    return 1.0 / (2.0 * (1.0 + e) * nu * float(g.g0(nu)))


def test_dilute_threshold_is_the_pressure_ratio():
    # streaming / collisional pressure computed from the closed form (40) independently
    for nu in np.linspace(0.2, 0.45, 51):      # ratios from 0.79 to 0.14, spaced ~0.005 near 0.25
        st = shear(nu=nu, G=0.0)
        cf = g.closed_form(st)
        ratio = st.rho * st.T / cf.P[0, 0]
        assert ratio == pytest.approx(_ratio(nu, 0.8), rel=1e-12)
        assert ("dilute" in codes(V.check_state(st))) == (ratio > 0.25)
    assert "dilute" in codes(V.check_state(shear(nu=0.3, G=0.0)))
    assert "dilute" not in codes(V.check_state(shear(nu=0.4, G=0.0)))


def test_dilute_only_for_collisional_closures():
    for c in ("closed", "mc", "lun-collisional"):
        recs = V.check_fields(0.1, 1.0, 0.8, closure=c)
        assert "dilute" in codes(recs)
        assert "closure = lun in granmc couette" in [r for r in recs if r.code == "dilute"][0].message
    assert "dilute" not in codes(V.check_fields(0.1, 1.0, 0.8, closure="lun"))
    assert "dilute" not in codes(V.check_fields(0.1, 1.0, 0.8, closure="lun-mfix"))



def test_a_collisional_closure_at_nu_zero_is_dilute_without_a_crash(capsys):
    """At nu = 0 the streaming-to-collisional ratio is infinite: the dilute record
    says so (the largest of a profile found without comparing inf - inf)."""
    from granmc.cli import main
    recs = V.check_fields(np.array([0.0, 0.1]), np.ones(2), 0.8, closure="closed", z=np.array([0.0, 1.0]))
    rec = [r for r in recs if r.code == "dilute"][0]
    assert "is inf of" in rec.message and rec.where == {"z": 0.0}
    for c in ("closed", "mc", "lun-collisional"):
        assert main(["coefficients", "--closure", c, "--nu", "0", "--e", "0.9"]) == 0
        assert "internal error" not in capsys.readouterr().err


# ------------------------------------------------------------- strong gradient
def test_strong_gradient_simple_shear():
    assert "strong-gradient" in codes(V.check_state(shear(G=0.33)))
    assert "strong-gradient" not in codes(V.check_state(shear(G=0.31)))
    # scales with sqrt(T) and sigma
    assert "strong-gradient" not in codes(V.check_state(shear(G=0.33, T=4.0)))
    assert "strong-gradient" in codes(V.check_state(shear(G=0.33 / 2, T=1.0, sigma=2.0)))


def test_strong_gradient_general_gradient_uses_smallest_threshold():
    L = np.eye(3) / np.sqrt(3)
    assert "strong-gradient" in codes(V.check_state(g.FlowState(nu=0.5, e=0.8, grad_u=0.14 * L)))
    assert "strong-gradient" not in codes(V.check_state(g.FlowState(nu=0.5, e=0.8, grad_u=0.13 * L)))


def test_strong_gradient_q_coupling_only_when_q_is_an_output():
    st = shear(G=0.04).replace(grad_T=[0, 0, 0.1])
    assert "strong-gradient" in codes(V.check_state(st))
    assert "strong-gradient" not in codes(V.check_state(st, outputs=["P_xz", "gamma"]))
    assert "strong-gradient" not in codes(V.check_state(shear(G=0.03).replace(grad_T=[0, 0, 0.1])))


def test_strong_gradient_grad_T_alone():
    assert "strong-gradient" not in codes(V.check_fields(0.5, 1.0, 0.8, grad_T=1.9))
    assert "strong-gradient" in codes(V.check_fields(0.5, 1.0, 0.8, grad_T=2.0))


def test_no_strong_gradient_for_the_exact_f2():
    assert "strong-gradient" not in codes(V.check_state(shear(G=0.5), f2="exact"))


# ------------------------------------------------------------- the thresholds, measured independently
def _dep(st):
    """Departure of the closed forms (40)-(42), i.e. of (38), from the quadrature of (37)
    (benchmarks/validity_thresholds.py measures the same against the (38) quadrature)."""
    ex, cf = reference(st, f2="exact"), g.closed_form(st)
    rel = [abs(a - b) / abs(a) for a, b in zip((*np.diag(ex.P), ex.gamma), (*np.diag(cf.P), cf.gamma))]
    dq = float(np.linalg.norm(ex.q - cf.q) / np.linalg.norm(ex.q)) if np.any(ex.q) else 0.0
    return max(rel), dq


@pytest.mark.slow
@pytest.mark.parametrize("L,limit", [(np.array([[0, 0, 1.0], [0, 0, 0], [0, 0, 0]]), V.STRONG_SHEAR),
                                     (np.eye(3) / np.sqrt(3), V.STRONG_GENERAL)])
def test_thresholds_are_the_one_percent_points(L, limit):
    lo, _ = _dep(g.FlowState(nu=0.3, e=0.8, grad_u=0.97 * limit * L))
    hi, _ = _dep(g.FlowState(nu=0.3, e=0.8, grad_u=1.03 * limit * L))
    assert lo < 0.0101 and hi > 0.0099 and lo < hi


@pytest.mark.slow
def test_q_threshold_independent_of_grad_T():
    for tau in (0.05, 0.5, 1.5):
        _, lo = _dep(shear(nu=0.3, G=0.97 * V.STRONG_SHEAR_Q).replace(grad_T=[0, 0, tau]))
        _, hi = _dep(shear(nu=0.3, G=1.03 * V.STRONG_SHEAR_Q).replace(grad_T=[0, 0, tau]))
        assert lo < 0.01 < hi
    _, d = _dep(g.FlowState(nu=0.3, e=0.8, grad_T=[0, 0, 1.9]))   # grad T alone: no departure
    assert d < 1e-12


# ------------------------------------------------------------- profiles
def test_profile_reports_the_worst_z():
    z = np.linspace(-5, 5, 101)
    nu = 0.5 + 0.1 * np.exp(-(z - 3.0) ** 2)     # peak 0.6 at z = 3: below 0.64
    T = np.ones_like(z)
    u = 0.1 * z
    assert V.check_profile(z, u, T, nu, e=0.9) == []
    nu2 = 0.5 + 0.2 * np.exp(-(z - 3.0) ** 2)    # 0.7 at z = 3
    d = [r for r in V.check_profile(z, u, T, nu2, e=0.8) if r.code == "dense"][0]
    assert d.where == {"z": pytest.approx(3.0)} and d.value == pytest.approx(0.7)
    T3 = 1.0 - 0.9 * np.exp(-(z + 2.0) ** 2)     # cold spot at z = -2: largest |du/dz| / sqrt(T)
    s = [r for r in V.check_profile(z, 3.5 * u, T3, nu, e=0.8) if r.code == "strong-gradient"][0]
    assert s.where["z"] == pytest.approx(-2.0, abs=0.15)
    nu4 = np.where(z < -4, 0.1, 0.5)             # dilute only near the bottom wall
    w = [r for r in V.check_profile(z, u, T, nu4, e=0.8) if r.code == "dilute"][0]
    assert w.where["z"] < -4
    assert "dilute" not in codes(V.check_profile(z, u, T, nu4, e=0.8, closure="lun"))


def test_worst_point_of_a_symmetric_profile_is_the_first():
    """Mirror points that differ only by rounding are a tie: the first (lowest z)
    is reported, whichever is larger in the last bit, so the report does not
    flip between machines; a real difference (1e-9) still wins."""
    z = np.array([-5.0, 0.0, 5.0])
    for bump in (0.0, 4e-16, -4e-16):
        v = np.array([1.03, 0.2, 1.03 * (1 + bump)])
        assert V._worst(v, z) == (pytest.approx(1.03), {"z": -5.0})
    assert V._worst(np.array([1.03, 0.2, 1.03 * (1 + 1e-9)]), z)[1] == {"z": 5.0}
    assert V._worst(np.array([np.nan, 0.5, 0.5]), z)[1] == {"z": 0.0}


def test_shear_result_profile_check():
    res = g.solve_couette(g.make_closure("closed", 0.9), L=20, U=1, Q=0.002, N=1)
    recs = V.check_profile(res.z, res.u, res.T, res.nu, e=0.9, closure="closed")
    d = [r for r in recs if r.code == "dense"][0]
    # a symmetric profile: its two mirror maxima differ by rounding only (by an ulp or not,
    # depending on the BLAS kernel), and the first of those within 1e-12 is the one reported
    i = int(np.flatnonzero(res.nu >= res.nu.max() * (1 - 1e-12))[0])
    assert d.value == res.nu[i] == pytest.approx(res.nu.max(), rel=1e-12)
    assert d.where["z"] == res.z[i] == res.z[0]


# ------------------------------------------------------------- through granmc run (every code, incl. the estimator's)
def _run(tmp_path, capsys, text):
    from granmc.cli import main
    p = tmp_path / "s.toml"
    p.write_text(text)
    rc = main(["run", str(p), "--json"])
    out, _ = capsys.readouterr()
    return rc, json.loads(out)


def test_run_reports_estimator_codes(tmp_path, capsys):
    rc, d = _run(tmp_path, capsys, 'kind = "state"\nnu = 0.5\ngrad_T = [0, 0, 1.5]\n[accuracy]\nsamples = 40000')
    assert "negative-weight" in [w["code"] for w in d["warnings"]]
    rc, d = _run(tmp_path, capsys, 'kind = "state"\nnu = 0.5\n[accuracy]\nrtol = 1e-5\n'
                                   'max_samples = 40000\nsampler = "tilted"')
    assert "not-converged" in [w["code"] for w in d["warnings"]]
    rc, d = _run(tmp_path, capsys, 'kind = "state"\nnu = 0.5\ne = 0.9\n[accuracy]\nsamples = 40000')
    assert d["warnings"] == []
    for w in _run(tmp_path, capsys, 'kind = "state"\nnu = 0.7\n[accuracy]\nsamples = 40000')[1]["warnings"]:
        assert {"code", "message", "value", "limit"} <= set(w)


def test_run_couette_reports_worst_z(tmp_path, capsys):
    rc, d = _run(tmp_path, capsys, 'kind = "couette"\ne = 0.9\nL = 20\nU = 3\nN = 1\ngravity = 0.001\n'
                                   'Q_bottom = 0.001\nQ_top = 0.002\ndensity = "full"')
    dense = [w for w in d["warnings"] if w["code"] == "dense"][0]
    i = int(np.argmax(d["nu"]))
    assert dense["where"]["z"] == d["z"][i] and dense["value"] == d["nu"][i]


# ------------------------------------------------------------- every result carries the report
def test_every_result_carries_the_report(capsys):
    from granmc.cli import main
    from granmc.integrals.estimator import estimate
    r = estimate(shear(nu=0.3, G=0.1), samples=1 << 15, seed=1)
    assert "dilute" in codes(r.warnings) and "dilute" in [w["code"] for w in r.to_dict()["warnings"]]
    assert codes(estimate(shear(nu=0.5, e=0.9, G=0.1), samples=1 << 15, seed=1).warnings) == []
    res = g.solve_couette(g.make_closure("closed", 0.9), L=20, U=1, Q=0.002, N=1, points=51)
    assert "dense" in codes(res.warnings)
    assert main(["coefficients", "--closure", "closed", "--nu", "0.1", "--e", "0.9", "--json"]) == 0
    d = json.loads(capsys.readouterr()[0])
    assert "dilute" in [w["code"] for w in d["warnings"]]
    assert main(["coefficients", "--closure", "lun", "--nu", "0.1", "--e", "0.9", "--json"]) == 0
    assert [w["code"] for w in json.loads(capsys.readouterr()[0])["warnings"]] == []


def test_shear_result_keeps_closure_records_and_the_report():
    from granmc.flow.mc_closure import MCClosure
    with pytest.warns(g.ConvergenceWarning):
        m = MCClosure.from_estimator(0.9, 1.0, rtol=1e-7, max_samples=2 ** 14, allow_unconverged=True)
    res = g.solve_couette(m, L=20, U=1, Q=0.002, N=1, points=31, propagate=False)
    assert "not-converged" in codes(res.warnings) and "dense" in codes(res.warnings)


# ------------------------------------------------------------- rarefied
def test_mean_free_path_is_the_kinetic_one():
    """l = mean speed / collision frequency, with the collision frequency of
    hard spheres at contact density n g0: 4 sqrt(pi) n sigma^2 g0 T^(1/2)
    (the gamma-free rate of the seed's collision integrals at e = 1), the
    mean speed (8T/pi)^(1/2); g0 -> 1 gives the dilute-gas 1/(sqrt 2 pi n sigma^2)."""
    from granmc.theory.g0 import get_g0
    for nu, T in ((1e-4, 3.0), (0.05, 0.01), (0.3, 1.0)):
        n = 6 * nu / np.pi
        g0 = float(get_g0("carnahan-starling")(np.array([nu]))[0])
        rate = 4 * np.sqrt(np.pi) * n * g0 * np.sqrt(T)
        assert float(V.mean_free_path(nu, "carnahan-starling")) == pytest.approx(
            np.sqrt(8 * T / np.pi) / rate, rel=1e-13)
    assert float(V.mean_free_path(1e-9)) == pytest.approx(1 / (np.sqrt(2) * np.pi * 6e-9 / np.pi),
                                                           rel=1e-8)


def test_rarefied_trips_when_the_mean_free_path_exceeds_the_gap():
    z = np.linspace(-10, 10, 21)
    u, T = np.zeros(21), np.ones(21)
    lam = float(V.mean_free_path(3.6e-4))              # ~330 diameters
    recs = V.check_profile(z, u, T, np.full(21, 3.6e-4), e=0.9, closure="lun")
    (r,) = [x for x in recs if x.code == "rarefied"]
    assert r.value == pytest.approx(lam / 20, rel=1e-12) and r.limit == V.RAREFIED_KN == 1.0
    nu_edge = 0.3 * np.ones(21)
    nu_edge[0] = 3.6e-4                                  # the worst point is named
    (r,) = [x for x in V.check_profile(z, u, T, nu_edge, e=0.9, closure="lun") if x.code == "rarefied"]
    assert r.where == {"z": -10.0}
    assert "rarefied" not in codes(V.check_profile(z, u, T, np.full(21, 0.05), e=0.9, closure="lun"))
    assert "rarefied" in V.VALIDITY_CODES


# ------------------------------------------------------------- inelastic
def test_inelastic_below_the_measured_threshold():
    # the threshold is the error budget's: Lun's T off the Enskog DSMC by 10 % near e = 0.85
    assert V.INELASTIC_E == 0.85
    for e, flagged in ((0.0, True), (0.5, True), (0.8499, True), (0.85, False), (0.95, False)):
        recs = [r for r in V.check_state(shear(nu=0.5, e=e)) if r.code == "inelastic"]
        assert bool(recs) == flagged
        if flagged:
            assert recs[0].value == e and recs[0].limit == 0.85 and "docs/dsmc.md" in recs[0].message
