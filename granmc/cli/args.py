"""Command-line flags generated from an input specification (:mod:`granmc.spec`).

:func:`add_inputs` adds one flag per input of a :class:`~granmc.spec.Spec`
(its name, help, default and allowed values come from the spec; argparse only
collects the text), and :func:`problem_from_args` hands the typed values to
the spec's problem class, which validates them exactly as a scene or a sweep
point is validated.  This is the only place where argparse meets the specs.
"""
from __future__ import annotations

from ..spec import ABSENT, REQUIRED, Spec

__all__ = ["add_inputs", "given_values", "problem_from_args", "help_text"]


def help_text(inp) -> str:
    parts = [inp.help]
    allowed = inp.allowed_text()
    if allowed and inp.type in ("str", "names"):
        parts.append(f"{{{allowed}}}")
    elif allowed:
        parts.append(f"(in {allowed})")
    if inp.default is REQUIRED:
        parts.append("(required)")
    elif inp.default is not ABSENT:
        parts.append(f"[default {inp.default_text()}]")
    return " ".join(p for p in parts if p).replace("%", "%%")


def add_inputs(parser, spec: Spec, *, skip=()) -> None:
    """Add a flag for every command-line input of ``spec`` (not in ``skip``)."""
    groups = {}
    for inp in spec.inputs:
        if not inp.cli or inp.dest in skip:
            continue
        title = inp.table or "inputs"
        if title not in groups:
            groups[title] = parser.add_argument_group(
                "inputs" if inp.table is None else f"[{inp.table}] (scene table)")
        g = groups[title]
        if inp.type == "bool":
            g.add_argument(inp.flag, dest=inp.dest, action="store_true", default=None,
                           help=help_text(inp))
        else:
            metavar = {"vector3": "X,Y,Z", "matrix3": "ROWS", "names": "NAMES"}.get(
                inp.type, inp.dest.upper() if inp.type != "str" else None)
            g.add_argument(inp.flag, dest=inp.dest, default=None, metavar=metavar, help=help_text(inp))


def given_values(args, spec: Spec) -> dict:
    """``{dest: text}`` of the flags that were given."""
    return {i.dest: getattr(args, i.dest) for i in spec.inputs
            if i.cli and getattr(args, i.dest, None) is not None}


def problem_from_args(args, problem_cls):
    """The typed problem of a parsed command line (validated by its spec)."""
    return problem_cls.from_values(**given_values(args, problem_cls.spec))
