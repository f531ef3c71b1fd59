"""Is the first layer's order next to a bumpy wall equilibrium structure, or made by
the shear?  The five walls of ``scripts/layering.py``, each filled with an elastic
gas at rest (e = e_w = 1, the walls all but still) at the sheared cells' mean
density, beside the sheared cells (docs/layering.jsonl) and the hard-sphere
theory of :mod:`granmc.integrals.wall_layer` (excluded volume alone, and the
first-order density), none fitted.

    python scripts/layer_equilibrium.py [--out docs/layer_equilibrium.jsonl]
                                        [--time 600] [--replicas 2] [--table-only]

The gas's contacts are as soft, relative to its thermal speed, as the sheared
cell's at its wall temperature (the same largest overlap at 3 sqrt(T)), so the
comparison changes the shear and the dissipation, not the softness.  Each
finished wall is appended to the JSON-lines file at once (rerunning skips the
walls already there); then the table is printed (docs/walls.md, "The first
layer at equilibrium").
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import types

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHEARED = os.path.join(ROOT, "docs", "layering.jsonl")
U_REST = 1e-3          # the walls' speed: all but still (the engine shears at some U > 0)
BLOCKS = 300
T0 = 1.0
SEEDS = (11, 12)
HS_SEED = 3            # the hard-sphere Monte Carlo's (granmc.integrals.wall_layer_mc, its default run)


def _sheared_rows() -> dict:
    with open(SHEARED) as f:
        return {r["label"]: r for r in map(json.loads, f) if r}


def _case(geo):
    from layering import FIXED
    from granmc.dem import DemCouette
    return DemCouette(**FIXED, **geo, strain=20, replicas=1, seed=7)


def run_wall(label, geo, t_run, replicas, T_wall, overlap_scale=1.0) -> dict:
    import numpy as np
    from granmc.dem.contact import SpringDashpot
    from granmc.dem.cell.engine import run_lammps_couette
    from granmc.dem.cell.layer import wall_contact_values
    from granmc.dem.cell.run import layer_height
    base = _case(geo)
    sheared = base.contact()
    overlap = overlap_scale * sheared.max_overlap(3.0 * math.sqrt(T_wall))
    c = SpringDashpot.for_overlap(1.0, overlap, 3.0 * math.sqrt(T0))
    cw = SpringDashpot(c.stiffness, 1.0, mass=2.0)
    strain = t_run * 2 * U_REST / base.L
    case = types.SimpleNamespace(Lx=base.Lx, Ly=base.Ly, wall_spacing=base.wall_spacing,
                                 wall_lattice=base.wall_lattice, wall_diameter=base.wall_diameter,
                                 wall_layer=base.wall_layer, U=U_REST, wall_contact=lambda: cw)
    reps = []
    for seed in SEEDS[:replicas]:
        raw = run_lammps_couette(L=base.L, Lx=base.Lx, Ly=base.Ly, U=U_REST, wall_diameter=base.wall_diameter,
                                 spacing=base.wall_spacing, lattice=base.wall_lattice, n_flow=base.n_flow,
                                 contact=c, wall_contact=cw, strain=strain, dt_fraction=50.0, T0=T0, seed=seed,
                                 block_strain=strain / BLOCKS, n_bins=base.n_bins, z_central=base.z_central,
                                 wall_layer=base.wall_layer, layer_height=layer_height(base))
        n = len(raw["strain"])
        keep = slice(n // 4, n)
        v = wall_contact_values(case, raw, keep)
        lay = np.asarray(raw["layer"], float)
        lay = lay[lay[:, 0] >= n // 4]
        T = float(np.mean([lay[:, 5].var(), lay[:, 6].var(), lay[:, 7].var()]))
        mid = np.asarray(raw["mid"], float)[keep]
        vol = base.Lx * base.Ly * 2.0 * base.z_central
        nu_centre = float(np.mean(mid[:, 0])) * (math.pi / 6.0) / vol
        A = base.Lx * base.Ly
        Fz = 0.5 * (-np.asarray(raw["force_bottom"])[keep, 2] + np.asarray(raw["force_top"])[keep, 2]) / A
        nu_bins = np.mean(np.asarray(raw["prof_count"], float)[keep], axis=0) * (math.pi / 6.0) / (
            A * raw["bin_width"])
        if raw["n_flow"] != base.n_flow:
            raise RuntimeError(f"LAMMPS holds {raw['n_flow']} flow spheres, the case {base.n_flow}")
        reps.append(dict(T=T, nu_centre=nu_centre, traction=float(np.mean(Fz)), nu_profile=nu_bins,
                         overlap_mean=float(np.mean(raw["overlap_mean"][keep])),
                         **{k: (np.asarray(val[0]).tolist(), np.asarray(val[1]).tolist()) for k, val in v.items()
                            if k in ("registry", "sunk_fraction", "contact_density", "density_by_gap",
                                     "collision_rate", "impulse", "multiple_contact_fraction")}))
    R = len(reps)

    def pooled(key):
        vals = np.array([r[key] if not isinstance(r[key], tuple) else r[key][0] for r in reps], float)
        m = vals.mean(axis=0)
        if isinstance(reps[0][key], tuple):      # within-run SEs pooled (as the shear cell does)
            se = np.sqrt(np.sum([np.asarray(r[key][1], float) ** 2 for r in reps], axis=0)) / R
        else:
            se = vals.std(axis=0, ddof=1) / math.sqrt(R) if R > 1 else np.full_like(m, math.nan)
        return np.asarray(m).tolist(), np.asarray(se).tolist()

    z = np.asarray(raw["z_bins"], float)
    out = dict(label=label, point=dict(geo, nu_mean=base.nu_mean, L=base.L, U=U_REST, e=1.0, e_wall=1.0), z=z.tolist(),
               time=t_run, replicas=R, stiffness=c.stiffness, max_overlap_at_3sqrtT=overlap,
               overlap_scale=overlap_scale,
               n_flow=base.n_flow, h_min=base.h_min, wall_layer=base.wall_layer)
    for key in ("T", "nu_centre", "traction", "nu_profile", "overlap_mean", "registry", "sunk_fraction", "contact_density",
                "density_by_gap", "collision_rate", "impulse", "multiple_contact_fraction"):
        out[key], out[key + "_stderr"] = pooled(key)
    return out


def run(out, t_run, replicas, walls=None, overlap_scales=(1.0,)):
    from granmc.results import jsonable
    from layering import CELLS
    done = set()
    if os.path.exists(out):
        with open(out) as f:
            done = {(r["label"], r.get("overlap_scale", 1.0)) for r in map(json.loads, f) if r}
    sheared = _sheared_rows()
    for label, geo in CELLS:
        for scale in overlap_scales:
            if (label, scale) in done or (walls and label not in walls):
                continue
            t0 = time.time()
            row = run_wall(label, geo, t_run, replicas, sheared[label]["wall_state"]["T"], scale)
            row["seconds"] = time.time() - t0
            with open(out, "a") as f:
                f.write(json.dumps(jsonable(row), allow_nan=False) + "\n")
                f.flush()
                os.fsync(f.fileno())
            print(f"{label} (overlap x {scale:g}): {row['seconds']:.0f} s", file=sys.stderr)


def _centre_nu(row) -> float:
    """The sheared cell's nu over its central fifth (the profile's middle bins)."""
    nu = row["profiles"]["nu"]
    k = len(nu) // 10
    mid = nu[len(nu) // 2 - k: len(nu) // 2 + k]
    return sum(mid) / len(mid)


def figure(out, path):
    """nu against the height above the wall-centre plane: the sheared cell and the gas
    at rest (both walls folded onto one), with the sheared cell's continuum (Lun,
    one-collision bumpy wall)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    sheared = _sheared_rows()
    rows = [json.loads(line) for line in open(out) if line.strip()]
    fig, axes = plt.subplots(1, len(rows), figsize=(3.2 * len(rows), 3.0), sharey=True)
    for ax, r in zip(np.atleast_1d(axes), rows):
        sh = sheared[r["label"]]
        L = r["point"]["L"]
        for z, nu, style, lab in ((sh["profiles"]["z"], sh["profiles"]["nu"], "k", "sheared (DEM)"),
                                  (r["z"], r["nu_profile"], "C3", "at rest (DEM)")):
            z, nu = np.asarray(z, float), np.asarray(nu, float)
            half = len(z) // 2
            ax.step(z[:half] + 0.5 * L, 0.5 * (nu[:half] + nu[::-1][:half]), where="mid", color=style, label=lab)
        c = sh["continuum"]["bumpy"]
        ax.plot(np.asarray(c["z"]) + 0.5 * L, c["nu"], "C0--", label="continuum (sheared)")
        ax.axvspan(r["h_min"], r["wall_layer"], color="0.9", zorder=0)
        ax.set_xlim(0, 4)
        ax.set_title(r["label"], fontsize=8)
        ax.set_xlabel("height above the wall-centre plane")
    np.atleast_1d(axes)[0].set_ylabel("nu")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


