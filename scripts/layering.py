"""The layering hypothesis of docs/walls.md, tested: shear cells between walls
that invite and walls that frustrate locking, with the first layer's density,
registry over the hollows and velocity distribution, the density at contact and
the wall's collisions, beside the continuum (Lun closure, bumpy walls, no fitted
parameter).

    python scripts/layering.py [--out docs/layering.jsonl] [--strain 160] [--max-strain 480]
                               [--replicas 4] [--figures docs]

Each finished cell is appended to the JSON-lines file at once (rerunning skips
the cells already there); then the figures are drawn (matplotlib) and the
markdown table printed.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import warnings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXED = dict(e=0.95, e_wall=0.8, L=10.0, U=1.0, nu_mean=0.3)
#: (label, wall geometry and box): the table's commensurate square wall, then walls that
#: frustrate locking -- a triangular lattice, a wider spacing, wall spheres larger than the
#: spacing's match, and both
CELLS = [
    ("square s=1", dict(wall_lattice="square", wall_spacing=1.0, wall_diameter=1.0, Lx=6.0, Ly=6.0)),
    ("square s=1.2", dict(wall_lattice="square", wall_spacing=1.2, wall_diameter=1.0, Lx=6.0, Ly=6.0)),
    ("hexagonal s=1", dict(wall_lattice="hexagonal", wall_spacing=1.0, wall_diameter=1.0, Lx=6.0,
                           Ly=4 * math.sqrt(3))),
    ("square s=1.1, sigma_w=1.5", dict(wall_lattice="square", wall_spacing=1.1, wall_diameter=1.5, Lx=6.6, Ly=6.6)),
    ("hexagonal s=1.3, sigma_w=1.5", dict(wall_lattice="hexagonal", wall_spacing=1.3, wall_diameter=1.5, Lx=6.5,
                                          Ly=3 * 1.3 * math.sqrt(3))),
]
CLOSURE = "lun"


def run(out, strain, replicas, max_strain):
    from granmc.dem import DemCouette, run_dem_couette
    from granmc.results import jsonable
    from granmc.dem.cell.predict import _solve, dem_wall_state, predict_cell
    from granmc.flow.bumpy import BumpyWall
    from granmc.flow.closures import make_closure
    done = set()
    if os.path.exists(out):
        with open(out) as f:
            done = {json.loads(line)["label"] for line in f if line.strip()}
    for label, geo in CELLS:
        if label in done:
            continue
        case = DemCouette(**FIXED, **geo, strain=strain, replicas=replicas, seed=7, max_strain=max_strain)
        t0 = time.time()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_dem_couette(case)
            pred = predict_cell(case, r, closures=(CLOSURE,))
            cl = make_closure(CLOSURE, case.e)
            sols = {}
            for key, kw in (("bumpy", {}), ("bumpy-traced", dict(integrals="traced"))):
                w = BumpyWall(case.wall_diameter, case.wall_spacing, case.e_wall, case.wall_lattice, **kw)
                s = _solve(cl, case, w, 121)
                sols[key] = dict(z=s.z, nu=s.nu, u=s.u, T=s.T)
        row = dict(label=label, point=dict(FIXED, **geo), strain=strain, replicas=replicas,
                   seconds=time.time() - t0, steady=r.is_steady, strains=r.steadiness["strains"],
                   warnings=[w.code for w in r.warnings], walls=r.walls, wall_state=dem_wall_state(r),
                   wall_contacts=r.wall_contacts, h_min=case.h_min, wall_layer=case.wall_layer,
                   dem=dict(S_over_N=[r.S_over_N, r.S_over_N_stderr], N=[r.N, r.N_stderr],
                            T_centre=[r.centre["T"], r.centre["T_stderr"]]),
                   profiles={k: r.profiles[k] for k in ("z", "nu", "nu_stderr", "u", "u_stderr", "T", "T_stderr")},
                   continuum=sols, predictions={k: v for k, v in pred.items() if "bumpy" in k and "johnson" not in k})
        with open(out, "a") as f:
            f.write(json.dumps(jsonable(row), allow_nan=False) + "\n")
            f.flush()
            os.fsync(f.fileno())
        print(f"{label}: {row['seconds']:.0f} s", file=sys.stderr)


def figures(out, folder):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    rows = [json.loads(line) for line in open(out) if line.strip()]
    n = len(rows)
    # 1. nu near the wall: DEM bins (both walls folded) against the continuum
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 3.0), sharey=True)
    for ax, r in zip(np.atleast_1d(axes), rows):
        L = r["point"]["L"]
        p = r["profiles"]
        z = np.asarray(p["z"])
        nu = np.asarray(p["nu"], float)
        d = z + 0.5 * L
        half = len(z) // 2
        fold = 0.5 * (nu[:half] + nu[::-1][:half])
        ax.step(d[:half], fold, where="mid", color="k", label="DEM")
        for key, style in (("bumpy", "-"), ("bumpy-traced", "--")):
            c = r["continuum"][key]
            zc = np.asarray(c["z"])
            ax.plot(zc + 0.5 * L, np.asarray(c["nu"]), style, label=f"{CLOSURE}/{key}")
        ax.axvspan(r["h_min"], r["wall_layer"], color="0.9", zorder=0)
        ax.set_xlim(0, 4)
        ax.set_title(r["label"], fontsize=8)
        ax.set_xlabel("height above the wall-centre plane")
    np.atleast_1d(axes)[0].set_ylabel("nu")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "layering_nu.png"), dpi=110)
    plt.close(fig)
    # 2. registry maps of the first layer over one lattice cell (fractional coordinates)
    fig, axes = plt.subplots(1, n, figsize=(2.6 * n, 2.6))
    for ax, r in zip(np.atleast_1d(axes), rows):
        m = np.asarray(r["wall_contacts"]["registry_map"], float)
        im = ax.imshow(m.T, origin="lower", extent=(0, 1, 0, 1), cmap="viridis", vmin=0)
        c = r["wall_contacts"]
        ax.set_title(f"{r['label']}\nR = {c['registry']:.3f} (uniform {c['registry_ideal']:.3f})", fontsize=7)
        ax.set_xticks([0, 0.5, 1])
        ax.set_yticks([0, 0.5, 1])
        fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "layering_registry.png"), dpi=110)
    plt.close(fig)
    # 3. v_x - u_w in the first layer, and the density against the gap to the wall spheres
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.2))
    for r in rows:
        c = r["wall_contacts"]
        e = np.asarray(c["vrel_edges"])
        a1.plot(0.5 * (e[1:] + e[:-1]), c["vrel_hist"], label=r["label"])
        g = np.asarray(c["gap_edges"])
        a2.errorbar(0.5 * (g[1:] + g[:-1]), c["density_by_gap"], yerr=c["density_by_gap_stderr"], fmt=".-",
                    label=r["label"], capsize=2)
    a1.axvline(0, color="0.5", lw=0.8)
    a1.set_xlabel("(v_x - u_w)/U, first layer")
    a1.set_ylabel("probability density")
    a1.legend(fontsize=7)
    a2.set_xlabel("gap to the nearest wall sphere")
    a2.set_ylabel("number density of flow centres")
    fig.tight_layout()
    fig.savefig(os.path.join(folder, "layering_velocity_gap.png"), dpi=110)
    plt.close(fig)


def table(out) -> str:
    rows = [json.loads(line) for line in open(out) if line.strip()]
    lines = ["| wall | steady | R (uniform) | sunk (uniform) | layer slip | sunk slip | slow (Gaussian) "
             "| multiple contacts | DEM n_c | model n_c (one-coll.) | DEM impulse | model (one-coll., traced) "
             "| slip: one-coll. | traced | S/N: one-coll. | traced | T_c: one-coll. | traced |",
             "|" + "---|" * 18]
    for r in rows:
        c = r["wall_contacts"]
        p1 = r["predictions"][f"{CLOSURE}/bumpy"]
        p2 = r["predictions"][f"{CLOSURE}/bumpy-traced"]
        a1, a2 = p1["collisions_at_dem_state"], p2["collisions_at_dem_state"]
        f = lambda e, q: "failed" if "error" in e else f"{e[q]['rel_dev']:+.0%}"   # noqa: E731
        lines.append(
            f"| {r['label']} | {'yes' if r['steady'] else 'no'} | {c['registry']:.3f} ± {c['registry_stderr']:.3f} "
            f"({c['registry_ideal']:.3f}) | {c['sunk_fraction']:.3f} ({c['sunk_fraction_ideal']:.3f}) | "
            f"{c['layer_slip']:.3f} ± {c['layer_slip_stderr']:.3f} | {c['sunk_slip']:.3f} | "
            f"{c['slow_fraction']:.3f} ({c['slow_fraction_gauss']:.3f}) | {c['multiple_contact_fraction']:.3f} | "
            f"{c['contact_density']:.2f} ± {c['contact_density_stderr']:.2f} | "
            f"{a1['contact_density']['predicted']:.2f} | {c['impulse']:.3f} ± {c['impulse_stderr']:.3f} | "
            f"{a1['impulse']['predicted']:.3f}, {a2['impulse']['predicted']:.3f} | "
            f"{f(p1, 'slip')} | {f(p2, 'slip')} | {f(p1, 'S_over_N')} | {f(p2, 'S_over_N')} | "
            f"{f(p1, 'T_centre')} | {f(p2, 'T_centre')} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.path.insert(0, ROOT)
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "layering.jsonl"))
    ap.add_argument("--strain", type=float, default=160.0)
    ap.add_argument("--max-strain", type=float, default=480.0)
    ap.add_argument("--replicas", type=int, default=4)
    ap.add_argument("--figures", default=os.path.join(ROOT, "docs"))
    ap.add_argument("--table-only", action="store_true")
    a = ap.parse_args()
    if not a.table_only:
        run(a.out, a.strain, a.replicas, a.max_strain)
    figures(a.out, a.figures)
    print(table(a.out))
