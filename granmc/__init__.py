"""granmc: Monte Carlo collision integrals and shear-flow solutions for the
kinetic theory of Jenkins & Savage (1983).

Reduced units m = sigma = 1 unless given; see :mod:`granmc.params`.
"""
from .params import FlowState
from .radial import g0
from .closed_forms import closed_form, transport_coefficients, kappa, ClosedForm, TransportCoefficients

__version__ = "0.1.0"
