"""Wall-model Couette benchmark: Johnson-Jackson and bumpy walls against specified walls.

Run:  python benchmarks/bench_walls.py [reps]
For each closure and load control, the median time (over ``reps`` repeats,
interleaved so that machine load hits all columns alike) of

* ``jj``:        solve_couette_walls with JohnsonJacksonWall(0.5, 0.9) at both walls,
                 the single solve (stability=None; every wall column is);
* ``jj+st``:     the same with its default linear-stability test of the solution
                 (on the coarsest resolving grid, from 31 points);
* ``spec``:      the same flow with specified walls and Q = 0, the single solve
                 (the reference of the speed targets): solve_couette(..., branches="none") with
                 pressure control (a uniform solution: one Newton step from an
                 exact uniform start), the wall solver with SpecifiedWall(0) with
                 volume control;
* ``auto``:      what ``granmc couette`` runs by default with specified walls:
                 solve_couette with its default branches="auto" (the steady-state
                 search and the stability test).  Pressure control
                 only: ``granmc couette`` has no volume control with specified walls;
* ``spec Q=jj``: specified walls with the flux the JJ walls let through (a
                 non-uniform profile of the same kind), single solve;
* ``bumpy``:     BumpyWall(sigma_w = 1, s = 1, square, e_w = 0.86) at both walls,
                 its table built beforehand (the build time is printed once);

and the ratios jj/spec (the JJ speed target: <= 3), jj/auto, jj/(Q=jj) and
bumpy/spec (the bumpy speed target: <= 10).
Also: the JJ solve's path and Newton iterations (of the final solve).
"""
import inspect
import statistics
import sys
import time

from granmc.flow.bumpy import BumpyWall, wall_table
from granmc.flow.closures import make_closure
from granmc.flow.couette_walls import solve_couette_walls
from granmc.flow.couette_plates import solve_couette
from granmc.flow.walls import JohnsonJacksonWall, SpecifiedWall

L, U, POINTS = 20.0, 1.0, 201
JJ = JohnsonJacksonWall(0.5, 0.9)
# the single solve; code without the stability test (an older tree, for an A/B) takes no keyword
SINGLE = ({"stability": None} if "stability" in inspect.signature(solve_couette_walls).parameters
          else {})
BUMPY = BumpyWall(1.0, 1.0, 0.86, "square")


def timed(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(reps: int = 7):
    t = time.perf_counter()
    wall_table(BUMPY.geometry)                          # built once per geometry, then cached
    build = time.perf_counter() - t
    print(f"Couette L={L} U={U} points={POINTS}, walls johnson-jackson(phi=0.5, e_w=0.9) and "
          f"bumpy(sigma_w=1, s=1, square, e_w=0.86; table built in {build:.2f} s); "
          f"median of {reps} interleaved repeats, times in ms")
    print(f"{'closure':>16} {'load':>12} {'path':>8} {'it':>3} {'jj':>7} {'jj+st':>7} {'spec':>7} "
          f"{'auto':>7} {'spec Q=jj':>10} {'bumpy':>7} {'jj/spec':>8} {'jj/auto':>8} {'jj/Q=jj':>8} "
          f"{'bumpy/spec':>11}")
    for kind in ("closed", "lun-collisional", "lun", "lun-mfix"):
        cl = make_closure(kind, 0.9)
        for load in (dict(N=0.1), dict(nu_mean=0.3)):     # N = 1 packs these walls past 0.7405
            jj = lambda: solve_couette_walls(cl, L=L, U=U, bottom=JJ, points=POINTS, **load, **SINGLE)
            ref = jj()                                                       # warm-up
            Qjj = -ref.walls["bottom"]["energy_flux"]
            fns = {"jj": jj, "bumpy": lambda: solve_couette_walls(cl, L=L, U=U, bottom=BUMPY,
                                                                  points=POINTS, **load, **SINGLE)}
            if SINGLE:
                fns["jj+st"] = lambda: solve_couette_walls(cl, L=L, U=U, bottom=JJ, points=POINTS,
                                                           **load)
            if "N" in load:
                N = load["N"]
                fns["spec"] = lambda: solve_couette(cl, L=L, U=U, Q=0.0, N=N, points=POINTS,
                                                    branches="none")
                fns["auto"] = lambda: solve_couette(cl, L=L, U=U, Q=0.0, N=N, points=POINTS)
                fns["sq"] = lambda: solve_couette(cl, L=L, U=U, Q=Qjj, N=N, points=POINTS,
                                                  branches="none")
            else:
                fns["spec"] = lambda: solve_couette_walls(cl, L=L, U=U, bottom=SpecifiedWall(0.0),
                                                          points=POINTS, **load, **SINGLE)
                fns["sq"] = lambda: solve_couette_walls(cl, L=L, U=U, bottom=SpecifiedWall(Qjj),
                                                        points=POINTS, **load, **SINGLE)
            for fn in fns.values():
                fn()
            ts = {k: [] for k in fns}
            for _ in range(reps):
                for key, fn in fns.items():
                    ts[key].append(timed(fn))
            m = {k: statistics.median(v) * 1e3 for k, v in ts.items()}
            name = "N=%g" % load["N"] if "N" in load else "nu_mean=%g" % load["nu_mean"]
            auto = f"{m['auto']:7.1f}" if "auto" in m else f"{'-':>7}"
            rauto = f"{m['jj'] / m['auto']:8.2f}" if "auto" in m else f"{'-':>8}"
            jst = f"{m['jj+st']:7.1f}" if "jj+st" in m else f"{'-':>7}"
            print(f"{kind:>16} {name:>12} {ref.path:>8} {ref.iterations:3d} {m['jj']:7.1f} {jst} "
                  f"{m['spec']:7.1f} {auto} {m['sq']:10.1f} {m['bumpy']:7.1f} "
                  f"{m['jj'] / m['spec']:8.2f} {rauto} {m['jj'] / m['sq']:8.2f} "
                  f"{m['bumpy'] / m['spec']:11.2f}", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