_HS = {}


def _hard_spheres(p, n):
    """The hard-sphere Monte Carlo of a wall (its default run, ``HS_SEED``), kept per wall."""
    from granmc.integrals.wall import WallGeometry
    from granmc.integrals.wall_layer_mc import layer_mc
    key = (p["wall_diameter"], p["wall_spacing"], p["wall_lattice"], p["Lx"], p["Ly"], p["L"], n)
    if key not in _HS:
        _HS[key] = layer_mc(WallGeometry(*key[:3]), n, Lx=p["Lx"], Ly=p["Ly"], L=p["L"], seed=HS_SEED)
    return _HS[key]


def stiffer_table(out, stiff) -> str:
    """The softness check: the gas at rest as the overlap shrinks, beside the hard spheres."""
    from granmc.theory.g0 import g0
    rows = [r for r in map(json.loads, open(out)) if r and r["label"] == "square s=1"]
    rows += [r for r in map(json.loads, open(stiff)) if r]
    lines = ["| largest overlap at 3 sqrt(T) | sunk | R | n_c/n_b | P/(n_b T) |", "|---|---|---|---|---|"]
    for r in rows:
        n_b = 6 * r["nu_centre"] / math.pi
        lines.append(f"| {r['max_overlap_at_3sqrtT']:.2%} | {r['sunk_fraction']:.3f} ± {r['sunk_fraction_stderr']:.1g} | "
                     f"{r['registry']:.3f} ± {r['registry_stderr']:.1g} | {r['contact_density'] / n_b:.2f} | "
                     f"{r['traction'] / r['T'] / n_b:.2f} |")
    p = rows[0]["point"]
    hs = _hard_spheres(p, rows[0]["n_flow"])
    n_h = 6 * hs.nu_b / math.pi
    lines.append(f"| hard spheres | {hs.sunk_fraction:.3f} ± {hs.sunk_fraction_stderr:.1g} | "
                 f"{hs.registry:.3f} ± {hs.registry_stderr:.1g} | {hs.contact_density / n_h:.2f} | "
                 f"{1 + 4 * hs.nu_b * float(g0(hs.nu_b)):.2f} (Carnahan-Starling) |")
    return "\n".join(lines)


