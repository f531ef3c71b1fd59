"""``granmc coefficients``: the transport coefficients of a closure at one state."""
from __future__ import annotations

from .args import add_inputs, problem_from_args
from .common import add_json, add_strict, emit

__all__ = ["register", "run"]


def register(subparsers) -> None:
    from ..flow.couette import COEFFICIENTS_SPEC
    p = subparsers.add_parser(
        "coefficients", help="transport coefficients of a closure at (nu, e, T)",
        description="Pressure, shear viscosity, conductivity, dissipation (at tr D = 0) and, "
                    "where the closure defines them, second_viscosity (lambda, the coefficient "
                    "of (tr D) I in the stress -P; for JS83 the coefficient in eq 42) and "
                    "bulk_viscosity (zeta = lambda + 2 mu/3, the isotropic stress per unit "
                    "tr D); for garzo-dufty also density_conductivity (mu_n of the heat flux "
                    "q = -kappa grad T - mu_n grad n) and dilatational_cooling (the cooling "
                    "rate's sink per unit tr D). Values are in the units of --sigma and --mass: the particle "
                    "density is rho_p = m/(pi sigma^3/6) and T is a squared speed.")
    add_inputs(p, COEFFICIENTS_SPEC)
    add_json(p)
    add_strict(p)
    p.set_defaults(func=run)


def run(args) -> int:
    from ..flow.couette import CoefficientsProblem
    return emit(problem_from_args(args, CoefficientsProblem).run(), args)
