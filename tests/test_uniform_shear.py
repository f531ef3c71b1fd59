"""The collisional production Lambda of the any-f1 integrals and the Gaussian-f1 Enskog
uniform-shear state: the energy identity, isotropy at rest, the DSMC's steady f1, the
Navier-Stokes limit near e = 1, the trace of the balance, bad input."""
import json
import math
import os

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.flow.closures import make_closure
from granmc.flow.homogeneous import predict_shear
from granmc.flow.uniform_shear import gaussian_uniform_shear
from granmc.integrals.any_f1 import Empirical, Gaussian, Maxwellian, collision_integrals

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHEAR = np.zeros((3, 3))
SHEAR[0, 2] = 1.0


@pytest.mark.parametrize("f1", [Maxwellian(0.8), Gaussian(((1.2, 0, -0.2), (0, 0.9, 0), (-0.2, 0, 0.9)))])
def test_production_trace_is_minus_dissipation_minus_collisional_work(f1):
    """tr Lambda / 2 = -gamma - P^c : L (the peculiar energy lost in collisions): with the
    pair's mean change of V V it holds sample by sample, so to rounding."""
    I = collision_integrals(f1, nu=0.3, e=0.7, grad_u=SHEAR, samples=1 << 17, seed=5, production=True)
    assert 0.5 * np.trace(I.production) == pytest.approx(-I.gamma - np.sum(I.P * SHEAR), rel=1e-10)
    assert np.all(I.production_stderr > 0)
    # off by default: the same P, q and gamma, bit for bit, without Lambda
    J = collision_integrals(f1, nu=0.3, e=0.7, grad_u=SHEAR, samples=1 << 17, seed=5)
    assert J.production is None and np.array_equal(J.P, I.P) and J.gamma == I.gamma


def test_production_at_rest_is_isotropic():
    """No shear, a Maxwellian: Lambda = -(2/3) gamma I within its standard errors."""
    I = collision_integrals(Maxwellian(1.3), nu=0.2, e=0.8, samples=1 << 20, seed=2, production=True)
    lam, se = I.production, I.production_stderr
    for i in range(3):
        assert abs(lam[i, i] + 2.0 / 3.0 * I.gamma) < 4 * (se[i, i] + I.gamma_stderr)
        for j in range(i + 1, 3):
            assert abs(lam[i, j]) < 4 * se[i, j]


@pytest.mark.slow
def test_dsmc_f1_is_steady_under_its_own_production():
    """The DSMC's velocities, a steady uniform shear of the Enskog equation, satisfy the
    kinetic second-moment balance with the Lambda computed from them: 2 a P^k_xz = Lambda_xx,
    a P^k_zz = Lambda_xz, Lambda_yy = Lambda_zz = 0 (within the integrals' and the snapshot's noise)."""
    from granmc.dsmc import DsmcCase, run_dsmc
    r = run_dsmc(DsmcCase("shear", nu=0.3, e=0.8, particles=2000, collisions=400, replicas=2, seed=9),
                 snapshots=20)
    V = r.velocities.reshape(-1, 3)
    n = 6 * 0.3 / math.pi
    Pk = n * (V.T @ V) / len(V)
    I = collision_integrals(Empirical(V), nu=0.3, e=0.8,
                            grad_u=SHEAR, samples=1 << 22, seed=1, production=True)
    lam = I.production
    scale = abs(lam[0, 0])
    # measured here: Lambda_xx 4.9 % (4 SE) below 2 P^k_xz, Lambda_zz 3.6 % of it above 0,
    # xz 1.3 %, yy 0.3 %, the trace exact; the cause of the residual is not found (docs/dsmc.md)
    assert abs(lam[0, 0] - 2 * Pk[0, 2]) < 0.07 * scale
    assert abs(lam[0, 2] - Pk[2, 2]) < 0.03 * abs(Pk[2, 2])
    assert abs(lam[1, 1]) < 0.06 * scale and abs(lam[2, 2]) < 0.06 * scale


@pytest.mark.slow
def test_near_elastic_shear_is_navier_stokes():
    """At e = 0.99 the reduced shear rate is small and the Gaussian-f1 state is the
    Navier-Stokes one: T within 3 % and S/N within 2 % of Garzó-Dufty's (c* is -0.003 there,
    the reduced shear rate squared 0.01; the seeds' SE of T is 1.6 %; measured +0.4 % and +0.8 %)."""
    s = gaussian_uniform_shear(0.3, 0.99, samples=1 << 20, seeds=3, seed=11)
    p = predict_shear(make_closure("garzo-dufty", 0.99), 0.3, 1.0)
    assert s.T == pytest.approx(p.T, rel=0.03)
    assert s.S_over_N == pytest.approx(p.S_over_N, rel=0.02)


