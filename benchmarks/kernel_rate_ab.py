"""Kernel throughput A/B across checkouts, interleaved (the Python
thread driver against numba's prange driver).

For each repeat, each checkout runs in a fresh process (its own persistent
``NUMBA_CACHE_DIR``, so only the first repeat compiles): one warm-up estimate,
then the median of 3 timed ``estimate(sampler, samples=N)`` at 1 and 2 threads.

Usage: python benchmarks/kernel_rate_ab.py --root /old/checkout --root . [--repeats 3]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r'''
import json, statistics, sys
import numba
import granmc as g
sampler, n = sys.argv[1], int(sys.argv[2])
st = g.FlowState(nu=0.3, e=0.8, alpha=1.0, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]],
                 grad_T=[0, 0, 0.1])
g.estimate(st, sampler=sampler, samples=1 << 16)
out = {}
for t in (1, 2):
    numba.set_num_threads(min(t, numba.config.NUMBA_NUM_THREADS))
    rates = []
    for _ in range(3):
        r = g.estimate(st, sampler=sampler, samples=n)
        rates.append(r.samples / r.seconds)
    out[t] = statistics.median(rates)
print(json.dumps(out))
'''


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", action="append", required=True)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sampler", default="tilted")
    ap.add_argument("--samples", type=int, default=1 << 21)
    a = ap.parse_args(argv)
    caches = {r: tempfile.mkdtemp(prefix="granmc_ab_") for r in a.root}
    res = {r: {1: [], 2: []} for r in a.root}
    for _ in range(a.repeats):
        for root in a.root:
            env = dict(os.environ, NUMBA_CACHE_DIR=caches[root], PYTHONPATH=str(Path(root).resolve()))
            p = subprocess.run([sys.executable, "-c", CHILD, a.sampler, str(a.samples)], env=env,
                               cwd=root, capture_output=True, text=True, check=True)
            d = json.loads(p.stdout.strip().splitlines()[-1])
            res[root][1].append(d["1"])
            res[root][2].append(d["2"])
    print(f"{'checkout':<28} {'1 thread /s':>14} {'2 threads /s':>14}   ({a.sampler}, {a.samples} samples, "
          f"median over {a.repeats} processes of medians of 3)")
    for root in a.root:
        print(f"{str(root)[-28:]:<28} {statistics.median(res[root][1]):>14.3g} "
              f"{statistics.median(res[root][2]):>14.3g}   all: "
              + " ".join(f"{x:.3g}/{y:.3g}" for x, y in zip(res[root][1], res[root][2])))


if __name__ == "__main__":
    main()
