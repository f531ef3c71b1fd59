"""The time-dependent Couette solver (granmc.flow.transient): growth and decay
rates against the linear stability test's eigenvalues, the landing of an
unstable state on the state the branch search predicts, and the start-up of a
closed shear cell on the steady solver's state."""
import numpy as np
import pytest

from granmc.errors import ConvergenceError, InputError
from granmc.flow.closures import make_closure
from granmc.flow.couette_plates import solve_couette
from granmc.flow.couette_walls import solve_couette_walls
from granmc.flow.stability import linear_stability, system_of_result
from granmc.flow.transient import along_mode, integrate_couette, uniform_start
from granmc.flow.walls import JohnsonJacksonWall

BAND = dict(L=30, U=1, Q=0.0005, N=0.05, points=31)


def _amplitude(tr, X):
    sl = tr.system.blocks["T"]
    return np.max(np.abs(tr.X[:, sl] - X[sl]), axis=1)


def _rate(tr, X, t_from):
    a = _amplitude(tr, X)
    i = int(np.searchsorted(tr.t, t_from))
    return float(np.log(a[-1] / a[i]) / (tr.t[-1] - tr.t[i]))


@pytest.fixture(scope="module")
def band():
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, stability="reservoir", **BAND)
    sym = next(b for b in r.branches if b.symmetry == "symmetric" and b.nu_mean > 0.3)
    st = linear_stability(sym.result, cl, control="reservoir")
    return cl, r, sym, st


def test_a_steady_state_is_an_equilibrium(band):
    cl, r, sym, st = band
    sys_, X = st.vector["system"], st.vector["X"]
    assert np.max(np.abs(sys_.rhs(X))) < 1e-14
    tr = integrate_couette(sys_, X, 1e4)
    assert np.max(np.abs(tr.X[-1] - X) / sys_.scales(X)) < 1e-12


def test_growth_rate_of_the_unstable_mode_is_the_leading_eigenvalue(band):
    cl, r, sym, st = band
    s0 = st.leading_eigenvalue.real
    assert s0 > 0 and st.vector["system"].control == "reservoir"
    tr = integrate_couette(st.vector["system"], along_mode(st, 1e-6), 4e5, rtol=1e-9, atol=1e-12)
    assert _rate(tr, st.vector["X"], 1e5) == pytest.approx(s0, rel=0.01)


def test_decay_rate_of_a_stable_state_between_walls_under_volume_control():
    cl = make_closure("lun", 0.9)
    w = JohnsonJacksonWall(0.5, 0.9)
    r = solve_couette_walls(cl, L=20, U=1, bottom=w, top=w, nu_mean=0.3, points=41, branches="none")
    st = linear_stability(r, cl, control="volume", walls=(w, w))
    s0 = st.leading_eigenvalue
    assert s0.real < 0 and s0.imag == 0
    t_end = 8.0 / abs(s0.real)
    tr = integrate_couette(st.vector["system"], along_mode(st, 1e-5), t_end, rtol=1e-10, atol=1e-13)
    assert _rate(tr, st.vector["X"], 0.3 * t_end) == pytest.approx(s0.real, rel=0.01)


@pytest.mark.parametrize("sign", [1.0, pytest.param(-1.0, marks=pytest.mark.slow)])
def test_the_unstable_symmetric_state_ends_on_the_predicted_asymmetric_state(band, sign):
    """The antisymmetric perturbation of the symmetric state grows and the flow
    settles on a stable asymmetric state of the branch list (which one of the
    mirror pair: the perturbation's sign decides)."""
    cl, r, sym, st = band
    tr = integrate_couette(st.vector["system"], along_mode(st, sign * 1e-3), 1e7, rtol=1e-7, atol=1e-10,
                   steady_rate=1e-13, store=50)
    assert tr.steady
    f = tr.fields()
    asym = [b for b in r.branches if b.symmetry.startswith("asymmetric")]
    assert len(asym) == 2 and all(b.stable for b in asym)
    d = [np.max(np.abs(f["nu"] - b.result.nu)) for b in asym]
    assert min(d) < 1e-6 and max(d) > 0.1
    hit = asym[int(np.argmin(d))]
    assert np.max(np.abs(f["T"] / hit.result.T - 1)) < 1e-5
    assert np.max(np.abs(f["nu"] - sym.result.nu)) > 0.05


@pytest.mark.slow
def test_start_up_of_a_closed_cell_ends_on_the_steady_state():
    """A closed cell (volume control) between plates with wall fluxes, started
    uniform and at rest, ends on the steady solver's state of the same mass:
    the steady solver at the pressure the run ends at reproduces every profile."""
    cl = make_closure("lun", 0.9)
    r0 = solve_couette(cl, L=20, U=1, Q=0.001, N=0.5, points=21, branches="none")
    sys_, X = system_of_result(r0, cl, control="volume")
    w = np.full(21, 1.0)
    w[[0, -1]] = 0.5
    nu_mean = float(np.dot(w, r0.nu) / w.sum())
    tr = integrate_couette(sys_, uniform_start(sys_, nu_mean, float(np.mean(r0.T))), 1e6, rtol=1e-6,
                   atol=1e-9, steady_rate=1e-11, store=100)
    assert tr.steady
    f = tr.fields()
    assert float(np.dot(w, f["nu"]) / w.sum()) == pytest.approx(nu_mean, abs=1e-13)   # mass kept
    assert np.max(np.abs(cl.pressure(f["nu"], f["T"]) / r0.N - 1)) < 1e-7
    assert np.max(np.abs(f["nu"] - r0.nu)) < 1e-7 and np.max(np.abs(f["T"] / r0.T - 1)) < 1e-6


def test_refuses_bad_input_and_says_when_it_cannot_finish(band):
    cl, r, sym, st = band
    sys_, X = st.vector["system"], st.vector["X"]
    with pytest.raises(InputError, match="t_end"):
        integrate_couette(sys_, X, -1.0)
    with pytest.raises(InputError, match="rtol"):
        integrate_couette(sys_, X, 1.0, rtol=0.0)
    with pytest.raises(ConvergenceError) as ei:
        integrate_couette(sys_, along_mode(st, 1e-3), 1e7, max_steps=3)
    assert ei.value.reason == "max_steps"


def test_under_the_lid_the_band_case_lands_on_an_asymmetric_state_of_its_own_gap():
    """Under the loaded lid the mass is kept and the gap is free: the perturbed
    symmetric state ends on an asymmetric state at a gap of 29.917 (not 30), which
    the steady solver at that gap lists, to 1e-9 in nu."""
    cl = make_closure("lun", 0.95)
    r = solve_couette(cl, **BAND)
    sym = next(b for b in r.branches if b.symmetry == "symmetric" and b.nu_mean > 0.3)
    st = linear_stability(sym.result, cl)
    assert st.control == "lid" and st.leading_eigenvalue.real > 0
    tr = integrate_couette(st.vector["system"], along_mode(st, 1e-3), 1e7, rtol=1e-7, atol=1e-10,
                           steady_rate=1e-13, store=50)
    assert tr.steady
    Lf = tr.system.gap(tr.X[-1])
    assert Lf == pytest.approx(29.917, abs=2e-3)
    f = tr.fields()
    at = solve_couette(cl, **dict(BAND, L=Lf))
    d = [np.max(np.abs(b.result.nu - f["nu"])) for b in at.branches]
    hit = at.branches[int(np.argmin(d))]
    assert min(d) < 1e-8 and hit.symmetry.startswith("asymmetric") and hit.stable
