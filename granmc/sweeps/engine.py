"""Run a sweep: points -> runner -> rows -> durable store, locally or on Dask.

Backends
--------
* ``workers=1`` (no scheduler): in this process.
* ``workers=K > 1``: a persistent pool of K *spawned* worker processes
  (:class:`concurrent.futures.ProcessPoolExecutor`).  Each worker warms the
  numba kernels once in its initializer (``runner.warmup``; the kernels load
  from numba's on-disk cache) and then runs many points; each uses
  ``cores // K`` numba threads unless ``threads`` is given.  A worker whose
  parent dies (``kill -9``) exits by itself within a second.
* ``scheduler="tcp://HOST:PORT"`` (or a ``distributed.Client``): Dask
  distributed.  Each worker process warms up once (first task) and runs one
  point at a time (numba parallelises inside a point).

Whatever the backend, a point's row depends only on the sweep definition and
the point index (its seed is :func:`granmc.sweeps.grid.point_seed`), so the
rows are identical in every column but ``seconds``.  Only the parent process
writes the file, one complete fsync'ed row per finished point.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass

from ..errors import InputError
from . import runners as _runners
from .grid import Sweep
from .store import open_store

__all__ = ["run_sweep", "SweepReport", "columns", "compute_row"]


def input_column(name: str, reserved) -> str:
    """Column of swept input ``name``: its name, or ``NAME_input`` when an
    output or meta column has that name (``samples`` swept in a state sweep)."""
    return f"{name}_input" if name in reserved else name


def _reserved(outputs) -> set:
    return {c for c, _ in outputs} | {c for c, _ in _runners.META_COLUMNS} | {"point"}


def columns(sweep: Sweep, runner=None) -> list[tuple[str, type]]:
    """(name, type) of every column of the sweep's rows, in file order:
    ``point``, the swept inputs, the runner's outputs, then the meta columns."""
    runner = runner or _runners.get(sweep.kind)
    outs = runner.outputs(sweep)
    res = _reserved(outs)
    swept = [(input_column(n, res), type(v[0]) if v and isinstance(v[0], (int, float, str)) else str)
             for n, v in sweep.axes]
    return [("point", int), *swept, *outs, *_runners.META_COLUMNS]


def compute_row(runner, sweep: Sweep, point) -> dict:
    """The complete row of ``point`` (what a worker returns)."""
    out = runner.run(point)
    res = _reserved(runner.outputs(sweep))
    row = {"point": point.index}
    row.update((input_column(k, res), v) for k, v in point.swept.items())
    row.update(out)
    row["seed"] = point.seed
    return row


@dataclass
class SweepReport:
    total: int
    skipped: int
    computed: int
    failed: int
    seconds: float
    out: str


def _default_threads(workers: int) -> int:
    return max(1, (os.cpu_count() or 1) // max(1, workers))


# --------------------------------------------------------------------------
# local process pool
# --------------------------------------------------------------------------
_W = {}


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent_pid:
            os._exit(1)


def _init_worker(runner, sweep, threads, parent_pid):
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent handles Ctrl-C
    threading.Thread(target=_watch_parent, args=(parent_pid,), daemon=True).start()
    from .._numba import set_threads
    set_threads(threads)
    runner.warmup(sweep)
    _W["runner"], _W["sweep"] = runner, sweep


def _pool_task(point):
    return compute_row(_W["runner"], _W["sweep"], point)


def _iter_pool(runner, sweep, todo, workers, threads):
    import concurrent.futures as cf
    import multiprocessing as mp
    ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                initializer=_init_worker,
                                initargs=(runner, sweep, threads, os.getpid()))
    it = iter(todo)
    pending = set()
    try:
        for p in it:
            pending.add(ex.submit(_pool_task, p))
            if len(pending) >= 2 * workers:
                break
        while pending:
            done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for f in done:
                yield f.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(ex.submit(_pool_task, nxt))
    finally:
        if pending:                       # interrupted or failed: stop the workers now
            for f in pending:
                f.cancel()
            for proc in list(getattr(ex, "_processes", {}).values()):
                proc.terminate()
        ex.shutdown(wait=True, cancel_futures=True)


def _iter_serial(runner, sweep, todo, threads):
    from .._numba import set_threads
    prev = set_threads(threads)
    try:
        runner.warmup(sweep)
        for p in todo:
            yield compute_row(runner, sweep, p)
    finally:
        set_threads(prev)


