"""Tables and the alpha plot of docs/dem.md from the sweep CSV.

    /work/venv/bin/python scripts/dem_tables.py docs/dem_sweep.csv [docs/dem_alpha.png] [--docs docs/dem.md]

With --docs, the tables between the marker comments of that file are replaced.

Prints markdown: the hard-sphere check, alpha(nu, e) from S/N and from T
with the J&S and Lun deviations, and the g0 comparison at nu >= 0.5.
"""
from __future__ import annotations

import csv
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem import SOFT_CONTACT_LIMIT, closure_set, js_alpha_for, predict_shear  # noqa: E402
from granmc.flow.closures import make_closure  # noqa: E402
from granmc.theory.g0 import G0_MODELS, get_g0  # noqa: E402


def rows(path):
    with open(path, newline="") as f:
        out = []
        for r in csv.DictReader(f):
            for k, v in r.items():
                if k not in ("study", "warnings"):
                    r[k] = float(v)
            out.append(r)
    return out


def alpha_with_se(obs, value, se, e, nu):
    """alpha and its SE by the delta method (central difference over +-1 SE)."""
    a = js_alpha_for(obs, value, e, nu)
    if math.isnan(a):
        return a, math.nan
    hi = js_alpha_for(obs, value + se, e, nu)
    lo = js_alpha_for(obs, value - se, e, nu)
    if math.isnan(lo):
        return a, hi - a
    return a, 0.5 * (hi - lo)


def fmt(v, se=None, d=3):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if se is None or math.isnan(se):
        return f"{v:.{d}f}"
    return f"{v:.{d}f} ± {se:.{d}f}"


