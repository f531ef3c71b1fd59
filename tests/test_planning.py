"""Model only what a case requires: term selection is exact,
unrequested outputs are neither computed nor part of the stop rule, and the
auto method choice."""
import numpy as np
import pytest

import granmc as g
from granmc.integrals import samplers as S
from granmc.integrals.engine import combine as _combine
from granmc.integrals.estimator import _Accumulator, _linear_response_terms, estimate
from granmc.integrals.planning import (AUTO_RQMC_BELOW, AUTO_RQMC_BELOW_T, AUTO_RQMC_FIRST,
                                       choose_sampler, plan_terms)
from granmc.theory.f2 import pair_model

SHEAR = g.FlowState.simple_shear(0.3, 0.8, G=0.2)
SHEAR_T = g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]], grad_T=[0, 0, 0.1])
DIL = g.FlowState(nu=0.3, e=0.8, grad_u=np.eye(3) * 0.1)
ROT = g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0.1, 0], [-0.1, 0, 0], [0, 0, 0]])


def names(entries):
    return {e["name"]: e["reason"] for e in entries}


def test_plan_pure_shear_never_samples_grad_T():
    p = plan_terms(pair_model(SHEAR), "tilted")
    assert (p.iso, p.use_L, p.use_T) == (True, True, False)
    sk = names(p.skipped)
    assert sk["grad_T"] == "grad_T is zero" and sk["q_z"] == "zero by symmetry"
    assert sk["P_xy"] == "zero by symmetry" and "grad_u:diagonal" in sk


def test_plan_gradient_free_runs_only_isotropic():
    p = plan_terms(pair_model(g.FlowState(nu=0.3, e=0.8)), "tilted")
    assert (p.iso, p.use_L, p.use_T) == (True, False, False)
    assert names(p.skipped)["grad_u"] == "grad_u is zero"


def test_plan_by_outputs():
    m = pair_model(SHEAR_T)
    p = plan_terms(m, "tilted", ["q_z"])
    assert (p.iso, p.use_L, p.use_T) == (False, False, True)
    assert names(p.skipped)["P_xz"] == "not requested"
    p = plan_terms(m, "tilted", ["P_xz", "gamma"])
    assert (p.iso, p.use_L, p.use_T) == (True, True, False)
    p = plan_terms(m, "tilted", ["gamma"])           # simple shear has no diagonal grad-u part
    assert (p.iso, p.use_L, p.use_T) == (True, False, False)
    p = plan_terms(pair_model(DIL), "tilted", ["gamma"])  # dilatation has
    assert (p.iso, p.use_L) == (True, True)
    p = plan_terms(m, "tilted", ["P_xz"])
    assert (p.iso, p.use_L, p.use_T) == (False, True, False)
    p = plan_terms(m, "tilted", ["P"])
    assert p.requested[:6].all() and not p.requested[6:].any()


def test_plan_rotation_offdiagonal_zero_by_symmetry():
    p = plan_terms(pair_model(ROT), "tilted", ["P_xy"])
    assert not p.use_L and names(p.skipped)["P_xy"] == "zero by symmetry"


def test_plan_plain_does_not_split():
    p = plan_terms(pair_model(SHEAR_T), "plain", ["P_xz"])
    assert (p.iso, p.use_L, p.use_T) == (True, True, True)
    assert "noise about 0" in names(p.computed)["P_xy"] if "P_xy" in names(p.computed) else True


def test_plan_exact_f2_terms():
    st = g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]])
    p = plan_terms(pair_model(st, "exact"), "plain")
    assert "grad_nu is zero" in names(p.skipped)["grad_nu"]
    p = plan_terms(pair_model(st.replace(grad_nu=[0, 0, 0.1]), "exact"), "plain")
    assert "grad_nu" in names(p.computed)


def test_unknown_output_names_nearest():
    with pytest.raises(g.InputError, match="did you mean 'gamma'"):
        plan_terms(pair_model(SHEAR), "tilted", ["gama"])


