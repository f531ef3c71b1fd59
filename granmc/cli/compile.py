"""``granmc compile``: compile every numba kernel now, with a progress bar, so that no
later command stops to compile.

numba compiles a kernel on its first call and caches the machine code (``cache=True``,
:mod:`granmc._numba`); without this command the first estimate, the first rqmc run, the
first bumpy wall and the first DSMC each pay their part when they are first used.  Each
step below makes the smallest call that reaches its kernels; what it computes is thrown
away.  A step whose kernels are already cached takes a fraction of a second.
"""
from __future__ import annotations

import sys
import time

__all__ = ["register", "run", "STEPS"]


def _state(**kw):
    from ..theory.state import FlowState
    # every term of (38): shear and a temperature gradient (and, for (37), a density gradient)
    return FlowState(nu=0.3, e=0.9, alpha=1.0, grad_u=[[0, 0, 0.1], [0, 0, 0], [0, 0, 0]],
                     grad_T=[0, 0, 0.05], **kw)


def _samplers():
    from ..integrals.estimator import estimate
    for s in ("plain", "importance", "symmetric", "tilted", "linear-response"):
        estimate(_state(), sampler=s, samples=4096, seed=0)


def _rqmc():
    from ..integrals.estimator import estimate
    estimate(_state(), sampler="rqmc", samples=4096, seed=0)


def _exact_f2():
    from ..integrals.estimator import estimate
    estimate(_state(grad_nu=[0, 0, 0.01]), f2="exact", sampler="plain", samples=4096, seed=0)


def _any_f1():
    from ..integrals.any_f1 import Maxwellian, collision_integrals
    collision_integrals(Maxwellian(1.0), nu=0.3, e=0.9, samples=4096, seed=0)


def _walls():
    from ..flow.bumpy import BumpyWall, wall_table
    from ..integrals.wall import wall_mc
    import numpy as np
    from ..flow.closures import make_closure
    wall = BumpyWall(1.0, 1.0, 0.86, "square")
    wall_table(wall.geometry)
    wall_mc(wall.geometry, 0.5, 0.86, samples=4096, seed=0)
    cl = make_closure("lun", 0.9)
    wall.response(0.3, 1.0, 0.5, cl)                                  # the solver's scalar path
    wall.response(np.array([0.3]), np.array([1.0]), np.array([0.5]), cl)   # and its array path


def _dsmc():
    from ..dsmc import DsmcCase, run_dsmc
    run_dsmc(DsmcCase("cooling", nu=0.1, e=0.9, particles=64, collisions=16, replicas=1, seed=0))


def _dem_analysis():
    import numpy as np
    from ..dem.pairs import shell_sums
    x = np.random.default_rng(0).uniform(0.0, 4.0, (32, 3))
    shell_sums(x, 4.0 * np.eye(3))


#: (name, what it compiles, the call)
STEPS = (
    ("samplers", "the five Monte Carlo samplers of the estimator", _samplers),
    ("rqmc", "randomised quasi-Monte Carlo (scrambled Sobol')", _rqmc),
    ("exact-f2", "the untruncated pair distribution (37)", _exact_f2),
    ("any-f1", "collision integrals for any f1", _any_f1),
    ("walls", "bumpy-wall integrals and their table", _walls),
    ("dsmc", "the Enskog DSMC", _dsmc),
    ("dem-analysis", "pair statistics of DEM snapshots", _dem_analysis),
)


def register(sub) -> None:
    p = sub.add_parser("compile", help="compile every numba kernel now (once per machine)",
                       description="Compile and cache every numba kernel, with a progress bar, so "
                                   "that no later command stops to compile.")
    p.add_argument("--quiet", action="store_true", help="no progress bar, only the summary line")
    p.set_defaults(func=run)


def run(a) -> int:
    import warnings
    from .. import _numba
    from ..errors import GranmcWarning
    _numba.set_compile_callback(None)        # the bar says it; no "first run only" notice
    bar = None
    if not a.quiet:
        try:
            from tqdm import tqdm
            bar = tqdm(total=len(STEPS), unit="step", file=sys.stderr, leave=False,
                       bar_format="{desc:<40} {bar} {n_fmt}/{total_fmt} [{elapsed}]")
        except ImportError:                  # tqdm is an extra: print one line a step
            bar = None
    t0 = time.perf_counter()
    times = []
    for k, (name, what, call) in enumerate(STEPS):
        if bar is not None:
            bar.set_description_str(f"compiling {name}")
        elif not a.quiet:
            print(f"granmc: compiling {name} ({k + 1}/{len(STEPS)}): {what}", file=sys.stderr,
                  flush=True)
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GranmcWarning)   # tiny runs are flagged; they only compile
            call()
        times.append((name, time.perf_counter() - t))
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    total = time.perf_counter() - t0
    import numba
    where = numba.config.CACHE_DIR or "numba's default, __pycache__ beside granmc's modules"
    print(f"granmc: {len(STEPS)} kernel groups ready in {total:.1f} s "
          f"({', '.join(f'{n} {s:.1f} s' for n, s in times)}); cache: {where}")
    return 0
