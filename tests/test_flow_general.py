"""The general solver path (any closure), every g0, packing, the Lun closure in flow,
the result protocol, and the problem/Newton separation."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from granmc.errors import ConvergenceError, WarningRecord
from granmc.flow.closures import make_closure
from granmc.flow.mc_closure import MCClosure
from granmc.flow.newton import NewtonPolicy, newton
from granmc.flow.discrete import CouetteSystem
from granmc.flow.couette_plates import solve_couette, solve_couette_gravity
from granmc.theory.g0 import G0_MODELS
from granmc.theory.validity import VALIDITY_CODES  # the validity report is checked in test_validity.py

FLAT = dict(L=20, U=1, Q=0.002, N=1)
GRAV = dict(L=20, U=8, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002)   # nu 0.38-0.52: below packing
README_FULL = dict(GRAV, density="full")
SLOW_FULL = dict(README_FULL, U=1)


def _synthetic_mc(g0=None):
    sc = make_closure("closed", 0.9).scaling()
    se = {k: 0.01 * getattr(sc, k) for k in ("a_p", "a_mu", "a_k", "a_g")}
    return MCClosure(0.9, 1.0, a_p=sc.a_p, a_mu=sc.a_mu, a_k=sc.a_k, a_g=sc.a_g, stderr=se, g0=g0)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["closed", "lun-collisional", "mc"])
@pytest.mark.parametrize("case", ["flat", "mean", "full"])
def test_scaling_and_general_paths_agree(kind, case):
    """Same discretisation: the two paths have the same discrete solution."""
    cl = _synthetic_mc() if kind == "mc" else make_closure(kind, 0.9)
    out = []
    for path in ("scaling", "general"):
        if case == "flat":
            r = solve_couette(cl, points=81, path=path, propagate=False, **FLAT)
        else:
            kw = dict(GRAV, density=case, rho_bar=1.5 if case == "mean" else None)
            r = solve_couette_gravity(cl, points=81, path=path, propagate=False, **kw)
        out.append(r)
    a, b = out
    assert (a.path, b.path) == ("scaling", "general")
    assert b.S_over_N == pytest.approx(a.S_over_N, rel=1e-10)
    np.testing.assert_allclose(b.T, a.T, rtol=1e-9)
    np.testing.assert_allclose(b.nu, a.nu, rtol=1e-9)
    np.testing.assert_allclose(b.q_z, a.q_z, rtol=1e-7, atol=1e-12)
    assert b.lam == pytest.approx(a.lam, rel=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("kind, cls", [("closed", "general"), ("lun", "general"),
                                       ("garzo-dufty", "general"), ("closed", "scaling")])   # full Lun has no scaling structure
@pytest.mark.parametrize("mode", ["none", "mean", "full"])
def test_jacobian_matches_finite_differences(kind, mode, cls):
    """The analytic sparse Jacobian of each problem object, column by column."""
    from granmc.flow.discrete import ScalingCouetteSystem
    cl = make_closure(kind, 0.8, g0="lun-savage")
    Prob = CouetteSystem if cls == "general" else ScalingCouetteSystem
    prob = Prob(cl, gap=5.0, n=9, z0=0.0, dU=1.0, Qb=0.01, Qt=0.02, N=1.0,
                gravity=0.0 if mode == "none" else 0.05, mode=mode,
                rho_bar=1.0 if mode == "mean" else None)
    rng = np.random.default_rng(1)
    x = prob.initial_guess()
    x[:prob.n] += 0.1 * rng.standard_normal(prob.n)      # a non-uniform state
    if cls == "general":
        x[prob.n:2 * prob.n] += 0.1 * rng.standard_normal(prob.n)
    R, J, _ = prob.residual(x, jac=True)
    J = J.toarray()
    for j in range(prob.nunk):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        col = (prob.residual(xp)[0] - prob.residual(xm)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, j], col, rtol=1e-5, atol=1e-7 * np.max(np.abs(col)) + 1e-12,
                                   err_msg=f"column {j}")


def test_auto_path_choice():
    cf = make_closure("closed", 0.9)
    assert solve_couette(cf, points=21, **FLAT).path == "scaling"
    assert solve_couette_gravity(cf, points=21, density="mean", rho_bar=1.5, **GRAV).path == "scaling"
    assert solve_couette_gravity(cf, points=21, **README_FULL).path == "general"
    assert solve_couette(make_closure("lun", 0.9), points=21, **FLAT).path == "general"


def test_scaling_path_refuses_a_general_closure():
    with pytest.raises(ValueError, match="scaling"):
        solve_couette(make_closure("lun", 0.9), path="scaling", **FLAT)


@pytest.mark.slow
@pytest.mark.parametrize("g0name", sorted(G0_MODELS))
@pytest.mark.parametrize("kind", ["closed", "lun", "lun-collisional", "lun-mfix", "garzo-dufty", "mc"])
def test_every_g0_with_every_closure_below_nu_max(kind, g0name):
    cl = _synthetic_mc(g0name) if kind == "mc" else make_closure(kind, 0.9, g0=g0name)
    nu_max = cl.g0.nu_max
    for r in (solve_couette(cl, points=61, propagate=False, **FLAT),
              solve_couette_gravity(cl, points=61, propagate=False, **README_FULL),
              solve_couette_gravity(cl, points=61, propagate=False, density="mean", rho_bar=1.0,
                                    **GRAV)):
        assert np.all(r.nu < nu_max) and np.all(r.nu > 0) and np.all(r.T > 0)
        assert r.g0 == g0name and r.closure == cl.name
        # the profile satisfies the closure's own equation of state
        np.testing.assert_allclose(cl.pressure(r.nu, r.T), r.P_zz, rtol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["closed", "lun", "lun-mfix"])
@pytest.mark.parametrize("g0name", ["lun-savage", "torquato", "ma-ahmadi"])
def test_slow_plates_under_gravity_pack_only_as_far_as_g0_allows(kind, g0name):
    """Slow plates (U = 1) under gravity: Carnahan-Starling's g0, finite up to nu = 1, would
    pack the bed to nu ~ 0.88, past the densest packing of spheres, and the solver refuses
    it; a g0 that diverges at packing keeps the profile just below its nu_max."""
    with pytest.raises(ConvergenceError) as ei:
        solve_couette_gravity(make_closure(kind, 0.9), points=201, **SLOW_FULL)
    assert ei.value.reason == "packing" and "densest packing of spheres" in str(ei.value)
    cl = make_closure(kind, 0.9, g0=g0name)
    r = solve_couette_gravity(cl, points=201, **SLOW_FULL)
    assert r.nu.max() < cl.g0.nu_max
    assert r.nu.max() > 0.9 * cl.g0.nu_max       # dense: close to, but below, packing


def test_packing_is_approached_not_passed_as_N_grows():
    cl = make_closure("lun", 0.9, g0="lun-savage")
    prev = 0.0
    for N in (1.0, 1e3, 1e6):
        r = solve_couette(cl, L=20, U=1, Q=0.0, N=N, points=41)
        assert prev < r.nu.max() < 0.64
        prev = r.nu.max()


def test_packing_error_when_nu_reaches_nu_max():
    """A problem whose iterate sits at nu_max is refused with reason 'packing'."""
    cl = make_closure("lun", 0.9, g0="lun-savage")
    prob = CouetteSystem(cl, gap=20.0, n=11, z0=-10.0, dU=2.0, Qb=0.0, Qt=0.0, N=1.0)
    x = prob.initial_guess()
    assert prob.admissible(x)
    x[prob.n:2 * prob.n] = 60.0            # logistic transform: nu = nu_max to rounding
    assert not prob.admissible(x)
    with pytest.raises(ConvergenceError) as ei:
        prob.check_packing(x)
    assert ei.value.reason == "packing"


@pytest.mark.slow
def test_lun_second_order_grid_convergence_flat_and_gravity():
    cl = make_closure("lun", 0.9)
    for solve in (lambda n: solve_couette(cl, points=n, **FLAT),
                  lambda n: solve_couette_gravity(cl, points=n, **README_FULL)):
        vals = [solve(n).S_over_N for n in (41, 81, 161, 321)]
        d = np.diff(vals)
        orders = [math.log2(d[i] / d[i + 1]) for i in range(len(d) - 1)]
        assert all(1.9 < p < 2.1 for p in orders), orders


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["lun", "lun-mfix", "closed"])
def test_energy_balance_to_rounding(kind):
    """2 S U = 2 Q + int gamma dz (trapezoid) holds exactly for the discrete solution."""
    cl = make_closure(kind, 0.9)
    r = solve_couette(cl, points=101, **FLAT)
    gam = cl.dissipation(r.nu, r.T)
    integ = np.sum(0.5 * (gam[1:] + gam[:-1]) * np.diff(r.z))
    assert 2 * r.S * 1.0 == pytest.approx(2 * 0.002 + integ, rel=1e-11)
    g = solve_couette_gravity(cl, points=101, **README_FULL)
    gam = cl.dissipation(g.nu, g.T)
    integ = np.sum(0.5 * (gam[1:] + gam[:-1]) * np.diff(g.z))
    assert g.S * README_FULL["U"] == pytest.approx(0.001 + 0.002 + integ, rel=1e-11)


@pytest.mark.slow
def test_dilute_regime_converges():
    """Mean nu ~ 0.05, where streaming dominates: the dilute branch."""
    cl = make_closure("lun", 0.9)
    r = solve_couette(cl, L=20, U=1, Q=3e-5, N=0.03, points=101, branch="dilute")
    assert 0.04 < r.nu.mean() < 0.06
    p = cl.pressure(r.nu, r.T)
    coll = make_closure("lun-collisional", 0.9).pressure(r.nu, r.T)
    assert np.all(p > 2.5 * coll)          # streaming dominates
    # the same N also has a dense solution, found by default
    d = solve_couette(cl, L=20, U=1, Q=3e-5, N=0.03, points=101)
    assert d.nu.mean() > 0.3
    # grid convergence on the dilute branch
    vals = [solve_couette(cl, L=20, U=1, Q=3e-5, N=0.03, points=n, branch="dilute").S_over_N
            for n in (41, 81, 161)]
    assert 3.5 < (vals[1] - vals[0]) / (vals[2] - vals[1]) < 4.5


def test_interior_q_z_is_minus_kappa_T_prime_general_path():
    """q_z against -kappa T' computed independently (central differences of T)."""
    cl = make_closure("lun", 0.9)
    r = solve_couette(cl, points=801, **FLAT)
    dT = np.gradient(r.T, r.z)
    q = -cl.conductivity(r.nu, r.T) * dT
    sl = slice(5, -5)
    assert np.max(np.abs(r.q_z[sl] - q[sl])) < 1e-3 * 0.002
    assert r.q_z[0] == -0.002 and r.q_z[-1] == 0.002


