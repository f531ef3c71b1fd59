"""Cost of the bumpy-wall integrals and of BumpyWall.response (the bumpy-wall model).

Prints three tables (medians of ``--repeats`` runs, all in one run so the
ratios are comparable):

1. table build time per geometry (cache cleared before each build), the
   Chebyshev degree it settled on and its checked max relative error;
2. cost of one ``response()`` call: BumpyWall with scalars (the solver's case),
   BumpyWall per element of a 100-element array, and for comparison the
   Johnson-Jackson and specified walls (scalars);
3. the two integral routes: one quadrature evaluation (default order 32) and the MC
   kernel's throughput (samples/s, 1 thread, after JIT warm-up);
4. the traced flights (docs/walls_bumpy.md section 8): their throughput (flights/s,
   1 thread) per geometry and slip, the traced table's build (disk cache bypassed),
   the traced wall's response() cost, and a Couette solve between each kind of
   bumpy wall (one-collision, traced, traced with the normal balance).

Usage: python benchmarks/bench_wall_integrals.py [--repeats 5]
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from granmc.flow.bumpy import BumpyWall, wall_table
from granmc.flow.closures import make_closure
from granmc.flow.walls import JohnsonJacksonWall, SpecifiedWall
from granmc.integrals.wall import WallGeometry, wall_mc, wall_quadrature

GEOMS = [WallGeometry(1.0, 1.0, "square"), WallGeometry(1.0, 1.3, "square"),
         WallGeometry(1.0, 1.0, "hexagonal"), WallGeometry(2.0, 2.4, "hexagonal")]


def per_call(f, n):
    t0 = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t0) / n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    R = args.repeats

    print("1. table build (quadrature of the reduced integrals + Chebyshev fit + check)")
    print(f"{'geometry':<34} {'build s':>8} {'degree':>7} {'outer':>6} {'max rel err':>12}")
    for g in GEOMS:
        times = []
        for _ in range(R):
            wall_table.cache_clear()
            t = wall_table(g)
            times.append(t.seconds)
        print(f"{g.lattice + f' sigma_w={g.sigma_w:g} s={g.spacing:g}':<34} "
              f"{statistics.median(times):>8.3f} {2 * (t.cx.size - 1):>7d} {t.ox.size - 1:>6d} "
              f"{t.max_rel_error:>12.2e}")

    cl = make_closure("lun", e=0.9)
    bw = BumpyWall(1.0, 1.0, 0.86)
    bw.response(0.3, 1.0, 0.5, cl)                 # table + JIT warm-up
    jj = JohnsonJacksonWall(0.5, 0.9)
    sp = SpecifiedWall(0.0)
    nu = np.linspace(0.05, 0.45, 100)
    T = np.linspace(0.5, 2.0, 100)
    sl = np.linspace(-1.0, 1.0, 100)
    rows = [("bumpy, scalars", lambda: bw.response(0.3, 1.0, 0.5, cl), 1, 20000),
            ("bumpy, 100-array (per element)", lambda: bw.response(nu, T, sl, cl), 100, 200),
            ("bumpy, scalars, s_hat = 1000 (outer)", lambda: bw.response(0.3, 1e-6, 1.0, cl), 1, 20000),
            ("johnson-jackson, scalars", lambda: jj.response(0.3, 1.0, 0.5, cl), 1, 20000),
            ("specified, scalars", lambda: sp.response(0.3, 1.0, 0.5, cl), 1, 20000)]
    print("\n2. response() cost")
    print(f"{'call':<34} {'us':>8}")
    for name, f, per, n in rows:
        us = statistics.median(per_call(f, n) for _ in range(R)) * 1e6 / per
        print(f"{name:<34} {us:>8.2f}")

    print("\n3. integral routes (geometry square sigma_w=1 s=1, s_hat=0.7, e_w=0.9)")
    g = GEOMS[0]
    wall_quadrature(g, 0.7, 0.9)
    q = statistics.median(per_call(lambda: wall_quadrature(g, 0.7, 0.9), 20) for _ in range(R))
    print(f"quadrature (default order and half of it for the error): {q * 1e3:.2f} ms per call")
    wall_mc(g, 0.7, 0.9, samples=1 << 15, threads=1)
    rates = [(1 << 22) / wall_mc(g, 0.7, 0.9, samples=1 << 22, seed=r, threads=1).seconds
             for r in range(R)]
    print(f"MC kernel, 1 thread: {statistics.median(rates) / 1e6:.2f} M samples/s")
    traced(R, cl)


def traced(R, cl):
    from granmc.flow import bumpy_traced
    from granmc.flow.couette_walls import solve_couette_walls
    from granmc.integrals.wall_traced import wall_traced_mc
    print("\n4. traced flights (1 thread; flights per second, collisions per flight)")
    print(f"{'geometry':<34} {'s_hat':>6} {'M flights/s':>12} {'coll/flight':>12}")
    wall_traced_mc(GEOMS[0], 0.5, 0.8, samples=1 << 15, threads=1)
    for g in GEOMS:
        for sh in (0.5, 4.0):
            runs = [wall_traced_mc(g, sh, 0.8, samples=1 << 20, seed=r, threads=1) for r in range(R)]
            rate = statistics.median((1 << 20) / r.seconds for r in runs)
            print(f"{g.lattice + f' sigma_w={g.sigma_w:g} s={g.spacing:g}':<34} {sh:>6g} "
                  f"{rate / 1e6:>12.2f} {runs[0].collisions_per_entry:>12.3f}")
    t0 = time.perf_counter()
    tab = bumpy_traced._build(GEOMS[0], 0.86, bumpy_traced.TABLE_SAMPLES, bumpy_traced.TABLE_SEED)
    print(f"traced table build, square s=1, e_w=0.86 (72 x 2^17 flights, default threads): "
          f"{time.perf_counter() - t0:.2f} s, max rel SE {tab.max_rel_se:.2e}")
    walls = {"one-collision": BumpyWall(1.0, 1.0, 0.86),
             "traced": BumpyWall(1.0, 1.0, 0.86, integrals="traced"),
             "traced + normal balance": BumpyWall(1.0, 1.0, 0.86, integrals="traced",
                                                  contact="normal-balance")}
    print(f"{'wall':<26} {'response us':>12} {'solve s':>8}  (L 20, U 1, lun e 0.9, nu_mean 0.3)")
    for name, w in walls.items():
        w.response(0.3, 1.0, 0.5, cl)
        us = statistics.median(per_call(lambda: w.response(0.3, 1.0, 0.5, cl), 5000)
                               for _ in range(R)) * 1e6
        f = (lambda w=w: solve_couette_walls(cl, L=20.0, U=1.0, bottom=w, top=None, nu_mean=0.3,
                                             propagate=False))
        f()
        sec = statistics.median(per_call(f, 1) for _ in range(R))
        print(f"{name:<26} {us:>12.2f} {sec:>8.3f}")


if __name__ == "__main__":
    main()
