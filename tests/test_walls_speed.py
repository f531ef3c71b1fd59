"""The fast paths of the wall solver (its speed target) change no result.

* JohnsonJacksonWall.response's float path is bit for bit its array path;
* the exact discrete start of the scaling path (WallScalingCouetteSystem.
  refine_start) is the discrete solution up to rounding (full residual at the
  start, one Newton step from it), its reduced Jacobian is the finite-
  difference one, and the solution from it is the solution from the lumped
  start (the solver before) to 1e-9;
* the wall problems' Jacobian assembly is bit for bit scipy's sum of the
  core's matrix and the wall entries;
* Newton's convergence test with the line-search trial's residual returns the
  residual at the solution.
No timing here: benchmarks/bench_walls.py measures the speed.
"""
import itertools

import numpy as np
import pytest
import scipy.sparse as sp

import granmc.flow.couette_walls as cw
import granmc.flow.wall_system as wp
import granmc.flow.wall_scaling as ws
from granmc.flow.closures import make_closure
from granmc.flow.newton import DEFAULT_POLICY, newton
from granmc.flow.walls import JohnsonJacksonWall, SpecifiedWall, WallResponse

JJ = JohnsonJacksonWall(0.5, 0.9)
PAIRS = {"jj": (JJ, JJ), "jj+specified": (JohnsonJacksonWall(0.3, 0.85), SpecifiedWall(0.0)),
         "two-jj": (JohnsonJacksonWall(0.5, 0.9), JohnsonJacksonWall(0.35, 0.93))}
LOADS = {"N": dict(N=0.1), "nu_mean": dict(nu_mean=0.3)}   # N = 1 packs these walls past 0.74
SCALING = ("closed", "lun-collisional")


def test_jj_float_response_is_bit_for_bit_the_array_response():
    rng = np.random.default_rng(3)
    for g0, wall in itertools.product(("carnahan-starling", "lun-savage", "torquato", "ma-ahmadi"),
                                      (JJ, JohnsonJacksonWall(0.0, 1.0), JohnsonJacksonWall(1.0, 0.3, nu_max=0.6))):
        cl = make_closure("closed", 0.9, g0=g0)
        for _ in range(40):
            nu = float(rng.uniform(0.0, cl.g0.nu_max))
            T = float(np.exp(rng.uniform(-20, 20)))
            s = float(rng.normal() * 10 ** rng.uniform(-5, 2))
            a = wall.response(nu, T, s, cl)
            b = wall.response(np.asarray(nu), np.asarray(T), np.asarray(s), cl)
            for f in ("shear_stress", "energy_flux") + WallResponse.DERIVATIVES:
                x, y = getattr(a, f), getattr(b, f)
                assert type(x) is float
                assert np.float64(x).tobytes() == np.float64(y).tobytes(), (g0, f, nu, T, s)


def test_jj_float_response_refuses_bad_nu():
    cl = make_closure("closed", 0.9, g0="lun-savage")
    with pytest.raises(ValueError, match="nu must be in"):
        JJ.response(0.7, 1.0, 0.1, cl)


def _problem(kind, load, pair, n=201, L=20.0):
    b, t = PAIRS[pair]
    return ws.WallScalingCouetteSystem(make_closure(kind, 0.9), gap=L, n=n, U=1.0, bottom=b, top=t,
                                        **LOADS[load])


@pytest.mark.parametrize("kind,load,pair", list(itertools.product(SCALING, LOADS, PAIRS)))
def test_reduced_start_is_the_discrete_solution(kind, load, pair):
    p = _problem(kind, load, pair)
    assert p.has_reduced_start()
    x0 = p.initial_guess(refine=False)
    xr = p.refine_start(x0)
    assert xr is not None
    R, _, se = p.residual(xr)
    assert p.scaled_norm(R, se) < 1e-10
    x, it, res = newton(p, xr, DEFAULT_POLICY)
    assert it == 1
    assert np.max(np.abs(x - xr)) < 1e-9