def test_shear_result_protocol_and_json():
    r = solve_couette(_synthetic_mc(), points=51, **FLAT)
    d = r.to_dict()
    json.dumps(d, allow_nan=False)
    assert [w for w in d["warnings"] if w["code"] not in VALIDITY_CODES] == [] and d["inputs"]["L"] == 20 and d["inputs"]["closure"] == "mc"
    comp = r.components()
    assert comp["S_over_N"][1] == r.stderr["S_over_N"] > 0
    assert not hasattr(r, "converged")
    g = solve_couette(make_closure("lun", 0.9), points=51, **FLAT)
    assert g.lam is None and g.to_dict()["lambda"] is None and g.components()["S"][1] is None


def test_unconverged_mc_closure_refused_unless_allowed():
    with pytest.raises(ConvergenceError) as ei:
        MCClosure.from_estimator(0.9, 1.0, rtol=1e-7, max_samples=2 ** 14)
    assert ei.value.reason == "not_converged"
    m = MCClosure.from_estimator(0.9, 1.0, rtol=1e-7, max_samples=2 ** 14, allow_unconverged=True)
    assert m.info["converged"] is False
    r = solve_couette(m, points=31, propagate=False, **FLAT)
    assert [c for c in r.warning_codes if c not in VALIDITY_CODES] == ["not-converged"]
    assert r.to_dict()["warnings"][0]["code"] == "not-converged"


