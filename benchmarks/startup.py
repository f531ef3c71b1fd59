"""Cold-process start-up times: medians of ``--repeats`` fresh
processes, all measured in one run on this machine, so the ratios hold even
when the machine is loaded.

Rows: ``python -c pass``; ``import numpy, numba``; a script that runs one
trivial function from numba's cache (the floor of any cached-numba process);
``import granmc``;
``import granmc.integrals.estimator``; a cached estimate of 10^5 samples from
the library (``g.estimate``); and the command line ``granmc estimate
--samples 100000`` (``python -m granmc``).  Run once beforehand so numba's
cache holds the kernels (the script does one warm-up run of each).

Usage: python benchmarks/startup.py [--repeats 7]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EST = ("import granmc as g; g.estimate(g.FlowState(nu=0.3, e=0.8, alpha=1.0, "
       "grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]]), samples=100000)")
FLOOR = Path(tempfile.mkdtemp(prefix="granmc_floor_")) / "floor.py"   # main() writes it
ROWS = [
    ("python -c pass", [sys.executable, "-c", "pass"]),
    ("import numpy, numba", [sys.executable, "-c", "import numpy, numba"]),
    ("numba: one trivial cached function", [sys.executable, str(FLOOR)]),
    ("import granmc", [sys.executable, "-c", "import granmc"]),
    ("import granmc.integrals.estimator", [sys.executable, "-c", "import granmc.integrals.estimator"]),
    ("g.estimate(samples=1e5), cached", [sys.executable, "-c", EST]),
    ("granmc estimate --samples 100000", [sys.executable, "-m", "granmc", "estimate", "--nu", "0.3",
                                          "--e", "0.8", "--shear", "0.2", "--samples", "100000"]),
]


# A user's Python writes bytecode (pip also compiles it at install), so the
# children may: with PYTHONDONTWRITEBYTECODE set, as in some sandboxes, granmc's
# own modules are compiled from source in every process (~0.1 s here).
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
ENV["PYTHONPATH"] = str(ROOT)


def wall(cmd) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, env=ENV, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args(argv)
    # the floor of any process that runs a kernel from numba's cache: numba's
    # typing context is built on the first cache load, and the interpreter's exit
    FLOOR.write_text("import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n\n\n"
                     "f(1)\n")
    for _, cmd in ROWS:
        wall(cmd)                                   # warm-up: caches, page cache
    times = {name: [] for name, _ in ROWS}
    for _ in range(a.repeats):                      # interleaved: drift hits every row alike
        for name, cmd in ROWS:
            times[name].append(wall(cmd))
    base = statistics.median(times["import numpy, numba"])
    print(f"{'command':<36} {'median s':>9} {'min s':>7} {'- numpy,numba':>14} {'/ numpy,numba':>14}")
    for name, _ in ROWS:
        m = statistics.median(times[name])
        print(f"{name:<36} {m:>9.3f} {min(times[name]):>7.3f} {m - base:>+14.3f} {m / base:>14.2f}")


if __name__ == "__main__":
    main()
