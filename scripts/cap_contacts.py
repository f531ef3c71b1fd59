"""Where on the wall spheres the shear cell's flow centres touch, and what that does
to the wall's friction coefficient: the cells of docs/walls.md's table
(scripts/walls_table.py) against hard spheres at equilibrium and the one-collision
wall model (docs/walls.md, "Where on the cap").

    python scripts/cap_contacts.py [--out docs/cap_contacts.jsonl] [--cells 0,1,...] [--table-only]

For every steady cell of docs/walls_table.jsonl: the shear cell rerun with its seeds
and final strain (the rerun must give the table's S/N), its contact shell's density
per cap cell (granmc.integrals.wall_cap), and the hard spheres' at equilibrium in the
same box (granmc.integrals.wall_layer_mc.layer_mc) with the particle number that
gives the cell's first-layer density (secant on n, at most HS_TRIES runs).  Then the
one-collision wall's friction coefficient |tau_x|/tau_z at the cell's own
s_hat = slip/sqrt(T) of the wall layer, with four cap profiles: uniform (the wall
model), the first-order theory's, the hard spheres', and the cell's own; with a
Gaussian of the first layer's own velocity covariance instead of the Maxwellian; and the
coefficient of the cell's own approaching spheres at contact (positions and
velocities, granmc.dem.cell.layer), beside the cell's measured coefficient.  Nothing is fitted: the profiles are measured or
derived, then used.  Each finished cell is appended to the JSON-lines file at once
(rerunning skips the cells already there, and any file lock keeps two processes'
lines whole).
"""
from __future__ import annotations

import argparse
import fcntl
import json
import math
import os
import sys
import time
import warnings

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from walls_table import FIXED  # noqa: E402  (the cells' fixed parameters, one place)

TABLE = os.path.join(ROOT, "docs", "walls_table.jsonl")
HS_SEED = 11
HS_TRIES = 4
HS_RTOL = 0.01        # the hard spheres' first-layer nu within 1 % of the cell's


def _cells():
    with open(TABLE) as f:
        rows = [json.loads(line) for line in f if line.strip()]
    return [r for r in rows if r.get("steady")]


def _key(p) -> str:
    return json.dumps(p, sort_keys=True)


def _hard_spheres(geom, target_nu, n0, box):
    """layer_mc at the particle number whose first layer has solid fraction
    ``target_nu`` (secant on n from n0); the closest run and the runs tried."""
    from granmc.errors import ConvergenceError
    from granmc.integrals.wall_layer_mc import layer_mc
    tried = []
    n = n0
    for _ in range(HS_TRIES):
        try:
            r = layer_mc(geom, n, seed=HS_SEED, **box)
        except ConvergenceError as exc:
            tried.append((n, None, str(exc)))
            break
        tried.append((n, r.nu_layer, r))
        if abs(r.nu_layer / target_nu - 1.0) <= HS_RTOL:
            break
        ok = [(k, v) for k, v, _ in tried if v is not None]
        if len(ok) >= 2:
            (n1, v1), (n2, v2) = ok[-2], ok[-1]
            n_new = n2 + (target_nu - v2) * (n2 - n1) / (v2 - v1) if v2 != v1 else n2
        else:
            n_new = n * target_nu / r.nu_layer
        n_new = int(round(n_new))
        if n_new in [k for k, _, _ in tried]:
            break
        n = n_new
    good = [(abs(v / target_nu - 1.0), r) for _, v, r in tried if v is not None]
    best = min(good, key=lambda t: t[0])[1] if good else None
    return best, [(k, v) for k, v, _ in tried]


