"""The measured trade behind ``sampler="auto"`` (the scenes' automatic method choice).

Prints two tables:

1. wall time to an ``rtol`` target (every component not zero by symmetry, the
   default stop rule) for ``tilted`` and ``rqmc`` on four cases, median of
   ``--repeats`` runs after JIT warm-up;
2. calibration at the stopping point: for ``--seeds`` seeds, the ratio
   (estimate - quadrature)/SE of P_xz, P_zz and gamma in simple shear at
   rtol 1e-3, its variance and the fraction beyond 2 and 3, against the law it
   should follow (N(0,1) for MC, Student t with 15 dof for rqmc's 16 scramblings;
   ``auto`` runs rqmc there).  The raw ratio is recomputed from the estimate and
   its SE, so it does not depend on how the estimator reports z.

Usage: python benchmarks/auto_method.py [--repeats 3] [--seeds 60]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy import stats

import granmc as g
from granmc.integrals.estimator import estimate
from granmc.integrals.planning import AUTO_RQMC_FIRST, AUTO_TILTED_FIRST, choose_sampler
from granmc.integrals.quadrature import reference

CASES = {
    "simple shear": g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=0.2),
    "shear + grad T": g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]],
                                  grad_T=[0, 0, 0.1]),
    "dilatation": g.FlowState(nu=0.3, e=0.8, grad_u=np.eye(3) * 0.1),
    "mixed": g.FlowState(nu=0.3, e=0.8, grad_u=[[0.02, 0.01, 0.2], [0.0, -0.01, 0.03], [0.05, 0.0, 0.0]],
                         grad_T=[0.03, 0, 0.1]),
}
RTOLS = (3e-2, 1e-2, 3e-3, 1e-3, 3e-4)


def time_to(state, sampler, rtol, repeats, batch=None):
    ts = []
    for r in range(repeats):
        t = time.perf_counter()
        res = estimate(state, rtol=rtol, sampler=sampler, seed=100 + r, batch=batch)
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), res.samples


def calibration(state, sampler, rtol, seeds):
    ref = reference(state)
    v0 = np.array([ref.P[0, 2], ref.P[2, 2], ref.gamma])
    zs = []
    for s in range(seeds):
        r = estimate(state, rtol=rtol, sampler=sampler, seed=1000 + s)
        v = np.array([r.P[0, 2], r.P[2, 2], r.gamma])
        se = np.array([r.P_stderr[0, 2], r.P_stderr[2, 2], r.gamma_stderr])
        zs.append((v - v0) / se)
    return np.array(zs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seeds", type=int, default=60)
    ap.add_argument("--skip-calibration", action="store_true")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    ap.add_argument("--rtols", default=",".join(map(str, RTOLS)))
    a = ap.parse_args()
    cases = {k: CASES[k] for k in a.cases.split(",")}
    rtols = [float(x) for x in a.rtols.split(",")]
    for st in cases.values():
        for s in ("tilted", "rqmc"):
            estimate(st, samples=1 << 16, sampler=s)
    print("# seconds to rtol (every component not zero by symmetry), median of", a.repeats)
    print("(tilted and rqmc with the estimator's default first batch 2^18; the small-batch "
          "columns with the auto path's first batches, 2^15 samples / 16 x 2^12 points)")
    print("| case | rtol | tilted s (samples) | rqmc s (points) | tilted, batch 2^15 | "
          "rqmc, batch 16x2^12 | auto picks | auto s |")
    print("|---|---|---|---|---|---|---|---|")
    for name, st in cases.items():
        for rt in rtols:
            tt, nt = time_to(st, "tilted", rt, a.repeats)
            tq, nq = time_to(st, "rqmc", rt, a.repeats)
            ts, ns = time_to(st, "tilted", rt, a.repeats, batch=AUTO_TILTED_FIRST)
            tr, nr = time_to(st, "rqmc", rt, a.repeats, batch=AUTO_RQMC_FIRST)
            ta, na = time_to(st, "auto", rt, a.repeats)
            pick = estimate(st, rtol=rt, sampler="auto", max_samples=1 << 16).sampler
            print(f"| {name} | {rt:g} | {tt:.4f} ({nt:.3g}) | {tq:.4f} ({nq:.3g}) | "
                  f"{ts:.4f} ({ns:.3g}) | {tr:.4f} ({nr:.3g}) | {pick} | {ta:.4f} |", flush=True)
    if a.skip_calibration:
        return
    print()
    print(f"# calibration at the stop, simple shear, rtol 1e-3, {a.seeds} seeds: z = (est - quad)/SE")
    print("| sampler | component | var(z) | expected var | P(|z|>2) | expected | P(|z|>3) | expected | max |z| |")
    print("|---|---|---|---|---|---|---|---|---|")
    st = CASES["simple shear"]
    for s, law in (("tilted", stats.norm), ("auto", stats.t(15))):
        z = calibration(st, s, 1e-3, a.seeds)
        ev = 1.0 if s == "tilted" else 15 / 13
        for j, comp in enumerate(("P_xz", "P_zz", "gamma")):
            zz = z[:, j]
            print(f"| {s} | {comp} | {np.var(zz):.3f} | {ev:.3f} | {np.mean(np.abs(zz) > 2):.3f} | "
                  f"{2 * law.sf(2):.3f} | {np.mean(np.abs(zz) > 3):.3f} | {2 * law.sf(3):.4f} | "
                  f"{np.max(np.abs(zz)):.2f} |", flush=True)


if __name__ == "__main__":
    main()
