"""Every g0 model, checked by an independent evaluation and
threaded through FlowState -> f2 scale factors -> every sampler, the closed
forms, the quadrature, the estimator and its inputs."""
import math

import mpmath as mp
import numpy as np
import pytest

import granmc as g
from granmc.theory.closed_forms import kappa, transport_coefficients
from granmc.theory.f2 import pair_model
from granmc.theory.g0 import get_g0

mp.mp.dps = 40

MODELS = [("carnahan-starling", None), ("lun-savage", None), ("lun-savage", 0.58),
          ("torquato", None), ("ma-ahmadi", None)]
IDS = [f"{n}-{m}" for n, m in MODELS]


def _mp_g0(name, nu, nu_max=None):
    """Independent transcriptions (of the published forms; CS in its printed series form (10))."""
    nu = mp.mpf(nu)
    if name == "carnahan-starling":
        return 1 / (1 - nu) + 3 * nu / (2 * (1 - nu) ** 2) + nu**2 / (2 * (1 - nu) ** 3)
    if name == "lun-savage":
        nm = mp.mpf(0.64 if nu_max is None else nu_max)
        return (1 - nu / nm) ** (-mp.mpf(5) / 2 * nm)
    if name == "torquato":
        nf, nc = mp.mpf("0.49"), mp.mpf("0.64")
        cs = lambda x: (1 - x / 2) / (1 - x) ** 3
        return cs(nu) if nu <= nf else cs(nf) * (nc - nf) / (nc - nu)
    if name == "ma-ahmadi":
        nm = mp.mpf("0.64356")
        num = 1 + mp.mpf("2.5") * nu + mp.mpf("4.5904") * nu**2 + mp.mpf("4.515439") * nu**3
        return num / (1 - (nu / nm) ** 3) ** mp.mpf("0.67802")
    raise KeyError(name)


def _grid(model):
    top = model.nu_max
    return [1e-6, 0.05, 0.2, 0.35, 0.48, 0.5, 0.55, 0.6 * top + 0.4 * min(top, 0.999) * 0.99,
            top * (1 - 1e-3)]


@pytest.mark.parametrize("name, nu_max", MODELS, ids=IDS)
def test_value_and_derivative_against_mpmath(name, nu_max):
    model = get_g0(name, nu_max)
    for nu in _grid(model):
        ref = _mp_g0(name, nu, nu_max)
        assert model(nu) == pytest.approx(float(ref), rel=1e-13), nu
        assert model.nu2g0(nu) == pytest.approx(float(mp.mpf(nu) ** 2 * ref), rel=1e-13)
        if name == "torquato" and abs(nu - 0.49) < 0.02:
            continue                        # the derivative jumps at nu_f (checked below)
        d = mp.diff(lambda x: _mp_g0(name, x, nu_max), mp.mpf(nu))
        assert model.derivative(nu) == pytest.approx(float(d), rel=1e-11), nu
        d2 = mp.diff(lambda x: x * x * _mp_g0(name, x, nu_max), mp.mpf(nu))
        assert model.dnu2g0(nu) == pytest.approx(float(d2), rel=1e-11), nu


@pytest.mark.parametrize("name, nu_max", MODELS, ids=IDS)
def test_second_virial_limit(name, nu_max):
    """Every model has g0 = 1 + (5/2) nu + O(nu^2) (hard-sphere second virial
    coefficient): an independent physical check of the transcriptions."""
    model = get_g0(name, nu_max)
    assert model(0.0) == 1.0
    assert model.derivative(0.0) == pytest.approx(2.5, rel=1e-12)


def test_torquato_continuity_and_kink_at_0_49():
    t = get_g0("torquato")
    cs = get_g0("carnahan-starling")
    nf = 0.49
    left, right = t(nf * (1 - 1e-12)), t(nf * (1 + 1e-12))
    assert left == pytest.approx(right, rel=1e-10) and t(nf) == pytest.approx(cs(nf), rel=1e-15)
    assert t.derivative(0.4899) == pytest.approx(cs.derivative(0.4899), rel=1e-14)
    gf = cs(nf)
    assert t.derivative(0.4901) == pytest.approx(gf * 0.15 / (0.64 - 0.4901) ** 2, rel=1e-13)
    assert t(0.6) == pytest.approx(gf * 0.15 / 0.04, rel=1e-14)


@pytest.mark.parametrize("name, nu_max", MODELS, ids=IDS)
def test_inverse_round_trips(name, nu_max):
    model = get_g0(name, nu_max)
    nus = np.array([1e-8, 1e-4, 0.01, 0.1, 0.3, 0.49, 0.491, 0.55, model.nu_max * 0.999,
                    model.nu_max * (1 - 1e-7)])
    nus = nus[nus < model.nu_max]
    back = model.nu_from_nu2g0(model.nu2g0(nus))
    np.testing.assert_allclose(back, nus, rtol=1e-14, atol=0)
    for nu in nus[[1, 4, -1]]:
        assert model.nu_from_nu2g0(model.nu2g0(float(nu))) == pytest.approx(float(nu), rel=1e-14)


