import contextlib
import importlib
import math
import os

import pytest
from hypothesis import HealthCheck, Phase, settings

import granmc as g
from granmc.results import flatten

# Named cases used across the suite.  None of them was used to tune anything.
CASES = {
    "shear": dict(nu=0.3, e=0.8, alpha=1.0, T=1.0, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]]),
    "dilatation": dict(nu=0.45, e=0.6, alpha=0.5, T=2.5,
                       grad_u=[[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]),
    "grad_T": dict(nu=0.15, e=0.95, alpha=2.0, T=0.7, grad_T=[0.02, -0.05, 0.1]),
    "mixed": dict(nu=0.3, e=0.8, alpha=1.0, T=1.0,
                  grad_u=[[0.05, -0.04, 0.2], [0.07, -0.03, 0.01], [0.1, 0.02, 0.02]],
                  grad_T=[0.03, 0.0, 0.1]),
    "mixed_dense_cold": dict(nu=0.55, e=0.3, alpha=0.0, T=0.04,
                             grad_u=[[-0.01, 0.03, 0.0], [0.0, 0.02, -0.04], [0.05, 0.0, 0.01]],
                             grad_T=[0.0, 0.004, -0.002], sigma=1.0, m=1.0),
    "mixed_units": dict(nu=0.2, e=0.0, alpha=1.5, T=3.0e-4, sigma=2e-3, m=4e-6,
                        grad_u=[[0.0, 0.0, 1.5], [0.0, -2.0, 0.0], [3.0, 0.0, 1.0]],
                        grad_T=[0.0, 0.0, 0.02]),
}


#: pytest-xdist's ``-n auto`` (pyproject.toml's addopts) starts one worker per
#: core up to this many: each worker loads numba, scipy and matplotlib and runs
#: LAMMPS, so a many-core machine would spend memory, not time, beyond it
MAX_WORKERS = 8


def pytest_xdist_auto_num_workers(config):
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None         # the user's count: pytest-xdist's own hook reads it
    n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(MAX_WORKERS, n))


def state(name):
    return g.FlowState(**CASES[name])


def flat_closed(cf):
    """Any result with P, q, gamma -> the 10 outputs in OUTPUT_NAMES order."""
    return flatten(cf.P, cf.q, cf.gamma)


def linear_weight(xi1, xi2, k, model):
    """W of eq (38) for arrays of reduced velocities ``xi1``, ``xi2`` and contact
    directions ``k`` (shape (..., 3)) of a :class:`granmc.theory.f2.PairModel`:
    plain numpy, a third coding of the weight beside the numba kernel
    (``weight_38_kernel``) and the quadrature's (tests/test_f2.py, test_estimator.py)."""
    import numpy as np
    xi1, xi2, k = (np.asarray(a, dtype=float) for a in (xi1, xi2, k))
    Lk = np.einsum("ab,...b->...a", model.Lam, k)
    x12 = xi1 - xi2
    xb = 0.5 * (xi1 + xi2)
    return (1.0 - model.alpha / math.sqrt(math.pi) * np.sum(k * Lk, -1) - 0.5 * np.sum(x12 * Lk, -1)
            - 0.5 * np.sum(x12 * xb, -1) * (k @ model.tau))


@pytest.fixture(params=sorted(CASES))
def case_name(request):
    return request.param


def prop_settings(max_examples: int):
    """The one settings factory of the hypothesis property tests (tests/test_*_properties.py).

    ``derandomize=True`` and no example database: the same examples on every run,
    so CI is deterministic.  ``GRANMC_NO_SHRINK=1`` (used by scripts/mutation_pass.py)
    skips the shrink phase: a planted bug is still caught by the same example, only
    the report is not minimised.
    """
    kw = {}
    if os.environ.get("GRANMC_NO_SHRINK"):
        kw["phases"] = (Phase.explicit, Phase.reuse, Phase.generate)
    return settings(max_examples=max_examples, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much], **kw)


# ---------------------------------------------------------------- numba warm-up
def _warm_numba():
    """Compile (or load from numba's cache) every kernel family the suite uses,
    once, with tiny runs: the samplers of the estimator (each sampler, both f2
    models, every linear-response term), rqmc (both point paths), the RNG, the collision rule,
    the bumpy-wall integrals and table kernels.  Without it the
    compilation/cache load (~95 s uncached, several s cached) is charged to
    whichever test first touches a kernel."""
    import warnings

    import numpy as np

    from granmc.integrals import estimator, rng

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in ("mixed", "shear"):
            st = state(name)
            for sampler in estimator.SAMPLERS:
                n = 16 * 2 ** 6 if sampler == "rqmc" else 4096
                estimator.estimate(st, samples=n, seed=0, sampler=sampler, threads=1)
            estimator.estimate(st, samples=4096, seed=0, f2="exact", threads=1)
        from granmc.integrals import qmc              # the scipy-points path of the RQMC tests
        from granmc.theory.f2 import pair_model
        qmc.rqmc_integrals(pair_model(state("shear")), m=4, n_scramble=2, seed=0, in_kernel_points=False)
        rng.normal_array(1, 16)
        rng.uniform_array(1, 16)
        from granmc.theory.collision import collide_kernel
        collide_kernel(np.zeros(3), np.ones(3), np.array([0.0, 0.0, 1.0]), 0.9, np.zeros(3), np.zeros(3))
        from granmc.integrals.wall import WallGeometry, wall_mc
        wall_mc(WallGeometry(1.0, 1.0, "square"), 0.1, 0.9, samples=1 << 12)
        from granmc.flow.bumpy import BumpyWall
        BumpyWall(1.0, 1.0, 0.86).table(np.array([0.1]))


