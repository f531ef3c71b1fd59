"""The speed-accuracy trade of every sampler, measured against the quadrature reference.

For four named cases -- simple shear, dilatation, temperature gradient, mixed --
and every sampler, this runs the estimator at growing sample counts and records
the wall time, the estimate, its standard error and the true error against the
deterministic quadrature reference (exact for the linear f2, eq 38).

Outputs
-------
* ``out/speed_accuracy.csv``: one row per (case, sampler, samples, component);
* ``out/speed_accuracy.png``: relative error vs wall time, one panel per case
  (needs matplotlib: ``pip install ".[plot]" from a clone``);
* tables on stdout:
  - efficiency 1/(relative variance x seconds) for P_xz, P_zz, q_z, gamma,
    and its ratio to ``plain``;
  - fitted convergence orders of the standard error in the sample count;
  - throughput against the thread count;
  - the estimator speed targets (time to 1e-3 on P_xz with the best MC sampler, to
    1e-5 with RQMC).

Usage: python benchmarks/speed_accuracy.py [--quick] [--out out]
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import time

import numba
import numpy as np

import granmc as g
from granmc.integrals.estimator import SAMPLERS, estimate
from granmc.theory.f2 import pair_model
from granmc.integrals.quadrature import reference

CASES = {
    "simple shear": g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=0.2),
    "dilatation": g.FlowState(nu=0.3, e=0.8, alpha=1.0, T=1.0, grad_u=np.diag([0.1, 0.1, 0.1])),
    "temperature gradient": g.FlowState(nu=0.3, e=0.8, alpha=1.0, T=1.0, grad_T=[0.0, 0.0, 0.1]),
    "mixed": g.FlowState(nu=0.3, e=0.8, alpha=1.0, T=1.0,
                         grad_u=[[0.05, -0.04, 0.2], [0.07, -0.03, 0.01], [0.1, 0.02, 0.02]],
                         grad_T=[0.03, 0.0, 0.1]),
}
COMPONENTS = {"P_xz": 4, "P_zz": 2, "q_z": 8, "gamma": 9}


def run(a):
    os.makedirs(a.out, exist_ok=True)
    ns = [1 << k for k in (range(14, 21, 2) if a.quick else range(14, 25, 2))]
    rows = []
    for cname, st in CASES.items():
        ref = reference(st)
        rv = ref.flat()
        nonzero = pair_model(st).structural_nonzero()   # skip components zero by symmetry
        for s in SAMPLERS:
            estimate(st, samples=1 << 14, sampler=s)                 # JIT warm-up
            for n in ns:
                if s == "plain" and n > (1 << 22):
                    continue
                r = estimate(st, samples=n, sampler=s, seed=n)
                v, se, _ = r.flat()
                for comp, i in COMPONENTS.items():
                    if not nonzero[i]:
                        continue
                    rows.append(dict(case=cname, sampler=s, samples=r.samples, seconds=r.seconds,
                                     component=comp, estimate=v[i], stderr=se[i], reference=rv[i],
                                     rel_error=abs(v[i] - rv[i]) / abs(rv[i]),
                                     rel_stderr=se[i] / abs(rv[i])))
            print(f"  measured {cname} / {s}", flush=True)
    path = os.path.join(a.out, "speed_accuracy.csv")
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}")
    return rows


def efficiency_table(rows):
    print("\n# efficiency 1/(relative variance x seconds), at the largest run of each sampler;"
          " in brackets: ratio to plain")
    for cname in CASES:
        comps = [c for c in COMPONENTS if any(r["case"] == cname and r["component"] == c for r in rows)]
        print(f"\n## {cname}\n")
        print("| sampler | " + " | ".join(comps) + " |")
        print("|---|" + "---|" * len(comps))
        base = {}
        for s in SAMPLERS:
            cells = []
            for c in comps:
                sel = [r for r in rows if r["case"] == cname and r["sampler"] == s and r["component"] == c]
                if not sel:
                    cells.append("-")
                    continue
                big = max(sel, key=lambda r: r["samples"])
                eff = 1.0 / (big["rel_stderr"] ** 2 * big["seconds"])
                if s == "plain":
                    base[c] = eff
                ratio = eff / base[c] if c in base else float("nan")
                cells.append(f"{eff:.3g} ({ratio:.3g}x)")
            print(f"| {s} | " + " | ".join(cells) + " |")


def orders_table(rows):
    print("\n# fitted convergence order p of the standard error, SE ~ N^-p (least squares in log-log)")
    print("| case | sampler | " + " | ".join(COMPONENTS) + " |")
    print("|---|---|" + "---|" * len(COMPONENTS))
    for cname in CASES:
        for s in SAMPLERS:
            cells = []
            for c in COMPONENTS:
                sel = [r for r in rows if r["case"] == cname and r["sampler"] == s and r["component"] == c]
                if len(sel) < 3:
                    cells.append("-")
                    continue
                x = np.log([r["samples"] for r in sel])
                y = np.log([r["rel_stderr"] for r in sel])
                cells.append(f"{-np.polyfit(x, y, 1)[0]:.2f}")
            print(f"| {cname} | {s} | " + " | ".join(cells) + " |")


def threads_table(repeats=3):
    st = CASES["simple shear"]
    nthr = numba.config.NUMBA_NUM_THREADS
    print(f"\n# throughput against thread count (simple shear, 2^23 samples, median of {repeats})")
    print("| sampler | " + " | ".join(f"{t} thread{'s' * (t > 1)}" for t in range(1, nthr + 1)) + " |")
    print("|---|" + "---|" * nthr)
    for s in SAMPLERS:
        cells = []
        for t in range(1, nthr + 1):
            estimate(st, samples=1 << 14, sampler=s, threads=t)
            rates = [(r.samples / r.seconds) for r in
                     (estimate(st, samples=1 << 23, sampler=s, threads=t, seed=k) for k in range(repeats))]
            cells.append(f"{statistics.median(rates) / 1e6:.1f} M/s")
        print(f"| {s} | " + " | ".join(cells) + " |")


def targets(repeats=5):
    st = CASES["simple shear"]
    print(f"\n# estimator speed targets, simple shear (nu=0.3, e=0.8, alpha=1, T=1, G=0.2), median of {repeats}")
    print("| quantity | sampler | samples | seconds | achieved rel SE | target |")
    print("|---|---|---|---|---|---|")
    for s, rtol, tgt in (("tilted", 1e-3, "<= 0.1 s"), ("linear-response", 1e-3, "<= 0.1 s"),
                         ("rqmc", 1e-3, "-"), ("rqmc", 1e-5, "<= 1 s")):
        if s not in SAMPLERS:
            continue
        estimate(st, samples=1 << 16, sampler=s)
        res = [estimate(st, rtol=rtol, sampler=s, seed=k) for k in range(repeats)]
        t = statistics.median(r.seconds for r in res)
        n = statistics.median(r.samples for r in res)
        ach = statistics.median(r.P_stderr[0, 2] / abs(r.P[0, 2]) for r in res)
        print(f"| rel SE {rtol:g} on P_xz (every component) | {s} | {n:.3g} | {t:.3f} | {ach:.2e} | {tgt} |")


def plot(rows, out):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print('matplotlib not installed: no plot (pip install ".[plot]" from a clone)')
        return
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    for ax, cname in zip(axes.flat, CASES):
        comp = "P_xz" if cname in ("simple shear", "mixed") else ("q_z" if "temperature" in cname else "P_zz")
        for s in SAMPLERS:
            sel = sorted((r for r in rows if r["case"] == cname and r["sampler"] == s
                          and r["component"] == comp), key=lambda r: r["samples"])
            if sel:
                t = [r["seconds"] for r in sel]
                line, = ax.loglog(t, [r["rel_stderr"] for r in sel], "-", label=s)
                ax.loglog(t, [max(r["rel_error"], 1e-12) for r in sel], "o", ms=4,
                          color=line.get_color(), alpha=0.7)
        sub = {"P_xz": "$P_{xz}$", "P_zz": "$P_{zz}$", "q_z": "$q_z$"}[comp]
        ax.set_title(f"{cname}: {sub}")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel("relative error")
        ax.grid(True, which="both", alpha=0.3)
    # what the two marks mean, once, beside the samplers' colours
    from matplotlib.lines import Line2D
    h, labels = axes.flat[0].get_legend_handles_labels()
    h += [Line2D([], [], color="0.4", ls="-"), Line2D([], [], color="0.4", ls="", marker="o", ms=4)]
    labels += ["standard error (estimated)", "|estimate - quadrature| (actual)"]
    axes.flat[0].legend(h, labels, fontsize=8)
    fig.tight_layout()
    path = os.path.join(out, "speed_accuracy.png")
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="smaller sample counts")
    ap.add_argument("--out", default="out")
    a = ap.parse_args()
    rows = run(a)
    efficiency_table(rows)
    orders_table(rows)
    threads_table()
    targets()
    plot(rows, a.out)


if __name__ == "__main__":
    main()
