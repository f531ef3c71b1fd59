"""Property tests (hypothesis) of the shear solvers (solve_couette, solve_couette_gravity):
a CouetteResult with finite
profiles and T > 0 everywhere, or InputError / ConvergenceError; and exact
properties of the discrete solution: the boundary data, the discrete global
energy balance S dU = Q_b + Q_t + sum_i w_i gamma_i (the scheme is conservative,
so it holds to the Newton tolerance), and the two scaling invariances of the
gravity-free problem (scaling closures) ((U, Q) -> (cU, cQ) gives T -> c^2 T; (N, Q) -> (cN, cQ)
gives S -> cS with T unchanged).
"""
import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from conftest import prop_settings

import granmc as g
from granmc.errors import ConvergenceError, InputError

pytestmark = [pytest.mark.property, pytest.mark.filterwarnings("ignore::RuntimeWarning")]


_settings = prop_settings


def _logu(lo, hi):
    return st.builds(lambda mant, ex: mant * 10.0 ** ex, st.floats(1.0, 9.99), st.integers(lo, hi - 1))


# ------------------------------------------------------------------ shear
pos = _logu(-3, 4)


def _check_profile(r, L, U, N, points):
    for a in (r.z, r.u, r.T, r.nu, r.q_z, r.P_zz):
        assert a.shape == (points,) and np.all(np.isfinite(a))
    assert np.all(r.T > 0)
    assert np.all((r.nu > 0) & (r.nu < 1))
    assert math.isfinite(r.S) and math.isfinite(r.S_over_N)
    assert r.lam is None or math.isfinite(r.lam)        # None: closure without the scaling structure
    assert isinstance(r.warnings, list)
    assert r.S_over_N == pytest.approx(r.S / N, rel=1e-15)
    assert r.z[0] == pytest.approx(r.z[-1] - L, rel=1e-12, abs=1e-12 * L)


def _energy_balance(closure, r, dU, Qb, Qt):
    """(shear work, boundary fluxes + dissipation) of the discrete solution; the
    dissipation from the closure's own gamma(nu, T) at the vertices."""
    h = r.z[1] - r.z[0]
    w = np.full(r.z.size, h)
    w[0] = w[-1] = 0.5 * h
    diss = float(np.dot(w, closure.dissipation(r.nu, r.T)))
    work = abs(r.S) * dU
    return work, Qb + Qt + diss


@pytest.mark.slow
@_settings(80)
@given(kind=st.sampled_from(["closed", "closed", "lun"]), e=st.floats(0, 1), alpha=st.floats(0, 4),
       L=pos, U=st.one_of(st.just(0.0), st.floats(-50, 50)), Q=st.floats(-10, 10), N=pos,
       points=st.integers(5, 41))
def test_solve_couette_domain(kind, e, alpha, L, U, Q, N, points):
    # every e in [0, 1] and alpha >= 0 is a valid closure: no example is dropped
    c = g.LunClosure(e) if kind == "lun" else g.ClosedFormClosure(e, alpha)
    try:
        r = g.solve_couette(c, L=L, U=U, Q=Q, N=N, points=points)
    except ConvergenceError as exc:
        assert exc.reason in ("no_positive_solution", "no_stable_state", "max_iter", "singular", "no_descent",
                              "under_resolved", "continuation", "packing")
        return
    _check_profile(r, L, U, N, points)
    assert r.u[0] == pytest.approx(-U, rel=1e-8, abs=1e-12) and r.u[-1] == pytest.approx(U, rel=1e-8, abs=1e-12)
    assert r.q_z[0] == -Q and r.q_z[-1] == Q
    np.testing.assert_allclose(r.P_zz, N, rtol=1e-12)          # P_zz = N (59)
    assert r.lam is None or r.lam < math.pi ** 2
    assert np.sign(r.S) == np.sign(U) or U == 0
    work, out = _energy_balance(c, r, 2 * abs(U), Q, Q)
    assert work == pytest.approx(out, rel=1e-7, abs=1e-9 * (abs(Q) + out))


@pytest.mark.slow
@_settings(40)
@given(e=st.floats(0.05, 0.99), alpha=st.floats(0, 4), L=st.floats(1, 50), U=st.floats(0.1, 20),
       Q=st.floats(-1, 1), N=st.floats(0.1, 10), c=st.floats(0.2, 5))
