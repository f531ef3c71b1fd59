"""``granmc shear``: plane Couette flow (section 7) from the command line."""
from __future__ import annotations

import argparse
import sys

from .common import UsageError, emit_json
from ..flow.closures import CLOSURE_NAMES, MFIX_ALPHA
from ..theory.g0 import G0_MODELS

__all__ = ["register", "run"]


def register(subparsers) -> None:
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
    p.set_defaults(func=run)


def _closure(args):
    from ..flow.closures import make_closure
    kw = dict(g0=args.g0, nu_max=args.nu_max, mfix_alpha=args.mfix_alpha)
    if args.closure == "mc":
        return make_closure("mc", args.e, args.alpha, rtol=2e-3 if args.mc_rtol is None else args.mc_rtol,
                            seed=0 if args.seed is None else args.seed,
                            allow_unconverged=args.mc_allow_unconverged, **kw)
    if args.mc_rtol is not None or args.seed is not None or args.mc_allow_unconverged:
        raise UsageError("--mc-rtol, --seed and --mc-allow-unconverged apply only to --closure mc")
    return make_closure(args.closure, args.e, args.alpha, **kw)


def run(args: argparse.Namespace) -> int:
    from ..errors import ConvergenceError
    from ..flow.shear import solve_couette, solve_couette_gravity
    from . import EXIT_NOT_CONVERGED, EXIT_STRICT

    gravity = args.gravity is not None
    if not gravity:
        for flag, v in (("--rho-bar", args.rho_bar), ("--Q-bottom", args.Q_bottom),
                        ("--Q-top", args.Q_top), ("--density", args.density)):
            if v is not None:
                raise UsageError(f"{flag} needs --gravity G")
        if args.Q is None:
            raise UsageError("--Q is required without --gravity")
    else:
        if args.Q is not None and (args.Q_bottom is not None or args.Q_top is not None):
            raise UsageError("give either --Q (both plates) or --Q-bottom/--Q-top with --gravity")
        qb = args.Q_bottom if args.Q_bottom is not None else args.Q
        qt = args.Q_top if args.Q_top is not None else args.Q
        if qb is None or qt is None:
            raise UsageError("--Q-bottom and --Q-top (or --Q) are required with --gravity")
        density = args.density or "mean"
        if density == "mean" and args.rho_bar is None:
            raise UsageError("--rho-bar is required with --density mean (eq 51)")
        if density == "full" and args.rho_bar is not None:
            raise UsageError("--rho-bar is not an input with --density full (rho_bar is reported)")
    if args.closure == "mc" and args.mc_rtol is not None:
        from ..theory.state import check_real
        check_real("mc-rtol", args.mc_rtol, lo=0.0, hi=0.5, lo_open=True)
    try:
        closure = _closure(args)
    except ImportError as exc:
        raise UsageError(f"--closure mc needs the Monte Carlo estimator: {exc}") from None
    except ConvergenceError as exc:
        if args.json:
            emit_json({"converged": False, "reason": exc.reason, "error": str(exc), "warnings": []})
        print(f"granmc: shear: not converged: {exc}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    try:
        if gravity:
            res = solve_couette_gravity(closure, L=args.L, U=args.U, N=args.N, G=args.gravity,
                                        Q_bottom=qb, Q_top=qt, density=density,
                                        rho_bar=args.rho_bar, points=args.points, path=args.path)
        else:
            res = solve_couette(closure, L=args.L, U=args.U, Q=args.Q, N=args.N, points=args.points,
                                path=args.path)
    except ConvergenceError as exc:
        if args.json:
            emit_json({"converged": False, "reason": exc.reason, "error": str(exc), "warnings": []})
        print(f"granmc: shear: not converged: {exc}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    d = res.to_dict()
    if args.plot:
        from ..flow.plotting import plot_profiles
        try:
            plot_profiles(res, args.plot)
        except ImportError:
            raise UsageError("--plot needs matplotlib (pip install matplotlib)") from None
    if args.json:
        emit_json(d)
    else:
        lines = [f"closure   {res.closure}", f"S         {res.S:.10g}", f"N         {res.N:.10g}",
                 f"g0        {res.g0}",
                 f"S/N       {res.S_over_N:.10g}" + (f" +- {d['S_over_N_stderr']:.3g}"
                                                     if d.get("S_over_N_stderr") else ""),
                 f"lambda    {'n/a (closure without scaling structure)' if res.lam is None else format(res.lam, '.10g')}",
                 f"T         min {res.T.min():.6g}  max {res.T.max():.6g}",
                 f"nu        min {res.nu.min():.6g}  max {res.nu.max():.6g}"]
        if res.rho_bar is not None:
            lines.append(f"rho_bar   {res.rho_bar:.10g}")
        lines.append(f"solved    in {res.iterations} Newton iterations ({res.path} path, "
                     f"residual {res.residual:.2e}, {res.seconds * 1e3:.1f} ms)")
        print("\n".join(lines))
        for w in res.warnings:
            print(f"granmc: shear: warning [{w.code}]: {w.message}", file=sys.stderr)
    if args.strict and res.warnings:
        return EXIT_STRICT
    return 0
