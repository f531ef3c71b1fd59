"""The Couette solver between wall models (granmc.flow.couette_walls):
the Jacobian, an independent ODE solution (scipy solve_bvp), second-order
refinement, volume control, limits, symmetry, and specified walls bit for bit."""
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from granmc.errors import ConvergenceError, InputError
from granmc.flow.closures import RHO_P, make_closure
from granmc.flow.mc_closure import MCClosure
from granmc.flow.couette_walls import _solve_walls, solve_couette_walls
from granmc.flow.wall_system import WallCouetteSystem
from granmc.flow.wall_scaling import WallScalingCouetteSystem
from granmc.flow.newton import NewtonPolicy
from granmc.flow.couette_plates import solve_couette, solve_couette_gravity
from granmc.flow.walls import JohnsonJacksonWall, SpecifiedWall

JJ = JohnsonJacksonWall(0.5, 0.9)
BASE = dict(L=10.0, U=1.0)


def _synthetic_mc():
    sc = make_closure("closed", 0.9).scaling()
    se = {k: 0.01 * getattr(sc, k) for k in ("a_p", "a_mu", "a_k", "a_g")}
    return MCClosure(0.9, 1.0, a_p=sc.a_p, a_mu=sc.a_mu, a_k=sc.a_k, a_g=sc.a_g, stderr=se)


def closure(kind, e=0.9, **kw):
    return _synthetic_mc() if kind == "mc" else make_closure(kind, e, **kw)


# ---------------------------------------------------------------------------
# an independent route: the BVP as ODEs, solved by scipy's collocation solver
# ---------------------------------------------------------------------------
def bvp_reference(cl, *, L, U, bottom, top, N=None, nu_mean=None, start, G=0.0, density="full",
                  rho_bar=None):
    """Solve the same boundary-value problem written as first-order ODEs.

    State (ln T, G, u[, m]) with G = kappa T' (so q_z = -G; kappa T' + mu_n n' for a
    closure with a density-gradient heat flux), u the velocity and m = int nu dz
    (volume control); parameters S (and N).
        (ln T)' = G/(kappa T),  G' = gamma - S^2/mu,  u' = S/mu,  m' = nu,
    with nu from p(nu, T) = N.  Boundary conditions: the wall traction equals
    -S (bottom) and +S (top) -- or u = -+U for a wall imposing the velocity --
    and the flux into the flow kappa dT/dn_out equals the wall's energy flux:
    G(-L/2) = -Q_in,b and G(L/2) = Q_in,t; m(-L/2) = 0, m(L/2) = nu_mean L.
    ``start`` = (z, T, u, S, N): a first guess (the granmc solution perturbed).
    With gravity G (pressure control): one more state P = P_zz with
    P' = -rho G (rho = rho_p nu, or rho_bar for density "mean"), P(-L/2) = N,
    and nu from p(nu, T) = P(z).
    """
    vol = nu_mean is not None
    grav = G != 0.0
    zs, Ts, us, S0, N0 = start

    def nu_of(T, Nv):
        return cl.nu_from_pressure(np.full(np.shape(T), Nv), np.asarray(T))

    def rhs(z, y, p):
        S = p[0]
        Nv = p[1] if vol else N
        T = np.exp(y[0])
        nu = cl.nu_from_pressure(y[3], T) if grav else nu_of(T, Nv)
        mu, kap, gam = cl.shear_viscosity(nu, T), cl.conductivity(nu, T), cl.dissipation(nu, T)
        dP = -G * (RHO_P * nu if density == "full" else np.full_like(nu, rho_bar)) if grav else 0.0 * nu
        if cl.has_density_flux:
            # G = kappa T' + mu_n rho_p nu' with p_nu nu' + p_T T' = P' on the pressure profile
            p_nu, p_T = cl.derivatives(nu, T)["pressure"]
            mn = cl.density_conductivity(nu, T) * RHO_P
            dT = (y[1] - mn * dP / p_nu) / (kap - mn * p_T / p_nu)
        else:
            dT = y[1] / kap
        out = [dT / T, gam - S * S / mu, S / mu]
        if vol:
            out.append(nu)
        if grav:
            out.append(dP)
        return np.vstack(out)

    def bc(ya, yb, p):
        S = p[0]
        Nv = p[1] if vol else N
        res = []
        for y, wall, u_wall, sign in ((ya, bottom, -U, 1.0), (yb, top, U, -1.0)):
            T = math.exp(y[0])
            nu = float(nu_of(np.array([T]), y[3] if grav else Nv)[0])
            slip = y[2] - u_wall
            r = wall.response(nu, T, slip, cl)
            res.append(slip if wall.imposes_velocity else r.shear_stress + sign * S)
            # bottom: G = -Q_in; top: G = +Q_in
            res.append(y[1] + sign * r.energy_flux)
        if vol:
            res += [ya[3], yb[3] - nu_mean * L]
        if grav:
            res.append(ya[3] - N)
        return np.array(res)

    z = np.linspace(-L / 2, L / 2, 41)
    y0 = [np.interp(z, zs, np.log(Ts)), np.zeros_like(z), np.interp(z, zs, us)]
    p0 = [S0]
    if vol:
        y0.append(nu_mean * (z + L / 2))
        p0.append(N0)
    if grav:
        y0.append(np.full_like(z, N))
    sol = solve_bvp(rhs, bc, z, np.vstack(y0), p=np.array(p0), tol=1e-9, max_nodes=200000)
    assert sol.success, sol.message
    return sol


def _bvp_T(sol, z):
    y = sol.sol(z)
    return np.exp(y[0]), y[2]


