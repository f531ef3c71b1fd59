"""The error budget of the theory, assumption by assumption, on a grid of
homogeneous shear states (docs/dsmc.md, "The error budget").

    python scripts/error_budget.py --out budget.jsonl [--dem] [--quick] [--nu 0.1,0.3] [--e 0.7]
    python scripts/error_budget.py --table budget.jsonl [--figure budget.png]
    python scripts/error_budget.py --table budget.jsonl --closures
    python scripts/error_budget.py --normal-stresses budget.jsonl

Per point (nu, e) of nu in {0.1, ..., 0.5} x e in {0.5, ..., 0.95}:

* the Enskog DSMC of uniform shear (T, S/N, the collisional stress P^c and the
  dissipation gamma, with SEs);
* the collision integrals (granmc.integrals.any_f1, Enskog pair distribution,
  the DSMC's shear rate) with the DSMC's own velocities (the identity: equal
  to the DSMC) and with a Maxwellian at the DSMC's T: their difference is the
  cost of the Maxwellian f1, at fixed state;
* the seed's closed forms' collisional parts at the DSMC's T (linear in grad u,
  alpha = 0, the linearised Enskog pair): their difference from the
  Maxwellian integrals (all orders in grad u) is the cost of the gradient
  truncation;
* each closure's prediction of T and S/N (production = dissipation);
* with ``--dem``, the LAMMPS DEM of the same state: DEM against DSMC is the
  cost of molecular chaos (with the DEM's soft contacts).

Each finished point is appended to the output as one JSON line and flushed
with fsync, so a kill loses nothing finished and a rerun skips the points
already there (resumable).  ``--quick`` shortens every run (a smoke test).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402

NUS = (0.1, 0.2, 0.3, 0.4, 0.5)
#: the DEM column (LAMMPS, default stiffness k_n = 2e4 shear_rate^2): 4 replicas of
#: 500 spheres to strain 40 per point, shorter than the docs/dem.md table's 1000
#: spheres to strain 200 (its size and stiffness effects are measured there)
DEM_PARTICLES, DEM_STRAIN = 500, 40.0
ES = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95)


def point(nu: float, e: float, *, quick: bool, dem: bool, seed: int) -> dict:
    from granmc.flow.closures import make_closure
    from granmc.integrals.any_f1 import Empirical, Maxwellian, collision_integrals
    t0 = time.perf_counter()
    r = _dsmc(nu, e, quick=quick, seed=seed)
    case = r.case
    v, s = r.values, r.stderr
    T, a = v["T"], case.shear_rate
    L = np.zeros((3, 3))
    L[0, 2] = a
    ns = 1 << (18 if quick else 21)
    emp = collision_integrals(Empirical(r.velocities.reshape(-1, 3)), nu=nu, e=e, grad_u=L,
                              samples=ns, seed=seed)
    mxw = collision_integrals(Maxwellian(T), nu=nu, e=e, grad_u=L, samples=ns, seed=seed + 1)
    cf = make_closure("closed", e, 0.0)
    lin = dict(Pc_xz=-float(cf.shear_viscosity(nu, T)) * a, Pc_zz=float(cf.pressure(nu, T)),
               gamma=float(cf.dissipation(nu, T)))
    row = dict(nu=nu, e=e, seed=seed, dsmc=dict(
        T=T, T_stderr=s["T"], S_over_N=v["S_over_N"], S_over_N_stderr=s["S_over_N"],
        a2=v["a2"], a2_stderr=s["a2"],
        Pc_xz=v["P_collisional"][0, 2], Pc_xz_stderr=s["P_collisional"][0, 2],
        Pc_zz=v["P_collisional"][2, 2], Pc_zz_stderr=s["P_collisional"][2, 2],
        gamma=v["gamma"], gamma_stderr=s["gamma"], N1=v["N1"], N1_stderr=s["N1"], N2=v["N2"],
        N2_stderr=s["N2"], warnings=r.warning_codes))
    for name, I in (("empirical", emp), ("maxwellian", mxw)):
        row[name] = dict(Pc_xz=I.P[0, 2], Pc_xz_stderr=I.P_stderr[0, 2], Pc_zz=I.P[2, 2],
                         Pc_zz_stderr=I.P_stderr[2, 2], gamma=I.gamma, gamma_stderr=I.gamma_stderr)
    row["linear"] = lin
    row["closures"] = {k: {o: d[o]["predicted"] for o in ("T", "S_over_N")}
                       for k, d in r.theory.items() if "error" not in d}
    if dem:
        from granmc.dem import DemShear, available, run_dem_shear
        if available():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                d = run_dem_shear(DemShear(nu=nu, e=e, particles=300 if quick else DEM_PARTICLES,
                                           strain=20.0 if quick else DEM_STRAIN, replicas=4, seed=seed))
            row["dem"] = dict(T=d.T, T_stderr=d.T_stderr, S_over_N=d.S_over_N,
                              S_over_N_stderr=d.S_over_N_stderr, warnings=d.warning_codes)
    row["seconds"] = time.perf_counter() - t0
    return row


def _dsmc(nu: float, e: float, *, quick: bool, seed: int):
    """The point's Enskog DSMC (the same case and seed whenever it is rerun)."""
    from granmc.dsmc import DsmcCase, run_dsmc
    coll = 100 if quick else 600
    case = DsmcCase("shear", nu=nu, e=e, particles=500 if quick else 1000,
                    collisions=coll if quick else max(coll, 40 / (1 - e)), replicas=4, seed=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_dsmc(case, snapshots=10)


def add_normal_stresses(path: str, *, quick: bool = False) -> None:
    """Add the DSMC's normal-stress differences N1 = (P_xx - P_zz)/p and N2 = (P_zz - P_yy)/p
    to the rows of ``path`` that lack them (rows written before the budget stored them), by
    rerunning each point's DSMC with its own seed.  The rerun must reproduce the stored T and
    S/N to 1e-12 (the DSMC is deterministic in its seed): otherwise it is another run and the
    row is left alone, with a message.  The file is rewritten (temporary file, fsync, rename)
    after each point, so a kill loses nothing finished and a rerun resumes."""
    rows = load(path)
    todo = [i for i, d in enumerate(rows) if "N1" not in d["dsmc"]]
    print(f"normal stresses: {len(rows) - len(todo)} rows have them, {len(todo)} to run", file=sys.stderr)
    for n, i in enumerate(todo):
        d = rows[i]
        t0 = time.perf_counter()
        r = _dsmc(d["nu"], d["e"], quick=quick, seed=d["seed"])
        ds = d["dsmc"]
        same = all(abs(r.values[k] / ds[k] - 1) <= 1e-12 for k in ("T", "S_over_N"))
        if not same:
            print(f"  nu {d['nu']:g} e {d['e']:g}: the rerun gives T {r.values['T']!r}, not "
                  f"{ds['T']!r}: not the stored run, left alone", file=sys.stderr)
            continue
        ds.update(N1=r.values["N1"], N1_stderr=r.stderr["N1"], N2=r.values["N2"],
                  N2_stderr=r.stderr["N2"])
        tmp = path + ".tmp"
        with open(tmp, "w") as f:
            f.writelines(json.dumps(x, default=float) + "\n" for x in rows)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        print(f"  nu {d['nu']:g} e {d['e']:g}: {time.perf_counter() - t0:.1f} s "
              f"({n + 1}/{len(todo)})", file=sys.stderr)


#: DEM warnings that make its state another one than the DSMC's
UNRELIABLE_DEM = {"not-steady", "soft-contact", "inhomogeneous"}


def append_row(path: str, row: dict) -> None:
    """One finished point appended as a JSON line, durably (flush and fsync)."""
    with open(path, "a") as f:
        f.write(json.dumps(row, default=float) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _done(path: str) -> set:
    out = set()
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                try:
                    d = json.loads(line)
                except json.JSONDecodeError:        # a line cut by a kill: redo that point
                    continue
                out.add((d["nu"], d["e"]))
    return out


def grid_seed(base: int, nu: float, e: float) -> int:
    """The seed of one grid point: its own stream whatever the points run before it."""
    return base + int(round(100 * nu)) * 100 + int(round(100 * e))


def run_grid(path: str, label: str, point_of, nus, es) -> None:
    """``point_of(nu, e)`` (a row with ``seconds``) at every grid point not yet in ``path``,
    each row appended durably as it finishes (the grid scripts share this)."""
    done = _done(path)
    todo = [(nu, e) for nu in nus for e in es if (nu, e) not in done]
    print(f"{label}: {len(done)} points already in {path}, {len(todo)} to run", file=sys.stderr)
    for i, (nu, e) in enumerate(todo):
        row = point_of(nu, e)
        append_row(path, row)
        print(f"  nu {nu:g} e {e:g}: {row['seconds']:.1f} s ({i + 1}/{len(todo)})", file=sys.stderr)


def add_grid_args(p: argparse.ArgumentParser, nus=NUS, es=ES) -> None:
    p.add_argument("--nu", default=",".join(map(str, nus)), help="a subset of the grid's nu")
    p.add_argument("--e", default=",".join(map(str, es)), help="a subset of the grid's e")


def grid_of(a) -> tuple:
    """The (nus, es) of parsed ``--nu`` and ``--e``."""
    return [float(x) for x in a.nu.split(",")], [float(x) for x in a.e.split(",")]


def run(path: str, *, quick: bool, dem: bool, nus=NUS, es=ES) -> None:
    run_grid(path, "error budget",
             lambda nu, e: point(nu, e, quick=quick, dem=dem, seed=grid_seed(1000, nu, e)), nus, es)


def _rel(a, b):
    return a / b - 1.0


def load(path: str) -> list:
    with open(path) as f:
        rows = [json.loads(line) for line in f if line.strip()]
    return sorted(rows, key=lambda d: (d["nu"], d["e"]))


def table(rows: list) -> str:
    """Markdown: per point, the relative cost of each assumption."""
    head = ("| nu | e | a2 | Maxwellian f1: P^c_xz | P^c_zz | gamma | truncation: P^c_xz | P^c_zz | "
            "gamma | lun T | lun S/N | closed T | closed S/N | DEM/DSMC T | S/N |")
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    for d in rows:
        m, emp, lin, ds = d["maxwellian"], d["empirical"], d["linear"], d["dsmc"]
        c = d["closures"]
        lun = c.get("lun", {})
        clo = next((v for k, v in c.items() if k.startswith("closed")), {})
        cells = [f"{d['nu']:.1f}", f"{d['e']:.2f}", f"{ds['a2']:+.3f}"]
        cells += [f"{_rel(m[k], emp[k]):+.1%}" for k in ("Pc_xz", "Pc_zz", "gamma")]
        cells += [f"{_rel(lin[k], m[k]):+.1%}" for k in ("Pc_xz", "Pc_zz", "gamma")]
        cells += [f"{_rel(lun['T'], ds['T']):+.1%}" if lun else "-",
                  f"{_rel(lun['S_over_N'], ds['S_over_N']):+.1%}" if lun else "-",
                  f"{_rel(clo['T'], ds['T']):+.1%}" if clo else "-",
                  f"{_rel(clo['S_over_N'], ds['S_over_N']):+.1%}" if clo else "-"]
        if "dem" in d:
            # a DEM with a transient left in or soft contacts is not the hard-sphere
            # state the DSMC solves: its numbers are shown in brackets, not read
            bad = sorted(set(d["dem"]["warnings"]) & UNRELIABLE_DEM)
            f = (lambda x: f"({x})") if bad else (lambda x: x)
            cells += [f(f"{_rel(d['dem']['T'], ds['T']):+.1%}"),
                      f(f"{_rel(d['dem']['S_over_N'], ds['S_over_N']):+.1%}")]
        else:
            cells += ["-", "-"]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out)


#: the closures of the strong-inelasticity comparison (docs/dsmc.md)
STRONG_CLOSURES = ("lun", "garzo-dufty")


def _prediction(name: str, d: dict):
    """A closure's homogeneous-shear prediction at the point's state (deterministic, so
    recomputed for closures added after the point was run; the DSMC's shear rate is 1)."""
    from granmc.flow.closures import make_closure
    from granmc.flow.homogeneous import predict_shear
    return predict_shear(make_closure(name, d["e"]), d["nu"], d.get("shear_rate", 1.0))


def tally_goal(hits: dict, e: float, t: float, q: float) -> None:
    """Count one point toward the goals against the DSMC: T and S/N (relative errors t, q)
    within 3 % at e >= 0.7 (``hits["dsmc"]``), within 10 % at e = 0.5 (``hits["dsmc_low"]``);
    each entry is [met, points]."""
    key, lim = ("dsmc", 0.03) if e >= 0.7 else (("dsmc_low", 0.10) if e == 0.5 else (None, 0.0))
    if key:
        hits[key][0] += abs(t) <= lim and abs(q) <= lim
        hits[key][1] += 1


def closure_table(rows: list, closures=STRONG_CLOSURES) -> str:
    """Markdown: each closure's T and S/N against the DSMC and against the DEM (in
    brackets where the DEM run is flagged), then the goals counted."""
    head = "| nu | e |" + "".join(f" {c} T | S/N | vs DEM T | S/N |" for c in closures) \
        + " GD mu at the DSMC's T | GD gamma |"
    out = [head, "|" + "---|" * (head.count("|") - 1)]
    from granmc.flow.closures import make_closure
    hits = {c: {"dsmc": [0, 0], "dsmc_low": [0, 0], "dem": [0, 0]} for c in closures}
    for d in rows:
        ds, dem = d["dsmc"], d.get("dem")
        bad = dem is None or bool(set(dem["warnings"]) & UNRELIABLE_DEM)
        cells = [f"{d['nu']:.1f}", f"{d['e']:.2f}"]
        for c in closures:
            p = _prediction(c, d)
            t, r = _rel(p.T, ds["T"]), _rel(p.S_over_N, ds["S_over_N"])
            cells += [f"{t:+.1%}", f"{r:+.1%}"]
            tally_goal(hits[c], d["e"], t, r)
            if dem is None:
                cells += ["-", "-"]
                continue
            td, rd = _rel(p.T, dem["T"]), _rel(p.S_over_N, dem["S_over_N"])
            f = (lambda x: f"({x})") if bad else (lambda x: x)
            cells += [f(f"{td:+.1%}"), f(f"{rd:+.1%}")]
            if not bad and d["e"] in (0.7, 0.8):
                hits[c]["dem"][0] += abs(td) <= 0.10 and abs(rd) <= 0.05
                hits[c]["dem"][1] += 1
        # T's miss split: the viscosity and the dissipation at the DSMC's own T, against the
        # DSMC's (steady: S shear_rate = gamma, so its viscosity is gamma/shear_rate^2)
        gd, rate = make_closure("garzo-dufty", d["e"]), d.get("shear_rate", 1.0)
        cells += [f"{_rel(float(gd.shear_viscosity(d['nu'], ds['T'])) * rate ** 2, ds['gamma']):+.1%}",
                  f"{_rel(float(gd.dissipation(d['nu'], ds['T'])), ds['gamma']):+.1%}"]
        out.append("| " + " | ".join(cells) + " |")
    out.append("")
    for c in closures:
        h = hits[c]
        out.append(f"* `{c}`: T and S/N within 3 % of the DSMC at {h['dsmc'][0]} of {h['dsmc'][1]} "
                   f"points with e >= 0.7, within 10 % at {h['dsmc_low'][0]} of {h['dsmc_low'][1]} "
                   f"at e = 0.5; against the unflagged DEM at e 0.7 and 0.8, T within 10 % and S/N "
                   f"within 5 % at {h['dem'][0]} of {h['dem'][1]}.")
    return "\n".join(out)


def figure(rows: list, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=False)
    for nu in NUS:
        rs = [d for d in rows if d["nu"] == nu]
        if not rs:
            continue
        e = [d["e"] for d in rs]
        axes[0].plot(e, [100 * abs(_rel(d["maxwellian"]["Pc_xz"], d["empirical"]["Pc_xz"])) for d in rs],
                     "o-", label=f"nu {nu:g}")
        axes[1].plot(e, [100 * abs(_rel(d["linear"]["Pc_xz"], d["maxwellian"]["Pc_xz"])) for d in rs], "o-")
        axes[2].plot(e, [100 * abs(_rel(d["closures"]["lun"]["S_over_N"], d["dsmc"]["S_over_N"]))
                         if "lun" in d["closures"] else np.nan for d in rs], "o-")
    for ax, t in zip(axes, ("Maxwellian f1 (collisional shear stress)",
                            "gradient truncation (collisional shear stress)",
                            "Lun et al. closure: S/N against the DSMC")):
        ax.set_title(t, fontsize=10)
        ax.set_xlabel("e")
        ax.set_yscale("log")
        ax.axhline(2, color="0.7", lw=0.8)
        ax.axhline(10, color="0.7", lw=0.8)
    axes[0].set_ylabel("|relative error| (%)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out")
    p.add_argument("--table")
    p.add_argument("--figure")
    p.add_argument("--closures", action="store_true",
                   help="with --table: the strong-inelasticity closures against the DSMC and the DEM")
    p.add_argument("--normal-stresses", metavar="BUDGET",
                   help="add the DSMC's N1/p and N2/p to the rows of BUDGET that lack them "
                        "(each point's DSMC rerun with its seed; resumable)")
    p.add_argument("--dem", action="store_true")
    p.add_argument("--quick", action="store_true")
    add_grid_args(p)
    a = p.parse_args(argv)
    if a.normal_stresses:
        add_normal_stresses(a.normal_stresses, quick=a.quick)
    if a.out:
        nus, es = grid_of(a)
        run(a.out, quick=a.quick, dem=a.dem, nus=nus, es=es)
    src = a.table or a.out
    if src and (a.table or a.figure):
        rows = load(src)
        print(closure_table(rows) if a.closures else table(rows))
        if a.figure:
            figure(rows, a.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
