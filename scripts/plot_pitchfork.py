"""The shear-banding pitchfork of plane Couette flow, drawn by continuation.

Run:  python scripts/plot_pitchfork.py [out.png]     (default docs/pitchfork.png)

The full Lun et al. (1984) closure, e = 0.95, L = 30, U = 1, N = 0.05, Carnahan-
Starling g0, between specified walls losing the energy flux Q each; every branch
in Q from 2.5e-4 to 6e-4 on 61 points (granmc.flow.continuation.follow_couette),
stable (loaded lid, the default control) solid, unstable dashed: the symmetric
dense branch, the mirror pair of asymmetric states born at the pitchfork (followed
from Q = 6e-4 back to where they join the symmetric branch) and the dilute branch.
Left: the solid fraction at the bottom and top walls; right: S/N.  Reduced units
(sigma = m = 1).
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from granmc.flow.closures import make_closure  # noqa: E402
from granmc.flow.continuation import follow_couette  # noqa: E402
from granmc.flow.couette_plates import solve_couette  # noqa: E402

CASE = dict(L=30.0, U=1.0, N=0.05)
POINTS = 61


def branches(cl):
    out = []
    lo = solve_couette(cl, Q=2.5e-4, points=POINTS, **CASE)
    for b in lo.branches:                       # the symmetric dense and the dilute branch
        out.append(("symmetric" if b.nu_mean > 0.2 else "dilute",
                    follow_couette(cl, Q=2.5e-4, parameter="Q", to=6e-4, start=b.result,
                                   points=POINTS, **CASE)))
    hi = solve_couette(cl, Q=6e-4, points=POINTS, **CASE)
    for b in hi.branches:
        if b.symmetry.startswith("asymmetric"):
            out.append(("asymmetric", follow_couette(cl, Q=6e-4, parameter="Q", to=2.5e-4,
                                                     start=b.result, points=POINTS, **CASE)))
    return out


def main(out="docs/pitchfork.png"):
    cl = make_closure("lun", 0.95)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    colour = {"symmetric": "C0", "asymmetric": "C3", "dilute": "C2"}
    seen = set()
    crit = []
    for name, c in branches(cl):
        q = np.array([p.lam for p in c.points]) * 1e4
        st = np.array([p.unstable == 0 for p in c.points])
        for ax, keys in ((ax1, ("nu_bottom", "nu_top")), (ax2, ("S_over_N",))):
            for k in keys:
                y = np.array([p.summary[k] for p in c.points])
                for flag, ls in ((True, "-"), (False, "--")):
                    if not np.any(st == flag):
                        continue
                    lab = f"{name} ({'stable' if flag else 'unstable'})"
                    ax.plot(q, np.where(st == flag, y, np.nan), ls, color=colour[name], lw=1.8,
                            label=lab if (ax is ax1 and lab not in seen) else None)
                    seen.add(lab)
        crit += [b for b in c.bifurcations]
    crit = list({round(b.lam, 10): b for b in crit}.values())    # each point once
    for b in crit:
        for ax in (ax1, ax2):
            ax.axvline(b.lam * 1e4, color="0.5", lw=0.8, ls=":")
        print(f"{b.kind} at Q = {b.lam:.8g} +- {b.lam_tol:.2g} ({POINTS} points)")
    if crit:
        ax1.text(crit[0].lam * 1e4, 0.62, f" {crit[0].kind}, Q = {crit[0].lam:.4g}", color="0.3", fontsize=9)
    ax1.set_xlabel(r"wall energy flux $Q$  [$10^{-4}$, reduced]")
    ax1.set_ylabel(r"solid fraction at the walls $\nu(\pm L/2)$")
    ax1.set_title("Lun, e = 0.95, L = 30, U = 1, N = 0.05 (both walls' nu)")
    ax1.set_yscale("log")
    ax2.set_xlabel(r"wall energy flux $Q$  [$10^{-4}$, reduced]")
    ax2.set_ylabel(r"$S/N$")
    ax2.set_title("stress ratio of every branch")
    ax1.legend(fontsize=8, loc="center right")
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