# ------------------------------------------------------- exactness of skipping
def test_kernel_skipped_term_equals_exactly_zero_term():
    """Sample by sample, a flag off gives the bits of the flag on with a zero gradient."""
    rng = np.random.default_rng(5)
    m0 = pair_model(g.FlowState(nu=0.3, e=0.8))          # Lam = tau = 0
    for _ in range(200):
        x1, x2 = rng.normal(size=3), rng.normal(size=3)
        h = (x1 - x2) / np.linalg.norm(x1 - x2)
        k = h + 0.5 * rng.normal(size=3)
        k /= np.linalg.norm(k)
        if k @ h <= 0:
            k = -k
        off = S.symmetric_integrand(x1, x2, k, m0, iso=True, use_L=False, use_T=False)
        on = S.symmetric_integrand(x1, x2, k, m0, iso=True, use_L=True, use_T=True)
        assert np.array_equal(off, on)
        # and per output: P_xz does not see the isotropic part at all
        m = pair_model(SHEAR)
        a = S.symmetric_integrand(x1, x2, k, m, iso=False, use_L=True, use_T=False)
        b = S.symmetric_integrand(x1, x2, k, m, iso=True, use_L=True, use_T=False)
        assert a[4] == b[4]


def test_linear_response_zero_term_adds_nothing():
    """A computed grad-T term that is exactly zero (tau = 0) leaves the combined
    numbers bit for bit those of the plan that skips it."""
    m = pair_model(SHEAR)
    plan = plan_terms(m, "linear-response")
    accs = _linear_response_terms(m, 3, plan)
    zero = _Accumulator(m, S.KIND_SYMMETRIC, 3, 2 << 40, dict(iso=False, use_L=False, use_T=True,
                                                              tilt=True, count=False))
    for a in accs + [zero]:
        a.run(1 << 16)
    assert not zero.mean_se()[0].any()
    v1, s1 = _combine(accs)
    v2, s2 = _combine(accs + [zero])
    assert np.array_equal(v1, v2) and np.array_equal(s1, s2)


@pytest.mark.parametrize("sampler", ["tilted", "symmetric", "linear-response", "rqmc"])
def test_skipped_grad_T_term_gives_the_bits_of_a_zero_gradient(sampler):
    """With q not requested the grad-T term (and its xibar draws) is skipped: P and
    gamma are bit for bit those of the same state with grad T = 0."""
    outs = ["P_xx", "P_zz", "P_xz", "gamma"]
    a = estimate(SHEAR_T, samples=1 << 16, seed=9, sampler=sampler, outputs=outs)
    b = estimate(SHEAR_T.replace(grad_T=[0, 0, 0]), samples=1 << 16, seed=9, sampler=sampler)
    for name in ("P", "P_stderr"):
        for (i, j) in ((0, 0), (2, 2), (0, 2)):
            assert getattr(a, name)[i, j] == getattr(b, name)[i, j]
    assert a.gamma == b.gamma and a.gamma_stderr == b.gamma_stderr
    assert np.all(np.isnan(a.q)) and np.isnan(a.P[1, 1])       # not requested: not a number


def test_skipped_isotropic_term_keeps_P_xz_bits():
    a = estimate(SHEAR, samples=1 << 16, seed=4, sampler="tilted", outputs=["P_xz"])
    b = estimate(SHEAR, samples=1 << 16, seed=4, sampler="tilted")
    assert a.P[0, 2] == b.P[0, 2] and a.P_stderr[0, 2] == b.P_stderr[0, 2]
    assert a.negative_weight_fraction == b.negative_weight_fraction


@pytest.mark.slow
def test_unrequested_outputs_do_not_drive_the_stop_rule():
    a = estimate(SHEAR_T, rtol=3e-3, seed=2, sampler="tilted", outputs=["P_zz"])
    b = estimate(SHEAR_T, rtol=3e-3, seed=2, sampler="tilted")
    assert a.converged and b.converged and a.samples < b.samples
    assert a.P_stderr[2, 2] / a.P[2, 2] <= 3e-3
    # an unrequested output that is computed anyway (P_xz rides on the grad-u part
    # that gamma needs for the dilatation) does not drive the stop either
    st = g.FlowState(nu=0.3, e=0.8, grad_u=np.array([[0, 0, 0.2], [0, 0, 0], [0, 0, 0]]) + 0.05 * np.eye(3))
    p = plan_terms(pair_model(st), "tilted", ["gamma"])
    assert p.use_L and not p.active[4]
    a = estimate(st, rtol=3e-3, seed=2, sampler="tilted", outputs=["gamma"])
    b = estimate(st, rtol=3e-3, seed=2, sampler="tilted", outputs=["gamma", "P_xz"])
    assert a.converged and b.converged and a.samples < b.samples


