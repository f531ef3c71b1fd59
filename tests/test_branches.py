"""Every steady state of a Couette problem: the uniform root scan, the
deflated-Newton search, the branch list and selection in solve_couette(_gravity)."""
import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from granmc.errors import ConvergenceError, InputError
from granmc.flow.branches import uniform_roots
from granmc.flow.closures import ClosedFormClosure, make_closure
from granmc.flow.couette_plates import find_steady_states, solve_couette, solve_couette_gravity
from granmc.theory.validity import RAREFIED_KN, mean_free_path

# the stated table of uniform roots (docs/couette.md, docs/errata.md): e, u' = 2U/L, N,
# (nu, S/N) dilute, (nu, S/N) dense, as printed
TABLE = [(0.95, 0.4, 2.0, (0.0225, 0.2346), (0.4268, 0.2055)),
         (0.99, 0.4, 40.0, (0.0053, 0.1101), (0.5914, 0.0962)),
         (0.9, 0.1, 1.0, (0.0014, 0.3439), (0.7276, 0.3024))]   # truncated, not rounded: docs/errata.md
GRAV = dict(L=20, U=8, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002)   # nu 0.38-0.52


def _independent_root(cl, up, N, nu0):
    """(nu, T, S/N) from a 2-D Newton (fsolve) on ln(mu u'^2/gamma) = 0, ln(p/N) = 0
    in (ln nu, ln T): no grid, no bracketing, no isobar elimination."""
    T0 = N / float(cl.pressure(np.array([nu0]), np.array([1.0]))[0])

    def F(v):
        nu, T = np.exp(v)
        nu, T = np.array([nu]), np.array([T])
        return [math.log(cl.shear_viscosity(nu, T)[0] * up * up / cl.dissipation(nu, T)[0]),
                math.log(cl.pressure(nu, T)[0] / N)]

    v, info, ier, msg = fsolve(F, [math.log(nu0), math.log(T0)], xtol=1e-13, full_output=True)
    assert ier in (1, 3), msg                      # 3: converged to rounding
    assert max(abs(f) for f in F(v)) < 1e-13
    nu, T = np.exp(v)
    return nu, T, float(cl.shear_viscosity(np.array([nu]), np.array([T]))[0]) * up / N


@pytest.mark.parametrize("e, up, N, dil, den", TABLE)
def test_uniform_root_table_both_branches(e, up, N, dil, den):
    cl = make_closure("lun", e)
    # a gap of at least twice the dilute root's mean free path: the root is
    # then inside the continuum theory (Knudsen number <= 1/2) and counts
    L = max(10.0, 2.0 * float(mean_free_path(dil[0], cl.g0)))
    found = find_steady_states(cl, L=L, U=0.5 * up * L, Q=0.0, N=N, points=101,
                               stability="reservoir")
    assert len(found) == 2
    dense, dilute = found                            # densest first
    for b, (nu_p, sn_p) in ((dilute, dil), (dense, den)):
        nu, T, sn = _independent_root(cl, up, N, nu_p)
        assert b.S_over_N == pytest.approx(sn, abs=1e-8)
        assert b.nu_min == pytest.approx(nu, rel=1e-8) and b.nu_max == pytest.approx(nu, rel=1e-8)
        assert b.T_min == pytest.approx(T, rel=1e-8)
        # the table's four digits (its last row is truncated, not rounded: 0.727657, 0.302488)
        assert abs(nu - nu_p) < 1e-4 and abs(sn - sn_p) < 1e-4
        assert isinstance(b.stable, bool)
    assert not dilute.stable and dilute.leading_eigenvalue.real > 0
    if L > 100:
        # the last row's gap (168) fits a long-wave mode that the dense root
        # is unstable to: no stable state, said so
        assert not dense.stable and dense.leading_eigenvalue.real > 0
        with pytest.raises(ConvergenceError, match="no linearly stable steady state"):
            solve_couette(cl, L=L, U=0.5 * up * L, Q=0.0, N=N, points=101, stability="reservoir")
        return
    r = solve_couette(cl, L=L, U=0.5 * up * L, Q=0.0, N=N, points=101, stability="reservoir")
    dense, dilute = r.branches
    # against a reservoir: the dense root stable, the dilute one not (a lid stabilises it:
    # tests/test_lid.py)
    assert dense.stable and not dilute.stable
    assert dilute.leading_mode.startswith("T, 0 nodes") and dilute.leading_eigenvalue.real > 0
    # returned: the dense root, which the single solve finds too
    assert dense.returned and not dilute.returned and r.S_over_N == dense.S_over_N
    w = [x for x in r.warnings if x.code == "multiple-steady-states"]
    assert len(w) == 1 and w[0].value == 2 and w[0].where == {"stable": 1, "returned": 0}
    assert "2 steady states" in w[0].message and "1 linearly stable" in w[0].message
    d = r.to_dict()
    assert [b["stable"] for b in d["branches"]] == [True, False]
    assert d["branches"][1]["leading_eigenvalue_real"] > 0
    assert d["branch_search"]["uniform_scan_points"] > 1000


