"""What "model only what the case requires" saves (term selection of the estimator's planning).

Prints one table: for each case, the wall time of the run that computes only
the terms/outputs the case needs (the default) against the run that computes
what would be computed without the plan, median of ``--repeats`` runs after JIT
warm-up (the two timed alternately), and their ratio.

* kernel rows: ``run_chunks`` on the tilted kernel with the zero terms forced on
  (use_L / use_T with zero gradients) against skipped, same samples;
* output rows: ``estimate`` with ``outputs=`` against all outputs: a skipped
  grad-T term (no xibar draws, 5- instead of 8-dimensional rqmc) at a fixed
  sample count, and the ``rtol`` stop rule on the requested outputs only.

Usage: python benchmarks/term_skipping.py [--repeats 5] [--samples 4e6]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import granmc as g
from granmc.integrals import samplers as S
from granmc.integrals.estimator import estimate
from granmc.integrals.rng import chunk_states
from granmc.theory.f2 import pair_model

ISO = g.FlowState(nu=0.3, e=0.8)
SHEAR = g.FlowState.simple_shear(0.3, 0.8, G=0.2)
SHEAR_T = g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]], grad_T=[0, 0, 0.1])


def med2(f, h, repeats):
    """Medians of f and h, timed alternately (the machine's load drifts)."""
    f(), h()
    tf, th = [], []
    for _ in range(repeats):
        for fun, ts in ((f, tf), (h, th)):
            t = time.perf_counter()
            fun()
            ts.append(time.perf_counter() - t)
    return statistics.median(tf), statistics.median(th)


def kernel(state, n, **terms):
    m = pair_model(state)
    nch = n // (1 << 15)
    st = chunk_states(0, 0, nch)
    counts = np.full(nch, 1 << 15)
    return lambda: S.run_chunks(st, counts, S.KIND_SYMMETRIC, m, tilt=True, count=False, **terms)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--samples", type=float, default=4e6)
    a = ap.parse_args()
    n, r = int(a.samples), a.repeats
    rows = [
        ("gradient-free state, tilted kernel: isotropic only vs + zero grad-u and grad-T terms",
         kernel(ISO, n, iso=True, use_L=False, use_T=False),
         kernel(ISO, n, iso=True, use_L=True, use_T=True)),
        ("simple shear, tilted kernel: no grad-T term vs a zero grad-T term",
         kernel(SHEAR, n, iso=True, use_L=True, use_T=False),
         kernel(SHEAR, n, iso=True, use_L=True, use_T=True)),
        (f"shear + grad T, tilted, {n:.0e} samples: outputs P, gamma vs all",
         lambda: estimate(SHEAR_T, samples=n, sampler="tilted", outputs=["P", "gamma"]),
         lambda: estimate(SHEAR_T, samples=n, sampler="tilted")),
        (f"shear + grad T, rqmc, {n:.0e} points: outputs P, gamma (5 dims) vs all (8 dims)",
         lambda: estimate(SHEAR_T, samples=n, sampler="rqmc", outputs=["P", "gamma"]),
         lambda: estimate(SHEAR_T, samples=n, sampler="rqmc")),
        ("shear + grad T, tilted, rtol 3e-3: outputs P_xz, gamma vs all (q_z drives the stop)",
         lambda: estimate(SHEAR_T, rtol=3e-3, sampler="tilted", outputs=["P_xz", "gamma"]),
         lambda: estimate(SHEAR_T, rtol=3e-3, sampler="tilted")),
        ("shear + grad T, auto, rtol 1e-3: outputs P_xz, gamma vs all",
         lambda: estimate(SHEAR_T, rtol=1e-3, sampler="auto", outputs=["P_xz", "gamma"]),
         lambda: estimate(SHEAR_T, rtol=1e-3, sampler="auto")),
        ("simple shear, tilted, rtol 1e-3: output gamma vs all (P_xz drives the stop)",
         lambda: estimate(SHEAR, rtol=1e-3, sampler="tilted", outputs=["gamma"]),
         lambda: estimate(SHEAR, rtol=1e-3, sampler="tilted")),
        (f"simple shear, tilted, {n:.0e} samples: output P_xz (no isotropic term) vs all",
         lambda: estimate(SHEAR, samples=n, sampler="tilted", outputs=["P_xz"]),
         lambda: estimate(SHEAR, samples=n, sampler="tilted")),
    ]
    print(f"# term skipping, median of {r} runs (seconds); ratio = without plan / with plan")
    print("| case | with the plan | without | ratio |")
    print("|---|---|---|---|")
    for name, f_plan, f_all in rows:
        tp, ta = med2(f_plan, f_all, r)
        print(f"| {name} | {tp:.4f} | {ta:.4f} | {ta / tp:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
