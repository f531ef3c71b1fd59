"""granmc: Monte Carlo collision integrals and shear-flow solutions for the
kinetic theory of Jenkins & Savage (1983).

Reduced units m = sigma = 1 unless given; see :mod:`granmc.theory.state`.

Layers (each imports only the ones before it):

* base: :mod:`granmc.errors`, :mod:`granmc.results`, :mod:`granmc._numba`;
* :mod:`granmc.theory`: :class:`FlowState` -> g0 -> collision rule -> f2 ->
  closed forms (40)-(42);
* :mod:`granmc.integrals`: rng -> samplers / RQMC -> :func:`estimate`, and the
  quadrature :func:`reference`;
* :mod:`granmc.flow`: closure objects -> the shear solver;
* :mod:`granmc.cli`: the command line.
"""
from .errors import (ConvergenceError, ConvergenceWarning, GranmcWarning, IgnoredInputWarning,
                     InputError, NegativeWeightWarning, ValidityWarning, WarningRecord)
from .results import OUTPUT_NAMES
from .theory.state import FlowState
from .theory.g0 import g0
from .theory.closed_forms import closed_form, transport_coefficients, kappa, ClosedForm, TransportCoefficients
from .integrals.estimator import estimate, Estimate, SAMPLERS
from .integrals.quadrature import reference, QuadratureResult
from .flow.closures import (CLOSURE_NAMES, ClosedFormClosure, LunClosure, LunCollisionalClosure,
                            MCClosure, make_closure)
from .flow.shear import ShearResult, solve_couette, solve_couette_gravity

__version__ = "0.2.0.dev0"
__all__ = ["FlowState", "g0", "closed_form", "transport_coefficients", "kappa", "ClosedForm",
           "TransportCoefficients", "estimate", "Estimate", "SAMPLERS", "reference",
           "QuadratureResult", "ClosedFormClosure", "LunClosure", "LunCollisionalClosure", "MCClosure",
           "make_closure", "CLOSURE_NAMES",
           "ShearResult", "solve_couette", "solve_couette_gravity", "ConvergenceError",
           "InputError", "GranmcWarning", "ConvergenceWarning", "NegativeWeightWarning",
           "ValidityWarning", "IgnoredInputWarning", "WarningRecord", "OUTPUT_NAMES", "__version__"]
