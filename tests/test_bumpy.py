"""granmc.flow.bumpy: the bumpy wall model (table, response, derivatives, input)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.flow.bumpy import S_MAX, BumpyWall, wall_table
from granmc.flow.closures import RHO_P, make_closure
from granmc.flow.walls import (JohnsonJacksonWall, WallResponse,
                               finite_difference_response, make_wall)
from granmc.integrals.wall import reduced_integrals, wall_mc, wall_quadrature

WALLS = [BumpyWall(1.0, 1.0, 0.86), BumpyWall(1.0, 1.3, 0.9, "square", contact="g0"),
         BumpyWall(2.0, 2.4, 0.7, "hexagonal")]


@pytest.fixture(scope="module")
def closure():
    return make_closure("lun", e=0.9)


@pytest.mark.slow
@pytest.mark.parametrize("w", WALLS, ids=repr)
def test_table_error_against_quadrature(w):
    """The stated error holds at points the build did not use (random s_hat)."""
    tab = w.table
    assert tab.max_rel_error < 1e-10 and tab.seconds > 0
    s = np.random.default_rng(5).uniform(-S_MAX, S_MAX, 40)
    Sx, dSx, D, dD = tab(s)
    ref = reduced_integrals(w.geometry, s)
    np.testing.assert_allclose(Sx, ref["Sx"], rtol=1e-10)
    np.testing.assert_allclose(D, ref["D"], rtol=1e-10)
    np.testing.assert_allclose(dSx, ref["dSx"], rtol=1e-8)
    np.testing.assert_allclose(dD, -3 * ref["Sx"], rtol=1e-8)
    np.testing.assert_allclose(tab.normal(s), ref["Sz"], rtol=1e-10)


@pytest.mark.parametrize("w", WALLS, ids=repr)
def test_outer_table_against_quadrature(w):
    """Beyond S_MAX (slip many thermal speeds, T -> 0) the outer table holds too."""
    rng = np.random.default_rng(6)
    s = np.concatenate([S_MAX * 10 ** rng.uniform(0, 4, 30), [S_MAX * 1.0001, 1e7]])
    s = s * rng.choice([-1, 1], s.size)
    Sx, dSx, D, dD = w.table(s)
    ref = reduced_integrals(w.geometry, s)
    np.testing.assert_allclose(Sx, ref["Sx"], rtol=1e-10)
    np.testing.assert_allclose(D, ref["D"], rtol=1e-10)
    np.testing.assert_allclose(dSx, ref["dSx"], rtol=1e-8)
    np.testing.assert_allclose(dD, -3 * ref["Sx"], rtol=1e-8)
    np.testing.assert_allclose(w.table.normal(s), ref["Sz"], rtol=1e-10)


def test_table_is_cached():
    a = BumpyWall(1.0, 1.0, 0.5)
    b = BumpyWall(1.0, 1.0, 0.99)
    assert a.table is b.table                 # e_w enters analytically: one table per geometry
    assert wall_table(a.geometry) is a.table


@pytest.mark.parametrize("w", WALLS, ids=repr)
@pytest.mark.parametrize("nu, T, slip", [(0.3, 2.0, 0.8), (0.05, 0.3, -1.2), (0.45, 1.0, 0.01),
                                         (0.2, 0.01, 2.0), (0.3, 1e-6, -3.0)])   # the last two beyond S_MAX
def test_response_against_the_integrals(w, closure, nu, T, slip):
    """shear_stress = n_c T tau_x and energy_flux = n_c T^{3/2} (slip work -
    dissipation) with the quadrature's reduced integrals."""
    r = w.response(nu, T, slip, closure)
    q = wall_quadrature(w.geometry, slip / math.sqrt(T), w.e_wall)
    g = closure.g0(nu)
    chi = g if w.contact == "g0" else 1 + 4 * nu * g
    nc = RHO_P * nu * chi
    assert r.shear_stress == pytest.approx(nc * T * q["tau_x"], rel=1e-10)
    assert r.energy_flux == pytest.approx(nc * T ** 1.5 * q["energy_flux"], rel=1e-9)
    assert r.shear_stress * slip < 0
    assert w.normal_stress(nu, T, slip, closure) == pytest.approx(nc * T * q["tau_z"], rel=1e-10)