@pytest.mark.parametrize("e, up, N, dil, den", TABLE[1:])
def test_a_root_outside_the_continuum_is_refused_and_named(e, up, N, dil, den):
    """The same data in a gap of 10: the dilute root's mean free path (22 and
    84 diameters) exceeds the gap, so it is named among the rejected
    candidates with its Knudsen number, not counted as a steady state."""
    cl = make_closure("lun", e)
    L = 10.0
    r = solve_couette(cl, L=L, U=0.5 * up * L, Q=0.0, N=N, points=101)
    assert len(r.branches) == 1 and r.branches[0].nu_min == pytest.approx(den[0], abs=1e-4)
    assert not [w for w in r.warnings if w.code == "multiple-steady-states"]
    kn = float(mean_free_path(uniform_roots(cl, up, N)[0]["nu"], cl.g0)) / L
    assert kn > RAREFIED_KN
    (why,) = r.branch_search["rejected"]
    assert "outside the continuum theory" in why and f"{kn:.3g} gap widths" in why


def test_uniform_roots_slopes_and_scaling_closure():
    roots = uniform_roots(make_closure("lun", 0.95), 0.4, 2.0)
    assert [x["slope"] for x in roots] == [-1, 1]         # + to - (dilute), - to + (dense)
    # a closure of the scaling form has exactly one uniform root, (61) with lambda = 0
    cf = ClosedFormClosure(0.9, 1.0)
    roots = uniform_roots(cf, 0.1, 1.0)
    assert len(roots) == 1
    assert roots[0]["S_over_N"] == pytest.approx(math.sqrt(6 * 0.1 * 3 / (5 * math.pi)), rel=1e-12)


def test_branches_none_is_the_single_solve():
    """branches='none' is the single solve, without the search; the default returns the same
    numbers (the single solve's solution is stable here) plus the branch list."""
    cl = make_closure("lun", 0.95)
    a = solve_couette(cl, L=10, U=2, Q=0, N=2, points=101, branches="none")
    b = solve_couette(cl, L=10, U=2, Q=0, N=2, points=101)
    for k in ("z", "u", "T", "nu", "q_z", "P_zz"):
        assert np.array_equal(getattr(a, k), getattr(b, k))
    assert a.S == b.S and a.iterations == b.iterations and a.residual == b.residual
    da = a.to_dict()
    assert "branches" not in da and "branch_search" not in da and "branches" not in da["inputs"]
    assert a.branches == [] and "multiple-steady-states" not in a.warning_codes
    with pytest.raises(InputError, match="select"):
        solve_couette(cl, L=10, U=2, Q=0, N=2, branches="none", select=0)
    with pytest.raises(InputError, match="branches"):
        solve_couette(cl, L=10, U=2, Q=0, N=2, branches="every")
    with pytest.raises(InputError, match="stability"):
        solve_couette(cl, L=10, U=2, Q=0, N=2, stability="load")


