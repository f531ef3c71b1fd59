"""The full Lun et al. (1984) closure: MFIX's LUN_1984 (independent transcription),
the Chapman-Enskog dilute limit, the collisional dense limit, derivatives, units."""
import math

import numpy as np
import pytest

from granmc.flow.closures import Closure, make_closure, richardson_derivative
from granmc.flow.lun import LunClosure
from granmc.theory.g0 import G0_MODELS, get_g0


def mfix_lun_1984(EP_s, C_e, Theta_m, D_p, RO_S, G_0, ALPHA):
    """MFIX ``GT_PDE_LUN`` (calc_mu_s.f) for one solids phase and no gas
    (SWITCH = 0, so Mu_star = Mu and Kth_star = Kth), transcribed from the
    Fortran's statement order with MFIX's names.  Dissipation: MFIX's
    ``gama = 48 Eta (1-Eta) RO_S EP_s SUM_EpsGo Theta^1.5 / (SQRT_Pi D_p)``.

    Map to granmc: EP_s = nu, C_e = e, Theta_m = T, D_p = sigma,
    RO_S = rho_p = m/(pi sigma^3/6), G_0 = g0(nu), ROP_s = RO_S EP_s,
    SUM_EpsGo = EP_s G_0 (one phase), Eta = (1 + C_e)/2 (MFIX constant_mod)."""
    Pi = math.pi
    Eta = (1.0 + C_e) / 2.0
    SUM_EpsGo = EP_s * G_0
    ROP_s = RO_S * EP_s
    P_s = ROP_s * (1.0 + 4.0 * Eta * SUM_EpsGo) * Theta_m
    Mu = (5.0 * math.sqrt(Pi * Theta_m) * D_p * RO_S) / 96.0
    Mu_b = (256.0 * Mu * EP_s * SUM_EpsGo) / (5.0 * Pi)
    Mu_star = Mu
    Mu_s = ((2.0 + ALPHA) / 3.0) * ((Mu_star / (Eta * (2.0 - Eta) * G_0)) * (1.0 + 1.6 * Eta * SUM_EpsGo)
                                    * (1.0 + 1.6 * Eta * (3.0 * Eta - 2.0) * SUM_EpsGo)
                                    + (0.6 * Mu_b * Eta))
    LAMBDA_s = Eta * Mu_b - (2.0 * Mu_s) / 3.0
    Kth = 75.0 * RO_S * D_p * math.sqrt(Pi * Theta_m) / (48.0 * Eta * (41.0 - 33.0 * Eta))
    Kth_star = Kth
    Kth_s = Kth_star / G_0 * ((1.0 + (12.0 / 5.0) * Eta * SUM_EpsGo)
                              * (1.0 + (12.0 / 5.0) * Eta * Eta * (4.0 * Eta - 3.0) * SUM_EpsGo)
                              + (64.0 / (25.0 * Pi)) * (41.0 - 33.0 * Eta) * (Eta * SUM_EpsGo) ** 2)
    gama = (48.0 * Eta * (1.0 - Eta) * RO_S * EP_s * SUM_EpsGo * Theta_m ** 1.5) / (math.sqrt(Pi) * D_p)
    return dict(pressure=P_s, shear_viscosity=Mu_s, conductivity=Kth_s, dissipation=gama,
                second_viscosity=LAMBDA_s, bulk_viscosity=Eta * Mu_b)


