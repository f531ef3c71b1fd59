"""Import the ``lammps`` Python module with its MPI runtime found inside the
environment, and read what both engines measure of a LAMMPS instance.

The PyPI ``lammps`` wheel links ``libmpi.so.12`` but does not carry it; the
``mpich`` wheel installs it under ``<sys.prefix>/lib``, which is not on the
dynamic loader's path.  We preload it with ``RTLD_GLOBAL`` so that
``liblammps.so`` resolves against it, and the user never sets
``LD_LIBRARY_PATH``.
"""
from __future__ import annotations

import ctypes
import glob
import os
import sys

from ..errors import InputError

__all__ = ["INSTALL_HINT", "DemUnavailable", "lammps_module", "new_lammps", "available",
           "read_overlaps"]

INSTALL_HINT = ('the DEM engine needs the "dem" extra: pip install ".[dem]" from a clone '
                '(installs lammps and mpich)')


class DemUnavailable(ImportError, InputError):
    """lammps (or its MPI runtime) is not installed.  An ImportError, and an
    :class:`~granmc.errors.InputError` too: every interface that reports bad
    input in one line (the command line, exit 2) reports it so."""


_MODULE = None


def _mpi_candidates():
    seen = []
    for root in dict.fromkeys((sys.prefix, sys.base_prefix, getattr(sys, "exec_prefix", sys.prefix))):
        for pat in ("lib/libmpi.so.12", "lib/libmpi.so.*", "lib/libmpi.so", "lib64/libmpi.so.12"):
            for p in sorted(glob.glob(os.path.join(root, pat))):
                if p not in seen:
                    seen.append(p)
    return seen


def lammps_module():
    """The ``lammps`` module, with libmpi preloaded; raises :class:`DemUnavailable`."""
    global _MODULE
    if _MODULE is not None:
        return _MODULE
    errors = []
    for path in _mpi_candidates():
        try:
            ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
            break
        except OSError as exc:      # pragma: no cover - a broken file; try the next
            errors.append(f"{path}: {exc}")
    try:
        import lammps
        from lammps import lammps as _cls  # noqa: F401  (liblammps itself loads in new_lammps)
    except (ImportError, OSError) as exc:
        raise DemUnavailable(f"{INSTALL_HINT} ({type(exc).__name__}: {exc})") from None
    _MODULE = lammps
    return _MODULE


def new_lammps():
    """A fresh, silent LAMMPS instance (no log file, no screen output)."""
    mod = lammps_module()
    try:
        lmp = mod.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    except OSError as exc:
        raise DemUnavailable(f"{INSTALL_HINT} ({exc})") from None
    if not lmp.has_package("GRANULAR"):
        lmp.close()
        raise DemUnavailable("this lammps build has no GRANULAR package; " + INSTALL_HINT)
    return lmp


def available() -> bool:
    """True when the ``lammps`` module (and its MPI runtime) imports."""
    try:
        lammps_module()
        return True
    except DemUnavailable:
        return False


def read_overlaps(lmp) -> tuple[int, float, float]:
    """(touching pairs, largest overlap, mean overlap) of the current step, in
    sigma, from the computes ``pl`` (pair/local) and ``dmin``/``dave``."""
    from lammps import LMP_SIZE_ROWS, LMP_STYLE_GLOBAL, LMP_STYLE_LOCAL, LMP_TYPE_SCALAR
    nloc = lmp.extract_compute("pl", LMP_STYLE_LOCAL, LMP_SIZE_ROWS) or 0
    if nloc == 0:
        return 0, 0.0, 0.0
    return (nloc, 1.0 - lmp.extract_compute("dmin", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR),
            1.0 - lmp.extract_compute("dave", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR))
