"""The Gaussian-f1 Enskog uniform-shear state on the error budget's grid, against its DSMC.

    python scripts/uniform_shear_grid.py --out uniform_shear.jsonl [--quick] [--nu 0.3] [--e 0.8]
    python scripts/uniform_shear_grid.py --table uniform_shear.jsonl [--normal-stresses]

Per point (nu, e) of nu in {0.1, ..., 0.5} x e in {0.5, ..., 0.95}: the steady state of
granmc.flow.uniform_shear.gaussian_uniform_shear (4 seeds of 2^20 samples; --quick: 2 of
2^16), appended as one JSON line and fsynced, so a kill loses nothing finished and a
rerun skips the points already there.  The table compares T and S/N with the DSMC of
docs/error_budget.jsonl, beside the same balance closed with Grad's f1
(granmc.flow.uniform_shear.grad_uniform_shear, deterministic, computed here) and the
Navier-Stokes closures (lun, garzo-dufty).
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from error_budget import (UNRELIABLE_DEM, _prediction, _rel, add_grid_args, grid_of,  # noqa: E402
                          grid_seed, load, run_grid, tally_goal)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUDGET = os.path.join(ROOT, "docs", "error_budget.jsonl")


def point(nu: float, e: float, quick: bool) -> dict:
    from granmc.flow.uniform_shear import gaussian_uniform_shear
    s = gaussian_uniform_shear(nu, e, samples=1 << (16 if quick else 20), seeds=2 if quick else 4,
                               seed=grid_seed(7000, nu, e))
    return s.to_dict()


def table(rows: list, budget: list) -> str:
    """Markdown: the Gaussian-f1 state (with its SE), the Grad-f1 state and two Navier-Stokes
    closures against the DSMC."""
    from granmc.flow.uniform_shear import grad_uniform_shear
    dsmc = {(d["nu"], d["e"]): d for d in budget}
    head = ("| nu | e | Gaussian T | S/N | N1/N | N2/N | vs DEM T | S/N | Grad T | S/N | Pi/p "
            "| garzo-dufty T | S/N | lun T | S/N |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    goals = {f: {"dsmc": [0, 0], "dsmc_low": [0, 0]} for f in ("Gaussian", "Grad")}
    dem_ok, g_dem = [0, 0], [0, 0]
    for r in rows:
        d = dsmc.get((r["nu"], r["e"]))
        if d is None:
            continue
        ds, se = d["dsmc"], r["stderr"]
        g = grad_uniform_shear(r["nu"], r["e"], r["shear_rate"])
        t, q = _rel(r["T"], ds["T"]), _rel(r["S_over_N"], ds["S_over_N"])
        cells = [f"{r['nu']:.1f}", f"{r['e']:.2f}",
                 f"{t:+.1%} ± {se['T'] / ds['T']:.1%}", f"{q:+.1%} ± {se['S_over_N'] / ds['S_over_N']:.1%}",
                 f"{r['N1'] / r['N']:+.3f}", f"{r['N2'] / r['N']:+.3f}"]
        dem = d.get("dem")
        if dem is None:
            cells += ["-", "-"]
        else:
            bad = bool(set(dem["warnings"]) & UNRELIABLE_DEM)
            td, qd = _rel(r["T"], dem["T"]), _rel(r["S_over_N"], dem["S_over_N"])
            f = (lambda x: f"({x})") if bad else (lambda x: x)
            cells += [f(f"{td:+.1%}"), f(f"{qd:+.1%}")]
            if not bad and r["e"] in (0.7, 0.8):
                dem_ok[0] += abs(td) <= 0.10 and abs(qd) <= 0.05
                dem_ok[1] += 1
                g_dem[0] += abs(_rel(g.T, dem["T"])) <= 0.10 and abs(_rel(g.S_over_N, dem["S_over_N"])) <= 0.05
                g_dem[1] += 1
        gt, gq = _rel(g.T, ds["T"]), _rel(g.S_over_N, ds["S_over_N"])
        cells += [f"{gt:+.1%}", f"{gq:+.1%}", f"{g.anisotropy:.2f}"]
        tally_goal(goals["Grad"], r["e"], gt, gq)
        tally_goal(goals["Gaussian"], r["e"], t, q)
        for c in ("garzo-dufty", "lun"):
            p = _prediction(c, d)
            cells += [f"{_rel(p.T, ds['T']):+.1%}", f"{_rel(p.S_over_N, ds['S_over_N']):+.1%}"]
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    for name, dem_hits in (("Gaussian", dem_ok), ("Grad", g_dem)):
        hi, lo = goals[name]["dsmc"], goals[name]["dsmc_low"]
        out.append(f"* {name} f1: T and S/N within 3 % of the DSMC at {hi[0]} of {hi[1]} points "
                   f"with e >= 0.7, within 10 % at {lo[0]} of {lo[1]} at e = 0.5; against the "
                   f"unflagged DEM at e 0.7 and 0.8, T within 10 % and S/N within 5 % at "
                   f"{dem_hits[0]} of {dem_hits[1]}.")
    return "\n".join(out)


def normal_table(rows: list, budget: list) -> str:
    """Markdown: the normal-stress differences over the pressure, N1/p = (P_xx - P_zz)/p and
    N2/p = (P_zz - P_yy)/p (p = tr P/3, as the DSMC reports them), of the Gaussian-f1 and
    Grad-f1 states against the DSMC (the Navier-Stokes closures have N1 = N2 = 0)."""
    from granmc.flow.uniform_shear import grad_uniform_shear
    dsmc = {(d["nu"], d["e"]): d["dsmc"] for d in budget}
    head = ("| nu | e | DSMC N1/p | Gaussian | Grad | DSMC N2/p | Gaussian | Grad |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    # per f1 and difference: the largest |error| with e >= 0.7 and below, and the relative
    # errors where the DSMC's value is large enough (|N/p| > 0.05) for them to mean something
    worst = {f: {k: [0.0, 0.0] for k in ("N1", "N2")} for f in ("Gaussian", "Grad")}
    rel = {f: {"N1": [], "N2": []} for f in ("Gaussian", "Grad")}
    for r in rows:
        ds = dsmc.get((r["nu"], r["e"]))
        if ds is None or "N1" not in ds:
            continue
        g = grad_uniform_shear(r["nu"], r["e"], r["shear_rate"])
        p = r["N"] + (r["N1"] - r["N2"]) / 3.0
        pred = {"Gaussian": {"N1": r["N1"] / p, "N2": r["N2"] / p},
                "Grad": {"N1": g.N1 / g.pressure, "N2": g.N2 / g.pressure}}
        cells = [f"{r['nu']:.1f}", f"{r['e']:.2f}"]
        band = 0 if r["e"] >= 0.7 else 1
        for k in ("N1", "N2"):
            cells += [f"{ds[k]:+.4f} ± {ds[k + '_stderr']:.1g}",
                      f"{pred['Gaussian'][k]:+.4f} ± {r['stderr'][k] / p:.1g}", f"{pred['Grad'][k]:+.4f}"]
            for f in ("Gaussian", "Grad"):
                worst[f][k][band] = max(worst[f][k][band], abs(pred[f][k] - ds[k]))
                if abs(ds[k]) > 0.05:
                    rel[f][k].append(abs(pred[f][k] / ds[k] - 1))
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    for f in ("Gaussian", "Grad"):
        w, e = worst[f], rel[f]
        out.append(f"* {f} f1: |N1/p - DSMC| at most {w['N1'][0]:.3f} with e >= 0.7 "
                   f"({w['N1'][1]:.3f} below), |N2/p - DSMC| at most "
                   f"{w['N2'][0]:.3f} ({w['N2'][1]:.3f}); where the DSMC's "
                   f"|N/p| > 0.05, N1 within {max(e['N1']):.1%} ({len(e['N1'])} points) and N2 "
                   f"within {max(e['N2']):.1%} ({len(e['N2'])} points).")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out")
    p.add_argument("--table")
    p.add_argument("--normal-stresses", action="store_true",
                   help="with --table: N1/p and N2/p against the DSMC")
    p.add_argument("--quick", action="store_true")
    add_grid_args(p)
    a = p.parse_args(argv)
    if a.out:
        run_grid(a.out, "uniform shear", lambda nu, e: point(nu, e, a.quick), *grid_of(a))
    if a.table:
        print((normal_table if a.normal_stresses else table)(load(a.table), load(BUDGET)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
