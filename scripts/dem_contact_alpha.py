"""The seed's alpha measured at contact in the DEM, against the alpha fitted
to it, and fed back into the closure and the collision integrals
(docs/dem.md, "alpha measured at contact").

    python scripts/dem_contact_alpha.py --out alpha.jsonl [--quick] [--nu 0.1,0.3] [--e 0.7]
    python scripts/dem_contact_alpha.py --table alpha.jsonl

Per point (nu, e) of nu in {0.1, ..., 0.5} x e in {0.7, 0.8, 0.9, 0.95}, a
LAMMPS homogeneous shear (granmc.dem, 1000 spheres, strain 30, 2 replicas)
gives T, S/N and its collisional stress, and, from its positions
(granmc.dem.pairs), g and alpha at contact (all pairs: the static pair
distribution of (36)), the anisotropy of the approaching pairs alone and the
alpha of (36) that would give it ("precollisional").  Beside them:

* alpha fitted to the DEM's S/N and to its T through the J&S closed forms
  (granmc.flow.homogeneous.js_alpha_for), as in the docs/dem.md table;
* J&S at the measured alpha (T and S/N, no fitted parameter);
* the collision integrals (granmc.integrals.any_f1) with the DEM's own
  velocities, its measured g at contact and alpha = 0, the precollisional and
  the static alpha: P^c_xz and P^c_zz against the DEM's, and the alpha at
  which P^c_xz would match (P^c is linear in alpha).

Each finished point is one JSON line, fsync'd; a rerun skips the points done.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

from error_budget import add_grid_args, grid_of, grid_seed, load, run_grid  # noqa: E402

NUS = (0.1, 0.2, 0.3, 0.4, 0.5)
ES = (0.7, 0.8, 0.9, 0.95)
PARTICLES, STRAIN, REPLICAS = 1000, 30.0, 2


def _velocities(res) -> np.ndarray:
    reps = res.replica_results or [res]
    out = []
    for r in reps:
        keep = r.series["velocity_blocks"] >= r.steady["cut_block"]
        out.append(r.series["velocities"][keep].reshape(-1, 3))
    return np.concatenate(out)


def point(nu: float, e: float, *, quick: bool, seed: int) -> dict:
    from granmc.dem import DemShear, run_dem_shear
    from granmc.errors import InputError
    from granmc.flow.homogeneous import js_alpha_for
    from granmc.integrals.any_f1 import Empirical, collision_integrals
    from granmc.theory.g0 import g0

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = run_dem_shear(DemShear(nu=nu, e=e, particles=300 if quick else PARTICLES,
                                   strain=12.0 if quick else STRAIN, replicas=REPLICAS, seed=seed))
    p = d.pairs
    row = dict(nu=nu, e=e, seed=seed, T=d.T, T_stderr=d.T_stderr, S_over_N=d.S_over_N,
               S_over_N_stderr=d.S_over_N_stderr, Pc_xz=d.P_collisional[0, 2],
               Pc_xz_stderr=d.P_collisional_stderr[0, 2], Pc_zz=d.P_collisional[2, 2],
               Pc_zz_stderr=d.P_collisional_stderr[2, 2], g=d.g_contact, g_stderr=d.g_contact_stderr,
               g0=float(g0(nu)), alpha=d.alpha_contact, alpha_stderr=d.alpha_contact_stderr,
               warnings=d.warning_codes,
               **{k: p[k] for k in ("alpha_approaching", "alpha_approaching_if_36", "approaching_fraction",
                                    "alpha_precollisional", "alpha_overlapping") if k in p})
    for obs in ("S_over_N", "T"):
        try:
            row[f"alpha_fit_{obs}"] = js_alpha_for(obs, getattr(d, obs), e, nu)
        except InputError:         # above js_alpha_for's alpha_max: recorded as missing
            row[f"alpha_fit_{obs}"] = math.nan
    c = d.closures.get("closed(alpha=contact)", {})
    row["js_measured"] = {o: c[o]["rel_dev"] for o in ("T", "S_over_N")} if "T" in c else None
    V = _velocities(d)
    L = np.zeros((3, 3))
    L[0, 2] = 1.0
    scale = d.g_contact / g0(nu)      # the integrals are linear in g at contact
    ints = {}
    for name, a in (("enskog", 0.0), ("precollisional", row.get("alpha_precollisional", math.nan)),
                    ("static", d.alpha_contact)):
        if not math.isfinite(a):
            continue
        I = collision_integrals(Empirical(V), nu=nu, e=e, grad_u=L, alpha=a,
                                samples=1 << (17 if quick else 21), seed=seed)
        ints[name] = dict(alpha=a, Pc_xz=scale * I.P[0, 2], Pc_xz_stderr=scale * I.P_stderr[0, 2],
                          Pc_zz=scale * I.P[2, 2], Pc_zz_stderr=scale * I.P_stderr[2, 2])
    row["integrals"] = ints
    i0, i1 = ints["enskog"], ints["static"]
    slope = (i1["Pc_xz"] - i0["Pc_xz"]) / i1["alpha"] if i1["alpha"] else math.nan
    row["alpha_matching_Pc_xz"] = (row["Pc_xz"] - i0["Pc_xz"]) / slope if slope else math.nan
    row["velocities"] = len(V)
    row["seconds"] = time.perf_counter() - t0
    return row


def run(path: str, *, quick: bool, nus=NUS, es=ES) -> None:
    run_grid(path, "contact alpha",
             lambda nu, e: point(nu, e, quick=quick, seed=grid_seed(5000, nu, e)), nus, es)


def _f(x, se=None, fmt="{:.2f}"):
    # the SE with two significant digits: a 2-replica SE can be far below the value's digits
    if x is None or not math.isfinite(x):
        return "-"
    return fmt.format(x) + (f" ± {se:.2g}" if se is not None and math.isfinite(se) else "")


def table(rows: list) -> str:
    head = ("| e | nu | alpha at contact (all pairs) | alpha precollisional | alpha fitted to S/N | "
            "alpha fitted to T | alpha matching P^c_xz | g at contact / CS g0 | J&S at measured alpha, "
            "dev T / S/N | P^c_xz of the integrals / DEM, alpha = 0 / pre / static | warnings |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for d in sorted(rows, key=lambda d: (d["e"], d["nu"])):
        ints = d["integrals"]
        ratios = " / ".join(_f(ints[k]["Pc_xz"] / d["Pc_xz"], fmt="{:.3f}") if k in ints else "-"
                            for k in ("enskog", "precollisional", "static"))
        js = d["js_measured"]
        jsd = f"{js['T']:+.0%} / {js['S_over_N']:+.0%}" if js else "-"
        out.append(f"| {d['e']:g} | {d['nu']:.2f} | {_f(d['alpha'], d['alpha_stderr'])} | "
                   f"{_f(d.get('alpha_precollisional'))} | {_f(d['alpha_fit_S_over_N'])} | "
                   f"{_f(d['alpha_fit_T'])} | {_f(d['alpha_matching_Pc_xz'])} | "
                   f"{d['g'] / d['g0']:.3f} | {jsd} | {ratios} | {' '.join(d['warnings'])} |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out")
    p.add_argument("--table")
    p.add_argument("--quick", action="store_true")
    add_grid_args(p, NUS, ES)
    a = p.parse_args(argv)
    if a.out:
        nus, es = grid_of(a)
        run(a.out, quick=a.quick, nus=nus, es=es)
    if a.table:
        print(table(load(a.table)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
