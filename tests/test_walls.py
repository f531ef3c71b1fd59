"""Wall models (granmc.flow.walls): the interface, the Johnson &
Jackson (1987) forms against an independent derivation and against MFIX's and
OpenFOAM's text, derivatives, the adiabatic identity, bad input."""
import math

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.flow.closures import RHO_P, make_closure
from granmc.flow.walls import (JJ_DISSIPATION_CONST, JJ_SLIP_CONST, RANDOM_CLOSE_PACKING,
                               JohnsonJacksonWall, SpecifiedWall, WallModel,
                               WallResponse, finite_difference_response,
                               jj_adiabatic_temperature, make_wall)
from granmc.theory.g0 import G0_MODELS

CLOSURES = ["closed", "lun", "lun-collisional", "lun-mfix", "garzo-dufty"]


def test_interface_and_registry():
    assert issubclass(SpecifiedWall, WallModel) and issubclass(JohnsonJacksonWall, WallModel)
    from granmc.names import WALLS
    assert WALLS.get("specified").load() is SpecifiedWall
    assert WALLS.get("johnson-jackson").load() is JohnsonJacksonWall
    w = make_wall("johnson-jackson", specularity=0.5, e_wall=0.9)
    assert w == JohnsonJacksonWall(0.5, 0.9) and hash(w) == hash(JohnsonJacksonWall(0.5, 0.9))
    assert w.to_dict() == {"model": "johnson-jackson", "specularity": 0.5, "e_wall": 0.9,
                           "nu_max": None}
    assert not w.imposes_velocity and SpecifiedWall().imposes_velocity
    r = w.response(0.3, 1.0, 0.2, make_closure("closed", 0.9))
    assert isinstance(r, WallResponse) and r.stderr == {}
    with pytest.raises(InputError, match="wall must be one of"):
        make_wall("smooth")
    with pytest.raises(InputError, match="wall 'johnson-jackson': phi not among its parameters "
                                         r"\(specularity, e_wall, nu_max\); specularity, e_wall "
                                         "required"):
        make_wall("johnson-jackson", phi=0.5)


def test_specified_wall_is_todays_boundary_condition():
    cl = make_closure("lun", 0.9)
    r = SpecifiedWall(0.02).response(0.3, 1.5, 0.0, cl)
    assert r.energy_flux == -0.02 and math.isnan(r.shear_stress)
    assert all(getattr(r, k) == 0.0 for k in WallResponse.DERIVATIVES)
    a = SpecifiedWall(-0.1).response(np.array([0.2, 0.3]), 1.0, np.zeros(2), cl)
    np.testing.assert_array_equal(a.energy_flux, [0.1, 0.1])


def _jj_by_hand(phi, e_w, nu, T, slip, g0, nu_w):
    """The JJ forms from the derivation in docs/walls.md, written out again:
    collision rate per unit wall area n_A * f = (nu/nu_w)^{2/3}/d^2 * sqrt(3T) g0 (nu/nu_w)^{1/3}/d,
    a fraction phi of the collisions takes the slip momentum m slip, each
    collision loses (1 - e_w^2) of the fluctuation energy (3/2) m T, and all
    the slip work phi m slip^2 per collision goes into fluctuations."""
    m = RHO_P * math.pi / 6.0                         # particle mass, sigma = 1
    rate = (nu / nu_w) ** (2.0 / 3.0) * math.sqrt(3.0 * T) * g0 * (nu / nu_w) ** (1.0 / 3.0)
    tau = -phi * m * slip * rate
    flux = phi * m * slip * slip * rate - (1.0 - e_w ** 2) * 1.5 * m * T * rate
    return tau, flux


