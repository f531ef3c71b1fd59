"""Tests of the randomized quasi-Monte Carlo estimator (granmc/qmc.py)."""
import math

import numpy as np
import pytest
from scipy.special import ndtri as sp_ndtri
from scipy.stats import qmc as sp_qmc

import granmc as g
from granmc.integrals import qmc, sobol, special
from granmc._numba import get_threads, set_threads
from granmc.theory.closed_forms import closed_form
from granmc.theory.f2 import pair_model
from granmc.integrals.quadrature import reference
from granmc.results import flatten
from granmc.integrals.estimator import normal_equivalent_z
from conftest import state

SHEAR = g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=0.2)

STATES = {
    "shear": SHEAR,
    "dilatation": g.FlowState(nu=0.45, e=0.6, alpha=0.5, T=2.5,
                              grad_u=[[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]),
    "grad_T": g.FlowState(nu=0.15, e=0.95, alpha=2.0, T=0.7, grad_T=[0.02, -0.05, 0.1]),
    "mixed": g.FlowState(nu=0.3, e=0.8, alpha=1.0, T=1.0,
                         grad_u=[[0.05, -0.04, 0.2], [0.07, -0.03, 0.01], [0.1, 0.02, 0.02]],
                         grad_T=[0.03, 0.0, 0.1]),
    "mixed_dense_cold": g.FlowState(nu=0.55, e=0.3, alpha=0.0, T=0.04,
                                    grad_u=[[-0.01, 0.03, 0.0], [0.0, 0.02, -0.04], [0.05, 0.0, 0.01]],
                                    grad_T=[0.0, 0.004, -0.002]),
}


def _scale(model):
    return np.array([model.scale_P] * 6 + [model.scale_q] * 3 + [model.scale_gamma])


def _flat(P, q, gamma):
    return flatten(P, q, gamma)


def _reduced_closed(state, model):
    cf = closed_form(state)
    return _flat(cf.P, cf.q, cf.gamma) / _scale(model)


def _z(mean, se, ref):
    d = mean - ref
    return np.where(se > 0, d / np.where(se > 0, se, 1.0), np.where(np.abs(d) < 1e-14, 0.0, np.inf))


def test_ndtri_matches_scipy():
    rng = np.random.default_rng(0)
    p = np.concatenate([rng.random(20000), np.logspace(-300, -1, 500), 1 - np.logspace(-16, -1, 200),
                        (np.arange(1, 200) + 0.5) * 2.0**-30])
    a, b = special.ndtri(p), sp_ndtri(p)
    assert np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)) < 1e-14


@pytest.mark.slow
@pytest.mark.parametrize("d", [7, 10])
def test_points_are_scipys_sobol(d):
    """The in-kernel generator reproduces Sobol.random_base2 bit for bit (plus the
    half-cell shift), for the engine seeded by the r-th child of SeedSequence(seed)."""
    x = sobol.sobol_points(d, 11, 5, 3)
    y = sp_qmc.Sobol(d, scramble=True, rng=np.random.SeedSequence(5).spawn(4)[3]).random_base2(11)
    assert np.array_equal(x, y + 2.0**-31)
    m1, s1, _ = qmc.rqmc_integrals(pair_model(STATES["mixed"]), m=10, n_scramble=2, seed=5)
    m2, s2, _ = qmc.rqmc_integrals(pair_model(STATES["mixed"]), m=10, n_scramble=2, seed=5,
                                   in_kernel_points=False)
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_array_equal(s1, s2)


def test_spherical_order_reads_scipys_coordinates():
    """The 5-dimensional map reads Sobol' coordinate SPHERICAL_DIMS[j] for its
    variable j: the in-kernel points (tables permuted) equal scipy's points with
    their columns permuted, bit for bit (the shift included)."""
    assert sorted(qmc.SPHERICAL_DIMS) == list(range(5))
    model = pair_model(SHEAR)
    m1, s1, _ = qmc.rqmc_integrals(model, m=10, n_scramble=3, seed=8)
    m2, s2, _ = qmc.rqmc_integrals(model, m=10, n_scramble=3, seed=8, in_kernel_points=False)
    np.testing.assert_array_equal(m1, m2)
    np.testing.assert_array_equal(s1, s2)


@pytest.mark.parametrize("name", sorted(STATES))
def test_against_closed_forms(name):
    state = STATES[name]
    model = pair_model(state)
    mean, se, n = qmc.rqmc_integrals(model, m=13, n_scramble=16, seed=11)
    assert n == 16 * 2**13
    ref = _reduced_closed(state, model)
    z = _z(mean, se, ref)
    assert np.all(np.abs(z) < 4.0), (name, z)
    nz = model.structural_nonzero()
    assert np.all(mean[~nz] == 0.0) and np.all(se[~nz] == 0.0)


