"""
Uniform shear: every steady state, S/N against N
================================================

Uniform simple shear between plates (no wall flux) at a fixed shear rate has a
steady state wherever the viscous heating balances the dissipation on the
isobar p(nu, T) = N.  :func:`granmc.flow.branches.uniform_roots` finds every such
root; with the full Lun et al. (1984) closure there can be more than one at the
same N.  Here S/N and nu of each root against N, shear rate u' = 0.1, e = 0.9.
The slope is the sign of d(heating - dissipation)/d(nu) at the root; under
pressure control the root of slope + is stable to the uniform mode and the
other is not (``docs/couette.md``, "The uniform case").  Below some N there is
no uniform steady state at all.
"""
import matplotlib.pyplot as plt
import numpy as np

from granmc import make_closure
from granmc.flow.branches import uniform_roots
from granmc.flow.plotting import show_or_save

closure = make_closure("lun", 0.9, g0="lun-savage")
Ns = np.logspace(-2, 1, 40)
pts = []                                    # (N, index of the root, nu, S/N, slope)
for N in Ns:
    for i, r in enumerate(uniform_roots(closure, 0.1, N)):
        pts.append((N, i, r["nu"], r["S_over_N"], r["slope"]))
pts = np.array(pts)

fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8), sharex=True)
for slope, marker, label in ((1, "o", "dense root (slope +)"), (-1, "x", "dilute root (slope −)")):
    sel = pts[:, 4] == slope
    a1.semilogx(pts[sel, 0], pts[sel, 3], marker, ms=4, ls="none", label=label)
    a2.semilogx(pts[sel, 0], pts[sel, 2], marker, ms=4, ls="none", label=label)
a1.set_xlabel("normal stress N")
a1.set_ylabel("S/N")
a2.set_xlabel("normal stress N")
a2.set_ylabel("solid fraction ν of the root")
a2.axhline(0.64, color="tab:red", ls="--", lw=1, label="ν_max of lun-savage g0")
for a in (a1, a2):
    a.grid(alpha=0.3)
    a.legend(fontsize=8)
fig.suptitle("uniform shear, closure lun, e = 0.9, u' = 0.1: every root of the energy balance")
fig.tight_layout()
counts = np.bincount(np.unique(pts[:, 0], return_counts=True)[1])
print("number of roots per N:", {k: int(v) for k, v in enumerate(counts) if v},
      f"of {len(Ns)} N; smallest N with a root: {pts[:, 0].min():.3g}")

# as a script: a window, or branches.png where no window can open
show_or_save(fig, "branches.png")
