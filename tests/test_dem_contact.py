"""The spring-dashpot <-> restitution formula (granmc.dem.contact): checked by
an independent ODE integration, and in LAMMPS with a two-particle collision."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granmc.dem import SpringDashpot, e_from_zeta, zeta_from_e
from granmc.errors import InputError

ES = [0.5, 0.8, 0.95]


def ode_collision(c: SpringDashpot, v=1.0):
    """Integrate m_eff delta'' = -k delta - eta delta' until delta returns to 0."""
    def rhs(t, y):
        return [y[1], (-c.stiffness * y[0] - c.eta_n * y[1]) / c.m_eff]

    def out(t, y):
        return y[0]
    out.terminal, out.direction = True, -1
    sol = solve_ivp(rhs, (0, 10 * c.contact_time), [0.0, v], events=out, rtol=1e-12, atol=1e-14,
                    dense_output=True, max_step=c.contact_time / 200)
    tc = sol.t_events[0][0]
    ts = np.linspace(0, tc, 20001)
    return -sol.y_events[0][0][1] / v, tc, sol.sol(ts)[0].max()


@pytest.mark.parametrize("e", ES)
def test_formula_against_ode(e):
    c = SpringDashpot(2e4, e)
    e_ode, tc, dmax = ode_collision(c, v=1.3)
    assert abs(e_ode - e) < 1e-8
    assert abs(tc / c.contact_time - 1) < 1e-8
    assert abs(dmax / c.max_overlap(1.3) - 1) < 1e-6


def test_zeta_round_trip_and_limits():
    for e in (1e-6, 0.3, 0.7, 0.999):
        assert abs(e_from_zeta(zeta_from_e(e)) - e) < 1e-13 * max(1, 1 / e)
    assert zeta_from_e(1.0) == 0.0
    with pytest.raises(InputError, match="e"):
        zeta_from_e(0.0)
    with pytest.raises(InputError, match="stiffness"):
        SpringDashpot(0.0, 0.8)


def test_for_overlap_inverts_max_overlap():
    c = SpringDashpot.for_overlap(0.8, 0.01, v=4.0)
    assert abs(c.max_overlap(4.0) - 0.01) < 1e-12
    # overlap scales as k^{-1/2} and as v
    assert abs(SpringDashpot(4 * c.stiffness, 0.8).max_overlap(4.0) - 0.005) < 1e-12




@pytest.mark.parametrize("e", ES)
def test_lammps_two_particle_restitution_fine_step(e):
    # at dt = t_c/1000 every collision, whatever the instant of first contact,
    # has the requested e: the LAMMPS parametrisation (DAMP = eta_n/m_eff with
    # damping mass_velocity) is the formula's
    from granmc.dem.shear.engine import binary_restitution
    r = binary_restitution(e, 2e4, dt_fraction=1000, phases=10)
    assert np.all(np.abs(r - e) < 1e-3)


@pytest.mark.parametrize("e, bias", [(0.5, 3.5e-3), (0.8, 1e-3), (0.95, 1e-3)])
def test_lammps_two_particle_restitution_production_step(e, bias):
    # at the production dt = t_c/50 single collisions scatter by O(dt) with the
    # entry phase; averaged over phases (as in a gas) the bias is below 1e-3 for
    # e >= 0.8 and 2.3e-3 at e = 0.5 (docs/dem.md, restitution table)
    from granmc.dem.shear.engine import binary_restitution
    r = binary_restitution(e, 2e4, dt_fraction=50, phases=40)
    assert abs(r.mean() - e) < bias