def test_against_quadrature():
    state = STATES["mixed"]
    model = pair_model(state)
    quad = reference(state)
    ref = _flat(quad.P, quad.q, quad.gamma) / _scale(model)
    mean, se, _ = qmc.rqmc_integrals(model, m=13, n_scramble=16, seed=2)
    assert np.all(np.abs(_z(mean, se, ref)) < 4.0)


@pytest.mark.parametrize("other", ["axis", "spherical"])
def test_frames_agree(other):
    model = pair_model(STATES["mixed"])
    a, sa, _ = qmc.rqmc_integrals(model, m=12, n_scramble=8, seed=4, frame="duff")
    b, sb, _ = qmc.rqmc_integrals(model, m=12, n_scramble=8, seed=4, frame=other)
    s = np.hypot(sa, sb)
    assert np.all(np.abs(a - b) <= 4.0 * np.where(s > 0, s, 1e-300))


def test_chi5_inverse_matches_scipy():
    """Both the Newton solver and the quintic table (no polish) to ~1e-14: the
    table's upper half is solved from log(1 - Phi(z)), so it does not inherit
    the rounding of Phi(z) near 1 (that cost 3e-4 at z > 5 before)."""
    from scipy.stats import chi
    rng = np.random.default_rng(3)
    u = np.concatenate([10.0 ** -np.arange(1, 16), 1 - 10.0 ** -np.arange(1, 11),
                        np.linspace(1e-4, 1 - 1e-4, 5001), rng.random(20000),
                        (np.arange(0, 1 << 12) + 0.5) * 2.0**-12, [2.0**-31, 1 - 2.0**-31]])
    ref = chi(5).ppf(u)
    for fast in (False, True):
        np.testing.assert_allclose(special.chi5_inv(u, fast=fast), ref, rtol=1e-14)


def test_sincospi_matches_mpmath():
    """sin(pi x), cos(pi x) of the spherical map to rounding on [0, 2]: random
    points, every multiple of 1/64 (quadrant edges and exact zeros included) and
    Sobol'-cell centres; within 2.3e-16 absolute (numpy's sin(pi * x) is off by
    up to 7e-16 there, from rounding pi x)."""
    import mpmath
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.random(3000) * 2.0, np.arange(0, 129) / 64.0,
                        (np.arange(0, 1 << 9) + 0.5) * 2.0**-8, [2.0**-31, 2.0 - 2.0**-31]])
    s, c = special.sincospi(x)
    rs = np.array([float(mpmath.sinpi(mpmath.mpf(float(v)))) for v in x])
    rc = np.array([float(mpmath.cospi(mpmath.mpf(float(v)))) for v in x])
    assert np.max(np.abs(s - rs)) <= 2.3e-16 and np.max(np.abs(c - rc)) <= 2.3e-16
    assert np.all(s[x == 1.0] == 0.0) and np.all(c[x == 0.5] == 0.0)


@pytest.mark.parametrize("d", [5, 8, 10])
def test_scrambled_tables_are_scipys(d):
    """The direction numbers and shifts built without scipy's engine (LMS +
    digital shift, granmc.integrals.sobol._scrambled_tables_all) are scipy's, bit
    for bit, for every scrambling and for seeds small and large."""
    for seed in (0, 5, 2**40 + 3):
        sv3, shift2 = sobol._scrambled_tables_all(d, seed, 16)
        for r in range(16):
            sv, shift = sobol._tables(sobol._sobol(d, seed, r))
            assert np.array_equal(sv3[r], sv) and np.array_equal(shift2[r], shift), (d, seed, r)


NEG_STATES = {
    "shear G=1": g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=1.0),
    "grad_T=1": g.FlowState(nu=0.3, e=0.8, grad_T=[0.0, 0.0, 1.0]),
    "mixed strong": g.FlowState(nu=0.3, e=0.8, grad_u=[[0.05, -0.04, 0.8], [0.07, -0.03, 0.01],
                                                       [0.1, 0.02, 0.02]], grad_T=[0.3, 0.0, 0.5]),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(NEG_STATES))
def test_rqmc_negative_weight_tally_matches_mc(name):
    """The RQMC kernel tallies W < 0 over its own points; the fraction agrees
    with the tilted MC kernel's tally (64 chunks, SE from their spread) where
    it is a few per cent."""
    from granmc.integrals import samplers
    from granmc.integrals.rng import chunk_states
    model = pair_model(NEG_STATES[name])
    run = qmc.RQMCRun(model, n_scramble=16, seed=3)
    run.extend(12)
    t = run.negative_tally
    fq = t[0] / t[1]
    _, _, negs = samplers.run_chunks(chunk_states(7, 0, 64), np.full(64, 1 << 15),
                                     samplers.KIND_SYMMETRIC, model, tilt=True, count=True)
    fc = negs[:, 0] / negs[:, 1]
    fm = negs[:, 0].sum() / negs[:, 1].sum()
    se = fc.std(ddof=1) / math.sqrt(len(fc))
    assert fm > 0.01
    assert abs(fq - fm) <= 4.0 * se, (fq, fm, se)


