"""The DEM sweep behind docs/dem.md: the hard-sphere check and the alpha(nu, e) grid.

Runs the points one after another in ONE process (run it with ``nice``) and
appends each finished point as one CSV row (flush + fsync), so a killed run
resumes where it stopped: rerun the same command.

    nice -n 10 /work/venv/bin/python scripts/dem_alpha_sweep.py docs/dem_sweep.csv [SERIES_DIR]

With SERIES_DIR, each point's raw block series is also saved there (.npz).

Points, in this order:
1. hard-sphere check at e = 0.9, nu = 0.3 and 0.5: stiffness 2e4 and 1e5 (x5),
   N = 1000 and 2000 (strain 50);
2. the grid nu = 0.10, 0.15, ..., 0.55 for e = 0.9, 0.8, 0.7, 0.95 (N = 1000,
   strain 30), interleaved: hard-sphere nu = 0.3, grid e = 0.9, hard-sphere
   nu = 0.5, then the other e;
3. a third stiffness, 5e5 (strain 20), at nu = 0.5 and 0.3;
4. the e = 0.9 grid again at k_n = 1e5 (study "alpha-k1e5").
"""
from __future__ import annotations

import csv
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from granmc.dem import DemShear, run_dem_shear  # noqa: E402

FIELDS = ["study", "nu", "e", "particles", "strain", "stiffness", "seed", "T", "T_stderr",
          "S_over_N", "S_over_N_stderr", "P_xx", "P_yy", "P_zz", "P_zz_stderr", "P_xz", "P_xz_stderr",
          "P_xy", "P_yz", "P_kin_zz", "P_kin_xz", "pressure", "pressure_stderr", "overlap_max",
          "overlap_mean", "profile_slope", "profile_slope_stderr", "cut_strain", "n_eff", "steps",
          "seconds", "warnings"]
STRAIN_HS = 50.0      # the hard-sphere check needs the tighter SEs
STRAIN_GRID = 30.0
NUS = tuple(round(0.10 + 0.05 * i, 2) for i in range(10))


def hard_sphere(nu):
    yield "hard-sphere", DemShear(replicas=1, nu=nu, e=0.9, particles=1000, strain=STRAIN_HS, stiffness=2e4, seed=1)
    yield "hard-sphere", DemShear(replicas=1, nu=nu, e=0.9, particles=1000, strain=STRAIN_HS, stiffness=1e5, seed=2)
    yield "hard-sphere", DemShear(replicas=1, nu=nu, e=0.9, particles=2000, strain=STRAIN_HS, stiffness=2e4, seed=3)


def grid(e):
    for i, nu in enumerate(NUS):
        yield "alpha", DemShear(replicas=1, nu=nu, e=e, particles=1000, strain=STRAIN_GRID, stiffness=2e4, seed=10 + i)


def points():
    # interleaved so that a partial run still has a bit of each study
    yield from hard_sphere(0.3)
    yield from grid(0.9)
    yield from hard_sphere(0.5)
    for e in (0.8, 0.7, 0.95):
        yield from grid(e)
    # a third stiffness (x25), shorter: does the k_n^{-1/2} picture of the soft-sphere bias hold?
    for nu in (0.5, 0.3):
        yield "hard-sphere", DemShear(replicas=1, nu=nu, e=0.9, particles=1000, strain=20.0, stiffness=5e5, seed=4)
    # the e = 0.9 column again at k_n = 1e5: alpha with a 2.2x smaller soft-sphere bias
    for i, nu in enumerate(NUS):
        yield "alpha-k1e5", DemShear(replicas=1, nu=nu, e=0.9, particles=1000, strain=STRAIN_GRID, stiffness=1e5,
                                     seed=30 + i)


def key(study, c):
    return (study, f"{c.nu:g}", f"{c.e:g}", str(c.particles), f"{c.stiffness:g}", str(c.seed))


def save_series(series_dir, study, c, r):
    """The raw block series of one point as a compressed .npz (for re-analysis)."""
    import numpy as np
    os.makedirs(series_dir, exist_ok=True)
    name = "_".join(key(study, c)) + ".npz"
    tmp = os.path.join(series_dir, name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, **{k: np.asarray(v) for k, v in r.series.items()})
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, os.path.join(series_dir, name))


def main(path, series_dir=None):
    done = set()
    if os.path.exists(path):
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                done.add((r["study"], f"{float(r['nu']):g}", f"{float(r['e']):g}", r["particles"],
                          f"{float(r['stiffness']):g}", r["seed"]))
    new = not os.path.exists(path) or os.path.getsize(path) == 0
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        if new:
            w.writeheader()
        for study, c in points():
            if key(study, c) in done:
                continue
            r = run_dem_shear(c)
            if series_dir:
                save_series(series_dir, study, c, r)
            P, Pse = r.P, r.P_stderr
            row = dict(study=study, nu=c.nu, e=c.e, particles=c.particles, strain=c.strain,
                       stiffness=c.stiffness, seed=c.seed, T=r.T, T_stderr=r.T_stderr,
                       S_over_N=r.S_over_N, S_over_N_stderr=r.S_over_N_stderr, P_xx=P[0, 0],
                       P_yy=P[1, 1], P_zz=P[2, 2], P_zz_stderr=Pse[2, 2], P_xz=P[0, 2],
                       P_xz_stderr=Pse[0, 2], P_xy=P[0, 1], P_yz=P[1, 2], P_kin_zz=r.P_kinetic[2, 2],
                       P_kin_xz=r.P_kinetic[0, 2], pressure=r.pressure, pressure_stderr=r.pressure_stderr,
                       overlap_max=r.overlap_max, overlap_mean=r.overlap_mean,
                       profile_slope=r.profile_slope, profile_slope_stderr=r.profile_slope_stderr,
                       cut_strain=r.steady["cut_strain"], n_eff=r.steady["n_eff"], steps=r.run["steps"],
                       seconds=r.run["seconds"], warnings=" ".join(r.warning_codes))
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()})
            f.flush()
            os.fsync(f.fileno())
            print(f"{study} nu={c.nu:g} e={c.e:g} N={c.particles} k={c.stiffness:g}: T={r.T:.4g}"
                  f"+-{r.T_stderr:.2g} S/N={r.S_over_N:.4g}+-{r.S_over_N_stderr:.2g} "
                  f"{r.run['seconds']:.0f}s", flush=True)


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore")
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/dem_sweep.csv",
         sys.argv[2] if len(sys.argv) > 2 else None)
