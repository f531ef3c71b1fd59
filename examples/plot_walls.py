"""
Walls that slip and heat: specified, Johnson-Jackson and bumpy walls
====================================================================

The same plane Couette flow (full Lun et al. (1984) closure with the Lun-Savage
g0, e = 0.9, gap L = 20, walls at ±U = ±1, normal stress N = 0.05) between three
kinds of wall: the paper's specified plates with no energy flux (u = ±U, Q = 0),
the Johnson & Jackson (1987) wall of MFIX and OpenFOAM (specularity 0.5, wall
restitution 0.9), and a wall of fixed spheres (square lattice, spacing = diameter
= 1, restitution 0.86), whose slip and heat follow from the geometry with no
fitted parameter.  Both slipping walls leave the middle of the gap colder and
denser than the specified plates do.  The Johnson-Jackson wall takes energy out
of the flow (energy flux < 0); the bumpy wall puts energy in (its slip is large,
and the work of the slip exceeds what its collisions dissipate), so the flow next
to it is hot and dilute and its centre colder and denser still.
"""
import matplotlib.pyplot as plt

import granmc
from granmc.flow.plotting import PROFILE_LABELS, show_or_save

closure = granmc.make_closure("lun", 0.9, g0="lun-savage")
kw = dict(L=20.0, U=1.0, N=0.05, points=201)
runs = {
    "specified plates, Q = 0": granmc.solve_couette(closure, Q=0.0, branches="none", **kw),
    "Johnson-Jackson, φ = 0.5, e_w = 0.9": granmc.solve_couette_walls(
        closure, bottom=granmc.JohnsonJacksonWall(0.5, 0.9), stability=None, **kw),
    "bumpy, σ_w = s = 1, e_w = 0.86": granmc.solve_couette_walls(
        closure, bottom=granmc.BumpyWall(1.0, 1.0, 0.86, "square"), stability=None, **kw),
}

fig, axes = plt.subplots(1, 3, figsize=(10.5, 4.4), sharey=True)
for label, r in runs.items():
    for ax, values in zip(axes, (r.u, r.T, r.nu)):
        ax.plot(values, r.z, lw=1.6, label=f"{label}: S/N = {r.S_over_N:.3f}")
for ax, key in zip(axes, ("u", "T", "nu")):
    ax.set_xlabel(PROFILE_LABELS[key])
    ax.grid(alpha=0.3)
axes[0].set_ylabel(PROFILE_LABELS["z"])
h, lab = axes[0].get_legend_handles_labels()
fig.legend(h, lab, loc="lower center", ncol=3, fontsize=8.5, frameon=False)
fig.suptitle("plane Couette flow between wall models: closure lun, g0 lun-savage, e = 0.9, "
             "L = 20, U = 1, N = 0.05", fontsize=10)
fig.tight_layout(rect=(0, 0.08, 1, 1))
for label, r in runs.items():
    w = (r.walls or {}).get("bottom")
    extra = f", slip {w['slip']:.3f}, wall energy flux {w['energy_flux']:+.2e}" if w else ""
    print(f"{label:38s} S/N {r.S_over_N:.4f}, nu {r.nu.min():.3f}-{r.nu.max():.3f}{extra}")

# as a script: a window, or walls.png where no window can open
show_or_save(fig, "walls.png")
