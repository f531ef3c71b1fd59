"""Deterministic guards (issue 7, section 6): tests that fail on a planted bug
by construction, not by an unlucky seed.

* RNG streams: the exact SeedSequence construction of every chunk state, and
  the streams an estimate actually hands to the kernels (distinct within a
  call, across batches and across linear-response terms).
* CLI plumbing: every ``granmc estimate`` flag as it arrives in the estimator
  call and in ``inputs`` of --json, and a non-zero q against its closed form.
* The rtol stop rule, with a scripted accumulator (no randomness at all).
* SE calibration: the reported SE against the spread of independent seeds.
"""
import io
import contextlib
import json
import math

import numpy as np
import pytest

import granmc as g
from granmc.integrals import estimator, rng, samplers

from conftest import state


# ------------------------------------------------------------------ RNG streams
@pytest.mark.parametrize("seed, start, count", [(0, 0, 5), (12345, 3, 7), (2**40 + 1, 1 << 40, 3)])
def test_chunk_states_are_the_spawned_seed_sequences(seed, start, count):
    out = rng.chunk_states(seed, start, count)
    assert out.shape == (count, 4) and out.dtype == np.uint64
    for i in range(count):
        want = np.random.SeedSequence(seed, spawn_key=(start + i,)).generate_state(4, np.uint64)
        np.testing.assert_array_equal(out[i], want)
    if start < 64:
        kids = np.random.SeedSequence(seed).spawn(start + count)
        for i in range(count):
            np.testing.assert_array_equal(out[i], kids[start + i].generate_state(4, np.uint64))
    assert len({tuple(r) for r in out.tolist()}) == count            # pairwise distinct


def test_chunk_states_depend_on_seed_and_start():
    a = rng.chunk_states(5, 0, 4)
    assert not np.array_equal(a, rng.chunk_states(6, 0, 4))
    np.testing.assert_array_equal(rng.chunk_states(5, 2, 2), a[2:])


def test_each_chunk_runs_its_own_stream():
    """run_chunks: chunk j's sums are those of state j alone (a kernel reusing
    state 0, or a shared state, fails)."""
    from granmc.theory.f2 import pair_model
    model = pair_model(state("mixed"))
    st = rng.chunk_states(9, 0, 3)
    counts = np.full(3, 500)
    sums, sqs, _ = samplers.run_chunks(st, counts, samplers.KIND_PLAIN, model)
    assert len({tuple(r) for r in sums.tolist()}) == 3
    for j in range(3):
        one, _, _ = samplers.run_chunks(st[j:j + 1].copy(), counts[j:j + 1], samplers.KIND_PLAIN, model)
        np.testing.assert_array_equal(one[0], sums[j])


def _capture_states(monkeypatch):
    seen = []
    real = samplers.run_chunks

    def spy(states, counts, *a, **kw):
        seen.append((states.copy(), np.array(counts)))
        return real(states, counts, *a, **kw)

    monkeypatch.setattr(samplers, "run_chunks", spy)
    return seen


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


# ------------------------------------------------------------------ CLI plumbing
def _main_json(argv):
    from granmc.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    assert rc == 0, err.getvalue()
    return json.loads(out.getvalue())


def test_cli_every_state_flag_arrives_in_inputs():
    d = _main_json(["estimate", "--nu", "0.37", "--e", "0.61", "--alpha", "1.7", "--T", "2.3",
                    "--grad-u", "0.011,0.012,0.013;0.021,0.022,0.023;0.031,0.032,0.033",
                    "--grad-T", "0.041,-0.042,0.043", "--sigma", "1.3", "--mass", "0.7",
                    "--samples", "3e4", "--seed", "13", "--sampler", "importance", "--json"])
    i = d["inputs"]
    assert (i["nu"], i["e"], i["alpha"], i["T"], i["sigma"], i["mass"]) == (0.37, 0.61, 1.7, 2.3, 1.3, 0.7)
    assert i["grad_u"] == [[0.011, 0.012, 0.013], [0.021, 0.022, 0.023], [0.031, 0.032, 0.033]]
    assert i["grad_T"] == [0.041, -0.042, 0.043]
    assert i["grad_nu"] == [0.0, 0.0, 0.0]
    assert d["samples"] == 30000 and d["seed"] == 13 and d["sampler"] == "importance" and d["f2"] == "linear"


