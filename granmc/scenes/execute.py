"""Running a resolved scene: its problem object's :meth:`run`.

:func:`execute` builds the kind's typed problem (:mod:`granmc.problem`) and
runs it; the :class:`granmc.results.Run` it returns holds the result's JSON
``payload`` (the same library call as the equivalent command, so the same
numbers bit for bit for the same seed), its ``text`` table and the record --
``scene``, ``method``, ``computed``, ``skipped`` (each entry with its
reason), ``warnings`` and the equivalent ``command``.
"""
from __future__ import annotations

from ..results import Run
from .load import problem

__all__ = ["execute"]


def execute(scene: dict) -> Run:
    """Run a resolved scene (:func:`granmc.scenes.load.resolve`)."""
    return problem(scene).run()
