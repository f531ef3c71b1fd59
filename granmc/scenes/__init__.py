"""Scenes: a case written down as a TOML file, kept, shared and rerun.

``granmc run SCENE.toml`` (:mod:`granmc.cli.run`).  A scene's ``kind`` names
a problem kind; its keys are that kind's input specification
(:class:`granmc.spec.Spec`, registered in :data:`KINDS`).
:func:`load_resolved` reads and validates a file, :func:`dumps` writes the
resolved scene back (``--dry-run``), :func:`problem` builds the typed problem
and :func:`execute` runs it.

Adding a kind: define its :class:`~granmc.spec.Spec` (inputs, ``check``,
``build`` returning a :class:`granmc.problem.Problem` whose ``run()`` returns
a :class:`granmc.results.Run`) and call :func:`register_kind`.
"""
from .schema import KINDS, PLUGIN_MODULES, get_kind, kind_names, register_kind
from .load import SceneError, dumps, load, load_resolved, loads, problem, resolve
from .execute import execute

__all__ = ["KINDS", "PLUGIN_MODULES", "register_kind", "get_kind", "kind_names", "SceneError", "load",
           "loads", "resolve", "load_resolved", "dumps", "problem", "execute"]