def test_newton_is_generic_over_problem_objects():
    """Newton knows no physics: a toy problem with the interface converges."""
    class Toy:
        n = 1

        def residual(self, x, jac=False):
            import scipy.sparse as sps
            R = np.array([x[0] ** 3 - 8.0, x[1] - x[0]])
            J = sps.csc_matrix(np.array([[3 * x[0] ** 2, 0.0], [-1.0, 1.0]]))
            return R, J, np.array([8.0])

        def scaled_norm(self, R, se):
            return float(max(abs(R[0]) / se[0], abs(R[1])))

        def merit(self, R, se):
            return float(np.hypot(R[0] / se[0], R[1]))

        def admissible(self, x):
            return True

        def step_small(self, step, x, tol):
            return bool(np.max(np.abs(step)) < tol)

    x, it, res = newton(Toy(), np.array([1.0, 0.0]), NewtonPolicy())
    assert x == pytest.approx([2.0, 2.0], rel=1e-12)


def test_policy_is_frozen_and_used():
    p = NewtonPolicy()
    with pytest.raises(Exception):
        p.tol = 1.0
    with pytest.raises(ConvergenceError) as ei:
        solve_couette(make_closure("lun", 0.9), points=51, policy=NewtonPolicy(max_iter=1), **FLAT)
    assert ei.value.reason in ("max_iter", "no_positive_solution")


