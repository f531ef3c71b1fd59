"""Which Sobol' coordinate each variable of rqmc's spherical map reads
(``granmc.integrals.qmc.SPHERICAL_DIMS``).

Any assignment gives an unbiased RQMC estimate with honest error bars; only the
variance changes, because a scrambled Sobol' net is better distributed in its
first coordinates and their low-dimensional projections.  Two stages, on
disjoint seeds, so that the choice is not fitted to the seeds it is judged on:

1. ``--search``: every one of the 5! = 120 orders, simple shear, seeds
   1000..1005, 16 scramblings; score = geometric mean over the seeds of the
   largest relative SE over the non-zero outputs (what the rtol rule stops on)
   at 16 x 2^13 and 16 x 2^14 points.  Prints the best ten and the identity.
2. (default) validation: a few orders on seeds 2000..2015 and three states
   (simple shear, dilatation, a mixed velocity gradient), at 16 x 2^12..2^15
   points: the geometric-mean max relative SE and the fraction of seeds at or
   below 1e-3.

``order[j]`` is the Sobol' coordinate of variable j (speed u0, k polar u1, k
azimuth u2, polar u3 and azimuth u4 of h about k).  The points are scipy's
(``sobol.sobol_points``), permuted; the integrand is the kernel's own.
``--h-first`` evaluates the map as it was before, h first and k about h (the
columns "h first" in docs/performance.md), for comparison.

Usage: python benchmarks/rqmc_dimension_order.py [--search]
"""
from __future__ import annotations

import argparse
import itertools
import math

import numpy as np

import granmc as g
from granmc.integrals import qmc, sobol, special
from granmc.integrals.samplers import _symmetric_value
from granmc.results import NOUT
from granmc.theory.f2 import pair_model
from granmc._numba import jit

STATES = {
    "simple shear": g.FlowState.simple_shear(0.3, 0.8, 1.0, 1.0, G=0.2),
    "dilatation": g.FlowState(nu=0.3, e=0.8, grad_u=np.eye(3) * 0.1),
    "mixed grad u": g.FlowState(nu=0.3, e=0.8, grad_u=[[0.02, 0.01, 0.2], [0.0, -0.01, 0.03],
                                                       [0.05, 0.0, 0.0]]),
}
CANDIDATES = [(0, 1, 2, 3, 4), qmc.SPHERICAL_DIMS, (2, 3, 4, 1, 0), (0, 1, 3, 2, 4), (1, 3, 4, 2, 0)]


@jit
def _point_h_first(u, e, alpha, Lam, tau, x1, x2, h, k, c1p, c2p, v):
    """The spherical map as it was before k came first: h at (u1, u2), k about h
    (otherwise the kernel's _point_value_spherical, for comparison only)."""
    g = math.sqrt(2.0) * special._chi5_inv_fast(u[0])
    sh, ch = special._sincospi(u[1])
    sph, cph = special._sincospi(2.0 * u[2])
    st, ct = special._sincospi(0.5 * u[3])
    spk, cpk = special._sincospi(2.0 * u[4])
    a = st * cpk
    b = st * spk
    wt = (6.0 / (g * g)) * (0.5 * math.pi * sh) * (math.pi * ct * st)
    h[0] = sh * cph
    h[1] = sh * sph
    h[2] = ch
    k[0] = ct * h[0] + a * ch * cph - b * sph
    k[1] = ct * h[1] + a * ch * sph + b * cph
    k[2] = ct * h[2] - a * sh
    for i in range(3):
        x1[i] = 0.5 * g * h[i]
        x2[i] = -0.5 * g * h[i]
    _symmetric_value(x1, x2, k, e, alpha, Lam, tau, True, True, False, c1p, c2p, v)
    for i in range(NOUT):
        v[i] *= wt


