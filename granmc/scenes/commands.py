"""The ``granmc estimate`` and ``granmc shear`` commands as data: their options,
and what their arguments mean.

The command line (:mod:`granmc.cli`) is the top layer, but the layers below it
need the two commands' interface too: a scene has an *equivalent command*
(:func:`granmc.scenes.schema.state_command`, ``couette_command``) and a sweep
takes exactly the flags of ``estimate``/``shear`` (:mod:`granmc.sweeps.runners`).
So the definitions live here, in the scenes layer, and are imported upward by
the sweeps layer and the CLI; :mod:`granmc.cli.estimate` and
:mod:`granmc.cli.shear` only register them and run/print.  This module
imports the base, theory, integrals and flow layers, nothing above
(``tests/test_layers.py``).

Here are:

* the exit statuses of the commands (``EXIT_*``, documented in :mod:`granmc.cli`);
* :class:`Parser` (argparse with one-line errors) and :class:`UsageError`;
  :func:`parse_vector`, :func:`parse_matrix`; :func:`add_strict` (``--strict``);
* :func:`add_estimate_parser` and :func:`state_from_args` (namespace -> FlowState);
* :func:`add_shear_parser`, :func:`shear_solver_args` (arguments -> solver name and
  keyword arguments) and :func:`shear_closure` (arguments -> closure);
* :func:`command_parser`: a parser of the ``estimate``/``shear`` command lines only,
  which parses a scene's equivalent command exactly as ``granmc`` does.

:mod:`granmc.cli.common` re-exports the generic names.
"""
from __future__ import annotations

import argparse
import math
from collections.abc import Mapping

import numpy as np

from ..errors import InputError
from ..flow.closures import CLOSURE_NAMES, MFIX_ALPHA
from ..integrals.estimator import SAMPLER_CHOICES
from ..theory.f2 import F2_KINDS
from ..theory.g0 import DEFAULT_G0, G0_MODELS
from ..theory.state import FlowState

__all__ = ["EXIT_OK", "EXIT_USAGE", "EXIT_NOT_CONVERGED", "EXIT_STRICT", "EXIT_BUG",
           "EXIT_INTERRUPTED", "UsageError", "Parser", "parse_vector", "parse_matrix",
           "add_strict", "add_estimate_parser", "state_from_args", "add_shear_parser",
           "shear_solver_args", "shear_closure", "command_parser"]

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3
EXIT_STRICT = 4
EXIT_BUG = 70
EXIT_INTERRUPTED = 130


