"""Where does the linear theory (38) -> (40)-(42) depart from the exact pair
distribution (37)?  Simple shear u_x = G z with growing G, and a temperature
gradient with growing sigma |grad T| / T.

Run:  python benchmarks/exact_vs_linear.py [--samples N] [--write-doc] [--plot]

For each point: the exact model by deterministic quadrature
(``reference(state, f2="exact")``, order 20, its error estimate) and by Monte
Carlo (``estimate(..., f2="exact")`` with its SE), the linear closed forms, their
relative difference (linear - exact)/exact, and the negative-weight fraction of
(37).  The threshold where the linear theory is off by more than 1% is
interpolated in log-log (the difference is O(G^2)).  ``--write-doc`` rewrites the
tables in docs/exact_vs_linear.md; ``--plot`` writes docs/exact_vs_linear.png
(needs matplotlib).
"""
from __future__ import annotations

import argparse
import math
import pathlib
import time
import warnings

import numpy as np

import granmc as g
from granmc.errors import NegativeWeightWarning
from granmc.integrals.estimator import estimate
from granmc.integrals.quadrature import reference

NU, E, ALPHA, T = 0.3, 0.8, 1.0, 1.0
G_VALUES = [0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
TAU_VALUES = [0.01, 0.1, 0.5, 1.0, 1.5, 1.95]   # sigma |grad T| / T (exact needs < 2)
TAU_MIXED = 0.5                                   # grad T along z in the shear + grad T scan
ROOT = pathlib.Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "exact_vs_linear.md"
PNG = ROOT / "docs" / "exact_vs_linear.png"
BEGIN, END = "<!-- BEGIN TABLES (benchmarks/exact_vs_linear.py --write-doc) -->", "<!-- END TABLES -->"


def _point(st, samples, seed):
    ref = reference(st, f2="exact")
    cf = g.closed_form(st)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NegativeWeightWarning)
        mc = estimate(st, samples=samples, seed=seed, f2="exact")
    return ref, cf, mc


# table name -> component name of the result protocol (granmc.results.OUTPUT_NAMES)
_NAMES = {"Pxz": "P_xz", "Pzz": "P_zz", "Pxx": "P_xx", "qz": "q_z", "qx": "q_x", "gamma": "gamma"}


def _component(r, name):
    """(value, uncertainty) of any result: MC stderr, quadrature error, 0 for a closed form."""
    v, se = r.components()[_NAMES[name]]
    return v, (0.0 if se is None else se)


_COMPONENTS = {name: (lambda r, _n=name: _component(r, _n)) for name in _NAMES}


def _scan(key, values, make_state, names, samples, seed):
    """One row per value: exact (quadrature), MC of (37) with SE, linear closed form."""
    rows = []
    for x in values:
        ref, cf, mc = _point(make_state(x), samples, seed)
        row = {key: x, "neg": mc.negative_weight_fraction, "qerr": max(ref.error.values())}
        for name in names:
            get = _COMPONENTS[name]
            fe, fm, fs, fl = get(ref)[0], get(mc)[0], get(mc)[1], get(cf)[0]
            row[name] = dict(exact=fe, mc=fm, se=fs, linear=fl, rel=(fl - fe) / fe if fe else 0.0)
        rows.append(row)
    return rows


def shear_scan(samples, seed=1):
    return _scan("G", G_VALUES, lambda G: g.FlowState.simple_shear(NU, E, ALPHA, T, G=G),
                 ("Pxz", "Pzz", "Pxx", "gamma"), samples, seed)


def tau_scan(samples, seed=1):
    return _scan("tau", TAU_VALUES,
                 lambda tau: g.FlowState(nu=NU, e=E, alpha=ALPHA, T=T, grad_T=[0.0, 0.0, tau * T]),
                 ("qz", "Pzz", "Pxx", "gamma"), samples, seed)


def mixed_scan(samples, seed=1):
    """Simple shear G plus grad T = (0, 0, TAU_MIXED T / sigma): q couples to G."""
    return _scan("G", G_VALUES,
                 lambda G: g.FlowState.simple_shear(NU, E, ALPHA, T, G=G,
                                                    grad_T=[0.0, 0.0, TAU_MIXED * T]),
                 ("qz", "qx", "gamma"), samples, seed)


def threshold(xs, rels, level=0.01):
    """First x where |rel| crosses ``level``, by log-log interpolation; None if never."""
    a = np.abs(np.asarray(rels))
    for i in range(1, len(xs)):
        if a[i - 1] <= level < a[i]:
            if a[i - 1] > 0:
                t = (math.log(level) - math.log(a[i - 1])) / (math.log(a[i]) - math.log(a[i - 1]))
                return math.exp(math.log(xs[i - 1]) + t * (math.log(xs[i]) - math.log(xs[i - 1])))
            return xs[i]
    return None


def _fmt_table(rows, xname, xlabel, comps):
    head = f"| {xlabel} |"
    sep = "|---:|"
    for c in comps:
        head += f" {c} exact (quad) | {c} MC exact ± SE | {c} linear | rel. diff |"
        sep += "---:|---:|---:|---:|"
    head += " neg. weight |"
    sep += "---:|"
    lines = [head, sep]
    for r in rows:
        s = f"| {r[xname]:g} |"
        for c in comps:
            d = r[c]
            s += (f" {d['exact']:.6g} | {d['mc']:.5g} ± {d['se']:.2g} | {d['linear']:.6g} |"
                  f" {100 * d['rel']:+.3g}% |")
        s += f" {r['neg']:.3g} |"
        lines.append(s)
    return "\n".join(lines)


