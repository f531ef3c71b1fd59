"""Plots of sweep files: estimates with error bars against a swept parameter,
the closed form as a line, one colour per value of a hue parameter, and under
each such panel the z-scores ``(MC - closed)/SE`` that show whether the two
agree.

Axis labels carry the paper's symbols and the units.  Units are reduced: mass
m, diameter sigma and a time unit tau (the speed unit sigma/tau is set by T);
``m = sigma = 1`` unless the sweep gave ``--sigma``/``--mass``.  The title
names every fixed input; points without a solution (an ``error`` row) are
counted and marked on the x axis.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..paths import check_figure_path
from .store import read_rows

__all__ = ["plot_sweep", "label", "select_rows", "z_scores"]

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
    "profile_nu_min": (r"$\nu_{min}$ (profile)", None),
    "profile_nu_max": (r"$\nu_{max}$ (profile)", None),
    "profile_T_min": (r"$T_{min}$ (profile)", r"$\sigma^2\tau^{-2}$"),
    "profile_T_max": (r"$T_{max}$ (profile)", r"$\sigma^2\tau^{-2}$"),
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


def _fmt(v) -> str:
    v = _num(v)
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _parse_where(where):
    out = {}
    for w in where or ():
        k, eq, v = w.partition("=")
        if not eq:
            raise InputError(f"--where must be NAME=VALUE, got {w!r}")
        out[k.strip()] = v.strip()
    return out


def _same(cell, want) -> bool:
    """``--where`` equality: numbers to 1e-9 relative (a value typed in another
    spelling, or one that differs from the stored double in its last bits,
    such as 0.15 for 0.15000000000000002, matches), words exactly."""
    a, b = _num(cell), _num(want)
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isfinite(a) and math.isfinite(b)
                          and abs(a - b) <= 1e-9 * max(abs(a), abs(b)))
    return str(cell) == str(want)


def select_rows(path: str, rows: list, where) -> tuple[list, list[str]]:
    """Rows of ``path`` passing every ``--where NAME=VALUE`` filter, and one
    line per filter saying what it matched.

    Raises
    ------
    InputError
        A filter names no column, or matches no row (the message lists the
        values present), or the filters together match no row.
    """
    flt = _parse_where(where)
    cols = list(rows[0]) if rows else []
    notes = []
    kept = rows
    for k, v in flt.items():
        if k not in cols:
            raise InputError(f"--where {k}: not a column of {path}; columns: {', '.join(cols)}")
        hit = [r for r in rows if _same(r[k], v)]
        if not hit:
            present = sorted({_num(r[k]) for r in rows}, key=lambda t: (str(type(t)), t))
            shown = ", ".join(_fmt(t) for t in present[:12]) + (", ..." if len(present) > 12 else "")
            raise InputError(f"--where {k}={v}: no row of {path} has {k} = {v} (values present: {shown})")
        notes.append(f"--where {k}={v}: {len(hit)} of {len(rows)} rows")
        kept = [r for r in kept if _same(r[k], v)]
    if flt and not kept:
        raise InputError(f"--where {' '.join(f'{k}={v}' for k, v in flt.items())}: each filter matches "
                         f"rows of {path}, but no row matches them all")
    if len(flt) > 1:
        notes.append(f"together: {len(kept)} of {len(rows)} rows")
    return kept, notes


def z_scores(values, closed, stderr) -> list[float]:
    """``(MC - closed)/SE`` per point; NaN where SE is missing, zero or not finite."""
    out = []
    for v, c, s in zip(values, closed, stderr):
        ok = all(isinstance(t, float) and math.isfinite(t) for t in (v, c, s)) and s > 0
        out.append((v - c) / s if ok else math.nan)
    return out


#: fixed inputs named in the title, in this order (base keys of the runners)
_TITLE_KEYS = ("nu", "e", "alpha", "T", "shear", "grad_u", "grad_T", "grad_nu", "L", "U", "Q",
               "Q_bottom", "Q_top", "N", "gravity", "density", "rho_bar", "closure", "g0", "nu_max",
               "f2", "sigma", "mass")
_TITLE_SYMBOL = {"nu": "ν", "e": "e", "alpha": "α", "T": "T", "shear": "∂u_x/∂z", "L": "L", "U": "U",
                 "Q": "Q", "Q_bottom": "Q_bottom", "Q_top": "Q_top", "N": "N", "gravity": "G",
                 "rho_bar": "ρ̄", "nu_max": "ν_max", "sigma": "σ", "mass": "m", "gamma": "γ",
                 "S_over_N": "S/N", "lambda": "λ"}


def _all_zero(v) -> bool:
    """A gradient given as text ``"0,0,0"`` or as nested lists, all zero."""
    if isinstance(v, str):
        parts = [t for t in v.replace(";", ",").replace("[", "").replace("]", "").split(",") if t.strip()]
    elif isinstance(v, (list, tuple)):
        parts = [t for row in v for t in (row if isinstance(row, (list, tuple)) else [row])]
    else:
        parts = [v]
    try:
        return all(float(t) == 0.0 for t in parts)
    except (TypeError, ValueError):
        return False


def _defaults(kind) -> dict:
    """Scalar defaults of a kind's inputs (a definition holds only what was given)."""
    try:
        from .runners import get
        inputs = get(kind).spec.inputs
    except Exception:                  # a kind without a spec (registered by a user), or none
        return {}
    return {i.dest: i.default for i in inputs
            if isinstance(i.default, (int, float, str)) and not isinstance(i.default, bool)}


