"""Cost of the steady-state search and stability test against the single solve.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/bench_branches.py

For each case: the median time (of REPS) of ``branches="none"`` (the single
solve, without the search), of ``"auto"`` (the default) and of ``"all"``, and
the ratios, all measured in this one run.  The budget: auto/none <= 3
for the boundary-value problem.  Prints the number of branches found too, and
the search's extra cost per state found, (auto - none)/states over none (the
per-state measure proposed where four states' verdicts alone exceed the budget).
"""
import sys

from bench_shear import median_time       # the benchmarks' timer (this folder is on sys.path)
from granmc.flow.closures import make_closure
from granmc.flow.couette_plates import solve_couette, solve_couette_gravity

REPS = int(sys.argv[1]) if len(sys.argv) > 1 else 5
GRAV = dict(L=20, U=8, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002)   # U = 1 packs past 0.7405

CASES = [
    ("lun e=0.95 uniform (two roots)", lambda **k: solve_couette(make_closure("lun", 0.95), L=10, U=2,
                                                                  Q=0, N=2, **k)),
    ("lun e=0.9 flat Q=0.002", lambda **k: solve_couette(make_closure("lun", 0.9), L=20, U=1,
                                                          Q=0.002, N=1, **k)),
    ("lun e=0.9 flat dilute N=0.03", lambda **k: solve_couette(make_closure("lun", 0.9), L=20, U=1,
                                                                Q=3e-5, N=0.03, **k)),
    ("lun e=0.95 band Q=5e-4 L=30", lambda **k: solve_couette(make_closure("lun", 0.95), L=30,
                                                               U=1, Q=5e-4, N=0.05, **k)),
    ("closed gravity mean", lambda **k: solve_couette_gravity(make_closure("closed", 0.9),
                                                              density="mean", rho_bar=0.8,
                                                              **GRAV, **k)),
    ("closed gravity full", lambda **k: solve_couette_gravity(make_closure("closed", 0.9),
                                                              density="full", **GRAV, **k)),
    ("lun gravity full", lambda **k: solve_couette_gravity(make_closure("lun", 0.9),
                                                           density="full", **GRAV, **k)),
]


def main():
    print(f"# branch search cost, points = 201, median of {REPS} (all 'all' of 1)")
    print(f"{'case':32s} {'none s':>8s} {'auto s':>8s} {'all s':>8s} {'auto/none':>9s} "
          f"{'all/none':>9s} {'branches':>8s} {'stable':>6s} {'per state':>9s}")
    for name, fn in CASES:
        fn(branches="none")          # warm-up (numba, caches)
        t0, _ = median_time(lambda: fn(branches="none"), REPS)
        t1, r = median_time(lambda: fn(branches="auto", select=0), REPS)
        states = len(r.branches)
        t2, ra = median_time(lambda: fn(branches="all", select=0), 1)
        print(f"{name:32s} {t0:8.3f} {t1:8.3f} {t2:8.3f} {t1 / t0:9.2f} {t2 / t0:9.2f} "
              f"{len(ra.branches):8d} {sum(b.stable for b in ra.branches):6d} {(t1 - t0) / states / t0:9.2f}")


if __name__ == "__main__":
    main()