@pytest.mark.parametrize("kind", CLOSURES)
@pytest.mark.parametrize("g0name", sorted(G0_MODELS))
def test_jj_forms_match_the_derivation(kind, g0name):
    cl = make_closure(kind, 0.9, g0=g0name)
    nu_w = cl.g0.nu_max if cl.g0.nu_max < 1 else RANDOM_CLOSE_PACKING
    for phi, e_w, nu, T, slip in [(0.5, 0.9, 0.3, 1.3, 0.4), (0.05, 0.7, 0.5, 0.02, -1.1),
                                  (1.0, 1.0, 0.1, 7.0, 2.0), (0.0, 0.95, 0.45, 0.5, 0.3)]:
        nu = min(nu, 0.9 * cl.g0.nu_max)
        r = JohnsonJacksonWall(phi, e_w).response(nu, T, slip, cl)
        tau, flux = _jj_by_hand(phi, e_w, nu, T, slip, float(cl.g0(nu)), nu_w)
        assert r.shear_stress == pytest.approx(tau, rel=1e-13, abs=1e-300)
        assert r.energy_flux == pytest.approx(flux, rel=1e-13, abs=1e-300)
        assert r.shear_stress * slip <= 0.0                         # opposes the slip
        assert JJ_SLIP_CONST == pytest.approx(math.pi * math.sqrt(3) / 6)
        assert JJ_DISSIPATION_CONST == pytest.approx(math.pi * math.sqrt(3) / 4)


def test_jj_matches_mfix_text():
    """MFIX (model/calc_grbdry.f F_HW, model/bc_theta.f THETA_HW_CW; read,
    re-expressed here in MFIX's variable names): the momentum BC is
    mu_s dU/dn + F_2 (U - U_w) = 0 with n the flow's outward normal and
        F_2 = PHIP sqrt(3 TH) pi ROs EPs g0 / (6 (1 - EP_star)),
    and the energy BC  K_1 dTH/dn = CW - HW TH  (BC_THETA's discretisation
    hw (TH_w + TH_f)/2 + gw (TH_w - TH_f)/dx = cw with gw = K_1) with
        HW = pi sqrt(3)/(4 (1 - EP_star)) (1 - e_w^2) ROs EPs g0 sqrt(TH),
        CW = pi sqrt(3)/(6 (1 - EP_star)) PHIP ROs EPs g0 sqrt(TH) |u_slip|^2.
    The flow's traction is mu_s dU/dn and kappa dT/dn is the flux into the
    flow: granmc's shear_stress and energy_flux, with nu_w = 1 - EP_star."""
    cl = make_closure("lun-mfix", 0.9, g0="lun-savage", nu_max=0.6)
    PHIP, e_w, EPs, TH, slip = 0.3, 0.85, 0.42, 0.8, -0.6
    EP_star = 1.0 - 0.6
    ROs, g0 = RHO_P, float(cl.g0(EPs))
    F_2 = PHIP * math.sqrt(3 * TH) * math.pi * ROs * EPs * g0 / (6 * (1 - EP_star))
    HW = math.pi * math.sqrt(3) / (4 * (1 - EP_star)) * (1 - e_w ** 2) * ROs * EPs * g0 * math.sqrt(TH)
    CW = math.pi * math.sqrt(3) / (6 * (1 - EP_star)) * PHIP * ROs * EPs * g0 * math.sqrt(TH) * slip ** 2
    r = JohnsonJacksonWall(PHIP, e_w).response(EPs, TH, slip, cl)     # nu_w from lun-savage: 0.6
    assert r.shear_stress == pytest.approx(-F_2 * slip, rel=1e-13)
    assert r.energy_flux == pytest.approx(CW - HW * TH, rel=1e-13)
    # MFIX's slip-work term CW is exactly the work of its slip stress: F_2 slip^2
    assert CW == pytest.approx(F_2 * slip ** 2, rel=1e-13)


