"""Is the soft-sphere DEM a hard-sphere reference?  Rerun a case stiffer and
larger and compare (measured in docs/dem.md)."""
from __future__ import annotations

import dataclasses
import math

from .case import DemShear
from .run import run_dem_shear

__all__ = ["hard_sphere_check"]

OBSERVABLES = ("T", "S_over_N", "pressure")


def _diff(a, b, name):
    va, sa = getattr(a, name), getattr(a, name + "_stderr")
    vb, sb = getattr(b, name), getattr(b, name + "_stderr")
    se = math.hypot(sa, sb)
    return dict(base=va, base_stderr=sa, other=vb, other_stderr=sb, rel_diff=(vb - va) / va,
                z=(vb - va) / se if se > 0 else math.nan)


def hard_sphere_check(case: DemShear, *, stiffness_factor: float = 5.0, size_factor: int = 2,
                      z_limit: float = 3.0, progress=None) -> dict:
    """Run ``case``, the same with stiffness x ``stiffness_factor`` and with
    ``size_factor`` times the particles; compare T, S/N and the pressure.

    Returns ``{"base": result, "stiff": result, "large": result,
    "stiffness": {obs: diff}, "size": {obs: diff}, "agree": bool}`` where each
    diff has ``rel_diff`` and ``z`` = difference / combined SE; ``agree`` is
    True when every |z| <= z_limit.  Different seeds are used, so the three
    runs are independent.
    """
    k = case.contact().stiffness
    stiff = dataclasses.replace(case, stiffness=k * stiffness_factor, max_overlap=None, seed=case.seed + 1)
    large = dataclasses.replace(case, particles=case.particles * size_factor, stiffness=k,
                                max_overlap=None, seed=case.seed + 2)
    runs = {name: run_dem_shear(c, progress) for name, c in (("base", case), ("stiff", stiff), ("large", large))}
    out = dict(runs)
    out["stiffness"] = {o: _diff(runs["base"], runs["stiff"], o) for o in OBSERVABLES}
    out["size"] = {o: _diff(runs["base"], runs["large"], o) for o in OBSERVABLES}
    out["agree"] = all(abs(d["z"]) <= z_limit for blk in ("stiffness", "size") for d in out[blk].values())
    return out
