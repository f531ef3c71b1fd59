"""Helpers shared by the ``granmc`` subcommands: the exit codes, the
one-line-error parser, vector/matrix parsing, strict JSON output and the
warnings/``--strict`` plumbing.  Imported by every subcommand module and by
:mod:`granmc.cli`; it imports none of them.  The exit codes, :class:`Parser`,
:class:`UsageError`, :func:`parse_vector`, :func:`parse_matrix` and
:func:`add_strict` are defined in :mod:`granmc.scenes.commands` (with the
``estimate``/``shear`` options, which the layers below the CLI need) and
re-exported here.

A subcommand that produces a result ``r`` (a :class:`granmc.results.Result`)
does::

    add_strict(parser)                     # in register(): adds --strict
    r = call_collecting(compute, ...)      # Python warnings -> r.warnings only
    emit_json(r.to_dict()) or print(...)   # the output first
    return finish(r.warnings, args)        # stderr lines; EXIT_STRICT if --strict
"""
from __future__ import annotations

import json
import sys
import warnings as _warnings

from ..results import jsonable
# defined in the scenes layer, which needs them too (the commands' interface)
from ..scenes.commands import (EXIT_BUG, EXIT_INTERRUPTED, EXIT_NOT_CONVERGED, EXIT_OK,
                               EXIT_STRICT, EXIT_USAGE, Parser, UsageError, add_strict,
                               parse_matrix, parse_vector)

__all__ = ["Parser", "parse_matrix", "parse_vector", "UsageError", "emit_json", "jsonable",
           "add_strict", "call_collecting", "print_warnings", "finish",
           "EXIT_OK", "EXIT_USAGE", "EXIT_NOT_CONVERGED", "EXIT_STRICT", "EXIT_BUG",
           "EXIT_INTERRUPTED"]


def emit_json(obj) -> None:
    """Print ``obj`` as strict JSON (non-finite floats become null)."""
    print(json.dumps(jsonable(obj), allow_nan=False))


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
