"""Symmetry-breaking steady states of plane Couette flow: branch switching along
unstable modes, the mirror symmetry, the order of a mirror pair, and the
no-stable-state outcome (granmc.flow.branches.switch_branches)."""
import numpy as np
import pytest

from granmc.errors import ConvergenceError
from granmc.flow import branches as br
from granmc.flow.closures import make_closure
from granmc.flow.couette_plates import find_steady_states, solve_couette
from granmc.flow.discrete import CouetteSystem
from granmc.flow.newton import NewtonPolicy, newton

#: the shear-banding case: a symmetric dense state unstable to an antisymmetric mode
BAND = dict(L=30, U=1, Q=0.0005, N=0.05)


def _x(gen, r):
    return br._general_x(gen, r.T, r.nu, r.S)


@pytest.mark.parametrize("points", [201, pytest.param(401, marks=pytest.mark.slow)])
def test_the_band_case_returns_a_stable_asymmetric_state(points):
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, points=points, **BAND)
    B = r.branches
    ret = [b for b in B if b.returned]
    assert len(ret) == 1 and ret[0].stable and ret[0].symmetry.startswith("asymmetric")
    # the band sits against one wall: the returned state is the one denser at the bottom
    assert r.nu[0] > r.nu[-1] + 0.1
    sym = [b for b in B if b.symmetry == "symmetric" and b.nu_mean > 0.3]
    assert len(sym) == 1 and not sym[0].stable
    assert "T, 1 node" in sym[0].leading_mode and sym[0].leading_eigenvalue.real > 0
    # the mirror partner is listed beside it, with the same stability
    k = int(ret[0].symmetry.rsplit("[", 1)[1].rstrip("]"))
    m = B[k]
    assert m.symmetry == f"asymmetric, mirror image of [{ret[0].index}]" and abs(k - ret[0].index) == 1
    assert np.allclose(m.result.nu, ret[0].result.nu[::-1], rtol=1e-8, atol=0)
    assert np.allclose(m.result.T, ret[0].result.T[::-1], rtol=1e-8, atol=0)
    assert m.S == pytest.approx(ret[0].S, rel=1e-10) and m.stable
    # one of the pair is found by following the mode, the other is its mirror image
    # (the mode followed the other way is that move's mirror: not searched again)
    how = sorted(b.found_by.split(" along")[0] for b in (m, ret[0]))
    assert how == ["branch switching", "mirror image of the state found by branch switching"]
    # two lumped starts and one move along the mode (5 runs, 93 Newton iterations, when the
    # mirror move was searched as well)
    assert r.branch_search["deflated_runs"] <= 3
    # (not exactly: the lid at the top and the fixed bottom are mirror images only
    # without the vertical inertia; measured 1.2e-6 apart)
    assert m.leading_eigenvalue.real == pytest.approx(ret[0].leading_eigenvalue.real, rel=1e-5)


def test_the_asymmetric_state_solves_the_problem_and_its_mirror():
    """Independent of the search: Newton from the returned state's mirror image
    converges on the mirror image itself (the problem is symmetric), not on
    the symmetric state; and the asymmetric state is no symmetric state's
    interpolation artefact: it is a solution on a finer grid too."""
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, **BAND)
    gen = CouetteSystem(cl, gap=30, n=201, z0=-15, dU=2, Qb=BAND["Q"], Qt=BAND["Q"], N=BAND["N"])
    x = _x(gen, r)
    assert gen.symmetric() and not br.is_symmetric_state(gen, x)
    pol = NewtonPolicy()
    xm, _, _ = newton(gen, gen.mirror(x), pol)
    assert br.state_distance(gen, xm, gen.mirror(x)) < 1e-8
    fine = gen.replace(n=801)
    xf, _, _ = newton(fine, fine.interpolate(gen, x), pol)
    ff = fine.fields(xf)
    assert ff["nu"][0] - ff["nu"][-1] == pytest.approx(r.nu[0] - r.nu[-1], rel=1e-3)


def test_mirror_and_symmetry_of_the_problems():
    cl = make_closure("lun", 0.95)
    p = CouetteSystem(cl, gap=30, n=11, z0=-15, dU=2, Qb=1e-3, Qt=1e-3, N=0.05)
    x = np.arange(p.nunk, dtype=float)
    xm = p.mirror(x)
    assert list(xm[:11]) == list(x[:11][::-1]) and list(xm[11:22]) == list(x[11:22][::-1])
    assert xm[-1] == x[-1] and np.array_equal(p.mirror(xm), x)
    assert not p.replace(Qt=2e-3).symmetric()
    assert not p.replace(gravity=1e-3, mode="mean", rho_bar=0.5).symmetric()


def test_mirror_of_a_wall_problem_swaps_and_negates_the_slips():
    from granmc.flow.wall_system import WallCouetteSystem
    from granmc.flow.walls import JohnsonJacksonWall
    cl = make_closure("lun", 0.9)
    w = JohnsonJacksonWall(0.5, 0.9)
    p = WallCouetteSystem(cl, gap=20, n=11, U=1, bottom=w, top=w, N=0.1)
    x = np.arange(p.nunk, dtype=float) + 1.0
    xm = p.mirror(x)
    assert xm[p.ncore] == -x[p.ncore + 1] and xm[p.ncore + 1] == -x[p.ncore]
    assert p.symmetric() and not p.with_walls(w, JohnsonJacksonWall(0.4, 0.9)).symmetric()


