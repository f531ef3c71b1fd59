"""Linear stability of steady Couette states (granmc.flow.stability): the
discretisation against the steady solver, the coloured Jacobian, the uniform
modes in closed form, a planted unstable state, and the leading eigenvalue
against a direct implicit time integration of the nonlinear system."""
import math

import numpy as np
import pytest

from granmc.flow.closures import RHO_P, make_closure
from granmc.flow.newton import newton
from granmc.flow.discrete import CouetteSystem
from granmc.flow.couette_plates import solve_couette, solve_couette_gravity
from granmc.flow.stability import TimeDependentCouette, linear_stability

GRAV = dict(L=20, U=8, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002)   # nu 0.38-0.52


def _tdc(r, cl, control):
    inp = r.inputs
    Qb, Qt = (inp["Q_bottom"], inp["Q_top"]) if r.gravity else (inp["Q"], inp["Q"])
    return TimeDependentCouette(cl, r.z, u_bottom=r.u[0], u_top=r.u[-1], Qb=Qb, Qt=Qt, N=r.N,
                                gravity=r.gravity, mode=r.density or "none", rho_bar=r.rho_bar,
                                control=control, P_ref=r.P_zz if r.density != "full" else None,
                                lid_load=float(r.P_zz[-1]))


def _cases():
    lun = make_closure("lun", 0.9)
    yield "flat", lun, solve_couette(lun, L=20, U=1, Q=0.002, N=1, points=21, branches="none")
    yield "full", lun, solve_couette_gravity(lun, density="full", points=21, branches="none", **GRAV)
    cf = make_closure("closed", 0.9)
    yield "mean", cf, solve_couette_gravity(cf, density="mean", rho_bar=0.8, points=21,
                                            branches="none", **GRAV)
    # a heat flux with a density-gradient term (mu_n grad n) in both discretisations
    gd = make_closure("garzo-dufty", 0.8)
    yield "garzo-dufty", gd, solve_couette(gd, L=20, U=3, Q=0.002, N=1 / 3, points=21, branches="none")


@pytest.mark.parametrize("control", ["reservoir", "volume", "lid"])
def test_steady_state_is_an_equilibrium_and_coloured_jacobian_is_exact(control):
    """F(X0) = 0 to rounding for the steady solver's solution (same discretisation),
    and the coloured Jacobian equals the column-by-column one."""
    for name, cl, r in _cases():
        tdc = _tdc(r, cl, control)
        X = tdc.pack(r.nu, r.u, r.T)
        F = tdc.rhs(X)
        scale = np.max(np.abs(tdc.mass_diagonal(X))) * max(np.max(r.T), 1.0)
        assert np.max(np.abs(F)) < 1e-10 * scale, name
        A = tdc.jacobian(X)
        B = tdc.jacobian_dense_fd(X)
        assert np.array_equal(A, B), name
        assert np.allclose(tdc.jacobian(X, sparse=True).toarray(), A, rtol=0, atol=0), name


def _uniform(e, L, U, N, branch, points=21):
    cl = make_closure("lun", e)
    return cl, solve_couette(cl, L=L, U=U, Q=0.0, N=N, points=points, branch=branch,
                             branches="none")


@pytest.mark.parametrize("e, L, U, N", [(0.95, 10, 2, 2), (0.99, 10, 2, 40), (0.9, 10, 0.5, 1)])
def test_uniform_modes_in_closed_form(e, L, U, N):
    """Pressure control: the uniform mode obeys 3/2 rho dT/dt = f(nu(T), T) along the
    isobar, s = (df/dT)|_p / (3/2 rho); volume control: nu is fixed, s = (f_T)|_nu/(3/2 rho)
    = -gamma/(3/2 rho T) at a root.  Both against the eigenvalues."""
    up = 2 * U / L
    for branch in ("dense", "dilute"):
        cl, r = _uniform(e, L, U, N, branch)
        nu, T = r.nu[0], r.T[0]
        rho = RHO_P * nu

        def f_on_isobar(T_):
            nu_ = cl.nu_from_pressure(np.array([float(N)]), np.array([T_]))
            return float(cl.shear_viscosity(nu_, T_)[0] * up ** 2 - cl.dissipation(nu_, T_)[0])

        d = 1e-5 * T
        s_p = (f_on_isobar(T + d) - f_on_isobar(T - d)) / (2 * d) / (1.5 * rho)
        s_v = -float(cl.dissipation(np.array([nu]), T)[0]) / (1.5 * rho * T)
        ev_p = linear_stability(r, cl, control="reservoir").eigenvalues
        ev_v = linear_stability(r, cl, control="volume").eigenvalues
        assert np.min(np.abs(ev_p - s_p)) < 1e-7 * abs(s_p)
        assert np.min(np.abs(ev_v - s_v)) < 1e-7 * abs(s_v)
        # the one-line argument: stable iff f goes from - to + as nu grows, i.e. df/dT < 0
        if branch == "dilute":
            assert s_p > 0 and ev_p[0] == pytest.approx(s_p, rel=1e-7)


