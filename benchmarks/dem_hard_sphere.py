"""Is the soft-sphere DEM a hard-sphere reference?  For each nu, run the base
case (N = 1000, k_n = 2e4), the same with k_n x 5 and with 2N
(granmc.dem.hard_sphere_check), and print T, S/N and P_zz with the z-score of
each difference.  These are the same cases and seeds as the "hard-sphere" rows
of scripts/dem_alpha_sweep.py (docs/dem.md).

    nice /work/venv/bin/python benchmarks/dem_hard_sphere.py [nu ...]
"""
import os
import sys
import warnings

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem import DemShear, hard_sphere_check  # noqa: E402

warnings.simplefilter("ignore")
nus = [float(a) for a in sys.argv[1:]] or [0.3, 0.5]
print("| nu | run | N | k_n | T | S/N | P_zz | overlap max / mean | seconds |")
print("|---|---|---|---|---|---|---|---|---|")
for nu in nus:
    out = hard_sphere_check(DemShear(replicas=1, nu=nu, e=0.9, particles=1000, strain=50, stiffness=2e4, seed=1))
    for name in ("base", "stiff", "large"):
        r = out[name]
        print(f"| {nu:g} | {name} | {r.case.particles} | {r.inputs['stiffness']:.0e} "
              f"| {r.T:.4f} ± {r.T_stderr:.4f} | {r.S_over_N:.4f} ± {r.S_over_N_stderr:.4f} "
              f"| {r.P[2, 2]:.3f} ± {r.P_stderr[2, 2]:.3f} | {r.overlap_max:.3f} / {r.overlap_mean:.4f} "
              f"| {r.run['seconds']:.0f} |")
    for blk in ("stiffness", "size"):
        print(f"| {nu:g} | z ({blk}) | | | {out[blk]['T']['z']:+.1f} | {out[blk]['S_over_N']['z']:+.1f} "
              f"| {out[blk]['pressure']['z']:+.1f} (pressure) | | |")