def test_no_stable_state_lists_what_was_searched():
    """At Q = 0.001 the symmetric dense state is unstable and the asymmetric
    states it loses stability to are refused (nu reaches 0.95, past packing):
    no stable state, said with the search and the refusals."""
    cl = make_closure("lun", 0.95)
    with pytest.raises(ConvergenceError) as ei:
        solve_couette(cl, L=30, U=1, Q=0.001, N=0.05, stability="reservoir")
    msg = str(ei.value)
    assert ei.value.reason == "no_stable_state"
    assert "steps along every symmetry-breaking unstable mode" in msg and "refused" in msg
    assert all(b["symmetry"] == "symmetric" for b in ei.value.details["branches"])
    B = find_steady_states(cl, L=30, U=1, Q=0.001, N=0.05, stability="reservoir")
    assert [b.stable for b in B] == [False, False]
    # under a loaded lid the dilute state is stable, and returned
    r = solve_couette(cl, L=30, U=1, Q=0.001, N=0.05)
    assert r.nu.max() < 0.03 and [b.stable for b in r.branches] == [False, True]


def test_without_search_no_switching():
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, branches="none", **BAND)
    assert r.branches is None or r.branches == [] or len(r.branches) <= 1
    assert abs(r.nu[0] - r.nu[-1]) < 1e-9      # the symmetric start stays symmetric


def test_a_verdict_near_the_pitchfork_is_settled_by_refinement():
    """Q = 3.176e-4 lies between the 31-point grid's threshold and the converged
    one: 31 points say unstable (+2.3e-8), 61 and 121 agree on stable; the
    verdict reported is the 61-point grid's, with the numbers."""
    cl = make_closure("lun", 0.95)
    B = find_steady_states(cl, L=30, U=1, Q=3.176e-4, N=0.05)
    b = B[0]
    assert b.symmetry == "symmetric" and b.stable and b.settled and b.stability_points == 61
    (n1, s1), (n2, s2), (n3, s3) = b.resolution
    assert (n1, n2, n3) == (31, 61, 121) and s1 > 0 > s2 and s3 < 0
    assert b.leading_eigenvalue.real == s2
    assert b.to_dict()["resolution"][0] == [31, s1]


def test_a_verdict_no_grid_pair_settles_is_marginal():
    from granmc.flow.stability import Stability

    def fake(points, s):
        return Stability(stable=s < 0, leading_eigenvalue=complex(s), leading_mode="T", eigenvalues=np.array([s]),
                         control="reservoir", points=points)
    flip = br.settle_verdict(fake(31, 1e-8), lambda n, near: fake(n, 1e-8 * (-1) ** round(np.log2((n - 1) / 30))))
    assert not flip.stable and flip.marginal and not flip.settled
    assert [n for n, _ in flip.resolution] == [31, 61, 121, 241, 481]
    ok = br.settle_verdict(fake(31, -1e-6), lambda n, near: fake(n, -1.1e-6))
    assert ok.stable and ok.settled and ok.points == 31 and len(ok.resolution) == 2
    # the same sign is not enough: a change larger than the value leaves it unsettled
    drift = br.settle_verdict(fake(31, -1e-6), lambda n, near: fake(n, -1e-9 if n == 61 else -1.1e-9))
    assert drift.points == 61 and drift.settled and len(drift.resolution) == 3
    # the refined state cannot be solved: the first verdict stands, unchecked but not overruled
    alone = br.settle_verdict(fake(31, -1e-6), lambda n, near: None)
    assert alone.stable and not alone.settled and alone.resolution == [(31, -1e-6)]


def test_a_verdict_from_a_refined_grid_has_every_eigenvalue():
    """The refined grids of the check follow the coarser grid's leading eigenvalues
    only; where the verdict is reported from one of them, every eigenvalue there
    is computed (``near=None``), and a coarse verdict the first refinement settles
    is never recomputed."""
    from granmc.flow.stability import Stability

    def fake(points, s, method):
        return Stability(stable=s < 0, leading_eigenvalue=complex(s), leading_mode="T", eigenvalues=np.array([s]),
                         control="reservoir", points=points, method=method)
    calls = []

    def at(n, near):
        calls.append((n, near is None))
        s = -1e-9 if n == 61 else -1.1e-9
        return fake(n, s, "dense" if near is None else "tracked (1 leading of the coarser grid)")
    drift = br.settle_verdict(fake(31, -1e-6, "dense"), at)
    assert drift.points == 61 and drift.method == "dense" and drift.settled
    assert calls == [(61, False), (121, False), (61, True)]
    calls.clear()
    ok = br.settle_verdict(fake(31, -1e-6, "dense"), lambda n, near: at(121, near) and fake(n, -1.1e-6, "tracked"))
    assert ok.points == 31 and ok.method == "dense" and len(calls) == 1


@pytest.mark.parametrize("control", ["volume", "lid"])
def test_near_the_pitchfork_the_mass_mode_alone_is_discarded(control):
    """Mass-conserving controls have one zero eigenvalue (the mass mode).  Near the
    pitchfork the antisymmetric mode's eigenvalue (-6.0e-9 here) is as close to 0;
    it was mixed with the mass mode by inverse iteration and discarded too, so the
    verdict came from a -1e-3 mode.  One mode is discarded, and the
    antisymmetric one leads, with one node."""
    cl = make_closure("lun", 0.95)
    b = find_steady_states(cl, L=30, U=1, Q=3.176e-4, N=0.05, stability=control)[0]
    assert b.leading_eigenvalue.real == pytest.approx(-5.97e-9, rel=0.02)
    assert b.leading_mode == "T, 1 node, real" and b.stable
