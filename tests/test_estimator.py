"""Monte Carlo estimates against the closed forms (40)-(42), with tolerances
taken from the estimator's own standard errors, and the error bars' calibration."""
import math

import numpy as np
import pytest

import granmc as g
from granmc.integrals import samplers
from granmc.integrals.estimator import SAMPLERS, estimate
from granmc.theory.f2 import linear_weight, pair_model

from granmc.results import flatten

from conftest import flat_closed, state

K = 4.0  # |MC - exact| <= K SE, every component
SAMPLES = {"plain": 1_500_000, "importance": 1_000_000, "symmetric": 1_000_000, "tilted": 1_000_000,
           "linear-response": 1_000_000, "rqmc": 1 << 20}


def _check(r, k=K):
    v, se, cf = r.flat()
    nz = pair_model(r.state).structural_nonzero()
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(se))
    for i, name in enumerate(samplers.OUTPUT_NAMES):
        if se[i] == 0:
            # zero by symmetry: the estimator returns exactly 0 and so must the closed form
            assert not nz[i] and v[i] == 0 and abs(cf[i]) <= 1e-14 * abs(cf[0]), name
        else:
            assert abs(v[i] - cf[i]) <= k * se[i], (name, v[i], cf[i], se[i])


# The "mixed" cases sit near the 0.1% negative-weight warning threshold of (38)
# (|L| ~ 0.2 in several entries plus grad T): the warning is expected there and is
# tested on its own in test_negative_weight_warning.
_NEAR_THRESHOLD = pytest.mark.filterwarnings("ignore::granmc.errors.NegativeWeightWarning")


@_NEAR_THRESHOLD
@pytest.mark.parametrize("sampler", SAMPLERS)
def test_mc_matches_closed_forms(case_name, sampler):
    r = estimate(state(case_name), samples=SAMPLES[sampler], seed=1234, sampler=sampler)
    assert r.samples == SAMPLES[sampler]
    _check(r)
    assert r.stop_reason == "samples" and r.converged


def test_tight_mixed_case_all_components():
    """A stringent check: 2e7 samples, SE ~ 1e-4 relative, on the full mixed case."""
    r = estimate(state("mixed"), samples=20_000_000, seed=99)
    _check(r)
    v, se, cf = r.flat()
    assert np.max(np.where(se > 0, se / np.abs(cf + 1e-300), 0)) < 2e-3


def test_wrong_closed_form_is_detected():
    """The test has power: a 2% error in the shear viscosity would be caught."""
    st = state("shear")
    r = estimate(st, samples=4_000_000, seed=5)
    wrong = 1.02 * r.closed_form.P[0, 2]
    assert abs(r.P[0, 2] - wrong) > K * r.P_stderr[0, 2]


@_NEAR_THRESHOLD
def test_calibration_z_scores():
    """Across independent seeds the z-scores are standard normal (mean, variance)."""
    st = state("mixed")
    nseed = 240
    for sampler, n in (("symmetric", 1 << 14), ("plain", 1 << 15), ("importance", 1 << 14), ("tilted", 1 << 14),
                       ("linear-response", 1 << 15), ("rqmc", 1 << 14)):
        zs = []
        for s in range(nseed):
            r = estimate(st, samples=n, seed=1000 + s, sampler=sampler)
            v, se, cf = r.flat()
            zs.append(np.where(se > 0, (v - cf) / np.where(se > 0, se, 1), np.nan))
        zs = np.array(zs)
        for i, name in enumerate(samplers.OUTPUT_NAMES):
            z = zs[:, i]
            if np.all(np.isnan(z)):
                continue
            assert abs(z.mean()) < 4 / math.sqrt(nseed), (sampler, name, z.mean())
            # variance of a sample variance of N(0,1): 2/(n-1); allow for heavy tails
            assert abs(z.var(ddof=1) - 1) < 5 * math.sqrt(2 / (nseed - 1)), (sampler, name, z.var())


def test_same_seed_any_thread_count():
    import numba
    st = state("mixed")
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    for sampler in SAMPLERS:
        a = estimate(st, samples=300_000, seed=7, threads=1, sampler=sampler)
        b = estimate(st, samples=300_000, seed=7, threads=2, sampler=sampler)
        np.testing.assert_array_equal(a.P, b.P)
        np.testing.assert_array_equal(a.q_stderr, b.q_stderr)
        assert a.gamma == b.gamma
    c = estimate(st, samples=300_000, seed=8)
    assert c.gamma != b.gamma


