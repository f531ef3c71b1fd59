"""Plots of sweep files: estimates with error bars against a swept parameter,
the closed form as a line, one line per value of a hue parameter.

Axis labels carry the paper's symbols and the units.  Units are reduced: mass
m, diameter sigma and a time unit tau (the speed unit sigma/tau is set by T);
``m = sigma = 1`` unless the sweep gave ``--sigma``/``--mass``.
"""
from __future__ import annotations

import math

from ..errors import InputError
from .store import read_rows

__all__ = ["plot_sweep", "label"]

_AX = {"x": "x", "y": "y", "z": "z"}
_STRESS = r"$m\,\sigma^{-1}\tau^{-2}$"
_SYMBOLS = {
    "nu": (r"solid fraction $\nu$", None),
    "e": (r"restitution $e$", None),
    "alpha": (r"anisotropy $\alpha$", None),
    "T": (r"fluctuation energy $T$", r"$\sigma^2\tau^{-2}$"),
    "shear": (r"shear rate $\partial u_x/\partial z$", r"$\tau^{-1}$"),
    "sigma": (r"diameter $\sigma$", None),
    "mass": (r"mass $m$", None),
    "samples": ("samples", None), "samples_input": ("samples requested", None),
    "seconds": ("run time", "s"),
    "gamma": (r"dissipation $\gamma$", r"$m\,\sigma^{-1}\tau^{-3}$"),
    "S_over_N": (r"stress ratio $S/N$", None),
    "lambda": (r"$\lambda$ (61)", None),
    "S": (r"shear stress $S$", _STRESS), "N": (r"normal stress $N$", _STRESS),
    "L": (r"gap $L$", r"$\sigma$"), "U": (r"wall speed $U$", r"$\sigma\,\tau^{-1}$"),
    "Q": (r"wall energy flux $Q$", r"$m\,\tau^{-3}$"),
    "Q_bottom": (r"$Q_{bottom}$", r"$m\,\tau^{-3}$"), "Q_top": (r"$Q_{top}$", r"$m\,\tau^{-3}$"),
    "gravity": (r"gravity $G$", r"$\sigma\,\tau^{-2}$"),
    "rho_bar": (r"mean density $\bar\rho$", r"$m\,\sigma^{-3}$"),
    "nu_min": (r"$\nu_{min}$", None), "nu_max": (r"$\nu_{max}$", None),
    "T_min": (r"$T_{min}$", r"$\sigma^2\tau^{-2}$"), "T_max": (r"$T_{max}$", r"$\sigma^2\tau^{-2}$"),
    "points": ("grid vertices", None), "mc_rtol": ("MC closure rtol", None),
}


def label(name: str) -> str:
    """Axis label of a column: symbol (equation) and unit."""
    base = name[:-len("_stderr")] if name.endswith("_stderr") else name
    suffix = " (standard error)" if base != name else ""
    if base.startswith("P_") and len(base) == 4:
        sym, unit = rf"stress $P_{{{base[2:]}}}$ (28)", _STRESS
    elif base.startswith("q_") and len(base) == 3:
        sym, unit = rf"energy flux $q_{base[2]}$ (30)", r"$m\,\tau^{-3}$"
    elif base.startswith("grad_u.") and len(base) == 9:
        i, j = base[-2], base[-1]
        sym, unit = rf"$\partial u_{i}/\partial {j}$", r"$\tau^{-1}$"
    elif base.startswith("grad_T."):
        sym, unit = rf"$\partial T/\partial {base[-1]}$", r"$\sigma\,\tau^{-2}$"
    elif base.startswith("grad_nu."):
        sym, unit = rf"$\partial \nu/\partial {base[-1]}$", r"$\sigma^{-1}$"
    elif base == "gamma":
        sym, unit = r"dissipation $\gamma$ (32)", r"$m\,\sigma^{-1}\tau^{-3}$"
    else:
        sym, unit = _SYMBOLS.get(base, (base, None))
    return sym + suffix + (f" [{unit}]" if unit else "")


def _short(name: str) -> str:
    """The symbol of a column (the math part of its label), else its name."""
    lab = label(name)
    i = lab.find("$")
    j = lab.find("$", i + 1)
    return lab[i:j + 1] if i >= 0 and j > i else name


def _num(s):
    if s is None or s == "":
        return math.nan
    try:
        return float(s)
    except (TypeError, ValueError):
        return s