def test_select_and_explicit_start():
    cl = make_closure("lun", 0.95)
    kw = dict(L=10, U=2, Q=0, N=2, points=51, stability="reservoir")
    r = solve_couette(cl, select=1, **kw)
    assert r.nu.max() < 0.03 and r.branches[1].returned
    assert "unstable-steady-state" in r.warning_codes
    # an explicit branch start returns that start's solution, stable or not (as before)
    d = solve_couette(cl, branch="dilute", **kw)
    assert d.S_over_N == pytest.approx(0.2346226707, abs=1e-9)
    assert "unstable-steady-state" in d.warning_codes
    with pytest.raises(InputError, match=r"no steady state 2: 2 found, numbered 0 to 1"):
        solve_couette(cl, select=2, **kw)
    # U < 0: every branch mirrored
    m = solve_couette(cl, L=10, U=-2, Q=0, N=2, points=51)
    assert [b.S_over_N for b in m.branches] == pytest.approx([-b.S_over_N for b in r.branches])


@pytest.mark.slow
def test_no_stable_state_raises():
    """e = 1 with prescribed wall fluxes in a closed cell: the shear work grows with T
    (mu ~ T^1/2 at fixed nu), the loss through the walls does not -- unstable."""
    el = ClosedFormClosure(1.0, 1.0)
    kw = dict(L=20, U=1, Q=0.002, N=1, points=41)
    with pytest.raises(ConvergenceError) as ei:
        solve_couette(el, stability="volume", **kw)
    assert ei.value.reason == "no_stable_state"
    assert ei.value.details["branches"][0]["stable"] is False
    r = solve_couette(el, stability="volume", select=0, **kw)
    assert "unstable-steady-state" in r.warning_codes
    assert find_steady_states(el, stability="volume", **kw)[0].stable is False
    # at constant pressure the same state is stable (heating T up lowers nu and mu)
    assert solve_couette(el, **kw).branches[0].stable


def test_deflation_finds_the_dilute_bvp_branch():
    """Q != 0, Lun: the dense start gives one solution, deflated Newton finds the
    dilute one (the same as the dilute start of the single solve)."""
    cl = make_closure("lun", 0.9)
    kw = dict(L=20, U=1, Q=3e-5, N=0.03, points=101)
    brs = find_steady_states(cl, **kw)
    assert len(brs) >= 2
    dil = solve_couette(cl, branch="dilute", branches="none", **kw)
    den = solve_couette(cl, branches="none", **kw)
    sn = [b.S_over_N for b in brs]
    assert min(abs(s - dil.S_over_N) for s in sn) < 1e-8
    assert min(abs(s - den.S_over_N) for s in sn) < 1e-12
    found = [b for b in brs if abs(b.S_over_N - dil.S_over_N) < 1e-8][0]
    assert found.found_by.startswith("deflated Newton")
    assert brs[0].returned and brs[0].S_over_N == den.S_over_N


@pytest.mark.parametrize("kind", ["closed", "lun"])
@pytest.mark.parametrize("density", ["full", "mean"])
def test_seed_gravity_problem_returns_todays_solution(kind, density):
    cl = make_closure(kind, 0.9)
    kw = dict(GRAV, density=density, rho_bar=0.8 if density == "mean" else None, points=101)
    today = solve_couette_gravity(cl, branches="none", **kw)
    r = solve_couette_gravity(cl, **kw)
    assert r.branches and r.S_over_N == today.S_over_N and np.array_equal(r.T, today.T)
    assert [b.returned for b in r.branches].count(True) == 1
    assert r.branch_search["starts"] >= 1 and r.branch_search["method"] == "deflated Newton"
    assert all(b.stable for b in r.branches if b.returned)


def test_deflation_repels_newton_from_a_known_root():
    """From the very start that converges to the dense root, deflated Newton with
    that root deflated converges to the other one (Farrell et al. 2015)."""
    from granmc.flow.branches import _Deflation, _deflated_newton
    from granmc.flow.newton import DEFAULT_POLICY, newton
    from granmc.flow.discrete import CouetteSystem
    p = CouetteSystem(make_closure("lun", 0.95), gap=10.0, n=31, z0=-5.0, dU=4.0, Qb=0.0,
                       Qt=0.0, N=2.0)
    label, x0 = p.lumped_starts()[0]
    x1, _, _ = newton(p, x0)
    assert p.fields(x1)["nu"].mean() == pytest.approx(0.4268195, rel=1e-6)
    d = _Deflation(p)
    d.add(x1)
    xs, it = _deflated_newton(p, x0, d, DEFAULT_POLICY, 60)
    assert xs is not None and p.fields(xs)["nu"].mean() == pytest.approx(0.0224809, rel=1e-5)