def _fixed_inputs(definition: dict, flt: dict, x: str, hue) -> list[str]:
    base = {**_defaults(definition.get("kind")), **definition.get("base", {})}
    swept = {n for n, _ in definition.get("axes", [])}
    items = []
    for k in _TITLE_KEYS:
        if k in swept or k in (x, hue):
            continue
        v = base.get(k)
        if v is None or (k.startswith("grad_") and _all_zero(v)):
            continue
        if k in ("sigma", "mass") and _num(v) == 1.0:
            continue
        items.append(f"{_TITLE_SYMBOL.get(k, k)} = {_fmt(v)}")
    for k, v in flt.items():
        items.append(f"{_TITLE_SYMBOL.get(k, k)} = {v}")
    acc = []
    if base.get("samples") is not None and base.get("rtol") is None:
        n = _num(base["samples"])
        acc.append(f"{int(n):,} samples per point" if isinstance(n, float) and n.is_integer()
                   else f"{_fmt(n)} samples per point")
    if base.get("rtol") is not None:
        acc.append(f"rtol {_fmt(base['rtol'])}")
    if base.get("mc_rtol") is not None and base.get("closure") == "mc":
        acc.append(f"MC closure rtol {_fmt(base['mc_rtol'])}")
    return items + acc


def plot_sweep(path: str, x: str, ys, *, hue: str | None = None, where=None,
               out: str | None = None, title: str | None = None, log=None) -> str:
    """Draw ``ys`` against ``x`` from the sweep file ``path`` into ``out`` (PNG).

    Each output column ``Y`` is drawn with error bars (one standard error)
    from ``Y_stderr`` when the file has one, and its closed form ``Y_closed``
    as a line when it has one, with a panel of z-scores
    ``(Y - Y_closed)/Y_stderr`` under it (bands at 1 and 2).  Without a closed
    form the points are joined by lines.  One colour per value of ``hue``.
    Every other swept parameter must be fixed by ``where``
    (``["e=0.8", ...]``), so that no two points share an x.  Rows with an
    error (no solution) are counted in the title and marked on the x axis.

    Parameters
    ----------
    log : callable, optional
        Called with one line per note (what each ``where`` filter matched, the
        points without a solution); the CLI prints them on stderr.

    Returns
    -------
    str
        The figure path.

    Raises
    ------
    InputError
        ``out`` cannot be written (checked before any work), a column is
        missing, a filter matches nothing, or no row is without an error.
    """
    if out is None:
        out = str(path).rsplit(".", 1)[0] + ".png"
    check_figure_path("--out", out)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    definition, rows, cols, flt, groups, failed, notes = _plot_rows(path, x, ys, hue, where)
    if log is not None:
        for n in notes:
            log(n)

    has_se = {y: y + "_stderr" in cols and any(
        isinstance(_num(r[y + "_stderr"]), float) and math.isfinite(_num(r[y + "_stderr"]))
        and _num(r[y + "_stderr"]) > 0 for rs in groups.values() for r in rs) for y in ys}
    has_closed = {y: y + "_closed" in cols for y in ys}
    panels = []                                   # (kind, y)
    for y in ys:
        panels.append(("main", y))
        if has_se[y] and has_closed[y]:
            panels.append(("z", y))
    ratios = [3.0 if k == "main" else 1.3 for k, _ in panels]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, squeeze=False,
                             figsize=(6.8, 1.3 + sum(ratios)), gridspec_kw={"height_ratios": ratios})
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    order = sorted(groups.items(), key=lambda kv: (str(type(kv[0])), kv[0]))
    xs_all = []
    for ax, (kind, y) in zip(axes[:, 0], panels):
        xs_all += _draw_panel(ax, kind, y, x, hue, order, colors, has_se, has_closed, groups, failed,
                              definition)
    xa = axes[-1, 0]
    xa.set_xlabel(label(x))
    fx = [v for v in xs_all if isinstance(v, float) and math.isfinite(v)]
    if fx and min(fx) > 0 and max(fx) / min(fx) >= 100:
        xa.set_xscale("log")
    if title is None:
        title = _title(definition, flt, x, ys, hue, failed, notes)
    fig.suptitle(title, fontsize=8.5)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def _plot_rows(path, x, ys, hue, where):
    """The rows to draw: ``(definition, rows, columns, filters, groups by hue,
    failed rows, notes)``; InputError for a missing column, a sweep that
    varies an input neither x, hue nor fixed, or no row without an error."""
    definition, rows = read_rows(path)
    if not rows:
        raise InputError(f"{path} has no rows yet")
    cols = list(rows[0])
    for c in [x, *ys] + ([hue] if hue else []):
        if c not in cols:
            raise InputError(f"{c!r} is not a column of {path}; columns: {', '.join(cols)}")
    flt = _parse_where(where)
    rows, notes = select_rows(path, rows, where)
    swept = [n for n, _ in definition.get("axes", [])]
    swept_cols = [n if n in cols else f"{n}_input" for n in swept]
    others = [c for c in swept_cols if c not in (x, hue) and c not in flt
              and len({str(r[c]) for r in rows}) > 1]
    if others:
        raise InputError(f"the sweep also varies {', '.join(others)}: use one as --hue or fix it "
                         f"with --where NAME=VALUE")
    failed = [r for r in rows if r.get("error")]
    groups: dict = {}
    for r in rows:
        if not r.get("error"):
            groups.setdefault(_num(r[hue]) if hue else None, []).append(r)
    if not groups:
        first = failed[0]
        raise InputError(f"{path}: every one of the {len(rows)} rows "
                         f"{'matching --where ' if flt else ''}has an error (no solution), e.g. "
                         f"point {first['point']}: {first['error']}")
    for c in ys:
        # a text output column (error, warnings, the method) would draw an empty panel
        vals = [_num(r[c]) for rs in groups.values() for r in rs]
        text = [v for v in vals if isinstance(v, str)]
        if text or all(math.isnan(v) for v in vals):
            raise InputError(f"column {c!r} of {path} is not numeric in the rows drawn"
                             + (f" (e.g. {text[0]!r})" if text else " (every value empty)")
                             + ": choose a numeric column to plot")
    if failed:
        where_bad = ", ".join(f"{_short_plain(x)} = {_fmt(r[x])}"
                              + (f" ({_short_plain(hue)} = {_fmt(r[hue])})" if hue else "")
                              for r in failed[:6]) + (", ..." if len(failed) > 6 else "")
        notes.append(f"no solution at {len(failed)} of {len(rows)} points: {where_bad}")
    return definition, rows, cols, flt, groups, failed, notes