def hard_sphere_table(R):
    print("| nu | N | k_n | T | S/N | P_zz | overlap max / mean | z(T) | z(S/N) | z(P_zz) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    hs = [r for r in R if r["study"] == "hard-sphere"]
    for nu in sorted({r["nu"] for r in hs}):
        grp = [r for r in hs if r["nu"] == nu]
        base = next((r for r in grp if r["particles"] == 1000 and r["stiffness"] == 2e4), None)
        for r in grp:
            zs = []
            for k in ("T", "S_over_N", "P_zz"):
                if base is None or r is base:
                    zs.append("—")
                else:
                    zs.append(f"{(r[k] - base[k]) / math.hypot(r[k + '_stderr'], base[k + '_stderr']):+.1f}")
            print(f"| {nu:g} | {r['particles']:.0f} | {r['stiffness']:.0e} | {fmt(r['T'], r['T_stderr'], 4)} "
                  f"| {fmt(r['S_over_N'], r['S_over_N_stderr'], 4)} | {fmt(r['P_zz'], r['P_zz_stderr'], 3)} "
                  f"| {r['overlap_max']:.3f} / {r['overlap_mean']:.4f} | {' | '.join(zs)} |")


def alpha_table(R):
    pts = sorted((r for r in R if r["study"] == "alpha"), key=lambda r: (r["e"], r["nu"]))
    names = None
    print("| e | nu | T_DEM | S/N_DEM | alpha from S/N | alpha from T | z(alpha_SN - alpha_T) "
          "| J&S(alpha=1) dev T / S/N / N | Lun dev T / S/N / N | Lun-collisional dev T / S/N / N "
          "| kinetic share of P_zz | S/N collisional part | warnings |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    out = []
    for r in pts:
        nu, e = r["nu"], r["e"]
        aS, aSse = alpha_with_se("S_over_N", r["S_over_N"], r["S_over_N_stderr"], e, nu)
        aT, aTse = alpha_with_se("T", r["T"], r["T_stderr"], e, nu)
        zc = (aS - aT) / math.hypot(aSse, aTse) if not (math.isnan(aS) or math.isnan(aT)) else math.nan
        devs = {}
        cs = closure_set(e, 1.0)
        names = list(cs)
        for name, c in cs.items():
            p = predict_shear(c, nu)
            devs[name] = ((p.T - r["T"]) / r["T"], (p.S_over_N - r["S_over_N"]) / r["S_over_N"],
                          (p.N - r["P_zz"]) / r["P_zz"])
        js = devs["closed(alpha=1)"]
        lun, lcol = devs["lun"], devs["lun-collisional"]
        kin = r["P_kin_zz"] / r["P_zz"]
        sn_col = -(r["P_xz"] - r["P_kin_xz"]) / (r["P_zz"] - r["P_kin_zz"])
        warn = [w for w in r["warnings"].split() if w != "soft-contact"]
        if r["overlap_mean"] > SOFT_CONTACT_LIMIT:        # today's rule (older rows used another)
            warn.append("soft-contact")
        print(f"| {e:g} | {nu:.2f} | {fmt(r['T'], r['T_stderr'], 3)} | {fmt(r['S_over_N'], r['S_over_N_stderr'], 4)} "
              f"| {fmt(aS, aSse, 2)} | {fmt(aT, aTse, 2)} | {fmt(zc, None, 1)} "
              f"| {js[0]:+.0%} / {js[1]:+.0%} / {js[2]:+.0%} | {lun[0]:+.0%} / {lun[1]:+.0%} / {lun[2]:+.0%} "
              f"| {lcol[0]:+.0%} / {lcol[1]:+.0%} / {lcol[2]:+.0%} "
              f"| {kin:.0%} | {sn_col:.3f} | {' '.join(warn)} |")
        out.append((e, nu, aS, aSse, aT, aTse))
    print(f"\n(closures compared: {', '.join(names or [])})")
    return out


def stiff_alpha_table(R):
    """alpha at e = 0.9 from the k_n = 2e4 grid and from the k_n = 1e5 rerun."""
    a = {r["nu"]: r for r in R if r["study"] == "alpha" and r["e"] == 0.9}
    b = {r["nu"]: r for r in R if r["study"] == "alpha-k1e5"}
    print("| nu | S/N, k=2e4 | S/N, k=1e5 | alpha from S/N, 2e4 | alpha from S/N, 1e5 "
          "| alpha from T, 2e4 | alpha from T, 1e5 |")
    print("|---|---|---|---|---|---|---|")
    for nu in sorted(b):
        cells = []
        for obs in ("S_over_N",):
            for r in (a.get(nu), b[nu]):
                cells.append(fmt(r[obs], r[obs + "_stderr"], 4) if r else "—")
        for obs in ("S_over_N", "T"):
            for r in (a.get(nu), b[nu]):
                cells.append(fmt(*alpha_with_se(obs, r[obs], r[obs + "_stderr"], 0.9, nu), 2) if r else "—")
        print(f"| {nu:.2f} | " + " | ".join(cells) + " |")


def g0_table(R):
    """J&S pressure p = 2(1+e) rho_p nu^2 g0 T at the DEM's own T, against the DEM's
    collisional P_zz: a test of nu^2 g0 alone (J&S p is purely collisional)."""
    models = [get_g0(n) for n in G0_MODELS]     # every g0 model granmc has
    pts = sorted((r for r in R if r["nu"] >= 0.45), key=lambda r: (r["e"], r["nu"]))
    print("| e | nu | T_DEM | DEM collisional P_zz | "
          + " | ".join(f"p(nu, T_DEM), g0 = {m.name}" for m in models) + " |")
    print("|---|---|---|---|" + "---|" * len(models))
    seen = set()
    for r in pts:
        k = (r["e"], r["nu"])
        if k in seen or r["particles"] != 1000 or r["stiffness"] != 2e4:
            continue
        seen.add(k)
        col = r["P_zz"] - r["P_kin_zz"]
        cells = []
        for m in models:
            try:
                p = make_closure("closed", r["e"], 1.0, g0=m).pressure(r["nu"], r["T"])
                cells.append(f"{p:.2f} ({(p - col) / col:+.0%})")
            except ValueError:
                cells.append("past nu_max")
        print(f"| {r['e']:g} | {r['nu']:.2f} | {r['T']:.3f} | {col:.2f} | " + " | ".join(cells) + " |")


def plot(pts, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for e in sorted({p[0] for p in pts}):
        q = [p for p in pts if p[0] == e]
        for k, (i, lab) in enumerate(((2, "$S/N$"), (4, "$T$"))):
            ax[k].errorbar([p[1] for p in q], [p[i] for p in q], yerr=[p[i + 1] for p in q],
                           marker="o", capsize=3, label=f"e = {e:g}")
            ax[k].set_title(rf"the J&S $\alpha$ that reproduces {lab} of the DEM")
            ax[k].set_xlabel(r"solid fraction $\nu$")
    ax[0].set_ylabel(r"$\alpha$ from $S/N$ (closed forms (40)-(42))")
    ax[1].set_ylabel(r"$\alpha$ from $T$ (closed forms (40)-(42))")
    ax[1].set_yscale("log" if min(p[4] for p in pts) > 0 else "symlog")
    for a in ax:
        a.axhline(1.0, color="k", lw=0.6, ls="--")
        a.grid(alpha=0.3)
        a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def fill_docs(doc, text):
    """Replace the tables between the <!-- NAME ... --> / <!-- /NAME --> markers of ``doc``."""
    import re
    sec = {name.strip(): body.strip()
           for name, body in re.findall(r"## (.*?)\n\n(.*?)(?=\n## |\Z)", text, re.S)}
    m = {"HS_TABLE": sec["hard-sphere check"], "ALPHA_TABLE": sec["alpha(nu, e)"],
         "G0_TABLE": sec["g0 at nu >= 0.45"], "ALPHA_K_TABLE": sec["alpha at k_n = 1e5"]}
    with open(doc) as f:
        s = f.read()
    for k, v in m.items():
        s = re.sub(rf"(<!-- {k} \(scripts/dem_tables.py\) -->\n).*?(<!-- /{k} -->)",
                   lambda mm: mm.group(1) + v + "\n" + mm.group(2), s, flags=re.S)
    with open(doc, "w") as f:
        f.write(s)


def main(argv):
    docs = None
    if "--docs" in argv:
        i = argv.index("--docs")
        docs = argv[i + 1]
        argv = argv[:i] + argv[i + 2:]
    if docs:
        import contextlib
        import io
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            main(argv)
        fill_docs(docs, buf.getvalue())
        print(buf.getvalue())
        return
    R = rows(argv[1] if len(argv) > 1 else "docs/dem_sweep.csv")
    print("## hard-sphere check\n")
    hard_sphere_table(R)
    print("\n## alpha(nu, e)\n")
    pts = alpha_table(R)
    print("\n## alpha at k_n = 1e5\n")
    stiff_alpha_table(R)
    print("\n## g0 at nu >= 0.45\n")
    g0_table(R)
    if len(argv) > 2 and pts:
        plot(pts, argv[2])


if __name__ == "__main__":
    main(sys.argv)