def _start_of(r, by=0.1):
    """The granmc solution, perturbed by 10 % (``by``) in T, u, S and N (and no
    flux G): solve_bvp must find the root of its own equations."""
    bump = 1.0 + by * np.cos(math.pi * r.z / (r.z[-1] - r.z[0]))
    return r.z, r.T * bump, (1 - by) * r.u, (1 - by) * r.S, (1 + by) * r.N


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["closed", "lun", "garzo-dufty"])
@pytest.mark.parametrize("load", [dict(N=0.05), dict(nu_mean=0.3)])
@pytest.mark.parametrize("walls", ["symmetric", "asymmetric", "mixed"])
def test_agrees_with_solve_bvp(kind, load, walls):
    """The discrete solution against scipy's collocation solution of the ODE
    formulation: the differences are the O(h^2) discretisation error."""
    cl = closure(kind)
    bottom, top = {"symmetric": (JJ, JJ),
                   "asymmetric": (JohnsonJacksonWall(0.2, 0.8), JohnsonJacksonWall(0.9, 0.95)),
                   "mixed": (SpecifiedWall(-0.002), JohnsonJacksonWall(0.3, 0.9))}[walls]
    r = solve_couette_walls(cl, bottom=bottom, top=top, points=401, **BASE, **load)
    sol = bvp_reference(cl, bottom=bottom, top=top, start=_start_of(r), **BASE, **load)
    T, u = _bvp_T(sol, r.z)
    assert np.max(np.abs(T / r.T - 1)) < 2e-4
    assert np.max(np.abs(u - r.u)) < 2e-4 * BASE["U"]
    assert r.S == pytest.approx(sol.p[0], rel=2e-4)
    if "nu_mean" in load:
        assert r.N == pytest.approx(sol.p[1], rel=2e-4)
    assert r.walls["bottom"]["slip"] == pytest.approx(u[0] + BASE["U"], abs=2e-4)
    assert r.walls["top"]["slip"] == pytest.approx(u[-1] - BASE["U"], abs=2e-4)


GRAVITY_WALLS = {"jj": (JohnsonJacksonWall(0.5, 0.9), JohnsonJacksonWall(0.5, 0.9)),
                 "asymmetric": (JohnsonJacksonWall(0.2, 0.8), JohnsonJacksonWall(0.9, 0.95)),
                 "mixed": (SpecifiedWall(-0.002), JohnsonJacksonWall(0.3, 0.9))}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["closed", "lun", "garzo-dufty"])
@pytest.mark.parametrize("density", ["full", "mean"])
@pytest.mark.parametrize("walls", sorted(GRAVITY_WALLS))
def test_gravity_between_physical_walls_agrees_with_solve_bvp(kind, density, walls):
    """Gravity with physical walls (N on the bottom wall; the weight of the
    layer is 30-60 % of N, 2 % in the dilute lun/mixed case) against the
    collocation solution of the ODEs with P' = -rho G: the differences are
    the O(h^2) discretisation error."""
    cl = closure(kind)
    bottom, top = GRAVITY_WALLS[walls]
    grav = dict(G=0.003, density=density, rho_bar=0.5 if density == "mean" else None)
    r = solve_couette_walls(cl, bottom=bottom, top=top, points=401, N=0.05, **BASE, **grav)
    assert r.gravity == 0.003 and r.P_zz[0] == pytest.approx(0.05, rel=1e-12)
    assert 0.01 < (0.05 - r.P_zz[-1]) / 0.05 < 0.9
    # a 3 % start: from 10 % collocation strays into T < 0 on the densest case (nu to 0.6)
    sol = bvp_reference(cl, bottom=bottom, top=top, start=_start_of(r, 0.03), N=0.05, **BASE,
                        **grav)
    T, u = _bvp_T(sol, r.z)
    assert np.max(np.abs(T / r.T - 1)) < 2e-4
    assert np.max(np.abs(u - r.u)) < 2e-4 * BASE["U"]
    assert np.max(np.abs(sol.sol(r.z)[3] / r.P_zz - 1)) < 2e-4
    assert r.S == pytest.approx(sol.p[0], rel=2e-4)
    assert r.walls["bottom"]["slip"] == pytest.approx(u[0] + BASE["U"], abs=2e-4)
    assert r.walls["top"]["slip"] == pytest.approx(u[-1] - BASE["U"], abs=2e-4)


@pytest.mark.parametrize("density", ["full", "mean"])
def test_gravity_between_specified_walls_is_the_gravity_solver(density):
    """Two specified walls under gravity through the wall problem are the
    gravity solver's problem in a frame moving with the bottom wall (walls at
    -U, +U against 0, 2U): the same discrete solution, to rounding."""
    cl = make_closure("lun", 0.9)
    grav = dict(density=density, rho_bar=0.5 if density == "mean" else None)
    ref = solve_couette_gravity(cl, L=20.0, U=8.0, N=1.0, G=0.002, Q_bottom=0.001, Q_top=0.002,
                                points=101, branches="none", **grav)
    r = solve_couette_walls(cl, L=20.0, U=4.0, N=1.0, G=0.002, bottom=SpecifiedWall(0.001),
                            top=SpecifiedWall(0.002), points=101, **grav)
    assert r.S_over_N == pytest.approx(ref.S_over_N, rel=1e-12)
    np.testing.assert_allclose(r.T, ref.T, rtol=1e-11)
    np.testing.assert_allclose(r.nu, ref.nu, rtol=1e-11)
    np.testing.assert_allclose(r.u + 4.0, ref.u, atol=1e-11)
    assert r.rho_bar == pytest.approx(ref.rho_bar, rel=1e-12) and r.walls["top"]["energy_flux"] == -0.002


