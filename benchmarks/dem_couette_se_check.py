"""Are the shear cell's within-run standard errors honest?  Runs R replicas of a
small dem-couette case and compares the scatter of the replica means with the
rms within-run SE of each observable (docs/dem.md, "Shear cell between bumpy walls").

    nice /work/main/.venv/bin/python benchmarks/dem_couette_se_check.py [R] [strain] [seed]
"""
import math
import os
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem import DemCouette, run_dem_couette  # noqa: E402

warnings.simplefilter("ignore")
R = int(sys.argv[1]) if len(sys.argv) > 1 else 6
strain = float(sys.argv[2]) if len(sys.argv) > 2 else 20.0
seed = int(sys.argv[3]) if len(sys.argv) > 3 else 100
r = run_dem_couette(DemCouette(e=0.9, e_wall=0.8, L=8.0, U=4.0, Lx=6.0, Ly=6.0, nu_mean=0.3, wall_band=1.5,
                               strain=strain, seed=seed, replicas=R))
print(f"{R} replicas, strain {strain:g}, seed {seed}, {r.run['seconds']:.0f} s")
print(f"| observable | mean of {R} | sd of the replica means | rms within-run SE | ratio |")
print("|---|---|---|---|---|")
reps = r.replica_results


def row(name, get, getse):
    v = np.array([get(x) for x in reps])
    s = np.array([getse(x) for x in reps])
    rms = math.sqrt(np.mean(s ** 2))
    print(f"| {name} | {v.mean():.4f} | {v.std(ddof=1):.4f} | {rms:.4f} | {v.std(ddof=1) / rms:.2f} |")


for k in ("S", "N", "S_over_N", "S_wall", "N_wall"):
    row(k, lambda x, k=k: getattr(x, k), lambda x, k=k: getattr(x, k + "_stderr"))
row("T, centre", lambda x: x.centre["T"], lambda x: x.centre["T_stderr"])
row("nu, centre", lambda x: x.centre["nu"], lambda x: x.centre["nu_stderr"])
row("slip, bottom", lambda x: x.walls["bottom"]["slip"], lambda x: x.walls["bottom"]["slip_stderr"])
row("T, bottom wall layer", lambda x: x.walls["bottom"]["T"], lambda x: x.walls["bottom"]["T_stderr"])
print("momentum balance (wall - centre):", {k: (round(v["diff"], 4), round(v["stderr"], 4), round(v["z"], 2))
                                           for k, v in r.momentum_balance.items()})
