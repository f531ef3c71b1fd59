"""Errors and warnings shared by every layer of granmc (the base layer: it
imports nothing from the package).

Errors
------
* :class:`InputError` -- bad input.  A subclass of ``ValueError``, so
  ``except ValueError`` keeps working; the message names the parameter and its
  allowed range.  The CLI prints it as one line and exits with status 2.  Any
  *other* exception reaching the CLI is a bug in granmc and gets its own exit
  status (see :mod:`granmc.cli`).
* :class:`ConvergenceError` -- a solver found no acceptable solution (CLI
  exit status 3).

Warnings
--------
Every result carries a ``warnings`` list of :class:`WarningRecord` -- the one
channel every check reports through (``code``, ``message`` and, where there is
one, the ``value`` and the ``limit`` it was compared with).  The same record is
also issued as a Python warning of a :class:`GranmcWarning` subclass, so a
library caller can escalate it with ``warnings.simplefilter("error",
granmc.GranmcWarning)``.
"""
from __future__ import annotations

import math
import warnings as _warnings
from dataclasses import dataclass

__all__ = ["merge_warnings", "InputError", "ConvergenceError", "GranmcWarning", "ConvergenceWarning",
           "NegativeWeightWarning", "ValidityWarning", "IgnoredInputWarning",
           "WarningRecord", "issue"]


class InputError(ValueError):
    """Bad input: the message names the parameter and its allowed range."""


class ConvergenceError(RuntimeError):
    """A solver found no acceptable solution, or did not converge.

    ``reason`` is one of ``"no_positive_solution"`` (no T > 0 branch; also
    where the continuation ends), ``"max_iter"`` (Newton did not converge),
    ``"singular"`` (singular Jacobian), ``"no_descent"`` (the damped Newton
    step stalled), ``"under_resolved"`` (the grid cannot resolve the
    profile), ``"packing"`` (the profile would pass the g0 model's divergence or
    the densest packing of spheres, 0.7405)
    or ``"not_converged"`` (a Monte Carlo closure missed its accuracy target);
    ``details`` holds the diagnostics.
    """

    def __init__(self, message: str, reason: str = "max_iter", **details):
        super().__init__(message)
        self.reason = reason
        self.details = details

    def in_terms_of(self, hint: str) -> str:
        """The message with the library's way to act on it (``details["hint"]``, e.g.
        ``select=N``) said as ``hint`` (``--branch N`` on the command line)."""
        own = self.details.get("hint")
        return str(self).replace(own, hint) if own else str(self)


class GranmcWarning(UserWarning):
    """Base class of every warning granmc issues."""


class ConvergenceWarning(GranmcWarning):
    """An accuracy target was not reached (code ``not-converged``)."""


class NegativeWeightWarning(GranmcWarning):
    """The pair-distribution weight was negative for a non-negligible fraction
    of collisions: f2 is unphysical there (code ``negative-weight``)."""


class ValidityWarning(GranmcWarning):
    """A state leaves the range where the theory holds (codes ``dense``,
    ``dilute``, ``strong-gradient``, ...)."""


class IgnoredInputWarning(GranmcWarning):
    """An input has no effect on the result (code ``ignored-input``)."""


def _num(x):
    if x is None:
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return x
    return f if math.isfinite(f) else None


@dataclass(frozen=True)
class WarningRecord:
    """One entry of a result's ``warnings`` list.

    Attributes
    ----------
    code : str
        Stable machine-readable code, e.g. ``"not-converged"``.
    message : str
        One human-readable line.
    value, limit : float or None
        The measured quantity and the limit it was compared with, where there is one.
    where : dict or None
        Location of the worst point (e.g. ``{"z": 3.2}`` along a profile).
    """

    code: str
    message: str
    value: float | None = None
    limit: float | None = None
    where: dict | None = None

    def to_dict(self) -> dict:
        d = {"code": self.code, "message": self.message}
        if self.value is not None:
            d["value"] = _num(self.value)
        if self.limit is not None:
            d["limit"] = _num(self.limit)
        if self.where is not None:
            d["where"] = {k: _num(v) for k, v in self.where.items()}
        return d


def issue(record: WarningRecord, category: type[GranmcWarning] = GranmcWarning,
          stacklevel: int = 3) -> WarningRecord:
    """Issue ``record`` as a Python warning of ``category`` and return it."""
    _warnings.warn(category(f"[{record.code}] {record.message}"), stacklevel=stacklevel)
    return record


def merge_warnings(*lists) -> list:
    """The warnings of several lists, each (code, message) once, in order."""
    seen, out = set(), []
    for lst in lists:
        for w in lst:
            if (w.code, w.message) not in seen:
                seen.add((w.code, w.message))
                out.append(w)
    return out