@pytest.mark.parametrize("w", WALLS, ids=repr)
@pytest.mark.parametrize("nu, T, slip", [(0.3, 2.0, 0.8), (0.1, 0.5, -0.3), (0.4, 1.0, 0.0),
                                         (0.2, 0.01, 2.0), (0.3, 1e-4, 1.0)])
def test_derivatives_against_finite_differences(w, closure, nu, T, slip):
    r = w.response(nu, T, slip, closure)
    f = finite_difference_response(w, nu, T, slip, closure)
    scale = {"shear": max(abs(r.shear_stress), abs(r.dshear_dslip)),
             "flux": max(abs(r.energy_flux), abs(r.dflux_dslip), abs(r.dflux_dT))}
    for name in WallResponse.DERIVATIVES:
        a, b = getattr(r, name), getattr(f, name)
        key = "shear" if "shear" in name else "flux"
        assert a == pytest.approx(b, rel=1e-6, abs=1e-7 * scale[key]), name


def test_array_response_equals_scalar(closure):
    w = WALLS[0]
    nu = np.array([0.1, 0.3, 0.2])
    T = np.array([1.0, 2.0, 0.01])
    slip = np.array([0.5, -0.2, 3.0])          # the last beyond the table
    ra = w.response(nu, T, slip, closure)
    for i in range(3):
        rs = w.response(float(nu[i]), float(T[i]), float(slip[i]), closure)
        for name in ("shear_stress", "energy_flux") + WallResponse.DERIVATIVES:
            assert getattr(ra, name)[i] == pytest.approx(getattr(rs, name), rel=1e-12), name


def test_slip_reversal_flips_the_shear_only(closure):
    for w in WALLS:
        a = w.response(0.3, 1.5, 0.7, closure)
        b = w.response(0.3, 1.5, -0.7, closure)
        assert b.shear_stress == -a.shear_stress
        assert b.energy_flux == a.energy_flux
        assert w.response(0.3, 1.5, 0.0, closure).shear_stress == 0.0


@pytest.mark.slow
def test_response_against_mc(closure):
    """The whole chain once against the collision Monte Carlo."""
    w = WALLS[2]
    nu, T, slip = 0.25, 1.3, 1.1
    r = w.response(nu, T, slip, closure)
    mc = wall_mc(w.geometry, slip / math.sqrt(T), w.e_wall, samples=1 << 20, seed=9)
    nc = w.contact_density(nu, closure)
    assert abs(r.shear_stress - nc * T * mc["tau_x"]) < 4 * nc * T * mc.se("tau_x")
    assert abs(r.energy_flux - nc * T ** 1.5 * mc["energy_flux"]) < 4 * nc * T ** 1.5 * mc.se("energy_flux")


def test_contact_factors(closure):
    cs = make_closure("lun", e=0.9)              # Carnahan-Starling g0
    w = BumpyWall(1.0, 1.0, 0.9)
    for nu in (0.0, 0.2, 0.45):
        chi, dchi = w.contact_factor(nu, cs)
        # 1 + 4 nu g0 is the Carnahan-Starling compressibility factor p/(n T)
        assert chi == pytest.approx((1 + nu + nu ** 2 - nu ** 3) / (1 - nu) ** 3, rel=1e-12)
        h = 1e-6
        num = (w.contact_factor(nu + h, cs)[0] - w.contact_factor(max(nu - h, 0), cs)[0]) / (
            nu + h - max(nu - h, 0))
        assert dchi == pytest.approx(num, rel=1e-5)
    assert BumpyWall(1.0, 1.0, 0.9, contact="g0").contact_factor(0.3, cs)[0] == pytest.approx(cs.g0(0.3))
    # elastic wall at rest, contact theorem: the normal traction is the pressure n T (1 + 4 nu g0)
    we = BumpyWall(1.0, 1.2, 1.0, "hexagonal")
    nu, T = 0.3, 1.7
    assert we.normal_stress(nu, T, 0.0, cs) == pytest.approx(
        RHO_P * nu * T * (1 + 4 * nu * cs.g0(nu)), rel=1e-12)


