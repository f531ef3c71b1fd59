"""Throughput and time-to-accuracy of the Monte Carlo estimator.

Prints two tables:

1. samples per second for every sampler, on 1 thread and on all threads, after
   JIT warm-up (median of ``--repeats`` runs);
2. wall time to reach a relative standard error of 1e-3 on gamma and on the
   pressure P_zz for the default case (median of ``--repeats`` runs), using
   fixed-sample runs sized from a pilot of 2^20 samples (SE ~ N^-1/2), so every
   component is measured on its own.  RQMC, whose SE falls faster, is timed in
   ``benchmarks/speed_accuracy.py``.

Usage: python benchmarks/bench_estimator.py [--repeats 5] [--samples 2e7]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numba

import granmc as g
from granmc.integrals.estimator import SAMPLERS, estimate

DEFAULT = g.FlowState(nu=0.3, e=0.8, alpha=1.0, T=1.0,
                      grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]], grad_T=[0, 0, 0.1])


def throughput(sampler, threads, n, repeats):
    estimate(DEFAULT, samples=1 << 16, sampler=sampler, threads=threads)  # warm-up / JIT
    rates = []
    for r in range(repeats):
        res = estimate(DEFAULT, samples=n, sampler=sampler, threads=threads, seed=r)
        rates.append(res.samples / res.seconds)
    return statistics.median(rates)


def time_to(sampler, component, rtol, repeats, threads=None):
    """Seconds to reach SE/|value| = rtol on one component (pilot -> sized run)."""
    pilot = estimate(DEFAULT, samples=1 << 20, sampler=sampler, threads=threads, seed=999)
    v, se, _ = pilot.flat()
    i = {"gamma": 9, "P_zz": 2, "P_xz": 4, "q_z": 8}[component]
    need = int(pilot.samples * (se[i] / abs(v[i]) / rtol) ** 2) + 1
    times, achieved = [], []
    for r in range(repeats):
        t = time.perf_counter()
        res = estimate(DEFAULT, samples=max(need, 2), sampler=sampler, threads=threads, seed=r)
        times.append(time.perf_counter() - t)
        v, se, _ = res.flat()
        achieved.append(se[i] / abs(v[i]))
    return statistics.median(times), need, statistics.median(achieved)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--samples", type=float, default=2e7)
    a = ap.parse_args()
    nthr = numba.config.NUMBA_NUM_THREADS
    n = int(a.samples)
    print(f"# default case: nu=0.3 e=0.8 alpha=1 T=1, u_x = 0.2 z, dT/dz = 0.1; {nthr} threads max")
    print(f"# throughput, samples/s (median of {a.repeats} runs of {n:.1e} samples, after warm-up)")
    print(f"| sampler | 1 thread | {nthr} threads | speed-up |")
    print("|---|---|---|---|")
    for s in SAMPLERS:
        r1 = throughput(s, 1, n, a.repeats)
        rn = throughput(s, nthr, n, a.repeats)
        print(f"| {s} | {r1 / 1e6:.1f} M | {rn / 1e6:.1f} M | {rn / r1:.2f} |")
    print()
    print(f"# time to relative SE 1e-3 ({nthr} threads, median of {a.repeats})")
    print("| sampler | component | samples | seconds | achieved rel SE |")
    print("|---|---|---|---|---|")
    for s in SAMPLERS:
        if s == "rqmc":   # its SE does not scale as N^-1/2: see benchmarks/speed_accuracy.py
            continue
        for comp in ("gamma", "P_zz"):
            t, need, ach = time_to(s, comp, 1e-3, a.repeats)
            print(f"| {s} | {comp} | {need:.3g} | {t:.3f} | {ach:.2e} |")


if __name__ == "__main__":
    main()
