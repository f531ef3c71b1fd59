"""Output paths: refuse one that cannot be written before any work is done.

Base layer.  Every command that writes a file (``--out``, ``--plot``, a
scene's ``plot``) calls :func:`check_output_path` first, so a missing folder
is bad input (exit 2, one line), never an internal error after the work.
"""
from __future__ import annotations

import os

from .errors import InputError

__all__ = ["check_output_path", "check_figure_path"]


def check_output_path(name: str, path) -> str:
    """Return ``path`` if its folder exists and it is not a folder itself;
    else raise :class:`~granmc.errors.InputError` naming ``name``."""
    p = os.fspath(path)
    d = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(d):
        raise InputError(f"{name} {p}: directory {d} does not exist")
    if os.path.isdir(p):
        raise InputError(f"{name} {p}: is a directory, not a file")
    return p


def check_figure_path(name: str, path) -> str:
    """:func:`check_output_path`, and the suffix one of matplotlib's figure formats
    (matplotlib picks the format from it; an unknown one would fail after the work).
    Without matplotlib only the path is checked: the plot then says what is missing."""
    p = check_output_path(name, path)
    try:
        from matplotlib.figure import Figure
    except ImportError:
        return p
    formats = Figure().canvas.get_supported_filetypes()
    suffix = os.path.splitext(p)[1].lower().lstrip(".")
    if suffix not in formats:
        raise InputError(f"{name} {p!r}: the figure format is given by the suffix, one of "
                         f"{', '.join('.' + f for f in sorted(formats))}")
    return p