def test_equivalent_specularity(closure):
    """At small slip the JJ wall with the equivalent phi has the bumpy wall's shear."""
    w = WALLS[0]
    nu, T, slip = 0.3, 1.0, 1e-4
    phi = w.equivalent_specularity(nu, closure, nu_w=0.64)
    assert 0 < phi < 1
    jj = JohnsonJacksonWall(phi, w.e_wall, nu_max=0.64)
    assert jj.response(nu, T, slip, closure).shear_stress == pytest.approx(
        w.response(nu, T, slip, closure).shear_stress, rel=1e-6)


def test_registered_and_made_by_name():
    from granmc.names import WALLS
    assert WALLS.get("bumpy").load() is BumpyWall
    w = make_wall("bumpy", diameter=1.0, spacing=1.0, e_wall=0.86, lattice="hexagonal")
    assert isinstance(w, BumpyWall) and w.to_dict()["model"] == "bumpy"
    assert w.params() == {"diameter": 1.0, "spacing": 1.0, "e_wall": 0.86,
                          "lattice": "hexagonal", "contact": "contact-theorem",
                          "integrals": "one-collision"}
    assert w == BumpyWall(1.0, 1.0, 0.86, "hexagonal") and hash(w) == hash(BumpyWall(1.0, 1.0, 0.86, "hexagonal"))
    assert w != BumpyWall(1.0, 1.0, 0.86, "hexagonal", integrals="traced")


@pytest.mark.parametrize("kw, word", [
    (dict(diameter=0.0, spacing=0.5, e_wall=0.9), "diameter"),
    (dict(diameter=-1.0, spacing=0.5, e_wall=0.9), "diameter"),
    (dict(diameter=1.0, spacing=0.0, e_wall=0.9), "spacing"),
    (dict(diameter=1.0, spacing=math.sqrt(2), e_wall=0.9), "spacing"),
    (dict(diameter=1.0, spacing=1.8, e_wall=0.9, lattice="hexagonal"), "spacing"),
    (dict(diameter=1.0, spacing=1.0, e_wall=0.0), "e_wall"),
    (dict(diameter=1.0, spacing=1.0, e_wall=1.2), "e_wall"),
    (dict(diameter=1.0, spacing=1.0, e_wall=0.9, lattice="triangular"), "lattice"),
    (dict(diameter=1.0, spacing=1.0, e_wall=0.9, contact="flat"), "contact"),
])
def test_bad_input(kw, word):
    with pytest.raises(InputError, match=word):
        BumpyWall(**kw)


def test_spacing_message_names_the_range():
    with pytest.raises(InputError, match=r"spacing must be in \(0, 1\.41421\) .*passes.*got 1\.5"):
        BumpyWall(1.0, 1.5, 0.9)
    with pytest.raises(InputError, match=r"spacing must be in \(0, 2\.59808\) for a hexagonal"):
        BumpyWall(2.0, 2.6, 0.9, "hexagonal")
    # hexagonal admits up to sqrt(3) (1 + sigma_w)/2
    BumpyWall(1.0, 1.7, 0.9, "hexagonal")


def test_bad_state(closure):
    w = WALLS[0]
    for T in (0.0, -1.0, math.nan):
        with pytest.raises(InputError, match="T"):
            w.response(0.3, T, 0.1, closure)
    with pytest.raises(InputError, match="nu"):
        w.response(1.2, 1.0, 0.1, closure)
    with pytest.raises(InputError, match="slip"):
        w.response(0.3, 1.0, math.inf, closure)
    with pytest.raises(InputError, match="T"):
        w.response(np.array([0.3]), np.array([0.0]), np.array([0.1]), closure)


def test_check_gap():
    w = BumpyWall(1.0, 1.0, 0.9)
    w.check_gap(2.5)
    for L in (2.0, 1.0, 0.0):
        with pytest.raises(InputError, match="L"):
            w.check_gap(L)
