"""Tests of the plane-Couette solver (section 7) against verified analytic solutions."""
import json
import math

import numpy as np
import pytest

from granmc.flow.closures import ClosedFormClosure
from granmc.flow.lun import LunCollisionalClosure
from granmc.flow.couette_plates import ConvergenceError, solve_couette, solve_couette_gravity
from granmc import cli
from granmc.theory.validity import VALIDITY_CODES  # the validity report is checked in test_validity.py

# U and N chosen so that every state below stays under random close packing (nu <= 0.64):
# with the seed's closure nu follows from N/U^2 at fixed Q/(U N), lambda and S/N
E, ALPHA, L, U, N = 0.9, 1.0, 20.0, 3.0, 1.0 / 3.0
CF = ClosedFormClosure(E, ALPHA)
#: gravity: a faster plate keeps the bed below packing (nu 0.38-0.52 at G = 0.002)
UG, NG = 8.0, 1.0


def s_over_n_66(e, alpha, Q, U, N):
    """Corrected (66): (S/N)^2 - Q/(UN) (S/N) - 6(1-e)(2+alpha)/(5 pi) = 0, root with S U > 0."""
    q = Q / (U * N)
    c = 6 * (1 - e) * (2 + alpha) / (5 * math.pi)
    return 0.5 * (q + math.sqrt(q * q + 4 * c))


def lam_61(e, alpha, L, x):
    return L * L * (5 * math.pi / (2 * (2 + alpha)) * x * x - 3 * (1 - e))


def analytic_profiles(e, alpha, L, U, Q, N, z):
    """Corrected (64), (65) for lambda > 0, their cosh analogue for lambda < 0, (62) for 0."""
    x = s_over_n_66(e, alpha, Q, U, N)
    lam = lam_61(e, alpha, L, x)
    a = 5 * math.pi / (2 * (2 + alpha))
    if lam > 0:
        r = math.sqrt(lam)
        w = 0.5 * math.sqrt(math.pi / lam) * L * (Q / N) * np.cos(r * z / L) / math.sin(r / 2)
        u = a / lam * x * L ** 2 * (Q / N) * np.sin(r * z / L) / math.sin(r / 2)          # (65)
    elif lam < 0:
        r = math.sqrt(-lam)
        w = -0.5 * math.sqrt(math.pi / -lam) * L * (Q / N) * np.cosh(r * z / L) / math.sinh(r / 2)
        u = -a / (-lam) * x * L ** 2 * (Q / N) * np.sinh(r * z / L) / math.sinh(r / 2)
    else:
        w = 2 * (2 + alpha) / (5 * math.sqrt(math.pi)) / x * U / L * np.ones_like(z)      # (62)
        u = 2 * U * z / L
    return x, lam, w ** 2, u


@pytest.mark.parametrize("Q", [0.002, 0.02, -0.002, -0.02])
def test_analytic_all_regimes(Q):
    r = solve_couette(CF, L=L, U=U, Q=Q, N=N, points=801)
    x, lam, T, u = analytic_profiles(E, ALPHA, L, U, Q, N, r.z)
    assert np.all(r.T > 0) and [w for w in r.warnings if w.code not in VALIDITY_CODES] == []
    assert (lam > 0) == (Q > 0)
    assert r.S_over_N == pytest.approx(x, rel=1e-12)
    assert r.lam == pytest.approx(lam, rel=1e-9, abs=1e-12)
    assert np.max(np.abs(r.T / T - 1)) < 1e-4
    assert np.max(np.abs(r.u - u)) < 1e-4 * U
    assert r.u[0] == pytest.approx(-U) and r.u[-1] == pytest.approx(U, rel=1e-12)
    assert r.q_z[0] == pytest.approx(-Q) and r.q_z[-1] == pytest.approx(Q)
    # interior q_z = -kappa T' = -2 k_hat N w'(z), w' from the analytic profile of each regime
    r_ = math.sqrt(abs(lam))
    wz = np.sqrt(T)
    dw = (-r_ / L * np.tan(r_ * r.z / L) * wz) if lam > 0 else (r_ / L * np.tanh(r_ * r.z / L) * wz)
    q_exact = -2 * CF.scaling().k_hat * N * dw
    assert np.max(np.abs(r.q_z - q_exact)) < 1e-4 * abs(Q)
    # global energy balance 2 S U = 2 Q + int gamma dz
    sc = CF.scaling()
    gam = sc.g_hat * N * np.sqrt(r.T)
    integ = np.trapezoid(gam, r.z) if hasattr(np, "trapezoid") else np.trapz(gam, r.z)
    assert 2 * r.S * U == pytest.approx(2 * Q + integ, rel=1e-10)
    # nu from N = P_zz = 2(1+e) rho_p nu^2 g0 T (47)
    from granmc.theory.g0 import g0
    assert np.allclose(2 * (1 + E) * 6 / math.pi * r.nu ** 2 * g0(r.nu) * r.T, N, rtol=1e-12)


