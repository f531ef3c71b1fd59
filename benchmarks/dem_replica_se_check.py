"""Are the between-replica DEM standard errors honest?  K independent results
(case seeds 0..K-1), each of R replicas (``DemShear(replicas=R)``), of
nu = 0.3, e = 0.9.  For T, P_zz, pressure and S/N compare the scatter of the K
reported means with the reported SE, sqrt(mean SE^2) (the SE^2 are unbiased for
the variance of a mean; the mean of SE is not, c4 = 0.92 at R = 4).

If the SEs are honest, ratio^2 = std^2 / mean(SE^2) ~ F(K - 1, K (R - 1)); the
table gives the 90 % interval of the ratio under that hypothesis.  The last
column is the same ratio with the within-run SEs (``within_run_stderr``).

    nice /work/venv/bin/python benchmarks/dem_replica_se_check.py [K [R [N [STRAIN]]]]
"""
import os
import sys
import time
import warnings

import numpy as np
from scipy import stats

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem import DemShear, run_dem_shear  # noqa: E402

warnings.simplefilter("ignore")
K = int(sys.argv[1]) if len(sys.argv) > 1 else 8
R = int(sys.argv[2]) if len(sys.argv) > 2 else 4
N = int(sys.argv[3]) if len(sys.argv) > 3 else 300
STRAIN = float(sys.argv[4]) if len(sys.argv) > 4 else 20.0
OBS = ("T", "P_zz", "pressure", "S_over_N")
vals, ses, wses = ({k: [] for k in OBS} for _ in range(3))
t0 = time.perf_counter()
for seed in range(K):
    r = run_dem_shear(DemShear(nu=0.3, e=0.9, particles=N, strain=STRAIN, seed=seed, replicas=R))
    w = r.within_run_stderr
    for k, v, s, ws in (("T", r.T, r.T_stderr, w["T"]), ("P_zz", r.P[2, 2], r.P_stderr[2, 2], w["P"][2][2]),
                        ("pressure", r.pressure, r.pressure_stderr, w["pressure"]),
                        ("S_over_N", r.S_over_N, r.S_over_N_stderr, w["S_over_N"])):
        vals[k].append(v)
        ses[k].append(s)
        wses[k].append(ws)
lo, hi = (np.sqrt(stats.f.ppf(q, K - 1, K * (R - 1))) for q in (0.05, 0.95))
print(f"case nu=0.3 e=0.9 N={N} strain={STRAIN:g}: {K} results x {R} replicas, "
      f"{time.perf_counter() - t0:.0f} s")
print(f"honest SEs: ratio in [{lo:.2f}, {hi:.2f}] with 90 % probability (F({K - 1}, {K * (R - 1)}))")
print("| observable | mean | std of the K means | rms reported SE | ratio | ratio, within-run SE |")
print("|---|---|---|---|---|---|")
for k in OBS:
    sd = np.std(vals[k], ddof=1)
    se = np.sqrt(np.mean(np.square(ses[k])))
    wse = np.sqrt(np.mean(np.square(wses[k])))
    print(f"| {k} | {np.mean(vals[k]):.4f} | {sd:.4f} | {se:.4f} | {sd / se:.2f} | {sd / wse:.2f} |")
