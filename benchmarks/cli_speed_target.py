"""The command-line speed target: relative SE 1e-3 on P_xz, simple shear (nu = 0.3,
e = 0.8, alpha = 1, T = 1, G = 0.2), in <= 0.1 s of wall time after warm-up, on
the default path of ``granmc estimate --rtol 1e-3``.

What is timed is the command itself, run in-process after a warm-up run:
``granmc.cli.main(["estimate", "--nu", "0.3", ..., "--rtol", "1e-3",
"--seed", s, "--json"])`` with its output captured, i.e. argument parsing,
``sampler="auto"``, the estimate, the closed forms, the validity report and the
JSON.  Process start-up and ``import granmc`` (~1.3 s, mostly scipy.stats) are
not: they are paid once per process, not per estimate.  One run of the command
per seed (the seed decides where the rtol rule stops: rqmc doubles its points),
``--seeds`` seeds, median and quartiles.  Printed per seed: the points, the
achieved relative SE of P_xz and the largest over the non-zero components (the
rule stops on the latter).

Usage: python benchmarks/cli_speed_target.py [--seeds 31] [--first-seed 0]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import statistics
import time

import granmc
from granmc.cli import main as granmc_main

ARGS = ["estimate", "--nu", "0.3", "--e", "0.8", "--alpha", "1", "--T", "1", "--shear", "0.2",
        "--rtol", "1e-3", "--json"]


def run(seed: int):
    buf = io.StringIO()
    t = time.perf_counter()
    # stderr carries the state's validity report (a `dilute` warning for the
    # collisional closed forms here), the same for every seed
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        rc = granmc_main(ARGS + ["--seed", str(seed)])
    dt = time.perf_counter() - t
    if rc != 0:
        raise SystemExit(f"granmc estimate exited with {rc}")
    return dt, json.loads(buf.getvalue())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=31)
    ap.add_argument("--first-seed", type=int, default=0)
    a = ap.parse_args()
    run(12345)                                    # warm-up: JIT load, caches
    rows = []
    for s in range(a.first_seed, a.first_seed + a.seeds):
        dt, d = run(s)
        pxz = d["P"][0][2]
        se = d["P_stderr"][0][2]
        rows.append((s, dt, d["samples"], se / abs(pxz), d["rel_stderr"], d["sampler"]))
    print(f"# granmc {granmc.__version__}: `granmc {' '.join(ARGS)} --seed S`, in-process, "
          f"after warm-up")
    print("| seed | seconds | points | rel SE P_xz | max rel SE | sampler |")
    print("|---|---|---|---|---|---|")
    for s, dt, n, r, m, smp in rows:
        print(f"| {s} | {dt:.4f} | {n} | {r:.2e} | {m:.2e} | {smp} |")
    ts = sorted(r[1] for r in rows)
    q = statistics.quantiles(ts, n=4)
    print(f"\nmedian {statistics.median(ts):.4f} s (quartiles {q[0]:.4f}, {q[2]:.4f}; "
          f"max {ts[-1]:.4f}) over {len(ts)} seeds; target <= 0.1 s; "
          f"seeds within it: {sum(t <= 0.1 for t in ts)}/{len(ts)}")
    assert all(r[3] <= 1e-3 for r in rows), "an rtol run stopped above 1e-3 on P_xz"


if __name__ == "__main__":
    main()
