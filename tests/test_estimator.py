"""Monte Carlo estimates against the closed forms (40)-(42), with tolerances
taken from the estimator's own standard errors, and the error bars' calibration."""
import math

import numpy as np
import pytest

import granmc as g
from granmc.integrals import samplers
from granmc.integrals.estimator import SAMPLERS, estimate
from granmc.theory.f2 import pair_model

from granmc.results import flatten

from conftest import flat_closed, linear_weight, state
from granmc.integrals import estimator
from granmc.integrals import rng
import json
import warnings
import numba
from granmc.errors import ConvergenceWarning
from granmc.errors import IgnoredInputWarning
from granmc.errors import NegativeWeightWarning
from granmc.integrals import estimator as est
from granmc.integrals.estimator import normal_equivalent_z
from granmc.theory.validity import VALIDITY_CODES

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


@pytest.mark.slow
def test_tight_mixed_case_all_components():
    """A stringent check: 2e7 samples, SE ~ 1e-4 relative, on the full mixed case."""
    r = estimate(state("mixed"), samples=20_000_000, seed=99)
    _check(r)
    v, se, cf = r.flat()
    assert np.max(np.where(se > 0, se / np.abs(cf + 1e-300), 0)) < 2e-3


@pytest.mark.slow
def test_wrong_closed_form_is_detected():
    """The test has power: a 2% error in the shear viscosity would be caught."""
    st = state("shear")
    r = estimate(st, samples=4_000_000, seed=5)
    wrong = 1.02 * r.closed_form.P[0, 2]
    assert abs(r.P[0, 2] - wrong) > K * r.P_stderr[0, 2]


@pytest.mark.slow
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
        pytest.skip("needs 2 numba threads to compare thread counts (NUMBA_NUM_THREADS < 2 here)")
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


@pytest.mark.filterwarnings("ignore::granmc.errors.GranmcWarning")
@pytest.mark.parametrize("cap", [300, 20_000, 1_000_000])
def test_rqmc_honours_max_samples(cap):
    # rqmc runs 16 x 2^m points: a cap that is not such a count is never passed,
    # on the first batch (a cap below the default first batch) or a later one
    r = estimate(state("shear"), rtol=1e-7, max_samples=cap, seed=3, sampler="rqmc")
    assert r.stop_reason == "max_samples" and not r.converged
    assert r.samples <= cap < 2 * r.samples


def test_rqmc_refuses_a_cap_below_its_smallest_run():
    with pytest.raises(ValueError, match=r"max_samples must be >= 256 with sampler rqmc.*got 200"):
        estimate(state("shear"), rtol=1e-3, max_samples=200, sampler="rqmc")


@pytest.mark.filterwarnings("ignore::granmc.errors.GranmcWarning")
def test_auto_does_not_pick_rqmc_below_its_smallest_run():
    from granmc.integrals import qmc
    from granmc.integrals.planning import RQMC_MIN_POINTS
    assert RQMC_MIN_POINTS == estimator.RQMC_SCRAMBLINGS << qmc.M_MIN
    r = estimate(state("shear"), rtol=1e-4, max_samples=200, seed=3)
    assert r.sampler == "tilted" and r.samples == 200
    assert estimate(state("shear"), rtol=1e-4, max_samples=1 << 16, seed=3).sampler == "rqmc"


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


@pytest.mark.slow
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
    (dict(nu=0.0), r"nu must be in \(0, 0.74048\)"), (dict(nu=1.0), r"nu must be in \(0, 0.74048\)"),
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


@pytest.mark.slow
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


def _capture_states(monkeypatch):
    seen = []
    real = samplers.run_chunks

    def spy(states, counts, *a, **kw):
        seen.append((states.copy(), np.array(counts)))
        return real(states, counts, *a, **kw)

    monkeypatch.setattr(samplers, "run_chunks", spy)
    return seen


def test_a_missed_rtol_says_how_many_samples_would_reach_it():
    """The not-converged record projects the samples rtol needs (SE ~ N^-1/2 for
    plain MC); a run allowed that many (and some) reaches rtol near there."""
    import re
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = estimate(state("shear"), rtol=2e-2, max_samples=1 << 16, seed=5, sampler="plain")
    msg = next(w.message for w in r.warnings if w.code == "not-converged")
    need = float(re.search(r"about (\S+) samples would reach it \(SE ~ N\^-0.5\)", msg).group(1))
    assert need > 1 << 16
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r2 = estimate(state("shear"), rtol=2e-2, max_samples=int(3 * need), seed=5, sampler="plain")
    assert r2.stop_reason == "rtol" and need / 2 < r2.samples < 2 * need, (need, r2.samples)