def _mu_with_se(geom, s_hat, prof, se):
    """The friction coefficient with the cap profile ``prof`` and its SE from the
    profile's SEs (linear, the cells' errors taken as independent)."""
    import numpy as np
    from granmc.integrals.wall_cap import friction_coefficient
    mu, err = friction_coefficient(geom, s_hat, prof)
    var = 0.0
    for k in range(len(prof)):
        if not np.isfinite(se[k]) or se[k] == 0:
            continue
        p = np.array(prof, float)
        h = 0.5 * se[k]
        p[k] += h
        var += ((friction_coefficient(geom, s_hat, p)[0] - mu) / h * se[k]) ** 2
    return mu, math.sqrt(var), err


def run(out, only=None):
    import numpy as np
    from granmc.dem import DemCouette, run_dem_couette
    from granmc.dem.cell.predict import dem_friction, dem_wall_state
    from granmc.integrals.wall import WallGeometry
    from granmc.integrals.wall_cap import CAP_CELLS, cap_profile_first_order, friction_coefficient
    cells = _cells()
    for i, row in enumerate(cells):
        if only is not None and i not in only:
            continue
        p = row["point"]
        if os.path.exists(out):
            with open(out) as f:
                if any(json.loads(line)["point"] == p for line in f if line.strip()):
                    continue
        t0 = time.time()
        case = DemCouette(**FIXED, **p, strain=row["strains"][-1], replicas=row["replicas"], seed=7)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_dem_couette(case)
        st = dem_wall_state(r)
        s_hat = st["slip"] / math.sqrt(st["T"])
        mu_dem, mu_dem_se = dem_friction(r)
        geom = WallGeometry(case.wall_diameter, case.wall_spacing, case.wall_lattice)
        c = r.wall_contacts
        box = dict(Lx=case.Lx, Ly=case.Ly, L=case.L)
        hs, tried = _hard_spheres(geom, st["nu"], case.n_flow, box)
        mu = {"uniform": friction_coefficient(geom, s_hat)[0]}
        m, s, _ = _mu_with_se(geom, s_hat, c["cap_profile"], c["cap_profile_stderr"])
        mu["dem_profile"], mu["dem_profile_stderr"] = m, s
        hs_row = None
        if hs is not None:
            fo = cap_profile_first_order(geom, 6.0 * hs.nu_b / math.pi)
            m, s, _ = _mu_with_se(geom, s_hat, hs.cap_profile, hs.cap_profile_stderr)
            mu["hard_spheres"], mu["hard_spheres_stderr"] = m, s
            mu["first_order"] = friction_coefficient(geom, s_hat, fo)[0]
            hs_row = dict(n=hs.n, nu_layer=hs.nu_layer, nu_layer_stderr=hs.nu_layer_stderr, nu_b=hs.nu_b,
                          cap_profile=hs.cap_profile.tolist(), cap_profile_stderr=hs.cap_profile_stderr.tolist(),
                          first_order_profile=fo.tolist(), tried=tried)
        res = {"point": p, "strain": case.strain, "seconds": time.time() - t0, "cells": CAP_CELLS,
               "dem": dict(S_over_N=r.S_over_N, S_over_N_table=row["dem"]["S_over_N"][0], s_hat=s_hat,
                           nu_wall=st["nu"], friction=mu_dem, friction_stderr=mu_dem_se,
                           shell_friction=c["shell_friction"], shell_friction_stderr=c["shell_friction_stderr"],
                           layer_covariance=np.asarray(c["layer_covariance"]).tolist(),
                           layer_covariance_stderr=np.asarray(c["layer_covariance_stderr"]).tolist(),
                           slip=st["slip"],
                           cap_profile=np.asarray(c["cap_profile"]).tolist(),
                           cap_profile_stderr=np.asarray(c["cap_profile_stderr"]).tolist()),
               "hard_spheres": hs_row, "friction": mu}
        with open(out, "a") as f:           # one complete line per finished cell
            fcntl.flock(f, fcntl.LOCK_EX)
            f.write(json.dumps(res) + "\n")
            f.flush()
            os.fsync(f.fileno())
            fcntl.flock(f, fcntl.LOCK_UN)
        print(f"{p}: {res['seconds']:.0f} s", file=sys.stderr)


