"""Plots of shear-flow solutions (matplotlib, optional dependency).

Units are the package's reduced units (:mod:`granmc.theory.state`): particle
mass ``m = 1`` and diameter ``sigma = 1``, and the time unit ``tau`` in which
the inputs (U, N, Q, G) are given.  So z is in sigma, u in sigma/tau, T (the
specific fluctuation energy, ``3T = <C^2>``) in sigma^2/tau^2; nu has no unit.
"""
from __future__ import annotations

import math

import numpy as np

from ..paths import check_figure_path
from ..theory.inputs import DENSEST_PACKING

__all__ = ["plot_profiles", "RCP", "PROFILE_LABELS", "profile_title", "show_or_save"]

#: random close packing of monodisperse spheres
RCP = 0.64
#: axis labels of the profile panels (symbol, words, reduced unit)
PROFILE_LABELS = {
    "z": r"height $z$ [$\sigma$]",
    "u": r"velocity $u_x$ [$\sigma\,\tau^{-1}$]",
    "T": r"fluctuation energy $T$ [$\sigma^2\tau^{-2}$]",
    "nu": r"solid fraction $\nu$",
}
#: how close (in nu) a profile must come to a packing limit for it to be drawn
_NEAR = 0.15

_CLOSURE_WORDS = {
    "closed": "Jenkins & Savage (1983) closed forms",
    "lun": "Lun et al. (1984)",
    "lun-mfix": "Lun et al. (1984), MFIX variant",
    "lun-collisional": "Lun et al. (1984), collisional part",
    "mc": "Monte Carlo collision integrals",
    "garzo-dufty": "Garzó & Dufty (1999)",
}


def _g(v) -> str:
    return f"{v:.4g}" if isinstance(v, (int, float, np.floating)) else str(v)


def profile_title(res) -> str:
    """Two lines naming the problem, the closure, e and the inputs, then the result."""
    inp = res.inputs or {}
    e, alpha = inp.get("e"), inp.get("alpha")
    words = _CLOSURE_WORDS.get(res.closure, res.closure)
    head = (f"{'Couette flow with gravity' if res.gravity else 'Couette flow'}, closure {res.closure!r}"
            f" ({words}), g0 {res.g0}")
    parts = []
    if e is not None:
        parts.append(f"e = {_g(e)}")
    if alpha is not None:
        parts.append(f"α = {_g(alpha)}")
    for k, sym in (("L", "L"), ("U", "U"), ("Q", "Q"), ("Q_bottom", "Q_bottom"), ("Q_top", "Q_top"),
                   ("N", "N")):
        if inp.get(k) is not None:
            parts.append(f"{sym} = {_g(inp[k])}")
    if res.gravity:
        parts.append(f"G = {_g(res.gravity)} ({res.density} density)")
        if res.rho_bar is not None:
            parts.append(f"ρ̄ = {_g(res.rho_bar)}")
    out = f"S/N = {res.S_over_N:.5g}"
    if res.stderr.get("S_over_N"):
        out += f" ± {res.stderr['S_over_N']:.2g}"
    if res.lam is not None:
        out += f", λ (61) = {res.lam:.4g}"
    return f"{head}\n{', '.join(parts)}  →  {out}   (reduced units m = σ = 1)"


def plot_profiles(res, path: str, title: str | None = None, *, flag: str = "--plot") -> str:
    """Draw the u, T and nu profiles of a :class:`~granmc.flow.couette_plates.CouetteResult` into ``path``.

    Each panel is labelled with its symbol, its meaning and its reduced unit;
    a propagated Monte Carlo uncertainty is drawn as a +-1 SE band; the nu
    panel marks random close packing (0.64) and the g0 model's ``nu_max``
    wherever the profile comes within 0.15 of them.  Gravity-free and gravity
    results alike.

    Parameters
    ----------
    res : CouetteResult
    path : str
        The PNG to write; its folder must exist (checked first).
    title : str, optional
        Replaces :func:`profile_title`.
    flag : str
        The flag or key that gave ``path``, named in the error message.

    Returns
    -------
    str
        ``path``.

    Raises
    ------
    InputError
        ``path`` cannot be written (its folder is missing, ...).
    """
    check_figure_path(flag, path)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(11, 4.6), sharey=True)
    se = res.stderr or {}
    for a, key in zip(ax, ("u", "T", "nu")):
        v = np.asarray(getattr(res, key), dtype=float)
        a.plot(v, res.z, lw=1.8, color="tab:blue", label="solution")
        s = se.get(key)
        if s is not None and np.ndim(s) == 1 and len(s) == len(v):
            a.fill_betweenx(res.z, v - s, v + s, color="tab:blue", alpha=0.25, lw=0,
                            label="± 1 SE (MC closure)")
        a.set_xlabel(PROFILE_LABELS[key])
        a.grid(alpha=0.3)
    ax[0].set_ylabel(PROFILE_LABELS["z"])
    numax = float(np.max(res.nu))
    g0max = (res.inputs or {}).get("nu_max")
    marks = []
    if numax >= RCP - _NEAR:
        same = g0max is not None and abs(g0max - RCP) < 1e-9
        marks.append((RCP, "random close packing ν = 0.64" + (f" = ν_max of g0 {res.g0}" if same else ""),
                      "tab:red", "--"))
    if g0max is not None and g0max > DENSEST_PACKING:
        # a g0 finite past the densest packing (Carnahan-Starling): that packing is the limit
        if numax >= DENSEST_PACKING - _NEAR:
            marks.append((DENSEST_PACKING, f"densest packing of spheres ν = {DENSEST_PACKING:.4f}",
                          "k", ":"))
    elif g0max is not None and abs(g0max - RCP) >= 1e-9 and numax >= g0max - _NEAR and math.isfinite(g0max):
        marks.append((g0max, f"g0 {res.g0} diverges: ν_max = {g0max:g}", "k", ":"))
    for x, lab, c, ls in marks:
        ax[2].axvline(x, color=c, ls=ls, lw=1.3, label=lab)
    if marks:
        lo, hi = ax[2].get_xlim()
        ax[2].set_xlim(lo, max(hi, max(x for x, *_ in marks) + 0.02))
    if numax > RCP:
        ax[2].axvspan(RCP, ax[2].get_xlim()[1], color="tab:red", alpha=0.08, lw=0,
                      label="denser than random close packing")
    # one legend for the figure, under the panels, so that it hides no profile
    handles, labels = {}, []
    for a in ax:
        for h, lab in zip(*a.get_legend_handles_labels()):
            if lab not in handles:
                handles[lab] = h
                labels.append(lab)
    fig.legend([handles[k] for k in labels], labels, loc="lower center", ncol=min(len(labels), 4),
               fontsize=8, frameon=False)
    fig.suptitle(title or profile_title(res), fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


#: matplotlib backends that draw into files only: no window to open
_FILE_BACKENDS = ("agg", "pdf", "ps", "svg", "cairo", "template", "pgf")


def show_or_save(fig, path: str) -> str | None:
    """Show ``fig`` in a window, or save it to ``path`` where matplotlib has no window
    to open (a headless machine, ``MPLBACKEND=Agg``); the gallery's build, which collects
    figures by itself, gets neither.  Returns the path written, or None."""
    import sys
    if "sphinx_gallery" in sys.modules:
        return None
    import matplotlib.pyplot as plt
    if plt.get_backend().lower() in _FILE_BACKENDS:
        check_figure_path("path", path)
        fig.savefig(path, dpi=110)
        print(f"wrote {path}")
        return path
    plt.show()
    return None
