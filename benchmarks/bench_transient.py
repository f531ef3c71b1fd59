"""Cost of the time-dependent Couette solver (granmc.flow.transient) per unit time.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/bench_transient.py [REPS]

For each case and grid: the median wall time (of REPS) of one integration,
its accepted and rejected steps and Jacobians, and the cost per unit of
reduced time (seconds of wall time per 1000 time units), all in this one run.
Cases (all under the reservoir control, the one the tests' rates and landings are
checked under): the growth of the unstable mode of the shear-banding state (over
one e-folding 1/s0 = 1.8e5), its landing on the asymmetric state
(to a rate of 1e-13), and the start-up of a closed cell (volume control:
acoustic modes, so far shorter steps) to a steady state.
"""
import statistics
import sys
import time

import numpy as np

from granmc.flow.closures import make_closure
from granmc.flow.couette_plates import solve_couette
from granmc.flow.stability import linear_stability, system_of_result
from granmc.flow.transient import along_mode, integrate_couette, uniform_start

REPS = int(sys.argv[1]) if len(sys.argv) > 1 else 3


def band(points):
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, L=30, U=1, Q=5e-4, N=0.05, points=points, stability="reservoir")
    sym = next(b for b in r.branches if b.symmetry == "symmetric" and b.nu_mean > 0.3)
    return linear_stability(sym.result, cl, control="reservoir")


def cases(points):
    st = band(points)
    s0 = st.leading_eigenvalue.real
    yield ("band: growth over 1/s0", lambda: integrate_couette(st.vector["system"], along_mode(st, 1e-6),
                                                       1.0 / s0, rtol=1e-9, atol=1e-12))
    yield ("band: landing", lambda: integrate_couette(st.vector["system"], along_mode(st, 1e-3), 1e7,
                                              rtol=1e-7, atol=1e-10, steady_rate=1e-13, store=100))
    cl = make_closure("lun", 0.9)
    r0 = solve_couette(cl, L=20, U=1, Q=0.001, N=0.5, points=points, branches="none")
    sys_, _ = system_of_result(r0, cl, control="volume")
    w = np.full(points, 1.0)
    w[[0, -1]] = 0.5
    X0 = uniform_start(sys_, float(np.dot(w, r0.nu) / w.sum()), float(np.mean(r0.T)))
    yield ("closed cell start-up", lambda: integrate_couette(sys_, X0, 1e6, rtol=1e-6, atol=1e-9,
                                                     steady_rate=1e-11, store=100))


def main():
    print(f"# time-dependent solver, median of {REPS}")
    print(f"{'case':24s} {'points':>6s} {'wall s':>8s} {'t_end':>10s} {'steps':>6s} {'rej':>4s} "
          f"{'jac':>5s} {'s/1000 t':>9s}")
    for points in (31, 61, 121):
        for name, fn in cases(points):
            times, tr = [], None
            for _ in range(REPS):
                t0 = time.perf_counter()
                tr = fn()
                times.append(time.perf_counter() - t0)
            med = statistics.median(times)
            print(f"{name:24s} {points:6d} {med:8.3f} {tr.t[-1]:10.4g} {tr.steps:6d} "
                  f"{tr.rejected:4d} {tr.jacobians:5d} {1000 * med / tr.t[-1]:9.3g}")


if __name__ == "__main__":
    main()
