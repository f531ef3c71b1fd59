"""The ``granmc`` command line.

Every subcommand validates through the same public API the library exposes, and
every bad input ends in one line on stderr naming the parameter and its allowed
range, exit status 2, no traceback.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

__all__ = ["main", "parse_matrix", "parse_vector", "UsageError"]


class UsageError(ValueError):
    """Bad command-line input: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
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


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (np.floating, float)):
        return _finite(float(x))
    if isinstance(x, np.integer):
        return int(x)
    return x


def emit_json(obj) -> None:
    """Print ``obj`` as strict JSON (non-finite floats become null)."""
    print(json.dumps(_jsonable(obj), allow_nan=False))


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="granmc", description="Kinetic theory of rapid granular flow (Jenkins & Savage 1983).")
    sub = p.add_subparsers(dest="command", parser_class=_Parser)
    from . import _cli_estimate
    _cli_estimate.register(sub)
    try:  # the shear subcommand lands separately (issue 4)
        from . import _cli_shear
    except ModuleNotFoundError:
        _cli_shear = None
    if _cli_shear is not None:
        _cli_shear.register(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except (UsageError, ValueError) as exc:
        print(f"granmc: error: {exc}", file=sys.stderr)
        return 2
    except ArithmeticError as exc:  # inputs beyond float64; the library should say ValueError
        print(f"granmc: error: numerical range exceeded ({type(exc).__name__}: {exc}); "
              f"rescale the inputs", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("granmc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    from granmc.cli import main as _main  # the package's classes, not __main__'s
    sys.exit(_main())