@jit
def _values(pts, e, alpha, Lam, tau, h_first, out):
    x1 = np.empty(3); x2 = np.empty(3); h = np.empty(3); k = np.empty(3)
    c1p = np.empty(3); c2p = np.empty(3); v = np.empty(NOUT)
    for i in range(pts.shape[0]):
        if h_first:
            _point_h_first(pts[i], e, alpha, Lam, tau, x1, x2, h, k, c1p, c2p, v)
        else:
            qmc._point_value(pts[i], e, alpha, Lam, tau, True, True, False, 2, x1, x2, h, k, c1p,
                             c2p, v)
        out[i, :] = v


def max_rel_se(model, points, order, ms, h_first=False):
    """{m: largest relative SE over the non-zero outputs at 16 x 2^m points}."""
    ests = {m: [] for m in ms}
    for pts in points:
        p = np.ascontiguousarray(pts[:, list(order)])
        v = np.empty((p.shape[0], NOUT))
        _values(p, float(model.e), float(model.alpha), np.ascontiguousarray(model.Lam),
                np.ascontiguousarray(model.tau), h_first, v)
        for m in ms:
            ests[m].append(v[: 1 << m].mean(axis=0))
    out = {}
    for m in ms:
        e = np.array(ests[m])
        mu = e.mean(axis=0)
        se = e.std(axis=0, ddof=1) / np.sqrt(len(e))
        ok = np.abs(mu) > 1e-9
        out[m] = float(np.max(se[ok] / np.abs(mu[ok])))
    return out


def _gmean(x):
    return float(np.exp(np.mean(np.log(x))))


def search(h_first=False):
    model = pair_model(STATES["simple shear"])
    seeds = range(1000, 1006)
    pts = {s: [sobol.sobol_points(5, 14, s, r) for r in range(16)] for s in seeds}
    rows = []
    for order in itertools.permutations(range(5)):
        sc = [max_rel_se(model, pts[s], order, (13, 14), h_first) for s in seeds]
        rows.append((_gmean([x[13] for x in sc]), _gmean([x[14] for x in sc]), order))
    rows.sort()
    print(f"# search ({'h first' if h_first else 'k first'}): simple shear, seeds 1000-1005, "
          "geometric-mean max rel SE")
    print("| order | 16 x 2^13 | 16 x 2^14 |")
    print("|---|---|---|")
    for a, b, o in rows[:10]:
        print(f"| {o} | {a:.2e} | {b:.2e} |")
    rank = [i for i, r in enumerate(rows) if r[2] == (0, 1, 2, 3, 4)][0]
    a, b, _ = rows[rank]
    print(f"| identity (rank {rank + 1} of 120) | {a:.2e} | {b:.2e} |")


def validate(h_first=False):
    seeds = range(2000, 2016)
    ms = (12, 13, 14, 15)
    pts = {s: [sobol.sobol_points(5, 15, s, r) for r in range(16)] for s in seeds}
    print(f"# validation ({'h first' if h_first else 'k first'}): seeds 2000-2015; geometric-mean "
          "max rel SE (fraction of seeds <= 1e-3)")
    print("| state | order | " + " | ".join(f"16 x 2^{m}" for m in ms) + " |")
    print("|---|---|" + "---|" * len(ms))
    for name, st in STATES.items():
        model = pair_model(st)
        for order in CANDIDATES:
            sc = [max_rel_se(model, pts[s], order, ms, h_first) for s in seeds]
            cells = [f"{_gmean([x[m] for x in sc]):.2e} ({np.mean([x[m] <= 1e-3 for x in sc]):.2f})"
                     for m in ms]
            tag = " (granmc)" if tuple(order) == tuple(qmc.SPHERICAL_DIMS) else ""
            print(f"| {name} | {tuple(order)}{tag} | " + " | ".join(cells) + " |", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--search", action="store_true", help="run the 120-order search (~3 min)")
    ap.add_argument("--h-first", action="store_true", help="the map with h first, k about h")
    a = ap.parse_args()
    if a.search:
        search(a.h_first)
        print()
    validate(a.h_first)


if __name__ == "__main__":
    main()