def test_gravity_between_walls_refuses_what_it_cannot_do():
    cl = make_closure("closed", 0.9)
    with pytest.raises(InputError, match="pressure control"):
        solve_couette_walls(cl, bottom=JJ, nu_mean=0.3, G=0.01, **BASE)
    with pytest.raises(InputError, match="scaling"):
        solve_couette_walls(cl, bottom=JJ, N=1.0, G=0.01, density="full", path="scaling", **BASE)
    with pytest.raises(InputError, match="rho_bar is required"):
        solve_couette_walls(cl, bottom=JJ, N=1.0, G=0.01, **BASE)
    with pytest.raises(InputError, match="positive at the top wall"):
        solve_couette_walls(cl, bottom=JJ, N=1.0, G=1.0, rho_bar=0.5, **BASE)
    with pytest.raises(InputError, match="G"):
        solve_couette_walls(cl, bottom=JJ, N=1.0, G=-1.0, rho_bar=0.5, **BASE)
    r = solve_couette_walls(cl, bottom=JJ, N=1.0, G=0.01, density="full", points=41, **BASE)
    assert r.path == "general" and r.density == "full"


# ---------------------------------------------------------------------------
# the discrete problem
# ---------------------------------------------------------------------------
WALL_PAIRS = {"jj": (JohnsonJacksonWall(0.4, 0.8), JohnsonJacksonWall(0.7, 0.95)),
              "mixed": (SpecifiedWall(-0.002), JohnsonJacksonWall(0.3, 0.9)),
              "specified": (SpecifiedWall(0.0005), SpecifiedWall(-0.002))}


@pytest.mark.parametrize("kind, Prob", [("closed", WallCouetteSystem), ("lun", WallCouetteSystem),
                                        ("closed", WallScalingCouetteSystem),
                                        ("mc", WallScalingCouetteSystem)])
@pytest.mark.parametrize("pair", sorted(WALL_PAIRS))
@pytest.mark.parametrize("load", [dict(N=1.0), dict(nu_mean=0.3)])
def test_jacobian_matches_finite_differences(kind, Prob, pair, load):
    """The analytic sparse Jacobian, column by column, at a non-uniform state."""
    cl = closure(kind, 0.8, **({} if kind == "mc" else {"g0": "lun-savage"}))
    bottom, top = WALL_PAIRS[pair]
    p = Prob(cl, gap=5.0, n=9, U=0.7, bottom=bottom, top=top, **load)
    rng = np.random.default_rng(1)
    x = p.initial_guess()
    x[:p.n] += 0.1 * rng.standard_normal(p.n)
    if Prob is WallCouetteSystem:
        x[p.n:2 * p.n] += 0.1 * rng.standard_normal(p.n)
    x[p.ncore:p.ncore + 2] += 0.05 * rng.standard_normal(2)
    x[p.iS] *= 1.1
    R, J, _ = p.residual(x, jac=True)
    J = J.toarray()
    for j in range(p.nunk):
        h = 1e-6 * max(1.0, abs(x[j]))
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        col = (p.residual(xp)[0] - p.residual(xm)[0]) / (2 * h)
        np.testing.assert_allclose(J[:, j], col, rtol=1e-5, atol=1e-7 * np.max(np.abs(col)) + 1e-12,
                                   err_msg=f"column {j}")


@pytest.mark.parametrize("kind", ["closed", "lun-collisional", "mc"])
@pytest.mark.parametrize("load", [dict(N=1.0), dict(nu_mean=0.3)])
def test_scaling_and_general_paths_agree(kind, load):
    cl = closure(kind)
    a, b = (solve_couette_walls(cl, bottom=JohnsonJacksonWall(0.3, 0.8), top=JJ, points=81,
                                path=path, propagate=False, **BASE, **load)
            for path in ("scaling", "general"))
    assert (a.path, b.path) == ("scaling", "general")
    assert b.S_over_N == pytest.approx(a.S_over_N, rel=1e-10)
    assert b.N == pytest.approx(a.N, rel=1e-10)
    np.testing.assert_allclose(b.T, a.T, rtol=1e-9)
    np.testing.assert_allclose(b.nu, a.nu, rtol=1e-9)
    for w in ("bottom", "top"):
        assert b.walls[w]["slip"] == pytest.approx(a.walls[w]["slip"], rel=1e-9)


@pytest.mark.parametrize("kind", ["closed", "lun"])
def test_second_order_refinement(kind):
    """Errors against a Richardson-extrapolated value fall by 4 per halving of h."""
    cl = closure(kind)
    out = [solve_couette_walls(cl, bottom=JohnsonJacksonWall(0.3, 0.85), top=JJ, N=0.05,
                               points=m, **BASE) for m in (41, 81, 161, 321)]
    for key in ("S", "slip_b", "T0"):
        v = [r.S if key == "S" else r.walls["bottom"]["slip"] if key == "slip_b" else r.T[0]
             for r in out]
        d1, d2, d3 = v[0] - v[1], v[1] - v[2], v[2] - v[3]
        assert d1 / d2 == pytest.approx(4.0, rel=0.05), key
        assert d2 / d3 == pytest.approx(4.0, rel=0.03), key