def test_rtol_stops_when_reached():
    r = estimate(state("mixed"), rtol=5e-3, seed=3)
    assert r.stop_reason == "rtol" and r.converged
    assert r.rel_stderr <= 5e-3
    v, se, cf = r.flat()
    nz = pair_model(r.state).structural_nonzero()
    assert np.all(se[nz] <= 5e-3 * np.abs(v[nz]))
    _check(r)


def test_rtol_reports_max_samples():
    with pytest.warns(g.ConvergenceWarning):
        r = estimate(state("mixed"), rtol=1e-5, max_samples=200_000, seed=3, sampler="tilted")
    assert r.stop_reason == "max_samples" and not r.converged
    assert r.samples == 200_000 and r.rel_stderr > 1e-5


def test_time_budget():
    r = estimate(state("shear"), time_budget=0.3, seed=3)
    assert r.stop_reason == "time_budget" and r.samples > 0
    _check(r)


def test_result_carries_everything():
    r = estimate(state("mixed"), samples=100_000, seed=42)
    assert r.seed == 42 and r.samples == 100_000 and r.seconds > 0
    assert r.P.shape == (3, 3) and r.P_stderr.shape == (3, 3)
    np.testing.assert_array_equal(r.P, r.P.T)
    assert r.q.shape == (3,) and r.q_stderr.shape == (3,)
    z = (r.P - r.closed_form.P) / np.where(r.P_stderr > 0, r.P_stderr, np.inf)
    np.testing.assert_allclose(np.where(r.P_stderr > 0, r.z["P"], 0), z)
    d = r.to_dict()
    for key in ("P", "P_stderr", "q", "q_stderr", "gamma", "gamma_stderr", "closed_form", "z",
                "samples", "seed", "seconds", "inputs"):
        assert key in d


def test_symmetrization_equals_explicit_group_average():
    """The closed-form reflection average of the symmetric sampler equals the
    explicit average over the 16 group elements (8 reflections x exchange)."""
    st = state("mixed")
    model = pair_model(st)
    rng = np.random.default_rng(0)
    e = model.e
    for _ in range(200):
        x1, x2 = rng.normal(size=3), rng.normal(size=3)
        h = (x1 - x2) / np.linalg.norm(x1 - x2)
        # a k on the hemisphere around h
        k = rng.normal(size=3)
        k /= np.linalg.norm(k)
        if k @ h < 0:
            k = -k
        got = samplers.symmetric_integrand(x1, x2, k, model)
        got[9] *= (1 - e * e)  # the kernel stores gamma / (1 - e^2)
        acc = np.zeros(10)
        for sx in (1, -1):
            for sy in (1, -1):
                for sz in (1, -1):
                    R = np.array([sx, sy, sz], float)
                    for exch in (False, True):
                        a, b, kk = R * x1, R * x2, R * k
                        if exch:
                            a, b, kk = b, a, -kk
                        acc += _literal_integrand(a, b, kk, e, model)
        np.testing.assert_allclose(got, acc / 16, rtol=1e-10, atol=1e-12)


def _literal_integrand(x1, x2, k, e, model):
    """gn W / p(k) times the (28)/(30)/(32) integrands, from the collision rule."""
    from granmc.theory.collision import collide
    c1p, c2p = collide(x1, x2, k, e)
    g = np.linalg.norm(x1 - x2)
    w = linear_weight(x1, x2, k, model)
    d1 = c1p @ c1p - x1 @ x1
    d2 = c2p @ c2p - x2 @ x2
    dv = c1p - x1
    out = flatten(-0.5 * np.outer(dv, k), -0.25 * k * d1, -0.25 * (d1 + d2))
    return out * np.pi * g * w


def test_negative_weight_warning():
    st = g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=5.0)
    with pytest.warns(g.NegativeWeightWarning):
        r = estimate(st, samples=100_000, seed=1)
    assert r.negative_weight_fraction > 0.05


