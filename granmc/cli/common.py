"""Helpers shared by the ``granmc`` subcommands: the exit codes, the
one-line-error parser, strict JSON output, and the one way a result is
printed (:func:`emit`: the output, the warnings on stderr, ``--strict``).

Imported by every subcommand module and by :mod:`granmc.cli`; it imports none
of them, and nothing heavy (``granmc --help`` imports it).
"""
from __future__ import annotations

import argparse
import json
import sys

from ..errors import InputError

__all__ = ["Parser", "UsageError", "emit_json", "emit", "print_warnings", "add_strict", "add_json",
           "EXIT_OK", "EXIT_USAGE", "EXIT_NOT_CONVERGED", "EXIT_STRICT", "EXIT_NO_STABLE", "EXIT_BUG",
           "EXIT_IO", "EXIT_INTERRUPTED"]

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_NOT_CONVERGED = 3
EXIT_STRICT = 4
EXIT_NO_STABLE = 5
EXIT_BUG = 70
EXIT_IO = 74            # sysexits' EX_IOERR, beside EX_SOFTWARE (70) for bugs
EXIT_INTERRUPTED = 130


class UsageError(InputError):
    """Bad command-line input: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (:func:`granmc.cli.main` adds "did you mean" for a
    mistyped flag)."""

    def error(self, message):  # argparse would print usage + exit 2; keep it one line
        raise UsageError(message)


def add_strict(parser) -> None:
    """``--strict``: any warning makes the command exit with ``EXIT_STRICT``
    (4), after the output has been printed."""
    parser.add_argument("--strict", action="store_true",
                        help=f"exit with status {EXIT_STRICT} if the result carries any warning")


def add_json(parser) -> None:
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object on stdout (warnings are in it, and on stderr)")


def emit_json(obj) -> None:
    """Print ``obj`` as strict JSON (non-finite floats become null)."""
    from ..results import jsonable
    print(json.dumps(jsonable(obj), allow_nan=False))


def print_warnings(records, other=()) -> None:
    """One stderr line per warning: ``granmc: warning [code]: message``."""
    for rec in records:
        print(f"granmc: warning [{rec.code}]: {rec.message}", file=sys.stderr)
    for msg in other:
        print(f"granmc: warning: {msg}", file=sys.stderr)


def emit(run, args, *, record: bool = False) -> int:
    """Print a :class:`granmc.results.Run` -- JSON with ``--json``, else its
    table (and the record when ``record``) -- then its warnings on stderr
    (always: the JSON holds them too), and return the exit status."""
    if getattr(args, "json", False):
        emit_json(run.to_dict(record=record))
    else:
        print(run.text)
        if record:
            print(run.record_text())
    print_warnings(run.warnings)
    if getattr(args, "strict", False) and run.warnings:
        return EXIT_STRICT
    return EXIT_OK
