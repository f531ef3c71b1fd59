"""The normal contact: a linear spring-dashpot tuned to a restitution e.

Two spheres of masses m1, m2 (reduced mass m_eff = m1 m2/(m1+m2), = m/2 for
equal spheres) in contact with overlap delta = sigma - r obey

    m_eff delta'' + eta_n delta' + k_n delta = 0 ,

while delta > 0 (LAMMPS ``pair_style granular`` with ``hooke`` and no
``limit_damping``: the contact, and the force, end when the overlap returns
to zero, so the dashpot may briefly pull).  With omega_0 = sqrt(k_n/m_eff) and
zeta = eta_n / (2 sqrt(k_n m_eff)) (< 1, underdamped) the overlap is
delta(t) = (v/omega_d) exp(-zeta omega_0 t) sin(omega_d t), omega_d =
omega_0 sqrt(1 - zeta^2); it returns to zero at the contact time

    t_c = pi / omega_d ,

and the normal relative speed then is exp(-zeta omega_0 t_c) times the
incoming one, so

    e = exp(-pi zeta / sqrt(1 - zeta^2))   <=>   zeta = -ln e / sqrt(pi^2 + ln^2 e).

e is independent of the impact speed (the reason for the linear model).  The
largest overlap is reached at omega_d t* = atan(sqrt(1-zeta^2)/zeta):

    delta_max = (v/omega_d) exp(-zeta omega_0 t*) sin(omega_d t*)

(:meth:`SpringDashpot.max_overlap`); for e -> 1 it is v sqrt(m_eff/k_n).

LAMMPS parametrisation: ``pair_coeff * * hooke KN DAMP damping mass_velocity``
gives the normal force k_n delta n - eta_n v_n with eta_n = DAMP * m_eff, so
DAMP = 2 zeta omega_0 (``damping velocity`` with DAMP = eta_n gives the same
force; measured).  ``tests/test_dem_contact.py`` checks the formula against an
ODE integration and e in two-particle LAMMPS runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..theory.state import check_real

__all__ = ["SpringDashpot", "zeta_from_e", "e_from_zeta", "DEFAULT_STIFFNESS", "SOFT_CONTACT_LIMIT"]

# k_n/(m gamma_dot^2) when neither stiffness nor max_overlap is given, in both
# engines (the stiffness of the reference runs of docs/dem.md; gives a largest
# sampled overlap of about 0.02-0.03 sigma)
DEFAULT_STIFFNESS = 2.0e4
# the mean overlap (over touching pairs, in sigma) above which a run of either engine warns
# "soft-contact".  At e = 0.9 the reduced pressure P_zz/T converges as k_n^{-1/2}
# (as the overlaps do); extrapolated, it is low by about 4 % (nu = 0.3) and 10 %
# (nu = 0.5) at mean overlap 0.006 (k_n = 2e4), 2 % and 4 % at 0.0025 (1e5); S/N
# is low by 3-4 % at 2e4; T is stiffness-independent within SE (docs/dem.md,
# hard-sphere check).  The mean is used, not the largest sampled overlap, which
# grows with N and run length.
SOFT_CONTACT_LIMIT = 0.004


def zeta_from_e(e: float) -> float:
    """Damping ratio zeta giving restitution e (0 < e <= 1)."""
    e = check_real("e", e, lo=0.0, hi=1.0, lo_open=True)
    L = math.log(e)
    return -L / math.sqrt(math.pi ** 2 + L * L)


def e_from_zeta(zeta: float) -> float:
    """Restitution of the linear spring-dashpot with damping ratio zeta < 1."""
    zeta = check_real("zeta", zeta, lo=0.0, hi=1.0, hi_open=True)
    return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta))


@dataclass(frozen=True)
class SpringDashpot:
    """Linear normal spring-dashpot between two equal spheres of mass ``mass``.

    Parameters
    ----------
    stiffness : float
        k_n, force per unit overlap (reduced units m = sigma = 1).
    e : float
        Normal restitution of a binary collision, 0 < e <= 1.
    mass : float
        Mass of one sphere (the reduced mass is mass/2).
    """

    stiffness: float
    e: float
    mass: float = 1.0

    def __post_init__(self):
        check_real("stiffness", self.stiffness, lo=0.0, lo_open=True)
        check_real("e", self.e, lo=0.0, hi=1.0, lo_open=True)
        check_real("mass", self.mass, lo=0.0, lo_open=True)

    @property
    def m_eff(self) -> float:
        return 0.5 * self.mass

    @property
    def zeta(self) -> float:
        return zeta_from_e(self.e)

    @property
    def omega0(self) -> float:
        return math.sqrt(self.stiffness / self.m_eff)

    @property
    def omega_d(self) -> float:
        return self.omega0 * math.sqrt(1.0 - self.zeta ** 2)

    @property
    def eta_n(self) -> float:
        """Dashpot coefficient (force per unit normal relative speed)."""
        return 2.0 * self.zeta * math.sqrt(self.stiffness * self.m_eff)

    @property
    def lammps_damp(self) -> float:
        """The DAMP of ``hooke KN DAMP`` with ``damping mass_velocity`` (eta_n / m_eff)."""
        return self.eta_n / self.m_eff

    @property
    def contact_time(self) -> float:
        """Duration of a binary contact, t_c = pi / omega_d."""
        return math.pi / self.omega_d

    def max_overlap(self, v: float) -> float:
        """Largest overlap of a binary collision with normal approach speed v."""
        z, w0 = self.zeta, self.omega0
        s = math.sqrt(1.0 - z * z)
        tstar = math.atan2(s, z) / (w0 * s)     # where delta' = 0
        return v / (w0 * s) * math.exp(-z * w0 * tstar) * math.sin(w0 * s * tstar)

    @classmethod
    def for_overlap(cls, e: float, max_overlap: float, v: float, mass: float = 1.0) -> "SpringDashpot":
        """The stiffness whose binary collision at approach speed v has the given largest overlap."""
        check_real("max_overlap", max_overlap, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
        check_real("v", v, lo=0.0, lo_open=True)
        unit = cls(1.0, e, mass)   # delta_max scales as k^{-1/2}
        k = (unit.max_overlap(v) / max_overlap) ** 2
        return cls(k, e, mass)