@pytest.mark.parametrize("kw, match", [
    (dict(samples=0), "samples"), (dict(samples=1.5), "samples"), (dict(rtol=0.0), "rtol"),
    (dict(rtol=2.0), "rtol"), (dict(rtol=float("nan")), "rtol"), (dict(seed=-3), "seed"),
    (dict(sampler="bogus"), "sampler"), (dict(f2="bogus"), "f2"),
    (dict(samples=10, rtol=0.1), "at most one"), (dict(time_budget=-1.0), "time_budget"),
    (dict(threads=0), "threads"), (dict(threads=10_000), "threads"),
])
def test_estimate_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        estimate(state("shear"), **kw)


@pytest.mark.parametrize("kw, match", [
    (dict(nu=0.0), r"nu must be in \(0, 1\)"), (dict(nu=1.0), r"nu must be in \(0, 1\)"),
    (dict(e=-0.1), r"e must be in \[0, 1\]"), (dict(e=1.01), "e must"),
    (dict(T=0.0), r"T must be in \(0, inf\)"), (dict(T=float("inf")), "T must be finite"),
    (dict(alpha=-1.0), "alpha"), (dict(e=float("nan")), "e must be finite"),
    (dict(grad_u=[[1, 2], [3, 4]]), "grad_u must be 3x3"),
    (dict(grad_u=np.full((3, 3), np.nan)), "grad_u must be finite"),
    (dict(grad_T=[1, 2]), "grad_T must have 3"), (dict(grad_T="abc"), "grad_T"),
])
def test_state_validation(kw, match):
    base = dict(nu=0.3, e=0.8)
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        g.FlowState(**base)


def test_direction_samplers_moments():
    """Uniform sphere and cosine-weighted hemisphere: unit norm and exact moments."""
    import numba
    from granmc.integrals.rng import chunk_states

    @numba.njit
    def draw(s, n, h):
        out = np.empty((n, 3)); out2 = np.empty((n, 3)); k = np.empty(3)
        for i in range(n):
            samplers._uniform_direction(s, k); out[i] = k
            samplers._cosine_direction_rng(s, h, k); out2[i] = k
        return out, out2

    h = np.array([0.3, -0.5, 0.2]); h /= np.linalg.norm(h)
    n = 400_000
    ku, kc = draw(chunk_states(0, 0, 1)[0].copy(), n, h)
    np.testing.assert_allclose(np.linalg.norm(ku, axis=1), 1, atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(kc, axis=1), 1, atol=1e-14)
    tol = 5 / np.sqrt(n)
    np.testing.assert_allclose(ku.mean(0), 0, atol=tol)
    np.testing.assert_allclose(ku.T @ ku / n, np.eye(3) / 3, atol=tol)
    c = kc @ h
    assert c.min() >= 0
    assert abs(c.mean() - 2 / 3) < tol and abs((c**2).mean() - 0.5) < tol   # density cos/pi
    # azimuthal isotropy about h
    perp = kc - c[:, None] * h
    np.testing.assert_allclose(perp.mean(0), 0, atol=tol)
    # the smooth map used by quasi-Monte Carlo: k.h = sqrt(u1), unit norm
    for u1, u2 in ((0.37, 0.81), (0.0, 0.5), (0.999, 0.01)):
        k = np.empty(3)
        samplers._cosine_direction(u1, u2, h, k)
        assert abs(np.linalg.norm(k) - 1) < 1e-14 and abs(k @ h - np.sqrt(u1)) < 1e-14


@pytest.mark.parametrize("sampler", SAMPLERS)
def test_every_sampler_agrees_with_quadrature_reference(sampler):
    """The deterministic quadrature (exact for (38)) is the ground truth."""
    from granmc.integrals.quadrature import reference
    st = state("mixed")
    ref = reference(st)
    r = estimate(st, samples=SAMPLES[sampler], seed=77, sampler=sampler)
    v, se, _ = r.flat()
    rv = flat_closed(ref)
    for i, name in enumerate(samplers.OUTPUT_NAMES):
        if se[i] == 0:
            assert v[i] == 0 and abs(rv[i]) < 1e-13 * abs(rv[0]), name
        else:
            assert abs(v[i] - rv[i]) <= K * se[i], (name, v[i], rv[i], se[i])