def test_specified_walls_are_todays_solver_bit_for_bit():
    cl = make_closure("closed", 0.9)
    for Q in (0.0, 0.002, -0.002):
        a = solve_couette(cl, L=20, U=1, Q=Q, N=1.0, points=101)
        b = solve_couette_walls(cl, L=20, U=1, bottom=SpecifiedWall(Q), N=1.0, points=101)
        assert (a.S, a.S_over_N, a.lam, a.iterations) == (b.S, b.S_over_N, b.lam, b.iterations)
        for k in ("z", "u", "T", "nu", "q_z", "P_zz"):
            assert np.array_equal(getattr(a, k), getattr(b, k)), k
        assert b.walls["bottom"]["slip"] == 0.0 and b.walls["top"]["energy_flux"] == -Q
        assert b.walls["bottom"]["shear_stress"] == -a.S and b.walls["top"]["shear_stress"] == a.S


@pytest.mark.parametrize("kind", ["closed", "lun"])
def test_wall_problem_reproduces_specified_solution(kind):
    """The wall problem itself (not the delegation) with specified walls solves
    today's equations: same solution as solve_couette to solver tolerance."""
    cl = make_closure(kind, 0.9)
    Q = 0.002
    ref = solve_couette(cl, L=20, U=1, Q=Q, N=1.0, points=101, path="general")
    p = WallCouetteSystem(cl, gap=20.0, n=101, U=1.0, bottom=SpecifiedWall(Q), top=SpecifiedWall(Q),
                           N=1.0)
    x, _, _ = _solve_walls(p, NewtonPolicy())
    f = p.fields(x)
    assert f["S"] == pytest.approx(ref.S, rel=1e-10)
    np.testing.assert_allclose(f["T"], ref.T, rtol=1e-9)
    assert x[p.ncore] == 0.0 or abs(x[p.ncore]) < 1e-14


@pytest.mark.parametrize("kind", ["closed", "lun"])
def test_volume_control_consistent_with_pressure_control(kind):
    cl = make_closure(kind, 0.9)
    v = solve_couette_walls(cl, bottom=JJ, top=JohnsonJacksonWall(0.8, 0.95), nu_mean=0.35, **BASE)
    assert v.nu_mean == pytest.approx(0.35, rel=1e-12)
    p = solve_couette_walls(cl, bottom=JJ, top=JohnsonJacksonWall(0.8, 0.95), N=v.N, **BASE)
    assert p.nu_mean == pytest.approx(0.35, rel=1e-9)
    assert p.S == pytest.approx(v.S, rel=1e-9)
    np.testing.assert_allclose(p.T, v.T, rtol=1e-8)


@pytest.mark.parametrize("load", [dict(N=0.05), dict(nu_mean=0.3)])
def test_symmetric_walls_give_symmetric_profiles(load):
    r = solve_couette_walls(make_closure("lun", 0.9), bottom=JJ, **BASE, **load)
    np.testing.assert_allclose(r.T, r.T[::-1], rtol=1e-10)
    np.testing.assert_allclose(r.nu, r.nu[::-1], rtol=1e-10)
    np.testing.assert_allclose(r.u, -r.u[::-1], atol=1e-10)
    assert r.walls["bottom"]["slip"] == pytest.approx(-r.walls["top"]["slip"], rel=1e-10)
    assert r.walls["bottom"]["shear_stress"] == pytest.approx(-r.S, rel=1e-12)
    assert r.walls["top"]["shear_stress"] == pytest.approx(r.S, rel=1e-12)
    # the traction opposes the slip, and u is continuous with the walls' slip
    assert r.walls["bottom"]["slip"] > 0 and r.walls["top"]["slip"] < 0
    assert r.u[0] == pytest.approx(-BASE["U"] + r.walls["bottom"]["slip"], abs=1e-12)
    assert r.u[-1] == pytest.approx(BASE["U"] + r.walls["top"]["slip"], abs=1e-9)


@pytest.mark.parametrize("kind", ["closed", "lun"])
def test_energy_balance_and_wall_fluxes(kind):
    """sum(quad_w (S^2/mu - gamma)) + Q_in,b + Q_in,t = 0 (the half-cell rows
    telescope); q_z at the walls is the walls' flux; the JJ wall values agree
    with the model at the wall state."""
    cl = make_closure(kind, 0.9)
    top = JohnsonJacksonWall(0.8, 0.95)
    r = solve_couette_walls(cl, bottom=JJ, top=top, nu_mean=0.3, **BASE)
    w = np.full(len(r.z), r.z[1] - r.z[0])
    w[0] = w[-1] = 0.5 * w[0]
    prod = r.S ** 2 / cl.shear_viscosity(r.nu, r.T) - cl.dissipation(r.nu, r.T)
    qb, qt = r.walls["bottom"]["energy_flux"], r.walls["top"]["energy_flux"]
    assert np.dot(w, prod) + qb + qt == pytest.approx(0.0, abs=1e-10 * np.dot(w, np.abs(prod)))
    assert r.q_z[0] == qb and r.q_z[-1] == -qt
    for name, wall in (("bottom", JJ), ("top", top)):
        rec = r.walls[name]
        resp = wall.response(rec["nu"], rec["T"], rec["slip"], cl)
        assert rec["shear_stress"] == pytest.approx(float(resp.shear_stress), rel=1e-12)
        assert rec["energy_flux"] == pytest.approx(float(resp.energy_flux), rel=1e-12)
        assert (rec["model"], rec["specularity"], rec["e_wall"]) == ("johnson-jackson",
                                                                     wall.specularity, wall.e_wall)
    json.dumps(r.to_dict())
    assert set(r.to_dict()["walls"]) == {"bottom", "top"}