def test_planted_unstable_state_is_called_unstable():
    """Newton started at the dilute uniform root converges there (it is a steady state);
    the eigenvalue test calls it unstable (pressure control), the dense one stable."""
    cl = make_closure("lun", 0.95)
    prob = CouetteSystem(cl, gap=10.0, n=21, z0=-5.0, dU=4.0, Qb=0.0, Qt=0.0, N=2.0)
    nu0, T0 = 0.02248, 42.6                       # near the dilute root of the table's first row
    x0 = np.concatenate([np.full(21, math.log(T0)),
                         np.full(21, math.log(nu0 / (1 - nu0))), [0.47]])
    x, it, res = newton(prob, x0)
    f = prob.fields(x)
    assert abs(f["nu"][0] - 0.0224809) < 1e-6 and np.ptp(f["nu"]) < 1e-12
    r = solve_couette(cl, L=10, U=2, Q=0, N=2, points=21, branch="dilute", branches="none")
    assert np.allclose(r.nu, f["nu"], rtol=1e-9)
    st = linear_stability(r, cl, control="reservoir")
    assert not st.stable and st.leading_eigenvalue.real > 0.05
    assert linear_stability(r, cl).stable           # a loaded lid stabilises it (test_lid.py)
    r = solve_couette(cl, L=10, U=2, Q=0, N=2, points=21, branches="none")
    assert linear_stability(r, cl).stable


def _implicit_euler(tdc, X0, dX, dt, steps, A):
    """Backward Euler on the nonlinear M(X) dX/dt = F(X), Newton with the frozen
    matrix M0/dt - A; returns ||X_k - X0|| (scaled) at every step."""
    M0 = tdc.mass_diagonal(X0)
    K = np.diag(M0) / dt - A
    lu = __import__("scipy.linalg", fromlist=["lu_factor"]).lu_factor(K)
    from scipy.linalg import lu_solve
    sc = tdc.scales(X0)
    X = X0 + dX
    out = []
    for _ in range(steps):
        Xn = X.copy()
        for _ in range(20):
            G = tdc.mass_diagonal(Xn) * (Xn - X) / dt - tdc.rhs(Xn)
            delta = lu_solve(lu, -G)
            Xn += delta
            if np.max(np.abs(delta / sc)) < 1e-15:
                break
        X = Xn
        out.append(np.linalg.norm((X - X0) / sc))
    return np.array(out)


@pytest.mark.parametrize("control, branch", [
    ("reservoir", "dilute"), ("reservoir", "dense"),
    pytest.param("volume", "dense", marks=pytest.mark.slow)])
