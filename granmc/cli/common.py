"""Helpers shared by the ``granmc`` subcommands: the exit codes, the
one-line-error parser, vector/matrix parsing, strict JSON output and the
warnings/``--strict`` plumbing.  Imported by every subcommand module and by
:mod:`granmc.cli`; it imports none of them.

A subcommand that produces a result ``r`` (a :class:`granmc.results.Result`)
does::

    add_strict(parser)                     # in register(): adds --strict
    r = call_collecting(compute, ...)      # Python warnings -> r.warnings only
    emit_json(r.to_dict()) or print(...)   # the output first
    return finish(r.warnings, args)        # stderr lines; EXIT_STRICT if --strict
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings as _warnings


from ..errors import InputError
from ..results import jsonable

__all__ = ["Parser", "parse_matrix", "parse_vector", "UsageError", "emit_json", "jsonable",
           "add_strict", "call_collecting", "print_warnings", "finish",
           "EXIT_OK", "EXIT_USAGE", "EXIT_NOT_CONVERGED", "EXIT_STRICT", "EXIT_BUG",
           "EXIT_INTERRUPTED"]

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


def emit_json(obj) -> None:
    """Print ``obj`` as strict JSON (non-finite floats become null)."""
    print(json.dumps(jsonable(obj), allow_nan=False))


def add_strict(parser) -> None:
    """Add ``--strict``: any warning of the result makes the command exit with
    ``EXIT_STRICT`` (4), after the output has been printed."""
    parser.add_argument("--strict", action="store_true",
                        help=f"exit with status {EXIT_STRICT} if the result carries any warning")


def call_collecting(fn, *args, **kwargs):
    """Call ``fn`` with granmc's Python warnings captured (they are also in the
    result's ``warnings`` list, which is what the CLI reports).  Returns
    ``(result, other)`` with ``other`` the messages of any non-granmc warning."""
    from ..errors import GranmcWarning
    with _warnings.catch_warnings(record=True) as caught:
        _warnings.simplefilter("always")
        result = fn(*args, **kwargs)
    other = [str(w.message) for w in caught if not issubclass(w.category, GranmcWarning)]
    return result, other


def print_warnings(records, other=()) -> None:
    """One stderr line per warning: ``granmc: warning [code]: message``."""
    for rec in records:
        print(f"granmc: warning [{rec.code}]: {rec.message}", file=sys.stderr)
    for msg in other:
        print(f"granmc: warning: {msg}", file=sys.stderr)


def finish(records, args, other=()) -> int:
    """Print the warnings to stderr and return the exit status: ``EXIT_STRICT``
    if ``args.strict`` and there is at least one warning, else ``EXIT_OK``."""
    print_warnings(records, other)
    if getattr(args, "strict", False) and (records or other):
        return EXIT_STRICT
    return EXIT_OK