def test_adiabatic_frictionless_wall_is_a_symmetry_plane():
    """phi = 0, e_w = 1: no traction, no flux.  With a heated specified wall
    below, the profile is half of the symmetric U = 0 solution of today's
    solver (the discrete rows coincide), and e_w -> 1 converges to it."""
    cl = make_closure("closed", 0.9)
    Q, L, N = -0.01, 4.0, 0.1          # nu <= 0.45 (L = 20 packs the cold centre past 0.74)
    full = solve_couette(cl, L=L, U=0.0, Q=Q, N=N, points=201)
    top = JohnsonJacksonWall(0.0, 1.0)
    half = solve_couette_walls(cl, L=L / 2, U=1.0, bottom=SpecifiedWall(Q), top=top, N=N,
                               points=101)
    np.testing.assert_allclose(half.T, full.T[:101], rtol=1e-10)
    assert half.S == 0.0 or abs(half.S) < 1e-12
    assert half.walls["top"]["slip"] == pytest.approx(-2.0, rel=1e-9)    # the flow rests at -U
    devs = []
    for eps in (1e-3, 1e-4):
        r = solve_couette_walls(cl, L=L / 2, U=1.0, bottom=SpecifiedWall(Q),
                                top=JohnsonJacksonWall(0.0, 1.0 - eps), N=N, points=101)
        devs.append(np.max(np.abs(r.T / half.T - 1)))
    assert devs[0] / devs[1] == pytest.approx(10.0, rel=0.05)    # linear in 1 - e_w


def test_small_specularity_limit():
    """phi -> 0 at fixed nu_mean: the walls barely grip, the flow nearly rests
    (slip -> U), T ~ phi U^2 and S ~ phi^{3/2} (docs/walls.md)."""
    cl = make_closure("closed", 0.9)
    rs = [solve_couette_walls(cl, bottom=JohnsonJacksonWall(phi, 0.9), nu_mean=0.3, **BASE)
          for phi in (1e-4, 1e-5)]
    deficit = [1.0 - r.walls["bottom"]["slip"] / BASE["U"] for r in rs]
    assert deficit[1] < 1e-3 and deficit[0] / deficit[1] == pytest.approx(10.0, rel=0.01)
    assert rs[0].S / rs[1].S == pytest.approx(10 ** 1.5, rel=0.01)
    assert np.mean(rs[0].T) / np.mean(rs[1].T) == pytest.approx(10.0, rel=0.01)
    assert rs[0].S_over_N / rs[1].S_over_N == pytest.approx(10 ** 0.5, rel=0.01)
    with pytest.raises(ConvergenceError) as ei:
        solve_couette_walls(cl, bottom=JohnsonJacksonWall(0.0, 0.9), nu_mean=0.3, **BASE)
    assert ei.value.reason == "no_positive_solution" and "specularity 0" in str(ei.value)


def test_no_positive_solution_reasons():
    cl = make_closure("lun", 0.9)
    with pytest.raises(ConvergenceError) as ei:          # no shear: nothing heats the flow
        solve_couette_walls(cl, L=10, U=0.0, bottom=JJ, N=1.0)
    assert ei.value.reason == "no_positive_solution"
    with pytest.raises(ConvergenceError) as ei:          # e = e_w = 1 cannot lose the shear work
        solve_couette_walls(make_closure("closed", 1.0), L=10, U=1.0,
                            bottom=JohnsonJacksonWall(0.5, 1.0), N=1.0)
    assert ei.value.reason == "no_positive_solution" and "e_w = 1" in str(ei.value)


@pytest.mark.parametrize("kind", ["closed", "lun", "lun-collisional", "lun-mfix", "garzo-dufty", "mc"])
@pytest.mark.parametrize("pair", sorted(WALL_PAIRS))
def test_every_closure_with_every_wall_model(kind, pair):
    bottom, top = WALL_PAIRS[pair]
    for load in (dict(N=0.5), dict(nu_mean=0.25)):
        r = solve_couette_walls(closure(kind), L=10, U=1, bottom=bottom, top=top, points=81,
                                **load)
        assert np.all(r.T > 0) and np.all(r.nu < closure(kind).g0.nu_max)
        assert r.walls["bottom"]["model"] == bottom.name


@pytest.mark.parametrize("g0name", ["carnahan-starling", "lun-savage", "torquato", "ma-ahmadi"])
def test_every_g0_model(g0name):
    cl = make_closure("lun", 0.9, g0=g0name)
    r = solve_couette_walls(cl, L=10, U=1, bottom=JJ, nu_mean=0.3, points=81)
    assert np.all(r.nu < cl.g0.nu_max)
    nw = r.walls["bottom"]["nu_max"]
    assert nw == (cl.g0.nu_max if cl.g0.nu_max < 1 else 0.64)


def test_mc_closure_uncertainty_is_propagated():
    """The standard errors of S/N, S and the T profile are the closure's 1 % SEs
    of a_p, a_mu, a_k, a_g carried through the solution to first order: the
    quadrature sum of SE_a * d(result)/da, here with the derivatives by central
    differences at a step 100 times smaller than the SE (the solution is smooth
    in the coefficients: the two agree to its curvature, 1e-4 here)."""
    mc = _synthetic_mc()
    kw = dict(L=10, U=1, bottom=JJ, nu_mean=0.3, points=41)
    r = solve_couette_walls(mc, **kw)
    var = {"S_over_N": 0.0, "S": 0.0, "T": np.zeros_like(r.T)}
    for key, se in mc.stderr.items():
        h = 0.01 * se
        side = []
        for sign in (1, -1):
            a = dict(mc.a, **{key: mc.a[key] + sign * h})
            side.append(solve_couette_walls(MCClosure(0.9, 1.0, **a), propagate=False, **kw))
        for name in var:
            var[name] = var[name] + (se * (getattr(side[0], name) - getattr(side[1], name)) / (2 * h)) ** 2
    assert r.stderr["S_over_N"] == pytest.approx(math.sqrt(var["S_over_N"]), rel=1e-3)
    assert r.stderr["S"] == pytest.approx(math.sqrt(var["S"]), rel=1e-3)
    np.testing.assert_allclose(r.stderr["T"], np.sqrt(var["T"]), rtol=1e-3)
    assert r.stderr["S_over_N"] > 1e-4 * r.S_over_N          # not a vanishing difference


