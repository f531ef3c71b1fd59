"""Helpers shared by the ``granmc`` subcommands: the one-line-error parser,
vector/matrix parsing and strict JSON output.  Imported by every subcommand
module and by :mod:`granmc.cli`; it imports none of them.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from ..errors import InputError
from ..results import jsonable

__all__ = ["Parser", "parse_matrix", "parse_vector", "UsageError", "emit_json", "jsonable"]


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
