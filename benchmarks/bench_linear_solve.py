"""Newton's linear solve: scipy's spsolve against granmc.flow.newton.solve_linear.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/bench_linear_solve.py [reps]

solve_linear solves systems of up to DENSE_SOLVE_MAX unknowns dense (LAPACK) and
larger ones with SuperLU under a minimum-degree ordering of J^T + J and threshold
pivoting (PIVOT_THRESHOLD); spsolve (COLAMD, full partial pivoting) was the solve
before.  Table 1: whole solves, the median of ``reps`` each, the two variants in
turns in one process (the linear solve swapped in place), and their ratio.
Table 2: the factors' non-zeros and one solve's time on the band case's Jacobians
on 201 points (the ones full partial pivoting fills in) under each ordering and
threshold.
"""
import statistics
import sys
import time

import numpy as np
from scipy.sparse.linalg import splu, spsolve

import granmc.flow.branches as br
import granmc.flow.newton as nw
from granmc.flow.bumpy import BumpyWall
from granmc.flow.closures import make_closure
from granmc.flow.continuation import follow_couette
from granmc.flow.couette_plates import solve_couette, solve_couette_gravity
from granmc.flow.couette_walls import solve_couette_walls
from granmc.flow.walls import JohnsonJacksonWall

REPS = int(sys.argv[1]) if len(sys.argv) > 1 else 7
NEW = nw.solve_linear


def OLD(J, R):
    return spsolve(J, R)


def use(f):
    nw.solve_linear = f
    br.solve_linear = f


def cases():
    lun95, lun9 = make_closure("lun", 0.95), make_closure("lun", 0.9)
    lun_ls = make_closure("lun", 0.9, g0="lun-savage")
    band = dict(L=30, U=1, N=0.05)
    jj, bw = JohnsonJacksonWall(0.5, 0.9), BumpyWall(1.0, 1.0, 0.86)
    start = solve_couette(lun95, Q=2.5e-4, **band)
    return [
        ("band single solve, 201 points", lambda: solve_couette(lun95, Q=5e-4, branches="none", **band)),
        ("lun e=0.9 single solve, 801 points",
         lambda: solve_couette(lun9, L=20, U=1, Q=0.002, N=1, points=801, branches="none")),
        ("lun gravity full single solve",
         lambda: solve_couette_gravity(lun9, L=20, U=8, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002,
                                       density="full", branches="none")),
        ("JJ walls nu_mean=0.3, single solve",
         lambda: solve_couette_walls(lun_ls, L=20, U=1, bottom=jj, top=jj, nu_mean=0.3, stability=None)),
        ("JJ walls N=0.1, single solve",
         lambda: solve_couette_walls(lun9, L=20, U=1, bottom=jj, top=jj, N=0.1, stability=None)),
        ("bumpy walls nu_mean=0.3, single solve",
         lambda: solve_couette_walls(lun_ls, L=20, U=1, bottom=bw, top=bw, nu_mean=0.3, stability=None)),
        ("band continuation in Q, 61 points",
         lambda: follow_couette(lun95, Q=2.5e-4, parameter="Q", to=6e-4, start=start, points=61, **band)),
        ("band default search (auto), 201 points", lambda: solve_couette(lun95, Q=5e-4, **band)),
    ]


def whole_solves():
    print(f"# whole solves, medians of {REPS}, spsolve and solve_linear in turns")
    print(f"{'case':40s} {'spsolve ms':>11s} {'solve_linear ms':>16s} {'ratio':>6s}")
    for name, fn in cases():
        t = {OLD: [], NEW: []}
        for f in t:
            use(f)
            fn()                       # warm-up (numba, caches)
        for _ in range(REPS):
            for f in t:
                use(f)
                t0 = time.perf_counter()
                fn()
                t[f].append(time.perf_counter() - t0)
        a, b = (statistics.median(t[f]) * 1e3 for f in (OLD, NEW))
        print(f"{name:40s} {a:11.2f} {b:16.2f} {b / a:6.2f}")
    use(NEW)


def orderings():
    caught = []

    def record(J, R):
        caught.append((J.tocsc(), R))
        return NEW(J, R)
    use(record)
    solve_couette(make_closure("lun", 0.95), L=30, U=1, Q=5e-4, N=0.05, branches="none")
    use(NEW)
    print("\n# the band case's Jacobians on 201 points: factor non-zeros and ms per solve (median of 15)")
    variants = [("COLAMD", 1.0), ("COLAMD", 0.01), ("MMD_AT_PLUS_A", 1.0), ("MMD_AT_PLUS_A", 0.1),
                ("MMD_AT_PLUS_A", nw.PIVOT_THRESHOLD)]
    print(f"{'iteration':>9s} {'nnz(J)':>7s} " + " ".join(f"{p + '/' + str(th):>24s}" for p, th in variants))
    for k, (J, R) in enumerate(c for c in caught if c[0].shape[0] > nw.DENSE_SOLVE_MAX):
        cells = []
        for pc, th in variants:
            lu = splu(J, permc_spec=pc, diag_pivot_thresh=th)
            ts = []
            for _ in range(15):
                t0 = time.perf_counter()
                splu(J, permc_spec=pc, diag_pivot_thresh=th).solve(R)
                ts.append(time.perf_counter() - t0)
            cells.append(f"{lu.L.nnz + lu.U.nnz:>9d} {np.median(ts) * 1e3:6.3f} ms")
        print(f"{k:9d} {J.nnz:7d} " + " ".join(f"{c:>24s}" for c in cells))


if __name__ == "__main__":
    whole_solves()
    orderings()
