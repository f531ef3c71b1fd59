"""Cost of a dem-couette point against the homogeneous-shear engine.

One run of each, same machine, same session, alternating: homogeneous shear
(``DemShear``, Lees-Edwards box) and the shear cell between bumpy walls
(``DemCouette``), both at nu = 0.3, e = 0.9, k_n = 2e4, nominal shear rate 1
(so the same dt and the same steps per unit strain = per unit time), with
about the same number of flow spheres.  Prints the wall time of the LAMMPS
part, of the analysis, and the cost per flow sphere per unit time (and per
sphere-step).

    nice /work/main/.venv/bin/python benchmarks/dem_couette_cost.py [strain] [repeats]
"""
import os
import statistics
import sys
import time
import warnings

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem import DemShear, run_dem_shear  # noqa: E402
from granmc.dem import DemCouette, run_dem_couette  # noqa: E402
from granmc.dem.cell.engine import wall_sites  # noqa: E402

warnings.simplefilter("ignore")
strain = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 1
couette = DemCouette(nu_mean=0.3, e=0.9, e_wall=0.8, L=10.0, U=5.0, Lx=7.0, Ly=7.0, strain=strain,
                     stiffness=2e4, seed=1, replicas=1)
homog = DemShear(nu=0.3, e=0.9, particles=couette.n_flow, strain=strain, stiffness=2e4, seed=1, replicas=1)
rows = {"homogeneous (dem-shear)": [], "bumpy-wall cell (dem-couette)": []}
for _ in range(repeats):
    for name, case, run in (("homogeneous (dem-shear)", homog, run_dem_shear),
                            ("bumpy-wall cell (dem-couette)", couette, run_dem_couette)):
        t0 = time.perf_counter()
        r = run(case)
        total = time.perf_counter() - t0
        rows[name].append((r.run["seconds"], total, r.run["steps"], r.run["dt"]))
print(f"strain {strain:g} (nominal shear rate 1, so t = strain), {repeats} run(s) each, medians")
print("| engine | flow spheres | other atoms | steps | LAMMPS s | total s | us per sphere-step "
      "| ms per sphere per unit time | ratio |")
print("|---|---|---|---|---|---|---|---|---|")
base = None
for name, vals in rows.items():
    lam = statistics.median(v[0] for v in vals)
    tot = statistics.median(v[1] for v in vals)
    steps, dt = vals[0][2], vals[0][3]
    n = couette.n_flow
    other = (2 * len(wall_sites(couette.Lx, couette.Ly, couette.wall_spacing, couette.wall_lattice))
             if "couette" in name else 0)
    per_step = 1e6 * tot / (n * steps)
    per_time = 1e3 * tot / (n * steps * dt)
    base = base or per_time
    print(f"| {name} | {n} | {other} | {steps} | {lam:.1f} | {tot:.1f} | {per_step:.2f} | {per_time:.2f} "
          f"| {per_time / base:.2f} |")