def _thresholds(rows, xname, comps):
    xs = [r[xname] for r in rows]
    return {c: threshold(xs, [r[c]["rel"] for r in rows]) for c in comps}


def report(samples):
    t0 = time.perf_counter()
    sh = shear_scan(samples)
    ta = tau_scan(samples)
    mx = mixed_scan(samples)
    sh_comps, ta_comps = ("Pxz", "Pzz", "gamma"), ("qz", "Pzz", "gamma")
    th_sh = _thresholds(sh, "G", ("Pxz", "Pzz", "Pxx", "gamma"))
    th_ta = _thresholds(ta, "tau", ("qz", "Pzz", "Pxx", "gamma"))
    th_mx = _thresholds(mx, "G", ("qz", "gamma"))
    worst_mc = max(abs(r[c]["mc"] - r[c]["exact"]) / r[c]["se"]
                   for rows, comps in ((sh, sh_comps), (ta, ta_comps), (mx, ("qz", "qx", "gamma"))) for r in rows for c in comps)
    fmt = lambda th: ", ".join(f"{c}: {'> range' if v is None else f'{v:.3g}'}" for c, v in th.items())
    G_all = min(v for v in th_sh.values() if v is not None)
    tau_list = [v for v in th_ta.values() if v is not None]
    text = "\n".join([
        f"Simple shear u_x = G z, nu = {NU}, e = {E}, alpha = {ALPHA}, T = {T} (sigma = m = 1); "
        f"MC: {samples:,} samples per point, seed 1.",
        "",
        _fmt_table(sh, "G", "σG/√T", sh_comps),
        "",
        f"1% threshold, σG/√T where |linear − exact|/|exact| first exceeds 1% (log-log interpolation): "
        f"{fmt(th_sh)}; overall **{G_all:.3g}**.",
        "",
        f"Shear plus a temperature gradient, grad T = (0, 0, {TAU_MIXED} T/σ) (q_x is zero in the "
        f"linear theory, O(G τ) in the exact one):",
        "",
        _fmt_table(mx, "G", "σG/√T", ("qz", "qx", "gamma")),
        "",
        f"1% threshold (shear + grad T): {fmt(th_mx)}.",
        "",
        f"Temperature gradient only, grad T = (0, 0, τ T/σ), same nu, e, alpha, T:",
        "",
        _fmt_table(ta, "tau", "σ∣∇T∣/T", ta_comps),
        "",
        f"1% threshold in σ|∇T|/T: {fmt(th_ta)}"
        + (f"; overall **{min(tau_list):.3g}**." if tau_list else "; never within the allowed range < 2."),
        "",
        f"Largest |MC − quadrature|/SE over all shown exact-model entries: {worst_mc:.2f}. "
        f"Largest quadrature error estimate: {max(r['qerr'] for r in sh + ta + mx):.1e}. "
        f"Wall time {time.perf_counter() - t0:.1f} s.",
    ])
    return text, sh, ta, mx, th_sh, th_ta


def write_doc(text):
    doc = DOC.read_text()
    i, j = doc.index(BEGIN), doc.index(END)
    DOC.write_text(doc[:i + len(BEGIN)] + "\n\n" + text + "\n\n" + doc[j:])


def plot(sh, mx):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    G = np.array([r["G"] for r in sh])
    tex = {"Pxz": r"$P_{xz}$", "Pzz": r"$P_{zz}$", "Pxx": r"$P_{xx}$", "gamma": r"$\gamma$",
           "qz": r"$q_z$"}
    for c, m in (("Pxz", "o"), ("Pzz", "s"), ("Pxx", "^"), ("gamma", "d")):
        ax[0].loglog(G, [abs(r[c]["rel"]) for r in sh], m + "-", label=tex[c])
    ax[0].loglog(G, 0.01 * np.ones_like(G), "k:", label="1 %")
    ax[0].set_title("simple shear")
    for c, m in (("qz", "o"), ("gamma", "d")):
        ax[1].loglog(G, [abs(r[c]["rel"]) for r in mx], m + "-", label=tex[c])
    ax[1].loglog(G, [abs(r["qx"]["exact"] / r["qz"]["exact"]) for r in mx], "x--",
                 label=r"$|q_x/q_z|$ (exact f2; 0 with the linear one)")
    ax[1].loglog(G, 0.01 * np.ones_like(G), "k:", label="1 %")
    ax[1].set_title(rf"shear and a temperature gradient, $\sigma\,\partial_z T/T$ = {TAU_MIXED}")
    for a in ax:
        a.set_xlabel(r"shear rate $\sigma G/\sqrt{T}$")
        a.set_ylabel(r"$|$linear (38) $-$ exact (37)$|\;/\;|$exact$|$")
        a.grid(alpha=0.3, which="major")
        a.legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(PNG, dpi=110)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=2_000_000)
    p.add_argument("--write-doc", action="store_true")
    p.add_argument("--plot", action="store_true")
    a = p.parse_args(argv)
    text, sh, ta, mx, _, _ = report(a.samples)
    print(text)
    if a.write_doc:
        write_doc(text)
    if a.plot:
        try:
            plot(sh, mx)
        except ImportError:
            print("matplotlib not available: no plot")


if __name__ == "__main__":
    main()
