"""Closure predictions of homogeneous shear (granmc.flow.homogeneous)."""
import math

import numpy as np
import pytest

from granmc.dem import closure_set, js_alpha_for, predict_shear
from granmc.errors import ConvergenceError
from granmc.flow.closures import ClosedFormClosure, phi
from granmc.flow.lun import LunCollisionalClosure
from granmc.theory.g0 import get_g0


@pytest.mark.parametrize("nu, e, alpha, gd", [(0.1, 0.9, 1.0, 1.0), (0.3, 0.7, 0.0, 2.5),
                                              (0.55, 0.95, 3.0, 0.4)])
def test_js_closed_form_homogeneous_shear(nu, e, alpha, gd):
    # production = dissipation with (46), (49): T = (2+alpha) gd^2 / (30 (1-e)),
    # S/N = sqrt(6 (2+alpha)(1-e)/(5 pi)), N = 2 (1+e) rho_p nu^2 g0 T (47)
    p = predict_shear(ClosedFormClosure(e, alpha), nu, gd)
    T = (2 + alpha) * gd ** 2 / (30 * (1 - e))
    assert abs(p.T / T - 1) < 1e-12
    assert abs(p.S_over_N / math.sqrt(6 * (2 + alpha) * (1 - e) / (5 * math.pi)) - 1) < 1e-12
    assert abs(p.N / (2 * (1 + e) * phi(nu) * T) - 1) < 1e-12


def test_lun_collisional_analytic():
    # mu = a_mu Phi T^1/2, gamma = a_g Phi T^3/2: T = a_mu gd^2 / a_g
    c = LunCollisionalClosure(0.8)
    p = predict_shear(c, 0.4, 1.7)
    T = c.a["a_mu"] * 1.7 ** 2 / c.a["a_g"]
    assert abs(p.T / T - 1) < 1e-12
    assert abs(p.S / (c.a["a_mu"] * phi(0.4) * math.sqrt(T) * 1.7) - 1) < 1e-12


class ToyKinetic:
    """Not a pure power of T: mu = a T^1/2 + b T, gamma = c T^{3/2} (a kinetic-like extra term)."""
    name = "toy"

    def pressure(self, nu, T):
        return 3.0 * T

    def shear_viscosity(self, nu, T):
        return 0.2 * math.sqrt(T) + 0.05 * T

    def dissipation(self, nu, T):
        return 0.4 * T ** 1.5


def test_generic_root_finder_on_non_power_closure():
    gd = 1.3
    p = predict_shear(ToyKinetic(), 0.3, gd)
    # independent route: with w = sqrt(T), 0.4 w^3 = gd^2 (0.2 w + 0.05 w^2) -> 0.4 w^2 - 0.05 gd^2 w - 0.2 gd^2 = 0
    w = np.roots([0.4, -0.05 * gd ** 2, -0.2 * gd ** 2]).real.max()
    assert abs(p.T / w ** 2 - 1) < 1e-12
    assert abs(p.S - (0.2 * w + 0.05 * w * w) * gd) < 1e-12


def test_no_dissipation_raises():
    with pytest.raises(ConvergenceError):
        predict_shear(ClosedFormClosure(1.0, 1.0), 0.3, 1.0)


@pytest.mark.parametrize("obs", ["T", "S_over_N"])
def test_alpha_inversion_round_trip(obs):
    for a in (0.0, 0.37, 2.0):
        v = getattr(predict_shear(ClosedFormClosure(0.85, a), 0.3), obs)
        assert abs(js_alpha_for(obs, v, 0.85, 0.3) - a) < 1e-9
    # alpha < 0: the closed forms continued linearly in alpha (mu = kappa (2+alpha)/5);
    # analytic T = (2+alpha)/(30(1-e)), S/N = sqrt(6(2+alpha)(1-e)/(5 pi)) at gamma_dot = 1
    a = -0.6
    v = dict(T=(2 + a) / (30 * 0.15), S_over_N=math.sqrt(6 * (2 + a) * 0.15 / (5 * math.pi)))[obs]
    assert abs(js_alpha_for(obs, v, 0.85, 0.3) - a) < 1e-9
    # at or below the alpha -> -2 limit (no viscosity) J&S cannot match
    assert math.isnan(js_alpha_for(obs, 1e-12, 0.85, 0.3))


def test_g0_changes_js_stress_level_not_T():
    ls = get_g0("lun-savage")
    p0 = predict_shear(closure_set(0.9, 1.0)["closed(alpha=1)"], 0.5)
    p1 = predict_shear(closure_set(0.9, 1.0, g0="lun-savage")["closed(alpha=1)"], 0.5)
    assert abs(p1.T / p0.T - 1) < 1e-12
    assert abs(p1.N / p0.N - ls(0.5) / ((1 - 0.25) / 0.5 ** 3)) < 1e-12


def test_closure_set_is_full_lun_and_its_collisional_part():
    cs = closure_set(0.9, 0.5, g0="torquato")
    assert set(cs) == {"closed(alpha=0.5)", "lun", "lun-collisional", "lun-mfix", "garzo-dufty"}
    nu, T = 0.3, 0.7
    # the full Lun closure exceeds its collisional part by the kinetic (1/g0) terms
    assert cs["lun"].pressure(nu, T) > cs["lun-collisional"].pressure(nu, T)
    assert cs["lun"].shear_viscosity(nu, T) > cs["lun-collisional"].shear_viscosity(nu, T)
    # every closure of the set uses the requested g0: p_col = 2(1+e) nu^2 g0 T (rho_p = 6/pi)
    g = get_g0("torquato")(nu)
    rho = 6 / math.pi
    assert abs(cs["lun-collisional"].pressure(nu, T) / (2 * 1.9 * rho * nu ** 2 * g * T) - 1) < 1e-12
    for c in cs.values():
        p = predict_shear(c, nu)
        assert p.T > 0 and 0 < p.S_over_N < 1
