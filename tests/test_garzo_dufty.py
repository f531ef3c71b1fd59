"""The Garzó & Dufty (1999) closure: MFIX's GT_PDE_GD (independent transcription, with its
one misprint), the elastic Enskog limit (Lun et al. at e = 1), the dilute inelastic
Boltzmann limit (Brey, Dufty, Kim & Santos 1998, written in a2), the seed's Maxwellian
collisional transfer, GTSH's density-gradient coefficient, units and derivatives."""
import math

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.flow.closures import RHO_P, Closure, make_closure, richardson_derivative
from granmc.flow.garzo_dufty import GarzoDuftyClosure, cumulant_c, starred_coefficients
from granmc.theory.closed_forms import transport_coefficients
from granmc.theory.g0 import G0_MODELS, get_g0


def mfix_gd_99(EP_SM, C_E, Theta_m, D_PM, RO_SM, Chi, dChiOdphi, corrected=False, PI=math.pi):
    """MFIX ``GT_PDE_GD`` (model/calc_mu_s.f, MFiX 21.3) for one solids phase and no gas
    (SWITCH = 0: Mu_star = eta0, Kth_star = kappa0), in the Fortran's statement order and
    names.  Map: EP_SM = nu, C_E = e, Theta_m = T/m (MFIX's theta), D_PM = sigma,
    RO_SM = rho_p, Chi = g0, dChiOdphi = g0'.  Returned in MFIX's conventions: P_s,
    Mu_s (shear), Mu_b (bulk), Kth_s (flux -Kth_s grad theta), Kphi_s (flux -Kphi_s grad n).
    ``corrected``: d ln chi/d phi in the two places where MFIX has d chi/d phi (docs/errata.md)."""
    dL = dChiOdphi / Chi if corrected else dChiOdphi
    M_PM = (PI / 6.0) * D_PM ** 3 * RO_SM
    ROP_SM = RO_SM * EP_SM
    NU_PM = ROP_SM / M_PM
    press_star = 1.0 + 2.0 * (1.0 + C_E) * EP_SM * Chi
    P_s_v = ROP_SM * Theta_m * press_star
    c_star = 32.0 * (1.0 - C_E) * (1.0 - 2.0 * C_E * C_E) / (81.0 - 17.0 * C_E + 30.0 * C_E * C_E * (1.0 - C_E))
    zeta0_star = (5.0 / 12.0) * Chi * (1.0 - C_E * C_E) * (1.0 + (3.0 / 32.0) * c_star)
    nu_eta_star = Chi * (1.0 - 0.25 * (1.0 - C_E) * (1.0 - C_E)) * (1.0 - (c_star / 64.0))
    gamma_star = (4.0 / 5.0) * (32.0 / PI) * EP_SM * EP_SM * Chi * (1.0 + C_E) * (1.0 - (c_star / 32.0))
    eta_k_star = (1.0 - (2.0 / 5.0) * (1.0 + C_E) * (1.0 - 3.0 * C_E) * EP_SM * Chi) \
        / (nu_eta_star - 0.5 * zeta0_star)
    eta_star = eta_k_star * (1.0 + (4.0 / 5.0) * EP_SM * Chi * (1.0 + C_E)) + (3.0 / 5.0) * gamma_star
    eta0 = 5.0 * M_PM * math.sqrt(Theta_m / PI) / (16.0 * D_PM * D_PM)
    Mu_star = eta0
    Mu_s_v = Mu_star * eta_star
    Mu_b_v = Mu_star * gamma_star
    kappa0 = (15.0 / 4.0) * eta0
    nu_kappa_star = (Chi / 3.0) * (1.0 + C_E) * (1.0 + (33.0 / 16.0) * (1.0 - C_E)
                                                 + ((19.0 - 3.0 * C_E) / 1024.0) * c_star)
    kappa_k_star = (2.0 / 3.0) * (1.0 + 0.5 * (1.0 + press_star) * c_star + (3.0 / 5.0) * EP_SM * Chi
                                  * (1.0 + C_E) * (1.0 + C_E) * (2.0 * C_E - 1.0 + (0.5 * (1.0 + C_E)
                                                                                 - 5.0 / (3 * (1.0 + C_E))) * c_star)) \
        / (nu_kappa_star - 2.0 * zeta0_star)
    kappa_star = kappa_k_star * (1.0 + (6.0 / 5.0) * EP_SM * Chi * (1.0 + C_E)) \
        + (256.0 / 25.0) * (EP_SM * EP_SM / PI) * Chi * (1.0 + C_E) * (1.0 + (7.0 / 32.0) * c_star)
    Kth_star = kappa0
    Kth_s = Kth_star * kappa_star
    qmu_k_star = 2.0 * ((1.0 + EP_SM * dL) * zeta0_star * kappa_k_star
                        + ((press_star / 3.0) + (2.0 / 3.0) * EP_SM * (1.0 + C_E) * (Chi + EP_SM * dChiOdphi)) * c_star
                        - (4.0 / 5.0) * EP_SM * Chi * (1.0 + (EP_SM / 2.0) * dL) * (1.0 + C_E)
                        * (C_E * (1.0 - C_E) + 0.25 * ((4.0 / 3.0) + C_E * (1.0 - C_E)) * c_star)) \
        / (2.0 * nu_kappa_star - 3.0 * zeta0_star)
    qmu_star = qmu_k_star * (1.0 + (6.0 / 5.0) * EP_SM * Chi * (1.0 + C_E))
    Kphi_s = (Theta_m * Kth_star / NU_PM) * qmu_star
    # kintheory_mod.f CALC_GD_99_ENERGY_DISSIPATION_SS: sink EDT_s_ip * Theta, EDvel * tr D * Theta
    nu0 = (96.0 / 5.0) * (EP_SM / D_PM) * math.sqrt(Theta_m / PI)
    EDT = 1.5 * ROP_SM * nu0 * zeta0_star
    EDvel_zeta10 = 1.5 * ROP_SM * (-(1.0 - C_E) * (press_star - 1.0))
    return dict(P_s=P_s_v, Mu_s=Mu_s_v, Mu_b=Mu_b_v, Kth_s=Kth_s, Kphi_s=Kphi_s,
                gamma=EDT * Theta_m, dil=EDvel_zeta10 * Theta_m)