def test_homogeneous_62_63_table():
    """Q = 0: S/N from (61) with lambda = 0, T^{1/2} L/(sigma U) from (63)."""
    rows = []
    for e, alpha in [(0.9, 1.0), (0.8, 1.0), (0.95, 0.5), (0.5, 2.0)]:
        r = solve_couette(ClosedFormClosure(e, alpha), L=L, U=U, Q=0.0, N=N, points=101)
        sn = math.sqrt(6 * (1 - e) * (2 + alpha) / (5 * math.pi))
        w63 = 2 * math.sqrt((2 + alpha) / (30 * (1 - e)))
        rows.append((e, alpha, r.S_over_N, sn, math.sqrt(r.T.mean()) * L / U, w63))
        assert r.S_over_N == pytest.approx(sn, rel=1e-12)
        assert np.sqrt(r.T) * L / U == pytest.approx(w63, rel=1e-10)
        assert abs(r.lam) < 1e-10
        assert np.all(r.q_z == 0.0)          # lambda = 0 regime: w' = 0, no flux anywhere
    assert rows[0][2] == pytest.approx(0.338514, rel=1e-5)   # e = 0.9, alpha = 1


@pytest.mark.slow
def test_second_order_grid_convergence():
    Q = 0.02
    errs = []
    ns = [81, 161, 321, 641]
    for n in ns:
        r = solve_couette(CF, L=L, U=U, Q=Q, N=N, points=n)
        _, _, T, u = analytic_profiles(E, ALPHA, L, U, Q, N, r.z)
        errs.append(np.max(np.abs(r.T / T - 1)))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(len(errs) - 1)]
    assert all(1.9 < p < 2.1 for p in orders), orders


def test_second_order_gravity_S_over_N():
    """With gravity S/N is not grid-exact; its observed order is 2."""
    vals = []
    for n in (51, 101, 201, 401):
        r = solve_couette_gravity(CF, L=L, U=UG, N=NG, G=0.002, Q_bottom=0.001, Q_top=0.002,
                                  density="mean", rho_bar=1.5, points=n)
        vals.append(r.S_over_N)
    d = np.diff(vals)
    orders = [math.log2(d[i] / d[i + 1]) for i in range(len(d) - 1)]
    assert all(1.9 < p < 2.1 for p in orders), orders


def test_lambda_to_zero_continuous_both_sides():
    res = [solve_couette(CF, L=L, U=U, Q=q, N=N, points=201) for q in (-1e-7, 0.0, 1e-7)]
    assert res[0].lam < 0 < res[2].lam
    for r in (res[0], res[2]):
        assert abs(r.S_over_N - res[1].S_over_N) < 1e-6
        assert np.max(np.abs(r.T / res[1].T - 1)) < 1e-4
    # and the analytic branches meet the homogeneous solution
    for q in (-1e-9, 1e-9):
        _, lam, T, _ = analytic_profiles(E, ALPHA, L, U, q, N, res[1].z)
        assert np.max(np.abs(T / res[1].T - 1)) < 1e-5


@pytest.mark.slow
def test_no_positive_solution_near_pi_squared():
    # (66) + (61): lambda = pi^2 at Q* below
    x = math.sqrt((3 * (1 - E) + math.pi ** 2 / L ** 2) / (5 * math.pi / 6))
    Qstar = U * N * (x - 6 * (1 - E) * 3 / (5 * math.pi) / x)
    r = solve_couette(CF, L=L, U=U, Q=0.8 * Qstar, N=N, points=801)
    assert 0.75 * math.pi ** 2 < r.lam < math.pi ** 2 and np.all(r.T > 0)
    # as lambda -> pi^2 the walls' T -> 0, so at any N the walls pass the densest packing first
    with pytest.raises(ConvergenceError) as ei:
        solve_couette(CF, L=L, U=U, Q=0.97 * Qstar, N=N, points=801)
    assert ei.value.reason == "packing" and "denser than the densest packing" in str(ei.value)
    with pytest.raises(ConvergenceError) as ei:
        solve_couette(CF, L=L, U=U, Q=1.05 * Qstar, N=N, points=201)
    assert ei.value.reason == "no_positive_solution"
    assert "positive-temperature" in str(ei.value)
    # the flux continuation says where the branch ends: at Q*, 1/1.05 of the request
    theta = float(str(ei.value).split("ends at ")[1].split(" times")[0])
    assert abs(theta * 1.05 - 1.0) < 0.01, str(ei.value)


