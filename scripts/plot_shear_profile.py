"""Example profile plot: gravity-free (cos branch), and gravity with mean vs full density.

Run:  python scripts/plot_shear_profile.py [docs/shear_profile.png]
"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

from granmc.flow.closures import ClosedFormClosure, LunClosure, LunCollisionalClosure
from granmc.flow.shear import solve_couette, solve_couette_gravity


def main(path="docs/shear_profile.png"):
    cf = ClosedFormClosure(0.9, 1.0)
    runs = [
        ("JS83, Q=0.002 (λ>0)", solve_couette(cf, L=20, U=1, Q=0.002, N=1, points=201)),
        ("JS83, Q=-0.002 (λ<0)", solve_couette(cf, L=20, U=1, Q=-0.002, N=1, points=201)),
        ("Lun84 coll., Q=0.002", solve_couette(LunCollisionalClosure(0.9), L=20, U=1, Q=0.002, N=1,
                                               points=201)),
        ("Lun84 full, Q=0.002", solve_couette(LunClosure(0.9), L=20, U=1, Q=0.002, N=1, points=201)),
    ]
    full = solve_couette_gravity(cf, L=20, U=1, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002,
                                 density="full", points=201)
    mean = solve_couette_gravity(cf, L=20, U=1, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002,
                                 density="mean", rho_bar=full.rho_bar, points=201)
    fig, ax = plt.subplots(2, 3, figsize=(11, 7))
    for lab, r in runs:
        for a, v in zip(ax[0], (r.u, r.T, r.nu)):
            a.plot(v, r.z, label=f"{lab}: S/N={r.S_over_N:.4f}")
    for lab, r in (("full density", full), (f"mean density ρ̄={full.rho_bar:.3f}", mean)):
        for a, v in zip(ax[1], (r.u, r.T, r.nu)):
            a.plot(v, r.z, label=f"{lab}: S/N={r.S_over_N:.4f}")
    for row, title in zip(ax, ("gravity-free, z in [-L/2, L/2]", "gravity G=0.002, z in [0, L]")):
        for a, lab in zip(row, ("u", "T", "ν")):
            a.set_xlabel(lab)
            a.grid(alpha=0.3)
        row[0].set_ylabel("z")
        row[1].set_title(title)
        row[0].legend(fontsize=7)
    fig.suptitle("granmc shear: e=0.9, α=1, L=20, U=1, N=1 (reduced units m=σ=1)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    print(path)


if __name__ == "__main__":
    main(*sys.argv[1:])