def test_a_stalled_deflated_run_is_abandoned_and_a_converging_one_is_not():
    """The default search gives up a deflated run whose steps the line search keeps
    cutting (on a problem with one steady state: the gravity case, its only
    start); a run that converges is untouched (the start above, with stopping on);
    and the search still lists every state that "all" finds."""
    from granmc.flow.branches import STAGNATION_STEPS, _Deflation, _deflated_newton
    from granmc.flow.newton import DEFAULT_POLICY, newton
    from granmc.flow.discrete import CouetteSystem
    p = CouetteSystem(make_closure("lun", 0.95), gap=10.0, n=31, z0=-5.0, dU=4.0, Qb=0.0,
                       Qt=0.0, N=2.0)
    label, x0 = p.lumped_starts()[0]
    d = _Deflation(p)
    d.add(newton(p, x0)[0])
    xs, it = _deflated_newton(p, x0, d, DEFAULT_POLICY, 60, stop_stagnant=True)
    assert xs is not None and p.fields(xs)["nu"].mean() == pytest.approx(0.0224809, rel=1e-5)
    cf = ClosedFormClosure(0.9, 1.0)
    auto = solve_couette_gravity(cf, density="mean", rho_bar=0.8, branches="auto", select=0, **GRAV)
    full = solve_couette_gravity(cf, density="mean", rho_bar=0.8, branches="all", select=0, **GRAV)
    a, f = auto.branch_search, full.branch_search
    assert len(auto.branches) == len(full.branches) == 1
    assert a["deflated_runs"] == 1 and a["newton_iterations"] < 15      # the run stopped early
    assert f["deflated_runs"] > 1
    assert STAGNATION_STEPS <= a["newton_iterations"]


def test_the_default_searchs_line_search_stops_at_its_cap(monkeypatch):
    """A deflated run of the default search tries at most STAGNATION_MAX_HALVINGS + 1
    trial steps per Newton step (the closed gravity case with the full density: its
    only run ends on a step that the policy's 30 halvings would not have saved), and
    the search under "all" still tries the policy's full line search."""
    import granmc.flow.branches as br
    from granmc.flow.newton import DEFAULT_POLICY
    orig, steps = br._deflated_newton, {}

    def counted(prob, x0, defl, policy, max_iter, stop_stagnant=False):
        seq, r0 = [], prob.residual

        def residual(x, jac=False):
            seq.append("J" if jac else ".")
            return r0(x, jac=jac)
        prob.residual = residual
        try:
            return orig(prob, x0, defl, policy, max_iter, stop_stagnant)
        finally:
            del prob.residual
            steps.setdefault(stop_stagnant, []).append([len(k) for k in "".join(seq).split("J")[1:]])
    monkeypatch.setattr(br, "_deflated_newton", counted)
    cf = ClosedFormClosure(0.9, 1.0)
    auto = solve_couette_gravity(cf, density="full", branches="auto", select=0, **GRAV)
    assert len(auto.branches) == 1
    longest = max(max(run) for run in steps[True])
    assert longest == br.STAGNATION_MAX_HALVINGS + 1 < DEFAULT_POLICY.line_search_halvings
    solve_couette_gravity(cf, density="full", branches="all", select=0, **GRAV)
    assert max(max(run) for run in steps[False]) == DEFAULT_POLICY.line_search_halvings


def test_several_stable_returns_the_single_solves_state():
    """Volume control: both uniform roots of the table's first row are stable; the one
    returned is the single solve's (the dense root), as with branches='none'."""
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, L=10, U=2, Q=0, N=2, points=51, stability="volume")
    assert [b.stable for b in r.branches] == [True, True]
    today = solve_couette(cl, L=10, U=2, Q=0, N=2, points=51, branches="none")
    assert r.branches[0].returned and r.S_over_N == today.S_over_N
    w = [x for x in r.warnings if x.code == "multiple-steady-states"][0]
    assert w.where == {"stable": 2, "returned": 0} and "single solve" in w.message


