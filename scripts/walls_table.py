"""The theory-against-shear-cell table of docs/walls.md: LAMMPS cells between
bumpy walls over nu_mean, e and the wall spacing, each next to the granmc
Couette solution of the same cell for every closure and wall model
(granmc.dem.cell.predict).

    python scripts/walls_table.py [--out docs/walls_table.jsonl] [--strain 160] [--max-strain 480]
                                  [--replicas 2]

Every cell is run to a steady state: a run the steadiness tests reject (momentum
balance, drift, the measured relaxation time; docs/walls.md, "Steady state") is
extended with the same seeds up to ``--max-strain``; a point still not steady
is kept but marked, and left out of the counts.  Each finished point is appended
to the JSON-lines file at once (rerunning skips the points already there); then
the markdown tables are printed.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
import warnings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GRID = dict(nu_mean=(0.15, 0.3, 0.45), e=(0.8, 0.95), wall_spacing=(1.0, 1.2))
FIXED = dict(e_wall=0.8, L=10.0, U=1.0, Lx=6.0, Ly=6.0, wall_diameter=1.0, wall_lattice="square")
QUANTITIES = ("S_over_N", "N", "slip", "T_centre", "T_wall")


def points():
    for combo in itertools.product(*GRID.values()):
        yield dict(zip(GRID, combo))


def run(out, strain, replicas, max_strain=None):
    from granmc.dem import DemCouette, run_dem_couette
    from granmc.dem.cell.predict import dem_wall_state, predict_cell
    done = set()
    if os.path.exists(out):
        with open(out) as f:
            done = {json.dumps(json.loads(line)["point"], sort_keys=True) for line in f if line.strip()}
    for p in points():
        key = json.dumps(p, sort_keys=True)
        if key in done:
            continue
        case = DemCouette(**FIXED, **p, strain=strain, replicas=replicas, seed=7, max_strain=max_strain)
        t0 = time.time()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_dem_couette(case)
            pred = predict_cell(case, r)
        row = {"point": p, "strain": strain, "replicas": replicas, "seconds": time.time() - t0,
               "dem": {"S_over_N": [r.S_over_N, r.S_over_N_stderr], "N": [r.N, r.N_stderr],
                       "T_centre": [r.centre["T"], r.centre["T_stderr"]],
                       "slip": [r.walls["bottom"]["slip"], r.walls["bottom"]["slip_stderr"]]},
               "steady": r.is_steady, "strains": r.steadiness["strains"],
               "relaxation": r.steadiness["relaxation"],
               "steadiness": {k: t["z"] for k, t in r.steadiness["tests"].items()},
               "warnings": [w.code for w in r.warnings], "predictions": pred,
               "wall_contacts": {k: v for k, v in r.wall_contacts.items() if not hasattr(v, "__len__")},
               "wall_state": dem_wall_state(r)}
        with open(out, "a") as f:           # one complete line per finished point
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())
        print(f"{p}: {row['seconds']:.0f} s", file=sys.stderr)


TABLE_CLOSURES = ("lun", "lun-mfix", "garzo-dufty", "closed")
WALL_VARIANTS = (("bumpy", "one-collision"), ("bumpy-traced", "traced"),
                 ("bumpy-traced-balance", "traced + normal balance"))


def _dev(e, q):
    return "failed" if "error" in e else f"{e[q]['rel_dev']:+.0%}"


def table(out) -> str:
    """The markdown tables: per point, S/N and T_c deviations of each closure with
    the one-collision and the traced bumpy wall; the wall friction coefficient;
    the counts (S/N within 10 %, T_c within 15 %) over the steady points."""
    rows = [json.loads(line) for line in open(out) if line.strip()]
    keys = [f"{c}/{w}" for c in TABLE_CLOSURES for w, _ in WALL_VARIANTS] + ["lun/johnson-jackson-fit"]
    head = ("| nu_mean | e | s | strain | DEM S/N | "
            + " | ".join(f"{k}: S/N, T_c" for k in keys) + " |")
    lines = [head, "|" + "---|" * (5 + len(keys))]
    for r in rows:
        p, d = r["point"], r["dem"]
        if not r.get("steady", True):      # a run that is not steady is not reported
            lines.append(f"| {p['nu_mean']:g} | {p['e']:g} | {p['wall_spacing']:g} | "
                         f"{r['strains'][-1]:g}: not steady, not reported |" + " |" * (1 + len(keys)))
            continue
        mark = ""
        cells = [("failed" if "error" in r["predictions"].get(k, {"error": 1}) else
                  f"{_dev(r['predictions'][k], 'S_over_N')}, {_dev(r['predictions'][k], 'T_centre')}")
                 for k in keys]
        lines.append(f"| {p['nu_mean']:g} | {p['e']:g} | {p['wall_spacing']:g} | "
                     f"{r['strains'][-1] if 'strains' in r else r['strain']:g}{mark} | "
                     f"{d['S_over_N'][0]:.3f} ± {d['S_over_N'][1]:.3f} | " + " | ".join(cells) + " |")
    lines += ["", "| nu_mean | e | s | DEM \\|tau_x\\|/tau_z | "
              + " | ".join(w for _, w in WALL_VARIANTS) + " |", "|---|---|---|---|" + "---|" * len(WALL_VARIANTS)]
    for r in rows:
        p = r["point"]
        f = [r["predictions"].get(f"lun/{w}", {}).get("friction") for w, _ in WALL_VARIANTS]
        if f[0] is None or not r.get("steady", True):
            continue
        lines.append(f"| {p['nu_mean']:g} | {p['e']:g} | {p['wall_spacing']:g} | "
                     f"{f[0]['dem']:.3f} ± {f[0]['dem_stderr']:.3f} | "
                     + " | ".join("failed" if x is None else f"{x['predicted']:.3f} ({x['rel_dev']:+.0%})"
                                  for x in f) + " |")
    lines += ["", collisions_table(rows), "", slip_table(rows)]
    steady = [r for r in rows if r.get("steady", True)]
    lines += ["", f"Counts over the {len(steady)} steady points (S/N within 10 %, T_c within 15 %):", "",
              "| closure | " + " | ".join(f"{w} S/N | {w} T_c" for _, w in WALL_VARIANTS) + " |",
              "|---|" + "---|---|" * len(WALL_VARIANTS)]
    for c in TABLE_CLOSURES:
        cnt = []
        for w, _ in WALL_VARIANTS:
            es = [r["predictions"].get(f"{c}/{w}", {"error": 1}) for r in steady]
            cnt.append(sum("error" not in e and abs(e["S_over_N"]["rel_dev"]) <= 0.10 for e in es))
            cnt.append(sum("error" not in e and abs(e["T_centre"]["rel_dev"]) <= 0.15 for e in es))
        lines.append(f"| {c} | " + " | ".join(f"{k}/{len(steady)}" for k in cnt) + " |")
    return "\n".join(lines)


def slip_table(rows) -> str:
    """The Lun predictions' layer slip, N and T_wall deviations and the model wall's
    normal traction over the solution's N (1: momentum balance at the wall)."""
    lines = ["| nu_mean | e | s | DEM slip | " + " | ".join(f"{w}: slip, N, T_wall, tau_z/N" for w, _ in WALL_VARIANTS)
             + " |", "|---|---|---|---|" + "---|" * len(WALL_VARIANTS)]
    for r in rows:
        if not r.get("steady", True):
            continue
        p = r["point"]
        cells = []
        for w, _ in WALL_VARIANTS:
            e = r["predictions"].get(f"lun/{w}", {"error": 1})
            if "error" in e:
                cells.append("failed")
                continue
            ratio = e["normal_traction"]["predicted"] / e["N"]["predicted"]
            cells.append(f"{e['slip']['rel_dev']:+.0%}, {e['N']['rel_dev']:+.0%}, {e['T_wall']['rel_dev']:+.0%}, "
                         f"{ratio:.2f}")
        lines.append(f"| {p['nu_mean']:g} | {p['e']:g} | {p['wall_spacing']:g} | {r['dem']['slip'][0]:.3f} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def collisions_table(rows) -> str:
    """The wall's collisions, DEM against the Lun closure's bumpy walls at the DEM's
    own wall state (the wall model alone): the density at contact, the rate per unit
    contact density (one-collision only: the traced rate is per unit density of the
    incoming Maxwellian above the tops) and the impulse per collision (neither depends
    on n_c); the rate is that of arrivals, and the pair contact count over it says
    how often a soft contact reaches a second wall sphere."""
    head = ("| nu_mean | e | s | DEM n_c | contact theorem n_c | normal balance n_c"
            + " | DEM rate/n_c | one-collision | DEM impulse | one-collision | traced "
              "| multiple contacts | pair contacts / arrivals |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        c = r.get("wall_contacts")
        if not c or not r.get("steady", True):
            continue
        p = r["point"]
        at = [r["predictions"].get(f"lun/{w}", {}).get("collisions_at_dem_state") for w, _ in WALL_VARIANTS]
        if any(a is None for a in at):
            continue
        n0 = at[0]["contact_density"]
        # the contact theorem's n_c is the same for the one-collision and the traced wall
        cells = [f"{a['contact_density']['predicted']:.2f} ({a['contact_density']['rel_dev']:+.0%})"
                 for a in (at[0], at[2])]
        # the traced integrals' rate is per unit density of the incoming Maxwellian above the
        # tops, not per unit density at contact: only the one-collision rate compares
        rpd = [f"{a['rate_per_density']['predicted']:.4f} ({a['rate_per_density']['rel_dev']:+.0%})" for a in at[:1]]
        imp = [f"{a['impulse']['predicted']:.3f} ({a['impulse']['rel_dev']:+.0%})" for a in at[:2]]
        lines.append(f"| {p['nu_mean']:g} | {p['e']:g} | {p['wall_spacing']:g} | "
                     f"{n0['dem']:.2f} ± {n0['dem_stderr']:.2f} | " + " | ".join(cells) + " | "
                     f"{at[0]['rate_per_density']['dem']:.4f} ± {at[0]['rate_per_density']['dem_stderr']:.4f} | "
                     + " | ".join(rpd) + f" | {at[0]['impulse']['dem']:.3f} ± {at[0]['impulse']['dem_stderr']:.3f} | "
                     + " | ".join(imp) + f" | {c['multiple_contact_fraction']:.3f} | "
                     f"{c['pair_contact_rate'] / c['collision_rate']:.3f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.path.insert(0, ROOT)
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "walls_table.jsonl"))
    ap.add_argument("--strain", type=float, default=160.0)
    ap.add_argument("--max-strain", type=float, default=480.0)
    ap.add_argument("--replicas", type=int, default=2)
    ap.add_argument("--table-only", action="store_true")
    a = ap.parse_args()
    if not a.table_only:
        run(a.out, a.strain, a.replicas, a.max_strain)
    print(table(a.out))