def test_negative_weight_tally_survives_skipping():
    st = g.FlowState(nu=0.3, e=0.8, grad_T=[0, 0, 1.5])     # large tau: W < 0 often
    with pytest.warns(g.NegativeWeightWarning):
        a = estimate(st, samples=1 << 16, seed=1, sampler="tilted", outputs=["gamma"])
    with pytest.warns(g.NegativeWeightWarning):
        b = estimate(st, samples=1 << 16, seed=1, sampler="tilted")
    assert a.negative_weight_fraction > 1e-3 and b.negative_weight_fraction > 1e-3


# ------------------------------------------------------- auto
def test_auto_rules():
    assert choose_sampler("auto", f2="exact", rtol=1e-4).sampler == "plain"
    assert choose_sampler("auto", rtol=AUTO_RQMC_BELOW / 2).sampler == "rqmc"
    assert choose_sampler("auto", rtol=AUTO_RQMC_BELOW).sampler == "tilted"
    assert choose_sampler("auto", rtol=AUTO_RQMC_BELOW_T * 1.5, use_T=True).sampler == "tilted"
    assert choose_sampler("auto", rtol=AUTO_RQMC_BELOW_T / 2, use_T=True).sampler == "rqmc"
    assert choose_sampler("auto", samples=1000).sampler == "tilted"
    assert choose_sampler("auto", time_budget=0.1).sampler == "tilted"
    assert choose_sampler("linear-response", rtol=1e-5).sampler == "linear-response"
    assert choose_sampler("auto", rtol=1e-3).reason


def test_auto_is_the_method_it_names_bit_for_bit():
    a = estimate(SHEAR, rtol=1e-3, seed=5, sampler="auto")
    b = estimate(SHEAR, rtol=1e-3, seed=5, sampler="rqmc", batch=AUTO_RQMC_FIRST)
    assert a.sampler == "rqmc" and a.converged
    assert np.array_equal(a.P, b.P) and np.array_equal(a.P_stderr, b.P_stderr) and a.samples == b.samples
    # q requested with grad T moves the crossover; q not requested gives back the 5-dim rqmc
    # with grad T: the 8-dim rqmc when q is requested, the 5-dim one when it is not
    r8 = choose_sampler("auto", rtol=1e-3, use_T=True)
    r5 = choose_sampler("auto", rtol=1e-3, use_T=False)
    assert r8.sampler == r5.sampler == "rqmc" and "8-dim" in r8.reason and "5-dim" in r5.reason
    loose = max(AUTO_RQMC_BELOW_T, AUTO_RQMC_BELOW)
    assert estimate(SHEAR_T, rtol=loose, seed=5, sampler="auto", max_samples=1 << 16).sampler == "tilted"
    assert estimate(SHEAR_T, rtol=1e-3, seed=5, sampler="auto", outputs=["P_xz"]).sampler == "rqmc"


def test_quadrature_is_never_auto():
    from granmc.integrals.estimator import SAMPLERS
    assert "quadrature" not in SAMPLERS


def test_plan_exact_f2_lists_what_plain_really_estimates():
    """(37) has only the plain sampler, which estimates the zero-by-symmetry outputs
    as noise about 0: they are computed, not skipped (the record matches the table)."""
    from granmc.theory.state import FlowState
    st = FlowState(nu=0.4, e=0.8, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]], grad_nu=[0, 0, 0.2])
    p = plan_terms(pair_model(st, "exact"), "plain")
    comp, sk = names(p.computed), names(p.skipped)
    assert "P_xy" in comp and "noise about 0" in comp["P_xy"] and "P_xy" not in sk
    assert sk["grad_T"].startswith("grad_T is zero")