NUS = (0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
ES = (0.6, 0.7, 0.8, 0.9, 0.95, 1.0)


@pytest.mark.slow
@pytest.mark.parametrize("kind, ALPHA", [("lun", 1.0), ("lun-mfix", 1.6)])
@pytest.mark.parametrize("g0name", ["carnahan-starling", "lun-savage"])
def test_matches_mfix_lun_1984_to_rounding(kind, ALPHA, g0name):
    g0 = get_g0(g0name, 0.64 if g0name == "lun-savage" else None)
    worst = 0.0
    for sigma, mass, T in ((1.0, 1.0, 1.0), (2.5e-3, 1.7e-5, 0.37)):
        RO_S = mass / (math.pi * sigma ** 3 / 6.0)
        for e in ES:
            c = make_closure(kind, e, g0=g0)
            for nu in NUS:
                ref = mfix_lun_1984(nu, e, T, sigma, RO_S, g0(nu), ALPHA)
                got = c.coefficients(nu, T, sigma=sigma, m=mass)
                for k, v in ref.items():
                    worst = max(worst, abs(got[k] - v) / max(abs(v), 1e-300))
                    assert got[k] == pytest.approx(v, rel=1e-12, abs=1e-300), (k, nu, e)
    assert worst < 1e-12


def test_mfix_alpha_one_is_the_original_theory():
    a = make_closure("lun", 0.8).coefficients(0.3, 1.3)
    b = make_closure("lun-mfix", 0.8, mfix_alpha=1.0).coefficients(0.3, 1.3)
    assert a == pytest.approx(b, rel=1e-15)
    m = make_closure("lun-mfix", 0.8).coefficients(0.3, 1.3)
    assert m["shear_viscosity"] == pytest.approx(a["shear_viscosity"] * 3.6 / 3, rel=1e-14)


def test_dilute_limit_chapman_enskog():
    """Elastic dilute gas (Chapman & Cowling 1970, first approximation):
    mu0 = (5/16) m sqrt(T/pi)/sigma^2 and kappa0 = (75/64) m sqrt(T/pi)/sigma^2
    for the conductivity of T (energy density 3/2 rho T), p = n m T."""
    sigma, m, T, nu = 1.3, 2.0, 0.7, 1e-9
    c = make_closure("lun", 1.0).coefficients(nu, T, sigma=sigma, m=m)
    n = 6 * nu / (math.pi * sigma ** 3)
    assert c["pressure"] == pytest.approx(n * m * T, rel=1e-8)
    assert c["shear_viscosity"] == pytest.approx(5 / 16 * m * math.sqrt(T / math.pi) / sigma ** 2, rel=1e-8)
    assert c["conductivity"] == pytest.approx(75 / 64 * m * math.sqrt(T / math.pi) / sigma ** 2, rel=1e-8)
    assert c["dissipation"] == 0.0


def test_streaming_matters_dilute_and_vanishes_dense():
    full, coll = make_closure("lun", 0.9), make_closure("lun-collisional", 0.9)
    # the stated number: at nu = 0.1 the full pressure is about 3x the collisional part
    r = full.pressure(0.1, 1.0) / coll.pressure(0.1, 1.0)
    assert 2.5 < r < 3.5
    # dense limit (nu g0 -> inf): the collisional part dominates
    nu = 1 - 1e-5
    for f in ("pressure", "shear_viscosity", "conductivity", "dissipation"):
        assert getattr(full, f)(nu, 1.0) / getattr(coll, f)(nu, 1.0) == pytest.approx(1, rel=1e-3)


@pytest.mark.parametrize("kind", ["lun", "lun-mfix"])
@pytest.mark.parametrize("g0name", sorted(G0_MODELS))
def test_analytic_derivatives_vs_richardson(kind, g0name):
    c = make_closure(kind, 0.75, g0=g0name)
    nu = np.linspace(0.01, 0.95 * c.g0.nu_max, 9)
    T = np.linspace(0.2, 3.0, 9)
    a = c.derivatives(nu, T)
    b = Closure.derivatives(c, nu, T)
    for k in a:
        np.testing.assert_allclose(a[k][0], b[k][0], rtol=1e-7)
        np.testing.assert_allclose(a[k][1], b[k][1], rtol=1e-7)


def test_richardson_is_fourth_order():
    errs = [abs(richardson_derivative(np.exp, 0.3, h) - math.exp(0.3)) for h in (0.2, 0.1)]
    assert 12 < errs[0] / errs[1] < 20


def test_nu_from_pressure_roundtrip_every_g0():
    for name in G0_MODELS:
        c = make_closure("lun", 0.9, g0=name)
        nu = np.array([1e-4, 0.05, 0.3, 0.9 * c.g0.nu_max, c.g0.nu_max * (1 - 1e-6)])
        T = np.array([0.1, 1.0, 2.0, 0.5, 3.0])
        np.testing.assert_allclose(c.nu_from_pressure(c.pressure(nu, T), T), nu, rtol=1e-10)


def test_bad_inputs():
    with pytest.raises(ValueError, match="nu must be in"):
        make_closure("lun", 0.9, g0="torquato").coefficients(0.64, 1.0)
    # mu and kappa stay positive at every nu for every e in [0, 1] (checked on construction)
    c = LunClosure(0.0)
    assert c.shear_viscosity(0.5, 1.0) > 0 and c.conductivity(0.5, 1.0) > 0
    with pytest.raises(ValueError, match="e must be"):
        LunClosure(1.1)
    with pytest.raises(ValueError, match="mfix_alpha"):
        LunClosure(0.9, mfix_alpha=float("nan"))


@pytest.mark.parametrize("bad", [0.64, 0.7, -0.01, float("nan"), float("inf")])
def test_every_coefficient_refuses_a_solid_fraction_outside_the_g0_range(bad):
    """Each coefficient, and all of them at once (``transport``), raise an
    InputError naming the range where nu is outside [0, nu_max) of the g0 model,
    rather than return the NaN or negative number the formula would give."""
    from granmc.errors import InputError
    cl = LunClosure(0.9, g0="lun-savage")           # nu_max = 0.64
    nu, T = np.array([0.3, bad]), np.array([1.0, 1.0])
    calls = [cl.pressure, cl.shear_viscosity, cl.conductivity, cl.dissipation,
             cl.bulk_viscosity, lambda n, t: cl.transport(n, t, bulk=True)]
    for f in calls:
        with pytest.raises(InputError, match=r"nu must be in \[0, 0.64\)"):
            f(nu, T)
    p, mu, kap, gam, zeta = cl.transport(nu[:1], T[:1], bulk=True)
    assert np.isfinite([p, mu, kap, gam, zeta]).all()