def _closed_on_fine_grid(definition, rs, x, y, n: int = 161):
    """``(x values, closed form of y)`` on ``n`` points spanning a hue group's x range, for a
    sweep of homogeneous states (kind ``state``) over a numeric input: the group's first
    point with x replaced, through the sweep's own runner and the closed forms (40)-(42).
    None when the sweep is of another kind, or its state cannot be rebuilt that way."""
    if not definition or definition.get("kind") != "state":
        return None
    from ..results import OUTPUT_NAMES
    from ..theory.closed_forms import closed_form
    from .grid import Sweep
    from .runners import get
    if y not in OUTPUT_NAMES:
        return None
    try:
        sw = Sweep(definition["kind"], definition["base"], definition["axes"], definition.get("seed", 0))
        params = sw.point(int(rs[0]["point"])).params
        xs = [_num(r[x]) for r in rs]
        lo, hi = min(xs), max(xs)
        if not (isinstance(lo, float) and isinstance(hi, float) and hi > lo) or x not in params:
            return None
        grid = np.geomspace(lo, hi, n) if lo > 0 and hi / lo >= 100 else np.linspace(lo, hi, n)
        runner, k = get("state"), OUTPUT_NAMES.index(y)
        vals = [float(closed_form(runner.build({**params, x: float(v)}).state()).flat()[k])
                for v in grid]
    except Exception:                     # a state the sweep's inputs do not rebuild: no curve
        return None
    # the curve must pass through the stored closed forms, or it is not theirs
    stored = [_num(r[y + "_closed"]) for r in rs]
    at = np.interp(xs, grid, vals)
    if not np.allclose(at, stored, rtol=1e-3, atol=1e-12 * max(1.0, np.max(np.abs(stored)))):
        return None
    return grid, vals