def test_a_branch_that_ends_at_zero_flux_says_so():
    with pytest.raises(ConvergenceError) as ei:
        solve_couette(ClosedFormClosure(0.99, ALPHA), L=1000, U=1, Q=0.001, N=0.05)
    assert ei.value.reason == "no_positive_solution"
    assert "does not leave zero boundary flux" in str(ei.value) and " 0 x " not in str(ei.value)


def test_edge_cases_U0_e1():
    r = solve_couette(CF, L=4.0, U=0.0, Q=-0.01, N=0.1, points=201)     # nu <= 0.45
    assert r.S == 0.0 and r.lam < 0 and np.all(r.T > 0) and np.allclose(r.u, 0)
    w_exact = np.cosh(math.sqrt(3 * (1 - E)) * r.z)
    assert np.allclose(np.sqrt(r.T) / np.sqrt(r.T[100]), w_exact, rtol=1e-4)
    with pytest.raises(ConvergenceError):
        solve_couette(CF, L=L, U=0.0, Q=0.001, N=N)
    with pytest.raises(ConvergenceError):
        solve_couette(CF, L=L, U=0.0, Q=0.0, N=N)
    el = ClosedFormClosure(1.0, ALPHA)
    r = solve_couette(el, L=L, U=U, Q=0.002, N=N, points=201)
    assert r.S_over_N == pytest.approx(0.002 / (U * N), rel=1e-12)   # (66) with e = 1
    with pytest.raises(ConvergenceError):
        solve_couette(el, L=L, U=U, Q=0.0, N=N)
    # U < 0 by symmetry
    rm = solve_couette(CF, L=L, U=-U, Q=0.002, N=N)
    rp = solve_couette(CF, L=L, U=U, Q=0.002, N=N)
    assert rm.S == pytest.approx(-rp.S) and np.allclose(rm.T, rp.T)


@pytest.mark.parametrize("kw, name", [
    (dict(L=-1), "L"), (dict(N=0), "N"), (dict(Q=float("nan")), "Q"), (dict(points=3), "points"),
    (dict(U="x"), "U")])
def test_bad_inputs(kw, name):
    base = dict(L=L, U=U, Q=0.002, N=N)
    base.update(kw)
    with pytest.raises(ValueError, match=name):
        solve_couette(CF, **base)


def test_gravity_bad_inputs():
    with pytest.raises(ValueError, match="rho_bar"):
        solve_couette_gravity(CF, L=L, U=UG, N=NG, G=0.01, Q_bottom=0, Q_top=0, density="mean")
    with pytest.raises(ValueError, match="rho_bar"):
        solve_couette_gravity(CF, L=L, U=UG, N=NG, G=0.01, Q_bottom=0, Q_top=0, density="full",
                              rho_bar=1.0)
    with pytest.raises(ValueError, match="N must exceed"):
        solve_couette_gravity(CF, L=L, U=UG, N=NG, G=1.0, Q_bottom=0, Q_top=0, rho_bar=1.0)
    with pytest.raises(ValueError, match="G"):
        solve_couette_gravity(CF, L=L, U=UG, N=NG, G=-1.0, Q_bottom=0, Q_top=0, rho_bar=1.0)