def table(out) -> str:
    from granmc.integrals.wall import WallGeometry
    from granmc.integrals.wall_layer import layer_structure
    from granmc.theory.g0 import g0
    sheared = _sheared_rows()
    rows = [json.loads(line) for line in open(out) if line.strip()]
    lines = ["| wall | nu_b: sheared, rest, HS | R: sheared | rest | hard spheres | first-order | uniform "
             "| sunk: sheared | rest | hard spheres | first-order | uniform | n_c/n_b: sheared | rest "
             "| hard spheres | first-order | rest: P/(n_b T), CS Z(nu_b) | n_c/(P/T): rest | first-order |",
             "|" + "---|" * 19]
    for r in rows:
        sh = sheared[r["label"]]
        c = sh["wall_contacts"]
        p = r["point"]
        geom = WallGeometry(p["wall_diameter"], p["wall_spacing"], p["wall_lattice"])
        nu_b, nu_s = r["nu_centre"], _centre_nu(sh)
        n_b, n_s = 6 * nu_b / math.pi, 6 * nu_s / math.pi
        fo = layer_structure(geom, n_b, layer_top=r["wall_layer"])
        hs = _hard_spheres(p, r["n_flow"])
        n_h = 6 * hs.nu_b / math.pi
        ev = layer_structure(geom, n_b, model="excluded-volume", layer_top=r["wall_layer"])
        P_T = r["traction"] / r["T"]
        Z = 1 + 4 * nu_b * float(g0(nu_b))
        lines.append(
            f"| {r['label']} | {nu_s:.3f}, {nu_b:.3f}, {hs.nu_b:.3f} | {c['registry']:.3f} | "
            f"{r['registry']:.3f} ± {r['registry_stderr']:.1g} | {hs.registry:.3f} ± {hs.registry_stderr:.1g} | "
            f"{fo.registry:.3f} | {ev.registry:.3f} | "
            f"{c['sunk_fraction']:.3f} | {r['sunk_fraction']:.3f} ± {r['sunk_fraction_stderr']:.1g} | "
            f"{hs.sunk_fraction:.3f} ± {hs.sunk_fraction_stderr:.1g} | "
            f"{fo.sunk_fraction:.3f} | {ev.sunk_fraction:.3f} | {c['contact_density'] / n_s:.2f} | "
            f"{r['contact_density'] / n_b:.2f} ± {r['contact_density_stderr'] / n_b:.2f} | "
            f"{hs.contact_density / n_h:.2f} ± {hs.contact_density_stderr / n_h:.2f} | "
            f"{fo.contact_density / n_b:.2f} | {P_T / n_b:.2f}, {Z:.2f} | {r['contact_density'] / P_T:.2f} | "
            f"{fo.contact_density / fo.contact_density_normal:.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.path.insert(0, ROOT)
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "layer_equilibrium.jsonl"))
    ap.add_argument("--time", type=float, default=600.0, help="run time at T = 1 (reduced units)")
    ap.add_argument("--replicas", type=int, default=2)
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--stiffer", action="store_true",
                    help="the softness check: square s=1 with the overlap halved and quartered, rows in "
                         "docs/layer_equilibrium_stiffer.jsonl, and its table")
    ap.add_argument("--figure", default=os.path.join(ROOT, "docs", "layer_equilibrium_nu.png"))
    a = ap.parse_args()
    if a.stiffer:
        out = os.path.join(ROOT, "docs", "layer_equilibrium_stiffer.jsonl")
        if not a.table_only:
            run(out, a.time, a.replicas, walls=("square s=1",), overlap_scales=(0.5, 0.25))
        print(stiffer_table(a.out, out))
        sys.exit(0)
    if not a.table_only:
        run(a.out, a.time, a.replicas)
    figure(a.out, a.figure)
    print(table(a.out))
