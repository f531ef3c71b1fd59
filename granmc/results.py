"""The layout of the ten collision-integral outputs, defined once.

Every layer that stores P (28), q (30) and gamma (32) as a flat vector uses
this order: the six independent components of the symmetric P, the three of q,
then gamma.
"""
from __future__ import annotations

import numpy as np

__all__ = ["OUTPUT_NAMES", "NOUT", "P_INDEX", "flatten", "sym_to_tensor", "jsonable", "Result"]

from .names import OUTPUT_NAMES  # noqa: E402  (the words live in granmc.names)
NOUT = len(OUTPUT_NAMES)
# (i, j) of P for the first six entries
P_INDEX = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def flatten(P, q, gamma) -> np.ndarray:
    """(P 3x3, q 3, gamma) -> length-10 vector in ``OUTPUT_NAMES`` order."""
    P = np.asarray(P, dtype=float)
    return np.array([*(P[i, j] for i, j in P_INDEX), *np.asarray(q, dtype=float), float(gamma)])


def sym_to_tensor(v6) -> np.ndarray:
    """(xx, yy, zz, xy, xz, yz) -> symmetric 3x3."""
    xx, yy, zz, xy, xz, yz = v6
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=float)


# --------------------------------------------------------------------------
# The result protocol
# --------------------------------------------------------------------------
def jsonable(x):
    """Convert numpy arrays/scalars, tuples and records into strict-JSON values
    (non-finite floats become ``None``; objects with ``to_dict`` are expanded)."""
    import math

    if hasattr(x, "to_dict") and not isinstance(x, type):
        return jsonable(x.to_dict())
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (np.floating, float)):
        f = float(x)
        return f if math.isfinite(f) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


class Result:
    """The protocol every granmc result follows.

    A result has

    * named components, ``components() -> {name: (value, stderr)}``, where
      ``stderr`` is ``None`` for a deterministic number (a closed form) and an
      error estimate for a quadrature or Monte Carlo value;
    * ``inputs``: a dict of the inputs that produced it;
    * ``warnings``: a list of :class:`~granmc.errors.WarningRecord`, empty when
      all is well;
    * ``to_dict()``: a JSON-ready dict with at least ``inputs`` and
      ``warnings`` (as ``{"code", "message", ...}`` dicts).

    Subclasses implement :meth:`components`, :meth:`_payload` (the
    result-specific keys of ``to_dict``) and provide ``inputs`` and
    ``warnings`` attributes.
    """

    def components(self) -> dict:
        raise NotImplementedError

    def _payload(self) -> dict:
        raise NotImplementedError

    @property
    def warning_codes(self) -> list[str]:
        return [w.code for w in self.warnings]

    def to_dict(self) -> dict:
        d = dict(self._payload())
        d["inputs"] = self.inputs
        d["warnings"] = [w.to_dict() for w in self.warnings]
        return jsonable(d)

    def __repr__(self) -> str:
        """One line: the scalar fields, arrays by their shape, the warnings by their codes
        (a profile's 201 points belong in ``to_dict()``, not on the console)."""
        import dataclasses
        names = ([f.name for f in dataclasses.fields(self) if f.repr]
                 if dataclasses.is_dataclass(self) else list(vars(self)))
        parts = []
        for k in names:
            if k in ("inputs", "warnings"):
                continue
            v = getattr(self, k, None)
            if isinstance(v, np.ndarray) and v.ndim > 0:
                if v.size <= 9:
                    txt = np.array2string(v, precision=6, separator=', ', max_line_width=10 ** 6)
                    parts.append(f"{k}={' '.join(txt.split())}")
                else:
                    parts.append(f"{k}=<array {'x'.join(map(str, v.shape))}>")
            elif isinstance(v, (bool, int, float, str, np.floating, np.integer)) or v is None:
                parts.append(f"{k}={v:.6g}" if isinstance(v, (float, np.floating)) else f"{k}={v!r}")
            elif isinstance(v, (list, tuple, dict)):
                parts.append(f"{k}=<{type(v).__name__} of {len(v)}>")
        parts.append(f"warnings={self.warning_codes}")
        return f"{type(self).__name__}({', '.join(parts)})"


# --------------------------------------------------------------------------
# A problem's run: the result plus its record
# --------------------------------------------------------------------------
from dataclasses import dataclass as _dataclass, field as _field  # noqa: E402


@_dataclass
class Run:
    """What :meth:`granmc.problem.Problem.run` returns: the result and its record.

    Attributes
    ----------
    kind : str
        The problem kind (``"state"``, ``"couette"``, ...).
    result : Result
        The physics result (an Estimate, a CouetteResult, a DEM result).
    payload : dict
        Its JSON object (``result.to_dict()`` plus anything the kind adds).
    text : str
        Its text table.
    method, computed, skipped :
        What was done and why, and what was skipped and why (each entry with
        ``name`` and ``reason``): only what the case needs is computed.
    warnings : list of WarningRecord
        The result's warnings, with the validity report.
    scene : dict
        The resolved inputs (a scene dict).
    command : list of str or None
        The equivalent ``granmc`` command, for printing only.
    """

    kind: str
    result: object
    payload: dict
    text: str
    method: dict = _field(default_factory=dict)
    computed: list = _field(default_factory=list)
    skipped: list = _field(default_factory=list)
    warnings: list = _field(default_factory=list)
    scene: dict = _field(default_factory=dict)
    command: list | None = None

    def command_text(self) -> str | None:
        if not self.command:
            return None
        import shlex
        return "granmc " + shlex.join(self.command)

    def record(self) -> dict:
        return {"scene": self.scene, "method": self.method, "computed": self.computed,
                "skipped": self.skipped, "warnings": [w.to_dict() for w in self.warnings],
                "command": self.command_text()}

    def to_dict(self, record: bool = True) -> dict:
        """JSON-ready: the payload, plus the record when ``record``."""
        d = dict(self.payload)
        d["warnings"] = [w.to_dict() for w in self.warnings]
        if record:
            d.update(self.record())
        return jsonable(d)

    def record_text(self) -> str:
        lines = [f"scene     kind {self.scene.get('kind', self.kind)}",
                 "method    " + ", ".join(f"{k} {v}" for k, v in self.method.items() if v is not None)]
        for title, entries in (("computed", self.computed), ("skipped", self.skipped)):
            for i, e in enumerate(entries):
                lines.append(f"{title if i == 0 else '':<9} {e['name']}: {e['reason']}")
        lines.append(f"warnings  {len(self.warnings)}" + ("".join(f"\n          [{w.code}] {w.message}"
                                                                for w in self.warnings)))
        if self.command:
            lines.append("command   " + self.command_text())
        return "\n".join(lines)
