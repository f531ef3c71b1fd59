"""Property tests (hypothesis) of the g0 models as a FlowState carries them.

For every model and any nu: the state is accepted iff 0 < nu < nu_max; the
closed forms, the quadrature and the estimator scale with the model's g0
exactly as (40)-(42) say (every collisional term is proportional to g0), with
g0 transcribed here independently from the formulas of the literature.
"""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from conftest import prop_settings

from granmc.theory.inputs import DENSEST_PACKING
import granmc as g
from granmc.errors import InputError

pytestmark = [pytest.mark.property,
              pytest.mark.filterwarnings("ignore::granmc.errors.NegativeWeightWarning")]


def _cs(nu):
    return (1 - nu / 2) / (1 - nu) ** 3


def _g0(name, nu, nu_max):
    """Independent transcription (Carnahan & Starling 1969; Lun & Savage 1986;
    Torquato 1995; Ma & Ahmadi 1986)."""
    if name == "carnahan-starling":
        return _cs(nu)
    if name == "lun-savage":
        return (1 - nu / nu_max) ** (-2.5 * nu_max)
    if name == "torquato":
        nf, nc = 0.49, 0.64
        return _cs(nu) if nu <= nf else _cs(nf) * (nc - nf) / (nc - nu)
    if name == "ma-ahmadi":
        return (1 + 2.5 * nu + 4.5904 * nu ** 2 + 4.515439 * nu ** 3) / (1 - (nu / 0.64356) ** 3) ** 0.67802
    raise AssertionError(name)


NU_MAX = {"carnahan-starling": 1.0, "lun-savage": 0.64, "torquato": 0.64, "ma-ahmadi": 0.64356}
models = st.sampled_from(sorted(NU_MAX))


@pytest.mark.slow
@prop_settings(200)
@given(name=models, nu=st.one_of(st.floats(-0.1, 1.1), st.sampled_from([0.49, 0.64, 0.64356, 0.6399])),
       lun_max=st.one_of(st.none(), st.floats(0.3, 0.74)))
def test_state_g0_range_and_closed_forms(name, nu, lun_max):
    nu_max = lun_max if name == "lun-savage" else None
    model_top = (lun_max or 0.64) if name == "lun-savage" else NU_MAX[name]
    top = min(model_top, DENSEST_PACKING)        # no state is denser than the densest packing
    try:
        s = g.FlowState(nu=nu, e=0.7, alpha=1.0, T=1.3, g0=name, nu_max=nu_max,
                        grad_u=[[0, 0, 0.1], [0, 0, 0], [0, 0, 0]], grad_T=[0, 0, 0.05])
    except InputError as exc:
        assert not (0 < nu < top), f"valid nu={nu} < {top} refused for {name}: {exc}"
        assert "nu" in str(exc)
        return
    assert 0 < nu < top, f"nu={nu} >= nu_max={top} accepted for {name}"
    assert s.g0.name == name and s.g0.nu_max == pytest.approx(model_top)
    ratio = _g0(name, nu, model_top) / _cs(nu)
    a = g.closed_form(s)
    b = g.closed_form(g.FlowState(nu=nu, e=0.7, alpha=1.0, T=1.3, grad_u=s.grad_u, grad_T=s.grad_T))
    np.testing.assert_allclose(a.P, ratio * b.P, rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(a.q, ratio * b.q, rtol=1e-12, atol=1e-300)
    assert a.gamma == pytest.approx(ratio * b.gamma, rel=1e-12)


@pytest.mark.slow
@prop_settings(40)
@given(name=models, frac=st.floats(0.01, 0.99), seed=st.integers(0, 2**32),
       sampler=st.sampled_from(["plain", "tilted", "linear-response"]))
def test_estimate_and_reference_scale_with_the_model_g0(name, frac, seed, sampler):
    nu = frac * min(NU_MAX[name], DENSEST_PACKING)
    kw = dict(nu=nu, e=0.7, alpha=1.0, T=1.3, grad_u=[[0, 0, 0.1], [0, 0, 0], [0, 0, 0]], grad_T=[0, 0, 0.05])
    s, cs = g.FlowState(g0=name, **kw), g.FlowState(**kw)
    ratio = _g0(name, nu, NU_MAX[name]) / _cs(nu)
    a, b = (g.estimate(x, samples=1 << 12, seed=seed, sampler=sampler) for x in (s, cs))
    np.testing.assert_allclose(a.P, ratio * b.P, rtol=1e-12)
    np.testing.assert_allclose(a.P_stderr, ratio * b.P_stderr, rtol=1e-12)
    assert a.gamma == pytest.approx(ratio * b.gamma, rel=1e-12)
    ra, rb = g.reference(s), g.reference(cs)
    np.testing.assert_allclose(ra.P, ratio * rb.P, rtol=1e-12, atol=1e-14 * np.abs(ra.P).max())
