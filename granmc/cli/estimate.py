"""``granmc estimate``: an MC estimate of P, q, gamma next to the closed forms."""
from __future__ import annotations

import numpy as np

from .common import (UsageError, add_strict, call_collecting, emit_json, finish, parse_matrix,
                     parse_vector)
from ..integrals.estimator import SAMPLER_CHOICES, estimate
from ..theory.f2 import F2_KINDS
from ..theory.g0 import DEFAULT_G0, G0_MODELS
from ..theory.state import FlowState


def register(sub) -> None:
    p = sub.add_parser("estimate", help="Monte Carlo collision integrals vs closed forms (40)-(42)",
                       description="Estimate the collisional pressure tensor P (28), energy flux q (30) "
                                   "and dissipation gamma (32) by Monte Carlo, next to the closed forms "
                                   "(40)-(42). Reduced units m = sigma = 1 unless --sigma/--mass.")
    p.add_argument("--nu", type=float, default=0.3,
                   help="solid fraction, in (0, nu_max of the g0 model) [0.3]")
    p.add_argument("--e", type=float, default=0.8, help="coefficient of restitution, in [0, 1] [0.8]")
    p.add_argument("--alpha", type=float, default=1.0, help="anisotropy of g, eq (36), >= 0 [1]")
    p.add_argument("--T", type=float, default=1.0, help="fluctuation energy T > 0 [1]")
    p.add_argument("--grad-u", default=None,
                   help="velocity gradient L[i][j] = du_i/dx_j, rows separated by ';' "
                        "(e.g. '0,0,0.2;0,0,0;0,0,0')")
    p.add_argument("--shear", type=float, default=None, help="simple shear rate G: L[0][2] = G")
    p.add_argument("--grad-T", default="0,0,0", help="temperature gradient 'x,y,z' [0,0,0]")
    p.add_argument("--grad-nu", default="0,0,0",
                   help="solid-fraction gradient; needs --f2 exact (it drops out of (38)) [0,0,0]")
    p.add_argument("--sigma", type=float, default=1.0, help="particle diameter [1]")
    p.add_argument("--mass", type=float, default=1.0, help="particle mass [1]")
    p.add_argument("--g0", default=DEFAULT_G0, choices=tuple(G0_MODELS),
                   help=f"radial distribution at contact [{DEFAULT_G0}]")
    p.add_argument("--nu-max", type=float, default=None,
                   help="divergence of --g0 lun-savage [0.64]; bad input for the other models")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--samples", type=float, default=None, help="fixed number of samples")
    g.add_argument("--rtol", type=float, default=None,
                   help="target relative standard error of every component not zero by symmetry")
    g.add_argument("--time-budget", type=float, default=None, help="sample for about this many seconds")
    p.add_argument("--max-samples", type=float, default=2e9, help="cap for --rtol/--time-budget [2e9]")
    p.add_argument("--sampler", default="auto", choices=SAMPLER_CHOICES,
                   help="sampler [auto: the fastest to the accuracy asked, docs/performance.md]")
    p.add_argument("--outputs", default=None,
                   help="compute only these outputs, e.g. 'P_xz,gamma' (P, q: all components) [all]")
    p.add_argument("--f2", default="linear", choices=F2_KINDS, help="pair distribution (38) or (37)")
    p.add_argument("--seed", type=int, default=0, help="random seed >= 0 [0]")
    p.add_argument("--threads", type=int, default=None, help="numba threads [all]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_strict(p)
    p.set_defaults(func=run)


def state_from_args(a) -> FlowState:
    if a.grad_u is not None and a.shear is not None:
        raise UsageError("give either --grad-u or --shear, not both")
    if a.grad_u is not None:
        L = parse_matrix("--grad-u", a.grad_u)
    else:
        L = np.zeros((3, 3))
        if a.shear is not None:
            L[0, 2] = a.shear
    grad_nu = parse_vector("--grad-nu", a.grad_nu)
    if a.f2 == "linear" and any(x != 0.0 for x in grad_nu):
        raise UsageError("--grad-nu has no effect with --f2 linear (the density gradient drops "
                         "out of (38)); use --f2 exact or omit --grad-nu")
    return FlowState(nu=a.nu, e=a.e, alpha=a.alpha, T=a.T, grad_u=L,
                     grad_T=parse_vector("--grad-T", a.grad_T), grad_nu=grad_nu,
                     sigma=a.sigma, m=a.mass, g0=a.g0, nu_max=a.nu_max)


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
