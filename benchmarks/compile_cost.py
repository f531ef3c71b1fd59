"""First-run compilation of granmc's kernels.

Each configuration runs in a fresh process with an empty ``NUMBA_CACHE_DIR``,
so every kernel it touches is compiled.  Prints, per case and inlining mode:
the first call's ``compile_seconds`` and sampling ``seconds``, the wall time of
that first call, and the kernels with the largest *own* compile time (numba's
"numba:compile" events, nested: a kernel's own time excludes the callees it
compiled).  Then the run-time rate after warm-up (samples or points per second,
1 thread, median of 3), for the trade of ``jit(inline=True)``: compile once per
machine against the speed of every later run; and at 2 threads (the Python
thread driver against numba's prange, in an A/B across checkouts).

Cases: ``default`` = the README's command with the fixed default sample count
(tilted, 2^22 samples, shear + grad T); ``rqmc`` = ``rtol=1e-3`` (rqmc);
``plain``, ``exact`` = the other MC kernels (2^16 samples).

Usage: python benchmarks/compile_cost.py [--cases default,rqmc] [--inline keep,off]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r'''
import json, statistics, sys, time
inline_mode, case = sys.argv[1], sys.argv[2]
import granmc._numba as gn
if inline_mode == "off":
    _orig = gn.jit
    def jit(func=None, *, parallel=False, inline=False):
        return _orig(func, parallel=parallel, inline=False)
    gn.jit = jit
from numba.core import event
stack, own = [], {}
class L(event.Listener):
    def on_start(self, ev):
        stack.append([time.perf_counter(), 0.0])
    def on_end(self, ev):
        t0, child = stack.pop()
        d = time.perf_counter() - t0
        name = ev.data["dispatcher"].py_func.__qualname__
        own[name] = own.get(name, 0.0) + d - child
        if stack:
            stack[-1][1] += d
event.register("numba:compile", L())
t_imp = time.perf_counter()
import granmc as g
from granmc.integrals.estimator import estimate
st_full = g.FlowState(nu=0.3, e=0.8, alpha=1.0, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]],
                      grad_T=[0, 0, 0.1])
kw = {"default": dict(), "rqmc": dict(sampler="rqmc", rtol=1e-3), "plain": dict(sampler="plain", samples=1 << 16),
      "exact": dict(sampler="plain", f2="exact", samples=1 << 16)}[case]
st = st_full if case != "exact" else g.FlowState(nu=0.3, e=0.8, alpha=1.0,
                                                 grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]])
t0 = time.perf_counter()
e = estimate(st, **kw)
wall = time.perf_counter() - t0
# run-time rate after warm-up, 1 thread
import numba
numba.set_num_threads(1)
rkw = dict(kw)
if case == "default":
    rkw = dict(samples=1 << 21)
elif case == "rqmc":
    rkw = dict(sampler="rqmc", samples=16 << 16)
else:
    rkw["samples"] = 1 << 20 if case == "plain" else 1 << 19
rates = []
for _ in range(3):
    r = estimate(st, **rkw)
    rates.append(r.samples / r.seconds)
rates2 = []
numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
for _ in range(3):
    r = estimate(st, **rkw)
    rates2.append(r.samples / r.seconds)
top = sum(own.values())   # all own times = the outermost compilations' total
print(json.dumps(dict(compile=getattr(e, "compile_seconds", top), seconds=e.seconds, wall=wall, sampler=e.sampler,
                      rate=statistics.median(rates), rate2=statistics.median(rates2), own=sorted(own.items(), key=lambda x: -x[1]))))
'''


def run(inline: str, case: str, root: Path = ROOT) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(root))
        out = subprocess.run([sys.executable, "-c", CHILD, inline, case], env=env, cwd=root,
                             capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="default,rqmc,plain,exact")
    ap.add_argument("--inline", default="keep,off")
    ap.add_argument("--top", type=int, default=5)
    ap.add_argument("--root", action="append", default=None,
                    help="checkout(s) to measure (default: this one); give several for an A/B "
                         "in one run, e.g. --root /path/to/old --root .")
    a = ap.parse_args(argv)
    roots = [Path(r).resolve() for r in (a.root or [ROOT])]
    print(f"{'checkout':<10} {'case':<8} {'inline':<6} {'sampler':<8} {'compile s':>9} {'sample s':>9} "
          f"{'first call s':>12} {'rate /s (1 thr)':>16} {'(2 thr)':>9}  largest own compile times (s)")
    for case in a.cases.split(","):
        for inl in a.inline.split(","):
            for root in roots:
                r = run(inl, case, root)
                top = ", ".join(f"{n} {t:.2f}" for n, t in r["own"][:a.top])
                print(f"{root.name[:10]:<10} {case:<8} {inl:<6} {r['sampler']:<8} "
                      f"{r['compile']:>9.2f} {r['seconds']:>9.2f} {r['wall']:>12.2f} "
                      f"{r['rate']:>16.3g} {r['rate2']:>9.3g}  {top}", flush=True)


if __name__ == "__main__":
    main()