@pytest.mark.slow
def test_estimate_streams_distinct_across_batches_and_terms(monkeypatch):
    seen = _capture_states(monkeypatch)
    seed = 77
    r = estimator.estimate(state("mixed"), rtol=1e-6, max_samples=9 * estimator.CHUNK + 5, seed=seed,
                           sampler="linear-response", batch=2 * estimator.CHUNK)
    assert r.stop_reason == "max_samples"
    rows = [tuple(x) for states, _ in seen for x in states.tolist()]
    assert len(seen) >= 4 and len(rows) == len(set(rows)), "a chunk stream was used twice"
    # every state is a SeedSequence(seed, spawn_key=(j,)) child
    valid = {}
    for states, _ in seen:
        for x in states:
            valid[tuple(x.tolist())] = True
    allowed = set()
    for base in (0, 1 << 40, 2 << 40, 1 << 50):
        for j in range(64):
            allowed.add(tuple(np.random.SeedSequence(seed, spawn_key=(base + j,))
                              .generate_state(4, np.uint64).tolist()))
    assert set(valid) <= allowed
    assert sum(int(c.sum()) for _, c in seen) == r.samples


def test_plain_estimate_continues_the_stream_sequence(monkeypatch):
    """Batch k of an adaptive run starts at the chunk index where batch k-1 ended."""
    seen = _capture_states(monkeypatch)
    estimator.estimate(state("shear"), rtol=1e-7, max_samples=5 * estimator.CHUNK, seed=3,
                       sampler="tilted", batch=estimator.CHUNK)
    got = np.concatenate([s for s, _ in seen])
    np.testing.assert_array_equal(got, rng.chunk_states(3, 0, got.shape[0]))


# ------------------------------------------------------------------ rtol stop rule
class _Scripted:
    """Accumulator whose mean is 1 and whose relative SE follows a script: one
    entry per check of the stop rule (after each batch)."""

    order = 0.5
    max_growth = 5

    def __init__(self, rels):
        self.rels = list(rels)
        self.n = 0
        self.k = -1
        self.negs = np.array([0.0, 1.0])

    def run(self, n):
        self.n += n
        self.k += 1

    def mean_se(self):
        rel = self.rels[min(self.k, len(self.rels) - 1)]
        return np.ones(10), np.full(10, rel)

    def points_after(self, n):
        return self.n + n

    def first_batch_within(self, n, max_samples):
        return n


def _stop(monkeypatch, rels, rtol, max_samples=10**9):
    acc = _Scripted(rels)
    monkeypatch.setattr(estimator, "_Accumulator", lambda *a, **k: acc)
    r = estimator.estimate(state("mixed"), rtol=rtol, max_samples=max_samples, sampler="plain",
                           batch=1000)
    return r, acc


@pytest.mark.filterwarnings("ignore::granmc.errors.GranmcWarning")
@pytest.mark.parametrize("rels, stop_at", [
    ([0.5, 0.15, 0.1001, 0.0999], 3),       # stops at the first check with rel <= rtol
    ([0.05], 0),
    ([0.3, 0.19, 0.11, 0.101, 0.09, 0.01], 4),
])
def test_rtol_stop_rule(monkeypatch, rels, stop_at):
    r, acc = _stop(monkeypatch, rels, 0.1)
    assert r.stop_reason == "rtol" and r.converged
    assert acc.k == stop_at, f"stopped after check {acc.k}, expected {stop_at}"
    assert r.rel_stderr <= 0.1


@pytest.mark.filterwarnings("ignore::granmc.errors.GranmcWarning")
def test_rtol_not_reached_reports_max_samples(monkeypatch):
    r, acc = _stop(monkeypatch, [0.5, 0.4, 0.3, 0.2, 0.15, 0.12, 0.11], 0.1, max_samples=20_000)
    assert r.stop_reason == "max_samples" and not r.converged
    assert acc.n == 20_000 and r.rel_stderr > 0.1


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::granmc.errors.NegativeWeightWarning")
@pytest.mark.parametrize("sampler, n, nseed, band", [
    ("plain", 1 << 13, 100, (0.75, 1.3)), ("tilted", 1 << 12, 100, (0.75, 1.3)),
    ("rqmc", 1 << 12, 50, (0.7, 1.4)), ("linear-response", 1 << 13, 100, (0.75, 1.3))])
