"""Sweep throughput: points/s against workers, locally and on a Dask LocalCluster.

The same sweep (a state sweep of ``--nu`` x ``--e`` in simple shear) runs, in
one session, with

* ``--workers 1`` (in process),
* ``--workers 2`` (a pool of 2 spawned processes, 1 numba thread each),
* a ``distributed.LocalCluster`` of 1 and of 2 worker processes (1 thread each)
  on 127.0.0.1, through ``--scheduler``.

For each it prints the wall time (start-up included), the steady-state rate
(points/s between the first and the last row, so the start-up of the workers is
excluded), the median estimator seconds per point, and the ratio of the first
point's estimator time to the median (about 1 when no worker compiles per
point: the kernels are warmed in the worker initializer and load from numba's
cache).  It also checks that every backend wrote the same rows.

Usage: ``python benchmarks/bench_sweep.py [--points-nu 6] [--samples 400000]``
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from granmc.cli.sweep import build_sweep  # noqa: E402
from granmc.sweeps.engine import run_sweep  # noqa: E402
from granmc.sweeps.store import read_rows  # noqa: E402


def one(sweep, out, **kw):
    stamps = []
    t0 = time.perf_counter()
    run_sweep(sweep, out, quiet=True, progress=lambda r: stamps.append(time.perf_counter()), **kw)
    wall = time.perf_counter() - t0
    rows = read_rows(out)[1]
    secs = [float(r["seconds"]) for r in rows]
    first = [float(r["seconds"]) for r in rows if r["point"] == "0"][0]
    steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else float("nan")
    return dict(wall=wall, rate_wall=len(rows) / wall, rate_steady=steady,
                med=statistics.median(secs), first=first / statistics.median(secs),
                rows=[{k: v for k, v in r.items() if k != "seconds"} for r in rows])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points-nu", type=int, default=6)
    ap.add_argument("--samples", type=float, default=4e5)
    a = ap.parse_args()
    argv = ["--nu", f"0.1:0.45:{a.points_nu}", "--e", "0.6,0.8,0.95,1", "--shear", "0.1",
            "--samples", repr(a.samples), "--out", "x.csv"]
    sweep = build_sweep(argv)[0]
    print(f"sweep: {len(sweep)} points, {a.samples:.0f} samples each (tilted), cores {os.cpu_count()}")
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        res["local, workers 1"] = one(sweep, f"{tmp}/w1.csv", workers=1)
        res["local, workers 2"] = one(sweep, f"{tmp}/w2.csv", workers=2, threads=1)
        try:
            from distributed import LocalCluster
        except ImportError:
            LocalCluster = None
        if LocalCluster is not None:
            for n in (1, 2):
                with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cl:
                    res[f"LocalCluster, {n} worker{'s' * (n > 1)}"] = one(
                        sweep, f"{tmp}/d{n}.csv", scheduler=cl.scheduler_address, threads=1)
    ref = res["local, workers 1"]["rows"]
    print(f"\n| backend | wall s | points/s (wall) | points/s (steady) | median s/point | first/median |")
    print("|---|---|---|---|---|---|")
    for k, r in res.items():
        print(f"| {k} | {r['wall']:.2f} | {r['rate_wall']:.2f} | {r['rate_steady']:.2f} | "
              f"{r['med']:.3f} | {r['first']:.2f} |")
    same = all(r["rows"] == ref for r in res.values())
    print(f"\nrows identical across backends (all columns but seconds): {same}")


if __name__ == "__main__":
    main()
