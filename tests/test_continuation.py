"""Pseudo-arclength continuation (granmc.flow.continuation): a pitchfork, a fold
and a Hopf point located along a branch, each against an independent value."""
import numpy as np
import pytest

from granmc.errors import InputError
from granmc.flow.branches import uniform_roots
from granmc.flow.closures import make_closure
from granmc.flow.continuation import follow_couette
from granmc.flow.couette_plates import solve_couette

BAND = dict(L=30, U=1, N=0.05)


def _pitchfork(points):
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, Q=2.5e-4, **BAND)
    c = follow_couette(cl, Q=2.5e-4, parameter="Q", to=6e-4, start=r, points=points, **BAND)
    (b,) = c.bifurcations
    assert b.kind == "pitchfork" and b.lam_tol < 1e-4 * b.lam      # as far as the corrector goes
    return b.lam


@pytest.mark.slow
@pytest.mark.rounding
def test_the_band_case_has_a_supercritical_pitchfork_in_Q():
    """On the symmetric branch the antisymmetric mode crosses zero at Q_c; the
    value converges at second order in the grid (3.1701e-4, 3.1787e-4,
    3.1808e-4 on 31, 61, 121 points: Richardson 3.1815e-4), and the
    branch search agrees on either side: no asymmetric state below Q_c, a
    stable mirror pair above it."""
    q31, q61 = _pitchfork(31), _pitchfork(61)
    assert q31 == pytest.approx(3.1701e-4, rel=2e-4) and q61 == pytest.approx(3.1787e-4, rel=2e-4)
    cl = make_closure("lun", 0.95)
    below = solve_couette(cl, Q=0.98 * q61, points=61, **BAND).branches
    above = solve_couette(cl, Q=1.05 * q61, points=61, **BAND).branches
    assert not any(b.symmetry.startswith("asym") for b in below)
    assert sum(b.symmetry.startswith("asym") and b.stable for b in above) == 2


@pytest.mark.slow
def test_the_pitchfork_converges_at_second_order():
    q = [_pitchfork(n) for n in (31, 61, 121)]
    assert (q[1] - q[0]) / (q[2] - q[1]) == pytest.approx(4.0, rel=0.05)
    assert q[2] + (q[2] - q[1]) / 3 == pytest.approx(3.1815e-4, rel=1e-4)


def test_a_fold_of_the_uniform_branch_in_U():
    """The dense uniform branch (Lun, e 0.9, N 1, L 10) folds back onto the dilute
    one at u' = 2U/L = 0.777194, the value a bisection on the number of uniform
    roots (no continuation) gives."""
    cl = make_closure("lun", 0.9)
    c = follow_couette(cl, L=10, U=1, Q=0, N=1, parameter="U", to=5, points=21)
    (b,) = c.bifurcations
    lo, hi = 0.5, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if len(uniform_roots(cl, mid, 1.0)) >= 2 else (lo, mid)
    assert b.kind == "fold" and 2 * b.lam / 10 == pytest.approx(lo, rel=1e-6)
    lam = c.lam
    assert lam.max() == pytest.approx(b.lam, rel=1e-3) and lam[-1] < lam.max()   # it came back


def test_a_hopf_point_of_the_loaded_lid():
    """Under the lid the closed-form closure's state (e 0.95, L 10, U 1, Q 0.001)
    has an oscillatory mode (the layer's breathing, near its quarter-wave
    acoustic frequency) that turns unstable as N falls to 0.0502: a Hopf point,
    with the frequency of the crossing pair."""
    cl = make_closure("closed", 0.95)
    r = solve_couette(cl, L=10, U=1, Q=0.001, N=0.05, points=41, select=0)
    c = follow_couette(cl, L=10, U=1, Q=0.001, N=0.05, parameter="N", to=0.2, start=r, points=41)
    (b,) = c.bifurcations
    assert b.kind == "hopf" and b.lam == pytest.approx(0.050235, rel=1e-4)
    assert b.frequency == pytest.approx(0.1096, rel=1e-3) and abs(b.eigenvalue.real) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("N, grows", [(0.05, True), (0.0505, False)])
def test_the_time_dependent_solver_sees_the_hopf_point(N, grows):
    """Below the Hopf point the breathing oscillation grows, above it decays: the
    envelope of the temperature perturbation over its last period against its first."""
    from granmc.flow.stability import linear_stability
    from granmc.flow.transient import along_mode, integrate_couette
    cl = make_closure("closed", 0.95)
    rr = solve_couette(cl, L=10, U=1, Q=0.001, N=N, points=41, branches="none")
    st = linear_stability(rr, cl)
    s0 = st.leading_eigenvalue
    assert (s0.real > 0) == grows and abs(s0.imag) > 0.1
    tr = integrate_couette(st.vector["system"], along_mode(st, 1e-6), 4000, rtol=1e-7, atol=1e-10)
    sl = tr.system.blocks["T"]
    a = np.max(np.abs(tr.X[:, sl] - st.vector["X"][sl]), axis=1)
    period = 2 * np.pi / abs(s0.imag)
    first, last = a[tr.t < period].max(), a[tr.t > tr.t[-1] - period].max()
    assert (last > first) == grows