@pytest.mark.slow
def test_bessel_mean_density_vs_mpmath():
    """Mean-density problem (51): w = A K_{i mu}(s) + B Re I_{i mu}(s), eqs (54)-(56)."""
    import mpmath as mp   # in the test extra
    mp.mp.dps = 40
    G, rb, Qb, Qt = 0.002, 1.5, 0.001, 0.002
    r = solve_couette_gravity(CF, L=L, U=UG, N=NG, G=G, Q_bottom=Qb, Q_top=Qt, density="mean",
                              rho_bar=rb, points=401)
    c = math.sqrt(3 * (1 - E))
    sc = CF.scaling()
    assert sc.k_hat == pytest.approx(1 / math.sqrt(math.pi))
    mu = math.sqrt(5 * math.pi / (2 * (2 + ALPHA))) * r.S / (rb * G)          # (56)
    s_of = lambda z: c * (NG / (rb * G) - z)                                   # (54)
    s0, s1 = s_of(0.0), s_of(L)
    # K_{i mu}(s) is real for real s; Re I_{i mu} is the second real solution.  Both are
    # normalised at s0 (their magnitudes differ by ~exp(pi mu) for mu ~ 180).
    k0 = mp.re(mp.besselk(1j * mu, s0))
    i0 = mp.re(mp.besseli(1j * mu, s0))
    K = lambda s: mp.re(mp.besselk(1j * mu, s)) / k0
    I = lambda s: mp.re(mp.besseli(1j * mu, s)) / i0
    dK0, dK1 = mp.diff(K, s0), mp.diff(K, s1)
    dI0, dI1 = mp.diff(I, s0), mp.diff(I, s1)
    # dw/dz = -c dw/ds; 2 k_hat P w'(0) = Qb, -2 k_hat P(L) w'(L) = Qt
    P1 = NG - rb * G * L
    M = mp.matrix([[-2 * sc.k_hat * NG * c * dK0, -2 * sc.k_hat * NG * c * dI0],
                   [2 * sc.k_hat * P1 * c * dK1, 2 * sc.k_hat * P1 * c * dI1]])
    A, B = mp.lu_solve(M, mp.matrix([Qb, Qt]))
    w = lambda z: A * K(s_of(z)) + B * I(s_of(z))
    idx = np.linspace(0, 400, 9).astype(int)
    wex = np.array([float(w(r.z[i])) for i in idx])
    assert np.max(np.abs(np.sqrt(r.T[idx]) / wex - 1)) < 2e-4
    # the velocity condition closes the eigenproblem: int S w/(mu_hat P) dz = UG.
    # Gauss-Legendre on [0, L/2] and [L/2, L] (the integrand is analytic there):
    # 12 and 16 nodes per half agree to ~1e-16, and mp.quad's tanh-sinh (266
    # Bessel evaluations, 10 s) agreed with 8 nodes to 1e-17, far inside the 2e-4
    # the check allows; the agreement of the two node counts is asserted
    f = lambda z: r.S * w(z) / (sc.mu_hat * (NG - rb * G * z))

    def gauss(nodes):
        x, wt = np.polynomial.legendre.leggauss(nodes)
        return mp.fsum((L / 4) * mp.mpf(float(wj)) * f(mp.mpf(a + L / 4 * (1 + float(xj))))
                       for a in (0.0, L / 2) for xj, wj in zip(x, wt))
    Uex, U12 = gauss(16), gauss(12)
    assert abs(Uex - U12) <= 1e-12 * abs(Uex)
    assert float(Uex) == pytest.approx(UG, rel=2e-4)


def test_bessel_mean_density_vs_scipy_ode():
    from scipy.integrate import solve_bvp
    G, rb, Qb, Qt = 0.002, 1.5, 0.001, 0.002
    r = solve_couette_gravity(CF, L=L, U=UG, N=NG, G=G, Q_bottom=Qb, Q_top=Qt, density="mean",
                              rho_bar=rb, points=401)
    sc = CF.scaling()
    S = r.S
    P = lambda z: NG - rb * G * z

    def f(z, y):   # y = [w, 2 k_hat P w', u]
        w, F, u = y
        return np.vstack([F / (2 * sc.k_hat * P(z)), -S * S * w / (sc.mu_hat * P(z)) + sc.g_hat * P(z) * w,
                          S * w / (sc.mu_hat * P(z))])

    bc = lambda ya, yb: np.array([ya[1] - Qb, yb[1] + Qt, ya[2]])
    y0 = np.vstack([np.sqrt(r.T), np.zeros_like(r.z), r.u])
    sol = solve_bvp(f, bc, r.z, y0, tol=1e-9, max_nodes=100000)
    assert sol.success
    assert np.max(np.abs(sol.sol(r.z)[0] / np.sqrt(r.T) - 1)) < 2e-4
    assert sol.sol(L)[2] == pytest.approx(UG, rel=2e-4)


def test_full_density_vs_mean():
    """Full variable density vs the mean-density approximation (51) at the same rho_bar."""
    out = {}
    for G in (0.0005, 0.002):
        f = solve_couette_gravity(CF, L=L, U=UG, N=NG, G=G, Q_bottom=0.001, Q_top=0.002,
                                  density="full", points=201)
        m = solve_couette_gravity(CF, L=L, U=UG, N=NG, G=G, Q_bottom=0.001, Q_top=0.002,
                                  density="mean", rho_bar=f.rho_bar, points=201)
        # exact hydrostatics: P(0) - P(L) = G int rho dz = rho_bar G L (both)
        assert f.P_zz[0] - f.P_zz[-1] == pytest.approx(f.rho_bar * G * L, rel=1e-10)
        assert np.all(f.T > 0) and np.all(np.diff(f.P_zz) < 0)
        out[G] = (abs(f.S_over_N / m.S_over_N - 1), np.max(np.abs(f.T / m.T - 1)))
    # small weight: the approximation is good; larger weight: it departs
    assert out[0.0005][1] < out[0.002][1]
    assert out[0.002][1] > 1e-3


