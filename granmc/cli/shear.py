"""``granmc shear``: plane Couette flow (section 7) from the command line."""
from __future__ import annotations

import argparse
import sys

from .common import UsageError, emit_json
from ..scenes.commands import add_shear_parser, shear_closure, shear_solver_args

__all__ = ["register", "run"]


def register(subparsers) -> None:
    # the options are defined in granmc.scenes.commands (the sweeps and scenes need them)
    add_shear_parser(subparsers).set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..errors import ConvergenceError
    from ..flow.shear import solve_couette, solve_couette_gravity
    from . import EXIT_NOT_CONVERGED, EXIT_STRICT

    solver, kw = shear_solver_args(vars(args), check_density=True)
    if args.closure == "mc" and args.mc_rtol is not None:
        from ..theory.state import check_real
        check_real("mc-rtol", args.mc_rtol, lo=0.0, hi=0.5, lo_open=True)
    try:
        closure = shear_closure(args)
    except ImportError as exc:
        raise UsageError(f"--closure mc needs the Monte Carlo estimator: {exc}") from None
    except ConvergenceError as exc:
        if args.json:
            emit_json({"converged": False, "reason": exc.reason, "error": str(exc), "warnings": []})
        print(f"granmc: shear: not converged: {exc}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    try:
        fn = solve_couette_gravity if solver == "solve_couette_gravity" else solve_couette
        res = fn(closure, **kw, path=args.path)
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
            raise UsageError("--plot needs matplotlib: pip install \".[plot]\" from a clone") from None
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
