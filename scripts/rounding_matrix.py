"""Run the test suite under other floating-point kernels of this machine.

A test that compares floating-point results with stored values, or asserts
the outcome of a search that rounding can steer, may pass on the machine it
was written on and fail on another CPU.  This script changes what rounds on
this machine, as another CPU would, and runs pytest once per variant:

* the BLAS kernel OpenBLAS picks (``OPENBLAS_CORETYPE``: ``Haswell`` and
  ``Sandybridge`` run on any AVX2 machine; ``SkylakeX`` is added only where
  the CPU has AVX-512, since it crashes without it) and its thread count
  (``OPENBLAS_NUM_THREADS`` 1 and 2: a threaded GEMV/GEMM splits its sums);
* numpy's CPU dispatch of its ufuncs, capped at the x86-64-v2 baseline
  (``NPY_DISABLE_CPU_FEATURES``; some transcendental loops round differently
  at each level).

Usage::

    python scripts/rounding_matrix.py                    # every variant, full suite
    python scripts/rounding_matrix.py --variants haswell-1,sandybridge-2 -- -m "not slow"
    python scripts/rounding_matrix.py -- tests/test_recorded_cases.py

Everything after ``--`` goes to pytest.  Prints one line per variant with
pytest's closing counts and exits non-zero if any variant failed.  Each run
is a fresh interpreter (the kernels are chosen when numpy loads).
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _has_avx512() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            return " avx512f" in f.read()
    except OSError:
        return False


def variants() -> dict[str, dict[str, str]]:
    """Name -> the environment variables it sets (an empty string unsets)."""
    v = {
        "default": {},
        "haswell-1": {"OPENBLAS_CORETYPE": "Haswell", "OPENBLAS_NUM_THREADS": "1"},
        "sandybridge-2": {"OPENBLAS_CORETYPE": "Sandybridge", "OPENBLAS_NUM_THREADS": "2"},
        "numpy-v2-2": {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4", "OPENBLAS_NUM_THREADS": "2"},
    }
    if _has_avx512():
        v["skylakex-1"] = {"OPENBLAS_CORETYPE": "SkylakeX", "OPENBLAS_NUM_THREADS": "1"}
    return v


def _env(changes: dict[str, str]) -> dict[str, str]:
    env = dict(os.environ)
    for k, val in changes.items():
        if val:
            env[k] = val
        else:
            env.pop(k, None)
    return env


def _usable(env) -> str:
    """'' if numpy and scipy load under ``env``, else the reason."""
    p = subprocess.run([sys.executable, "-c", "import numpy, scipy.linalg; "
                        "numpy.linalg.solve(numpy.eye(3), numpy.ones(3))"],
                       env=env, capture_output=True, text=True)
    return "" if p.returncode == 0 else (p.stderr.strip().splitlines() or ["exit %d" % p.returncode])[-1]


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    rest = []
    if "--" in argv:
        i = argv.index("--")
        argv, rest = argv[:i], argv[i + 1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    known = variants()
    ap.add_argument("--variants", default=",".join(known),
                    help=f"comma-separated, of {', '.join(known)} [all]")
    a = ap.parse_args(argv)
    names = [s for s in a.variants.split(",") if s]
    unknown = [s for s in names if s not in known]
    if unknown:
        ap.error(f"unknown variant(s) {', '.join(unknown)}; known: {', '.join(known)}")
    failed = 0
    for name in names:
        env = _env(known[name])
        why = _usable(env)
        if why:
            print(f"{name:15s} not run here: numpy/scipy do not load ({why})", flush=True)
            continue
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *rest],
                           cwd=ROOT, env=env, capture_output=True, text=True)
        tail = [ln for ln in p.stdout.splitlines() if re.search(r"\d+ (passed|failed|error)", ln)]
        summary = tail[-1].strip("= ") if tail else f"exit {p.returncode}, no summary"
        sets = " ".join(f"{k}={v or '(unset)'}" for k, v in known[name].items()) or "(as set)"
        print(f"{name:15s} {summary}   [{sets}; {time.perf_counter() - t0:.0f} s]", flush=True)
        if p.returncode != 0:
            failed += 1
            for ln in p.stdout.splitlines():
                if ln.startswith(("FAILED", "ERROR")):
                    print("    " + ln)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
