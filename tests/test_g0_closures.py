"""The g0 model reaches the flow layer's closures (issue 8 section 1).

Two routes: the closure's coefficients against the closed forms evaluated
directly with the same g0 model, and the MC closure's estimator runs, which
must carry the model into their FlowState."""
import numpy as np
import pytest

from granmc.flow.closures import ClosedFormClosure, MCClosure
from granmc.theory.closed_forms import transport_coefficients
from granmc.theory.g0 import G0_MODELS, get_g0


@pytest.mark.parametrize("name", list(G0_MODELS))
def test_closed_closure_matches_closed_forms_for_every_g0(name):
    g0 = get_g0(name)
    c = ClosedFormClosure(0.8, 1.3, g0=g0)
    for nu in (0.05, 0.3, 0.55 * g0.nu_max / 0.64):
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
