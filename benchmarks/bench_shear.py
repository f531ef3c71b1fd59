"""Shear-solver benchmark: grid-convergence tables and solve time vs points.

Run:  python benchmarks/bench_shear.py
Gravity-free S/N is grid-exact (discrete conservation reproduces (66)), so the
table also shows the max relative error of the T profile against the corrected
(64); the gravity (mean-density) table shows the O(h^2) error of S/N against a
Richardson-extrapolated reference.  Times are medians of repeated solves.
"""
import math
import statistics
import time

import numpy as np

from granmc.flow.closures import ClosedFormClosure
from granmc.flow.shear import solve_couette, solve_couette_gravity

E, ALPHA, L, U, N, Q = 0.9, 1.0, 20.0, 1.0, 1.0, 0.002
CF = ClosedFormClosure(E, ALPHA)


def exact():
    q = Q / (U * N)
    c = 6 * (1 - E) * (2 + ALPHA) / (5 * math.pi)
    x = 0.5 * (q + math.sqrt(q * q + 4 * c))
    lam = L * L * (5 * math.pi / (2 * (2 + ALPHA)) * x * x - 3 * (1 - E))
    return x, lam


def median_time(fn, reps=7):
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        r = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), r


def main():
    x, lam = exact()
    solve_couette(CF, L=L, U=U, Q=Q, N=N, points=51)   # warm-up
    print(f"gravity-free: e={E} alpha={ALPHA} L={L} U={U} Q={Q} N={N}: exact S/N={x:.15g} lambda={lam:.6g}")
    print(f"{'points':>7} {'rel err S/N':>12} {'max rel err T':>14} {'order':>6} {'Newton':>6} {'median ms':>10}")
    prev = None
    for n in (51, 101, 201, 401, 801, 1601, 3201):
        t, r = median_time(lambda: solve_couette(CF, L=L, U=U, Q=Q, N=N, points=n))
        w = 0.5 * math.sqrt(math.pi / lam) * L * (Q / N) * np.cos(math.sqrt(lam) * r.z / L) / math.sin(math.sqrt(lam) / 2)
        eT = np.max(np.abs(r.T / w ** 2 - 1))
        order = "" if prev is None else f"{math.log2(prev / eT):.3f}"
        prev = eT
        print(f"{n:7d} {abs(r.S_over_N / x - 1):12.2e} {eT:14.3e} {order:>6} {r.iterations:6d} {t * 1e3:10.2f}")
    print()
    G, rb = 0.002, 1.5
    kw = dict(L=L, U=U, N=N, G=G, Q_bottom=0.001, Q_top=0.002, density="mean", rho_bar=rb)
    ns = (51, 101, 201, 401, 801, 1601)
    res = {}
    for n in ns:
        t, r = median_time(lambda: solve_couette_gravity(CF, points=n, **kw), reps=3)
        res[n] = (r.S_over_N, t, r.iterations)
    ref = res[ns[-1]][0] + (res[ns[-1]][0] - res[ns[-2]][0]) / 3.0   # Richardson
    print(f"gravity, mean density (51): G={G} rho_bar={rb} Q_bottom=0.001 Q_top=0.002; "
          f"Richardson S/N={ref:.12g}")
    print(f"{'points':>7} {'S/N':>16} {'rel err':>10} {'order':>6} {'Newton':>6} {'median ms':>10}")
    prev = None
    for n in ns:
        sn, t, it = res[n]
        err = abs(sn / ref - 1)
        order = "" if prev is None else f"{math.log2(prev / err):.3f}"
        prev = err
        print(f"{n:7d} {sn:16.12f} {err:10.2e} {order:>6} {it:6d} {t * 1e3:10.2f}")
    print()
    t, r = median_time(lambda: solve_couette_gravity(CF, L=L, U=U, N=N, G=G, Q_bottom=0.001,
                                                     Q_top=0.002, density="full", points=201), reps=3)
    print(f"gravity, full density, 201 points: S/N={r.S_over_N:.10g} rho_bar={r.rho_bar:.6g} "
          f"median {t * 1e3:.1f} ms ({r.iterations} Newton iterations incl. continuation)")


if __name__ == "__main__":
    main()
