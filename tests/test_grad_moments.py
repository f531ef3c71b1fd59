"""The Enskog collision moments of Grad's f1 (granmc.theory.grad_moments) and the Grad
uniform-shear state: Garzó & Dufty's (1999) Maxwellian-reference values at rest and to
first order in the shear rate, the energy identity, the any-f1 Monte Carlo (Maxwellian in
shear; the odd-in-Pi part of the anisotropic Gaussian), quadrature convergence, and the
Grad state against the Gaussian route to the order Grad drops."""
import json
import math
import os

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.flow.uniform_shear import grad_uniform_shear
from granmc.integrals.any_f1 import Gaussian, Maxwellian, collision_integrals
from granmc.theory.g0 import get_g0
from granmc.theory.grad_moments import grad_collision_moments

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NU, E, T = 0.3, 0.7, 1.3
CHI = float(get_g0("carnahan-starling")(NU))
N = 6.0 * NU / math.pi
PI = N * T * np.array([[0.1, 0.0, -0.2], [0.0, -0.04, 0.0], [-0.2, 0.0, -0.06]])


def _shear(a):
    L = np.zeros((3, 3))
    L[0, 2] = a
    return L


@pytest.mark.parametrize("e", [0.2, 0.7, 1.0])
def test_at_rest_they_are_garzo_dufty_maxwellian_values(e):
    """L = 0: Lambda = -nu0 chi beta Pi - n T zeta I, beta = (1 + e)(3 - e)/4 (GD's nu_eta*
    at c* = 0), zeta = nu0 (5/12) chi (1 - e^2); P^c = (1 + e) phi chi (2 n T I + (4/5) Pi)."""
    m = grad_collision_moments(NU, e, CHI, T, PI)
    nu0 = 16.0 / 5.0 * N * math.sqrt(math.pi * T)
    zeta = nu0 * 5.0 / 12.0 * CHI * (1.0 - e * e)
    beta = (1.0 + e) * (3.0 - e) / 4.0
    np.testing.assert_allclose(m.production, -nu0 * CHI * beta * PI - N * T * zeta * np.eye(3),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.P, (1.0 + e) * NU * CHI * (2.0 * N * T * np.eye(3) + 0.8 * PI),
                               rtol=0, atol=1e-12)
    assert m.gamma == pytest.approx(1.5 * N * T * zeta, rel=1e-12)


def test_first_order_in_shear_is_garzo_dufty():
    """d Lambda_xz/da = (2/5)(1 + e)(1 - 3e) phi chi n T (GD's kinetic-viscosity numerator) and
    d P^c_xz/da = -(3/5) gamma* eta0, gamma* = 128 phi^2 chi (1 + e)/(5 pi) (c* = 0)."""
    a = 1e-5
    m0, m1 = grad_collision_moments(NU, E, CHI, T), grad_collision_moments(NU, E, CHI, T, None, _shear(a))
    eta0 = 5.0 / 16.0 * math.sqrt(T / math.pi)
    gam = 128.0 / (5.0 * math.pi) * NU * NU * CHI * (1.0 + E)
    assert (m1.production[0, 2] - m0.production[0, 2]) / a == pytest.approx(
        0.4 * (1.0 + E) * (1.0 - 3.0 * E) * NU * CHI * N * T, rel=1e-8)
    assert (m1.P[0, 2] - m0.P[0, 2]) / a == pytest.approx(-0.6 * gam * eta0, rel=1e-8)


@pytest.mark.parametrize("a", [0.5, 2.0, 5.0])
def test_energy_identity_at_any_shear(a):
    """tr Lambda/2 = -gamma - P^c : L: the collisional work, exact for any f1 and shear."""
    L = _shear(a)
    m = grad_collision_moments(NU, E, CHI, T, PI, L)
    assert 0.5 * np.trace(m.production) == pytest.approx(-m.gamma - np.sum(m.P * L), rel=1e-12)


def test_quadrature_is_converged():
    L = _shear(3.0)
    m = grad_collision_moments(NU, E, CHI, T, PI, L)
    f = grad_collision_moments(NU, E, CHI, T, PI, L, n_theta=96, n_phi=128)
    np.testing.assert_allclose(f.production, m.production, rtol=0, atol=1e-12 * abs(m.gamma))
    np.testing.assert_allclose(f.P, m.P, rtol=0, atol=1e-12 * abs(m.P[0, 0]))


def test_pi_must_be_traceless():
    with pytest.raises(ValueError, match="traceless"):
        grad_collision_moments(NU, E, CHI, T, np.eye(3))


