"""The loaded-lid control (granmc.flow.stability, control="lid"): a massless lid
carries the load N, mass is conserved and the gap is free.

The check against an independent derivation: for a uniform state the
homogeneous dilation obeys two ODEs.  With mass conserved, nu L = const, so a
dilation dL/L = -dnu/nu lowers the shear rate as u' ~ nu; the lid's balance
p - eta w_z = N (eta = zeta + 4 mu / 3) fixes the dilation rate
w_z = (p - N)/eta; and the compression work -P_zz w_z = -N w_z enters the energy:

    dnu/dt = -nu (p - N)/eta,
    3/2 rho dT/dt = mu u'(nu)^2 - gamma - (N + gamma_1) (p - N)/eta,

(gamma_1 the cooling rate's tr D coefficient).  The vertical inertia is left
out, so the discrete system's eigenvalue of that mode must tend to the 2x2
one as (s L / c)^2: a factor 4 per halving of the gap.
"""
import numpy as np
import pytest

from granmc.flow.branches import uniform_roots
from granmc.flow.closures import RHO_P, make_closure
from granmc.flow.couette_plates import solve_couette
from granmc.flow.stability import linear_stability, stability_of_state, system_of_result
from granmc.flow.transient import along_mode, integrate_couette


def _one(f, nu, T):
    return float(f(np.array([nu]), np.array([T]))[0])


def homogeneous_dilation_rate(cl, nu, T, N, shear_rate):
    """The slow eigenvalue of the 2x2 system of the module docstring."""
    def opt(name):
        v = getattr(cl, name)(np.array([nu]), np.array([T]))
        return 0.0 if v is None else float(v[0])
    eta = opt("bulk_viscosity") + 4.0 / 3.0 * _one(cl.shear_viscosity, nu, T)
    g1 = opt("dilatational_cooling")

    def f(a, b):     # heating minus cooling at mass-conserving shear rate u' nu / nu0
        return _one(cl.shear_viscosity, a, b) * (shear_rate * a / nu) ** 2 - _one(cl.dissipation, a, b)

    def d(fun, k):
        h = 1e-6
        if k == 0:
            return (fun(nu * (1 + h), T) - fun(nu * (1 - h), T)) / (2 * h * nu)
        return (fun(nu, T * (1 + h)) - fun(nu, T * (1 - h))) / (2 * h * T)

    def p(a, b):
        return _one(cl.pressure, a, b)
    rho = RHO_P * nu
    M = np.array([[-nu * d(p, 0) / eta, -nu * d(p, 1) / eta],
                  [(d(f, 0) - (N + g1) * d(p, 0) / eta) / (1.5 * rho),
                   (d(f, 1) - (N + g1) * d(p, 1) / eta) / (1.5 * rho)]])
    lam = np.linalg.eigvals(M)
    return lam[np.argmin(np.abs(lam))]


@pytest.mark.parametrize("closure", ["lun", "closed"])
def test_uniform_mode_tends_to_the_homogeneous_dilation_closed_form(closure):
    cl = make_closure(closure, 0.95)
    N, up = 2.0, 0.4
    for rt in uniform_roots(cl, up, N):
        nu, T = rt["nu"], rt["T"]
        s2 = homogeneous_dilation_rate(cl, nu, T, N, up)
        errs = []
        for L in (4.0, 2.0, 1.0):
            z = np.linspace(-L / 2, L / 2, 11)
            st = stability_of_state(cl, z, np.full(11, nu), z * up, np.full(11, T), Qb=0, Qt=0, N=N,
                                    P_zz=np.full(11, N), control="lid")
            ev = st.eigenvalues
            errs.append(abs(ev[np.argmin(np.abs(ev - s2))] - s2) / abs(s2))
        assert errs[-1] < 2e-3
        assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.15)
        assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.15)


def test_the_lid_stabilises_the_dilute_uniform_state():
    """e 0.95, L 10, U 2, Q 0, N 2: the dilute state grows against a reservoir
    (+5.9e-2) and decays under a lid (-3.9e-2), the 2x2 closed form's -3.93e-2."""
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, L=10, U=2, Q=0, N=2, points=31)
    dil = min(r.branches, key=lambda b: b.nu_mean).result
    res = linear_stability(dil, cl, control="reservoir").leading_eigenvalue.real
    lid = linear_stability(dil, cl, control="lid")
    assert res == pytest.approx(0.0591, abs=5e-4)
    assert lid.leading_eigenvalue.real == pytest.approx(-0.0393, abs=5e-4) and lid.stable
    assert "0 nodes" in lid.leading_mode and lid.discarded == 1     # the mass mode
    s2 = homogeneous_dilation_rate(cl, float(dil.nu[0]), float(dil.T[0]), 2.0, 0.4)
    assert lid.leading_eigenvalue.real == pytest.approx(s2.real, rel=1e-3)


def test_the_lid_system_jacobian_and_equilibrium():
    cl = make_closure("lun", 0.9)
    r = solve_couette(cl, L=20, U=1, Q=0.001, N=0.5, points=21, branches="none")
    sys_, X = system_of_result(r, cl, control="lid")
    assert np.max(np.abs(sys_.rhs(X))) < 1e-13
    A, B = sys_.jacobian(X), sys_.jacobian_dense_fd(X)
    assert np.max(np.abs(A - B)) <= 1e-12 * np.max(np.abs(B))
    assert sys_.gap(X) == pytest.approx(20.0)


def test_a_perturbation_under_the_lid_moves_the_lid_keeps_the_mass_and_decays_at_the_eigenvalue():
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, L=10, U=2, Q=0, N=2, points=21)
    dil = min(r.branches, key=lambda b: b.nu_mean).result
    st = linear_stability(dil, cl, control="lid")
    sys_, X = st.vector["system"], st.vector["X"]
    s0 = st.leading_eigenvalue.real
    t_end = 8.0 / abs(s0)
    tr = integrate_couette(sys_, along_mode(st, 1e-5), t_end, rtol=1e-10, atol=1e-13)
    gaps = tr.X[:, sys_.blocks["L"]][:, 0]
    assert np.ptp(gaps) > 1e-6 * 10          # the lid moved
    Vh = sys_.V / sys_.gap0
    mass = [float(np.sum(Vh * sys_.gap(x) * x[sys_.blocks["nu"]])) for x in tr.X]
    assert np.ptp(mass) < 1e-12 * mass[0]
    sl = sys_.blocks["T"]
    a = np.max(np.abs(tr.X[:, sl] - X[sl]), axis=1)
    i = int(np.searchsorted(tr.t, 0.3 * t_end))
    assert np.log(a[-1] / a[i]) / (tr.t[-1] - tr.t[i]) == pytest.approx(s0, rel=0.01)
