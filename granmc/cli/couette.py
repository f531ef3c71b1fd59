"""``granmc couette``: plane Couette flow (section 7) from the command line."""
from __future__ import annotations

from .args import add_inputs, problem_from_args
from .common import add_json, add_strict, emit

__all__ = ["register", "run"]


def register(sub) -> None:
    from ..flow.couette import COUETTE_SPEC
    p = sub.add_parser(
        "couette", help="plane Couette flow between parallel plates (section 7)",
        description="Finite-difference solution of plane shear flow, with or without gravity. "
                    "Reduced units: m = sigma = 1, rho_p = 6/pi. The inputs are those of a "
                    "kind = \"couette\" scene. Exit status: 0 ok, 2 bad input, 3 no solution / not "
                    "converged, 4 --strict with warnings, 5 no stable steady state (listed on stderr).")
    add_inputs(p, COUETTE_SPEC)
    add_json(p)
    add_strict(p)
    p.set_defaults(func=run)


def run(a) -> int:
    from ..flow.couette import CouetteProblem
    return emit(problem_from_args(a, CouetteProblem).run(), a)
