"""The layout of the ten collision-integral outputs, defined once.

Every layer that stores P (28), q (30) and gamma (32) as a flat vector uses
this order: the six independent components of the symmetric P, the three of q,
then gamma.
"""
from __future__ import annotations

import numpy as np

__all__ = ["OUTPUT_NAMES", "NOUT", "P_INDEX", "flatten", "unflatten", "sym_to_tensor", "jsonable", "Result"]

OUTPUT_NAMES = ("P_xx", "P_yy", "P_zz", "P_xy", "P_xz", "P_yz", "q_x", "q_y", "q_z", "gamma")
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


def unflatten(v) -> tuple[np.ndarray, np.ndarray, float]:
    """Length-10 vector -> (P 3x3 symmetric, q 3, gamma)."""
    v = np.asarray(v, dtype=float)
    return sym_to_tensor(v[:6]), v[6:9].copy(), float(v[9])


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
