"""Output paths: the one check every command runs before it starts work.

An output file in a folder that does not exist (or a path that is a folder)
is bad input, reported as one line naming the flag -- the same line for every
command (``--out nodir/x.csv: directory /abs/nodir does not exist``), so the
CLI exits with status 2 instead of failing at the end of a long run.
"""
from __future__ import annotations

import os

from .errors import InputError

__all__ = ["check_output_path"]


def check_output_path(flag: str, path) -> str:
    """Return ``path`` as a string if a file can be created there, else raise.

    Parameters
    ----------
    flag : str
        The flag or key that gave the path (``"--out"``, ``"--plot"``), named
        in the message.
    path : str or os.PathLike
        The output file.

    Raises
    ------
    InputError
        The parent folder does not exist, is not writable, or ``path`` is a folder.
    """
    p = os.fspath(path)
    if not p:
        raise InputError(f"{flag}: empty path")
    d = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(d):
        raise InputError(f"{flag} {p}: directory {d} does not exist")
    if os.path.isdir(p):
        raise InputError(f"{flag} {p}: is a directory, not a file")
    if not os.access(d, os.W_OK):
        raise InputError(f"{flag} {p}: directory {d} is not writable")
    return p
