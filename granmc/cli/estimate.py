"""``granmc estimate``: an MC estimate of P, q, gamma next to the closed forms."""
from __future__ import annotations

from .args import add_inputs, problem_from_args
from .common import add_json, add_strict, emit

__all__ = ["register", "run"]


def register(sub) -> None:
    from ..integrals.problem import STATE_SPEC
    p = sub.add_parser("estimate", help="Monte Carlo collision integrals vs closed forms (40)-(42)",
                       description="Estimate the collisional pressure tensor P (28), energy flux q (30) "
                                   "and dissipation gamma (32) by Monte Carlo, next to the closed forms "
                                   "(40)-(42). Reduced units m = sigma = 1 unless --sigma/--mass. "
                                   "The inputs are those of a kind = \"state\" scene.")
    add_inputs(p, STATE_SPEC)
    add_json(p)
    add_strict(p)
    p.set_defaults(func=run)


def run(a) -> int:
    from ..integrals.problem import StateProblem
    # progress on stderr, only on a terminal and only for a run of more than a few seconds
    return emit(problem_from_args(a, StateProblem).run(progress=True), a)
