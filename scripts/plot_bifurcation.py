"""Bifurcation picture of uniform plane shear with the full Lun et al. (1984) closure:
S/N and nu of every uniform steady state against the shear rate u' = 2U/L
at fixed normal stress N, stable branches solid, unstable dashed.

Run:  python scripts/plot_bifurcation.py [out.png]     (default docs/bifurcation.png)

Steady states: granmc.flow.branches.uniform_roots (every root of
mu u'^2 = gamma on p = N, polished to rounding).  Stability: the linearised
balance laws on a gap L = 10 (granmc.flow.stability), two controls:
"lid" (the default of solve_couette: a massless lid carries N, mass conserved,
the gap free) decides the line style; "reservoir" (L, U, Q = 0 and N held, mass
exchanged with a reservoir) is marked with open circles where it differs.  Roots denser than the densest packing of spheres (0.7405), which
Carnahan-Starling's g0 (finite up to nu = 1) admits, are not flows and are not drawn.
Reduced units: particle diameter sigma = 1, mass m = 1, so u'
is in units of (T_unit)^1/2/sigma and N in m T_unit/sigma^3 with T_unit the unit of
the granular temperature.
"""
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from granmc.flow.branches import uniform_roots  # noqa: E402
from granmc.flow.closures import make_closure  # noqa: E402
from granmc.flow.stability import stability_of_state  # noqa: E402
from granmc.theory.inputs import DENSEST_PACKING  # noqa: E402

E, L, POINTS = 0.9, 10.0, 21
NS = (0.1, 1.0, 10.0)


def stable(cl, root, up, N, control):
    z = np.linspace(-L / 2, L / 2, POINTS)
    u = up * z
    return stability_of_state(cl, z, np.full(POINTS, root["nu"]), u, np.full(POINTS, root["T"]),
                              Qb=0.0, Qt=0.0, N=N, P_zz=np.full(POINTS, N),
                              control=control).stable


def fold(cl, N, lo=1e-2, hi=1e2):
    """The shear rate where the dense and the dilute root meet (bisection on the
    number of uniform roots: 2 below the fold, 0 above)."""
    for _ in range(60):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if len(uniform_roots(cl, mid, N)) >= 2 else (lo, mid)
    return lo


def main(out="docs/bifurcation.png"):
    cl = make_closure("lun", E)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    colours = dict(zip(NS, ("C0", "C1", "C2")))
    for N in NS:
        uf = fold(cl, N)
        ups = np.unique(np.concatenate([np.logspace(-2, np.log10(0.9 * uf), 24),
                                        uf * (1 - np.logspace(-1, -6, 12))]))
        print(f"N = {N:g}: fold at u' = {uf:.6g}")
        rows = []          # (up, branch index by density, S/N, nu, stable_p, stable_v)
        for up in ups:
            roots = sorted(uniform_roots(cl, up, N), key=lambda r: -r["nu"])
            for k, rt in enumerate(roots):
                if rt["nu"] > DENSEST_PACKING:       # not a flow of spheres: not drawn
                    continue
                rows.append((up, k, rt["S_over_N"], rt["nu"], stable(cl, rt, up, N, "lid"),
                             stable(cl, rt, up, N, "reservoir")))
        for k in sorted({r[1] for r in rows}):
            br = [r for r in rows if r[1] == k]
            x = np.array([r[0] for r in br])
            for ax, col in ((ax1, 2), (ax2, 3)):
                y = np.array([r[col] for r in br])
                sp = np.array([r[4] for r in br])
                for flag, ls in ((True, "-"), (False, "--")):
                    yy = np.where(sp == flag, y, np.nan)
                    ax.plot(x, yy, ls, color=colours[N], lw=1.8,
                            label=(f"N = {N:g}" if flag and k == 0 and ax is ax1 else None))
                sv = np.array([r[5] for r in br])
                diff = sv != sp
                if np.any(diff):
                    ax.plot(x[diff], y[diff], "o", mfc="none", color=colours[N], ms=4)
    ax1.set_xscale("log")
    ax1.set_xlabel(r"shear rate $u' = 2U/L$  [$T_u^{1/2}/\sigma$]")
    ax1.set_ylabel(r"$S/N$")
    ax1.set_title(f"uniform shear, full Lun closure, e = {E}, CS g0")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.axhline(0.64, color="0.6", lw=0.8, ls=":")
    ax2.axhline(DENSEST_PACKING, color="tab:red", lw=0.8, ls="--")
    # both labels at the left, where no branch reaches these densities
    ax2.text(1.1e-2, 0.55, "random close packing 0.64", fontsize=8, color="0.4", ha="left", va="top")
    ax2.text(1.1e-2, 0.82, f"densest packing {DENSEST_PACKING:.4f}: denser roots not drawn",
             fontsize=8, color="tab:red", ha="left", va="bottom")
    ax2.set_ylim(None, 2.0)
    ax2.set_xlabel(r"shear rate $u' = 2U/L$  [$T_u^{1/2}/\sigma$]")
    ax2.set_ylabel(r"solid fraction $\nu$")
    ax2.set_title("dense (upper) and dilute (lower) branch")
    ax1.plot([], [], "k-", label="stable (loaded lid)")
    ax1.plot([], [], "k--", label="unstable (loaded lid)")
    ax1.plot([], [], "ko", mfc="none", ms=4, label=f"stability differs, reservoir control (L = {L:g})")
    ax1.legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 0.0), framealpha=0.9)
    ax1.set_ylim(0.2, None)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
