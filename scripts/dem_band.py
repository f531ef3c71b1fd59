"""Does a DEM shear cell between bumpy walls show the band the continuum predicts?

Run:  python scripts/dem_band.py --run [docs/dem_band.json]   (LAMMPS; about 30 min on 2 cores)
      python scripts/dem_band.py [docs/dem_band.json]         (the table and docs/dem_band.png from the stored run)

The cell of the walls how-to: frictionless spheres (e = 0.9) between two walls of
fixed spheres (square lattice, spacing = diameter = 1, e_w = 0.86), L = 20,
U = 1, Lx = Ly = 6, nu_mean = 0.4244 (a closed cell).  The continuum (full Lun
closure, Lun-Savage g0, bumpy walls, volume control) has three steady states
there: a symmetric one, unstable to an antisymmetric mode that grows at
8.2e-5 (an e-folding every 1200 units of strain at the cell's shear rate
2U/L = 0.1), and a stable mirror pair with the dense, cold band against one
wall.  The DEM is run to strain 4000 (3.3 e-foldings) in two replicas; each
replica's profiles (after the steadiness cut) are compared with the three
states: the asymmetry A = (nu near the top - nu near the bottom), averaged over
the outer thirds beyond the layered wall band.
"""
import json
import sys

import numpy as np

CASE = dict(e=0.9, e_wall=0.86, L=20.0, U=1.0, Lx=6.0, Ly=6.0, nu_mean=0.4244, wall_diameter=1.0,
            wall_spacing=1.0)
STRAIN, REPLICAS, SEED = 4000.0, 2, 11


def run(out):
    import granmc
    r = granmc.run_dem_couette(granmc.DemCouette(strain=STRAIN, replicas=REPLICAS, seed=SEED, **CASE))
    keep = ("z", "nu", "nu_stderr", "u", "u_stderr", "T", "T_stderr")

    def r6(v):      # six digits: the profiles' standard errors are far larger
        return [float(f"{x:.6g}") if x == x else None for x in np.asarray(v, float)]
    d = {"case": dict(CASE, strain=STRAIN, replicas=REPLICAS, seed=SEED),
         "profiles": {k: r6(r.profiles[k]) for k in keep},
         "replicas": [{k: r6(rr.profiles[k]) for k in keep} for rr in (r.replica_results or [])],
         "steady": {k: r.steady[k] for k in ("rule", "cut_strain", "n_eff")},
         "warnings": [w.code + ": " + w.message for w in r.warnings]}
    with open(out, "w") as f:
        json.dump(d, f, indent=0)
    print(f"wrote {out}")


def continuum():
    from granmc.flow.bumpy import BumpyWall
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_walls import solve_couette_walls
    cl = make_closure("lun", CASE["e"], g0="lun-savage")
    w = BumpyWall(CASE["wall_diameter"], CASE["wall_spacing"], CASE["e_wall"])
    r = solve_couette_walls(cl, L=CASE["L"], U=CASE["U"], bottom=w, top=w, nu_mean=CASE["nu_mean"],
                            points=201, branches="auto")
    return r.branches


def asymmetry(z, nu, L, band=3.0):
    lo = (z > -L / 2 + band) & (z < -L / 6)
    hi = (z < L / 2 - band) & (z > L / 6)
    # to the four printed digits, without the sign of a rounding-level zero (a symmetric
    # state's A is +-1e-12 by the CPU's rounding)
    return round(float(np.nanmean(nu[hi]) - np.nanmean(nu[lo])), 4) + 0.0


def main(path="docs/dem_band.json"):
    with open(path) as f:
        d = json.load(f)
    L = CASE["L"]
    print(f"# DEM (strain {d['case']['strain']:g}, {len(d['replicas'])} replicas) against the continuum's states")
    print(f"{'':28s} {'A = nu_top - nu_bottom':>24s} {'nu centre':>10s} {'T centre':>10s}")
    rows = []
    for k, rr in enumerate(d["replicas"]):
        z, nu, T = (np.asarray(rr[key], float) for key in ("z", "nu", "T"))
        mid = np.abs(z) < 0.1 * L
        rows.append((f"DEM replica {k}", asymmetry(z, nu, L), np.nanmean(nu[mid]), np.nanmean(T[mid]), z, nu, T))
    for b in continuum():
        r = b.result
        mid = np.abs(r.z) < 0.1 * L
        name = f"continuum [{b.index}] {'stable' if b.stable else 'unstable'}"
        rows.append((name + f" {b.symmetry.split(',')[0]}", asymmetry(r.z, r.nu, L), float(np.mean(r.nu[mid])),
                     float(np.mean(r.T[mid])), r.z, r.nu, r.T))
    for name, A, nc, tc, *_ in rows:
        print(f"{name:28s} {A:24.4f} {nc:10.4f} {tc:10.5f}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.4))
    for name, A, nc, tc, z, nu, T in rows:
        ls = "-" if name.startswith("DEM") else ("--" if "unstable" in name else ":")
        a1.plot(z, nu, ls, lw=1.6, label=name)
        a2.plot(z, T, ls, lw=1.6)
    a1.set_xlabel("z  [sigma]")
    a1.set_ylabel("solid fraction nu")
    a2.set_xlabel("z  [sigma]")
    a2.set_ylabel("granular temperature T")
    a2.set_yscale("log")
    a1.set_title("bumpy walls, e 0.9, e_w 0.86, L 20, nu_mean 0.4244")
    a2.set_title(f"DEM to strain {d['case']['strain']:g} against the continuum")
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig("docs/dem_band.png", dpi=130)
    print("wrote docs/dem_band.png")


if __name__ == "__main__":
    args = sys.argv[1:]
    if args and args[0] == "--run":
        run(args[1] if len(args) > 1 else "docs/dem_band.json")
    else:
        main(*args)