def _rows(out):
    with open(out) as f:
        rows = [json.loads(line) for line in f if line.strip()]
    order = [_key(c["point"]) for c in _cells()]
    return sorted(rows, key=lambda r: order.index(_key(r["point"])))


def _side_sums(prof, vols):
    """The upstream share of the contact shell's centres, and the rim band's
    density over the top band's (both sides)."""
    import numpy as np
    b = len(prof) // 2
    m = np.asarray(prof) * vols
    up = float(m[:b].sum() / m.sum())
    rim = (prof[0] * vols[0] + prof[b] * vols[b]) / (vols[0] + vols[b])
    top = (prof[b - 1] * vols[b - 1] + prof[-1] * vols[-1]) / (vols[b - 1] + vols[-1])
    return up, rim / top


def figure(out, path, nu_mean=0.3):
    """The contact shell's profile over the cap bands, upstream and downstream, of
    the cells at ``nu_mean`` beside the hard spheres' at equilibrium."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from granmc.integrals.wall import WallGeometry
    from granmc.integrals.wall_cap import CAP_BANDS, cap_band_edges
    rows = [r for r in _rows(out) if r["point"]["nu_mean"] == nu_mean]
    fig, axes = plt.subplots(1, len(rows), figsize=(3.2 * len(rows), 3.2), sharey=True)
    for ax, r in zip(np.atleast_1d(axes), rows):
        p = r["point"]
        e = cap_band_edges(WallGeometry(FIXED["wall_diameter"], p["wall_spacing"], FIXED["wall_lattice"]))
        x = 0.5 * (e[1:] + e[:-1])
        d, se = np.array(r["dem"]["cap_profile"]), np.array(r["dem"]["cap_profile_stderr"])
        ax.errorbar(x, d[:CAP_BANDS], se[:CAP_BANDS], fmt="o-", color="C3", label="cell, upstream")
        ax.errorbar(x, d[CAP_BANDS:], se[CAP_BANDS:], fmt="s--", color="C0", label="cell, downstream")
        if r["hard_spheres"]:
            h = np.array(r["hard_spheres"]["cap_profile"])
            ax.plot(x, 0.5 * (h[:CAP_BANDS] + h[CAP_BANDS:]), "k:", label="hard spheres at rest")
        ax.axhline(1.0, color="0.6", lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel("n_z (band centre)")
        ax.set_title(f"e = {p['e']:g}, s = {p['wall_spacing']:g}, s_hat = {r['dem']['s_hat']:.2f}", fontsize=9)
    np.atleast_1d(axes)[0].set_ylabel("density at contact / shell mean")
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def table(out) -> str:
    """The friction coefficients recomputed from the rows' profiles and s_hat (the
    code's, not the numbers stored), beside the cell's measured one."""
    import numpy as np
    from granmc.integrals.wall import WallGeometry
    from granmc.integrals.wall_cap import cap_shell_volumes, friction_coefficient
    head = ("| nu_mean | e | s | s_hat | DEM \\|tau_x\\|/tau_z | uniform cap (the model) | first-order cap "
            "| hard-sphere cap | the cell's own cap | uniform cap, the layer's Gaussian "
            "| the cell's own cap, the layer's Gaussian | the cell's own contacts | upstream share: cell, HS | rim/top density: cell, HS "
            "| first-layer nu: cell, HS (n) |")
    lines = [head, "|" + "---|" * 15]

    def dev(v, ref):
        return f"{v:.3f} ({v / ref - 1:+.0%})"
    for r in _rows(out):
        p, d, m, hs = r["point"], r["dem"], r["friction"], r["hard_spheres"]
        geom = WallGeometry(FIXED["wall_diameter"], p["wall_spacing"], FIXED["wall_lattice"])
        vols = cap_shell_volumes(geom)

        def mu(prof=None, gauss=False):
            if not gauss:
                return friction_coefficient(geom, d["s_hat"], prof)[0]
            cov = np.asarray(d["layer_covariance"], float)
            T = cov[:3].sum() / 3.0          # the covariance's own T, and s_hat with it
            return friction_coefficient(geom, d["slip"] / math.sqrt(T), prof, covariance=cov / T)[0]
        ref = d["friction"]
        up_c, rt_c = _side_sums(d["cap_profile"], vols)
        cells = [f"{p['nu_mean']:g}", f"{p['e']:g}", f"{p['wall_spacing']:g}", f"{d['s_hat']:.2f}",
                 f"{ref:.3f} ± {d['friction_stderr']:.3f}", dev(mu(), ref)]
        if hs is not None:
            up_h, rt_h = _side_sums(hs["cap_profile"], vols)
            cells += [dev(mu(hs["first_order_profile"]), ref),
                      dev(mu(hs["cap_profile"]), ref) + f" ± {m['hard_spheres_stderr']:.3f}"]
        else:
            up_h = rt_h = math.nan
            cells += ["refused", "refused"]
        cells += [dev(mu(d["cap_profile"]), ref) + f" ± {m['dem_profile_stderr']:.3f}",
                  dev(mu(None, True), ref), dev(mu(d["cap_profile"], True), ref),
                  dev(d["shell_friction"], ref) + f" ± {d['shell_friction_stderr']:.3f}",
                  f"{up_c:.2f}, {up_h:.2f}", f"{rt_c:.2f}, {rt_h:.2f}",
                  f"{d['nu_wall']:.3f}, " + (f"{hs['nu_layer']:.3f} ({hs['n']})" if hs else "-")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def needed_slip_table(out) -> str:
    """The slip the one-collision wall (uniform cap) needs to carry each cell's own
    friction coefficient: the s_hat where its |tau_x|/tau_z reaches the cell's,
    over the cell's s_hat, and the slip deviation that implies with the Lun
    prediction's wall temperature, beside the walls table's slip deviation (Lun,
    one-collision bumpy wall)."""
    from scipy.optimize import brentq
    from granmc.integrals.wall import WallGeometry
    from granmc.integrals.wall_cap import friction_coefficient
    with open(TABLE) as f:
        pred = {_key(r["point"]): r["predictions"]["lun/bumpy"] for r in map(json.loads, f) if r.get("steady")}
    lines = ["| nu_mean | e | s | cell's s_hat | s_hat the model needs | ratio | implied slip deviation "
             "| walls table's slip deviation |", "|" + "---|" * 8]
    for r in _rows(out):
        p, d = r["point"], r["dem"]
        geom = WallGeometry(FIXED["wall_diameter"], p["wall_spacing"], FIXED["wall_lattice"])
        s_need = brentq(lambda x: friction_coefficient(geom, x)[0] - d["friction"], 1e-3, 50.0, xtol=1e-10)
        e = pred[_key(p)]
        ratio = s_need / d["s_hat"]
        implied = ratio * math.sqrt(1.0 + e["T_wall"]["rel_dev"]) - 1.0
        lines.append(f"| {p['nu_mean']:g} | {p['e']:g} | {p['wall_spacing']:g} | {d['s_hat']:.2f} | {s_need:.2f} "
                     f"| {ratio:.2f} | {implied:+.0%} | {e['slip']['rel_dev']:+.0%} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.path.insert(0, ROOT)
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "cap_contacts.jsonl"))
    ap.add_argument("--cells", default=None, help="comma-separated indices of the steady cells to run")
    ap.add_argument("--table-only", action="store_true")
    ap.add_argument("--figure", default=os.path.join(ROOT, "docs", "cap_contacts.png"))
    a = ap.parse_args()
    if not a.table_only:
        run(a.out, None if a.cells is None else {int(x) for x in a.cells.split(",")})
        figure(a.out, a.figure)
    print(table(a.out))
    print()
    print(needed_slip_table(a.out))
