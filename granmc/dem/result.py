"""The DEM homogeneous-shear case, its runner and its result."""
from __future__ import annotations

# The case, the analysis and the run are modules of their own
# (granmc.dem.case, granmc.dem.analysis, granmc.dem.run); these names stay
# importable from here for one release.
from .analysis import _COMP, DemShearResult, analyse, combine_replicas  # noqa: F401
from .case import (DEFAULT_STIFFNESS, LUN_CLOSURES, SOFT_CONTACT_LIMIT, V_REF_FACTOR,  # noqa: F401
                   DemShear, closure_set)
from .run import run_dem_shear  # noqa: F401

__all__ = ["DemShear", "DemShearResult", "run_dem_shear", "SOFT_CONTACT_LIMIT",
           "DEFAULT_STIFFNESS", "closure_set", "analyse", "combine_replicas", "LUN_CLOSURES"]
