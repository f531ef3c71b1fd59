"""Scrambled Sobol' points for the RQMC estimate: scipy's own LMS + digital
shift construction (30 bits) without its engine objects, and the in-kernel
point generation in scipy's Gray-code order.  Used by
:mod:`granmc.integrals.qmc`; tests/test_qmc.py checks the tables and
the points against scipy's ``Sobol`` bit for bit."""
from __future__ import annotations

import functools

import numpy as np

from .._numba import jit

__all__ = ["sobol_points", "BITS"]

BITS = 30
_SCALE = 1.0 / float(1 << BITS)

@jit
def _ctz(i):
    """Number of trailing zero bits of i > 0."""
    c = 0
    while (i & 1) == 0:
        i >>= 1
        c += 1
    return c


@jit
def _sobol_block_start(sv, shift, i0, q):
    """Sobol' integers of point i0 in scipy's Gray-code order: shift XOR the
    direction numbers of the set bits of gray(i0) = i0 ^ (i0 >> 1)."""
    d = sv.shape[0]
    for j in range(d):
        q[j] = shift[j]
    gi = i0 ^ (i0 >> 1)
    b = 0
    while gi > 0:
        if gi & 1:
            for j in range(d):
                q[j] ^= sv[j, b]
        gi >>= 1
        b += 1


@jit
def _fill_points(sv, shift, n, out):
    """Points 0..n-1 of the scrambled Sobol' sequence, cell-centred (for tests)."""
    d = sv.shape[0]
    q = np.empty(d, dtype=np.int64)
    _sobol_block_start(sv, shift, 0, q)
    for i in range(n):
        for j in range(d):
            out[i, j] = (q[j] + 0.5) * _SCALE
        if i + 1 < n:
            c = _ctz(i + 1)
            for j in range(d):
                q[j] ^= sv[j, c]



def _child(seed: int, r: int) -> np.random.SeedSequence:
    """A fresh copy of ``SeedSequence(seed).spawn(r + 1)[r]``."""
    return np.random.SeedSequence(seed, spawn_key=(r,))


def _sobol(d: int, seed: int, r: int):
    """The scrambled Sobol' engine of scrambling ``r`` of ``seed``."""
    from scipy.stats import qmc as _qmc   # ~1 s to import: only for this slow path
    sob = _qmc.Sobol(d, scramble=True, rng=_child(seed, r))
    if sob.bits != BITS:  # pragma: no cover - scipy's default has been 30 since 1.7
        raise RuntimeError(f"scipy Sobol' uses {sob.bits} bits, granmc.integrals.qmc assumes {BITS}")
    return sob


def _tables(sob):
    sv = np.ascontiguousarray(sob._sv, dtype=np.int64)
    shift = np.ascontiguousarray(sob._shift, dtype=np.int64)
    return sv, shift


def _joe_kuo(d: int) -> np.ndarray:
    """scipy's unscrambled Sobol' direction numbers ``Sobol(d, scramble=False)._sv``
    (int64, (d, BITS)), built as scipy's ``_sobol.initialize_v`` does from the
    Joe & Kuo (2008) table it ships (``scipy/stats/_sobol_direction_numbers.npz``)
    -- read directly, because importing ``scipy.stats`` costs ~1 s, ten times an
    rqmc run to 1e-3.  ``tests/test_startup.py`` checks equality with scipy."""
    import importlib.util
    import os
    spec = importlib.util.find_spec("scipy")
    path = os.path.join(os.path.dirname(spec.origin), "stats", "_sobol_direction_numbers.npz")
    with np.load(path) as tab:
        poly, vinit = tab["poly"][:d], tab["vinit"][:d]
    v = np.zeros((d, BITS), dtype=np.int64)
    v[0, :] = 1
    for j in range(1, d):
        p = int(poly[j])
        m = p.bit_length() - 1
        v[j, :m] = vinit[j, :m]
        for i in range(m, BITS):
            newv = int(v[j, i - m])
            pow2 = 1
            for k in range(m):
                pow2 <<= 1
                if (p >> (m - 1 - k)) & 1:
                    newv ^= pow2 * int(v[j, i - k - 1])
            v[j, i] = newv
    return v << (BITS - 1 - np.arange(BITS, dtype=np.int64))[None, :]


@functools.lru_cache(maxsize=None)
def _direction_bits(d: int) -> np.ndarray:
    """The unscrambled direction numbers of scipy's Sobol' engine in dimension d
    (Joe & Kuo), as bits: ``out[j, p, c]`` is bit p (most significant first) of
    column c of dimension j, as float64 for the GF(2) products below (exact:
    the sums are at most 30).  Read-only; cached, as scipy builds them anew for
    every engine."""
    sv = _joe_kuo(d)
    bits = ((sv[:, None, :] >> (BITS - 1 - np.arange(BITS))[None, :, None]) & 1).astype(float)
    bits.setflags(write=False)
    return bits


_POW = (np.int64(1) << (BITS - 1 - np.arange(BITS))).astype(np.int64)   # MSB-first place values
_POW_LSB = np.int64(1) << np.arange(BITS, dtype=np.int64)


def _scrambled_tables_all(d: int, seed: int, n_scramble: int):
    """(sv3, shift2) of scramblings 0..n_scramble-1 of ``seed``: the numbers of
    :func:`_tables` (``_sobol(d, seed, r)``) without building the scipy engines,
    which cost ~1.4 ms each, mostly Python overhead.

    The same construction as scipy's LMS + digital shift (Owen 2003): engine r
    draws from ``Generator(PCG64(child))``, ``child`` the first spawn of the
    seed sequence it is given (``SeedSequence(seed, spawn_key=(r, 0))``), first
    the shift bits (d x 30, least significant first), then d random 30 x 30
    lower-triangular bit matrices M (unit diagonal); each direction number's bit
    vector (most significant first) becomes M v over GF(2).
    ``tests/test_qmc.py`` checks bit-equality with scipy.
    """
    shift_bits = np.empty((n_scramble, d, BITS), dtype=np.uint32)
    ltm = np.empty((n_scramble, d, BITS, BITS), dtype=np.uint32)
    for r in range(n_scramble):
        rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(r, 0))))
        shift_bits[r] = rng.integers(2, size=(d, BITS), dtype=np.uint32)
        ltm[r] = rng.integers(2, size=(d, BITS, BITS), dtype=np.uint32)
    m = np.tril(ltm).astype(float)                                # stacked: tril of the last two axes
    m[:, :, np.arange(BITS), np.arange(BITS)] = 1.0
    w = (m @ _direction_bits(d)).astype(np.int64) & 1            # (n, d, p, c), bits of M v
    sv3 = np.einsum("rjpc,p->rjc", w, _POW)
    shifts = shift_bits.astype(np.int64) @ _POW_LSB
    return np.ascontiguousarray(sv3), np.ascontiguousarray(shifts)


def _scrambled_tables(d: int, seed: int, r: int):
    """(sv, shift) of scrambling r alone (:func:`_scrambled_tables_all`)."""
    sv3, shifts = _scrambled_tables_all(d, seed, r + 1)
    return sv3[r].copy(), shifts[r].copy()


def sobol_points(d: int, m: int, seed: int, r: int = 0) -> np.ndarray:
    """The 2**m cell-centred points the kernel uses for scrambling r (tests)."""
    sv, shift = _scrambled_tables(d, seed, r)
    out = np.empty((1 << m, d))
    _fill_points(sv, shift, 1 << m, out)
    return out
