"""Start-up, compilation reporting, progress and the default sampler.

* ``import granmc`` loads no numba, scipy, matplotlib or tqdm (a lazy package,
  PEP 562), yet every name of ``granmc.__all__`` is there and is the object of
  its module;
* the estimate path never imports ``scipy.stats`` (~1 s), ``scipy.sparse``,
  ``scipy.optimize`` or matplotlib: the two things it took from scipy.stats are
  replaced by scipy.special and scipy's own direction-number table, checked
  here against scipy.stats bit for bit;
* ``compile_seconds`` is reported apart from ``seconds`` and announced by the
  compile callback of :mod:`granmc._numba`;
* ``progress``; ``sampler="auto"`` is the default in Python as on the CLI.

Timings (the 0.3 s and 1.5x targets) are benchmarks, not tests:
``benchmarks/startup.py``, recorded in docs/performance.md.
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numba", "scipy", "matplotlib", "tqdm", "llvmlite")


def _modules_after(code: str) -> list[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys, json\n"
                          "print(json.dumps(sorted(sys.modules)))"], cwd=ROOT, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_import_granmc_loads_nothing_heavy():
    mods = _modules_after("import granmc")
    heavy = sorted({m.split(".")[0] for m in mods} & set(HEAVY))
    assert heavy == [], f"import granmc loaded {heavy}"
    assert [m for m in mods if m.startswith("granmc")] == ["granmc"]


def test_estimate_path_skips_heavy_scipy():
    mods = _modules_after("import granmc as g\n"
                          "g.estimate(g.FlowState(nu=0.3, e=0.8), samples=1 << 12)\n"
                          "g.estimate(g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.2], [0] * 3,"
                          " [0] * 3]), rtol=1e-3)")
    bad = [m for m in mods if m in ("scipy.stats", "scipy.sparse", "scipy.optimize", "matplotlib")]
    assert bad == []
    assert "granmc.integrals.qmc" in mods     # the second run was rqmc


# Every kernel family a cold process runs from the command line or the library,
# one call each; each prints its numbers as JSON (the cached load skips
# numba's target-context refresh, granmc._numba._fast_cache_load).
_FAMILIES = ("import granmc as g, json\n"
             "st = g.FlowState(nu=0.3, e=0.8, alpha=0.9, grad_u=[[0, 0, 0.2], [0] * 3, [0] * 3],"
             " grad_T=[0, 0, 0.1])\n"
             "out = {s: g.estimate(st, samples=1 << 14, sampler=s, seed=3).to_dict()"
             " for s in ('plain', 'importance', 'symmetric', 'tilted', 'linear-response')}\n"
             "out['exact'] = g.estimate(st, samples=1 << 14, sampler='plain', f2='exact',"
             " seed=3).to_dict()\n"
             "out['rqmc'] = g.estimate(st, rtol=1e-2, sampler='rqmc', seed=3).to_dict()\n"
             "for d in out.values():\n"
             "    d.pop('seconds'); d.pop('compile_seconds')\n"
             "import sys\n"
             "out['refreshed'] = 'numba.np.arraymath' in sys.modules\n"
             "print(json.dumps(out, sort_keys=True))\n")


def _fill_cache() -> None:
    """Put every kernel of :data:`_FAMILIES` in numba's disk cache, once, in this
    process: a kernel compiled here is written to the cache the children read (the
    same source files, the same NUMBA_CACHE_DIR), and one that this process already
    holds was written when it compiled.  The cache's content does not depend on
    GRANMC_NUMBA_FAST_LOAD (that flag changes only how a process loads it), so one
    fill serves both children; it used to be one more child per mode."""
    import contextlib
    import io
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("ignore")
        exec(_FAMILIES, {"__name__": "__fill__"})


def _families(fast: bool) -> dict:
    import os
    env = dict(os.environ, GRANMC_NUMBA_FAST_LOAD="1" if fast else "0")
    out = subprocess.run([sys.executable, "-c", _FAMILIES], cwd=ROOT, check=True, env=env,
                         capture_output=True, text=True)
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.slow
def test_fast_cache_load_skips_the_refresh_and_changes_no_number():
    _fill_cache()
    fast, slow = _families(True), _families(False)
    # the fast path really was taken (numba's refresh imports numba.np.arraymath,
    # and scipy.linalg with it), and the normal one really refreshes
    assert fast.pop("refreshed") is False
    assert slow.pop("refreshed") is True
    assert fast == slow                                  # every sampler, bit for bit


@pytest.mark.slow
def test_fast_loaded_process_still_compiles_new_code():
    # after a cached load that skipped the refresh, numba's compiler refreshes
    # the contexts itself: a new function using numpy's linear algebra and
    # math compiles and runs in the same process
    code = ("import granmc as g, numba, numpy as np, math\n"
            "g.estimate(g.FlowState(nu=0.3, e=0.8), samples=1 << 12)\n"
            "f = numba.njit(lambda a: np.linalg.det(a) + math.erf(0.5))\n"
            "print(f(np.eye(3) * 2.0))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True,
                         capture_output=True, text=True)
    assert abs(float(out.stdout.split()[-1]) - (8.0 + math.erf(0.5))) < 1e-12


def test_every_public_name_resolves():
    import importlib
    import granmc
    for name in granmc.__all__:
        obj = getattr(granmc, name)
        mod = importlib.import_module(granmc._LAZY[name], "granmc")
        assert obj is getattr(mod, name)
    assert set(granmc.__all__) <= set(dir(granmc))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        granmc.nope
    ns = {}
    exec("from granmc import *", ns)
    assert set(granmc.__all__) <= set(ns)


def test_normal_equivalent_z_is_scipy_stats():
    from scipy import stats
    from granmc.integrals.estimator import normal_equivalent_z
    t = np.concatenate([np.linspace(-40, 40, 8001), [np.inf, -np.inf, 0.0, 1e-300, -1e300]])
    ref = np.sign(t) * stats.norm.isf(stats.t.sf(np.abs(t), 15))
    ref = np.where(t == 0, 0.0, ref)
    got = normal_equivalent_z(t, 15)
    assert got.tobytes() == ref.tobytes()


@pytest.mark.parametrize("d", [1, 2, 5, 8, 10, 21])
def test_direction_numbers_are_scipys(d):
    from scipy.stats import qmc as sp_qmc
    from granmc.integrals.sobol import _joe_kuo
    np.testing.assert_array_equal(_joe_kuo(d), sp_qmc.Sobol(d, scramble=False)._sv.astype(np.int64))


def test_compile_listener_times_and_announces():
    import numba
    from granmc import _numba

    names = []
    cb = names.append
    prev = _numba.set_compile_callback(cb)
    try:
        c0 = _numba.compile_seconds()

        @numba.njit          # not cached: compiled here
        def _fresh(x):
            return 2 * x + 1

        assert _fresh(3) == 7
        c1 = _numba.compile_seconds()
        _fresh(4)            # compiled already: no event
        c2 = _numba.compile_seconds()
    finally:
        assert _numba.set_compile_callback(prev) is cb
    assert c1 > c0 and c2 == c1
    assert names == [_fresh.py_func.__qualname__]


def test_compile_notice_prints_once():
    import io
    from granmc import _numba
    out = io.StringIO()
    cb = _numba.print_compile_notice(out)
    cb("a")
    cb("b")
    assert out.getvalue() == _numba.COMPILE_NOTICE + "\n"
    assert _numba.COMPILE_NOTICE == "granmc: compiling kernels, first run only"


def test_estimate_reports_compilation_apart(monkeypatch):
    """seconds excludes what the listener timed as compilation inside the call."""
    import granmc as g
    from granmc.integrals import engine, estimator
    clock = iter([0.0, 0.0] + [7.5] * 100)   # 7.5 s of "compilation" during the run
    monkeypatch.setattr(estimator, "compile_seconds", lambda: next(clock))   # the call's clock
    monkeypatch.setattr(engine, "compile_seconds", lambda: next(clock))      # the sampling's
    st = g.FlowState(nu=0.3, e=0.8)
    r = g.estimate(st, samples=1 << 14, sampler="tilted")
    assert r.compile_seconds == 7.5
    assert r.seconds == 0.0                  # the real run took < 7.5 s: clipped at 0
    d = r.to_dict()
    assert d["compile_seconds"] == 7.5 and "compile" in r.table()
    monkeypatch.undo()
    r2 = g.estimate(st, samples=1 << 14, sampler="tilted")
    assert r2.compile_seconds == 0.0 and r2.seconds > 0
    assert json.loads(json.dumps(r2.to_dict()))["compile_seconds"] == 0.0


def test_progress_callable_and_quiet_bar(capsys):
    import granmc as g
    seen = []
    r = g.estimate(g.FlowState(nu=0.3, e=0.8), samples=20 * (1 << 15) + 3, sampler="tilted",
                   progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (r.samples, r.samples) and len(seen) >= 2
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
    # progress=True with stderr not a terminal (pytest captures it): nothing printed
    g.estimate(g.FlowState(nu=0.3, e=0.8), samples=1 << 16, sampler="tilted", progress=True)
    assert capsys.readouterr().err == ""


def test_progress_bar_on_a_terminal(monkeypatch):
    import io
    import granmc as g
    from granmc.integrals import engine

    class Tty(io.StringIO):
        def isatty(self):
            return True
    err = Tty()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.setattr(engine, "PROGRESS_DELAY", 0.0)
    g.estimate(g.FlowState(nu=0.3, e=0.8), samples=20 * (1 << 15), sampler="tilted",
               progress=True)
    assert "granmc estimate" in err.getvalue() and "sample" in err.getvalue()


def test_default_sampler_is_auto():
    import granmc as g
    from granmc.integrals.estimator import DEFAULT_SAMPLER
    from granmc.integrals.planning import choose_sampler
    assert DEFAULT_SAMPLER == "auto"
    st = g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = g.estimate(st, rtol=1e-3)
    assert r.sampler == choose_sampler("auto", rtol=1e-3).sampler == "rqmc"
    assert g.estimate(st, samples=1 << 14).sampler == "tilted"
    assert g.estimate(st, samples=1 << 14, f2="exact").sampler == "plain"


def test_tqdm_is_a_core_dependency():
    try:
        import tomllib
    except ModuleNotFoundError:      # pragma: no cover - Python 3.10
        import tomli as tomllib
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert any(d.replace(" ", "").startswith("tqdm") for d in deps)


_TEARDOWN = ("import atexit, sys\n"
             "import granmc.cli as c\n"
             "class Late:\n"
             "    def __del__(self):\n"
             "        print('teardown ran', flush=True)\n"
             "late = Late()                    # finalised in the interpreter's teardown\n"
             "atexit.register(lambda: print('atexit ran', flush=True))\n"
             "sys.argv = ['granmc'] + sys.argv[1:]\n"
             "c.console_main()\n")


@pytest.mark.parametrize("argv, fast, code", [
    (["list"], True, 0),
    (["estimate", "--nu", "3", "--e", "0.8"], True, 2),        # the status survives
    (["run", "no_such_scene.toml"], False, 2),                  # run and sweep exit normally
])
def test_console_main_skips_only_the_teardown(argv, fast, code):
    import os
    for env_fast in ("1", "0"):
        out = subprocess.run([sys.executable, "-c", _TEARDOWN, *argv], cwd=ROOT, text=True,
                             capture_output=True, env=dict(os.environ, GRANMC_FAST_EXIT=env_fast))
        assert out.returncode == code, out.stderr
        lines = out.stdout.splitlines()
        assert "atexit ran" in lines                            # atexit handlers always run
        skipped = fast and env_fast == "1"
        assert ("teardown ran" in lines) is not skipped, (argv, env_fast, out.stdout[-200:])
        if argv == ["list"]:
            assert "dem-couette" in out.stdout                  # stdout flushed before the exit


def test_the_script_and_module_use_console_main():
    text = (ROOT / "pyproject.toml").read_text()
    assert 'granmc = "granmc.cli:console_main"' in text
    assert "console_main()" in (ROOT / "granmc" / "__main__.py").read_text()
    import granmc.cli as c
    assert c.FAST_EXIT_COMMANDS == {"estimate", "couette", "coefficients", "list", "plot"}