def test_stderr_matches_spread_of_independent_seeds(sampler, n, nseed, band):
    """sample SD over nseed seeds / RMS of the reported SE, per component: a
    bloated (x1.5) or shrunken (x0.67) SE fails.  The SD of 100 values has
    relative sampling error 1/sqrt(2 x 99) = 7%; the per-component band
    [0.75, 1.3] is -3.5/+4.2 sigma of it and the pooled band [0.85, 1.15] about
    +-5 sigma (~10 components).  rqmc (170 ms a run) uses 50 seeds (10%) and
    [0.7, 1.4].  Measured ratios: 0.87-1.21, pooled 0.99-1.07.  Seeds fixed:
    deterministic."""
    NSEED = nseed
    st = state("mixed")
    vals, ses = [], []
    for k in range(NSEED):
        r = estimator.estimate(st, samples=n, seed=50_000 + k, sampler=sampler)
        v, se, _ = r.flat()
        vals.append(v)
        ses.append(se)
    vals, ses = np.array(vals), np.array(ses)
    keep = ses.min(axis=0) > 0
    assert keep.sum() >= 6
    ratio = vals[:, keep].std(axis=0, ddof=1) / np.sqrt(np.mean(ses[:, keep] ** 2, axis=0))
    assert np.all((ratio > band[0]) & (ratio < band[1])), ratio
    pooled = math.sqrt(np.mean(ratio ** 2))
    assert 0.85 < pooled < 1.15, pooled


# ------------------------------------------------------------------ z-scores, exit codes
@pytest.mark.filterwarnings("ignore::granmc.errors.NegativeWeightWarning")
@pytest.mark.parametrize("sampler", ["plain", "tilted", "linear-response"])
def test_z_scores_are_mc_minus_closed_over_se(sampler):
    r = estimator.estimate(state("mixed"), samples=1 << 14, seed=21, sampler=sampler)
    v, se, cf = r.flat()
    z = np.array([*(np.asarray(r.z["P"])[i, j] for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))),
                  *r.z["q"], r.z["gamma"]])
    for i in range(10):
        if se[i] > 0:
            assert z[i] == pytest.approx((v[i] - cf[i]) / se[i], rel=1e-12, abs=1e-12)
        else:
            assert z[i] == 0.0 and v[i] == 0.0
    assert np.any(np.abs(z) > 0.1)          # not trivially zero


# the pure stop rule (estimator.stop_rule), case by case
@pytest.mark.parametrize("kw, want", [
    (dict(n=1000, max_samples=10**6, rel=0.1000001, rtol=0.1), None),
    (dict(n=1000, max_samples=10**6, rel=0.1, rtol=0.1), "rtol"),            # <= rtol stops
    (dict(n=1000, max_samples=10**6, rel=0.0999999, rtol=0.1), "rtol"),
    (dict(n=1000, max_samples=10**6, rel=0.15, rtol=0.1), None),             # 1.5 rtol goes on
    (dict(n=1000, max_samples=10**6, rel=0.0, rtol=0.1), "rtol"),
    (dict(n=10**6 - 1, max_samples=10**6, rel=0.5, rtol=0.1), "max_samples"),
    (dict(n=10**6 - 2, max_samples=10**6, rel=0.5, rtol=0.1), None),
    (dict(n=10**6, max_samples=10**6, rel=0.05, rtol=0.1), "rtol"),          # reached at the cap: converged
    (dict(n=5000, max_samples=10**6, elapsed=0.99, budget=1.0), None),
    (dict(n=5000, max_samples=10**6, elapsed=1.0, budget=1.0), "time_budget"),
    (dict(n=10**6, max_samples=10**6, elapsed=0.5, budget=1.0), "max_samples"),   # a capped time-budget run says so
    # the stop rule's honest numbers: the boundary at rtol,
    # slack above it (a rule that stopped at 2 rtol fails), the cap and the budget
    *[(dict(n=10_000, max_samples=10**9, rel=f * 1e-3, rtol=1e-3), "rtol") for f in (0.5, 1.0)],
    *[(dict(n=10_000, max_samples=10**9, rel=f * 1e-3, rtol=1e-3), None)
      for f in (1.0 + 1e-12, 1.01, 1.5, 1.99, 2.0)],
    (dict(n=10**6, max_samples=10**6, rel=0.1, rtol=1e-3), "max_samples"),
    (dict(n=10**6 - 1, max_samples=10**6, rel=0.1, rtol=1e-3), "max_samples"),    # < 2 left
    (dict(n=10**6 - 2, max_samples=10**6, rel=0.1, rtol=1e-3), None),
    (dict(n=10**6, max_samples=10**6, rel=1e-4, rtol=1e-3), "rtol"),               # reached wins
    (dict(n=100, max_samples=10**6, elapsed=1.0, budget=1.0), "time_budget"),
    (dict(n=100, max_samples=10**6, elapsed=0.5, budget=1.0), None),
])
def test_stop_rule_function(kw, want):
    assert estimator.stop_rule(**kw) == want


def _own(ws):
    """The estimator's own records: the validity report (dense, dilute,
    strong-gradient) is tested in tests/test_validity.py."""
    return [w for w in ws if (w["code"] if isinstance(w, dict) else w.code) not in VALIDITY_CODES]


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
