"""Counter-free, splittable random streams for the numba kernels.

One seed goes in.  Chunk ``j`` of a run gets its own xoshiro256** state,
derived from ``numpy.random.SeedSequence(seed, spawn_key=(j,))`` -- exactly the
state that ``SeedSequence(seed).spawn(j + 1)[j]`` would give -- so a chunk's
numbers depend only on (seed, j), never on which thread runs it or on how many
threads there are.  No RNG state is ever shared between threads.

Normal variates use a 256-layer ziggurat (Marsaglia & Tsang 2000) with 64-bit
draws: 8 bits choose the layer, 1 bit the sign, 52 bits the abscissa.  The
tables are built below from first principles and checked in ``tests/test_rng.py``
(moments, tail probabilities, Kolmogorov-Smirnov).
"""
from __future__ import annotations

import math

import numpy as np

from .._numba import jit, parallel_for
from ..theory.state import check_int

__all__ = ["chunk_states", "run_streams"]   # uniform_array, normal_array: test helpers

# ---------------------------------------------------------------- ziggurat tables
_NLAYER = 256
_R = 3.6541528853610088          # right edge of the base layer for 256 layers


def _build_tables():
    f = lambda x: math.exp(-0.5 * x * x)
    tail = math.sqrt(math.pi / 2.0) * math.erfc(_R / math.sqrt(2.0))
    v = _R * f(_R) + tail                     # area of every layer
    x = np.empty(_NLAYER + 1)
    x[0] = v / f(_R)                           # pseudo-width of the base layer (incl. tail)
    x[1] = _R
    for i in range(1, _NLAYER - 1):
        x[i + 1] = math.sqrt(-2.0 * math.log(f(x[i]) + v / x[i]))
    x[_NLAYER] = 0.0
    scale = 2.0 ** -52
    ki = np.array([int((x[i + 1] / x[i]) * 2.0**52) for i in range(_NLAYER)], dtype=np.uint64)
    wi = x[:_NLAYER] * scale
    fi = np.array([f(xx) for xx in x])        # fi[i] = f(x_i); fi[256] = 1
    top_area = x[_NLAYER - 1] * (1.0 - f(x[_NLAYER - 1]))
    return ki, wi, fi, v, top_area


_KI, _WI, _FI, _V, _TOP_AREA = _build_tables()
_INV_R = 1.0 / _R


# ---------------------------------------------------------------- xoshiro256**
@jit
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@jit
def _next_u64(rng):
    result = _rotl(rng[1] * np.uint64(5), 7) * np.uint64(9)
    t = rng[1] << np.uint64(17)
    rng[2] ^= rng[0]
    rng[3] ^= rng[1]
    rng[1] ^= rng[2]
    rng[0] ^= rng[3]
    rng[2] ^= t
    rng[3] = _rotl(rng[3], 45)
    return result


@jit
def _uniform(rng):
    """Uniform on [0, 1) with 53 random bits."""
    return float(_next_u64(rng) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@jit
def _normal(rng):
    """Standard normal variate, 256-layer ziggurat."""
    while True:
        r = _next_u64(rng)
        idx = int(r & np.uint64(0xFF))
        r >>= np.uint64(8)
        neg = (r & np.uint64(1)) != 0
        rabs = (r >> np.uint64(1)) & np.uint64(0x000FFFFFFFFFFFFF)
        x = float(rabs) * _WI[idx]
        if rabs < _KI[idx]:
            return -x if neg else x
        if idx == 0:
            # tail beyond R (Marsaglia 1964)
            while True:
                xx = -_INV_R * math.log1p(-_uniform(rng))
                yy = -math.log1p(-_uniform(rng))
                if yy + yy > xx * xx:
                    return -(_R + xx) if neg else (_R + xx)
        # wedge between f(x_idx) and f(x_{idx+1})
        if _FI[idx] + _uniform(rng) * (_FI[idx + 1] - _FI[idx]) < math.exp(-0.5 * x * x):
            return -x if neg else x


@jit
def _fill_uniform(rng, out):
    for i in range(out.size):
        out[i] = _uniform(rng)


@jit
def _fill_normal(rng, out):
    for i in range(out.size):
        out[i] = _normal(rng)


def chunk_states(seed: int, start: int, count: int) -> np.ndarray:
    """xoshiro256** states for chunks ``start .. start+count-1`` of ``seed``.

    Returns a (count, 4) uint64 array.  Chunk j's state is
    ``SeedSequence(seed, spawn_key=(j,)).generate_state(4, uint64)``.
    """
    seed = check_int("seed", seed, 0, accept_float=True)
    out = np.empty((count, 4), dtype=np.uint64)
    for i in range(count):
        st = np.random.SeedSequence(int(seed), spawn_key=(start + i,)).generate_state(4, np.uint64)
        if not st.any():  # xoshiro's one forbidden state; probability 2^-256
            st[0] = 1
        out[i] = st
    return out


def run_streams(kernel, states: np.ndarray, counts: np.ndarray, args: tuple,
                widths: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """Run a serial ``nogil`` chunk kernel on every chunk, in parallel.

    Calls ``kernel(rng_j, counts[j], *args, *rows_j)`` for every chunk ``j`` on
    Python threads (:func:`granmc._numba.parallel_for`): ``rng_j`` is a copy of
    ``states[j]`` and ``rows_j`` is row ``j`` of each output, a zero
    ``(nchunk, w)`` float array for every ``w`` in ``widths``.  A chunk reads
    only its own stream and writes only its own rows, so the outputs do not
    depend on the thread count or on the order the chunks ran in.
    """
    nch = states.shape[0]
    out = tuple(np.zeros((nch, w)) for w in widths)
    counts = np.ascontiguousarray(counts, dtype=np.int64)

    def chunk(j):
        kernel(states[j].copy(), counts[j], *args, *(o[j] for o in out))

    parallel_for(chunk, nch)
    return out


def uniform_array(seed: int, n: int, chunk: int = 0) -> np.ndarray:
    """``n`` uniforms from chunk ``chunk`` of ``seed`` (for tests)."""
    rng = chunk_states(seed, chunk, 1)[0].copy()
    out = np.empty(n)
    _fill_uniform(rng, out)
    return out


def normal_array(seed: int, n: int, chunk: int = 0) -> np.ndarray:
    """``n`` standard normals from chunk ``chunk`` of ``seed`` (for tests)."""
    rng = chunk_states(seed, chunk, 1)[0].copy()
    out = np.empty(n)
    _fill_normal(rng, out)
    return out