def test_cli_grad_nu_arrives_in_inputs_with_the_exact_f2():
    d = _main_json(["estimate", "--shear", "0.05", "--grad-T", "0.01,0.02,0.03",
                    "--grad-nu", "0.004,-0.005,0.006", "--f2", "exact", "--samples", "2e4", "--json"])
    i = d["inputs"]
    assert i["grad_nu"] == [0.004, -0.005, 0.006] and i["grad_T"] == [0.01, 0.02, 0.03]
    assert i["grad_u"] == [[0.0, 0.0, 0.05], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    assert d["f2"] == "exact" and d["sampler"] == "plain"


def test_cli_run_flags_reach_the_estimator(monkeypatch):
    import granmc.integrals.estimator as cli_est   # StateProblem.run calls it
    calls = []
    real = cli_est.estimate

    def spy(st, **kw):
        calls.append((st, kw))
        return real(st, **{**kw, "threads": None})

    monkeypatch.setattr(cli_est, "estimate", spy)
    _main_json(["estimate", "--rtol", "0.2", "--max-samples", "70000", "--seed", "5", "--threads", "1",
                "--sampler", "plain", "--json"])
    _main_json(["estimate", "--time-budget", "0.05", "--max-samples", "60000", "--json"])
    (_, a), (_, b) = calls
    assert a["rtol"] == 0.2 and a["max_samples"] == 70000 and a["seed"] == 5 and a["threads"] == 1
    assert a["sampler"] == "plain" and a.get("samples") is None and a.get("time_budget") is None
    assert b["time_budget"] == 0.05 and b["max_samples"] == 60000 and b.get("rtol") is None


def test_cli_nonzero_q_matches_its_closed_form():
    """q = -kappa grad T (41) with kappa computed here from its definition, not
    read back: a swapped --grad-T/--grad-nu gives q = 0 and fails."""
    nu, e, T, s, m, gT = 0.35, 0.7, 2.0, 1.0, 1.0, np.array([0.05, -0.02, 0.1])
    d = _main_json(["estimate", "--nu", str(nu), "--e", str(e), "--alpha", "1.5", "--T", str(T),
                    "--grad-T", "0.05,-0.02,0.1", "--samples", "1e6", "--seed", "11", "--json"])
    g0 = (1 - nu / 2) / (1 - nu) ** 3
    rho = m * 6 * nu / (math.pi * s ** 3)
    kappa = 2 * rho * nu * g0 * s * (1 + e) * math.sqrt(T / math.pi)
    q_cf = -kappa * gT
    np.testing.assert_allclose(d["closed_form"]["q"], q_cf, rtol=1e-12)
    q, se = np.array(d["q"]), np.array(d["q_stderr"])
    assert np.all(np.abs(q_cf) > 20 * se)            # the comparison has power
    assert np.all(np.abs(q - q_cf) <= 5 * se)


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


# ------------------------------------------------------------------ SE calibration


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


def test_bug_is_exit_70_bad_input_is_exit_2(monkeypatch):
    from granmc import cli
    import granmc.integrals.estimator as cli_est   # StateProblem.run calls it

    def boom(*a, **k):
        raise ZeroDivisionError("planted")

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        assert cli.main(["estimate", "--nu", "2"]) == 2
        monkeypatch.setattr(cli_est, "estimate", boom)
        assert cli.main(["estimate", "--samples", "100"]) == 70
        monkeypatch.setattr(cli_est, "estimate", lambda *a, **k: (_ for _ in ()).throw(ValueError("internal")))
        assert cli.main(["estimate", "--samples", "100"]) == 70     # a bare ValueError is a bug, not bad input
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    assert lines[0].startswith("granmc: error:") and "bug" in lines[1] and "bug" in lines[2]


def test_ziggurat_tail_is_the_normal_tail():
    """The tail branch (|x| > R, ~2.6e-4 of the draws) has the distribution of
    the normal tail: KS against the truncated normal on ~1000 tail draws, and
    the mean excess E[|x| - R | |x| > R] = phi(R)/Q(R) - R within 5 SE.  A tail
    shortened or stretched by any factor fails (the counts beyond 4.5 in
    test_rng are too few to see it)."""
    from scipy import stats
    x = np.abs(rng.normal_array(17, 4_000_000))
    t = x[x > rng._R]
    assert t.size > 800
    assert stats.kstest(t, stats.truncnorm(rng._R, np.inf).cdf).pvalue > 1e-6
    excess = stats.norm.pdf(rng._R) / stats.norm.sf(rng._R) - rng._R
    sd = stats.truncnorm(rng._R, np.inf).std()
    assert abs((t - rng._R).mean() - excess) <= 5 * sd / math.sqrt(t.size)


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
    (dict(n=10**6, max_samples=10**6, elapsed=0.5, budget=1.0), "max_samples"),
])
def test_stop_rule_function(kw, want):
    assert estimator.stop_rule(**kw) == want
