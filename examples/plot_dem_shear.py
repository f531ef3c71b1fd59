"""
The theory against discrete-element simulations of homogeneous shear
=====================================================================

S/N of steady homogeneous simple shear of 1000 frictionless soft spheres,
simulated by LAMMPS (Lees-Edwards boundaries, linear spring-dashpot contacts of
stiffness 2e4 tuned to the restitution e; ``docs/dem_sweep.csv``, the runs of
``docs/dem.md``), against three closures' prediction of the same state: the
seed's closed forms with alpha = 1, the full Lun et al. (1984) closure and
Garzo & Dufty (1999).  Error bars: one standard error of the DEM.  The closed
forms, whose S/N does not depend on nu, overpredict it by 11-25 % at e = 0.9 and
by 5-57 % at e = 0.7.  Lun and Garzo-Dufty follow the simulations at e = 0.9
(within 5.3 % from nu = 0.1 to 0.5, 10 % at 0.55), but at e = 0.7 they miss how S/N
falls with density, by up to 15 % in the dilute states and 31 % at nu = 0.55:
the Navier-Stokes order is not enough that far from e = 1 (``docs/dsmc.md``).
No LAMMPS is run here: the DEM numbers are the stored ones (``granmc run
scenes/dem_shear.toml`` runs a new case).
"""
import csv
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import granmc
from granmc.flow.homogeneous import predict_shear
from granmc.flow.plotting import show_or_save

try:
    here = Path(__file__).resolve().parent
except NameError:                      # run in a notebook or an exec'd namespace
    here = Path.cwd()
csv_path = next(p for p in (here.parent / "docs" / "dem_sweep.csv", Path("docs/dem_sweep.csv"))
                if p.exists())
with open(csv_path) as f:
    rows = [r for r in csv.DictReader(ln for ln in f if not ln.startswith("#"))
            if r["study"] == "alpha" and float(r["stiffness"]) == 2e4 and int(r["particles"]) == 1000]

fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.2), sharey=True)
for ax, e in zip(axes, (0.7, 0.9)):
    sel = sorted((r for r in rows if float(r["e"]) == e), key=lambda r: float(r["nu"]))
    nu = np.array([float(r["nu"]) for r in sel])
    ax.errorbar(nu, [float(r["S_over_N"]) for r in sel], yerr=[float(r["S_over_N_stderr"]) for r in sel],
                fmt="ko", ms=4, capsize=2, label="DEM (LAMMPS)")
    grid = np.linspace(nu.min(), nu.max(), 60)
    for name in ("closed", "lun", "garzo-dufty"):
        cl = granmc.make_closure(name, e, 1.0) if name == "closed" else granmc.make_closure(name, e)
        ax.plot(grid, [predict_shear(cl, x).S_over_N for x in grid], lw=1.5,
                label={"closed": "J&S83 closed forms, α = 1"}.get(name, name))
    ax.set_title(f"e = {e:g}")
    ax.set_xlabel(r"solid fraction $\nu$")
    ax.grid(alpha=0.3)
axes[0].set_ylabel(r"$S/N = -P_{xz}/P_{zz}$")
axes[0].legend(fontsize=8.5)
fig.suptitle("steady homogeneous shear: the DEM against three closures", fontsize=10)
fig.tight_layout()
for e in (0.7, 0.9):
    sel = [r for r in rows if float(r["e"]) == e]
    dev = {name: max(abs(predict_shear(granmc.make_closure(name, e), float(r["nu"])).S_over_N
                         / float(r["S_over_N"]) - 1) for r in sel) for name in ("lun", "garzo-dufty")}
    print(f"e = {e:g}: {len(sel)} DEM states; largest |S/N deviation|: "
          + ", ".join(f"{k} {v:.1%}" for k, v in dev.items()))

# as a script: a window, or dem_shear.png where no window can open
show_or_save(fig, "dem_shear.png")
