"""Closure objects: shared structure, JS83 values, Lun (1984) collisional parts, MC closure."""
import math

import numpy as np
import pytest

from granmc.flow.closures import ClosedFormClosure, RHO_P, make_closure, nu_from_phi, phi
from granmc.flow.lun import LunCollisionalClosure
from granmc.flow.mc_closure import MCClosure
from granmc.theory.closed_forms import transport_coefficients
from granmc.theory.g0 import g0
from granmc.flow.couette_plates import solve_couette
from granmc.theory.g0 import G0_MODELS
from granmc.theory.g0 import get_g0


def test_structure_closed_form_and_values():
    c = ClosedFormClosure(0.9, 1.0)
    sc = c.scaling()
    # p = 2(1+e) rho_p nu^2 g0 T ; kappa = 2 rho_p nu^2 g0 (1+e) (T/pi)^{1/2}
    assert sc.a_p == pytest.approx(2 * 1.9)
    assert sc.a_k == pytest.approx(2 * 1.9 / math.sqrt(math.pi))
    assert sc.a_mu == pytest.approx(sc.a_k * 3 / 5)
    assert sc.a_g == pytest.approx(6 * 0.1 * sc.a_k)
    # generic lambda of the solver equals (61)
    assert sc.k_hat * sc.mu_hat == pytest.approx((2 + 1.0) / (5 * math.pi))
    assert sc.g_hat / (2 * sc.k_hat) == pytest.approx(3 * 0.1)
    nu, T = 0.37, 0.42
    tc = transport_coefficients(nu, 0.9, 1.0, T)
    assert c.pressure(nu, T) == pytest.approx(tc.pressure)
    assert c.dissipation(np.array([nu]), np.array([T]))[0] == pytest.approx(tc.dissipation)


def test_scaling_is_none_for_the_full_lun_closure():
    assert make_closure("lun", 0.9).scaling() is None
    assert make_closure("lun-collisional", 0.9).scaling() is not None


def test_lun_shares_pressure_and_dissipation():
    for e in (0.5, 0.8, 0.9, 1.0):
        js0 = ClosedFormClosure(e, 0.0).scaling()
        lun = LunCollisionalClosure(e).scaling()
        assert lun.a_p == pytest.approx(js0.a_p, rel=1e-14)
        assert lun.a_g == pytest.approx(js0.a_g, rel=1e-14, abs=1e-300)
        eta = (1 + e) / 2
        # mu, kappa = JS83 (alpha = 0) + an extra term from the Chapman-Enskog solution
        assert lun.a_mu - js0.a_mu == pytest.approx(
            math.sqrt(math.pi) * 2 * eta * (3 * eta - 2) / (15 * (2 - eta)), abs=1e-14)
        assert lun.a_k - js0.a_k == pytest.approx(
            9 * math.sqrt(math.pi) * eta ** 2 * (4 * eta - 3) / (41 - 33 * eta), abs=1e-14)


def test_lun_vs_mfix_full_expression_dense_limit():
    """The MFIX LUN_1984 viscosity/conductivity divided by Phi -> our constants as nu g0 -> inf."""
    e = 0.9
    eta = (1 + e) / 2
    lun = LunCollisionalClosure(e).scaling()
    nu = 0.6
    g = 1e6  # formal dense limit of the (nu g0) expansion
    mu_star = 5 * math.sqrt(math.pi) * RHO_P / 96
    mu_b = 256 * mu_star * nu * nu * g / (5 * math.pi)
    mu = mu_star / (eta * (2 - eta) * g) * (1 + 1.6 * eta * nu * g) * (
        1 + 1.6 * eta * (3 * eta - 2) * nu * g) + 0.6 * mu_b * eta
    kth = 75 * RHO_P * math.sqrt(math.pi) / (48 * eta * (41 - 33 * eta))
    k = kth / g * ((1 + 2.4 * eta * nu * g) * (1 + 2.4 * eta ** 2 * (4 * eta - 3) * nu * g)
                   + 64 / (25 * math.pi) * (41 - 33 * eta) * (eta * nu * g) ** 2)
    assert mu / (RHO_P * nu * nu * g) == pytest.approx(lun.a_mu, rel=1e-5)
    assert k / (RHO_P * nu * nu * g) == pytest.approx(lun.a_k, rel=1e-5)