def test_leading_eigenvalue_matches_time_integration(control, branch):
    """Growth (dilute, pressure control) or decay rate of a small random perturbation
    under backward Euler of the nonlinear system against Re s of the leading eigenvalue
    (backward Euler's rate for s is -ln(1 - s dt)/dt)."""
    cl, r = _uniform(0.95, 10, 2, 2, branch, points=21)
    tdc = _tdc(r, cl, control)
    X0 = tdc.pack(r.nu, r.u, r.T)
    st = linear_stability(r, cl, control=control)
    s = st.leading_eigenvalue
    assert abs(s.imag) < 1e-12
    gap = st.eigenvalues[0].real - max(e.real for e in st.eigenvalues[1:])
    rng = np.random.default_rng(1)
    dX = 1e-7 * tdc.scales(X0) * rng.standard_normal(tdc.size)
    if control == "pressure":
        dX[tdc.blocks["nu"]] = 0.0          # start on the constraint manifold (nearly)
    else:                                   # no mass change: no component along the mass mode
        dn = dX[tdc.blocks["nu"]]
        dX[tdc.blocks["nu"]] = dn - np.dot(tdc.V, dn) / tdc.V.sum()
    dt = 0.1
    t_end = 18.0 / gap                      # the second mode has decayed by e^-9 relative at t_end/2
    steps = int(t_end / dt)
    norms = _implicit_euler(tdc, X0, dX, dt, steps, tdc.jacobian(X0))
    k0 = steps // 2
    rate = math.log(norms[-1] / norms[k0]) / ((steps - 1 - k0) * dt)
    expected = -math.log(1 - s.real * dt) / dt
    assert rate == pytest.approx(expected, rel=1e-4), (rate, expected, s)   # measured: 3e-6



def _tracked_cases():
    lun, cf = make_closure("lun", 0.9), make_closure("closed", 0.9)
    gd, band = make_closure("garzo-dufty", 0.8), make_closure("lun", 0.95)
    yield "flat", lun, lambda n: solve_couette(lun, L=20, U=1, Q=0.002, N=1, points=n, branches="none")
    yield "full", lun, lambda n: solve_couette_gravity(lun, density="full", points=n, branches="none", **GRAV)
    yield "mean", cf, lambda n: solve_couette_gravity(cf, density="mean", rho_bar=0.8, points=n,
                                                      branches="none", **GRAV)
    yield "garzo-dufty", gd, lambda n: solve_couette(gd, L=20, U=3, Q=0.002, N=1 / 3, points=n,
                                                     branches="none")
    # the shear-banding case's symmetric state: an unstable antisymmetric mode
    yield "band", band, lambda n: solve_couette(band, L=30, U=1, Q=0.0005, N=0.05, points=n, branches="none")


@pytest.mark.parametrize("control", ["reservoir", "volume", "lid"])
def test_a_refined_grid_tracks_the_coarse_leading_eigenvalues(control):
    """The grid check's refined grid computes only the eigenvalues that continue
    the coarser grid's leading ones (shifted inverse iteration); they are the
    dense spectrum's, the leading one included, with the same verdict; and a
    coarse value that leads the iteration onto the mass mode falls back to
    every eigenvalue."""
    from granmc.flow.stability import TRACKED_MODES, _stability, system_of_result
    for name, cl, solve in _tracked_cases():
        coarse = linear_stability(solve(31), cl, control=control)
        tdc, X = system_of_result(solve(61), cl, control=control)
        full = _stability(tdc, X, control, "dense")
        tracked = _stability(tdc, X, control, "dense", near=coarse)
        assert tracked.method.startswith("tracked"), (name, tracked.method)
        assert tracked.leading_eigenvalue == pytest.approx(full.leading_eigenvalue, rel=1e-7), name
        assert tracked.stable == full.stable and tracked.marginal == full.marginal
        assert TRACKED_MODES <= len(tracked.eigenvalues) <= 2 * TRACKED_MODES
        for s in tracked.eigenvalues:
            assert np.min(np.abs(full.eigenvalues - s)) <= 1e-7 * abs(s), name
        if name == "band":
            assert not full.stable and tracked.vector["unstable"][0][0] == tracked.leading_eigenvalue
        # two coarse values that lead to the same eigenvalue: a mode was lost
        s0 = complex(full.leading_eigenvalue)
        coarse.eigenvalues = np.array([s0, s0 * (1 + 1e-4) + 1e-4j * abs(s0)])
        back = _stability(tdc, X, control, "dense", near=coarse)
        assert back.method == "dense" and back.leading_eigenvalue == full.leading_eigenvalue
        if control != "reservoir":
            coarse.eigenvalues = np.array([0.0])      # the mass mode's value
            back = _stability(tdc, X, control, "dense", near=coarse)
            assert back.method == "dense" and back.leading_eigenvalue == full.leading_eigenvalue