@pytest.mark.parametrize("kind,load,pair", list(itertools.product(SCALING, LOADS, PAIRS)))
def test_solution_is_the_one_from_the_lumped_start(kind, load, pair, monkeypatch):
    b, t = PAIRS[pair]
    cl = make_closure(kind, 0.9)
    new = cw.solve_couette_walls(cl, L=20.0, U=1.0, bottom=b, top=t, propagate=False, **LOADS[load])
    monkeypatch.setattr(ws.WallScalingCouetteSystem, "has_reduced_start", lambda self: False)
    old = cw.solve_couette_walls(cl, L=20.0, U=1.0, bottom=b, top=t, propagate=False, **LOADS[load])
    assert new.iterations == 1 and old.iterations > 1
    for f in ("T", "nu", "u"):
        a, c = getattr(new, f), getattr(old, f)
        assert np.max(np.abs(a - c)) <= 1e-9 * np.max(np.abs(c)), f
    for f in ("S", "N"):
        assert abs(getattr(new, f) - getattr(old, f)) <= 1e-9 * abs(getattr(old, f)), f
    for w in ("bottom", "top"):
        for f in ("slip", "energy_flux"):
            a, c = new.walls[w][f], old.walls[w][f]
            assert abs(a - c) <= 1e-9 * max(abs(c), 1e-3), (w, f)


@pytest.mark.parametrize("kind,load,pair", list(itertools.product(SCALING, LOADS, ("jj", "two-jj"))))
def test_reduced_jacobian_matches_finite_differences(kind, load, pair):
    p = _problem(kind, load, pair)
    x, _, _ = newton(p, p.initial_guess(), DEFAULT_POLICY)
    p._idx = np.arange(p.n)
    p._rscale = None
    n = p.n
    z = np.array([x[0] + 0.02, x[n - 1] - 0.03, x[p.iS] * 1.005, x[p.ncore] + 1e-3,
                  x[p.ncore + 1] - 2e-3] + ([x[-1] + 5e-3] if p.volume else []))
    R, J = p._reduced_residual(z, jac=True)
    assert R is not None
    Jf = np.empty_like(J)
    for j in range(len(z)):
        h = 1e-6 * max(abs(z[j]), 1e-3)
        zp, zm = z.copy(), z.copy()
        zp[j] += h
        zm[j] -= h
        Jf[:, j] = (p._reduced_residual(zp)[0] - p._reduced_residual(zm)[0]) / (2 * h)
    err = np.abs(J - Jf) / np.abs(Jf).max(axis=1, keepdims=True)
    assert err.max() < 1e-6


def test_no_reduced_start_with_two_specified_walls():
    p = ws.WallScalingCouetteSystem(make_closure("closed", 0.9), gap=20.0, n=51, U=1.0,
                                     bottom=SpecifiedWall(0.0), top=SpecifiedWall(0.01), nu_mean=0.3)
    assert not p.has_reduced_start()
    g = wp.WallCouetteSystem(make_closure("lun", 0.9), gap=20.0, n=51, U=1.0, bottom=JJ, top=JJ, N=1.0)
    assert not g.has_reduced_start()


def _scipy_sum(self, Jc, data, rows, cols, vals):
    """The assembly before: scipy's sum of the padded core matrix and the entries."""
    indptr = np.concatenate([Jc.indptr, np.full(self.nunk - self.ncore, Jc.indptr[-1])])
    J = (sp.csc_matrix((data, Jc.indices, indptr), shape=(self.nunk, self.nunk))
         + sp.csc_matrix((vals, (rows, cols)), shape=(self.nunk, self.nunk)))
    J.sort_indices()
    return J


def test_assembly_is_bit_for_bit_scipy_sum(monkeypatch):
    fast = wp.WallSystem._assemble
    seen = []

    def both(self, Jc, data, rows, cols, vals):
        a = fast(self, Jc, data, rows, cols, vals)
        b = _scipy_sum(self, Jc, data, rows, cols, vals)
        seen.append(np.array_equal(a.indptr, b.indptr) and np.array_equal(a.indices, b.indices)
                    and a.data.tobytes() == b.data.tobytes())
        return a

    monkeypatch.setattr(wp.WallSystem, "_assemble", both)
    for kind, path in (("closed", "scaling"), ("closed", "general"), ("lun", "general")):
        cl = make_closure(kind, 0.9)
        for load in LOADS.values():
            for b, t in ((JJ, None), (SpecifiedWall(0.0), None), (JohnsonJacksonWall(0.3, 0.8), SpecifiedWall(0.0))):
                cw.solve_couette_walls(cl, L=20.0, U=1.0, bottom=b, top=t, points=41, path=path,
                                       propagate=False, **load)
    assert len(seen) > 20 and all(seen)