def test_nu_from_phi_roundtrip():
    nu = np.array([1e-4, 0.1, 0.3, 0.5, 0.64, 0.9])
    assert np.allclose(nu_from_phi(phi(nu)), nu, rtol=1e-13)
    assert phi(0.3) == pytest.approx(RHO_P * 0.09 * g0(0.3))
    with pytest.raises(ValueError):
        nu_from_phi(-1.0)


def test_make_closure_and_validation():
    assert make_closure("closed", 0.9, 1).name == "closed"
    assert make_closure("lun", 0.9).name == "lun"
    assert make_closure("lun-mfix", 0.9).name == "lun-mfix"
    assert make_closure("lun-collisional", 0.9).name == "lun-collisional"
    with pytest.raises(ValueError, match="alpha"):
        make_closure("lun", 0.9, 1.0)
    with pytest.raises(ValueError, match="mfix_alpha"):
        make_closure("lun", 0.9, mfix_alpha=1.6)
    with pytest.raises(ValueError, match="closure"):
        make_closure("bogus", 0.9)
    with pytest.raises(ValueError, match="e must be"):
        ClosedFormClosure(1.2, 1.0)
    with pytest.raises(ValueError, match="alpha"):
        ClosedFormClosure(0.9, -1.0)
    with pytest.raises(ValueError, match="a_mu"):
        MCClosure(0.9, 1.0, a_p=1, a_mu=-1, a_k=1, a_g=1)


def test_mc_closure_error_propagation_synthetic():
    """Propagation by re-solving: a fake MC closure equal to the closed form with known stderr."""
    sc = ClosedFormClosure(0.9, 1.0).scaling()
    se = dict(a_p=0.01 * sc.a_p, a_mu=0.01 * sc.a_mu, a_k=0.01 * sc.a_k, a_g=0.01 * sc.a_g)
    m = MCClosure(0.9, 1.0, a_p=sc.a_p, a_mu=sc.a_mu, a_k=sc.a_k, a_g=sc.a_g, stderr=se)
    r = solve_couette(m, L=20, U=1, Q=0.002, N=1, points=101)
    # linearised analytic propagation from (66): x^2 - q x - mu_hat g_hat = 0
    q = 0.002
    x = r.S_over_N
    c = sc.mu_hat * sc.g_hat
    dx_dc = 1 / (2 * x - q)
    # c = a_mu a_g / a_p^2 -> relative errors 1%, 1%, 2% (a_p squared) in quadrature
    sd = dx_dc * c * math.sqrt(0.01 ** 2 + 0.01 ** 2 + (2 * 0.01) ** 2)
    assert r.stderr["S_over_N"] == pytest.approx(sd, rel=0.02)
    assert r.stderr["T"].shape == r.T.shape and np.all(r.stderr["T"] > 0)


def test_mc_closure_vs_closed_form():
    m = MCClosure.from_estimator(0.9, 1.0, rtol=5e-3, seed=3)
    cf = ClosedFormClosure(0.9, 1.0).scaling()
    for k in ("a_p", "a_mu", "a_k", "a_g"):
        assert abs(m.a[k] - getattr(cf, k)) < 4 * m.stderr[k] + 1e-12, k
    rm = solve_couette(m, L=20, U=1, Q=0.002, N=1, points=101)
    rc = solve_couette(ClosedFormClosure(0.9, 1.0), L=20, U=1, Q=0.002, N=1, points=101)
    se = rm.stderr["S_over_N"]
    assert 0 < se < 0.01 * rc.S_over_N
    assert abs(rm.S_over_N - rc.S_over_N) < 4 * se
    assert np.all(np.abs(rm.T - rc.T) < 4 * rm.stderr["T"] + 1e-12)


