"""The Monte Carlo engine: chunked random streams, sums, standard errors, stopping.

Every Monte Carlo integral of granmc -- the collision integrals P (28), q (30),
gamma (32) of :mod:`granmc.integrals.estimator` and the bumpy-wall integrals of
:mod:`granmc.integrals.wall` -- runs here.  What an integral contributes is a
*chunk kernel*; what this module adds is the same for all of them:

Streams.  One ``seed`` in.  A run is cut into chunks of :data:`CHUNK` samples
and chunk ``j`` draws from its own stream, ``SeedSequence(seed, spawn_key=(j,))``
(:func:`granmc.integrals.rng.chunk_states`); a :class:`ChunkedMC` started at
``stream`` uses chunk indices ``stream, stream + 1, ...`` over all its batches,
so batches and terms never share a stream.  The chunk sums are added in chunk
order after each parallel call, so a seed gives the same bits on any number of
threads.

Kernel calls.  A long run is a sequence of kernel calls of ``group_chunks``
chunks (at least ``thread_chunks`` per thread) that return to Python in
between: Ctrl-C (``KeyboardInterrupt``) is honoured there and progress is
reported there.  The cut changes no number (chunk ``j``'s stream and the
summation order are fixed).

Error bars.  A :class:`ChunkedMC` keeps the sums and sums of squares of its
integrands: the mean, and the standard error from the per-sample variance
(ddof 1) over sqrt(N).  Independent terms of one integral (disjoint streams)
add their means and their variances (:func:`combine`).

Stopping.  :class:`Sampling` runs a list of integrals (anything that follows
:class:`Integral`, e.g. randomized QMC too) for a fixed count, to a relative
standard error ``rtol`` or for a ``time_budget`` (:func:`stop_rule`), inside one
scope that sets numba's thread count and restores it, shows progress, and times
the sampling apart from numba's compilation.
"""
from __future__ import annotations

import math
import sys
import time
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from .._numba import compile_seconds, get_threads, set_threads
from .rng import chunk_states

__all__ = ["CHUNK", "GROUP_CHUNKS", "THREAD_CHUNKS", "PROGRESS_DELAY", "Integral", "ChunkedMC",
           "Progress", "Sampling", "chunk_counts", "combine", "max_rel", "projected_samples", "stop_rule"]

CHUNK = 1 << 15
# chunks per kernel call: ~0.1 s each on one thread for the slowest MC kernel
# (2^18 tilted samples), 0.3 s on a loaded machine, so Ctrl-C is honoured within
# about a second; at least THREAD_CHUNKS per thread so every thread is busy
GROUP_CHUNKS = 8
THREAD_CHUNKS = 4
PROGRESS_DELAY = 2.0     # seconds of sampling before a progress bar appears

#: ``kernel(states, counts) -> (sums, sqs, tallies)``: per-chunk rows for the
#: chunks whose stream states and sample counts are given; ``tallies`` is
#: ``None`` for an integral that keeps none
ChunkKernel = Callable[[np.ndarray, np.ndarray], tuple]


@runtime_checkable
class Integral(Protocol):
    """What :class:`Sampling` needs of one integral (one set of sums).

    ``order``: the standard error falls as N^-order; ``max_growth``: one
    adaptive step may grow the samples this much; ``tick``: called with the
    samples done after every kernel call (set by :class:`Sampling`).
    """

    order: float
    max_growth: int
    tick: Callable[[int], None] | None

    @property
    def n(self) -> int:
        """Samples (points) taken so far."""

    def run(self, nsamples: int) -> None:
        """Take ``nsamples`` more (a point set may round up: :meth:`points_after`)."""

    def mean_se(self) -> tuple[np.ndarray, np.ndarray]:
        """The estimate and its standard error, per output."""

    def points_after(self, nsamples: int) -> int:
        """:attr:`n` after ``run(nsamples)``."""

    def first_batch_within(self, nsamples: int, max_samples: int) -> int:
        """The first batch: ``nsamples``, or less where running it would pass
        ``max_samples`` after rounding (a cap is honoured, never rounded past)."""


