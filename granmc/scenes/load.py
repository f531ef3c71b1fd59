"""Reading, validating and resolving scenes, and writing them back as TOML.

:func:`load` reads a TOML file with the standard library's :mod:`tomllib`;
:func:`resolve` validates it against its kind's schema
(:mod:`granmc.scenes.schema`) and fills in every default; :func:`dumps` writes
a resolved scene as TOML (what ``granmc run --dry-run`` prints), and resolving
that output gives the same scene again.

Every problem is a :class:`SceneError` (an :class:`~granmc.errors.InputError`:
exit status 2 on the command line) with a one-line message naming the file,
the key and the reason; a misspelt key also gets the nearest valid name.
"""
from __future__ import annotations

import difflib
import math

try:
    import tomllib
except ModuleNotFoundError:       # Python 3.10: the same parser, as a package
    import tomli as tomllib

from ..errors import InputError
from .schema import ABSENT, REQUIRED, Key, get_kind, kind_names

__all__ = ["SceneError", "load", "loads", "resolve", "dumps", "load_resolved"]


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


def _nearest(name, valid) -> str:
    near = difflib.get_close_matches(str(name), list(valid), n=1, cutoff=0.6)
    return f" (did you mean {near[0]!r}?)" if near else ""


def _type_name(v) -> str:
    return {bool: "a boolean", int: "an integer", float: "a float", str: "a string",
            list: "an array", dict: "a table"}.get(type(v), type(v).__name__)


def _number(key: Key, v, fail, dotted):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        fail(dotted, f"must be a number, got {_type_name(v)} {v!r}")
    x = float(v)
    if not math.isfinite(x):
        fail(dotted, f"must be finite, got {v!r}")
    return x


def _check_range(key: Key, x, fail, dotted):
    lo, hi = key.lo, key.hi
    bad = (lo is not None and (x < lo or (key.lo_open and x == lo))) or (
        hi is not None and (x > hi or (key.hi_open and x == hi)))
    if bad:
        fail(dotted, f"must be in {key.range_text()}, got {x:g}")


def _coerce(key: Key, v, fail, dotted):
    t = key.type
    if t == "float":
        x = _number(key, v, fail, dotted)
        _check_range(key, x, fail, dotted)
        return x
    if t in ("int", "count"):
        if isinstance(v, bool):
            fail(dotted, f"must be an integer, got {_type_name(v)} {v!r}")
        if isinstance(v, float) and t == "count" and math.isfinite(v) and v.is_integer():
            v = int(v)
        if not isinstance(v, int):
            fail(dotted, f"must be an integer, got {_type_name(v)} {v!r}")
        if (key.lo is not None and v < key.lo) or (key.hi is not None and v > key.hi):
            rng = f">= {key.lo:g}" if key.hi is None else f"in [{key.lo:g}, {key.hi:g}]"
            fail(dotted, f"must be an integer {rng}, got {v}")
        return int(v)
    if t == "bool":
        if not isinstance(v, bool):
            fail(dotted, f"must be true or false, got {_type_name(v)} {v!r}")
        return v
    if t == "str":
        if not isinstance(v, str):
            fail(dotted, f"must be a string, got {_type_name(v)} {v!r}")
        allowed = key.allowed()
        if allowed is not None and v not in allowed:
            fail(dotted, f"must be one of {', '.join(map(str, allowed))}, got {v!r}{_nearest(v, allowed)}")
        return v
    if t == "vector3":
        if not isinstance(v, list) or len(v) != 3:
            fail(dotted, f"must be an array of 3 numbers, got {v!r}")
        return [_number(key, a, fail, dotted) for a in v]
    if t == "matrix3":
        if not (isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) and len(r) == 3 for r in v)):
            fail(dotted, f"must be 3 rows of 3 numbers (L[i][j] = du_i/dx_j), got {v!r}")
        return [[_number(key, a, fail, dotted) for a in r] for r in v]
    if t == "names":
        if not isinstance(v, list) or not all(isinstance(a, str) for a in v):
            fail(dotted, f"must be an array of strings, got {v!r}")
        allowed = key.allowed()
        if not v:
            fail(dotted, "must name at least one entry" + (f" of {', '.join(allowed)}" if allowed else ""))
        for a in v:
            if allowed is not None and a not in allowed:
                fail(dotted, f"unknown entry {a!r}{_nearest(a, allowed)}; valid: {', '.join(allowed)}")
        if len(set(v)) != len(v):
            fail(dotted, f"has repeated entries: {v!r}")
        return list(v)
    raise AssertionError(t)