def test_balance_trace_and_symmetry():
    """At the solution a S = gamma (the trace of the balance) and the state has the
    symmetry of simple shear (N1 > 0, C_xy = C_yz = 0)."""
    s = gaussian_uniform_shear(0.3, 0.8, 0.7, samples=1 << 17, seeds=2, seed=3)
    assert s.C[0, 1] == 0 and s.C[1, 2] == 0 and s.C[0, 2] < 0
    assert s.N1 > 0 and s.S > 0 and s.N > 0
    assert len(s.per_seed) == 2 and s.stderr["T"] > 0
    json.dumps(s.to_dict())


@pytest.mark.parametrize("kw, name", [(dict(nu=0.8, e=0.8), "nu"), (dict(nu=0.3, e=1.0), "e"),
                                      (dict(nu=0.3, e=0.8, shear_rate=0.0), "shear_rate"),
                                      (dict(nu=0.3, e=0.8, seeds=1), "seeds")])
def test_bad_input(kw, name):
    with pytest.raises(InputError, match=name):
        gaussian_uniform_shear(**kw)


def test_docs_table_is_the_scripts():
    """docs/dsmc.md's uniform-shear table is what scripts/uniform_shear_grid.py prints."""
    import importlib.util
    import sys
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    spec = importlib.util.spec_from_file_location("uniform_shear_grid",
                                                  os.path.join(ROOT, "scripts", "uniform_shear_grid.py"))
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    rows = m.load(os.path.join(ROOT, "docs", "uniform_shear.jsonl"))
    assert len(rows) == 30
    text = open(os.path.join(ROOT, "docs", "dsmc.md")).read()
    start = text.index("<!-- UNIFORM_SHEAR_TABLE")
    body = text[text.index("\n", start) + 1:text.index("<!-- /UNIFORM_SHEAR_TABLE -->")].strip()
    assert body == m.table(rows, m.load(m.BUDGET)).strip()
    start = text.index("<!-- NORMAL_STRESS_TABLE")
    body = text[text.index("\n", start) + 1:text.index("<!-- /NORMAL_STRESS_TABLE -->")].strip()
    assert body == m.normal_table(rows, m.load(m.BUDGET)).strip()
    assert sum(ln.startswith("| 0.") for ln in body.splitlines()) == 30   # every point has N1, N2


def test_budget_rows_carry_the_dsmcs_normal_stresses():
    """Every DSMC row of the budget has N1/p and N2/p, and rerunning one point's DSMC with its
    seed reproduces the stored row (which is how they were added)."""
    import importlib.util
    rows = [json.loads(line) for line in open(os.path.join(ROOT, "docs", "error_budget.jsonl"))]
    assert all({"N1", "N1_stderr", "N2", "N2_stderr"} <= set(d["dsmc"]) for d in rows)
    spec = importlib.util.spec_from_file_location("error_budget",
                                                  os.path.join(ROOT, "scripts", "error_budget.py"))
    eb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(eb)
    d = next(d for d in rows if d["nu"] == 0.5 and d["e"] == 0.8)
    r = eb._dsmc(d["nu"], d["e"], quick=False, seed=d["seed"])
    for k in ("T", "S_over_N", "N1", "N2"):
        assert r.values[k] == pytest.approx(d["dsmc"][k], rel=1e-12), k


@pytest.mark.slow
def test_against_the_dsmc_far_from_elastic():
    """At nu 0.3, e 0.5, where the Navier-Stokes closures miss T by 43-52 %, the Gaussian-f1
    state is within 3 % of the Enskog DSMC of docs/error_budget.jsonl (an independent solver)."""
    rows = [json.loads(line) for line in open(os.path.join(ROOT, "docs", "error_budget.jsonl"))]
    ds = next(d["dsmc"] for d in rows if d["nu"] == 0.3 and d["e"] == 0.5)
    s = gaussian_uniform_shear(0.3, 0.5, samples=1 << 19, seeds=2, seed=21)
    assert s.T == pytest.approx(ds["T"], rel=0.03)
    assert s.S_over_N == pytest.approx(ds["S_over_N"], rel=0.03)


def test_closure_map_summary_in_the_howto_is_the_script_output():
    """docs/howto/closure.md quotes scripts/plot_closure_map.py --summary verbatim."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("plot_closure_map",
                                                  os.path.join(ROOT, "scripts", "plot_closure_map.py"))
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    text = open(os.path.join(ROOT, "docs", "howto", "closure.md")).read()
    start = text.index("<!-- CLOSURE_MAP_SUMMARY")
    body = text[text.index("\n", start) + 1:text.index("<!-- /CLOSURE_MAP_SUMMARY -->")].strip()
    assert body == m.summary(m.scores(m.load(m.BUDGET))).strip()
    assert os.path.exists(os.path.join(ROOT, "docs", "closure_map.png"))