@pytest.mark.parametrize("kw, name", [
    (dict(N=1.0, nu_mean=0.3), "N and nu_mean"), (dict(), "N and nu_mean"),
    (dict(nu_mean=0.0), "nu_mean"), (dict(nu_mean=1.0), "nu_mean"), (dict(nu_mean=-0.1), "nu_mean"),
    (dict(N=-1.0), "N"), (dict(N=1.0, L=0.0), "L"), (dict(N=1.0, points=3), "points"),
    (dict(N=1.0, bottom="johnson-jackson"), "bottom"), (dict(N=1.0, path="fast"), "path")])
def test_bad_input(kw, name):
    args = dict(L=10.0, U=1.0, bottom=JJ)
    args.update(kw)
    with pytest.raises(InputError) as ei:
        solve_couette_walls(make_closure("closed", 0.9), **args)
    assert name in str(ei.value) and "\n" not in str(ei.value)


def test_nu_mean_range_follows_the_g0_model():
    cl = make_closure("lun", 0.9, g0="lun-savage")
    with pytest.raises(InputError, match=r"nu_mean must be in \(0, 0.64\)"):
        solve_couette_walls(cl, L=10, U=1, bottom=JJ, nu_mean=0.64)
    with pytest.raises(InputError, match="scaling"):
        solve_couette_walls(cl, L=10, U=1, bottom=JJ, nu_mean=0.3, path="scaling")


def test_mirror_and_reversal_symmetry():
    """U -> -U reverses u, S and the slips; swapping the walls mirrors the profiles."""
    cl = make_closure("lun", 0.9)
    b, t = JohnsonJacksonWall(0.3, 0.8), JohnsonJacksonWall(0.8, 0.95)
    a = solve_couette_walls(cl, L=10, U=1, bottom=b, top=t, N=0.05)
    r = solve_couette_walls(cl, L=10, U=-1, bottom=b, top=t, N=0.05)
    assert r.S == pytest.approx(-a.S, rel=1e-12)
    np.testing.assert_allclose(r.T, a.T, rtol=1e-12)
    np.testing.assert_allclose(r.u, -a.u, atol=1e-12)
    m = solve_couette_walls(cl, L=10, U=1, bottom=t, top=b, N=0.05)
    np.testing.assert_allclose(m.T[::-1], a.T, rtol=1e-10)
    np.testing.assert_allclose(-m.u[::-1], a.u, atol=1e-10)
    assert m.walls["top"]["slip"] == pytest.approx(-a.walls["bottom"]["slip"], rel=1e-10)


def test_under_resolution_is_reported_as_such():
    """A cosh profile with T from 4e-3 at the walls to 1e-15 in the centre:
    101 points cannot resolve it (the error says so); 401 can, and the resolved state is
    refused for what it is: the cold centre packs past the densest packing of spheres."""
    cl = make_closure("closed", 0.8)
    kw = dict(L=40.0, U=1.0, bottom=JohnsonJacksonWall(0.01, 0.9), N=10.0)
    with pytest.raises(ConvergenceError) as ei:
        solve_couette_walls(cl, points=101, **kw)
    assert ei.value.reason == "under_resolved" and "increase points" in str(ei.value)
    with pytest.raises(ConvergenceError) as ei:
        solve_couette_walls(cl, points=401, **kw)
    assert ei.value.reason == "packing" and "at z = 0," in str(ei.value)


# ---------------------------------------------------------------------------
# linear stability between wall models
# ---------------------------------------------------------------------------
STABILITY_CASES = {
    "jj-pressure": ((JJ, JJ), dict(N=0.05)),
    "jj-asym-volume": ((JohnsonJacksonWall(0.2, 0.8), JohnsonJacksonWall(0.9, 0.95)), dict(nu_mean=0.3)),
    "mixed": ((SpecifiedWall(-0.002), JohnsonJacksonWall(0.3, 0.9)), dict(N=0.05)),
}


def _tdc(r, walls, control, cl):
    from granmc.flow.stability import TimeDependentCouette
    return TimeDependentCouette(cl, r.z, u_bottom=-BASE["U"], u_top=BASE["U"], Qb=0.0, Qt=0.0,
                                N=r.N, control=control, P_ref=r.P_zz, bottom=walls[0], top=walls[1],
                                gravity=r.gravity, mode=r.density or "none", rho_bar=r.rho_bar)