def test_rqmc_side_tally_only_without_xibar(monkeypatch):
    """The estimator's rqmc path runs the tilted side tally only where its points
    lack xibar (grad T present, its term not requested), and never otherwise."""
    from granmc.integrals import estimator
    calls = []
    real = estimator._negative_tally
    monkeypatch.setattr(estimator, "_negative_tally",
                        lambda *a: calls.append(1) or real(*a))
    st = STATES["mixed"]
    r = estimator.estimate(st, samples=16 << 10, sampler="rqmc", seed=2)
    assert calls == [] and r.negative_weight_fraction >= 0.0
    r = estimator.estimate(st, samples=16 << 10, sampler="rqmc", seed=2, outputs=["P_xz"])
    assert calls == [1] and r.negative_weight_fraction >= 0.0


def test_threads_do_not_change_numbers():
    model = pair_model(STATES["mixed"])
    prev = get_threads()
    try:
        set_threads(1)
        a = qmc.rqmc_integrals(model, m=14, n_scramble=2, seed=9)
        set_threads(min(2, prev))
        b = qmc.rqmc_integrals(model, m=14, n_scramble=2, seed=9)
    finally:
        set_threads(prev)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    c = qmc.rqmc_integrals(model, m=14, n_scramble=2, seed=10)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("kw, msg", [
    (dict(m=3, n_scramble=4, seed=0), "m must be"),
    (dict(m=27, n_scramble=4, seed=0), "m must be"),
    (dict(m=10.0, n_scramble=4, seed=0), "m must be"),
    (dict(m=10, n_scramble=1, seed=0), "n_scramble must be"),
    (dict(m=10, n_scramble=4, seed=-1), "seed must be"),
    (dict(m=10, n_scramble=4, seed=0, frame="x"), "frame must be"),
])
def test_validation(kw, msg):
    with pytest.raises(ValueError, match=msg):
        qmc.rqmc_integrals(pair_model(SHEAR), **kw)


def test_exact_model_rejected():
    with pytest.raises(ValueError, match="linear"):
        qmc.rqmc_integrals(pair_model(SHEAR, "exact"), m=8, n_scramble=2, seed=0)


@pytest.mark.slow
def test_stderr_calibration():
    """z-scores over many seeds: mean ~ 0, variance ~ 1 (Student t with
    n_scramble - 1 = 7 degrees of freedom: var 7/5)."""
    state = STATES["mixed"]
    model = pair_model(state)
    ref = _reduced_closed(state, model)
    nz = model.structural_nonzero()
    zs = []
    for seed in range(60):
        mean, se, _ = qmc.rqmc_integrals(model, m=8, n_scramble=8, seed=1000 + seed)
        zs.append(_z(mean, se, ref)[nz])
    zs = np.array(zs).ravel()       # 60 seeds x 10 components (correlated within a seed)
    var_t = 7.0 / 5.0
    assert abs(zs.mean()) < 4 * math.sqrt(var_t / 60)
    assert 0.6 < zs.var() / var_t < 1.5


@pytest.mark.slow
@pytest.mark.parametrize("frame, comp, bound", [("axis", 4, 0.65), ("spherical", 4, 0.75),
                                                ("spherical", 2, 1.05)])
def test_error_falls_faster_than_mc(frame, comp, bound):
    """Observed order of the RQMC standard error of P_xz on simple shear.

    With the 7-dimensional normal-variate map ("axis") the order measured over
    seeds is ~0.8 (0.72-0.85 for m = 8..16 with 16 scramblings), so the bound is
    0.65: clearly above Monte Carlo's 0.5, but not at the edge of the
    seed-to-seed scatter.  The smooth 5-dimensional "spherical" map (the
    default) measured 0.91 for P_xz and 1.17-1.26 for P_zz (seeds 5, 9, 21),
    bounds 0.75 and 1.05."""
    model = pair_model(SHEAR)
    ms = np.arange(8, 17, 2)
    sd = [qmc.rqmc_integrals(model, m=int(m), n_scramble=32, seed=21, frame=frame)[1][comp]
          for m in ms]
    order = -np.polyfit(ms * math.log(2.0), np.log(sd), 1)[0]
    assert order > bound, order


@pytest.mark.slow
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
