"""A progress bar for the DEM engines (shared by the homogeneous shear and the shear cell)."""
from __future__ import annotations

import sys

__all__ = ["progress_bar"]


def progress_bar(desc: str = "dem-shear"):
    """A ``progress(strain_done, strain_total)`` callback drawing a tqdm bar on
    stderr, or ``None`` when stderr is not a terminal (or tqdm is missing)."""
    if not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    state = {}

    def cb(done, total):
        bar = state.get("bar")
        if bar is None:
            bar = state["bar"] = tqdm(total=float(total), desc=desc, unit="strain", file=sys.stderr,
                                      bar_format="{l_bar}{bar}| {n:.1f}/{total:.0f} [{elapsed}<{remaining}]")
        bar.update(min(done, total) - bar.n)
        if done >= total:
            bar.close()
            state.pop("bar")
    return cb
