"""The layout of the ten collision-integral outputs, defined once.

Every layer that stores P (28), q (30) and gamma (32) as a flat vector uses
this order: the six independent components of the symmetric P, the three of q,
then gamma.
"""
from __future__ import annotations

import numpy as np

__all__ = ["OUTPUT_NAMES", "NOUT", "P_INDEX", "flatten", "unflatten", "sym_to_tensor"]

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
