"""Shear-solver benchmark: grid-convergence tables and solve time vs points.

Run:  python benchmarks/bench_shear.py
Gravity-free S/N is grid-exact (discrete conservation reproduces (66)), so the
table also shows the max relative error of the T profile against the corrected
(64); the gravity (mean-density) table shows the O(h^2) error of S/N against a
Richardson-extrapolated reference.  Times are medians of repeated solves.

Then: the scaling (fast) path against the general path on the same closure
(identical discrete solutions; ratio general/scaling from one run), and the
S/N of one flow under every closure and every g0 model (the table of
docs/couette.md).
"""
import math
import statistics
import time

import numpy as np

from granmc.flow.closures import ClosedFormClosure, make_closure
from granmc.flow.mc_closure import MCClosure
from granmc.errors import ConvergenceError
from granmc.flow.couette_plates import solve_couette, solve_couette_gravity
from granmc.theory.g0 import G0_MODELS

E, ALPHA, L, U, N, Q = 0.9, 1.0, 20.0, 1.0, 1.0, 0.002
#: gravity at U = 1 packs the bed past the densest packing (refused); U = 8 keeps nu 0.38-0.52
UG = 8.0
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
    kw = dict(L=L, U=UG, N=N, G=G, Q_bottom=0.001, Q_top=0.002, density="mean", rho_bar=rb)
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
    t, r = median_time(lambda: solve_couette_gravity(CF, L=L, U=UG, N=N, G=G, Q_bottom=0.001,
                                                     Q_top=0.002, density="full", points=201), reps=3)
    print(f"gravity, full density, 201 points: S/N={r.S_over_N:.10g} rho_bar={r.rho_bar:.6g} "
          f"median {t * 1e3:.1f} ms ({r.iterations} Newton iterations incl. continuation)")
    print()
    paths_table()
    print()
    closure_g0_table()


def paths_table():
    """Scaling path vs general path, same closure (closed forms), same discrete solution."""
    print("scaling path vs general path (closure closed, e=0.9): median ms, ratio general/scaling")
    print(f"{'problem':>14} {'points':>7} {'scaling ms':>11} {'general ms':>11} {'ratio':>6} {'|dS/N|/S/N':>11}")
    cases = {
        "flat": lambda n, p: solve_couette(CF, L=L, U=U, Q=Q, N=N, points=n, path=p),
        "gravity mean": lambda n, p: solve_couette_gravity(CF, L=L, U=UG, N=N, G=0.002, Q_bottom=0.001,
                                                           Q_top=0.002, density="mean", rho_bar=1.5,
                                                           points=n, path=p),
        "gravity full": lambda n, p: solve_couette_gravity(CF, L=L, U=UG, N=N, G=0.002, Q_bottom=0.001,
                                                           Q_top=0.002, density="full", points=n, path=p),
    }
    for name, fn in cases.items():
        for n in (51, 201, 801):
            reps = 5 if n <= 201 else 3
            ts, r1 = median_time(lambda: fn(n, "scaling"), reps=reps)
            tg, r2 = median_time(lambda: fn(n, "general"), reps=reps)
            print(f"{name:>14} {n:7d} {ts * 1e3:11.2f} {tg * 1e3:11.2f} {tg / ts:6.2f} "
                  f"{abs(r2.S_over_N / r1.S_over_N - 1):11.1e}")


def closure_g0_table():
    """S/N of the README flows under every closure and every g0 (docs/couette.md)."""
    sc = ClosedFormClosure(E, ALPHA).scaling()
    mc = MCClosure(E, ALPHA, a_p=sc.a_p, a_mu=sc.a_mu, a_k=sc.a_k, a_g=sc.a_g)   # = closed, no MC noise
    print("S/N by closure and g0 (e=0.9; flat: L=20 U=1 Q=0.002 N=1; full: the README gravity "
          "example G=0.002 Q_bottom=0.001 Q_top=0.002 density full), 201 points")
    names = sorted(G0_MODELS)
    print(f"{'closure':>16} | " + " | ".join(f"{g:>26}" for g in names))
    print(f"{'':>16} | " + " | ".join(f"{'flat S/N   full S/N  max nu':>26}" for _ in names))
    for kind in ("closed", "lun", "lun-collisional", "lun-mfix"):
        cells = []
        for g in names:
            cl = make_closure(kind, E, g0=g)
            f = solve_couette(cl, L=L, U=U, Q=Q, N=N, points=201)
            try:
                h = solve_couette_gravity(cl, L=L, U=U, N=N, G=0.002, Q_bottom=0.001, Q_top=0.002,
                                          density="full", points=201)
                cells.append(f"{f.S_over_N:.5f}  {h.S_over_N:.5f}  {h.nu.max():.4f}")
            except ConvergenceError as exc:    # past the densest packing: no flow
                if exc.reason != "packing":
                    raise
                cells.append(f"{f.S_over_N:.5f}   refused  (packing)")
        print(f"{kind:>16} | " + " | ".join(f"{c:>26}" for c in cells))


if __name__ == "__main__":
    main()