def test_neutral_state_is_returned_with_a_warning_not_refused():
    """e -> 1 with no wall flux: the temperature level is free, the leading
    eigenvalue is zero to rounding.  The solver returns that state with a
    marginal-stability warning (it used to be refused as 'no stable state',
    found by the domain property test)."""
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_plates import solve_couette
    r = solve_couette(make_closure("closed", 0.9999999999999999, 0.0), L=10.0, U=1.0, Q=0.0, N=1.0,
                      points=5)
    codes = [w.code for w in r.warnings]
    assert "marginal-stability" in codes and "unstable-steady-state" not in codes
    b = r.branches[0]
    assert b.marginal and not b.stable and b.to_dict()["marginal"] is True


GRAVITY_CLI = dict(L=20.0, U=1.0, N=1.0, G=0.002, Q_bottom=0.001, Q_top=0.002, density="full")


@pytest.mark.rounding
@pytest.mark.parametrize("rel", [0.0, 1e-13, -1e-13, 3e-12, -2e-11, 1e-10])
def test_gravity_case_reports_the_same_states_under_rounding_perturbations(rel):
    """The case whose search outcome depended on the CPU: lun-mfix, g0
    lun-savage with nu_max 0.6, gravity with wall fluxes.  Its deflated run
    from the dilute lumped start may or may not reach a uniform state at
    nu ~ 3.6e-4 (mean free path 16 gap widths), depending on rounding.
    Inputs moved by 1e-13 .. 1e-10 (relative) change rounding as another CPU
    does; the states reported must not change: one state, the same S/N, no
    multiple-steady-states warning, and the dilute candidate, when the search
    reaches it, named as outside the continuum theory."""
    cl = make_closure("lun-mfix", 0.9, g0="lun-savage", nu_max=0.6, mfix_alpha=1.2)
    kw = dict(GRAVITY_CLI)
    for k in ("L", "N", "Q_bottom"):
        kw[k] = kw[k] * (1.0 + rel)
    r = solve_couette_gravity(cl, points=41, **kw)
    assert len(r.branches) == 1 and r.branches[0].stable
    assert r.S_over_N == pytest.approx(0.3075907969, abs=2e-9)
    assert "multiple-steady-states" not in [w.code for w in r.warnings]
    for why in r.branch_search["rejected"]:
        assert "outside the continuum theory" in why, why


def test_state_distance_and_same_state_rule():
    """Two solutions of one state (differing by rounding) are at ~1e-12 in the
    deflation norm, distinct states at O(0.1): SAME_STATE_DISTANCE is far from both."""
    from granmc.flow.branches import SAME_STATE_DISTANCE, _general_x, state_distance
    from granmc.flow.discrete import CouetteSystem
    cl = make_closure("lun", 0.95)
    found = find_steady_states(cl, L=10.0, U=2.0, Q=0.0, N=2.0, points=41)
    assert len(found) == 2
    prob = CouetteSystem(cl, gap=10.0, n=41, z0=-5.0, dU=4.0, Qb=0.0, Qt=0.0, N=2.0)
    xs = [_general_x(prob, b.result.T, b.result.nu, b.result.S) for b in found]
    assert state_distance(prob, xs[0], xs[0]) == 0.0
    assert state_distance(prob, xs[0] * (1.0 + 1e-12), xs[0]) < 1e-9 < SAME_STATE_DISTANCE
    assert state_distance(prob, xs[1], xs[0]) > 1e3 * SAME_STATE_DISTANCE


@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_search_far_on_the_dilute_side_warns_nothing():
    """The deflated search's trials reach s << 0 in nu = nu_max/(1 + exp(-s)): exp overflows
    to inf and nu is its limit 0; no numpy overflow warning reaches the user."""
    r = solve_couette_gravity(make_closure("lun", 0.9), density="mean", rho_bar=0.8,
                              branches="all", stability="reservoir", **GRAV)
    assert len(r.branches) == 2 and [b.stable for b in r.branches] == [True, False]
