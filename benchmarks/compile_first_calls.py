"""What `granmc compile` and the first calls a user meets cost, from an empty cache and a full one.

Run:  python benchmarks/compile_first_calls.py [repeats]

(benchmarks/compile_cost.py breaks the first compile down by kernel and measures the inlining trade.)

Each measurement is a fresh process with its own NUMBA_CACHE_DIR (a new temporary folder
for "cold", the folder a cold run just filled for "cached"), so that nothing is shared
with the caller's cache.  Rows:

* ``granmc compile``: every step of ``granmc.cli.compile.STEPS`` in one process, and the
  per-step seconds it reports;
* the first call a user meets: an rqmc estimate (the target: within 15 s from an empty
  cache on this 2-core machine), an estimate with an rtol, a bumpy-wall Couette solve;
  each cold, then cached.

Medians of ``repeats`` (default 3) runs; wall-clock seconds of the whole process
(interpreter start-up included, about 0.3 s cached).
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GRANMC = [sys.executable, "-m", "granmc"]
FIRST_CALLS = [
    ("estimate --sampler rqmc", ["estimate", "--nu", "0.3", "--e", "0.9", "--shear", "0.1",
                                 "--sampler", "rqmc", "--samples", "65536"]),
    ("estimate --rtol 1e-3", ["estimate", "--nu", "0.4", "--e", "0.9", "--rtol", "1e-3"]),
    ("couette --wall bumpy", ["couette", "--e", "0.9", "--L", "20", "--U", "1", "--N", "0.05",
                              "--closure", "lun", "--g0", "lun-savage", "--wall", "bumpy",
                              "--wall-spacing", "1", "--wall-diameter", "1", "--e-wall", "0.86"]),
]


def timed(args, cache) -> tuple[float, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=ROOT)
    t = time.perf_counter()
    p = subprocess.run(GRANMC + args, env=env, capture_output=True, text=True, cwd=ROOT)
    dt = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"granmc {' '.join(args)} failed ({p.returncode}): {p.stderr[-500:]}")
    return dt, p.stdout


def main(repeats: int = 3) -> None:
    print(f"# compile cost, medians of {repeats} fresh processes, seconds")
    cold, warm, steps = [], [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            t, out = timed(["compile", "--quiet"], cache)
            cold.append(t)
            steps.append(out)
            warm.append(timed(["compile", "--quiet"], cache)[0])
    print(f"{'command':28s} {'empty cache':>12s} {'cached':>8s}")
    print(f"{'granmc compile':28s} {statistics.median(cold):12.1f} {statistics.median(warm):8.2f}")
    print(f"  (one run's steps: {steps[-1].split('(', 1)[1].split(')')[0]})")
    for name, args in FIRST_CALLS:
        c, w = [], []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as cache:
                c.append(timed(args, cache)[0])
                w.append(timed(args, cache)[0])
        print(f"{name:28s} {statistics.median(c):12.1f} {statistics.median(w):8.2f}")
    # after granmc compile, no first call compiles again
    with tempfile.TemporaryDirectory() as cache:
        timed(["compile", "--quiet"], cache)
        after = [timed(args, cache)[0] for _, args in FIRST_CALLS]
    print(f"{'each first call after compile':28s} {'':>12s} {max(after):8.2f}  (the slowest of them)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
