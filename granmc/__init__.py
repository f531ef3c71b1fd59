"""granmc: Monte Carlo collision integrals and shear-flow solutions for the
kinetic theory of Jenkins & Savage (1983).

Reduced units m = sigma = 1 unless given; see :mod:`granmc.theory.state`.

Layers (each imports only the ones before it):

* base: :mod:`granmc._version`, :mod:`granmc.errors`, :mod:`granmc.results`, :mod:`granmc._numba`,
  :mod:`granmc.names`, the input specification :mod:`granmc.spec` and the typed
  problems :mod:`granmc.problem`;
* :mod:`granmc.theory`: :class:`FlowState` -> g0 -> collision rule -> f2 ->
  closed forms (40)-(42);
* :mod:`granmc.integrals`: rng -> samplers / RQMC -> :func:`estimate`, and the
  quadrature :func:`reference`;
* :mod:`granmc.flow`: closure objects, wall models -> the shear solvers, their
  steady states and stability;
* :mod:`granmc.dem`: LAMMPS cross-checks (homogeneous shear, the shear cell);
* :mod:`granmc.scenes`: scene files (each kind is a problem's spec);
* :mod:`granmc.sweeps`: parameter sweeps;
* :mod:`granmc.cli`: the command line.

``tests/test_layers.py`` checks every import; this file is the one exception.
"""
from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

# Lazy public names (PEP 562): ``import granmc`` loads none of numba, scipy or
# the kernels; a name is imported from its module the first time it is used,
# then cached in this module's namespace: the command line starts fast.
_LAZY = {
    "__version__": "._version",
    **dict.fromkeys(("ConvergenceError", "ConvergenceWarning", "GranmcWarning",
                     "IgnoredInputWarning", "InputError", "NegativeWeightWarning",
                     "ValidityWarning", "WarningRecord"), ".errors"),
    "OUTPUT_NAMES": ".results",
    "FlowState": ".theory.state",
    **dict.fromkeys(("g0", "get_g0", "G0Model", "CarnahanStarling", "LunSavage", "Torquato",
                     "MaAhmadi", "DENSEST_PACKING"), ".theory.g0"),
    **dict.fromkeys(("closed_form", "transport_coefficients", "kappa", "ClosedForm",
                     "TransportCoefficients"), ".theory.closed_forms"),
    **dict.fromkeys(("estimate", "Estimate", "SAMPLERS"), ".integrals.estimator"),
    **dict.fromkeys(("reference", "QuadratureResult"), ".integrals.quadrature"),
    **dict.fromkeys(("CLOSURE_NAMES", "ClosedFormClosure", "make_closure"), ".flow.closures"),
    **dict.fromkeys(("LunClosure", "LunCollisionalClosure"), ".flow.lun"),
    "MCClosure": ".flow.mc_closure",
    "GarzoDuftyClosure": ".flow.garzo_dufty",
    **dict.fromkeys(("gaussian_uniform_shear", "grad_uniform_shear"), ".flow.uniform_shear"),
    "CouetteResult": ".flow.solution",
    **dict.fromkeys(("solve_couette", "solve_couette_gravity"), ".flow.couette_plates"),
    **dict.fromkeys(("Input", "Spec"), ".spec"),
    "Run": ".results",
    "StateProblem": ".integrals.problem",
    **dict.fromkeys(("CouetteProblem", "CoefficientsProblem"), ".flow.couette"),
    **dict.fromkeys(("make_wall", "SpecifiedWall", "JohnsonJacksonWall", "WallModel",
                     "WallResponse"), ".flow.walls"),
    "BumpyWall": ".flow.bumpy",
    "solve_couette_walls": ".flow.couette_walls",
    "find_steady_states": ".flow.couette_plates",
    **dict.fromkeys(("linear_stability", "Stability"), ".flow.stability"),
    **dict.fromkeys(("integrate_couette", "Transient", "along_mode", "uniform_start"), ".flow.transient"),
    **dict.fromkeys(("DsmcCase", "DsmcResult", "run_dsmc"), ".dsmc"),
    **dict.fromkeys(("DemShear", "DemShearResult", "run_dem_shear", "DemCouette",
                     "DemCouetteResult", "run_dem_couette", "DemUnavailable"), ".dem"),
    "collision_integrals": ".integrals.any_f1",
}