class UsageError(InputError):
    """Bad command-line input: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would print usage + exit 2; keep it one line
        raise UsageError(message)


def parse_vector(name: str, text: str) -> list[float]:
    """``"0,0,0.1"`` -> [0.0, 0.0, 0.1]; exactly 3 finite numbers."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise UsageError(f"{name} must be 3 comma-separated numbers like '0,0,0.1', got {text!r}") from None
    if len(vals) != 3:
        raise UsageError(f"{name} must have 3 components, got {len(vals)} in {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise UsageError(f"{name} must be finite, got {text!r}")
    return vals


def parse_matrix(name: str, text: str) -> list[list[float]]:
    """``"0,0,0.2;0,0,0;0,0,0"`` -> 3x3 rows (L[i][j] = du_i/dx_j)."""
    rows = [r for r in str(text).split(";")]
    if len(rows) != 3:
        raise UsageError(f"{name} must be 3 rows separated by ';' (a 3x3 matrix), got {len(rows)} rows in {text!r}")
    return [parse_vector(f"{name} row {i + 1}", r) for i, r in enumerate(rows)]




def add_strict(parser) -> None:
    """Add ``--strict``: any warning of the result makes the command exit with
    ``EXIT_STRICT`` (4), after the output has been printed."""
    parser.add_argument("--strict", action="store_true",
                        help=f"exit with status {EXIT_STRICT} if the result carries any warning")



def add_estimate_parser(sub) -> Parser:
    """Add the ``estimate`` subparser with all its options to ``sub``; return it."""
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
    return p


def state_from_args(a) -> FlowState:
    """The :class:`~granmc.theory.state.FlowState` of an ``estimate`` namespace."""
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



def add_shear_parser(subparsers) -> Parser:
    """Add the ``shear`` subparser with all its options to ``subparsers``; return it."""
    p = subparsers.add_parser(
        "shear", help="plane Couette flow between parallel plates (section 7)",
        description="Finite-difference solution of plane shear flow, with or without gravity. "
                    "Reduced units: m = sigma = 1, rho_p = 6/pi. Exit status: 0 ok, 2 bad input, "
                    "3 no solution / not converged, 4 --strict with warnings.")
    p.add_argument("--e", type=float, required=True, help="coefficient of restitution in [0, 1]")
    p.add_argument("--alpha", type=float, default=None,
                   help="anisotropy alpha >= 0 of --closure closed|mc (default 1); the Lun closures have none")
    p.add_argument("--L", type=float, required=True, help="gap width L > 0")
    p.add_argument("--U", type=float, required=True,
                   help="wall speed: u(+-L/2) = +-U (gravity-free) or u(L) = U (gravity)")
    p.add_argument("--Q", type=float, default=None,
                   help="energy flux out through each wall, q_z(+-L/2) = +-Q (gravity-free)")
    p.add_argument("--N", type=float, required=True, help="normal stress (bottom pressure with gravity)")
    p.add_argument("--points", type=int, default=201, help="grid vertices (default 201)")
    p.add_argument("--closure", choices=CLOSURE_NAMES, default="closed",
                   help="closed: JS83 (40)-(42); lun: full Lun et al. (1984), streaming + "
                        "collisional; lun-collisional: its collisional part; lun-mfix: MFIX's "
                        "variant, viscosity x (2+A)/3; mc: Monte Carlo coefficients")
    p.add_argument("--g0", choices=tuple(G0_MODELS), default=None,
                   help="radial distribution model (default carnahan-starling)")
    p.add_argument("--nu-max", type=float, default=None,
                   help="divergence of --g0 lun-savage (default 0.64)")
    p.add_argument("--mfix-alpha", type=float, default=None, metavar="A",
                   help=f"MFIX ALPHA of the (2+A)/3 viscosity factor, --closure lun-mfix only "
                        f"(default {MFIX_ALPHA}; A = 1 is the original theory)")
    p.add_argument("--path", choices=("auto", "scaling", "general"), default="auto",
                   help="solver path (default auto: scaling for closures of the form a Phi T^k)")
    p.add_argument("--strict", action="store_true",
                   help="exit with status 4 if the result carries any warning")
    p.add_argument("--mc-rtol", type=float, default=None,
                   help="estimator rtol for --closure mc (default 2e-3)")
    p.add_argument("--seed", type=int, default=None, help="estimator seed for --closure mc (default 0)")
    p.add_argument("--mc-allow-unconverged", action="store_true",
                   help="use MC coefficients that missed --mc-rtol (the result then carries a "
                        "not-converged warning) instead of exiting with status 3")
    p.add_argument("--gravity", type=float, default=None, metavar="G", help="gravitational acceleration G >= 0")
    p.add_argument("--rho-bar", type=float, default=None, help="mean density for --density mean (eq 51)")
    p.add_argument("--Q-bottom", type=float, default=None, help="q_z(0) = -Q_bottom (gravity)")
    p.add_argument("--Q-top", type=float, default=None, help="q_z(L) = +Q_top (gravity)")
    p.add_argument("--density", choices=("mean", "full"), default=None)
    p.add_argument("--plot", default=None, metavar="FILE.png", help="plot the u, T, nu profiles")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def shear_closure(args):
    """The closure of a ``shear`` namespace (:func:`granmc.flow.closures.make_closure`)."""
    from ..flow.closures import make_closure
    kw = dict(g0=args.g0, nu_max=args.nu_max, mfix_alpha=args.mfix_alpha)
    if args.closure == "mc":
        return make_closure("mc", args.e, args.alpha, rtol=2e-3 if args.mc_rtol is None else args.mc_rtol,
                            seed=0 if args.seed is None else args.seed,
                            allow_unconverged=args.mc_allow_unconverged, **kw)
    if args.mc_rtol is not None or args.seed is not None or args.mc_allow_unconverged:
        raise UsageError("--mc-rtol, --seed and --mc-allow-unconverged apply only to --closure mc")
    return make_closure(args.closure, args.e, args.alpha, **kw)


def shear_solver_args(p: Mapping, *, check_density: bool = False) -> tuple[str, dict]:
    """(solver name, keyword arguments) of ``shear`` arguments ``p`` (a dict of the
    option values, e.g. ``vars(args)``): ``"solve_couette"`` or
    ``"solve_couette_gravity"`` of :mod:`granmc.flow.shear`, with ``L, U, N, points``
    and the wall fluxes (``path`` is the caller's).  :class:`UsageError` for a bad
    combination of flags.  ``check_density``: also refuse a missing/extra
    ``--rho-bar`` for ``--density mean``/``full`` before any work, as the command
    does (the sweep runner leaves that to the solver, so it becomes the point's
    error row)."""
    gravity = p.get("gravity") is not None
    common = dict(L=p["L"], U=p["U"], N=p["N"], points=p["points"])
    if not gravity:
        for k in ("rho_bar", "Q_bottom", "Q_top", "density"):
            if p.get(k) is not None:
                raise UsageError(f"--{k.replace('_', '-')} needs --gravity G")
        if p.get("Q") is None:
            raise UsageError("--Q is required without --gravity")
        return "solve_couette", dict(common, Q=p["Q"])
    if p.get("Q") is not None and (p.get("Q_bottom") is not None or p.get("Q_top") is not None):
        raise UsageError("give either --Q (both plates) or --Q-bottom/--Q-top with --gravity")
    qb = p["Q_bottom"] if p.get("Q_bottom") is not None else p.get("Q")
    qt = p["Q_top"] if p.get("Q_top") is not None else p.get("Q")
    if qb is None or qt is None:
        raise UsageError("--Q-bottom and --Q-top (or --Q) are required with --gravity")
    density = p.get("density") or "mean"
    if check_density:
        if density == "mean" and p.get("rho_bar") is None:
            raise UsageError("--rho-bar is required with --density mean (eq 51)")
        if density == "full" and p.get("rho_bar") is not None:
            raise UsageError("--rho-bar is not an input with --density full (rho_bar is reported)")
    return "solve_couette_gravity", dict(common, G=p["gravity"], Q_bottom=qb, Q_top=qt,
                                         density=density, rho_bar=p.get("rho_bar"))


def command_parser() -> Parser:
    """A parser of the ``estimate`` and ``shear`` command lines (the argument list
    after ``granmc``), with the same options, defaults and errors as ``granmc``."""
    p = Parser(prog="granmc")
    sub = p.add_subparsers(dest="command", parser_class=Parser)
    add_estimate_parser(sub)
    add_shear_parser(sub)
    return p
