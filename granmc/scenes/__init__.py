"""Scenes: a case written down as a TOML file, kept, shared and rerun.

``granmc run SCENE.toml`` (:mod:`granmc.cli.run`).  A scene's ``kind`` names
what it describes; each kind is registered in :data:`KINDS` with its schema,
its cross-key check, its equivalent command and its executor
(:mod:`granmc.scenes.schema`).  :func:`load_resolved` reads and validates a
file, :func:`dumps` writes the resolved scene back (``--dry-run``) and
:func:`execute` runs it.

Adding a kind (e.g. in ``granmc/dem/scene.py``)::

    from granmc.scenes import Key, Kind, SceneRun, register_kind, PLUGIN_MODULES
    register_kind(Kind("dem-shear", keys={...}, tables={"accuracy": {...}},
                       check=check_fn, command=None, execute=run_fn))

with ``check_fn(resolved, fail, raw)`` calling ``fail(key, reason)`` on bad
input and ``run_fn(resolved) -> SceneRun``; append the module name to
:data:`PLUGIN_MODULES` so that it is imported when a scene names the kind.
"""
from .schema import ABSENT, KINDS, PLUGIN_MODULES, REQUIRED, Key, Kind, get_kind, register_kind
from .load import SceneError, dumps, load, load_resolved, loads, resolve
from .execute import SceneRun, execute

__all__ = ["Key", "Kind", "KINDS", "PLUGIN_MODULES", "REQUIRED", "ABSENT", "register_kind",
           "get_kind", "SceneError", "load", "loads", "resolve", "load_resolved", "dumps",
           "SceneRun", "execute"]
