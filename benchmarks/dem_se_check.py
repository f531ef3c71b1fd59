"""Are the DEM standard errors honest?  Run R independent replicas (seeds
0..R-1) of one case and compare the scatter of their means with the mean of
their reported SEs, for T, S/N and P_zz.  A ratio near 1 (within about
sqrt(1/(2(R-1))) relative) means the block/autocorrelation SEs are right.
The second table is the replica scatter of the mean over the last 4/4, 3/4,
1/2, 1/4 of each run: pure time noise grows like 1/sqrt(length); a scatter that
does not grow is a per-run offset no within-run SE can see (docs/dem.md).

    nice /work/venv/bin/python benchmarks/dem_se_check.py [R [N [STRAIN]]]
"""
import os
import sys
import warnings

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem import DemShear, run_dem_shear  # noqa: E402

warnings.simplefilter("ignore")
R = int(sys.argv[1]) if len(sys.argv) > 1 else 12
N = int(sys.argv[2]) if len(sys.argv) > 2 else 300
STRAIN = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
vals = {"T": [], "S_over_N": [], "P_zz": []}
ses = {k: [] for k in vals}
n_eff = []
series = []
for seed in range(R):
    r = run_dem_shear(DemShear(replicas=1, nu=0.3, e=0.9, particles=N, strain=STRAIN, seed=seed))
    for k, v, s in (("T", r.T, r.T_stderr), ("S_over_N", r.S_over_N, r.S_over_N_stderr),
                    ("P_zz", r.P[2, 2], r.P_stderr[2, 2])):
        vals[k].append(v)
        ses[k].append(s)
    n_eff.append(r.steady["n_eff"])
    P = r.series["P_kin"] + r.series["P_col"]
    series.append({"T": r.series["T"], "P_zz": P[:, 2], "S_over_N": -P[:, 4] / P[:, 2]})
print(f"case nu=0.3 e=0.9 N={N} strain={STRAIN:g}, {R} replicas, median n_eff {np.median(n_eff):.0f}")
print(f"expected relative scatter of the ratio: {1 / np.sqrt(2 * (R - 1)):.2f}")
print("| observable | mean | std of the R means | mean reported SE | ratio std/SE |")
print("|---|---|---|---|---|")
for k in vals:
    sd = np.std(vals[k], ddof=1)
    se = np.mean(ses[k])
    print(f"| {k} | {np.mean(vals[k]):.4f} | {sd:.4f} | {se:.4f} | {sd / se:.2f} |")

n = min(len(x["T"]) for x in series)
fr = (1.0, 0.75, 0.5, 0.25)
print("\n| observable | " + " | ".join(f"std of the means of the last {f:g} of the run" for f in fr) + " |")
print("|---|" + "---|" * len(fr))
for k in vals:
    cells = [np.std([x[k][n - int(f * n):n].mean() for x in series], ddof=1) for f in fr]
    print(f"| {k} | " + " | ".join(f"{c:.4g}" for c in cells) + " |")
