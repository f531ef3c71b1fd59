"""The theory-against-shear-cell table of docs/walls.md: LAMMPS cells between
bumpy walls over nu_mean, e and the wall spacing, each next to the granmc
Couette solution of the same cell for every closure and wall model
(granmc.dem.cell.predict).

    python scripts/walls_table.py [--out docs/walls_table.json] [--strain 20] [--replicas 2]

Each finished point is appended to the JSON-lines file at once (rerunning
skips the points already there); then the markdown table is printed.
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


def run(out, strain, replicas):
    from granmc.dem import DemCouette, run_dem_couette
    from granmc.dem.cell.predict import predict_cell
    done = set()
    if os.path.exists(out):
        with open(out) as f:
            done = {json.dumps(json.loads(line)["point"], sort_keys=True) for line in f if line.strip()}
    for p in points():
        key = json.dumps(p, sort_keys=True)
        if key in done:
            continue
        case = DemCouette(**FIXED, **p, strain=strain, replicas=replicas, seed=7)
        t0 = time.time()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_dem_couette(case)
            pred = predict_cell(case, r)
        row = {"point": p, "strain": strain, "replicas": replicas, "seconds": time.time() - t0,
               "dem": {"S_over_N": [r.S_over_N, r.S_over_N_stderr], "N": [r.N, r.N_stderr],
                       "T_centre": [r.centre["T"], r.centre["T_stderr"]],
                       "slip": [r.walls["bottom"]["slip"], r.walls["bottom"]["slip_stderr"]]},
               "warnings": [w.code for w in r.warnings], "predictions": pred}
        with open(out, "a") as f:           # one complete line per finished point
            f.write(json.dumps(row) + "\n")
            f.flush()
            os.fsync(f.fileno())
        print(f"{p}: {row['seconds']:.0f} s", file=sys.stderr)


def table(out) -> str:
    rows = [json.loads(line) for line in open(out) if line.strip()]
    keys = ["lun/bumpy", "lun-mfix/bumpy", "garzo-dufty/bumpy", "closed/bumpy", "lun/johnson-jackson-fit"]
    head = "| nu_mean | e | s | DEM S/N | " + " | ".join(f"{k}: S/N, T_c dev" for k in keys) + " |"
    lines = [head, "|" + "---|" * (4 + len(keys))]
    for r in rows:
        p, d = r["point"], r["dem"]
        cells = []
        for k in keys:
            e = r["predictions"].get(k, {})
            cells.append("failed" if "error" in e else
                         f"{e['S_over_N']['rel_dev']:+.0%}, {e['T_centre']['rel_dev']:+.0%}")
        lines.append(f"| {p['nu_mean']:g} | {p['e']:g} | {p['wall_spacing']:g} | "
                     f"{d['S_over_N'][0]:.3f} ± {d['S_over_N'][1]:.3f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.path.insert(0, ROOT)
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "walls_table.jsonl"))
    ap.add_argument("--strain", type=float, default=20.0)
    ap.add_argument("--replicas", type=int, default=2)
    ap.add_argument("--table-only", action="store_true")
    a = ap.parse_args()
    if not a.table_only:
        run(a.out, a.strain, a.replicas)
    print(table(a.out))
