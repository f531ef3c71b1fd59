"""Sweep grids: SPEC parsing, gradient-component addressing, the product order.

SPEC syntax (one per swept parameter)
-------------------------------------
``a:b:n``       n points from a to b, both ends included, evenly spaced;
``log:a:b:n``   n points from a to b, geometrically spaced (a, b > 0);
``a,b,c``       an explicit list (also of words, for a choice like ``--sampler``);
``a``           one value: a fixed parameter, not a grid axis.

Values as written
-----------------
A range point is the *exact* value the SPEC denotes, rounded once to the
nearest double: ``a + k (b - a)/(n - 1)`` in rational arithmetic from the
decimal text of ``a`` and ``b`` (``a (b/a)^(k/(n-1))`` in 50-digit decimal
arithmetic for ``log:``).  So ``0.1:0.2:3`` stores 0.15, not
``numpy.linspace``'s 0.15000000000000002 (which rounds at each step), and
``log:2:32:5`` stores 8, not ``numpy.geomspace``'s 7.999999999999999: a point
whose exact value is a short decimal is stored as that decimal, and
``--where nu=0.15`` finds it.  A point with no short decimal (``0:1:4`` gives thirds) is the
double nearest to it.  Rounding never merges two points: distinct exact values
that would round to the same double are an :class:`~granmc.errors.InputError`.

Gradient components
-------------------
One entry of a gradient is a parameter of its own, named with a dot and the
axis letters: ``grad_u.ij`` is ``L[i][j] = du_i/dx_j`` (``i, j`` in ``x, y, z``,
so ``grad_u.xz`` is the simple-shear rate, the same entry as ``shear``);
``grad_T.k`` and ``grad_nu.k`` are components of the temperature and
solid-fraction gradients.  On the command line they are ``--grad-u.xz``,
``--grad-T.z``, ``--grad-nu.x``.

Order
-----
The grid is the Cartesian product of the axes in the order they were given,
the **last axis varying fastest** (row-major, as ``itertools.product``).
Point ``i`` is the ``i``-th tuple of that product; its seed depends on ``i``
only (see :func:`point_seed`), so reordering the axes is a different sweep.
"""
from __future__ import annotations

import itertools
import math
from decimal import Decimal, localcontext
from fractions import Fraction

import numpy as np

from ..errors import InputError

__all__ = ["parse_spec", "range_values", "AXES", "component_names",
           "component_index", "product", "point_seed", "grid_size"]

AXES = "xyz"
#: vector/matrix inputs whose entries can be addressed, with their rank
COMPONENT_BASES = {"grad_u": 2, "grad_T": 1, "grad_nu": 1}
MAX_POINTS = 10_000_000


def component_names(base: str) -> list[str]:
    """``"grad_u"`` -> ``["grad_u.xx", "grad_u.xy", ..., "grad_u.zz"]``."""
    rank = COMPONENT_BASES[base]
    return [f"{base}.{''.join(t)}" for t in itertools.product(AXES, repeat=rank)]


def component_index(name: str) -> tuple[str, tuple[int, ...]]:
    """``"grad_u.xz"`` -> ``("grad_u", (0, 2))``; ``"grad_T.z"`` -> ``("grad_T", (2,))``."""
    base, _, axes = name.partition(".")
    if base not in COMPONENT_BASES or len(axes) != COMPONENT_BASES[base] or any(a not in AXES for a in axes):
        raise InputError(f"{name!r} is not a gradient component; use grad_u.ij, grad_T.k or grad_nu.k "
                         f"with i, j, k in x, y, z")
    return base, tuple(AXES.index(a) for a in axes)


def _number(name: str, text: str, kind: type) -> float | int:
    try:
        x = float(text)
    except ValueError:
        raise InputError(f"--{name}: {text!r} is not a number") from None
    if not math.isfinite(x):
        raise InputError(f"--{name}: values must be finite, got {text!r}")
    if kind is int:
        if not x.is_integer():
            raise InputError(f"--{name} must be an integer, got {text!r}")
        return int(x)
    return x


def parse_spec(name: str, text: str, kind: type = float, choices=None) -> list:
    """Parse one SPEC into its list of values (see the module docstring).

    Parameters
    ----------
    name : str
        Parameter name, for error messages.
    text : str
        The SPEC.
    kind : {float, int, str}
        Value type.  ``int`` values of a range must come out integral.
    choices : sequence of str, optional
        Allowed words for ``kind=str``.

    Returns
    -------
    list
        One value: a fixed parameter.  More: a grid axis.
    """
    text = str(text).strip()
    if not text:
        raise InputError(f"--{name}: empty SPEC; use a:b:n, log:a:b:n or a,b,c")
    if kind is str:
        vals = [v.strip() for v in text.split(",")]
        for v in vals:
            if choices is not None and v not in choices:
                raise InputError(f"--{name} must be one of {', '.join(choices)}, got {v!r}")
        return _no_repeats(name, vals)
    parts = text.split(":")
    if len(parts) > 1:
        log = parts[0].strip().lower() == "log"
        if log:
            parts = parts[1:]
        if len(parts) != 3:
            raise InputError(f"--{name}: range SPEC must be a:b:n or log:a:b:n, got {text!r}")
        a, b = (_number(name, p, float) for p in parts[:2])
        n = _number(name, parts[2], float)
        if not float(n).is_integer() or not 1 <= n <= MAX_POINTS:
            raise InputError(f"--{name}: n in a:b:n must be an integer in [1, {MAX_POINTS}], got {parts[2]!r}")
        n = int(n)
        if n == 1 and a != b:
            raise InputError(f"--{name}: a:b:1 needs a == b (one point), got {text!r}")
        if log and (a <= 0 or b <= 0):
            raise InputError(f"--{name}: log:a:b:n needs a, b > 0, got {text!r}")
        vals = range_values(name, parts[0].strip(), parts[1].strip(), n, log=log)
        if kind is int:
            if not all(v.is_integer() for v in vals):
                raise InputError(f"--{name} must be an integer; {text!r} gives non-integral points")
            vals = [int(v) for v in vals]
        return _no_repeats(name, vals)
    return _no_repeats(name, [_number(name, p.strip(), kind) for p in text.split(",")])


