"""Reading, validating and resolving scenes, and writing them back as TOML.

:func:`load` reads a TOML file with the standard library's :mod:`tomllib`;
:func:`resolve` validates it against its kind's input specification
(:meth:`granmc.spec.Spec.resolve`) and fills in every default; :func:`dumps`
writes a resolved scene as TOML (what ``granmc run --dry-run`` prints), and
resolving that output gives the same scene again.

Every problem is a :class:`SceneError` (an :class:`~granmc.errors.InputError`:
exit status 2 on the command line) with a one-line message naming the file,
the key and the reason; a misspelt key also gets the nearest valid name.
"""
from __future__ import annotations

try:
    import tomllib
except ModuleNotFoundError:       # Python 3.10: the same parser, as a package
    import tomli as tomllib

from ..errors import InputError
from ..spec import nearest
from .schema import get_kind, kind_names

__all__ = ["SceneError", "load", "loads", "resolve", "dumps", "load_resolved", "problem"]

class SceneError(InputError):
    """Bad scene: ``"<file>: <key>: <reason>"`` on one line."""

    def __init__(self, source: str, key: str | None, reason: str):
        self.source, self.key, self.reason = source, key, reason
        where = f"{source}: " + (f"{key}: " if key else "")
        super().__init__(where + " ".join(str(reason).split()))


def load(path) -> dict:
    """Read the TOML file ``path`` (not yet validated)."""
    src = str(path)
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise SceneError(src, None, "no such file") from None
    except IsADirectoryError:
        raise SceneError(src, None, "is a directory, not a scene file") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(src, None, f"invalid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise SceneError(src, None, "not a UTF-8 text file") from None


def loads(text: str, source: str = "<scene>") -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(source, None, f"invalid TOML: {exc}") from None


def resolve(raw: dict, source: str = "<scene>") -> dict:
    """Validate ``raw`` (a parsed scene) and fill in every default.

    Returns ``{"kind": name, <key>: value, ..., <table>: {...}}`` in spec
    order; raises :class:`SceneError` before any work is done.
    """
    def fail(key, reason):
        raise SceneError(source, key, reason)

    if not isinstance(raw, dict):
        fail(None, "a scene is a TOML table")
    if "kind" not in raw:
        fail("kind", f"is required: one of {', '.join(kind_names())}")
    name = raw["kind"]
    spec = get_kind(name) if isinstance(name, str) else None
    if spec is None:
        names = kind_names()
        fail("kind", f"unknown kind {name!r}{nearest(name, names)}; valid: {', '.join(names)}")
    return spec.resolve(raw, fail)


def load_resolved(path) -> dict:
    """:func:`load` then :func:`resolve`, errors naming ``path``."""
    return resolve(load(path), str(path))


def problem(resolved: dict):
    """The typed problem object of a resolved scene."""
    return get_kind(resolved["kind"]).problem(resolved)


def dumps(resolved: dict, *, header: str | None = None) -> str:
    """A resolved scene as TOML; optional keys that are not set are listed as comments."""
    return get_kind(resolved["kind"]).dumps(resolved, header=header)