def test_newton_returns_the_residual_at_the_solution():
    for kind in ("closed", "lun"):
        for load in LOADS.values():
            cl = make_closure(kind, 0.9)
            Prob = ws.WallScalingCouetteSystem if kind == "closed" else wp.WallCouetteSystem
            p = Prob(cl, gap=20.0, n=51, U=1.0, bottom=JJ, top=JJ, **load)
            x, it, res = newton(p, p.initial_guess(), DEFAULT_POLICY)
            R, _, se = p.residual(x, jac=True)
            assert res == p.scaled_norm(R, se)
            assert it > 1


@pytest.mark.filterwarnings("ignore::granmc.errors.GranmcWarning")
@pytest.mark.parametrize("kind, e", [("closed", 0.9), ("lun-collisional", 0.7)])
def test_new_dilute_solutions_solve_the_general_discretisation(kind, e):
    # nu_mean = 0.05 between JJ(0.9, 0.6) and JJ(0.2, 0.99): no solution was found
    # before the exact start.  A second route: the scaling path's solution, written
    # in the general path's unknowns [ln T, logit nu, S, s_b, s_t, ln N], zeroes
    # the general discretisation's residual (which eliminates nothing)
    import math
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_walls import solve_couette_walls
    from granmc.flow.wall_system import WallCouetteSystem
    from granmc.flow.discrete import _logit
    from granmc.flow.walls import JohnsonJacksonWall
    b, t = JohnsonJacksonWall(0.9, 0.6), JohnsonJacksonWall(0.2, 0.99)
    cl = make_closure(kind, e)
    r = solve_couette_walls(cl, L=20.0, U=1.0, bottom=b, top=t, nu_mean=0.05, points=201,
                            path="scaling", propagate=False)
    p = WallCouetteSystem(cl, gap=20.0, n=201, U=1.0, bottom=b, top=t, N=None, nu_mean=0.05,
                           branch="dense")
    x = np.concatenate([np.log(r.T), _logit(r.nu, cl.g0.nu_max),
                        [r.S, r.walls["bottom"]["slip"], r.walls["top"]["slip"], math.log(r.N)]])
    R, _, scale = p.residual(x)
    assert np.max(np.abs(R)) < 1e-12 and p.merit(R, scale) < 1e-10
    assert np.min(r.T) > 0 and abs(float(np.mean(r.nu)) - 0.05) < 0.01


@pytest.mark.parametrize("kind", ["closed", "lun-collisional"])
@pytest.mark.parametrize("load", [dict(N=1.0), dict(nu_mean=0.3)])
def test_float_nu_and_rate_are_the_array_ones(kind, load):
    # the walls' nu (_nu_scalar) and d nu/d ln(N/T) (_rate_scalar) are float
    # copies of the array iterations used for the profile: the same numbers
    p = ws.WallScalingCouetteSystem(make_closure(kind, 0.9), gap=20.0, n=41, U=1.0, bottom=JJ,
                                     top=JJ, branch="dense", **dict(dict(N=None, nu_mean=None), **load))
    p.initial_guess()
    for N in (0.05, 1.0, 30.0):
        for y in (-6.0, -1.0, 0.0, 2.0):
            nu_a = float(p._nu(N, np.array([y]))[0])
            for k in (0, 1):
                p._nu_w[k] = None                  # cold
                cold = p._nu_scalar(k, N, y)
                warm = p._nu_scalar(k, N, y + 1e-3) and p._nu_scalar(k, N, y)   # warm-started
                assert cold == pytest.approx(nu_a, rel=1e-13) and warm == pytest.approx(nu_a, rel=1e-13)
            assert p._rate_scalar(nu_a) == pytest.approx(float(p._rate(np.array([nu_a]))[0]), rel=1e-13)
