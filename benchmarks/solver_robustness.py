"""Newton's linear solve at the extremes: the walls' robustness scan under both solves.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/solver_robustness.py

The scan of docs/walls.md ("Known weak spots"): Johnson-Jackson walls, the closed
closure (e = 0.8) and Lun with the lun-savage g0 (e = 0.9), phi in {0.01, 0.1, 1},
e_w in {0.5, 0.9, 1}, L in {5, 40}, nu_mean in {0.05, 0.3, 0.55} and N in {0.01, 10},
101 points, U = 1, no stability test: 180 solves, each run with scipy's spsolve
and with granmc.flow.newton.solve_linear (dense up to 160 unknowns, else
threshold pivoting under a kept minimum-degree ordering).  Prints the outcome
counts (converged, or the ConvergenceError reason) of each, the cases whose
outcome differs, and the largest relative difference of S/N where both converged.
"""
import collections
import itertools
import time

from bench_linear_solve import NEW, OLD, use     # the two solves (this folder is on sys.path)
from granmc.errors import ConvergenceError
from granmc.flow.closures import make_closure
from granmc.flow.couette_walls import solve_couette_walls
from granmc.flow.walls import JohnsonJacksonWall


CLOSURES = {"closed e=0.8": make_closure("closed", 0.8),
            "lun e=0.9 (lun-savage)": make_closure("lun", 0.9, g0="lun-savage")}
LOADS = [("nu_mean", 0.05), ("nu_mean", 0.3), ("nu_mean", 0.55), ("N", 0.01), ("N", 10.0)]


def outcome(cl, phi, e_w, L, load):
    w = JohnsonJacksonWall(phi, e_w)
    try:
        r = solve_couette_walls(cl, L=L, U=1.0, bottom=w, top=w, points=101, stability=None,
                                **{load[0]: load[1]})
        return "converged", float(r.S_over_N)
    except ConvergenceError as exc:
        return exc.reason, None


def main():
    rows = []
    t = {OLD: 0.0, NEW: 0.0}
    for (name, cl), phi, e_w, L, load in itertools.product(CLOSURES.items(), (0.01, 0.1, 1.0),
                                                           (0.5, 0.9, 1.0), (5.0, 40.0), LOADS):
        got = {}
        for f in (OLD, NEW):
            use(f)
            t0 = time.perf_counter()
            got[f] = outcome(cl, phi, e_w, L, load)
            t[f] += time.perf_counter() - t0
        rows.append(((name, phi, e_w, L, load), got[OLD], got[NEW]))
    use(NEW)
    for label, k in (("spsolve", 1), ("solve_linear", 2)):
        c = collections.Counter(r[k][0] for r in rows)
        print(f"{label:13s} " + ", ".join(f"{v} {n}" for n, v in sorted(c.items())))
    print(f"total time: spsolve {t[OLD]:.1f} s, solve_linear {t[NEW]:.1f} s ({len(rows)} cases each)")
    differ = [r for r in rows if r[1][0] != r[2][0]]
    print(f"cases whose outcome differs: {len(differ)}")
    for case, a, b in differ:
        print(f"   {case}: spsolve {a[0]}, solve_linear {b[0]}")
    both = [abs(b[1] - a[1]) / abs(a[1]) for _, a, b in rows if a[1] is not None and b[1] is not None]
    print(f"largest relative difference of S/N where both converged: {max(both):.2e} ({len(both)} cases)")


if __name__ == "__main__":
    main()
