"""Analysis of Enskog DSMC runs: block observables, the steady state,
standard errors from replicas, the reduced velocity distribution, and theory
beside the measurement (:class:`DsmcResult`).

Block observables (n = 6 nu / pi, N particles, block time t_b):

* kinetic pressure P^k = n <V V> (the steps' mean), collisional pressure
  P^c = (n/N) sum_collisions J k k / t_b (J = (1 + e) w / 2 the impulse,
  k the contact direction), P = P^k + P^c, compressive positive;
* T = <V^2>/3 (time average), the dissipation gamma = (n/N) sum (1 - e^2) w^2 / 4 / t_b
  (the seed's gamma (32)), the cooling rate zeta = gamma / ((3/2) n T);
* a2 = (3/5) <V^4> / <V^2>^2 - 1, the collision rate per particle 2 C / (N t_b);
* S/N = -P_xz / P_zz; the normal-stress differences (P_xx - P_zz)/p and
  (P_zz - P_yy)/p (flow minus gradient, gradient minus vorticity; p = tr P / 3).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import series
from ..errors import ConvergenceError, ValidityWarning, WarningRecord, issue
from ..integrals.estimator import normal_equivalent_z
from ..results import Result, sym_to_tensor
from ..theory.sonine import a2_sonine, collision_frequency, cooling_rate_maxwellian, cooling_rate_sonine
from .case import DsmcCase
from .kernel import TALLY
from .run import HIST_EDGES, SPEED_EDGES

__all__ = ["DsmcResult", "analyse", "block_observables", "SCALARS", "TENSORS"]

_I = {name: i for i, name in enumerate(TALLY)}
#: the scalar and tensor observables of a result (values, stderr, replica means)
SCALARS = ("T", "S_over_N", "pressure", "cooling_rate", "a2", "N1", "N2", "collision_rate",
            "gamma")
TENSORS = ("P", "P_kinetic", "P_collisional")
_COMP = ("xx", "yy", "zz", "xy", "xz", "yz")


def block_observables(case: DsmcCase, tallies: np.ndarray) -> dict:
    """The observables of each block of one replica (``tallies``: blocks x NTALLY)."""
    t = tallies
    n, N = case.n, case.particles
    time_b = t[:, _I["time"]]
    samples = t[:, _I["samples"]]
    K = t[:, _I["K_xx"]:_I["K_yz"] + 1] / samples[:, None]
    Pk = n * K
    Pc = (n / N) * t[:, _I["Pc_xx"]:_I["Pc_yz"] + 1] / time_b[:, None]
    P = Pk + Pc
    T = t[:, _I["T_sum"]] / samples
    p = P[:, :3].mean(axis=1)
    gamma = (n / N) * t[:, _I["dissipation"]] / time_b
    V2 = t[:, _I["V2"]] / samples
    V4 = t[:, _I["V4"]] / samples
    return dict(time=time_b, T=T, P=P, P_kinetic=Pk, P_collisional=Pc, pressure=p,
                S_over_N=-P[:, 4] / P[:, 2], N1=(P[:, 0] - P[:, 2]) / p, N2=(P[:, 2] - P[:, 1]) / p,
                gamma=gamma, cooling_rate=gamma / (1.5 * n * T), a2=0.6 * V4 / V2 ** 2 - 1.0,
                collision_rate=2.0 * t[:, _I["collisions"]] / (N * time_b),
                collisions=t[:, _I["collisions"]], candidates=t[:, _I["candidates"]],
                bound_violations=t[:, _I["bound_violations"]])


def _cut(case: DsmcCase, obs: dict) -> tuple[int, bool]:
    """MSER on the observables that relax: T, P_zz, P_xz (shear); a2 and
    zeta (cooling, whose T is held).  The latest cut."""
    keys = ([obs["T"], obs["P"][:, 2], obs["P"][:, 4]] if case.flow == "shear"
            else [obs["a2"], obs["cooling_rate"]])
    cuts, oks = zip(*(series.mser_cut(x) for x in keys))
    return max(cuts), all(oks)


def _replica(case: DsmcCase, tallies, hist, speed) -> dict:
    obs = block_observables(case, tallies)
    cut, ok = _cut(case, obs)
    sl = slice(cut, None)
    out = {"cut": cut, "ok": ok, "blocks": len(obs["T"])}
    for k in SCALARS:
        s = (series.ratio_se(-obs["P"][sl, 4], obs["P"][sl, 2]) if k == "S_over_N"
             else series.mean_se(obs[k][sl]))
        out[k], out[k + "_stderr"], out[k + "_neff"] = s.mean, s.stderr, s.n_eff
    for k in TENSORS:
        ss = [series.mean_se(obs[k][sl, c]) for c in range(6)]
        out[k] = sym_to_tensor([s.mean for s in ss])
        out[k + "_stderr"] = sym_to_tensor([s.stderr for s in ss])
    out["hist"] = hist[sl].sum(axis=0)
    out["speed"] = speed[sl].sum(axis=0)
    out["collisions"] = float(obs["collisions"].sum())
    out["candidates"] = float(obs["candidates"].sum())
    out["bound_violations"] = float(obs["bound_violations"].sum())
    out["time"] = float(obs["time"].sum())
    out["cut_collisions"] = cut * case.block_collisions
    return out


def _combine(case: DsmcCase, reps: list) -> tuple[dict, dict, int | None]:
    """Values and SEs: with R >= 2 the mean of the replica means and their
    scatter / sqrt(R) (Student t, R - 1 dof); with R = 1 the within-run SEs."""
    R = len(reps)
    vals, ses = {}, {}
    for k in SCALARS + TENSORS:
        a = np.array([r[k] for r in reps], dtype=float)
        vals[k] = a.mean(axis=0)
        ses[k] = (a.std(axis=0, ddof=1) / math.sqrt(R) if R >= 2
                  else np.asarray(reps[0][k + "_stderr"], dtype=float))
    return vals, ses, (R - 1 if R >= 2 else None)


def _compare(pred: float, meas: float, se: float, dof) -> dict:
    t = (pred - meas) / se if se > 0 else math.nan
    return dict(predicted=pred, dsmc=meas, dsmc_stderr=se,
                rel_dev=(pred - meas) / meas if meas != 0 else math.nan,
                z=float(normal_equivalent_z(t, dof)), z_dof=dof)


def _theory(case: DsmcCase, f: dict, g: dict, dof) -> dict:
    """Each closure's prediction (shear), or the Maxwellian and first-Sonine
    cooling state (cooling), beside the DSMC (values ``f``, SEs ``g``)."""
    g0 = case.g0_value
    if case.flow == "cooling":
        T = f["T"]          # the mean T the collisions saw (slightly below case.T)
        return {
            "maxwellian": dict(cooling_rate=_compare(cooling_rate_maxwellian(case.nu, case.e, T, g0),
                                                     f["cooling_rate"], g["cooling_rate"], dof),
                               a2=_compare(0.0, f["a2"], g["a2"], dof),
                               collision_rate=_compare(collision_frequency(case.nu, T, g0),
                                                       f["collision_rate"], g["collision_rate"], dof)),
            "sonine": dict(cooling_rate=_compare(cooling_rate_sonine(case.nu, case.e, T, g0),
                                                 f["cooling_rate"], g["cooling_rate"], dof),
                           a2=_compare(a2_sonine(case.e), f["a2"], g["a2"], dof)),
        }
    from ..flow.homogeneous import closure_set, predict_shear
    out = {}
    P, Pse = f["P"], g["P"]
    for name, clo in closure_set(case.e, case.alpha, case.g0, case.nu_max).items():
        try:
            p = predict_shear(clo, case.nu, case.shear_rate, name=name)
        except ConvergenceError as exc:
            out[name] = dict(error=str(exc))
            continue
        out[name] = dict(T=_compare(p.T, f["T"], g["T"], dof),
                         S=_compare(p.S, -P[0, 2], Pse[0, 2], dof),
                         N=_compare(p.N, P[2, 2], Pse[2, 2], dof),
                         S_over_N=_compare(p.S_over_N, f["S_over_N"], g["S_over_N"], dof))
    return out


def _distribution(reps: list) -> dict:
    """The reduced marginals V_k/sqrt(T) and speed |V|/sqrt(T) over the steady
    blocks of every replica, each next to the Maxwellian's."""
    from scipy.special import erf
    h = sum(r["hist"] for r in reps)
    s = sum(r["speed"] for r in reps)
    e, w = HIST_EDGES, np.diff(HIST_EDGES)
    dens = h / (h.sum(axis=1, keepdims=True) * w)
    cdf = 0.5 * (1.0 + erf(e / math.sqrt(2.0)))
    maxw = np.diff(cdf) / w
    se_, sw = SPEED_EDGES, np.diff(SPEED_EDGES)
    sd = s / (s.sum() * sw)
    # Maxwellian speed cdf of c = |V|/sqrt(T): erf(c/sqrt2) - sqrt(2/pi) c exp(-c^2/2)
    scdf = erf(se_ / math.sqrt(2.0)) - np.sqrt(2.0 / math.pi) * se_ * np.exp(-se_ ** 2 / 2.0)
    smaxw = np.diff(scdf) / sw
    tail = {}
    for c in (2.0, 3.0, 4.0):
        sel = se_[:-1] >= c - 1e-12
        meas = float(s[sel].sum() / s.sum())
        tail[f"speed>{c:g}"] = dict(dsmc=meas, maxwellian=float(1.0 - np.interp(c, se_, scdf)))
    return dict(edges=e, marginals=dens, maxwellian=maxw, speed_edges=se_, speed=sd,
                speed_maxwellian=smaxw, tail=tail, samples=float(h[0].sum()))