def _openfoam_theta_bc(phi, e_w, alpha, gs0, Theta, U, kappa, alphaMax):
    """OpenFOAM JohnsonJacksonParticleTheta (read; re-expressed): a mixed
    condition  dTheta/dn = c (Theta_ref - Theta)  with
        Theta_ref = (2/3) phi |U|^2 / (1 - e_w^2),
        c = pi alpha gs0 (1 - e_w^2) sqrt(3 Theta) / (4 kappa alphaMax),
    kappa the granular conductivity field (dimensions kg/(m s): it carries
    rho_p).  Returns (kappa dTheta/dn, Theta_ref)."""
    ref = 2.0 / 3.0 * phi * U * U / (1.0 - e_w ** 2)
    c = math.pi * alpha * gs0 * (1.0 - e_w ** 2) * math.sqrt(3 * Theta) / (4 * kappa * alphaMax)
    return kappa * c * (ref - Theta), ref


def _openfoam_slip_bc(phi, alpha, gs0, Theta, nu_t, alphaMax):
    """OpenFOAM JohnsonJacksonParticleSlip (read; re-expressed): partial slip
    with valueFraction c/(c + deltaCoeffs), i.e.  dU/dn = -c U, with
        c = pi alpha gs0 phi sqrt(3 Theta) / (6 nu_t alphaMax)
    and nu_t = mu_s/rho_p the kinematic particle viscosity."""
    return math.pi * alpha * gs0 * phi * math.sqrt(3 * Theta) / (6 * nu_t * alphaMax)


def test_jj_against_openfoam_text_and_its_missing_density():
    """OpenFOAM's slip condition is JJ's; its temperature condition has JJ's
    adiabatic value but a wall flux smaller by the factor rho_p (docs/errata.md)."""
    cl = make_closure("lun", 0.9, g0="lun-savage")
    phi, e_w, nu, T, slip = 0.4, 0.9, 0.35, 0.5, 0.7
    g0 = float(cl.g0(nu))
    w = JohnsonJacksonWall(phi, e_w)
    r = w.response(nu, T, slip, cl)
    mu = float(cl.shear_viscosity(nu, T))
    kappa = float(cl.conductivity(nu, T))
    c = _openfoam_slip_bc(phi, nu, g0, T, mu / RHO_P, 0.64)
    assert mu * (-c * slip) == pytest.approx(r.shear_stress, rel=1e-13)        # traction mu dU/dn
    flux_of, ref = _openfoam_theta_bc(phi, e_w, nu, g0, T, slip, kappa, 0.64)
    assert ref == pytest.approx(jj_adiabatic_temperature(phi, e_w, slip), rel=1e-14)
    assert flux_of * RHO_P == pytest.approx(r.energy_flux, rel=1e-13)          # the erratum
    assert abs(flux_of / r.energy_flux - 1.0) > 0.4                            # rho_p = 6/pi here


@pytest.mark.parametrize("phi, e_w, slip", [(0.5, 0.9, 0.3), (0.01, 0.5, 2.0), (1.0, 0.99, -0.1)])
@pytest.mark.parametrize("kind", CLOSURES)
def test_adiabatic_identity(phi, e_w, slip, kind):
    """No conduction at the wall (energy_flux = 0) at T_w = 2 phi u_s^2/(3 (1 - e_w^2)),
    independent of nu, g0 and the closure; below T_w the wall heats the flow."""
    cl = make_closure(kind, 0.9, g0="lun-savage")
    Tw = jj_adiabatic_temperature(phi, e_w, slip)
    assert Tw == pytest.approx(2 * phi * slip ** 2 / (3 * (1 - e_w ** 2)), rel=1e-15)
    w = JohnsonJacksonWall(phi, e_w)
    for nu in (0.05, 0.3, 0.6):
        r = w.response(nu, Tw, slip, cl)
        scale = JJ_SLIP_CONST * phi * RHO_P * nu * float(cl.g0(nu)) * math.sqrt(Tw) * slip ** 2 / 0.64
        assert abs(r.energy_flux) <= 1e-14 * scale
        assert r.dflux_dT < 0                                                  # a stable balance
        assert w.response(nu, 0.5 * Tw, slip, cl).energy_flux > 0
        assert w.response(nu, 2.0 * Tw, slip, cl).energy_flux < 0
    assert jj_adiabatic_temperature(0.5, 1.0, 0.3) == math.inf