# --------------------------------------------------------------------------
# Dask distributed
# --------------------------------------------------------------------------
_DASK_LOCK = threading.Lock()
_DASK_WARM: set = set()


def _dask_task(runner, sweep, point, threads):
    # one point at a time per worker process: numba parallelises inside it
    from .._numba import set_threads
    with _DASK_LOCK:
        prev = set_threads(threads)
        try:
            key = (sweep.kind, sweep.digest)
            if key not in _DASK_WARM:
                runner.warmup(sweep)
                _DASK_WARM.add(key)
            return compute_row(runner, sweep, point)
        finally:
            set_threads(prev)


def _iter_dask(runner, sweep, todo, scheduler, threads):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError('--scheduler needs Dask distributed: pip install ".[dask]"') from None
    own = not hasattr(scheduler, "submit")
    if own:
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    else:
        client = scheduler
    try:
        nw = max(1, len(client.scheduler_info().get("workers", {})))
        it = iter(todo)
        first = [client.submit(_dask_task, runner, sweep, p, threads, pure=False)
                 for _, p in zip(range(4 * nw), it)]
        ac = as_completed(first)
        for f in ac:
            row = f.result()
            f.release()
            yield row
            nxt = next(it, None)
            if nxt is not None:
                ac.add(client.submit(_dask_task, runner, sweep, nxt, threads, pure=False))
    finally:
        if own:
            client.close()


# --------------------------------------------------------------------------
def run_sweep(sweep: Sweep, out: str, *, workers: int | None = None, scheduler=None,
              threads: int | None = None, quiet: bool = False, progress=None) -> SweepReport:
    """Run every point of ``sweep`` not yet in ``out`` and append its row.

    Parameters
    ----------
    sweep : Sweep
    out : str
        CSV, or Parquet when it ends in ``.parquet``.  Resumed when it exists
        and holds the same sweep (same definition digest); refused
        (:class:`~granmc.sweeps.store.SweepMismatchError`) when it holds another.
    workers : int, optional
        Local worker processes (default: the cores).  Ignored with ``scheduler``.
    scheduler : str or distributed.Client, optional
        Dask scheduler address ``tcp://HOST:PORT``, or a client.
    threads : int, optional
        numba threads per worker (default: cores // workers locally; the
        worker's default on Dask).  Does not change any number.
    quiet : bool
        No progress bar (it is also off when stderr is not a terminal).
    progress : callable, optional
        Called with each row as it is stored (tests, custom progress).

    Returns
    -------
    SweepReport
    """
    from ..theory.state import check_int
    runner = _runners.get(sweep.kind)
    runner.validate(sweep)
    cols = columns(sweep, runner)
    if workers is None:
        workers = os.cpu_count() or 1
    workers = check_int("workers", workers, 1, 1024, accept_float=True)
    if threads is not None:
        threads = check_int("threads", threads, 1, accept_float=True)
    store = open_store(out, sweep.digest, sweep.definition(), [c for c, _ in cols], dict(cols))
    done = store.open()
    t0 = time.perf_counter()
    todo = [p for p in sweep.points() if p.index not in done]
    bar = None
    if not quiet and sys.stderr.isatty():
        try:
            from tqdm import tqdm
            bar = tqdm(total=len(sweep), initial=len(done), unit="pt", file=sys.stderr,
                       dynamic_ncols=True, desc="sweep")
        except ImportError:
            bar = None
    failed = computed = 0
    try:
        if not todo:
            rows = iter(())
        elif scheduler is not None:
            rows = _iter_dask(runner, sweep, todo, scheduler, threads)
        elif workers == 1 or len(todo) == 1:
            rows = _iter_serial(runner, sweep, todo, threads)
        else:
            rows = _iter_pool(runner, sweep, todo, min(workers, len(todo)),
                              threads or _default_threads(workers))
        try:
            for row in rows:
                store.append(row)
                computed += 1
                failed += bool(row.get("error"))
                if bar is not None:
                    bar.update(1)
                if progress is not None:
                    progress(row)
        finally:
            close = getattr(rows, "close", None)
            if close is not None:
                close()
        store.finish(len(sweep))
    finally:
        store.close()
        if bar is not None:
            bar.close()
    return SweepReport(total=len(sweep), skipped=len(done), computed=computed, failed=failed,
                       seconds=time.perf_counter() - t0, out=str(out))