def _draw_panel(ax, kind, y, x, hue, order, colors, has_se, has_closed, groups, failed, definition=None) -> list:
    """One panel: the values of ``y`` (``kind`` "main") or their z-scores ("z")
    against ``x``, one colour per hue group; returns the x values drawn."""
    xs_all = []
    zmax, zn = 0.0, 0
    for k, (h, rs) in enumerate(order):
        rs = sorted(rs, key=lambda r: _num(r[x]))
        xs = [_num(r[x]) for r in rs]
        xs_all += xs
        vs = [_num(r[y]) for r in rs]
        se = [_num(r[y + "_stderr"]) for r in rs] if has_se[y] else None
        c = colors[k % len(colors)]
        tag = f"{_short(hue)} = {_fmt(h)}" if hue else None
        if kind == "z":
            z = z_scores(vs, [_num(r[y + "_closed"]) for r in rs], se)
            ax.plot(xs, z, "o-", ms=3.5, lw=0.8, color=c, zorder=3)
            fz = [abs(t) for t in z if math.isfinite(t)]
            zmax, zn = max([zmax, *fz]), zn + len(fz)
            continue
        if has_closed[y]:
            # the closed form is a curve: drawn on a fine grid where the sweep's state can be
            # rebuilt, else through the sweep's own points
            fine = _closed_on_fine_grid(definition, rs, x, y)
            cx, cy = fine if fine is not None else (xs, [_num(r[y + "_closed"]) for r in rs])
            ax.plot(cx, cy, "-", color=c, lw=1.2, zorder=2,
                    label=(f"{tag}: closed form (40)-(42)" if tag else "closed form (40)-(42)"))
        # bars drawn above small open markers, with caps, so that an SE
        # larger than the marker is seen; points joined when there is no
        # closed-form line to guide the eye
        ax.errorbar(xs, vs, yerr=se if has_se[y] else None, fmt="o" if has_closed[y] else "o-",
                    ms=3.5, mfc="white", mew=1.0, lw=0.8, elinewidth=1.2, capsize=3.5,
                    barsabove=True, color=c, zorder=3,
                    label=(f"{tag}: MC ± 1 SE" if tag else "MC ± 1 SE") if has_se[y] else (
                        tag or "solution"))
    if kind == "z":
        ax.axhspan(-2, 2, color="0.92", zorder=0)
        ax.axhspan(-1, 1, color="0.84", zorder=0)
        ax.axhline(0, color="0.3", lw=0.8, zorder=1)
        lim = max(3.0, 1.15 * zmax)
        ax.set_ylim(-lim, lim)
        ax.set_ylabel("z = (MC − closed)/SE", fontsize=8)
        ax.text(0.01, 0.95, f"{_short(y)}: max |z| = {zmax:.2g} over {zn} points "
                f"(shaded: |z| < 1, < 2)", transform=ax.transAxes, fontsize=7, va="top")
    else:
        ax.set_ylabel(label(y))
        if has_se[y]:
            # say so when every bar hides inside its marker (a legend
            # entry, which never covers a point), rather than leave the
            # reader wondering whether there are any
            pairs = [(_num(r[y]), _num(r[y + "_stderr"])) for rs in groups.values() for r in rs]
            pairs = [(v, e) for v, e in pairs if isinstance(v, float) and isinstance(e, float)
                     and math.isfinite(v) and math.isfinite(e)]
            lo, hi = ax.get_ylim()
            if pairs and max(e for _, e in pairs) < 0.01 * (hi - lo):
                rel = max((e / abs(v) for v, e in pairs if v != 0), default=math.nan)
                ax.plot([], [], " ", label=f"bars smaller than markers: SE/|value| ≤ {100 * rel:.2g} %")
        ax.legend(fontsize=7, ncol=2 if len(order) > 2 else 1)
    if failed:
        fx = [_num(r[x]) for r in failed]
        ax.plot(fx, [0.03] * len(fx), "x", color="tab:red", ms=7, mew=1.6, clip_on=False,
                transform=ax.get_xaxis_transform(), zorder=4,
                label=f"no solution ({len(failed)})" if kind == "main" else None)
        if kind == "main":
            ax.legend(fontsize=7, ncol=2 if len(order) > 2 else 1)
    ax.grid(alpha=0.3)
    return xs_all