def _parse_where(where):
    out = {}
    for w in where or ():
        k, eq, v = w.partition("=")
        if not eq:
            raise InputError(f"--where must be NAME=VALUE, got {w!r}")
        out[k.strip()] = v.strip()
    return out


def plot_sweep(path: str, x: str, ys, *, hue: str | None = None, where=None,
               out: str | None = None, title: str | None = None) -> str:
    """Draw ``ys`` against ``x`` from the sweep file ``path`` into ``out`` (PNG).

    Each output column ``Y`` is drawn with error bars from ``Y_stderr`` when
    the file has one, and its closed form ``Y_closed`` as a line when it has
    one; one colour per value of ``hue``.  Every other swept parameter must be
    fixed by ``where`` (``["e=0.8", ...]``), so that no two points share an x.

    Returns
    -------
    str
        The figure path.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    definition, rows = read_rows(path)
    if not rows:
        raise InputError(f"{path} has no rows yet")
    cols = list(rows[0])
    for c in [x, *ys] + ([hue] if hue else []):
        if c not in cols:
            raise InputError(f"{c!r} is not a column of {path}; columns: {', '.join(cols)}")
    flt = _parse_where(where)
    for k, v in flt.items():
        if k not in cols:
            raise InputError(f"--where {k}: not a column of {path}")
    rows = [r for r in rows if all(_num(r[k]) == _num(v) for k, v in flt.items())]
    swept = [n for n, _ in definition.get("axes", [])]
    swept_cols = [n if n in cols else f"{n}_input" for n in swept]
    others = [c for c in swept_cols if c not in (x, hue) and c not in flt
              and len({str(r[c]) for r in rows}) > 1]
    if others:
        raise InputError(f"the sweep also varies {', '.join(others)}: use one as --hue or fix it "
                         f"with --where NAME=VALUE")
    groups: dict = {}
    for r in rows:
        if r.get("error"):
            continue
        groups.setdefault(_num(r[hue]) if hue else None, []).append(r)
    if not groups:
        raise InputError(f"{path}: no row without an error to plot")
    fig, axes = plt.subplots(len(ys), 1, sharex=True, figsize=(6.4, 1.0 + 3.0 * len(ys)), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    xs_all = []
    for ax, y in zip(axes[:, 0], ys):
        closed = False
        for k, (h, rs) in enumerate(sorted(groups.items(), key=lambda kv: (str(type(kv[0])), kv[0]))):
            rs = sorted(rs, key=lambda r: _num(r[x]))
            xs = [_num(r[x]) for r in rs]
            xs_all += xs
            vs = [_num(r[y]) for r in rs]
            se = [_num(r[y + "_stderr"]) for r in rs] if y + "_stderr" in cols else None
            c = colors[k % len(colors)]
            tag = (f"{_short(hue)} = {h:g}" if isinstance(h, float) else f"{_short(hue)} = {h}") if hue else (
                "MC ± SE")
            have_se = se is not None and any(isinstance(s, float) and math.isfinite(s) for s in se)
            ax.errorbar(xs, vs, yerr=se if have_se else None, fmt="o", ms=4, capsize=3, color=c,
                        label=tag if hue or have_se else _short(y))
            if y + "_closed" in cols:
                ax.plot(xs, [_num(r[y + "_closed"]) for r in rs], "-", color=c, lw=1.3)
                closed = True
        if closed:
            ax.plot([], [], "-", color="0.4", lw=1.3, label="closed form (40)-(42)")
            if hue:
                ax.errorbar([], [], yerr=[], fmt="o", ms=4, capsize=3, color="0.4", label="MC ± SE")
        ax.set_ylabel(label(y))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    xa = axes[-1, 0]
    xa.set_xlabel(label(x))
    fx = [v for v in xs_all if isinstance(v, float) and math.isfinite(v)]
    if fx and min(fx) > 0 and max(fx) / min(fx) >= 100:
        xa.set_xscale("log")
    base = definition.get("base", {})
    reduced = base.get("sigma", 1.0) in (1.0, None) and base.get("mass", 1.0) in (1.0, None)
    fixed = ", ".join(f"{k}={v}" for k, v in flt.items())
    fig.suptitle(title or (f"granmc sweep ({definition.get('kind')})" + (f": {fixed}" if fixed else "")
                           + ("; reduced units m = σ = 1" if reduced else "")), fontsize=10)
    fig.tight_layout()
    if out is None:
        out = str(path).rsplit(".", 1)[0] + ".png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
