"""granmc: Monte Carlo collision integrals and shear-flow solutions for the
kinetic theory of Jenkins & Savage (1983).

Reduced units m = sigma = 1 unless given; see :mod:`granmc.params`.

Data flow: :class:`FlowState` -> :func:`granmc.f2.pair_model` -> the sampler
kernels (:mod:`granmc.samplers`, :mod:`granmc.qmc`) -> :func:`estimate` (with the
closed forms (40)-(42) of :mod:`granmc.closed_forms` for comparison) -> closure
objects (:mod:`granmc.closures`) -> the shear solver (:mod:`granmc.shear`).
"""
from .params import FlowState
from .radial import g0
from .closed_forms import closed_form, transport_coefficients, kappa, ClosedForm, TransportCoefficients
from .estimator import estimate, Estimate, NegativeWeightWarning, SAMPLERS
from .quadrature import reference

__version__ = "0.1.0"
__all__ = ["FlowState", "g0", "closed_form", "transport_coefficients", "kappa", "ClosedForm",
           "TransportCoefficients", "estimate", "Estimate", "NegativeWeightWarning", "SAMPLERS",
           "reference", "__version__"]
