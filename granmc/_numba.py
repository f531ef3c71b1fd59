"""The one place that decides numba options for granmc.

Every jitted kernel in the package is decorated with :func:`jit`, so caching,
parallelism and fastmath are chosen here and nowhere else (the pattern of
py-pde's ``backends/numba/utils.py::jit``).

* ``cache=True`` everywhere: the kernels are compiled once per machine.
* ``parallel=True`` only for the chunk drivers that loop over independent RNG
  streams with ``prange``; the per-sample kernels stay serial.
* ``fastmath`` is off: reassociation would change the summation order of the
  accumulators and break the promise that a seed gives bit-identical numbers
  for any thread count.  It was measured to buy < 5% on the sampling kernels
  (see docs/performance.md), which is not worth that promise.
"""
from __future__ import annotations

import numba

__all__ = ["jit", "prange", "set_threads", "get_threads"]

prange = numba.prange


def jit(func=None, *, parallel: bool = False):
    """numba ``njit`` with granmc's options (``cache=True``, no fastmath)."""
    opts = dict(cache=True, nogil=True, fastmath=False, parallel=parallel)
    if func is None:
        return lambda f: numba.njit(**opts)(f)
    return numba.njit(**opts)(func)


def get_threads() -> int:
    return int(numba.get_num_threads())


def set_threads(n: int | None) -> int:
    """Set the numba thread count (``None`` = all); returns the previous one."""
    prev = get_threads()
    if n is not None:
        if int(n) < 1 or int(n) > numba.config.NUMBA_NUM_THREADS:
            raise ValueError(
                f"threads must be in [1, {numba.config.NUMBA_NUM_THREADS}], got {n}")
        numba.set_num_threads(int(n))
    return prev