NUS = (0.02, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
ES = (0.0, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 1.0)


@pytest.mark.parametrize("g0name", ["carnahan-starling", "lun-savage"])
def test_matches_mfix_gd_99_to_rounding(g0name):
    """Every coefficient against MFIX's transcription, in SI-like units (sigma, m != 1)
    and in reduced ones; MFIX's Theta = T/m, its conductivity multiplies grad Theta."""
    g0 = get_g0(g0name, 0.64 if g0name == "lun-savage" else None)
    worst = 0.0
    for sigma, mass, T in ((1.0, 1.0, 1.0), (2.5e-3, 1.7e-5, 0.37)):
        rho = mass / (math.pi * sigma ** 3 / 6.0)
        for e in ES:
            c = make_closure("garzo-dufty", e, g0=g0)
            for nu in [x for x in NUS if x < g0.nu_max]:
                chi, dchi = float(g0(nu)), float(g0.derivative(nu))
                ref = mfix_gd_99(nu, e, T, sigma, rho, chi, dchi, corrected=True)
                got = c.coefficients(nu, T, sigma=sigma, m=mass)
                pairs = [(got["pressure"], ref["P_s"]), (got["shear_viscosity"], ref["Mu_s"]),
                         (got["bulk_viscosity"], ref["Mu_b"]), (got["conductivity"], ref["Kth_s"]),
                         (got["density_conductivity"], ref["Kphi_s"]),
                         (got["dissipation"], ref["gamma"]), (got["dilatational_cooling"], ref["dil"])]
                # granmc's T is a squared speed, MFIX's Theta: the same number
                for a, b in pairs:
                    worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
                assert got["second_viscosity"] == pytest.approx(
                    ref["Mu_b"] - 2.0 / 3.0 * ref["Mu_s"], rel=1e-11, abs=1e-14 * ref["Mu_s"])
    assert worst < 1e-12


def test_mfix_density_coefficient_misprint():
    """MFIX writes (1 + phi chi') and phi chi (1 + phi chi'/2) where d(n chi)/dn needs
    (1 + phi chi'/chi): only the ln-derivative reproduces the c*-terms of Garzó, Tenneti,
    Subramaniam & Hrenya (2012) (written in a2 = c*/2, dry limit), and MFIX's own GTSH
    routine writes chi'/chi.  At nu 0.3, e 0.8 (CS) MFIX's mu* is 2.1 times the right one."""
    g0 = get_g0()
    nu, e = 0.3, 0.8
    chi, dchi = float(g0(nu)), float(g0.derivative(nu))
    right = make_closure("garzo-dufty", e).coefficients(nu, 1.0)["density_conductivity"]
    mfix = mfix_gd_99(nu, e, 1.0, 1.0, RHO_P, chi, dchi)["Kphi_s"]
    assert mfix / right == pytest.approx(2.115, abs=0.01)
    # GTSH's c*-terms of the mu_k numerator (their 7.20 without gas): with d ln chi they are
    # (2/3) a2 + (2/15) phi chi (1+e)(1 + (phi/2) d ln chi)(16 - 3e + 3e^2) a2
    for nu in (0.1, 0.3, 0.5):
        for e in (0.5, 0.8):
            chi, dl = float(g0(nu)), float(g0.derivative(nu) / g0(nu))
            c = cumulant_c(e)
            a2 = c / 2
            p = 1 + 2 * (1 + e) * nu * chi
            gd = (p / 3 + 2 / 3 * nu * (1 + e) * chi * (1 + nu * dl)) * c \
                - 0.8 * nu * chi * (1 + 0.5 * nu * dl) * (1 + e) * 0.25 * (4 / 3 + e * (1 - e)) * c
            gtsh = 2 / 3 * a2 + 2 / 15 * nu * chi * (1 + e) * (1 + 0.5 * nu * dl) * (16 - 3 * e + 3 * e * e) * a2
            assert gd == pytest.approx(gtsh, rel=1e-12)


@pytest.mark.parametrize("g0name", G0_MODELS)
def test_elastic_limit_is_lun_at_e_1(g0name):
    """At e = 1 (c* = 0, zeta0 = 0, mu_n = 0) Garzó-Dufty is the elastic Enskog closure,
    the full Lun et al. (1984) closure at e = 1, at every density and g0 model."""
    g0 = get_g0(g0name)
    gd, lun = make_closure("garzo-dufty", 1.0, g0=g0), make_closure("lun", 1.0, g0=g0)
    nu = np.linspace(0.01, 0.95 * g0.nu_max, 40)
    T = np.linspace(0.1, 3.0, 40)
    for k in ("pressure", "shear_viscosity", "conductivity", "bulk_viscosity", "second_viscosity"):
        np.testing.assert_allclose(getattr(gd, k)(nu, T), getattr(lun, k)(nu, T), rtol=1e-12)
    assert np.all(gd.dissipation(nu, T) == 0) and np.all(gd.density_conductivity(nu, T) == 0)
    # the elastic Enskog numbers (first Sonine), CS: eta* and kappa*
    s = starred_coefficients(np.array([0.1, 0.3]), get_g0()(np.array([0.1, 0.3])),
                             get_g0().derivative(np.array([0.1, 0.3])), 1.0)
    np.testing.assert_allclose(s["eta"], [1.24816, 4.11541], atol=6e-6)
    np.testing.assert_allclose(s["kappa"], [1.40738, 4.58214], atol=6e-6)


def _bdks(e):
    """Dilute (inelastic Boltzmann) first-Sonine coefficients of Brey, Dufty, Kim & Santos
    (1998), written with van Noije & Ernst's a2 (not Garzó & Dufty's c* = 2 a2)."""
    a2 = 16 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e))
    zeta = 5 / 12 * (1 - e * e) * (1 + 3 * a2 / 16)
    nu_eta = (3 - e) * (1 + e) / 4 * (1 - a2 / 32)
    nu_kappa = (1 + e) / 3 * (1 + 33 * (1 - e) / 16 + (19 - 3 * e) * a2 / 512)
    eta = 1 / (nu_eta - zeta / 2)
    kappa = 2 / 3 * (1 + 2 * a2) / (nu_kappa - 2 * zeta)
    mu = 2 * zeta * (kappa + 2 * a2 / (3 * zeta)) / (2 * nu_kappa - 3 * zeta)
    return dict(eta=eta, kappa=kappa, mu=mu, zeta0=zeta)


