"""Tail calibration of the MC z-scores at one state (many seeds).

The README's sweep (``--nu 0.1:0.4:4 --e 0.7,0.9 --shear 0.03 --samples 1e5``)
has one point, nu = 0.1, e = 0.9, with z = -3.8 on P_xz (and +3.2 on gamma,
+2.5 on P_xx, one correlated fluctuation).  This counts |z| > k over ``seeds``
independent estimates of that state with the same sampler and sample count,
against the normal expectation, to tell a rare fluctuation from an SE that
is too small in the tails (heavy-tailed weights).

Usage: python benchmarks/z_tails.py [--seeds 2000] [--samples 100000] [--sampler tilted]
"""
from __future__ import annotations

import argparse
import math
import warnings

import numpy as np

import granmc as g


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2000)
    ap.add_argument("--samples", type=int, default=100000)
    ap.add_argument("--sampler", default="tilted")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore", g.GranmcWarning)       # 'dilute' at nu = 0.1
    st = g.FlowState(nu=0.1, e=0.9, alpha=1.0, grad_u=[[0, 0, 0.03], [0, 0, 0], [0, 0, 0]])
    names = ("P_xx", "P_xz", "gamma")
    Z = np.array([[r.z["P"][0, 0], r.z["P"][0, 2], r.z["gamma"]]
                  for r in (g.estimate(st, samples=a.samples, seed=s, sampler=a.sampler)
                            for s in range(a.seeds))])
    print(f"nu=0.1 e=0.9 shear=0.03, {a.sampler}, {a.samples} samples, {a.seeds} seeds")
    print(f"{'':>10}" + "".join(f"{n:>10}" for n in names) + f"{'normal':>10}")
    for k in (2.0, 3.0, 3.5):
        exp = a.seeds * math.erfc(k / math.sqrt(2.0))
        print(f"{'|z|>%g' % k:>10}" + "".join(f"{c:>10d}" for c in (np.abs(Z) > k).sum(0))
              + f"{exp:>10.1f}")
    print(f"{'std':>10}" + "".join(f"{v:>10.3f}" for v in Z.std(0, ddof=1)) + f"{1.0:>10.3f}")


if __name__ == "__main__":
    main()