def test_bad_inputs_general():
    with pytest.raises(ValueError, match="path"):
        solve_couette(make_closure("lun", 0.9), path="fast", **FLAT)
    with pytest.raises(ValueError, match="branch"):
        solve_couette(make_closure("lun", 0.9), branch="hot", **FLAT)
    with pytest.raises(ValueError, match="rho_bar"):
        solve_couette_gravity(make_closure("closed", 0.9, g0="torquato"), density="mean",
                              rho_bar=1.3, **GRAV)      # > rho_p nu_max = 1.22


# ---------------------------------------------------------------- CLI
def _cli(argv, capsys):
    from granmc import cli
    rc = cli.main(argv)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_coefficients_json(capsys):
    rc, out, err = _cli(["coefficients", "--closure", "lun", "--nu", "0.3", "--e", "0.9", "--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and d["closure"] == "lun" and d["g0"]["name"] == "carnahan-starling"
    ref = make_closure("lun", 0.9).coefficients(0.3, 1.0)
    for k in ("pressure", "shear_viscosity", "conductivity", "dissipation", "second_viscosity",
              "bulk_viscosity"):
        assert d[k] == ref[k]
    assert [w for w in d["warnings"] if w["code"] not in VALIDITY_CODES] == [] and d["inputs"]["nu"] == 0.3
    rc, out, err = _cli(["coefficients", "--closure", "closed", "--nu", "0.3", "--e", "0.9",
                         "--sigma", "2", "--mass", "3", "--T", "0.5", "--json"], capsys)
    from granmc.theory.closed_forms import transport_coefficients
    tc = transport_coefficients(0.3, 0.9, 1.0, 0.5, sigma=2.0, m=3.0)
    d = json.loads(out)
    assert d["pressure"] == pytest.approx(tc.pressure, rel=1e-13)
    assert d["shear_viscosity"] == pytest.approx(tc.shear_viscosity, rel=1e-13)
    assert d["dissipation"] == pytest.approx(tc.dissipation, rel=1e-13)
    assert d["second_viscosity"] == pytest.approx(tc.second_viscosity, rel=1e-13)   # (42)'s (tr D) I
    assert d["bulk_viscosity"] == pytest.approx(5 / 3 * tc.shear_viscosity, rel=1e-13)


def test_cli_coefficients_mc_has_stderr(capsys):
    rc, out, err = _cli(["coefficients", "--closure", "mc", "--nu", "0.3", "--e", "0.9",
                         "--mc-rtol", "0.02", "--json"], capsys)
    d = json.loads(out)
    for k in ("pressure", "shear_viscosity", "conductivity", "dissipation"):
        assert d[k + "_stderr"] > 0


@pytest.mark.parametrize("argv", [
    ["--closure", "lun", "--nu", "0.7", "--e", "0.9", "--g0", "torquato"],
    ["--closure", "lun", "--nu", "0.3", "--e", "1.5"],
    ["--closure", "lun", "--nu", "0.3", "--e", "0.9", "--alpha", "1"],
    ["--closure", "closed", "--nu", "0.3", "--e", "0.9", "--mfix-alpha", "1.6"],
    ["--closure", "closed", "--nu", "0.3", "--e", "0.9", "--nu-max", "0.6"],
    ["--closure", "closed", "--nu", "0.3", "--e", "0.9", "--sigma", "-1"],
    ["--closure", "closed", "--nu", "0.3", "--e", "0.9", "--T", "0"],
    ["--closure", "bogus", "--nu", "0.3", "--e", "0.9"],
])
def test_cli_coefficients_bad_input(argv, capsys):
    rc, out, err = _cli(["coefficients"] + argv, capsys)
    assert rc == 2 and err.startswith("granmc: error:") and err.count("\n") == 1


@pytest.mark.slow
@pytest.mark.rounding
def test_cli_shear_new_flags(capsys):
    rc, out, err = _cli(["couette", "--e", "0.9", "--L", "20", "--U", "1", "--N", "1", "--gravity",
                         "0.002", "--Q-bottom", "0.001", "--Q-top", "0.002", "--density", "full",
                         "--closure", "lun-mfix", "--mfix-alpha", "1.2", "--g0", "lun-savage",
                         "--nu-max", "0.6", "--points", "41", "--json"], capsys)
    d = json.loads(out)
    assert rc == 0 and d["closure"] == "lun-mfix" and d["g0"] == "lun-savage"
    assert max(d["nu"]) < 0.6 and d["inputs"]["nu_max"] == 0.6 and [w for w in d["warnings"] if w["code"] not in VALIDITY_CODES] == []
    ref = solve_couette_gravity(make_closure("lun-mfix", 0.9, g0="lun-savage", nu_max=0.6,
                                             mfix_alpha=1.2), points=41, **SLOW_FULL)
    assert d["S_over_N"] == ref.S_over_N


def test_cli_shear_strict_and_warnings_to_stderr(capsys, monkeypatch):
    import granmc.flow.closures as fc
    real = fc.make_closure

    def fake(*a, **k):
        c = real(*a, **k)
        c.warnings = (WarningRecord("not-converged", "synthetic"),)
        return c
    monkeypatch.setattr(fc, "make_closure", fake)
    base = ["couette", "--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--points", "21"]
    rc, out, err = _cli(base, capsys)
    assert rc == 0 and "warning [not-converged]" in err
    rc, out, err = _cli(base + ["--strict"], capsys)
    assert rc == 4
    rc, out, err = _cli(base + ["--json", "--strict"], capsys)
    assert rc == 4 and json.loads(out)["warnings"][0]["code"] == "not-converged"


@pytest.mark.slow
def test_cli_shear_json_closed_pipe_exits_quietly():
    cmd = (f"{sys.executable} -m granmc couette --e 0.9 --L 20 --U 1 --Q 0.002 --N 1 --points 4001 "
           "--json | head -c 50")
    p = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], capture_output=True, text=True,
                       timeout=120)
    assert len(p.stdout) == 50
    assert p.returncode == 0 and p.stderr == ""
