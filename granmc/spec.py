"""One typed specification of every input: :class:`Input` and :class:`Spec`.

A problem kind (a homogeneous state, a Couette problem, a DEM case, ...) is
described once, next to its physics, by a :class:`Spec`: an ordered tuple of
:class:`Input` entries (name, type, default, allowed range or choices, unit,
one-line help, the scene table it sits in) plus the kind's cross-input rules
(``check``) and the constructor of its typed problem object (``build``).
Everything else is generated from it:

* the ``granmc`` flags (:mod:`granmc.cli.args`) -- ``Input.flag``;
* the scene keys, their validation and ``--dry-run`` TOML
  (:mod:`granmc.scenes`) -- :meth:`Spec.resolve`, :meth:`Spec.dumps`;
* the sweepable parameters and their columns (:mod:`granmc.sweeps`) --
  ``Input.dest``, :meth:`Spec.resolve_flat`;
* the tables of keys in the docs -- :meth:`Spec.markdown`.

So a bad value gets one message body from every route (``nu must be in (0,
1), got 1.5``); a scene prefixes the file name.  This module is in the base
layer: it imports nothing of granmc but :mod:`granmc.errors`, and nothing
heavy (the command line's ``--help`` imports it).

Values
------
An input's value is typed: ``float``, ``int`` (an integral float, ``201.0``
or ``1e3``, is taken as that integer, as the Python functions take it),
``count`` (an ``int`` whose sweep values are read as numbers, ``1e6``),
``bool``, ``str``, ``vector3`` (3 floats), ``matrix3`` (3 rows of 3 floats, ``L[i][j] = du_i/dx_j``) or ``names`` (a
list of words).  :func:`coerce` takes a TOML/JSON/Python value or the text a
user typed on the command line (``"0,0,0.1"``, ``"0,0,0.2;0,0,0;0,0,0"``,
``"P_xz,gamma"``, ``"1e6"``) and returns the typed value or calls ``fail``.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["Input", "Spec", "REQUIRED", "ABSENT", "TYPES", "coerce", "nearest", "range_text",
           "toml_value"]


class _Marker:
    def __init__(self, name):
        self.name = name

    def __repr__(self):
        return self.name


REQUIRED = _Marker("REQUIRED")   # no default: it must be given
ABSENT = _Marker("ABSENT")       # optional: absent unless given (no default value)

TYPES = ("float", "int", "count", "bool", "str", "vector3", "matrix3", "names")


def range_text(lo, hi, lo_open=False, hi_open=False) -> str:
    """``(0, 1)``, ``[0, inf)``: the interval an input must lie in."""
    lb = "(" if (lo_open or lo is None) else "["
    rb = ")" if (hi_open or hi is None) else "]"
    a = "-inf" if lo is None else f"{lo:g}"
    b = "inf" if hi is None else f"{hi:g}"
    return f"{lb}{a}, {b}{rb}"


@dataclass(frozen=True)
class Input:
    """One input of a problem kind.

    Parameters
    ----------
    name : str
        The scene key (inside ``table`` when given) and, unless ``dest`` says
        otherwise, the Python name, the sweep parameter and the JSON key.
    type : str
        One of :data:`TYPES`.
    default :
        The value when not given; :data:`REQUIRED` (must be given) or
        :data:`ABSENT` (optional, no value unless given).
    help : str
        One line for ``--help``, the scene's ``--dry-run`` and the docs.
    lo, hi, lo_open, hi_open :
        Bounds of a number (open ends with ``*_open``).
    choices : tuple or callable, optional
        Allowed words of a ``str`` (or the entries of ``names``); a callable
        returns them (evaluated when needed, so no heavy import at start-up).
    table : str, optional
        The scene table the key sits in (``"accuracy"``), None at top level.
    dest : str, optional
        The flat name: Python keyword, sweep parameter, CLI destination;
        defaults to ``name``.  Unique within a spec.
    flag : str, optional
        The command-line flag; defaults to ``"--" + dest`` with ``_`` -> ``-``.
    unit : str
        The unit in reduced units (m = sigma = 1), e.g. ``"sigma"``.
    sweep : bool
        Whether a sweep may vary it (a seed or a plot file may not: a sweep
        gives every point its own seed).
    cli : bool
        Whether the command has a flag for it.
    """

    name: str
    type: str
    default: Any = ABSENT
    help: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | Callable[[], tuple] | None = None
    table: str | None = None
    dest: str | None = None
    flag: str | None = None
    unit: str = ""
    sweep: bool = True
    cli: bool = True

    def __post_init__(self):
        if self.type not in TYPES:
            raise ValueError(f"unknown input type {self.type!r}")
        if self.dest is None:
            object.__setattr__(self, "dest", self.name)
        if self.flag is None:
            object.__setattr__(self, "flag", "--" + self.dest.replace("_", "-"))

    @property
    def key(self) -> str:
        """The dotted scene key: ``name`` or ``table.name``."""
        return f"{self.table}.{self.name}" if self.table else self.name

    def allowed(self) -> tuple | None:
        c = self.choices
        return tuple(c()) if callable(c) else c

    def range_text(self) -> str:
        return range_text(self.lo, self.hi, self.lo_open, self.hi_open)

    def default_text(self) -> str:
        d = self.default
        if d is REQUIRED:
            return "required"
        if d is ABSENT:
            return "not set"
        if self.type == "vector3":
            return ",".join(f"{x:g}" for x in d)
        if self.type == "matrix3":
            return ";".join(",".join(f"{x:g}" for x in r) for r in d)
        if self.type == "bool":
            return "true" if d else "false"
        return f"{d:g}" if isinstance(d, float) else str(d)

    def allowed_text(self) -> str:
        if self.type in ("float", "int", "count"):
            return "" if self.lo is None and self.hi is None else self.range_text()
        a = self.allowed()
        return ", ".join(a) if a else ""


def nearest(name, valid) -> str:
    """`` (did you mean 'x'?)`` for the closest valid name, or ``""``."""
    near = difflib.get_close_matches(str(name), list(valid), n=1, cutoff=0.6)
    return f" (did you mean {near[0]!r}?)" if near else ""


def _type_name(v) -> str:
    return {bool: "a boolean", int: "an integer", float: "a float", str: "a string",
            list: "an array", dict: "a table"}.get(type(v), type(v).__name__)


def _float(v, fail, key):
    if isinstance(v, str):
        try:
            return float(v.strip())
        except ValueError:
            fail(key, f"must be a number, got {v!r}")
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        fail(key, f"must be a number, got {_type_name(v)} {v!r}")
    return float(v)


def _finite(x, fail, key, shown):
    if not math.isfinite(x):
        fail(key, f"must be finite, got {shown}")
    return x


def _shown(v) -> str:
    return v.strip() if isinstance(v, str) else (f"{v:g}" if isinstance(v, float) else repr(v))


def coerce(inp: Input, v, fail, key: str | None = None, *, text: bool = True):
    """The typed value of ``v`` for ``inp`` (a TOML/JSON/Python value, or, with
    ``text``, the text typed on the command line); ``fail(key, reason)`` on bad
    input.  A scene (``text=False``) must give numbers as numbers."""
    key = inp.key if key is None else key
    t = inp.type
    if isinstance(v, str) and not text and t != "str":
        fail(key, f"must be {_EXPECTED[t]}, got a string {v!r}")
    if t == "float":
        x = _finite(_float(v, fail, key), fail, key, _shown(v))
        lo, hi = inp.lo, inp.hi
        if (lo is not None and (x < lo or (inp.lo_open and x == lo))) or (
                hi is not None and (x > hi or (inp.hi_open and x == hi))):
            fail(key, f"must be in {inp.range_text()}, got {_shown(v)}")
        return x
    if t in ("int", "count"):
        if isinstance(v, bool):
            fail(key, f"must be an integer, got {_type_name(v)} {v!r}")
        if isinstance(v, str):
            text = v.strip()
            try:
                v = int(text)
            except ValueError:
                try:
                    x = float(text)
                except ValueError:
                    fail(key, f"must be an integer, got {text!r}")
                if math.isfinite(x) and x.is_integer():
                    v = int(x)
                else:
                    fail(key, f"must be an integer, got {text!r}")
        if isinstance(v, float) and math.isfinite(v) and v.is_integer():
            v = int(v)
        if not isinstance(v, int):
            fail(key, f"must be an integer, got {_type_name(v)} {v!r}")
        if (inp.lo is not None and v < inp.lo) or (inp.hi is not None and v > inp.hi):
            rng = f">= {inp.lo:g}" if inp.hi is None else f"in [{inp.lo:g}, {inp.hi:g}]"
            fail(key, f"must be an integer {rng}, got {v}")
        return int(v)
    if t == "bool":
        if isinstance(v, str) and v.strip().lower() in ("true", "false", "1", "0"):
            return v.strip().lower() in ("true", "1")
        if not isinstance(v, bool):
            fail(key, f"must be true or false, got {_type_name(v)} {v!r}")
        return v
    if t == "str":
        if not isinstance(v, str):
            fail(key, f"must be a string, got {_type_name(v)} {v!r}")
        allowed = inp.allowed()
        if allowed is not None and v not in allowed:
            fail(key, f"must be one of {', '.join(map(str, allowed))}, got {v!r}{nearest(v, allowed)}")
        return v
    if t == "vector3":
        text = v
        if isinstance(v, str):
            v = [p.strip() for p in v.split(",")]
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            fail(key, f"must be 3 numbers (x,y,z), got {text!r}")
        return [_finite(_float(a, fail, key), fail, key, _shown(a)) for a in v]
    if t == "matrix3":
        text = v
        if isinstance(v, str):
            v = [[p.strip() for p in r.split(",")] for r in v.split(";")]
        if not (isinstance(v, (list, tuple)) and len(v) == 3
                and all(isinstance(r, (list, tuple)) and len(r) == 3 for r in v)):
            fail(key, f"must be 3 rows of 3 numbers (L[i][j] = du_i/dx_j; on the command line "
                      f"rows separated by ';'), got {text!r}")
        return [[_finite(_float(a, fail, key), fail, key, _shown(a)) for a in r] for r in v]
    if t == "names":
        if isinstance(v, str):
            v = [p.strip() for p in v.split(",")]
        if not isinstance(v, (list, tuple)) or not all(isinstance(a, str) for a in v):
            fail(key, f"must be an array of strings, got {v!r}")
        allowed = inp.allowed()
        if not v:
            fail(key, "must name at least one entry" + (f" of {', '.join(allowed)}" if allowed else ""))
        for a in v:
            if allowed is not None and a not in allowed:
                fail(key, f"unknown entry {a!r}{nearest(a, allowed)}; valid: {', '.join(allowed)}")
        if len(set(v)) != len(v):
            fail(key, f"has repeated entries: {list(v)!r}")
        return list(v)
    raise AssertionError(t)


_EXPECTED = {"float": "a number", "int": "an integer", "count": "an integer", "bool": "true or false",
             "vector3": "an array of 3 numbers", "matrix3": "3 rows of 3 numbers",
             "names": "an array of strings"}


def _copy_default(inp: Input):
    d = inp.default
    if inp.type == "matrix3":
        return [list(r) for r in d]
    return list(d) if isinstance(d, (list, tuple)) else d


def toml_value(v) -> str:
    """A value as TOML text."""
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
        return "[" + ", ".join(toml_value(a) for a in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


@dataclass
class Spec:
    """The specification of one problem kind.

    Attributes
    ----------
    kind : str
        The scene ``kind`` and the sweep's base kind.
    inputs : tuple of Input
        Every input, in the order ``--dry-run`` and ``--help`` list them.
    help : str
        One line for ``granmc run --help``, ``granmc list`` and the docs.
    check : callable(resolved, fail, given), optional
        The kind's rules across inputs, on a resolved (nested) scene dict;
        calls ``fail(key, reason)`` (which raises).  May fill derived values
        in place (e.g. ``nu_max`` of the g0 model).  ``given`` is the set of
        dotted keys the user gave.
    build : callable(resolved) -> problem
        The typed problem object (with ``run()``).
    command : str, optional
        The ``granmc`` subcommand with these flags (None: scene only).
    """

    kind: str
    inputs: tuple
    help: str = ""
    check: Callable | None = None
    build: Callable | None = None
    command: str | None = None
    tables: tuple = field(init=False)

    def __post_init__(self):
        self.inputs = tuple(self.inputs)
        dests = [i.dest for i in self.inputs]
        keys = [i.key for i in self.inputs]
        if len(set(dests)) != len(dests) or len(set(keys)) != len(keys):
            raise ValueError(f"spec {self.kind!r}: repeated input names")
        if "kind" in keys:
            raise ValueError("'kind' is reserved")
        self.tables = tuple(dict.fromkeys(i.table for i in self.inputs if i.table))

    # ------------------------------------------------------------ lookups
    def by_dest(self) -> dict:
        return {i.dest: i for i in self.inputs}

    def by_key(self) -> dict:
        return {i.key: i for i in self.inputs}

    def top(self) -> list:
        return [i for i in self.inputs if i.table is None]

    def table(self, name) -> list:
        return [i for i in self.inputs if i.table == name]

    # ------------------------------------------------------------ resolving
    def resolve(self, raw: dict, fail, *, text: bool = False) -> dict:
        """Validate a nested scene dict (``{key: v, table: {key: v}}``, without
        ``kind``) and fill in every default; run :attr:`check`.  Returns
        ``{"kind": kind, ...}`` in spec order."""
        heads = list(dict.fromkeys(t.split(".")[0] for t in self.tables))
        valid_top = [i.name for i in self.top()] + heads
        all_names = valid_top + [i.name for i in self.inputs if i.table]
        for k, v in raw.items():
            if k == "kind":
                continue
            if k not in valid_top:
                where = [i.table for i in self.inputs if i.table and i.name == k]
                hint = (f" (it belongs in [{where[0]}])" if where else nearest(k, all_names))
                fail(k, f"unknown key for kind {self.kind!r}{hint}")
            if k in heads and not isinstance(v, dict):
                fail(k, f"must be a table [{k}], got {_type_name(v)}")
            if k not in heads and isinstance(v, dict):
                fail(k, f"is a key, not a table [{k}]")
        for t in self.tables:
            names = [i.name for i in self.table(t)]
            subs = [u[len(t) + 1:] for u in self.tables if u.startswith(t + ".")]
            for k, v in _sub(raw, t).items():
                if k in subs:
                    if not isinstance(v, dict):
                        fail(f"{t}.{k}", f"must be a table [{t}.{k}], got {_type_name(v)}")
                    continue
                if k not in names:
                    top = [i.name for i in self.top()]
                    hint = (" (it is a top-level key, not in a table)" if k in top
                            else nearest(k, names + subs))
                    fail(f"{t}.{k}", f"unknown key in [{t}]{hint}")
        out = {"kind": self.kind}
        given = set()
        for t in (None,) + self.tables:
            src = raw if t is None else _sub(raw, t)
            dst = out if t is None else _ensure(out, t)
            for inp in (self.top() if t is None else self.table(t)):
                if inp.name in src:
                    dst[inp.name] = coerce(inp, src[inp.name], fail, text=text)
                    given.add(inp.key)
                elif inp.default is REQUIRED:
                    fail(inp.key, "is required" + (f" ({inp.help})" if inp.help else ""))
                elif inp.default is not ABSENT:
                    dst[inp.name] = _copy_default(inp)
        if self.check is not None:
            self.check(out, fail, given)
        return out

    def nest(self, flat: dict) -> dict:
        """``{dest: value}`` -> the nested scene dict (values untouched; None
        means not given)."""
        out = {}
        by = self.by_dest()
        for d, v in flat.items():
            if v is None:
                continue
            inp = by[d]
            (out if inp.table is None else _ensure(out, inp.table))[inp.name] = v
        return out

    def flatten(self, resolved: dict) -> dict:
        """A resolved scene dict -> ``{dest: value}`` (absent inputs left out)."""
        out = {}
        for inp in self.inputs:
            src = resolved if inp.table is None else _sub(resolved, inp.table)
            if inp.name in src:
                out[inp.dest] = src[inp.name]
        return out

    def resolve_flat(self, flat: dict, fail) -> dict:
        """:meth:`resolve` of ``{dest: value}`` (the command line, a sweep point)."""
        return self.resolve(self.nest(flat), fail, text=True)

    def problem(self, resolved: dict):
        """The typed problem object of a resolved scene dict."""
        return self.build(resolved)

    # ------------------------------------------------------------ rendering
    def dumps(self, resolved: dict, *, header: str | None = None) -> str:
        """A resolved scene as TOML; optional inputs that are not set are comments."""
        lines = [f"# {h}" for h in header.splitlines()] if header else []
        lines.append(f"kind = {toml_value(resolved['kind'])}")
        for t in (None,) + self.tables:
            values = resolved if t is None else _sub(resolved, t, None)
            if values is None:
                continue
            if t is not None:
                lines += ["", f"[{t}]"]
            for inp in (self.top() if t is None else self.table(t)):
                if inp.name in values:
                    lines.append(f"{inp.name} = {toml_value(values[inp.name])}")
                else:
                    lines.append(f"# {inp.name}: not set" + (f" ({inp.help})" if inp.help else ""))
        return "\n".join(lines) + "\n"

    def command_line(self, resolved: dict) -> list[str] | None:
        """The equivalent ``granmc`` command of a resolved scene, for printing
        only (nothing parses it back)."""
        if self.command is None:
            return None
        argv = [self.command]
        for d, v in self.flatten(resolved).items():
            inp = self.by_dest()[d]
            if not inp.cli:
                continue
            if inp.type == "bool":
                if v:
                    argv.append(inp.flag)
                continue
            argv.append(f"{inp.flag}={_cli_text(inp, v)}")
        return argv

    def markdown(self) -> str:
        """The table of inputs (for the docs: generated, never copied)."""
        rows = ["| scene key | flag | type | default | allowed | meaning |",
                "|---|---|---|---|---|---|"]
        for i in self.inputs:
            flag = f"`{i.flag}`" if i.cli else "(scene only)"
            allowed = i.allowed_text().replace("|", "\\|")
            unit = f" [{i.unit}]" if i.unit else ""
            rows.append(f"| `{i.key}` | {flag} | {i.type} | {i.default_text()} | {allowed} | "
                        f"{i.help}{unit}{'' if i.sweep else ' (not swept)'} |")
        return "\n".join(rows)


_EMPTY = object()


def _sub(d: dict, table: str, missing=_EMPTY):
    """The dict at a dotted table path (``"wall.bottom"``), or ``missing`` (an
    empty dict unless given) when a part is absent."""
    for part in table.split("."):
        if not isinstance(d, dict) or part not in d:
            return {} if missing is _EMPTY else missing
        d = d[part]
    return d


def _ensure(d: dict, table: str) -> dict:
    for part in table.split("."):
        d = d.setdefault(part, {})
    return d


def _cli_text(inp: Input, v) -> str:
    if inp.type == "vector3":
        return ",".join(repr(float(a)) for a in v)
    if inp.type == "matrix3":
        return ";".join(",".join(repr(float(a)) for a in r) for r in v)
    if inp.type == "names":
        return ",".join(v)
    if isinstance(v, float):
        return repr(v)
    return str(v)