def test_solve_couette_scaling_invariances(e, alpha, L, U, Q, N, c):
    cl = g.ClosedFormClosure(e, alpha)
    try:
        a = g.solve_couette(cl, L=L, U=U, Q=Q, N=N, points=41)
    except ConvergenceError:
        return
    def scaled(**kw):
        # T scales exactly; nu follows N/T, so a scaled state may pass the densest
        # packing, and then it is refused; or it is another state, which a loaded lid
        # may not hold (no stable state): refused for these reasons only
        try:
            return g.solve_couette(cl, L=L, points=41, **kw)
        except ConvergenceError as exc:
            assert exc.reason in ("packing", "no_stable_state"), exc
            return None
    b = scaled(U=c * U, Q=c * Q, N=N)
    if b is not None:
        np.testing.assert_allclose(b.T, c * c * a.T, rtol=1e-7)
        assert b.S == pytest.approx(a.S, rel=1e-7)
    d = scaled(U=U, Q=c * Q, N=c * N)
    if d is not None:
        np.testing.assert_allclose(d.T, a.T, rtol=1e-7)
        assert d.S == pytest.approx(c * a.S, rel=1e-7)
        assert d.S_over_N == pytest.approx(a.S_over_N, rel=1e-7)


@pytest.mark.slow
@_settings(40)
@given(e=st.floats(0, 1), alpha=st.floats(0, 4), L=_logu(-1, 2), U=st.one_of(st.just(0.0), st.floats(-20, 20)),
       Qb=st.floats(-5, 5), Qt=st.floats(-5, 5), N=_logu(-1, 3), G=st.one_of(st.just(0.0), _logu(-3, 1)),
       rho_frac=st.floats(0.0, 1.0, exclude_max=True), density=st.sampled_from(["mean", "mean", "mean", "full"]),
       points=st.integers(5, 41))
def test_solve_couette_gravity_domain(e, alpha, L, U, Qb, Qt, N, G, rho_frac, density, points):
    c = g.ClosedFormClosure(e, alpha)
    rho_bar = rho_frac * 6 / math.pi if density == "mean" else None
    try:
        r = g.solve_couette_gravity(c, L=L, U=U, N=N, G=G, Q_bottom=Qb, Q_top=Qt, density=density,
                                    rho_bar=rho_bar, points=points)
    except InputError as exc:
        assert "\n" not in str(exc)
        assert density == "mean" and N - rho_bar * G * L <= 0, str(exc)
        return
    except ConvergenceError as exc:
        assert exc.reason in ("no_positive_solution", "no_stable_state", "max_iter", "singular", "no_descent",
                              "under_resolved", "continuation", "packing")
        return
    _check_profile(r, L, U, N, points)
    assert r.u[0] == 0.0 and r.u[-1] == pytest.approx(U, rel=1e-8, abs=1e-12)
    assert r.q_z[0] == -Qb and r.q_z[-1] == Qt
    assert r.P_zz[0] == pytest.approx(N, rel=1e-12)
    assert np.all(r.P_zz > 0) and np.all(np.diff(r.P_zz) <= 1e-12 * N)   # pressure falls upwards
    work, out = _energy_balance(c, r, abs(U), Qb, Qt)
    assert work == pytest.approx(out, rel=1e-7, abs=1e-9 * (abs(Qb) + abs(Qt) + out))


def test_gravity_solver_at_zero_gravity():
    """G = 0 with density="mean" (rho_bar given; it once raised TypeError on the
    gravity-free branch) is plane Couette flow between a wall at rest and one at
    U.  With Q = 0 the profile is uniform, and the J&S closed forms' balance of
    production and dissipation gives, whatever nu, T = (2 + alpha) u'^2 / (30 (1 - e))
    and S/N = sqrt(6 (2 + alpha)(1 - e) / (5 pi)) at the shear rate u' = U/L
    (granmc.flow.homogeneous): an analytic answer the solver does not use."""
    e, alpha, L, U, N = 0.5, 1.0, 1.0, 1.0, 1.0
    r = g.solve_couette_gravity(g.ClosedFormClosure(e, alpha), L=L, U=U, N=N, G=0.0, Q_bottom=0.0,
                                Q_top=0.0, rho_bar=0.5, points=21)
    rate = U / L
    np.testing.assert_allclose(r.T, (2 + alpha) * rate ** 2 / (30 * (1 - e)), rtol=1e-12)
    assert r.S_over_N == pytest.approx(math.sqrt(6 * (2 + alpha) * (1 - e) / (5 * math.pi)), rel=1e-12)
    np.testing.assert_allclose(r.u, rate * (r.z - r.z[0]), rtol=0, atol=1e-12)   # u(0) = 0, u(L) = U
    np.testing.assert_allclose(r.P_zz, N, rtol=1e-12)
    np.testing.assert_allclose(r.nu, r.nu[0], rtol=1e-12)
