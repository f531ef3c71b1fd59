"""granmc.integrals.engine: the one Monte Carlo engine of the estimator and the
wall integrals -- chunk streams, sums, standard errors, the cut into kernel
calls, the thread scope -- checked on a toy integral whose every sample is known."""
from __future__ import annotations

import numba
import numpy as np
import pytest

from granmc.integrals import engine, rng
from granmc.integrals.engine import CHUNK, ChunkedMC, Integral, Sampling
from granmc.integrals.wall import WallGeometry, wall_mc


def _toy(states, counts):
    """Per chunk: x ~ U[0, 1) from the chunk's stream; outputs (x, x^2), tally (x < 1/2, all)."""
    n = states.shape[0]
    sums, sqs, tal = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, 2))
    for j in range(n):
        x = np.empty(int(counts[j]))
        rng._fill_uniform(states[j].copy(), x)
        f = np.stack([x, x * x], axis=1)
        sums[j], sqs[j] = f.sum(axis=0), (f * f).sum(axis=0)
        tal[j] = (x < 0.5).sum(), x.size
    return sums, sqs, tal


def _acc(seed, stream=0, **cut):
    return ChunkedMC(_toy, seed, stream, nout=2, ntally=2, **cut)


def _samples(seed, chunks):
    """The toy's samples, drawn directly: chunk index -> count."""
    x = np.concatenate([rng.uniform_array(seed, n, chunk=j) for j, n in chunks])
    return np.stack([x, x * x], axis=1)


def test_mean_se_and_tally_are_those_of_the_samples_over_batches_and_streams():
    """Two batches from stream 5: chunks 5, 6 (CHUNK, 3), then 7, 8, 9 (CHUNK, CHUNK, 2);
    the mean, the SE sqrt(s^2/N) with ddof 1 and the tally are those of exactly those samples."""
    acc = _acc(11, 5)
    acc.run(CHUNK + 3)
    acc.run(2 * CHUNK + 2)
    f = _samples(11, [(5, CHUNK), (6, 3), (7, CHUNK), (8, CHUNK), (9, 2)])
    mean, se = acc.mean_se()
    assert acc.n == f.shape[0] and acc.nchunks == 5
    np.testing.assert_allclose(mean, f.mean(axis=0), rtol=1e-12)
    np.testing.assert_allclose(se, f.std(axis=0, ddof=1) / np.sqrt(f.shape[0]), rtol=1e-9)
    assert acc.tally.tolist() == [float((f[:, 0] < 0.5).sum()), float(f.shape[0])]


def test_the_cut_into_kernel_calls_changes_no_bit_and_ticks_count_every_sample():
    n = 9 * CHUNK + 7
    runs = []
    for group, per_thread in ((1, 1), (3, 1), (engine.GROUP_CHUNKS, engine.THREAD_CHUNKS)):
        ticks = []
        acc = _acc(4, group_chunks=group, thread_chunks=per_thread)
        acc.tick = ticks.append
        acc.run(n)
        calls = -(-10 // max(group, per_thread * numba.get_num_threads()))
        assert sum(ticks) == n and len(ticks) == calls
        runs.append((acc.sum, acc.sum2, acc.tally))
    for r in runs[1:]:
        for a, b in zip(runs[0], r):
            assert np.array_equal(a, b)


def test_combine_adds_means_and_variances():
    a = _acc(1, 0)
    b = _acc(1, 1 << 40)
    a.run(3000)
    b.run(5000)
    (ma, sa), (mb, sb) = a.mean_se(), b.mean_se()
    v, se = engine.combine([a, b])
    np.testing.assert_array_equal(v, ma + mb)
    np.testing.assert_array_equal(se, np.sqrt(sa * sa + sb * sb))


def test_every_integral_follows_the_protocol():
    from granmc.integrals.estimator import _Accumulator, _RQMCAccumulator
    from granmc.integrals.samplers import KIND_SYMMETRIC
    from granmc.theory.f2 import pair_model
    from granmc.theory.state import FlowState
    m = pair_model(FlowState(nu=0.3, e=0.8))
    for acc in (_acc(0), _Accumulator(m, KIND_SYMMETRIC, 0, 0, {}),
                _RQMCAccumulator(m, 0)):
        assert isinstance(acc, Integral)
    mc = _acc(0)
    mc.run(100)
    assert mc.points_after(50) == 150 and mc.first_batch_within(70, 80) == 70


def test_fixed_count_split_and_adaptive_stop():
    acc = _acc(2)
    with Sampling() as run:
        assert run.sample([acc], samples=12345) == "samples"
    assert acc.n == 12345 and run.seconds >= 0.0
    acc = _acc(2)
    with Sampling() as run:
        stop = run.sample([acc], rtol=1e-3, max_samples=1 << 30, batch=CHUNK,
                          active=np.array([True, True]))
    mean, se = acc.mean_se()
    assert stop == "rtol" and np.max(se / mean) <= 1e-3
    acc = _acc(2)
    with Sampling() as run:
        stop = run.sample([acc], rtol=1e-6, max_samples=3 * CHUNK, batch=CHUNK,
                          active=np.array([True, True]))
    assert stop == "max_samples" and acc.n == 3 * CHUNK


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                    reason="needs 2 numba threads to see a thread count restored")
def test_the_scope_restores_the_thread_count_after_an_error_and_for_the_wall():
    numba.set_num_threads(2)

    def boom(states, counts):
        assert numba.get_num_threads() == 1
        raise RuntimeError("boom")
    with pytest.raises(RuntimeError, match="boom"):
        with Sampling(threads=1) as run:
            run.sample([ChunkedMC(boom, 0, nout=1)], samples=10)
    assert numba.get_num_threads() == 2
    wall_mc(WallGeometry(1.0, 1.0, "square"), 0.3, 0.9, samples=5000, threads=1)
    assert numba.get_num_threads() == 2


def test_wall_mc_cut_finest_gives_the_same_bits(monkeypatch):
    """The wall integrals run on the engine: one chunk per kernel call (the finest
    cut, as Ctrl-C sees it) gives the numbers of the default cut."""
    g = WallGeometry(1.0, 1.3, "square")
    a = wall_mc(g, 0.8, 0.9, samples=5 * CHUNK + 11, seed=3)
    monkeypatch.setattr(engine, "GROUP_CHUNKS", 1)
    monkeypatch.setattr(engine, "THREAD_CHUNKS", 1)
    b = wall_mc(g, 0.8, 0.9, samples=5 * CHUNK + 11, seed=3)
    assert np.array_equal(a.values, b.values) and np.array_equal(a.stderr, b.stderr)


def test_chunk_counts_by_piece_are_the_whole_runs():
    """The counts of a run, taken a group of chunks at a time (as ChunkedMC.run
    takes them, so that 1e15 samples do not hold 3e10 counts at once), are the
    whole run's: CHUNK each, the rest in the last chunk."""
    from granmc.integrals.engine import chunk_counts
    for n in (2, CHUNK - 1, CHUNK, CHUNK + 1, 5 * CHUNK, 7 * CHUNK + 3):
        whole = chunk_counts(n)
        assert whole.sum() == n and np.all(whole[:-1] == CHUNK) and 0 < whole[-1] <= CHUNK
        pieces = np.concatenate([chunk_counts(n, g, g + 3) for g in range(0, whole.size, 3)])
        assert np.array_equal(pieces, whole)
    huge = 10 ** 15
    nch = -(-huge // CHUNK)
    assert chunk_counts(huge, 0, 8).tolist() == [CHUNK] * 8
    assert chunk_counts(huge, nch - 2).tolist() == [CHUNK, huge - CHUNK * (nch - 1)]
