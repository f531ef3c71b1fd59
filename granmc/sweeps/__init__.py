"""Parameter sweeps: grids of points run by a registered runner, written
durably and resumably, locally or on a Dask cluster (``granmc sweep``), and
plotted (``granmc plot``).  See docs/sweeps.md."""
from .grid import Point, Sweep, parse_spec, point_seed
from .runners import Runner, register
from .engine import run_sweep, SweepReport

__all__ = ["Point", "Sweep", "parse_spec", "point_seed", "Runner", "register",
           "run_sweep", "SweepReport"]
