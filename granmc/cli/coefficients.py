"""``granmc coefficients``: the transport coefficients of a closure at one state."""
from __future__ import annotations

import argparse
import sys

from .common import UsageError, emit_json
from ..flow.closures import CLOSURE_NAMES, MFIX_ALPHA
from ..theory.g0 import G0_MODELS

__all__ = ["register", "run", "coefficients"]

_ORDER = ("pressure", "shear_viscosity", "conductivity", "dissipation", "second_viscosity",
          "bulk_viscosity")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "coefficients", help="transport coefficients of a closure at (nu, e, T)",
        description="Pressure, shear viscosity, conductivity, dissipation (at tr D = 0) and, "
                    "where the closure defines them, second_viscosity (lambda, the coefficient "
                    "of (tr D) I in the stress -P; for JS83 the coefficient in eq 42) and "
                    "bulk_viscosity (zeta = lambda + 2 mu/3, the isotropic stress per unit "
                    "tr D). Values are in the units of --sigma and --mass: the particle "
                    "density is rho_p = m/(pi sigma^3/6) and T is a squared speed.")
    p.add_argument("--closure", choices=CLOSURE_NAMES, required=True)
    p.add_argument("--nu", type=float, required=True, help="solid fraction, in [0, nu_max of --g0)")
    p.add_argument("--e", type=float, required=True, help="coefficient of restitution in [0, 1]")
    p.add_argument("--alpha", type=float, default=None,
                   help="anisotropy alpha >= 0 of --closure closed|mc (default 1)")
    p.add_argument("--T", type=float, default=1.0, help="granular temperature T > 0 (default 1)")
    p.add_argument("--sigma", type=float, default=1.0, help="particle diameter (default 1)")
    p.add_argument("--mass", type=float, default=1.0, help="particle mass (default 1)")
    p.add_argument("--g0", choices=tuple(G0_MODELS), default=None,
                   help="radial distribution model (default carnahan-starling)")
    p.add_argument("--nu-max", type=float, default=None, help="divergence of --g0 lun-savage (default 0.64)")
    p.add_argument("--mfix-alpha", type=float, default=None, metavar="A",
                   help=f"MFIX ALPHA, --closure lun-mfix only (default {MFIX_ALPHA})")
    p.add_argument("--mc-rtol", type=float, default=None,
                   help="estimator rtol for --closure mc (default 2e-3)")
    p.add_argument("--seed", type=int, default=None, help="estimator seed for --closure mc (default 0)")
    p.add_argument("--strict", action="store_true", help="exit with status 4 on any warning")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def coefficients(closure, nu: float, T: float, sigma: float = 1.0, m: float = 1.0) -> dict:
    """The JSON-ready payload of ``granmc coefficients`` for a closure object."""
    vals = closure.coefficients(nu, T, sigma=sigma, m=m)
    out = {k: vals[k] for k in _ORDER if k in vals}
    if closure.name == "mc":
        # the closure's constants are a_* = coefficient / (Phi T^k): relative errors carry over
        keys = {"pressure": "a_p", "shear_viscosity": "a_mu", "conductivity": "a_k",
                "dissipation": "a_g"}
        for k, a in keys.items():
            out[k + "_stderr"] = vals[k] * closure.stderr[a] / closure.a[a] if closure.a[a] else 0.0
        lam_rel = closure.stderr["a_mu"] / closure.a["a_mu"]
        for k in ("second_viscosity", "bulk_viscosity"):
            if k in vals:
                out[k + "_stderr"] = abs(vals[k]) * lam_rel
    return out


def run(args: argparse.Namespace) -> int:
    from ..errors import ConvergenceError
    from ..flow.closures import make_closure
    from ..theory.state import check_real
    from . import EXIT_NOT_CONVERGED, EXIT_STRICT

    mc_kw = {}
    if args.closure == "mc":
        mc_kw = dict(rtol=2e-3 if args.mc_rtol is None else check_real("mc-rtol", args.mc_rtol, lo=0.0,
                                                                     hi=0.5, lo_open=True),
                     seed=0 if args.seed is None else args.seed)
    elif args.mc_rtol is not None or args.seed is not None:
        raise UsageError("--mc-rtol and --seed apply only to --closure mc")
    try:
        cl = make_closure(args.closure, args.e, args.alpha, g0=args.g0, nu_max=args.nu_max,
                          mfix_alpha=args.mfix_alpha, **mc_kw)
    except ConvergenceError as exc:
        print(f"granmc: coefficients: not converged: {exc}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    vals = coefficients(cl, args.nu, args.T, args.sigma, args.mass)
    from ..theory.validity import check_fields
    recs = list(cl.warnings) + check_fields(args.nu, args.T, args.e, closure=cl.name, g0=cl.g0)
    warns = [w.to_dict() for w in recs]
    d = dict(closure=cl.name, g0=cl.g0.to_dict(), **vals,
             inputs=dict(closure=args.closure, nu=args.nu, e=args.e, alpha=cl.alpha, T=args.T,
                         sigma=args.sigma, mass=args.mass, g0=cl.g0.name, nu_max=cl.g0.nu_max,
                         mfix_alpha=getattr(cl, "mfix_alpha", None)),
             warnings=warns)
    if args.json:
        emit_json(d)
    else:
        print(f"closure           {cl.name}\ng0                {cl.g0.name} (nu_max {cl.g0.nu_max:g})")
        for k in _ORDER:
            if k in vals:
                se = f" +- {vals[k + '_stderr']:.3g}" if k + "_stderr" in vals else ""
                print(f"{k:<17} {vals[k]:.12g}{se}")
        for w in recs:
            print(f"granmc: coefficients: warning [{w.code}]: {w.message}", file=sys.stderr)
    if args.strict and warns:
        return EXIT_STRICT
    return 0