def _title(definition, flt, x, ys, hue, failed, notes) -> str:
    """The figure's default title: what is drawn, the fixed inputs, the units."""
    base = definition.get("base", {})
    reduced = base.get("sigma", 1.0) in (1.0, None) and base.get("mass", 1.0) in (1.0, None)
    what = ", ".join(_short_plain(y) for y in ys)
    head = (f"granmc sweep ({definition.get('kind')}): {what} against {_short_plain(x)}"
            + (f", one colour per {_short_plain(hue)}" if hue else ""))
    fixed = _fixed_inputs(definition, flt, x, hue)
    items = ([f"fixed: {fixed[0]}", *fixed[1:]] if fixed else []) + (
        ["reduced units m = σ = 1"] if reduced else [])
    lines = [head] + _wrap_items(items, 95)
    if failed:
        lines.append(notes[-1])
    return "\n".join(lines)


def _wrap_items(items, width: int) -> list[str]:
    """Lines of ``", "``-joined items, broken between items only."""
    lines, cur = [], ""
    for it in items:
        nxt = f"{cur}, {it}" if cur else it
        if cur and len(nxt) > width:
            lines.append(cur + ",")
            cur = it
        else:
            cur = nxt
    return lines + ([cur] if cur else [])


def _short_plain(name: str) -> str:
    """A column's symbol in plain text (for titles and notes)."""
    return _TITLE_SYMBOL.get(name, name)