def chunk_counts(nsamples: int, first: int = 0, last: int | None = None) -> np.ndarray:
    """Samples per chunk of a run of ``nsamples``: :data:`CHUNK` each, the rest last;
    chunks ``first`` to ``last`` (exclusive; default: to the end) only, so that a
    run of 1e15 samples does not hold a count per chunk (227 GB) at once."""
    nch = -(-nsamples // CHUNK)
    last = nch if last is None else min(last, nch)
    counts = np.full(max(last - first, 0), CHUNK, dtype=np.int64)
    if last == nch and counts.size:
        counts[-1] = nsamples - CHUNK * (nch - 1)
    return counts


class ChunkedMC:
    """Running sums of one Monte Carlo integral over chunked random streams.

    Parameters
    ----------
    kernel : callable
        ``kernel(states, counts) -> (sums, sqs, tallies)``, per-chunk rows
        (``(nchunk, nout)``, ``(nchunk, nout)``, ``(nchunk, ntally)`` or
        ``None``), e.g. :func:`granmc.integrals.rng.run_streams` over a numba
        chunk kernel.
    seed : int
        The seed every stream is spawned from.
    stream : int
        First chunk index: integrals with disjoint index ranges are independent.
    nout, ntally : int
        Outputs summed with their squares; tallies summed alone.
    group_chunks, thread_chunks : int, optional
        The cut into kernel calls (module docstring; default :data:`GROUP_CHUNKS`,
        :data:`THREAD_CHUNKS` when the integral is made); no number depends on it.
    """

    order = 0.5
    max_growth = 5

    def __init__(self, kernel: ChunkKernel, seed: int, stream: int = 0, *, nout: int,
                 ntally: int = 0, group_chunks: int | None = None,
                 thread_chunks: int | None = None):
        self.kernel, self.seed, self.stream = kernel, seed, stream
        self.group_chunks = GROUP_CHUNKS if group_chunks is None else group_chunks
        self.thread_chunks = THREAD_CHUNKS if thread_chunks is None else thread_chunks
        self.nchunks = 0
        self.n = 0
        self.sum = np.zeros(nout)
        self.sum2 = np.zeros(nout)
        self.tally = np.zeros(ntally)
        self.tick = None

    def run(self, nsamples: int) -> None:
        """Take ``nsamples`` more samples, in the next chunks of the stream sequence."""
        nch = -(-nsamples // CHUNK)
        group = max(self.group_chunks, self.thread_chunks * get_threads())
        for g0 in range(0, nch, group):
            g1 = min(nch, g0 + group)
            states = chunk_states(self.seed, self.stream + self.nchunks + g0, g1 - g0)
            counts = chunk_counts(nsamples, g0, g1)
            sums, sqs, tallies = self.kernel(states, counts)
            for j in range(g1 - g0):      # fixed order: thread-count independent
                self.sum += sums[j]
                self.sum2 += sqs[j]
                if tallies is not None:
                    self.tally += tallies[j]
            if self.tick is not None:
                self.tick(int(counts.sum()))
        self.nchunks += nch
        self.n += nsamples

    def mean_se(self) -> tuple[np.ndarray, np.ndarray]:
        """Sample mean and its standard error, sqrt(s^2 / N) with the unbiased s^2."""
        n = self.n
        mean = self.sum / n
        var = np.maximum(self.sum2 / n - mean * mean, 0.0) * (n / max(n - 1, 1))
        return mean, np.sqrt(var / n)

    def points_after(self, nsamples: int) -> int:
        return self.n + nsamples          # exactly: MC never rounds a count

    def first_batch_within(self, nsamples: int, max_samples: int) -> int:
        return nsamples


def combine(accs: list[Integral]) -> tuple[np.ndarray, np.ndarray]:
    """Sum of independent terms: means add, variances add."""
    v = 0.0
    var = 0.0
    for a in accs:
        m, se = a.mean_se()
        v = v + m
        var = var + se * se
    return v, np.sqrt(var)


def max_rel(v: np.ndarray, se: np.ndarray, active: np.ndarray) -> float:
    """Largest SE/|v| over the ``active`` components.  A component with SE
    exactly 0 (e.g. a value that underflows to 0) cannot improve and counts as 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(active & (se > 0), se / np.abs(v), 0.0)
    return float(np.max(r))


def stop_rule(n: int, max_samples: int, *, rel: float | None = None, rtol: float | None = None,
              elapsed: float | None = None, budget: float | None = None) -> str | None:
    """The stop rule of the adaptive loop, as a pure function.

    After ``n`` samples, with largest relative SE ``rel`` (``rtol`` runs) or
    ``elapsed`` seconds (``time_budget`` runs), return why to stop, or ``None``
    to go on:

    * ``"rtol"`` exactly when ``rel <= rtol``;
    * ``"time_budget"`` when ``elapsed >= budget``;
    * ``"max_samples"`` when fewer than 2 samples are left below ``max_samples``
      (for either kind of run; for an ``rtol`` run this means not converged).
    """
    if rtol is not None and rel <= rtol:
        return "rtol"
    if budget is not None and elapsed >= budget:
        return "time_budget"
    if max_samples - n < 2:
        return "max_samples"
    return None


def allocate_and_run(accs: list[Integral], total: int, pilot: bool | None) -> None:
    """Split ``total`` new samples over the terms.

    With one term it all goes there.  With several, term t gets a share
    proportional to max_i (s_ti / |v_i|), its largest per-sample relative
    standard deviation over the components (estimated from a pilot): each term
    is sized for the component it matters most to.  (A strict Neyman split for
    the single worst component was tried and rejected: it sends whole batches
    to one term while the worst component alternates, and overshot the target
    by 10x in samples on a case with both gradients.)
    """
    if len(accs) == 1:
        accs[0].run(total)
        return
    if pilot is None or any(a.n == 0 for a in accs):
        n0 = max(2, min(total // (4 * len(accs)), 1 << 16))
        for a in accs:
            a.run(n0)
        total -= n0 * len(accs)
        if total <= 0:
            return
    v, _ = combine(accs)
    sd = []
    for a in accs:
        _, se = a.mean_se()
        sd.append(se * math.sqrt(a.n))
    sd = np.array(sd)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(np.abs(v) > 0, sd / np.abs(v), 0.0)
    share = np.nan_to_num(rel.max(axis=1), nan=0.0, posinf=0.0)
    if share.sum() == 0:
        share = np.ones(len(accs))
    share = share / share.sum()
    ns = np.floor(total * share).astype(np.int64)
    ns[int(np.argmax(share))] += total - int(ns.sum())    # exactly ``total`` in all
    for a, n in zip(accs, ns):
        if n >= 2:
            a.run(int(n))


class Progress:
    """Progress of one run: a tqdm bar on a terminal's stderr (``progress=True``),
    a callable ``progress(done, total)``, or nothing.  The bar is created at the
    first tick (after any compilation, so its rate is the sampling rate) and
    shown only after :data:`PROGRESS_DELAY` s: short runs print nothing."""

    def __init__(self, progress, total: int | None, label: str = "granmc"):
        self.done, self.total, self.label = 0, total, label
        self.fn = progress if callable(progress) else None
        self.want_bar = (progress is True and hasattr(sys.stderr, "isatty")
                         and sys.stderr.isatty())
        self.bar = None

    def tick(self, n: int) -> None:
        self.done += n
        if self.want_bar:
            if self.bar is None:
                from tqdm import tqdm
                self.bar = tqdm(total=self.total, initial=self.done - n, unit="sample",
                                unit_scale=True, delay=PROGRESS_DELAY, file=sys.stderr,
                                leave=False, desc=self.label, dynamic_ncols=True)
            self.bar.update(n)
        if self.fn is not None:
            self.fn(self.done, self.total)

    def note(self, rel, rtol) -> None:
        if self.bar is not None and rel is not None and rtol is not None:
            self.bar.set_postfix_str(f"max rel SE {rel:.2g} -> {rtol:g}", refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Sampling:
    """The scope of one Monte Carlo run (a context manager).

    On entry numba's thread count is set to ``threads`` (``None``: unchanged)
    and the clocks start; on exit, normal or not, the thread count is restored,
    the progress bar closed, and :attr:`seconds` (the wall time, without
    compilation) and :attr:`compile_seconds` (numba compiling inside the scope)
    are set.  :meth:`sample` runs the integrals.

    Parameters
    ----------
    threads : int, optional
    progress : bool or callable
        As :class:`Progress`; ``total`` is the fixed sample count (``None`` for
        adaptive runs), ``label`` the bar's text.
    """

    def __init__(self, threads: int | None = None, progress=False, total: int | None = None,
                 label: str = "granmc"):
        self.threads = threads
        self.progress = Progress(progress, total, label)
        self.seconds = self.compile_seconds = 0.0

    def __enter__(self) -> Sampling:
        self._prev = set_threads(self.threads)
        self._c0 = compile_seconds()
        self._t0 = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        set_threads(self._prev)
        self.progress.close()
        self.compile_seconds = compile_seconds() - self._c0
        # compilation is reported apart: it happens once per machine, not per run
        self.seconds = max(time.perf_counter() - self._t0 - self.compile_seconds, 0.0)

    def elapsed(self) -> float:
        """Seconds since entry, without compilation."""
        return time.perf_counter() - self._t0 - (compile_seconds() - self._c0)

    def sample(self, accs: list[Integral], *, samples: int | None = None,
               rtol: float | None = None, time_budget: float | None = None,
               max_samples: int | None = None, batch: int | None = None,
               active: np.ndarray | None = None, scale: np.ndarray | float = 1.0) -> str:
        """Run ``accs`` (independent terms of one integral) and return why it
        stopped: ``"samples"`` for a fixed count ``samples`` (split by
        :func:`allocate_and_run`); else, from a first batch of ``batch``, batch
        by batch until :func:`stop_rule` says ``"rtol"`` (the ``active``
        outputs of ``scale`` times the combined estimate all within ``rtol``),
        ``"time_budget"`` or ``"max_samples"``."""
        for a in accs:
            a.tick = self.progress.tick
        if samples is not None:
            allocate_and_run(accs, samples, None)
            return "samples"
        if max_samples is None or batch is None or (rtol is not None and active is None):
            raise ValueError("an adaptive run needs max_samples, batch and (for rtol) active")
        first = min(batch, max_samples)
        for a in accs:
            first = a.first_batch_within(first, max_samples)
        allocate_and_run(accs, first, None)
        while True:
            v, se = combine(accs)
            v, se = v * scale, se * scale
            n = sum(a.n for a in accs)
            elapsed = self.elapsed()
            rel = max_rel(v, se, active) if rtol is not None else None
            self.progress.note(rel, rtol)
            reason = stop_rule(n, max_samples, rel=rel, rtol=rtol, elapsed=elapsed,
                               budget=time_budget)
            if reason is not None:
                return reason
            step = min(_next_step(accs, n, rel, rtol, elapsed, time_budget), max_samples - n)
            if any(a.points_after(step) > max_samples for a in accs):
                return "max_samples"        # a point set's next size would pass the cap
            allocate_and_run(accs, step, True)


def projected_samples(accs, n: int, rel: float, rtol: float) -> tuple[float, float]:
    """``(samples, order)``: the total count at which the largest relative SE,
    ``rel`` after ``n`` samples, falls to ``rtol`` by the SE's N^-order law
    (the slowest-converging integral of ``accs`` sets the order)."""
    order = min(a.order for a in accs)
    return n * (rel / rtol) ** (1.0 / order), order


def _next_step(accs, n, rel, rtol, elapsed, budget) -> int:
    """Samples of the next adaptive batch: what the SE's N^-order law predicts
    for ``rtol`` (5% over, at least n/4 and a chunk, at most ``max_growth``-fold),
    or what the measured rate fills of the ``budget`` (at most 4-fold)."""
    if rtol is not None:
        want = projected_samples(accs, n, rel, rtol)[0] * 1.05 if math.isfinite(rel) else 4 * n
        return int(min(max(want - n, n // 4, CHUNK), (min(a.max_growth for a in accs) - 1) * n))
    rate = n / max(elapsed, 1e-9)
    return int(min(max((budget - elapsed) * rate, CHUNK), 4 * n))