@pytest.mark.parametrize("kind", CLOSURES)
@pytest.mark.parametrize("g0name", sorted(G0_MODELS))
def test_jj_derivatives_match_finite_differences(kind, g0name):
    cl = make_closure(kind, 0.85, g0=g0name)
    w = JohnsonJacksonWall(0.35, 0.8, nu_max=0.62 if g0name == "carnahan-starling" else None)
    for nu, T, slip in [(0.2, 0.7, 0.3), (0.5, 0.05, -1.2), (0.02, 3.0, 0.0)]:
        nu = min(nu, 0.9 * cl.g0.nu_max)
        a = w.response(nu, T, slip, cl)
        fd = finite_difference_response(w, nu, T, slip, cl, rel=1e-5)
        for k in WallResponse.DERIVATIVES:
            assert getattr(a, k) == pytest.approx(getattr(fd, k), rel=1e-7, abs=1e-10), k


def test_jj_is_vectorised():
    cl = make_closure("lun", 0.9)
    w = JohnsonJacksonWall(0.5, 0.9)
    nu, T, s = np.array([0.1, 0.3, 0.5]), np.array([0.2, 1.0, 3.0]), np.array([0.5, -0.2, 0.0])
    r = w.response(nu, T, s, cl)
    for k in ("shear_stress", "energy_flux") + WallResponse.DERIVATIVES:
        v = getattr(r, k)
        assert np.shape(v) == (3,)
        for i in range(3):
            assert v[i] == pytest.approx(getattr(w.response(nu[i], T[i], s[i], cl), k), rel=1e-14)


def test_nu_max_convention():
    cs = make_closure("closed", 0.9)                       # Carnahan-Starling: divergence at 1
    ls = make_closure("closed", 0.9, g0="lun-savage", nu_max=0.6)
    w = JohnsonJacksonWall(0.5, 0.9)
    assert w.wall_packing(cs) == RANDOM_CLOSE_PACKING and w.wall_packing(ls) == 0.6
    assert w.resolved_params(ls)["nu_max"] == 0.6 and w.params()["nu_max"] is None
    w2 = JohnsonJacksonWall(0.5, 0.9, nu_max=0.5)
    ratio = w2.response(0.3, 1.0, 0.4, cs).shear_stress / w.response(0.3, 1.0, 0.4, cs).shear_stress
    assert ratio == pytest.approx(RANDOM_CLOSE_PACKING / 0.5, rel=1e-14)   # ~ 1/nu_w


@pytest.mark.parametrize("kw, name", [
    (dict(specularity=-0.1, e_wall=0.9), r"specularity must be in \[0, 1\]"),
    (dict(specularity=1.1, e_wall=0.9), r"specularity must be in \[0, 1\]"),
    (dict(specularity=float("nan"), e_wall=0.9), "specularity"),
    (dict(specularity=0.5, e_wall=0.0), r"e_wall must be in \(0, 1\]"),
    (dict(specularity=0.5, e_wall=1.2), r"e_wall must be in \(0, 1\]"),
    (dict(specularity=0.5, e_wall="x"), "e_wall"),
    (dict(specularity=0.5, e_wall=0.9, nu_max=0.0), "nu_max"),
    (dict(specularity=0.5, e_wall=0.9, nu_max=1.5), "nu_max")])
def test_bad_input(kw, name):
    with pytest.raises(InputError, match=name) as ei:
        JohnsonJacksonWall(**kw)
    assert "\n" not in str(ei.value)


def test_bad_state_is_refused_not_clipped():
    cl = make_closure("lun", 0.9, g0="lun-savage")
    with pytest.raises(InputError, match="nu must be in"):
        JohnsonJacksonWall(0.5, 0.9).response(0.7, 1.0, 0.1, cl)
    with pytest.raises(InputError, match="Q"):
        SpecifiedWall(float("inf"))
