"""The binary collision rule of smooth, inelastic, identical spheres, eqs (1)-(6).

k is the unit vector from the centre of particle 1 to that of particle 2 at
contact, c12 = c1 - c2, and a collision is impending when k . c12 > 0.  With the
restitution law (3), (k . c12') = -e (k . c12), the impulse (4) gives

    c1' = c1 - (1/2)(1+e)(k . c12) k       (5)
    c2' = c2 + (1/2)(1+e)(k . c12) k       (6)

Every collision integral in granmc is evaluated from these post-collision
velocities; no printed energy shortcut is used.  (The printed eq (8) for the
energy change is misprinted -- the correct factor is 1/4, not 1/2; see
docs/errata.md and tests/test_collision.py.)
"""
from __future__ import annotations

import numpy as np

from .._numba import jit

# collide_kernel: the jitted form, the one kernel the integrals layer calls
__all__ = ["collide", "energy_change", "collide_kernel"]


@jit(inline=True)
def collide_kernel(c1, c2, k, e, c1p, c2p):
    """Write the post-collision velocities (5)-(6) into ``c1p``, ``c2p``.

    Returns k . c12 (the pre-collision normal relative speed).
    """
    gn = k[0] * (c1[0] - c2[0]) + k[1] * (c1[1] - c2[1]) + k[2] * (c1[2] - c2[2])
    j = 0.5 * (1.0 + e) * gn
    for i in range(3):
        c1p[i] = c1[i] - j * k[i]
        c2p[i] = c2[i] + j * k[i]
    return gn


def collide(c1, c2, k, e: float):
    """Post-collision velocities of eqs (5)-(6).

    Parameters
    ----------
    c1, c2 : array_like, shape (..., 3)
        Pre-collision velocities of particles 1 and 2.
    k : array_like, shape (..., 3)
        Unit vector from the centre of 1 to the centre of 2 at contact.
    e : float
        Coefficient of restitution in [0, 1].

    Returns
    -------
    c1p, c2p : ndarray
        Post-collision velocities.
    """
    c1 = np.asarray(c1, dtype=float)
    c2 = np.asarray(c2, dtype=float)
    k = np.asarray(k, dtype=float)
    gn = np.sum(k * (c1 - c2), axis=-1, keepdims=True)
    j = 0.5 * (1.0 + e) * gn * k
    return c1 - j, c2 + j


def energy_change(c1, c2, k, e: float, m: float = 1.0):
    """Kinetic-energy change (7) of a collision, computed from (5)-(6).

    Equals (1/4) m (e^2 - 1) (k . c12)^2 (the corrected eq 8).
    """
    c1p, c2p = collide(c1, c2, k, e)
    sq = lambda v: np.sum(np.asarray(v) ** 2, axis=-1)
    return 0.5 * m * (sq(c1p) + sq(c2p) - sq(c1) - sq(c2))