def _exact(text: str) -> Fraction:
    """The exact rational value of a decimal number's text (``"0.1"`` -> 1/10)."""
    try:
        return Fraction(text)
    except (ValueError, ZeroDivisionError):          # a spelling float() takes and Fraction not
        return Fraction(float(text))


def range_values(name: str, a: str, b: str, n: int, log: bool = False) -> list[float]:
    """The points of ``a:b:n`` (or ``log:a:b:n``), each the double nearest to
    its exact value (see "Values as written" in the module docstring).

    Parameters
    ----------
    name : str
        Parameter name, for error messages.
    a, b : str
        The endpoints as written (decimal text); both are points.
    n : int
        Number of points (>= 1; ``n = 1`` needs ``a == b``).
    log : bool
        Geometric spacing (``a, b > 0``).
    """
    fa, fb = _exact(a), _exact(b)
    if n == 1:
        return [float(fa)]
    if not log:
        step = (fb - fa) / (n - 1)
        vals = [float(fa + k * step) for k in range(n)]   # Fraction -> float rounds once
    else:
        with localcontext() as ctx:
            ctx.prec = 50
            da = Decimal(fa.numerator) / Decimal(fa.denominator)
            db = Decimal(fb.numerator) / Decimal(fb.denominator)
            ratio = (db / da).ln()
            vals = [float(da)] + [float(da * (ratio * k / (n - 1)).exp()) for k in range(1, n - 1)] \
                + [float(db)]
    if len(set(vals)) != n:
        raise InputError(f"--{name}: {'log:' if log else ''}{a}:{b}:{n} has points closer than "
                         f"the resolution of a double; use fewer points")
    return vals


def _digest(definition: dict) -> str:
    import hashlib
    import json
    text = json.dumps(definition, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def _no_repeats(name, vals):
    if len(set(vals)) != len(vals):
        raise InputError(f"--{name}: the SPEC repeats a value ({vals}); every grid point must differ")
    return vals


def grid_size(axes) -> int:
    return math.prod(len(v) for _, v in axes)


def product(axes):
    """Yield ``(i, {name: value})`` over the product of ``axes`` (a list of
    ``(name, values)``), last axis fastest."""
    names = [n for n, _ in axes]
    for i, combo in enumerate(itertools.product(*(v for _, v in axes))):
        yield i, dict(zip(names, combo))


def point_seed(sweep_seed: int, i: int) -> int:
    """Seed of point ``i``: the first 64-bit word of
    ``SeedSequence(sweep_seed, spawn_key=(i,))`` (= ``SeedSequence(sweep_seed).spawn(i+1)[i]``),
    shifted to 63 bits so that it is a non-negative int64 in any file format."""
    ss = np.random.SeedSequence(int(sweep_seed), spawn_key=(int(i),))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


FORMAT = 1


class Point:
    """One grid point: its index, the resolved parameters (base + swept) and its seed."""

    __slots__ = ("index", "params", "swept", "seed")

    def __init__(self, index: int, params: dict, swept: dict, seed: int):
        self.index, self.params, self.swept, self.seed = index, params, swept, seed

    def __repr__(self):
        return f"Point({self.index}, {self.swept}, seed={self.seed})"


class Sweep:
    """A sweep definition: ``(kind, base, axes, seed)`` -> points.

    Parameters
    ----------
    kind : str
        The runner kind (``"state"``, ``"couette"``, or one registered later).
    base : dict
        Every fixed parameter, resolved (defaults included), JSON-able.
    axes : list of (name, values)
        The grid axes in their order (last fastest).
    seed : int
        The sweep seed (>= 0).

    The :attr:`digest` (SHA-256 of the canonical JSON of all four) identifies
    the study: a file written for one digest never takes rows of another.
    """

    def __init__(self, kind: str, base: dict, axes, seed: int = 0):
        from ..theory.state import check_int
        self.kind = str(kind)
        self.base = dict(base)
        self.axes = [(str(n), list(v)) for n, v in axes]
        self.seed = check_int("seed", seed, 0, accept_float=True)
        names = [n for n, _ in self.axes]
        if len(set(names)) != len(names):
            raise InputError(f"a parameter is swept twice: {names}")
        clash = set(names) & set(self.base)
        if clash:
            raise InputError(f"{sorted(clash)} are both fixed and swept")
        if grid_size(self.axes) > MAX_POINTS:
            raise InputError(f"the grid has {grid_size(self.axes)} points; at most {MAX_POINTS}")

    @property
    def swept_names(self) -> list[str]:
        return [n for n, _ in self.axes]

    def __len__(self) -> int:
        return grid_size(self.axes)

    def definition(self) -> dict:
        return {"format": FORMAT, "kind": self.kind, "base": self.base,
                "axes": [[n, v] for n, v in self.axes], "seed": self.seed}

    @property
    def digest(self) -> str:
        return _digest(self.definition())

    def point(self, i: int, swept: dict | None = None) -> Point:
        if swept is None:
            swept = dict(zip(self.swept_names, next(itertools.islice(
                itertools.product(*(v for _, v in self.axes)), i, None))))
        return Point(i, {**self.base, **swept}, swept, point_seed(self.seed, i))

    def points(self):
        """All points, in grid order."""
        for i, swept in product(self.axes):
            yield self.point(i, swept)