@pytest.mark.parametrize("case", sorted(STABILITY_CASES))
@pytest.mark.parametrize("control", ["reservoir", "volume", "lid"])
def test_wall_steady_state_is_an_equilibrium_of_the_time_dependent_system(case, control):
    """The time-dependent system with the walls' traction and flux in the wall
    half cells (stability.py) is an independent code of the wall rows: the
    steady solver's solution must make its right-hand side vanish."""
    cl = make_closure("lun", 0.9)
    walls, load = STABILITY_CASES[case]
    r = solve_couette_walls(cl, bottom=walls[0], top=walls[1], points=41, **BASE, **load)
    tdc = _tdc(r, walls, control, cl)
    X = tdc.pack(r.nu, r.u, r.T)
    F = tdc.rhs(X)
    # the energy rows' terms are ~ S^2/mu h, the momentum rows' ~ S
    assert np.max(np.abs(F[tdc.blocks["T"]])) < 1e-10 * r.S ** 2 / float(np.min(
        cl.shear_viscosity(r.nu, r.T))) * (r.z[1] - r.z[0])
    assert np.max(np.abs(F[tdc.blocks["u"]])) < 1e-10 * abs(r.S)
    # a wall model's vertex velocity is an unknown; a specified wall's is not
    free = sum(not w.imposes_velocity for w in walls)
    assert tdc.blocks["u"].stop - tdc.blocks["u"].start == 41 - 2 + free
    # a perturbed slip is not an equilibrium (the wall rows are really there)
    if free:
        Xp = X.copy()
        Xp[tdc.blocks["u"].start if not walls[0].imposes_velocity else tdc.blocks["u"].stop - 1] += 1e-3
        assert np.max(np.abs(tdc.rhs(Xp)[tdc.blocks["u"]])) > 1e3 * np.max(np.abs(F[tdc.blocks["u"]]))


def test_wall_stability_converges_at_second_order():
    from granmc.flow.stability import linear_stability
    cl = make_closure("lun", 0.9)
    walls, load = STABILITY_CASES["jj-pressure"]
    rs = [solve_couette_walls(cl, bottom=walls[0], top=walls[1], points=n, **BASE, **load,
                              stability=None) for n in (41, 81, 161)]
    s = [linear_stability(r, cl, walls=walls, control="reservoir").leading_eigenvalue.real for r in rs]
    assert s[0] < 0 and abs((s[0] - s[1]) / (s[1] - s[2]) - 4.0) < 0.1
    # the lid: at least second order (measured ratios 4.5 and, with 321 points, 5.4)
    s = [linear_stability(r, cl, walls=walls, control="lid").leading_eigenvalue.real for r in rs]
    assert s[0] < 0 and 4.0 < (s[0] - s[1]) / (s[1] - s[2]) < 6.0


@pytest.mark.slow
def test_wall_stability_growth_rate_by_time_integration():
    """From the steady state plus 1e-5 of the leading eigenvector, the
    nonlinear time-dependent system (BDF) decays at the leading eigenvalue's
    rate (volume control: M is positive, an ODE)."""
    from scipy.integrate import solve_ivp
    from granmc.flow.stability import linear_stability
    cl = make_closure("lun", 0.9)
    walls, load = STABILITY_CASES["jj-asym-volume"]
    r = solve_couette_walls(cl, bottom=walls[0], top=walls[1], points=41, **BASE, **load)
    st = linear_stability(r, cl, control="volume", walls=walls)
    tdc = _tdc(r, walls, "volume", cl)
    X0 = tdc.pack(r.nu, r.u, r.T)
    v = st.vector["v"]
    v = np.real(v * np.conj(v[np.argmax(np.abs(v))]))
    v /= np.max(np.abs(v / tdc.scales(X0)))
    s0 = st.leading_eigenvalue.real
    t1 = 1.5 / abs(s0)
    sol = solve_ivp(lambda t, X: tdc.rhs(X) / tdc.mass_diagonal(X), (0.0, t1), X0 + 1e-5 * v,
                    method="BDF", rtol=1e-9, atol=1e-13 * tdc.scales(X0),
                    jac=lambda t, X: tdc.jacobian(X) / tdc.mass_diagonal(X)[:, None])
    assert sol.success
    d = [np.linalg.norm((sol.y[:, k] - X0) / tdc.scales(X0)) for k in (0, -1)]
    assert math.log(d[1] / d[0]) / t1 == pytest.approx(s0, rel=1e-3)


def test_specified_walls_as_models_give_the_plates_spectrum():
    """SpecifiedWall objects in the time-dependent system are the plates with
    their fluxes: the same eigenvalues."""
    from granmc.flow.stability import linear_stability, stability_of_state
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, L=10.0, U=2.0, Q=0.0005, N=2.0, points=41, branches="none")
    plates = linear_stability(r, cl)
    models = stability_of_state(cl, r.z, r.nu, r.u, r.T, Qb=0.0, Qt=0.0, N=r.N, P_zz=r.P_zz,
                                bottom=SpecifiedWall(0.0005), top=SpecifiedWall(0.0005),
                                wall_speeds=(-2.0, 2.0))
    assert models.leading_eigenvalue == pytest.approx(plates.leading_eigenvalue, rel=1e-8)


def test_solver_reports_the_stability_of_the_wall_solution():
    cl = make_closure("lun", 0.9)
    r = solve_couette_walls(cl, bottom=JJ, points=201, N=0.05, **BASE)
    (b,) = r.branches
    assert b.returned and b.found_by == "default solve" and b.stability_points == 31
    assert b.stable == (b.leading_eigenvalue.real < 0) and b.S_over_N == r.S_over_N
    assert r.branch_search["search"] == "none" and "no search" in r.branch_search["guarantee"]
    fine = __import__("granmc.flow.stability", fromlist=["x"]).linear_stability(r, cl, walls=(JJ, JJ))
    assert b.leading_eigenvalue.real == pytest.approx(fine.leading_eigenvalue.real, rel=2e-3)
    assert solve_couette_walls(cl, bottom=JJ, points=41, N=0.05, stability=None, **BASE).branches == []
    with pytest.raises(InputError, match="stability must be one of"):
        solve_couette_walls(cl, bottom=JJ, N=0.05, stability="servo", **BASE)