# ----------------------------------------------------------------- threading
@pytest.mark.parametrize("name, nu_max", MODELS, ids=IDS)
def test_state_carries_g0_and_validates(name, nu_max):
    st = g.FlowState(0.4, 0.8, g0=name, nu_max=nu_max)
    assert st.g0 == get_g0(name, nu_max) and st.replace(T=2.0).g0 == st.g0
    assert st.as_dict()["g0"] == name and st.as_dict()["nu_max"] == st.g0.nu_max
    if st.g0.nu_max < 1:
        with pytest.raises(g.InputError, match=f"for g0 model '{name}'"):
            g.FlowState(st.g0.nu_max, 0.8, g0=name, nu_max=nu_max)
    assert g.FlowState(0.4, 0.8, g0=st.g0) == st


def test_state_g0_bad_input():
    with pytest.raises(g.InputError, match="g0 must be one of"):
        g.FlowState(0.3, 0.8, g0="percus-yevick")
    with pytest.raises(g.InputError, match="nu_max applies only to g0 'lun-savage'"):
        g.FlowState(0.3, 0.8, nu_max=0.6)
    with pytest.raises(g.InputError, match="nu_max"):
        g.FlowState(0.3, 0.8, g0="lun-savage", nu_max=0.0)


@pytest.mark.parametrize("name, nu_max", MODELS, ids=IDS)
def test_scale_factors_closed_forms_and_quadrature_use_the_model(name, nu_max):
    nu = 0.45
    model = get_g0(name, nu_max)
    base = dict(nu=nu, e=0.7, alpha=1.2, T=1.7, grad_u=[[0.05, 0, 0.2], [0, -0.02, 0], [0.1, 0, 0.01]],
                grad_T=[0.02, 0, -0.1])
    cs, st = g.FlowState(**base), g.FlowState(**base, g0=name, nu_max=nu_max)
    ratio = model(nu) / g.g0(nu)
    pm, pcs = pair_model(st), pair_model(cs)
    for attr in ("scale_P", "scale_q", "scale_gamma"):
        assert getattr(pm, attr) == pytest.approx(ratio * getattr(pcs, attr), rel=1e-14)
    assert pair_model(st, "exact").scale_P == pm.scale_P
    cf, cfcs = g.closed_form(st), g.closed_form(cs)
    np.testing.assert_allclose(cf.flat(), ratio * cfcs.flat(), rtol=1e-13)
    # transport coefficients and kappa with g0=, against the definition below (40)
    rho = 6 * nu / math.pi
    k_def = 2 * rho * nu * model(nu) * (1 + 0.7) * math.sqrt(1.7 / math.pi)
    assert kappa(nu, 0.7, 1.7, g0=model) == pytest.approx(k_def, rel=1e-14)
    tc = transport_coefficients(nu, 0.7, 1.2, 1.7, g0=model)
    assert tc.pressure == pytest.approx(2 * (1 + 0.7) * rho * nu * model(nu) * 1.7, rel=1e-13)
    assert tc.conductivity == pytest.approx(k_def, rel=1e-14)
    # the quadrature (independent coding of the integrals) with the same model
    ref = g.reference(st)
    np.testing.assert_allclose(ref.flat(), cf.flat(), rtol=1e-12, atol=1e-13 * np.abs(cf.flat()).max())
    assert ref.inputs["g0"] == name


@pytest.mark.slow
@pytest.mark.parametrize("name, nu_max", MODELS, ids=IDS)
@pytest.mark.parametrize("sampler", ["plain", "tilted", "linear-response", "rqmc"])
def test_mc_against_closed_forms_for_every_g0(name, nu_max, sampler):
    st = g.FlowState(nu=0.5, e=0.75, alpha=1.0, T=1.3, grad_u=[[0, 0, 0.25], [0, 0, 0], [0, 0, 0]],
                     grad_T=[0, 0, 0.1], g0=name, nu_max=nu_max)
    r = g.estimate(st, samples=200_000, seed=17, sampler=sampler)
    v, se, cf = r.flat()
    nz = se > 0
    assert np.all(np.abs(v - cf)[nz] <= 4.5 * se[nz]), (v - cf) / np.where(nz, se, 1)
    assert r.inputs["g0"] == name and r.to_dict()["inputs"]["nu_max"] == st.g0.nu_max
    # the model matters at nu = 0.5: the result is not the Carnahan-Starling one
    if name != "carnahan-starling" and sampler == "rqmc":
        cs = g.closed_form(st.replace(g0="carnahan-starling"))
        assert abs(cs.P[2, 2] - cf[2]) > 10 * se[2]


@pytest.mark.slow
def test_exact_f2_uses_the_model():
    st = g.FlowState(nu=0.5, e=0.75, T=1.0, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]],
                     grad_nu=[0, 0, 0.1], g0="ma-ahmadi")
    cs = st.replace(g0="carnahan-starling")
    a = g.estimate(st, samples=50_000, seed=4, f2="exact")
    b = g.estimate(cs, samples=50_000, seed=4, f2="exact")
    ratio = st.g0(0.5) / g.g0(0.5)
    np.testing.assert_allclose(a.flat()[0], ratio * b.flat()[0], rtol=1e-13)
    ra, rb = g.reference(st, f2="exact"), g.reference(cs, f2="exact")
    np.testing.assert_allclose(ra.flat(), ratio * rb.flat(), rtol=1e-12, atol=1e-15)
