"""Wall-model Couette benchmark (issue 17): Johnson-Jackson walls against specified walls.

Run:  python benchmarks/bench_walls.py [reps]
For each closure and load control, the median time (over ``reps`` repeats,
interleaved so that machine load hits all columns alike) of

* ``jj``:          solve_couette_walls with JohnsonJacksonWall(0.5, 0.9) at both walls;
* ``spec Q=0``:    the same flow with specified walls and Q = 0 (today's
                   solve_couette, a uniform solution: one Newton step);
* ``spec Q=jj``:   specified walls with the flux the JJ walls let through
                   (a non-uniform profile of the same kind);

and the ratios jj/spec (target: <= 3, issue 17).  With volume control the
specified-wall solves are volume-controlled too (the wall problem with
SpecifiedWall).  Also: the JJ solve's Newton iterations and path.
"""
import statistics
import sys
import time

from granmc.flow.closures import make_closure
from granmc.flow.couette_walls import solve_couette_walls
from granmc.flow.shear import solve_couette
from granmc.flow.walls import JohnsonJacksonWall, SpecifiedWall

L, U, POINTS = 20.0, 1.0, 201
JJ = JohnsonJacksonWall(0.5, 0.9)


def timed(fn):
    t = time.perf_counter()
    r = fn()
    return time.perf_counter() - t, r


def main(reps: int = 7):
    print(f"Couette L={L} U={U} points={POINTS}, walls johnson-jackson(phi=0.5, e_w=0.9); "
          f"median of {reps} interleaved repeats")
    print(f"{'closure':>16} {'load':>12} {'path':>8} {'it':>3} {'jj ms':>8} {'spec Q=0 ms':>12} "
          f"{'spec Q=jj ms':>13} {'jj/Q=0':>7} {'jj/Q=jj':>8}")
    for kind in ("closed", "lun-collisional", "lun", "lun-mfix"):
        cl = make_closure(kind, 0.9)
        for load in (dict(N=1.0), dict(nu_mean=0.3)):
            ref = solve_couette_walls(cl, L=L, U=U, bottom=JJ, points=POINTS, **load)   # warm-up
            Qjj = -ref.walls["bottom"]["energy_flux"]
            if "N" in load:
                spec0 = lambda: solve_couette(cl, L=L, U=U, Q=0.0, N=load["N"], points=POINTS)
                specq = lambda: solve_couette(cl, L=L, U=U, Q=Qjj, N=load["N"], points=POINTS)
            else:
                spec0 = lambda: solve_couette_walls(cl, L=L, U=U, bottom=SpecifiedWall(0.0),
                                                    points=POINTS, **load)
                specq = lambda: solve_couette_walls(cl, L=L, U=U, bottom=SpecifiedWall(Qjj),
                                                    points=POINTS, **load)
            jj = lambda: solve_couette_walls(cl, L=L, U=U, bottom=JJ, points=POINTS, **load)
            spec0()
            specq()
            ts = {"jj": [], "s0": [], "sq": []}
            for _ in range(reps):
                for key, fn in (("jj", jj), ("s0", spec0), ("sq", specq)):
                    ts[key].append(timed(fn)[0])
            m = {k: statistics.median(v) for k, v in ts.items()}
            name = "N=%g" % load["N"] if "N" in load else "nu_mean=%g" % load["nu_mean"]
            print(f"{kind:>16} {name:>12} {ref.path:>8} {ref.iterations:3d} {m['jj'] * 1e3:8.1f} "
                  f"{m['s0'] * 1e3:12.1f} {m['sq'] * 1e3:13.1f} {m['jj'] / m['s0']:7.2f} "
                  f"{m['jj'] / m['sq']:8.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
