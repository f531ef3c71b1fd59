"""Plots of shear-flow solutions (matplotlib, optional dependency)."""
from __future__ import annotations

__all__ = ["plot_profiles"]


def plot_profiles(res, path: str, title: str | None = None) -> None:
    """Draw the u, T and nu profiles of a :class:`~granmc.flow.shear.ShearResult` into ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(10, 4), sharey=True)
    for a, v, lab in zip(ax, (res.u, res.T, res.nu), ("u", "T", r"$\nu$")):
        a.plot(v, res.z, lw=1.8)
        a.set_xlabel(lab)
        a.grid(alpha=0.3)
    ax[0].set_ylabel("z")
    lam = "" if res.lam is None else f"  lambda={res.lam:.4g}"
    fig.suptitle(title or (f"closure={res.closure} g0={res.g0}  S/N={res.S_over_N:.5g}{lam}"
                           + (f"  G={res.gravity:g} ({res.density})" if res.gravity else "")))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
