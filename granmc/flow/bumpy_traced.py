"""The traced-flight table of a bumpy wall: the wall integrals with shadowing
and every collision (:mod:`granmc.integrals.wall_traced`) as smooth functions
of the reduced slip, for :class:`granmc.flow.bumpy.BumpyWall` with
``integrals="traced"``.

Unlike the one-collision integrals, the traced ones depend on e_w other than
through the factors (1 + e_w) and (1 - e_w^2) (a particle's second collision
depends on its first), so there is one table per (geometry, e_w).  They are
Monte Carlo estimates, so the table is a weighted least-squares fit, not an
interpolation:

* inner, |s_hat| <= ``S_TRACED``: tau_x = s sum c_k T_k(y), dissipation and
  tau_z = sum d_k T_k(y), y = 2 (s/S)^2 - 1 (tau_x odd, the others even, by
  the lattices' mirror symmetry);
* outer, |s_hat| > S: tau_x = sign(s) g_x(u), dissipation = |s| g_D(u),
  tau_z = |s|^{1/2} g_z(u), Chebyshev in t = 2u - 1, u = S/|s|.  The powers
  are the measured large-slip behaviour of the traced flights (local
  exponents between s_hat = 4096 and 16384: 0.009, 1.002 and 0.501; every
  flight then grazes the tops of the caps once), so g_x, g_D, g_z tend to
  finite limits as u -> 0.  The fit's nodes reach u = 1/(2 OUTER_POINTS)^2
  scale (s_hat ~ 1e4); beyond, the fit is extrapolated to u = 0.

Each fit is at Chebyshev nodes of its variable with ``TABLE_SAMPLES`` flights
per node from independent streams, and its degree grows until the residuals
pass a chi-square test (p >= ``FIT_P``): the fit then describes the data to
their noise.  ``max_rel_se`` is the largest standard error of the fitted
values relative to the value (propagated through the fit), the number the
wall's ``stderr`` carries.

A table costs about 6 s to build, so it is also kept on disk, beside numba's
cache (``NUMBA_CACHE_DIR``, else this package's ``__pycache__``), under a key
that hashes the two modules' source, the geometry, e_w, the sample count and
the seed: a changed kernel or fit rebuilds it.  An unwritable folder only
means no disk cache.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
import zipfile
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial import chebyshev as _cheb
from scipy.stats import chi2

from .._numba import jit
from ..errors import ConvergenceError
from ..integrals.wall import WallGeometry
from ..integrals.wall_traced import wall_traced_mc
from .bumpy import _clenshaw

__all__ = ["TracedTable", "traced_table", "S_TRACED", "TABLE_SAMPLES", "FIT_P"]

S_TRACED = 16.0          # |s_hat| of the inner fit
INNER_POINTS = 48        # Monte Carlo nodes of the inner fit ...
OUTER_POINTS = 24        # ... and of the outer one
TABLE_SAMPLES = 2 ** 17  # flights per node
FIT_P = 0.01             # the degree grows until the chi-square test's p-value reaches this
MAX_TERMS = 24
TABLE_SEED = 20261224    # the table's one seed (node k draws from seed + k)


@jit
def _traced_kernel(ci, di, zi, co, do, zo, S, s):
    """(tau_x, dtau_x/ds, dissipation, d/ds, tau_z, d/ds) at s from the fits."""
    a = abs(s)
    if a <= S:
        x = s / S
        y = 2.0 * x * x - 1.0
        q = 4.0 * x / S                      # dy/ds
        h, dh = _clenshaw(ci, y)
        D, dD = _clenshaw(di, y)
        Z, dZ = _clenshaw(zi, y)
        return s * h, h + s * dh * q, D, dD * q, Z, dZ * q
    sg = 1.0 if s > 0 else -1.0
    u = S / a
    t = 2.0 * u - 1.0
    gx, dgx = _clenshaw(co, t)
    gD, dgD = _clenshaw(do, t)
    gz, dgz = _clenshaw(zo, t)
    dgx *= 2.0                               # d/du
    dgD *= 2.0
    dgz *= 2.0
    # du/ds = -sg u / a
    r = math.sqrt(a)
    return (sg * gx, -dgx * u / a, a * gD, sg * (gD - u * dgD),
            r * gz, sg * (0.5 * gz / r - r * dgz * u / a))


@jit
def _traced_array(ci, di, zi, co, do, zo, S, s, out):
    for i in range(s.size):
        (out[0, i], out[1, i], out[2, i], out[3, i], out[4, i],
         out[5, i]) = _traced_kernel(ci, di, zi, co, do, zo, S, s[i])


@dataclass(frozen=True)
class TracedTable:
    """Least-squares Chebyshev fits of the traced wall integrals of one
    (geometry, e_w) (module docstring); ``fits`` records, per fitted function,
    the number of terms, chi^2/dof and p-value; ``seconds`` the build time."""

    geometry: WallGeometry
    e_w: float
    s_max: float
    ci: np.ndarray
    di: np.ndarray
    zi: np.ndarray
    co: np.ndarray
    do: np.ndarray
    zo: np.ndarray
    max_rel_se: float
    fits: dict
    seconds: float

    def __call__(self, s):
        """(tau_x, dtau_x/ds, dissipation, d/ds, tau_z, dtau_z/ds) at s (per n T,
        n T^{3/2}, n T), scalar or array."""
        s = np.asarray(s, dtype=float)
        if s.ndim == 0:
            return _traced_kernel(self.ci, self.di, self.zi, self.co, self.do, self.zo,
                                  self.s_max, float(s))
        out = np.empty((6, s.size))
        _traced_array(self.ci, self.di, self.zi, self.co, self.do, self.zo, self.s_max,
                      np.ascontiguousarray(s, dtype=float).ravel(), out)
        return tuple(o.reshape(s.shape) for o in out)


def _nodes(n):
    return np.cos(np.pi * (np.arange(n) + 0.5) / n)


def _fit(x, basis_scale, v, se, name):
    """Weighted least squares of v = basis_scale * sum c_k T_k(x); the number of
    terms grows until the chi-square p-value reaches FIT_P."""
    w = 1.0 / se
    for m in range(4, MAX_TERMS + 1, 2):
        A = _cheb.chebvander(x, m - 1) * basis_scale[:, None]
        c, *_ = np.linalg.lstsq(A * w[:, None], v * w, rcond=None)
        res = (A @ c - v) * w
        dof = len(v) - m
        p = float(chi2.sf(float(res @ res), dof))
        if p >= FIT_P:
            cov = np.linalg.inv((A * w[:, None]).T @ (A * w[:, None]))
            fse = np.sqrt(np.einsum("ij,jk,ik->i", A, cov, A))
            rel = float(np.max(fse / np.maximum(np.abs(A @ c), 1e-300)))
            return c, dict(terms=m, chi2_dof=float(res @ res) / dof, p=p, max_rel_se=rel)
    raise ConvergenceError(f"traced wall table: no fit of {name} with up to {MAX_TERMS} terms "
                           f"passes the chi-square test (p {p:.2g} < {FIT_P})", reason="fit")


_ARRAYS = ("ci", "di", "zi", "co", "do", "zo")


def _cache_path(geom, e_w, samples, seed) -> str:
    from ..integrals import wall_traced
    h = hashlib.sha256()
    for mod in (wall_traced.__file__, __file__):
        with open(mod, "rb") as f:
            h.update(f.read())
    h.update(repr((geom.sigma_w, geom.spacing, geom.lattice, float(e_w), int(samples), int(seed),
                   np.__version__)).encode())
    root = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(os.path.dirname(__file__), "__pycache__")
    return os.path.join(root, f"granmc_traced_table_{h.hexdigest()[:20]}.npz")


def _load(path, geom, e_w):
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            return TracedTable(geometry=geom, e_w=float(e_w), s_max=meta["s_max"],
                               max_rel_se=meta["max_rel_se"], fits=meta["fits"], seconds=0.0,
                               **{k: np.array(z[k]) for k in _ARRAYS})
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def _save(path, tab) -> None:
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        tmp = f"{path}.{os.getpid()}.tmp.npz"
        meta = json.dumps(dict(s_max=tab.s_max, max_rel_se=tab.max_rel_se, fits=tab.fits))
        np.savez(tmp, meta=np.array(meta), **{k: getattr(tab, k) for k in _ARRAYS})
        os.replace(tmp, path)            # atomic: a reader sees the whole table or none
    except OSError:
        pass


@lru_cache(maxsize=32)
def traced_table(geom: WallGeometry, e_w: float, samples: int = TABLE_SAMPLES,
                 seed: int = TABLE_SEED) -> TracedTable:
    """The traced table of ``geom`` at wall restitution ``e_w`` (cached per process
    and on disk, module docstring)."""
    path = _cache_path(geom, e_w, samples, seed)
    tab = _load(path, geom, e_w)
    if tab is None:
        tab = _build(geom, e_w, samples, seed)
        _save(path, tab)
    return tab


def _build(geom, e_w, samples, seed) -> TracedTable:
    t0 = time.perf_counter()
    S = S_TRACED
    y = _nodes(INNER_POINTS)
    si = S * np.sqrt(0.5 * (y + 1.0))
    t = _nodes(OUTER_POINTS)
    so = S / (0.5 * (t + 1.0))
    runs = [wall_traced_mc(geom, float(s), e_w, samples=samples, seed=seed + k)
            for k, s in enumerate(np.concatenate([si, so]))]
    val = np.array([[r["tau_x"], r["dissipation"], r["tau_z"]] for r in runs])
    se = np.array([[r.se("tau_x"), r.se("dissipation"), r.se("tau_z")] for r in runs])
    ni = INNER_POINTS
    no = np.ones(OUTER_POINTS)
    fits = {}
    ci, fits["tau_x inner"] = _fit(y, si, val[:ni, 0], se[:ni, 0], "tau_x")
    zi, fits["tau_z inner"] = _fit(y, np.ones(ni), val[:ni, 2], se[:ni, 2], "tau_z")
    co, fits["tau_x outer"] = _fit(t, no, val[ni:, 0], se[ni:, 0], "tau_x")
    zo, fits["tau_z outer"] = _fit(t, np.sqrt(so), val[ni:, 2], se[ni:, 2], "tau_z")
    if e_w < 1.0:
        di, fits["dissipation inner"] = _fit(y, np.ones(ni), val[:ni, 1], se[:ni, 1], "dissipation")
        do, fits["dissipation outer"] = _fit(t, so, val[ni:, 1], se[ni:, 1], "dissipation")
    else:                       # e_w = 1: every sample's dissipation is exactly 0
        di = do = np.zeros(1)
    return TracedTable(geometry=geom, e_w=float(e_w), s_max=S, ci=ci, di=di, zi=zi, co=co,
                       do=do, zo=zo, max_rel_se=max(f["max_rel_se"] for f in fits.values()),
                       fits=fits, seconds=time.perf_counter() - t0)