def test_lun_closure_solves():
    r = solve_couette(LunCollisionalClosure(E), L=L, U=U, Q=0.002, N=N, points=101)
    sc = LunCollisionalClosure(E).scaling()
    q = 0.002 / (U * N)
    x = 0.5 * (q + math.sqrt(q * q + 4 * sc.mu_hat * sc.g_hat))   # generic (66)
    assert r.S_over_N == pytest.approx(x, rel=1e-12)


def _cli(argv, capsys):
    rc = cli.main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_json_keys(capsys):
    rc, out, err = _cli(["couette", "--e", "0.9", "--alpha", "1", "--L", "20", "--U", "3",
                         "--Q", "0.002", "--N", "0.333", "--points", "51", "--json"], capsys)
    assert rc == 0
    d = json.loads(out)
    for k in ("S", "N", "S_over_N", "lambda", "z", "u", "T", "nu", "q_z", "warnings",
              "iterations", "residual", "inputs", "closure", "g0", "path"):
        assert k in d
    assert len(d["T"]) == 51 and [w for w in d["warnings"] if w["code"] not in VALIDITY_CODES] == [] and d["inputs"]["Q"] == 0.002
    rc, out, err = _cli(["couette", "--e", "0.9", "--L", "20", "--U", "8", "--N", "1",
                         "--gravity", "0.002", "--Q-bottom", "0.001", "--Q-top", "0.002",
                         "--density", "full", "--points", "51", "--json"], capsys)
    assert rc == 0 and json.loads(out)["rho_bar"] > 0


@pytest.mark.parametrize("argv", [
    ["--e", "2", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1"],
    ["--e", "0.9", "--L", "-20", "--U", "1", "--Q", "0.002", "--N", "1"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--N", "1"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--rho-bar", "1"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--N", "1", "--gravity", "0.01", "--Q-bottom", "0",
     "--Q-top", "0", "--density", "full", "--rho-bar", "1"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--Q", "abc", "--N", "1"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--closure", "xyz"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--mc-rtol", "0.01"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--closure", "lun", "--alpha", "1"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--g0", "torquato", "--nu-max", "0.6"],
    ["--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--mfix-alpha", "1.6"],
])
def test_cli_bad_input_exit2(argv, capsys):
    rc, out, err = _cli(["couette"] + argv, capsys)
    assert rc == 2
    assert err.startswith("granmc: error:") and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.slow
def test_cli_nonconvergence_reported(capsys):
    rc, out, err = _cli(["couette", "--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.1", "--N", "1"],
                        capsys)
    assert rc == 3 and "not converged" in err and "positive-temperature" in err


@pytest.mark.slow
def test_grid_sequencing_gives_the_same_solution(monkeypatch):
    """The gravity continuation runs on a coarse grid and one Newton solve finishes
    on the fine one; forcing the continuation onto the fine grid must give the
    same discrete solution (to the Newton tolerance)."""
    from granmc.flow.newton import NewtonPolicy
    kw = dict(L=20, U=UG, N=NG, G=0.002, Q_bottom=0.001, Q_top=0.002, density="full", points=401,
              propagate=False)
    a = solve_couette_gravity(ClosedFormClosure(0.9, 1.0), **kw)
    b = solve_couette_gravity(ClosedFormClosure(0.9, 1.0), policy=NewtonPolicy(coarse_points=10_000),
                              **kw)
    assert a.iterations < b.iterations
    assert a.S_over_N == pytest.approx(b.S_over_N, rel=1e-12)
    np.testing.assert_allclose(a.T, b.T, rtol=1e-9)
    np.testing.assert_allclose(a.nu, b.nu, rtol=1e-9)


def test_results_print_short():
    """repr of a result is one line of its scalars: a profile's 201 points stay in to_dict()."""
    from granmc.integrals.estimator import estimate
    from granmc.theory.state import FlowState
    r = solve_couette(CF, L=L, U=U, Q=0.002, N=N, points=201)
    e = estimate(FlowState(nu=0.3, e=0.9), samples=4096, seed=1)
    for x in (r, e):
        text = repr(x)
        assert "\n" not in text and len(text) < 900, text
        assert "warnings=[" in text
    assert f"S_over_N={r.S_over_N:.6g}" in repr(r) and "T=<array 201>" in repr(r)
    assert "gamma=" in repr(e) and "samples=4096" in repr(e)