def test_refuses_bad_input():
    cl = make_closure("lun", 0.95)
    with pytest.raises(InputError, match="parameter"):
        follow_couette(cl, Q=5e-4, parameter="e", to=0.9, **BAND)
    with pytest.raises(InputError, match="to must be > 0"):
        follow_couette(cl, Q=5e-4, parameter="N", to=-1.0, **BAND)


def test_the_command_line_prints_the_critical_value(capsys):
    from granmc.cli import main
    rc = main(["couette", "--closure", "lun", "--e", "0.95", "--L", "30", "--U", "1", "--Q", "0.00025",
               "--N", "0.05", "--follow", "Q", "--to", "0.0006", "--follow-points", "31"])
    out = capsys.readouterr().out
    assert rc == 0 and "critical  pitchfork at Q = 0.0003170" in out
    assert main(["couette", "--closure", "lun", "--e", "0.95", "--L", "30", "--U", "1", "--Q", "0.00025",
                 "--N", "0.05", "--follow", "Q"]) == 2
    assert "to" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.rounding
def test_a_pitchfork_between_bumpy_walls_in_the_mean_solid_fraction():
    """A closed cell between bumpy walls (Lun, e 0.9, e_w 0.86, s = sigma_w = 1,
    L 20, U 1): the symmetric state loses its stability to the antisymmetric
    mode at nu_mean = 0.30899 (41 points); the branch search agrees on either
    side (no asymmetric state at 0.29, a stable mirror pair at 0.35)."""
    from granmc.flow.bumpy import BumpyWall
    from granmc.flow.continuation import follow_couette_walls
    from granmc.flow.couette_walls import solve_couette_walls
    cl = make_closure("lun", 0.9, g0="lun-savage")
    w = BumpyWall(1.0, 1.0, 0.86)
    kw = dict(L=20, U=1, bottom=w, top=w)
    c = follow_couette_walls(cl, nu_mean=0.3, parameter="nu_mean", to=0.5, points=41, **kw)
    (b,) = c.bifurcations
    assert b.kind == "pitchfork" and b.lam == pytest.approx(0.30899, abs=2e-5)
    below = solve_couette_walls(cl, nu_mean=0.29, points=41, branches="auto", **kw).branches
    above = solve_couette_walls(cl, nu_mean=0.35, points=41, branches="auto", **kw).branches
    assert not any(x.symmetry.startswith("asym") for x in below)
    assert sum(x.symmetry.startswith("asym") and x.stable for x in above) == 2
    with pytest.raises(InputError, match="only where it is given"):
        follow_couette_walls(cl, nu_mean=0.3, parameter="N", to=0.1, **kw)


def test_the_command_line_refuses_an_input_the_problem_has_not(capsys):
    from granmc.cli import main
    rc = main(["couette", "--e", "0.9", "--L", "20", "--U", "1", "--nu-mean", "0.3", "--closure", "lun",
               "--wall", "bumpy", "--wall-spacing", "1", "--wall-diameter", "1", "--e-wall", "0.86",
               "--follow", "Q", "--to", "0.001"])
    assert rc == 2 and "not an input of this problem" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.rounding
def test_the_dem_band_table_in_the_docs_is_the_scripts_output(tmp_path, monkeypatch):
    """docs/couette.md's DEM-against-continuum table is what scripts/dem_band.py
    prints from the stored run (docs/dem_band.json); the stored run has broken
    the symmetry in both replicas."""
    import json
    import pathlib
    import subprocess
    import sys
    root = pathlib.Path(__file__).resolve().parents[1]
    d = json.loads((root / "docs" / "dem_band.json").read_text())
    assert d["case"]["strain"] == 4000.0 and len(d["replicas"]) == 2
    work = tmp_path / "docs"
    work.mkdir()
    out = subprocess.run([sys.executable, str(root / "scripts" / "dem_band.py"),
                          str(root / "docs" / "dem_band.json")], cwd=tmp_path, capture_output=True,
                         text=True, check=True).stdout
    page = (root / "docs" / "couette.md").read_text(encoding="utf-8")
    rows = [ln for ln in out.splitlines() if ln.startswith(("DEM replica", "continuum ["))]
    assert len(rows) == 5 and all(ln in page for ln in rows)
    assert all(abs(float(ln.split()[3])) > 0.1 for ln in rows[:2])


