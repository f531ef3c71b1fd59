"""Which closure where: the map over (nu, e) of docs/howto/closure.md.

    python scripts/plot_closure_map.py [--out docs/closure_map.png] [--summary]

For every point of the error budget's grid (docs/error_budget.jsonl: the Enskog DSMC
and the LAMMPS DEM of homogeneous shear, shear rate 1), each Navier-Stokes closure's
homogeneous-shear prediction (granmc.flow.homogeneous.predict_shear, recomputed: it is
deterministic) is scored by its error max(|dT/T|, |d(S/N)/(S/N)|).  Three panels:
the best closure against the DSMC; the best closure against the DEM (points whose DEM
run is flagged not-steady, soft-contact or inhomogeneous are greyed, with their
numbers in brackets); and the uniform-shear rheology with Grad's f1
(granmc.grad_uniform_shear), which is not a closure of the flow solvers but the
homogeneous-shear answer, against the DSMC.  ``--summary`` prints the counts that
docs/howto/closure.md quotes (checked by a test).
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from error_budget import ES, NUS, UNRELIABLE_DEM, load  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUDGET = os.path.join(ROOT, "docs", "error_budget.jsonl")
#: the closures of the flow solvers that take no estimator, with J&S at alpha = 1
CANDIDATES = ("closed", "lun", "lun-collisional", "lun-mfix", "garzo-dufty")
COLOURS = {"closed": "#bbbbbb", "lun": "#4477aa", "lun-collisional": "#66ccee",
           "lun-mfix": "#ccbb44", "garzo-dufty": "#ee6677"}


def _err(T, SN, ref):
    return max(abs(T / ref["T"] - 1.0), abs(SN / ref["S_over_N"] - 1.0))


def scores(rows: list) -> list:
    """Per point: each closure's error against the DSMC and the DEM, the Grad rheology's."""
    from granmc.flow.closures import make_closure
    from granmc.flow.homogeneous import predict_shear
    from granmc.flow.uniform_shear import grad_uniform_shear
    out = []
    for d in rows:
        a = d.get("shear_rate", 1.0)
        pred = {c: predict_shear(make_closure(c, d["e"]), d["nu"], a) for c in CANDIDATES}
        dem = d.get("dem")
        g = grad_uniform_shear(d["nu"], d["e"], a)
        out.append(dict(
            nu=d["nu"], e=d["e"],
            dsmc={c: _err(p.T, p.S_over_N, d["dsmc"]) for c, p in pred.items()},
            dem=None if dem is None else {c: _err(p.T, p.S_over_N, dem) for c, p in pred.items()},
            dem_flagged=bool(dem and set(dem["warnings"]) & UNRELIABLE_DEM),
            grad=_err(g.T, g.S_over_N, d["dsmc"]),
            grad_dem=None if dem is None else _err(g.T, g.S_over_N, dem)))
    return out


def _best(errs: dict):
    c = min(errs, key=errs.get)
    return c, errs[c]


def summary(sc: list) -> str:
    """The counts quoted in docs/howto/closure.md."""
    lines = []
    best = [_best(s["dsmc"])[0] for s in sc]
    for c in CANDIDATES:
        n = best.count(c)
        if n:
            lines.append(f"* against the DSMC, {c} is the best closure at {n} of {len(sc)} points")
    for lo, hi in ((0.9, 1.0), (0.7, 0.9), (0.0, 0.7)):
        sub = [s for s in sc if lo <= s["e"] < hi]
        errs = [_best(s["dsmc"])[1] for s in sub]
        lines.append(f"* e in [{lo:g}, {hi:g}): the best closure's error is {min(errs):.0%} to {max(errs):.0%}; "
                     f"the Grad rheology's {min(s['grad'] for s in sub):.0%} to {max(s['grad'] for s in sub):.0%}")
    clean = [s for s in sc if s["dem"] is not None and not s["dem_flagged"]]
    bd = [_best(s["dem"]) for s in clean]
    names = sorted({c for c, _ in bd}, key=CANDIDATES.index)
    lines.append(f"* against the {len(clean)} unflagged DEM points: best " + ", ".join(
        f"{c} at {sum(1 for b, _ in bd if b == c)}" for c in names)
        + f"; the best closure's error {min(v for _, v in bd):.0%} to {max(v for _, v in bd):.0%}, "
        f"the Grad rheology's {min(s['grad_dem'] for s in clean):.0%} to {max(s['grad_dem'] for s in clean):.0%}")
    return "\n".join(lines)


def figure(sc: list, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.8), sharey=True)
    titles = ("best closure against the Enskog DSMC", "best closure against the DEM (LAMMPS)",
              "uniform-shear rheology, Grad f1, against the DSMC")
    for ax, title in zip(axes, titles):
        ax.set_xlim(-0.5, len(NUS) - 0.5)
        ax.set_ylim(-0.5, len(ES) - 0.5)
        ax.set_xticks(range(len(NUS)), [f"{v:g}" for v in NUS])
        ax.set_yticks(range(len(ES)), [f"{v:g}" for v in ES])
        ax.set_xlabel("solid fraction ν")
        ax.set_title(title, fontsize=10)
    axes[0].set_ylabel("restitution e")
    for s in sc:
        i, j = NUS.index(s["nu"]), ES.index(s["e"])
        c, err = _best(s["dsmc"])
        axes[0].add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, color=COLOURS[c]))
        axes[0].text(i, j, f"{err:.0%}", ha="center", va="center", fontsize=9)
        if s["dem"] is not None:
            c, err = _best(s["dem"])
            flagged = s["dem_flagged"]
            axes[1].add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, color=COLOURS[c],
                                        alpha=0.35 if flagged else 1.0))
            axes[1].text(i, j, f"({err:.0%})" if flagged else f"{err:.0%}", ha="center", va="center",
                         fontsize=9, color="0.35" if flagged else "black")
        g = s["grad"]
        shade = "#d9f0d3" if g <= 0.03 else "#fee08b" if g <= 0.10 else "#f4a582"
        axes[2].add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, color=shade))
        axes[2].text(i, j, f"{g:.1%}", ha="center", va="center", fontsize=9)
    used = sorted({_best(s["dsmc"])[0] for s in sc} | {_best(s["dem"])[0] for s in sc if s["dem"]},
                  key=CANDIDATES.index)
    axes[1].legend(handles=[Patch(color=COLOURS[c], label=c) for c in used], fontsize=8,
                   loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=len(used))
    axes[2].legend(handles=[Patch(color="#d9f0d3", label="≤ 3 %"), Patch(color="#fee08b", label="≤ 10 %"),
                            Patch(color="#f4a582", label="> 10 %")], fontsize=8, loc="upper center",
                   bbox_to_anchor=(0.5, -0.16), ncol=3)
    fig.text(0.01, 0.01, "error = max(|ΔT/T|, |Δ(S/N)/(S/N)|) in homogeneous shear; "
             "bracketed: DEM run flagged (not steady, soft contacts or inhomogeneous)", fontsize=8)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "closure_map.png"))
    p.add_argument("--summary", action="store_true", help="print the counts only (no figure)")
    a = p.parse_args(argv)
    sc = scores(load(BUDGET))
    if not a.summary:
        figure(sc, a.out)
    print(summary(sc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