if TYPE_CHECKING:  # for type checkers and IDEs only; never executed
    from ._version import __version__
    from .errors import (ConvergenceError, ConvergenceWarning, GranmcWarning, IgnoredInputWarning,
                         InputError, NegativeWeightWarning, ValidityWarning, WarningRecord)
    from .results import OUTPUT_NAMES
    from .theory.state import FlowState
    from .theory.g0 import (g0, get_g0, G0Model, CarnahanStarling, LunSavage, Torquato, MaAhmadi,
                            DENSEST_PACKING)
    from .theory.closed_forms import (closed_form, transport_coefficients, kappa, ClosedForm,
                                      TransportCoefficients)
    from .integrals.estimator import estimate, Estimate, SAMPLERS
    from .integrals.quadrature import reference, QuadratureResult
    from .flow.closures import CLOSURE_NAMES, ClosedFormClosure, make_closure
    from .flow.lun import LunClosure, LunCollisionalClosure
    from .flow.mc_closure import MCClosure
    from .flow.garzo_dufty import GarzoDuftyClosure
    from .flow.uniform_shear import gaussian_uniform_shear, grad_uniform_shear
    from .flow.solution import CouetteResult
    from .flow.couette_plates import solve_couette, solve_couette_gravity
    from .spec import Input, Spec
    from .results import Run
    from .integrals.problem import StateProblem
    from .flow.couette import CouetteProblem, CoefficientsProblem
    from .flow.walls import make_wall, SpecifiedWall, JohnsonJacksonWall, WallModel, WallResponse
    from .flow.bumpy import BumpyWall
    from .flow.couette_walls import solve_couette_walls
    from .flow.couette_plates import find_steady_states
    from .flow.stability import linear_stability, Stability
    from .flow.transient import integrate_couette, Transient, along_mode, uniform_start
    from .dsmc import DsmcCase, DsmcResult, run_dsmc
    from .dem import (DemShear, DemShearResult, run_dem_shear, DemCouette, DemCouetteResult,
                      run_dem_couette, DemUnavailable)
    from .integrals.any_f1 import collision_integrals


def __getattr__(name: str):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'granmc' has no attribute {name!r}")
    value = getattr(importlib.import_module(mod, __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


__all__ = ["FlowState", "g0", "get_g0", "G0Model", "CarnahanStarling", "LunSavage", "Torquato",
           "MaAhmadi", "DENSEST_PACKING", "closed_form", "transport_coefficients", "kappa", "ClosedForm",
           "TransportCoefficients", "estimate", "Estimate", "SAMPLERS", "reference",
           "QuadratureResult", "ClosedFormClosure", "LunClosure", "LunCollisionalClosure", "MCClosure",
           "GarzoDuftyClosure", "gaussian_uniform_shear", "grad_uniform_shear", "make_closure", "CLOSURE_NAMES",
           "CouetteResult", "solve_couette", "solve_couette_gravity", "ConvergenceError",
           "InputError", "GranmcWarning", "ConvergenceWarning", "NegativeWeightWarning",
           "ValidityWarning", "IgnoredInputWarning", "WarningRecord", "OUTPUT_NAMES",
           "Input", "Spec", "Run", "StateProblem", "CouetteProblem", "CoefficientsProblem",
           "make_wall", "SpecifiedWall", "JohnsonJacksonWall", "BumpyWall", "WallModel", "WallResponse",
           "solve_couette_walls", "find_steady_states", "linear_stability", "Stability",
           "integrate_couette", "Transient", "along_mode", "uniform_start", "DsmcCase", "DsmcResult", "run_dsmc",
           "DemShear", "DemShearResult", "run_dem_shear", "DemCouette", "DemCouetteResult",
           "run_dem_couette", "DemUnavailable",
           "collision_integrals", "__version__"]
