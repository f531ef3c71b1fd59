"""The random streams: distributions, independence, determinism."""
import numpy as np
import pytest
from scipy import stats

from granmc.integrals import rng
import math
from granmc.integrals import samplers
from conftest import state


def test_normal_distribution():
    x = rng.normal_array(11, 2_000_000)
    n = x.size
    assert abs(x.mean()) < 4 / np.sqrt(n)
    assert abs(x.var() - 1) < 4 * np.sqrt(2 / n)
    assert abs(stats.skew(x)) < 4 * np.sqrt(6 / n)
    assert abs(stats.kurtosis(x)) < 4 * np.sqrt(24 / n)
    assert stats.kstest(x[:200_000], "norm").pvalue > 1e-4
    # the tail beyond the ziggurat's base edge is sampled at the right rate
    p = 2 * stats.norm.sf(rng._R)
    cnt = np.sum(np.abs(x) > rng._R)
    assert abs(cnt - n * p) < 5 * np.sqrt(n * p)
    p4 = 2 * stats.norm.sf(4.5)
    assert abs(np.sum(np.abs(x) > 4.5) - n * p4) < 5 * np.sqrt(n * p4) + 2


def test_ziggurat_tables_consistent():
    # every layer has the same area, including the top one
    assert rng._TOP_AREA == pytest.approx(rng._V, rel=1e-9)


def test_uniform_distribution():
    u = rng.uniform_array(5, 500_000)
    assert u.min() >= 0 and u.max() < 1
    assert stats.kstest(u, "uniform").pvalue > 1e-4


def test_streams_deterministic_and_distinct():
    a = rng.normal_array(3, 1000, chunk=7)
    b = rng.normal_array(3, 1000, chunk=7)
    c = rng.normal_array(3, 1000, chunk=8)
    d = rng.normal_array(4, 1000, chunk=7)
    np.testing.assert_array_equal(a, b)
    assert abs(np.corrcoef(a, c)[0, 1]) < 0.15 and abs(np.corrcoef(a, d)[0, 1]) < 0.15
    # chunk j's state equals SeedSequence.spawn's j-th child
    child = np.random.SeedSequence(3).spawn(9)[8]
    np.testing.assert_array_equal(rng.chunk_states(3, 8, 1)[0], child.generate_state(4, np.uint64))


def test_seed_validation():
    with pytest.raises(ValueError, match="seed"):
        rng.chunk_states(-1, 0, 1)


def test_chunk_streams_are_the_spawned_children_and_distinct():
    """chunk_states(seed, start, count) gives, for every chunk j, exactly the
    state of SeedSequence(seed).spawn(...)[j], and no two chunks share one."""
    import numpy as np
    from granmc.integrals.rng import chunk_states
    for seed in (0, 7, 2**40 + 3):
        st = chunk_states(seed, 5, 64)
        children = np.random.SeedSequence(seed).spawn(69)[5:]
        for j, child in enumerate(children):
            np.testing.assert_array_equal(st[j], child.generate_state(4, np.uint64))
        assert len({tuple(row) for row in st}) == 64
        # a run cut differently sees the same streams
        np.testing.assert_array_equal(chunk_states(seed, 0, 69)[5:], st)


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


@pytest.mark.slow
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
