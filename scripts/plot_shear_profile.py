"""Example profile plot (docs/shear_profile.png): gravity-free (cos branch,
lambda > 0, and cosh branch, lambda < 0) under three closures, and gravity with
mean vs full density.  Same labels, units and packing marks as
``granmc couette --plot`` (granmc.flow.plotting).

Run:  python scripts/plot_shear_profile.py [docs/shear_profile.png]
"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from granmc.flow.closures import ClosedFormClosure
from granmc.flow.lun import LunClosure, LunCollisionalClosure
from granmc.flow.plotting import PROFILE_LABELS, RCP
from granmc.flow.couette_plates import solve_couette, solve_couette_gravity
from granmc.paths import check_output_path


#: plates and load: U and N of the gravity-free row keep nu at 0.37-0.44, the faster
#: plates of the gravity row keep the bed at 0.38-0.52 (U = 1, N = 1 would pack it past
#: the densest packing of spheres, a state granmc refuses)
FLAT = dict(L=20, U=3, N=1 / 3, points=201)
GRAV = dict(L=20, U=8, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002, points=201)


def main(path="docs/shear_profile.png"):
    check_output_path("path", path)
    cf = ClosedFormClosure(0.9, 1.0)
    pos = solve_couette(cf, Q=0.002, **FLAT)
    neg = solve_couette(cf, Q=-0.002, **FLAT)
    runs = [
        (f"J&S83, Q = 0.002 (λ = {pos.lam:.2f})", pos),
        (f"J&S83, Q = −0.002 (λ = {neg.lam:.2f})", neg),
        ("Lun84 collisional, Q = 0.002", solve_couette(LunCollisionalClosure(0.9), Q=0.002, **FLAT)),
        ("Lun84 full, Q = 0.002", solve_couette(LunClosure(0.9), Q=0.002, **FLAT)),
    ]
    full = solve_couette_gravity(cf, density="full", **GRAV)
    mean = solve_couette_gravity(cf, density="mean", rho_bar=full.rho_bar, **GRAV)
    grav = [("full density ρ(z)", full), (f"mean density ρ̄ = {full.rho_bar:.3f} (eq 51)", mean)]
    fig, ax = plt.subplots(2, 3, figsize=(12, 9.4))
    titles = (f"no gravity: plates at z = ±L/2 moving at ±U, U = {FLAT['U']:g}, "
              f"N = {FLAT['N']:.3g}",
              f"gravity g = {GRAV['G']:g}: z from the bottom plate (at rest), top plate at "
              f"U = {GRAV['U']:g}, N = {GRAV['N']:g} at the bottom, Q_bottom = 0.001, Q_top = 0.002")
    for row, group, title in ((ax[0], runs, titles[0]), (ax[1], grav, titles[1])):
        for lab, r in group:
            for a, v in zip(row, (r.u, r.T, r.nu)):
                a.plot(v, r.z, lw=1.6, label=f"{lab}: S/N = {r.S_over_N:.4f}")
        numax = max(float(np.max(r.nu)) for _, r in group)
        if numax >= RCP - 0.15:
            row[2].axvline(RCP, color="tab:red", ls="--", lw=1.2, label="random close packing ν = 0.64")
        for a, key in zip(row, ("u", "T", "nu")):
            a.set_xlabel(PROFILE_LABELS[key])
            a.grid(alpha=0.3)
        row[0].set_ylabel(PROFILE_LABELS["z"])
        row[1].set_title(title, fontsize=9.5)
        # one legend per row, below its panels, where it covers no curve
        h, lab = row[2].get_legend_handles_labels()
        row[1].legend(h, lab, fontsize=8.5, loc="upper center", bbox_to_anchor=(0.5, -0.16),
                      ncol=2, frameon=False)
    fig.suptitle("granmc couette: plane Couette flow, e = 0.9, α = 1, gap L = 20; g0 "
                 "Carnahan-Starling\nJ&S83 = Jenkins & Savage (1983) closed forms, Lun84 = Lun "
                 "et al. (1984); reduced units m = σ = 1, τ the time unit of the inputs", fontsize=10)
    fig.subplots_adjust(left=0.07, right=0.98, top=0.89, bottom=0.12, wspace=0.28, hspace=0.62)
    fig.savefig(path, dpi=100)
    print(path)


if __name__ == "__main__":
    main(*sys.argv[1:])