@pytest.mark.slow
@pytest.mark.rounding
def test_a_fold_under_weak_gravity_tends_to_the_gravity_free_one():
    """Under gravity (full density, adiabatic plates, Lun e 0.9, N 1, L 10) the dense
    branch folds in U too; as G -> 0 the fold tends, linearly in G, to the
    gravity-free fold at a shear rate U/L = 0.777194 (the bisection on the number of
    uniform roots of the fold test above: no continuation in it)."""
    from granmc.flow.continuation import follow_couette_gravity
    cl = make_closure("lun", 0.9)
    kw = dict(L=10, U=1, N=1, Q_bottom=0, Q_top=0, density="full", parameter="U", to=12, points=21)
    folds = {}
    for G in (1e-4, 1e-3):
        c = follow_couette_gravity(cl, G=G, **kw)
        (b,) = c.bifurcations
        assert b.kind == "fold" and b.lam_tol < 1e-5
        folds[G] = b.lam
    lo, hi = 0.5, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if len(uniform_roots(cl, mid, 1.0)) >= 2 else (lo, mid)
    f0 = folds[1e-4] - (folds[1e-3] - folds[1e-4]) / 9          # linear extrapolation to G = 0
    assert f0 == pytest.approx(10 * lo, rel=2e-6)
    assert folds[1e-3] < folds[1e-4] < 10 * lo                 # gravity lowers it


def test_gravity_continuation_refuses_bad_input(capsys):
    from granmc.cli import main
    from granmc.flow.continuation import follow_couette_gravity
    cl = make_closure("lun", 0.9)
    kw = dict(L=10, U=1, N=1, G=1e-3, Q_bottom=0, Q_top=0, density="full")
    with pytest.raises(InputError, match="parameter"):
        follow_couette_gravity(cl, parameter="Q", to=1.0, **kw)
    with pytest.raises(InputError, match="to must be >= 0 for G"):
        follow_couette_gravity(cl, parameter="G", to=-1.0, **kw)
    base = ["couette", "--closure", "lun", "--e", "0.9", "--L", "10", "--U", "1", "--N", "1",
            "--gravity", "1e-3", "--Q-bottom", "0", "--Q-top", "0", "--density", "full"]
    assert main(base + ["--follow", "Q", "--to", "1"]) == 2
    assert "under gravity: gravity, N, U, L, Q_bottom, Q_top" in capsys.readouterr().err
    assert main(base + ["--follow", "gravity", "--to", "-1"]) == 2
    assert "must be >= 0 for gravity" in capsys.readouterr().err


def test_a_branch_followed_in_G_is_the_direct_solution_at_each_G():
    """Each point of the continuation in G is the solver's own steady state there (a
    direct solve on the same grid, from its default start)."""
    from granmc.flow.continuation import follow_couette_gravity
    from granmc.flow.couette_plates import solve_couette_gravity
    cl = make_closure("lun", 0.9)
    kw = dict(L=10, U=1, N=1, Q_bottom=-1e-3, Q_top=2e-3, density="full")
    c = follow_couette_gravity(cl, G=1e-4, parameter="G", to=3e-3, points=21, **kw)
    assert not c.bifurcations and c.lam.min() == pytest.approx(1e-4) and c.lam.max() >= 3e-3
    for p in (c.points[len(c.points) // 2], c.points[-2]):
        r = solve_couette_gravity(cl, G=p.lam, points=21, branches="none", propagate=False, **kw)
        assert p.summary["S_over_N"] == pytest.approx(r.S_over_N, rel=1e-7)
        assert p.summary["nu_bottom"] == pytest.approx(r.nu[0], rel=1e-7)


def test_a_branch_is_not_followed_past_the_states_the_solver_accepts():
    """Followed in Q toward 1e6, the closed-form closure's branch heats and packs
    its walls; the run stops at the first state the steady solver would refuse
    (on the continuation's grid), lists none of them, and locates no bifurcation
    beyond the last state listed (before, it ran on to nu = 0.996 and a pitchfork there)."""
    from granmc.flow.discrete import CouetteSystem
    from granmc.flow.newton import NewtonPolicy
    from granmc.flow.solution import state_refusal
    from granmc.theory.inputs import DENSEST_PACKING
    cl = make_closure("closed", 0.9)
    c = follow_couette(cl, L=10, U=1, Q=0.001, N=0.05, parameter="Q", to=1e6)
    assert "leaves the states the solver accepts" in c.stopped
    last = c.points[-1].lam
    assert 0.001 < last < 0.0046
    for p in c.points:
        prob = CouetteSystem(cl, gap=10.0, n=61, z0=-5.0, dU=2.0, Qb=p.lam, Qt=p.lam, N=0.05)
        assert state_refusal(prob, p.x, NewtonPolicy()) == ""
        assert max(p.summary["nu_bottom"], p.summary["nu_top"]) < DENSEST_PACKING
    assert all(b.lam <= last for b in c.bifurcations)