def _fill(keys: dict, given: dict, fail, prefix: str) -> dict:
    out = {}
    for name, key in keys.items():
        dotted = prefix + name
        if name in given:
            out[name] = _coerce(key, given[name], fail, dotted)
        elif key.default is REQUIRED:
            fail(dotted, "is required" + (f" ({key.help})" if key.help else ""))
        elif key.default is not ABSENT:
            d = key.default
            out[name] = [list(r) for r in d] if key.type == "matrix3" else (list(d) if isinstance(d, (list, tuple)) else d)
    return out


def resolve(raw: dict, source: str = "<scene>") -> dict:
    """Validate ``raw`` (a parsed scene) and fill in every default.

    Returns ``{"kind": name, <key>: value, ..., <table>: {...}}`` in schema
    order; raises :class:`SceneError` before any work is done.
    """
    def fail(key, reason):
        raise SceneError(source, key, reason)

    if not isinstance(raw, dict):
        fail(None, "a scene is a TOML table")
    if "kind" not in raw:
        fail("kind", f"is required: one of {', '.join(kind_names())}")
    name = raw["kind"]
    kind = get_kind(name) if isinstance(name, str) else None
    if kind is None:
        names = kind_names()
        fail("kind", f"unknown kind {name!r}{_nearest(name, names)}; valid: {', '.join(names)}")
    valid_top = list(kind.keys) + list(kind.tables)
    for k, v in raw.items():
        if k == "kind":
            continue
        if k not in valid_top:
            fail(k, f"unknown key for kind {name!r}{_nearest(k, valid_top + _table_keys(kind))}")
        if k in kind.tables and not isinstance(v, dict):
            fail(k, f"must be a table [{k}], got {_type_name(v)}")
        if k in kind.keys and isinstance(v, dict):
            fail(k, f"is a key, not a table [{k}]")
    out = {"kind": name}
    out.update(_fill(kind.keys, raw, fail, ""))
    for t, keys in kind.tables.items():
        given = raw.get(t, {})
        for k in given:
            if k not in keys:
                where = [x for x, ks in kind.tables.items() if k in ks and x != t]
                hint = f" (it belongs in [{where[0]}])" if where else _nearest(k, list(keys))
                fail(f"{t}.{k}", f"unknown key in [{t}]{hint}")
        out[t] = _fill(keys, given, fail, f"{t}.")
    if kind.check is not None:
        kind.check(out, fail, raw)
    return out


def _table_keys(kind) -> list[str]:
    return [k for ks in kind.tables.values() for k in ks]


def load_resolved(path) -> dict:
    """:func:`load` then :func:`resolve`, errors naming ``path``."""
    return resolve(load(path), str(path))


# ---------------------------------------------------------------- TOML output
def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError("TOML has no non-finite floats here")
        r = repr(v)
        return r if any(c in r for c in ".en") else r + ".0"
    if isinstance(v, str):
        import json
        return json.dumps(v, ensure_ascii=False)   # a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(a) for a in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def dumps(resolved: dict, *, header: str | None = None) -> str:
    """A resolved scene as TOML; optional keys that are not set are listed as comments."""
    kind = get_kind(resolved["kind"])
    lines = []
    if header:
        lines += [f"# {h}" for h in header.splitlines()]
    lines.append(f"kind = {_toml_value(resolved['kind'])}")

    def block(keys, values):
        for name, key in keys.items():
            if name in values:
                lines.append(f"{name} = {_toml_value(values[name])}")
            else:
                lines.append(f"# {name}: not set" + (f" ({key.help})" if key.help else ""))

    block(kind.keys, resolved)
    for t, keys in kind.tables.items():
        values = resolved.get(t)
        if values is None:
            continue
        lines.append("")
        lines.append(f"[{t}]")
        block(keys, values)
    return "\n".join(lines) + "\n"