@pytest.fixture(scope="session", autouse=True)
def numba_warm_up(request):
    """Session-scoped: the kernels are compiled/loaded before the first test of
    a tier run.  A run of a few tests (fewer than 100 selected, e.g. one file or
    ``-k``) skips it: there it would cost ~10 s of cache loads for kernels the
    run may not use, and those tests load what they need themselves.  A warm-up
    that fails (a kernel moved, was renamed or changed its signature) fails
    every test of the run, naming this function: it is never skipped silently."""
    if len(request.session.items) >= 100:
        try:
            _warm_numba()
        except Exception as exc:
            raise RuntimeError("the numba warm-up (tests/conftest.py::_warm_numba) failed: a kernel it "
                               f"calls moved or changed; update the warm-up ({type(exc).__name__}: {exc})"
                               ) from exc
    yield


# ---------------------------------------------------------------- reused LAMMPS runs
_LAMMPS_RUNS: dict = {}


def _reused(real, name):
    import copy

    def run(**kw):
        if kw.get("progress") is not None:
            return real(**kw)
        key = name + repr(sorted(kw.items()))
        if key not in _LAMMPS_RUNS:
            _LAMMPS_RUNS[key] = real(**kw)
        return copy.deepcopy(_LAMMPS_RUNS[key])
    return run


@contextlib.contextmanager
def reusing_lammps_runs():
    """Within the block, a call of ``granmc.dem.shear.engine.run_lammps_shear`` or
    ``granmc.dem.cell.engine.run_lammps_couette`` with the same arguments as an
    earlier call in the session (inside such a block) returns a copy of that
    run's raw block series instead of running LAMMPS again.  The LAMMPS run is a
    pure function of its arguments (the seed included), so everything downstream
    (analysis, replica combination, the validity warnings, the closures'
    predictions, the CLI's rendering) still runs and is checked in full; only
    the identical integration is not repeated.  Used where several tests run the
    same case: the scene ``dem_shear.toml`` (``tests/test_scenes.py``,
    ``tests/test_scenes_dem.py``), the same ``DemShear`` block of docs/dem.md and
    docs/tutorial.md, and the shear cell of ``tests/test_dem_steadiness.py`` at
    strain 160, whose two replicas are the first two of ``dem_couette.toml``'s
    four (``SeedSequence.spawn``).  Not used by the tests that compare two runs
    (resume, workers, replicas, extensions), which must run both.  A run with a
    progress callback is always run."""
    patched = []
    for mod, name in (("granmc.dem.shear.engine", "run_lammps_shear"),
                      ("granmc.dem.cell.engine", "run_lammps_couette")):
        try:
            engine = importlib.import_module(mod)
        except ImportError:          # no lammps: the callers skip or fail on their own
            continue
        real = getattr(engine, name)
        setattr(engine, name, _reused(real, name))
        patched.append((engine, name, real))
    try:
        yield
    finally:
        for engine, name, real in patched:
            setattr(engine, name, real)


# ---------------------------------------------------------------- printed numbers
_NUMBER = None


def same_printout(a: str, b: str) -> list:
    """Where two printouts of a solver's result differ beyond rounding: ``[]``
    when they agree.  Text must match exactly; a printed float may differ by one
    unit in its last printed digit (a value that another CPU's linear algebra
    moves by 1e-14 relative flips that digit when it lies that close to a
    rounding boundary); integers exactly.  The Newton residual (rounding noise)
    is compared only as below 1e-10."""
    import re
    global _NUMBER
    if _NUMBER is None:
        _NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
    res = re.compile(r"residual ([0-9.e+-]+)")
    bad = []
    for t in (a, b):
        for m in res.finditer(t):
            if not float(m.group(1)) < 1e-10:
                bad.append(f"residual {m.group(1)}")
    a, b = res.sub("residual R", a), res.sub("residual R", b)
    if _NUMBER.sub("#", a) != _NUMBER.sub("#", b):
        return bad + ["the text differs"]
    for x, y in zip(_NUMBER.findall(a), _NUMBER.findall(b)):
        if x == y:
            continue
        if not any(c in x + y for c in ".eE"):
            bad.append(f"{x} != {y}")
            continue
        mant = x.split("e")[0].split("E")[0]
        digits = len(mant.split(".")[1]) if "." in mant else 0
        exp = int(x.lower().split("e")[1]) if "e" in x.lower() else 0
        if abs(float(x) - float(y)) > 1.000001 * 10.0 ** (exp - digits):
            bad.append(f"{x} != {y}")
    return bad