def test_cli_mc_closure_reports_stderr(capsys):
    import json
    from granmc import cli
    rc = cli.main(["couette", "--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1",
                   "--points", "51", "--closure", "mc", "--mc-rtol", "0.01", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["S_over_N_stderr"] > 0


# ------------------------------------------------------------------ the g0 model reaches the closures
# Two routes: the closure's coefficients against the closed forms evaluated
# directly with the same g0 model, and the MC closure's estimator runs, which
# must carry the model into their FlowState.
@pytest.mark.parametrize("name", list(G0_MODELS))
def test_closed_closure_matches_closed_forms_for_every_g0(name):
    g0 = get_g0(name)
    c = ClosedFormClosure(0.8, 1.3, g0=g0)
    for nu in (0.05, 0.3, 0.55 * min(g0.nu_max, 0.64) / 0.64):
        for T in (0.2, 1.0, 3.0):
            tc = transport_coefficients(nu, 0.8, 1.3, T, g0=g0)
            np.testing.assert_allclose(c.pressure(nu, T), tc.pressure, rtol=1e-12)
            np.testing.assert_allclose(c.shear_viscosity(nu, T), tc.shear_viscosity, rtol=1e-12)
            np.testing.assert_allclose(c.conductivity(nu, T), tc.conductivity, rtol=1e-12)
            np.testing.assert_allclose(c.dissipation(nu, T), tc.dissipation, rtol=1e-12)


def test_closed_closure_with_low_lun_savage_packing():
    # probes must stay below a small nu_max instead of failing
    g0 = get_g0("lun-savage", 0.4)
    c = ClosedFormClosure(0.9, g0=g0)
    tc = transport_coefficients(0.3, 0.9, 1.0, 1.0, g0=g0)
    np.testing.assert_allclose(c.pressure(0.3, 1.0), tc.pressure, rtol=1e-12)


def test_mc_closure_runs_with_the_g0_model(monkeypatch):
    import granmc.integrals.estimator as est
    seen = []
    real = est.estimate

    def spy(state, **kw):
        seen.append(state.g0)
        return real(state, **kw)
    monkeypatch.setattr(est, "estimate", spy)
    c = MCClosure.from_estimator(0.8, 1.0, samples=20000, seed=3, g0="torquato")
    assert seen and all(g == get_g0("torquato") for g in seen)
    assert c.g0 == get_g0("torquato")


def _transport_closures():
    from granmc.flow.lun import LunClosure
    yield from (make_closure(n, 0.9) for n in ("lun", "lun-mfix", "closed", "garzo-dufty", "lun-collisional"))
    yield make_closure("lun", 0.9, g0="lun-savage")
    yield MCClosure(0.9, 1.0, a_p=1.1, a_mu=0.3, a_k=1.2, a_g=0.9)

    class ScaledMu(ClosedFormClosure):           # a subclass that computes one coefficient its own way
        def shear_viscosity(self, nu, T):
            return 2.0 * super().shear_viscosity(nu, T)
    yield ScaledMu(0.9, 1.0)

    class ScaledP(LunClosure):
        def pressure(self, nu, T):
            return 3.0 * super().pressure(nu, T)
    yield ScaledP(0.9)


@pytest.mark.parametrize("cl", list(_transport_closures()), ids=lambda c: type(c).__name__ + "-" + c.name)
def test_transport_is_each_coefficients_own_value(cl):
    """``Closure.transport``, the solvers' one call for p, mu, kappa, gamma (and the
    bulk viscosity), gives each coefficient's own method's value bit for bit, for
    every closure and for subclasses that override one coefficient."""
    nu, T = np.linspace(0.01, 0.55, 9), np.linspace(0.05, 3.0, 9)
    own = (cl.pressure(nu, T), cl.shear_viscosity(nu, T), cl.conductivity(nu, T), cl.dissipation(nu, T),
           cl.bulk_viscosity(nu, T))
    got = cl.transport(nu, T, bulk=True)
    for a, b in zip(own, got):
        assert (a is None and b is None) or np.array_equal(a, b)
    assert cl.transport(nu, T)[4] is None