@dataclass(repr=False)
class DsmcResult(Result):
    """The Enskog DSMC of one homogeneous state, with standard errors.

    Values with R >= 2 replicas are the mean of the replica means and their SEs
    the replicas' scatter / sqrt(R), Student t with ``se_dof`` = R - 1; with
    one replica, autocorrelation-corrected within-run SEs (:mod:`granmc.series`).
    ``theory`` holds every closure's prediction (shear) or the Maxwellian and
    first-Sonine cooling state (cooling), each with its deviation and z.
    """

    case: DsmcCase
    values: dict
    stderr: dict
    theory: dict
    distribution: dict
    steady: dict
    run: dict
    warnings: list = field(default_factory=list)
    se_dof: int | None = None
    replica_means: dict | None = None
    velocities: np.ndarray | None = field(default=None, repr=False, compare=False)   # (R, k, N, 3)

    @property
    def replicas(self) -> int:
        return self.case.replicas

    @property
    def inputs(self) -> dict:
        return self.case.to_dict()

    def components(self) -> dict:
        out = {k: (float(self.values[k]), float(self.stderr[k])) for k in SCALARS}
        for k in TENSORS:
            for n, (i, j) in zip(_COMP, ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
                out[f"{k}_{n}"] = (float(self.values[k][i, j]), float(self.stderr[k][i, j]))
        return out

    def _payload(self) -> dict:
        d = {}
        for k in SCALARS + TENSORS:
            d[k], d[k + "_stderr"] = self.values[k], self.stderr[k]
        d.update(theory=self.theory, distribution=self.distribution, steady=self.steady,
                 run=self.run, replicas=self.replicas, se_dof=self.se_dof,
                 replica_means=self.replica_means)
        if self.case.flow == "shear":
            d["shear_parameter"] = self.case.shear_rate / math.sqrt(self.values["T"])
            d["T_over_shear_rate2"] = self.values["T"] / self.case.shear_rate ** 2
        return d


def analyse(case: DsmcCase, raw: dict) -> DsmcResult:
    """Steady state, SEs, distribution and theory of a :func:`~granmc.dsmc.run.simulate` run."""
    reps = [_replica(case, raw["tallies"][r], raw["hist"][r], raw["speed"][r])
            for r in range(case.replicas)]
    vals, ses, dof = _combine(case, reps)
    from ..theory.validity import check_dense
    # the Enskog equation itself (binary collisions, the contact value g0) fails past random
    # close packing, however exactly the DSMC solves it
    warnings = [issue(w, ValidityWarning, stacklevel=3)
                for w in check_dense(case.nu, g0=case.g0, nu_max=case.nu_max)]
    bad = [i for i, r in enumerate(reps) if not r["ok"]]
    if bad:
        warnings.append(issue(WarningRecord(
            "not-steady", f"in {len(bad)} of {len(reps)} replicas the MSER cut fell at the end of the "
                          "searched first half of the run: the transient may not be over; run more "
                          "collisions", value=max(r["cut"] / r["blocks"] for r in reps), limit=0.45),
            ValidityWarning, stacklevel=3))
    n_eff = min(min(r[k + "_neff"] for k in ("T", "S_over_N", "a2", "cooling_rate")) for r in reps)
    if case.replicas == 1 and n_eff < 10:
        warnings.append(issue(WarningRecord(
            "few-samples", f"only {n_eff:.3g} effectively independent samples (fewer than 10): the "
                           "standard errors are themselves uncertain; run more collisions or replicas",
            value=n_eff, limit=10), ValidityWarning, stacklevel=3))
    violations = sum(r["bound_violations"] for r in reps)
    if violations:
        raise AssertionError(f"the collision majorant failed {violations:g} times (a bug)")
    steady = dict(rule=("MSER on T, P_zz and P_xz" if case.flow == "shear" else "MSER on a2 and zeta")
                  + "; the latest cut, per replica",
                  cut_collisions=[r["cut_collisions"] for r in reps],
                  blocks=reps[0]["blocks"], blocks_used=[r["blocks"] - r["cut"] for r in reps])
    coll = sum(r["collisions"] for r in reps)
    run = dict(collisions=coll, collisions_per_particle=2.0 * coll / (case.particles * case.replicas),
               acceptance=coll / sum(r["candidates"] for r in reps),
               steps_per_block=raw["steps_per_block"], sample_every=raw["sample_every"],
               seconds=raw["seconds"],
               cpu_seconds=raw["cpu_seconds"], collisions_per_second=coll / max(raw["cpu_seconds"], 1e-12),
               T0=raw["T0"], seeds=[dict(entropy=case.seed, spawn_key=[k]) for k in range(case.replicas)])
    f = {k: float(v) if np.ndim(v) == 0 else v for k, v in vals.items()}
    g = {k: float(v) if np.ndim(v) == 0 else v for k, v in ses.items()}
    means = ({k: ([float(r[k]) for r in reps] if k in SCALARS else [r[k] for r in reps])
              for k in SCALARS + TENSORS} if case.replicas >= 2 else None)
    return DsmcResult(case=case, values=f, stderr=g, theory=_theory(case, f, g, dof),
                      distribution=_distribution(reps), steady=steady, run=run, warnings=warnings,
                      se_dof=dof, replica_means=means, velocities=raw.get("velocities"))