@pytest.mark.parametrize("e", [0.0, 0.5, 0.8, 0.9, 0.99])
def test_dilute_limit_is_bdks(e):
    """nu -> 0: the collisional transfer vanishes and the kinetic coefficients are the
    dilute values (at nu = 1e-9 the remaining terms are O(nu))."""
    s = starred_coefficients(1e-9, 1.0, 2.5, e)
    ref = _bdks(e)
    for k, v in ref.items():
        assert float(s[k]) == pytest.approx(v, rel=1e-8), k
    assert float(s["p"]) == pytest.approx(1.0, abs=1e-8) and float(s["gamma"]) < 1e-16
    # the printed dilute numbers (the table in the module's notes): e = 0.8
    if e == 0.8:
        assert (float(s["eta"]), float(s["kappa"]), float(s["mu"])) == pytest.approx(
            (1.092221, 1.186024, 0.271521), abs=1e-6)


@pytest.mark.parametrize("e", [0.5, 0.8, 0.95])
@pytest.mark.parametrize("nu", [0.1, 0.4])
def test_collisional_transfer_is_the_seeds_at_alpha_0(e, nu):
    """The parts of Garzó-Dufty's viscosities and conductivity that come from the
    local-equilibrium (Maxwellian) f1 are the seed's (40)-(42) at alpha = 0, which granmc's
    Monte Carlo and quadrature confirm; Garzó & Dufty multiply them by 1 - c*/32 (eta, zeta)
    and 1 + 7c*/32 (kappa), and the dissipation by 1 + 3c*/32."""
    gd = make_closure("garzo-dufty", e)
    T = 0.7
    c = cumulant_c(e)
    s = starred_coefficients(nu, get_g0()(nu), get_g0().derivative(nu), e)
    eta0 = 5 / 16 * math.sqrt(T / math.pi)
    js = transport_coefficients(nu, e, 0.0, T)
    assert 0.6 * s["gamma"] * eta0 / (1 - c / 32) == pytest.approx(js.shear_viscosity, rel=1e-12)
    assert gd.bulk_viscosity(nu, T) / (1 - c / 32) == pytest.approx(js.bulk_viscosity, rel=1e-12)
    kc = 3.75 * eta0 * 256 / (25 * math.pi) * nu * nu * float(get_g0()(nu)) * (1 + e)
    assert kc == pytest.approx(js.conductivity, rel=1e-12)
    assert gd.dissipation(nu, T) / (1 + 3 * c / 32) == pytest.approx(js.dissipation, rel=1e-12)
    assert gd.pressure(nu, T) - RHO_P * nu * T == pytest.approx(js.pressure, rel=1e-12)


