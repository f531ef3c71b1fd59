"""``granmc plot``: a sweep file drawn against a swept parameter."""
from __future__ import annotations

import os
import sys

from .common import UsageError

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("plot", help="plot a sweep file (estimates with error bars, closed form as a line)",
                       description="Draw outputs of a granmc sweep file against a swept parameter: "
                                   "estimates with error bars, the closed form as a line, one line "
                                   "per --hue value.")
    p.add_argument("sweep", metavar="SWEEP.csv", help="a granmc sweep file (CSV or Parquet)")
    p.add_argument("--x", required=True, metavar="PARAM", help="swept parameter on the x axis")
    p.add_argument("--y", required=True, action="append", metavar="OUTPUT",
                   help="output column (repeat for more panels), e.g. P_xz, gamma, S_over_N")
    p.add_argument("--hue", default=None, metavar="PARAM", help="one line per value of this parameter")
    p.add_argument("--where", action="append", default=None, metavar="NAME=VALUE",
                   help="keep only rows with this value (fixes another swept parameter)")
    p.add_argument("--out", default=None, metavar="FIG.png", help="figure file [SWEEP.png]")
    p.set_defaults(func=run)


def run(a) -> int:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise UsageError('granmc plot needs matplotlib: pip install ".[plot]"') from None
    from ..sweeps.plotting import plot_sweep
    if not os.path.isfile(a.sweep):
        raise UsageError(f"sweep file {a.sweep!r} not found")
    out = plot_sweep(a.sweep, a.x, a.y, hue=a.hue, where=a.where, out=a.out,
                     log=lambda line: print(f"granmc: plot: {line}", file=sys.stderr))
    print(out)
    return 0