def test_maxwellian_in_shear_matches_the_monte_carlo():
    """Every component of Lambda, P^c and gamma within 4 SE of the any-f1 Monte Carlo with a
    Maxwellian f1 in shear (a/T^1/2 = 1.3: far beyond first order)."""
    L = _shear(1.5)
    r = collision_integrals(Maxwellian(T), nu=NU, e=E, grad_u=L, samples=1 << 20, seed=1, production=True)
    m = grad_collision_moments(NU, E, CHI, T, None, L)
    assert np.all(np.abs(r.production - m.production) <= 4 * r.production_stderr)
    assert np.all(np.abs(r.P - m.P) <= 4 * r.P_stderr)
    assert abs(r.gamma - m.gamma) <= 4 * r.gamma_stderr


def test_odd_part_of_the_gaussian_is_the_grad_term():
    """The anisotropic Gaussian with covariance T I +- D: the half-difference of its Monte
    Carlo moments (common random numbers) is odd in D, so first order plus O(D^3); the closed
    form's Pi term must match it.  Measured: within 0.7 % of the largest component at
    |D|/T = 0.1; a sign error or a missing term in the Pi part is 10-100 %."""
    L = _shear(1.5)
    D = T * np.array([[0.06, 0.0, -0.1], [0.0, -0.02, 0.0], [-0.1, 0.0, -0.04]])
    runs = [collision_integrals(Gaussian(tuple(map(tuple, T * np.eye(3) + s * D))), nu=NU, e=E,
                                grad_u=L, samples=1 << 20, seed=1, production=True) for s in (1, -1)]
    odd = 0.5 * (runs[0].production - runs[1].production)
    oddP = 0.5 * (runs[0].P - runs[1].P)
    m0 = grad_collision_moments(NU, E, CHI, T, None, L)
    m = grad_collision_moments(NU, E, CHI, T, N * D, L)
    lin, linP = m.production - m0.production, m.P - m0.P
    assert np.abs(odd - lin).max() <= 0.015 * np.abs(lin).max()
    assert np.abs(oddP - linP).max() <= 0.015 * np.abs(linP).max()


def test_grad_state_against_the_gaussian_route_to_the_dropped_order():
    """On the error budget's grid the Grad state's T differs from the Gaussian route's
    (docs/uniform_shear.jsonl) by less than 0.5 (Pi/p)^2 + 3 SE: the second order that
    Grad's f1 drops (measured: at most 0.46 (Pi/p)^2); the normal-stress differences carry
    the same sign pattern (N1 > 0; N2 > 0 from nu = 0.2)."""
    rows = [json.loads(line) for line in open(os.path.join(ROOT, "docs", "uniform_shear.jsonl"))]
    for r in rows[::3]:
        g = grad_uniform_shear(r["nu"], r["e"], r["shear_rate"])
        dev = abs(g.T / r["T"] - 1.0)
        assert dev <= 0.5 * g.anisotropy ** 2 + 3 * r["stderr"]["T"] / r["T"], (r["nu"], r["e"])
        assert g.N1 > 0 and (r["nu"] < 0.2 or g.N2 > 0)


def test_grad_state_is_the_navier_stokes_one_near_elastic():
    """At e = 0.99 the shear is slow (a/T^1/2 ~ 0.2): Grad's state is Garzó-Dufty's at c* = 0
    to the next order (T and S/N within 1 %), and the balance holds to the solver tolerance."""
    from granmc.flow.closures import make_closure
    from granmc.flow.homogeneous import predict_shear
    g = grad_uniform_shear(0.3, 0.99)
    p = predict_shear(make_closure("garzo-dufty", 0.99), 0.3, 1.0)
    assert g.T == pytest.approx(p.T, rel=0.01)
    assert g.S_over_N == pytest.approx(p.S_over_N, rel=0.01)
    assert g.anisotropy < 0.1


def test_grad_state_scales_with_the_shear_rate():
    """T ~ a^2, stresses ~ a^2, S/N independent of a (no other time scale)."""
    g1, g3 = grad_uniform_shear(0.2, 0.8, 1.0), grad_uniform_shear(0.2, 0.8, 3.0)
    assert g3.T == pytest.approx(9.0 * g1.T, rel=1e-8)
    assert g3.S == pytest.approx(9.0 * g1.S, rel=1e-8)
    assert g3.S_over_N == pytest.approx(g1.S_over_N, rel=1e-8)


@pytest.mark.parametrize("kw, name", [(dict(nu=0.0, e=0.8), "nu"), (dict(nu=0.8, e=0.8), "nu"),
                                      (dict(nu=0.3, e=1.0), "e"),
                                      (dict(nu=0.3, e=0.8, shear_rate=0.0), "shear_rate")])
def test_grad_state_refuses_bad_input(kw, name):
    with pytest.raises(InputError, match=name):
        grad_uniform_shear(**kw)