def test_derivatives_and_positivity():
    """The generic derivatives (Richardson in nu, T^k analytic) against plain differences;
    every e in [0, 1] builds for every g0 (kinetic parts may be negative, totals are not)."""
    for g in G0_MODELS:
        for e in np.linspace(0, 1, 11):
            GarzoDuftyClosure(float(e), g0=g)
    cl = make_closure("garzo-dufty", 0.6)
    nu, T = np.array([0.05, 0.3, 0.55]), np.array([0.2, 1.0, 4.0])
    d = cl.derivatives(nu, T)
    for k in ("pressure", "shear_viscosity", "conductivity", "dissipation"):
        f = getattr(cl, k)
        np.testing.assert_allclose(d[k][0], richardson_derivative(lambda x: f(x, T), nu, 1e-4), rtol=1e-7)
        np.testing.assert_allclose(d[k][1], richardson_derivative(lambda t: f(nu, t), T, 1e-4), rtol=1e-7)
    s = starred_coefficients(0.55, get_g0()(0.55), get_g0().derivative(0.55), 0.0)
    assert s["eta_k"] < 0 < s["eta"]      # GD's kinetic viscosity changes sign at e < 1/3


def test_bad_inputs():
    cl = make_closure("garzo-dufty", 0.8)
    with pytest.raises(InputError, match="nu must be > 0"):
        cl.density_conductivity(0.0, 1.0)
    with pytest.raises(InputError, match="nu"):
        cl.pressure(1.2, 1.0)
    with pytest.raises(InputError, match="alpha"):
        make_closure("garzo-dufty", 0.8, alpha=1.0)
    assert isinstance(cl, Closure) and cl.scaling() is None and cl.name == "garzo-dufty"
    assert "GarzoDuftyClosure(e=0.8" in repr(cl)
