"""``granmc estimate``: an MC estimate of P, q, gamma next to the closed forms."""
from __future__ import annotations

from .common import call_collecting, emit_json, finish
from ..integrals.estimator import estimate
from ..scenes.commands import add_estimate_parser, state_from_args

__all__ = ["register", "run", "state_from_args"]


def register(sub) -> None:
    # the options are defined in granmc.scenes.commands (the sweeps and scenes need them)
    add_estimate_parser(sub).set_defaults(func=run)


def run(a) -> int:
    st = state_from_args(a)
    r, other = call_collecting(estimate, st, samples=a.samples, rtol=a.rtol,
                               time_budget=a.time_budget, max_samples=a.max_samples, seed=a.seed,
                               threads=a.threads, sampler=a.sampler, f2=a.f2, outputs=a.outputs)
    if a.json:
        emit_json(r.to_dict())
    else:
        print(r.table())
    return finish(r.warnings, a, other)