# ---------------------------------------------------------------------------
# every steady state between wall models
# ---------------------------------------------------------------------------
ELASTIC_JJ = JohnsonJacksonWall(0.8, 1.0)          # elastic, rough walls: a dense and a dilute state


@pytest.mark.slow
def test_wall_search_finds_both_states_and_each_solves_the_bvp():
    """lun, e = 0.95, U = 0.5, N = 0.05 between elastic rough walls: the search
    finds a dense state (nu 0.30, stable) and a dilute one (nu 0.045, mean
    free path 0.24 gaps, unstable to a uniform heating mode against a
    reservoir; a loaded lid stabilises it).  Each is a
    solution of the boundary-value problem by an independent route:
    solve_bvp started 10 % off each converges back to it, and its leading
    eigenvalue keeps its sign under refinement."""
    from granmc.flow.stability import linear_stability
    cl = make_closure("lun", 0.95)
    kw = dict(L=10.0, U=0.5, N=0.05, bottom=ELASTIC_JJ)
    r = solve_couette_walls(cl, points=401, branches="auto", stability="reservoir", **kw)
    assert len(r.branches) == 2 and [b.stable for b in r.branches] == [True, False]
    dense, dilute = r.branches
    assert dense.returned and r.S_over_N == dense.S_over_N
    assert dense.nu_mean == pytest.approx(0.2976, abs=2e-3) and dilute.nu_mean == pytest.approx(0.0446, abs=2e-3)
    assert dilute.leading_mode.startswith("T, 0 nodes") and dilute.leading_eigenvalue.real > 0
    for b in (dense, dilute):
        res = b.result
        sol = bvp_reference(cl, top=ELASTIC_JJ, start=_start_of(res), **kw)
        T, u = _bvp_T(sol, res.z)
        assert np.max(np.abs(T / res.T - 1)) < 2e-4 and res.S == pytest.approx(sol.p[0], rel=2e-4)
        assert np.max(np.abs(res.T - res.T[::-1])) < 1e-9 * np.max(res.T)      # symmetric walls
    signs = []
    for n in (41, 81):
        rn = solve_couette_walls(cl, points=n, branches="auto", stability="reservoir", **kw)
        signs.append([linear_stability(b.result, cl, walls=(ELASTIC_JJ, ELASTIC_JJ), control="reservoir")
                      .leading_eigenvalue.real > 0 for b in rn.branches])
    assert signs == [[False, True], [False, True]]


def test_wall_search_reports_and_refuses():
    cl = make_closure("lun", 0.95)
    kw = dict(L=10.0, U=0.5, N=0.05, bottom=ELASTIC_JJ, points=41)
    r = solve_couette_walls(cl, branches="auto", stability="reservoir", **kw)
    (w,) = [w for w in r.warnings if w.code == "multiple-steady-states"]
    assert w.value == 2 and w.where == {"stable": 1, "returned": 0}
    # under a loaded lid both are stable (the dilute one grows against a reservoir only)
    lid = solve_couette_walls(cl, branches="auto", **kw)
    assert [b.stable for b in lid.branches] == [True, True] and lid.branches[0].returned
    assert r.branch_search["method"] == "deflated Newton" and r.branch_search["starts"] >= 2
    # the single solve is unchanged by the search, bit for bit
    one = solve_couette_walls(cl, branches="none", stability=None, **kw)
    assert list(one.T) == list(r.T) and one.S == r.S and one.branches == []
    # a dilute root outside the continuum theory is named, not counted
    r = solve_couette_walls(make_closure("lun", 0.95), L=10.0, U=2.0, N=2.0, points=41,
                            bottom=ELASTIC_JJ, branches="auto")
    assert len(r.branches) == 1
    (why,) = r.branch_search["rejected"]
    assert "outside the continuum theory" in why
    with pytest.raises(InputError, match="branches must be one of none, auto, all"):
        solve_couette_walls(cl, branches="every", **kw)


def test_wall_search_returns_the_single_solves_state_when_it_is_stable():
    """Under volume control both states are stable: the one returned is the
    single solve's, whichever it is (here the dilute one, handed to the search
    as the single solve's), not simply the densest."""
    from granmc.flow.couette_walls import _result, _search
    from granmc.flow.discrete import _logit
    from granmc.flow.newton import NewtonPolicy
    cl = make_closure("lun", 0.95)
    kw = dict(L=10.0, U=0.5, N=0.05, bottom=ELASTIC_JJ, points=41)
    dilute = solve_couette_walls(cl, branches="auto", **kw).branches[1].result
    prob = WallCouetteSystem(cl, gap=10.0, n=41, U=0.5, bottom=ELASTIC_JJ, top=ELASTIC_JJ, N=0.05)
    x = np.concatenate([np.log(dilute.T), _logit(dilute.nu, prob.nu_max), [dilute.S],
                        [dilute.walls["bottom"]["slip"], dilute.walls["top"]["slip"]]])
    pol = NewtonPolicy()
    r0 = _result(prob, x, 0, 0.0, pol, t0=0.0, inputs={})
    out, xo = _search(r0, prob, x, search="auto", control="volume", policy=pol, t0=0.0, inputs={})
    assert [b.stable for b in out.branches] == [True, True]
    assert out.branches[1].returned and out is r0 and xo is x
    out, _ = _search(r0, prob, x, search="auto", control="reservoir", policy=pol, t0=0.0, inputs={})
    assert out.branches[0].returned and out is not r0          # unstable: the densest stable one
