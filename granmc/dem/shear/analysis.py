"""Analysis of homogeneous-shear DEM runs: steady state, standard errors
(within a run, or between replicas), and every closure's prediction beside
the DEM values (:class:`DemShearResult`)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import warnings

import numpy as np

from ...errors import ConvergenceError, ValidityWarning, WarningRecord, issue
from ...integrals.estimator import normal_equivalent_z
from ...results import P_INDEX as _IDX, Result, sym_to_tensor
from ... import series as steady
from ..contact import SOFT_CONTACT_LIMIT
from ..pairs import contact_statistics
from .case import DemShear
from ...flow.homogeneous import ALPHA_MIN, ContinuedClosedForms, closure_set
from ...flow.homogeneous import predict_shear

__all__ = ["DemShearResult", "analyse", "combine_replicas"]

_COMP = ("xx", "yy", "zz", "xy", "xz", "yz")     # LAMMPS order = granmc.results.P_INDEX


@dataclass(repr=False)
class DemShearResult(Result):
    """Stresses and temperature of a DEM case, with standard errors.

    ``P`` is the 3x3 stress (kinetic + collisional), compressive positive
    (J&S and LAMMPS convention); ``P_kinetic`` and ``P_collisional`` its parts.
    With ``replicas`` = 1 all ``*_stderr`` are autocorrelation-corrected
    within-run standard errors of the steady-state mean (:mod:`granmc.series`).
    Measured against replicas (docs/dem.md): the S/N SE is honest; the SEs of T
    and of the stresses are too small (about 2x at N = 300, 1.3-1.4x at
    N = 1000, strain 20): lower bounds (warning ``se-lower-bound``).  With
    ``replicas`` = R >= 2 (:func:`combine_replicas`) every value is the mean of
    the R replica means and its SE the between-replica sd / sqrt(R), Student t
    with ``se_dof`` = R - 1 (honest, measured); ``replica_means``,
    ``within_run_stderr`` and ``replica_results`` keep the parts.  ``series``
    holds the raw block series of a single run (not part of ``to_dict``),
    with the kept peculiar velocities (``series["velocities"]``).

    ``g_contact`` and ``alpha_contact`` are the pair statistics at contact
    measured from the positions (:func:`granmc.dem.pairs.contact_statistics`:
    g(sigma+) and the seed's alpha of (36), from <k_x k_z> over the pairs just
    outside contact); ``pairs`` holds the rest (the overlapping pairs' alpha,
    the shell profile).  The closure ``closed(alpha=contact)`` is J&S at that
    measured alpha: the seed's closure with no fitted parameter.
    """

    case: DemShear
    P: np.ndarray
    P_stderr: np.ndarray
    P_kinetic: np.ndarray
    P_kinetic_stderr: np.ndarray
    P_collisional: np.ndarray
    P_collisional_stderr: np.ndarray
    T: float
    T_stderr: float
    S_over_N: float
    S_over_N_stderr: float
    pressure: float
    pressure_stderr: float
    overlap_max: float
    overlap_mean: float
    profile_slope: float
    profile_slope_stderr: float
    steady: dict
    run: dict
    closures: dict
    warnings: list = field(default_factory=list)
    replicas: int = 1
    se_dof: int | None = None          # R - 1 when the SEs are between-replica (Student t)
    replica_means: dict | None = None  # observable -> the R replica means (R >= 2)
    within_run_stderr: dict | None = None  # observable -> within-run SE of the replica average
    replica_results: list | None = field(default=None, repr=False, compare=False)
    series: dict | None = field(default=None, repr=False, compare=False)   # the raw block series
    g_contact: float | None = None
    g_contact_stderr: float | None = None
    alpha_contact: float | None = None
    alpha_contact_stderr: float | None = None
    pairs: dict | None = None

    @property
    def inputs(self) -> dict:
        d = self.case.to_dict()
        c = self.case.contact()
        d.update(stiffness=c.stiffness, contact_time=c.contact_time, zeta=c.zeta,
                 lammps_damp=c.lammps_damp)
        return d

    def components(self) -> dict:
        out = {f"P_{n}": (float(self.P[i, j]), float(self.P_stderr[i, j])) for n, (i, j) in zip(_COMP, _IDX)}
        out.update(T=(self.T, self.T_stderr), S_over_N=(self.S_over_N, self.S_over_N_stderr),
                   pressure=(self.pressure, self.pressure_stderr))
        return out

    def _payload(self) -> dict:
        return dict(P=self.P, P_stderr=self.P_stderr, P_kinetic=self.P_kinetic,
                    P_kinetic_stderr=self.P_kinetic_stderr, P_collisional=self.P_collisional,
                    P_collisional_stderr=self.P_collisional_stderr, T=self.T, T_stderr=self.T_stderr,
                    S_over_N=self.S_over_N, S_over_N_stderr=self.S_over_N_stderr,
                    pressure=self.pressure, pressure_stderr=self.pressure_stderr,
                    overlap_max=self.overlap_max, overlap_mean=self.overlap_mean,
                    profile_slope=self.profile_slope, profile_slope_stderr=self.profile_slope_stderr,
                    steady=self.steady, run=self.run, closures=self.closures,
                    replicas=self.replicas, se_dof=self.se_dof, replica_means=self.replica_means,
                    within_run_stderr=self.within_run_stderr, g_contact=self.g_contact,
                    g_contact_stderr=self.g_contact_stderr, alpha_contact=self.alpha_contact,
                    alpha_contact_stderr=self.alpha_contact_stderr, pairs=self.pairs)


def _tensor(v6):
    return sym_to_tensor(v6)


def _compare(pred: float, dem: float, se: float, dof: int | None = None) -> dict:
    # with between-replica SEs (pred - dem)/se is Student t with dof = R - 1: report its
    # normal-equivalent, as rqmc estimates do, so every z reads on the N(0, 1) scale
    t = (pred - dem) / se if se > 0 else math.nan
    return dict(predicted=pred, dem=dem, dem_stderr=se,
                rel_dev=(pred - dem) / dem if dem != 0 else math.nan,
                z=float(normal_equivalent_z(t, dof)), z_dof=dof)


def _closures(case: DemShear, T, T_se, P, Pse, SN, SN_se, dof=None, alpha_contact=None) -> dict:
    S, N = -P[0, 2], P[2, 2]
    closures = {}
    clos = closure_set(case.e, case.alpha, case.g0, case.nu_max)
    if alpha_contact is not None and math.isfinite(alpha_contact) and alpha_contact > ALPHA_MIN:
        # the measured alpha can be < 0: J&S continued there (mu is linear in alpha)
        clos["closed(alpha=contact)"] = ContinuedClosedForms(case.e, alpha_contact, case.g0, case.nu_max)
    for name, clo in clos.items():
        try:
            p = predict_shear(clo, case.nu, case.shear_rate, name=name)
        except ConvergenceError as exc:
            closures[name] = dict(error=str(exc))
            continue
        closures[name] = dict(T=_compare(p.T, T, T_se, dof), S=_compare(p.S, S, Pse[0, 2], dof),
                              N=_compare(p.N, N, Pse[2, 2], dof),
                              S_over_N=_compare(p.S_over_N, SN, SN_se, dof))
    return closures


def analyse(case: DemShear, raw: dict, *, lower_bound_warning: bool = True) -> DemShearResult:
    """Steady-state detection, standard errors and closure comparison of one run."""
    warnings = []
    Ptot = raw["P_kin"] + raw["P_col"]
    # the transient: MSER on T, P_zz and P_xz; cut at the latest of the three
    cuts, oks = [], []
    for series in (raw["T"], Ptot[:, 2], Ptot[:, 4]):
        d, ok = steady.mser_cut(series)
        cuts.append(d)
        oks.append(ok)
    cut = max(cuts)
    n = len(raw["T"])
    if not all(oks):
        warnings.append(issue(WarningRecord(
            "not-steady", "the MSER cut fell at the end of the searched first half of the run: "
                          "the transient may not be over; run a longer strain",
            value=cut / n, limit=0.45), ValidityWarning, stacklevel=4))
    sl = slice(cut, None)
    stats_k = [steady.mean_se(raw["P_kin"][sl, k]) for k in range(6)]
    stats_c = [steady.mean_se(raw["P_col"][sl, k]) for k in range(6)]
    stats_t = [steady.mean_se(Ptot[sl, k]) for k in range(6)]
    sT = steady.mean_se(raw["T"][sl])
    sSN = steady.ratio_se(-Ptot[sl, 4], Ptot[sl, 2])
    sp = steady.mean_se(Ptot[sl, :3].mean(axis=1))
    sslope = steady.mean_se(raw["profile_slope"][sl])
    n_eff = min(s.n_eff for s in (*stats_t[:3], stats_t[4], sT, sSN))
    if n_eff < 10:
        warnings.append(issue(WarningRecord(
            "few-samples", f"only {n_eff:.3g} effectively independent samples (fewer than 10): the standard errors "
                           "are themselves uncertain; run a longer strain", value=n_eff, limit=10),
            ValidityWarning, stacklevel=4))
    # measured, not modelled (benchmarks/dem_se_check.py, docs/dem.md): the replica
    # scatter of T and of the stresses does not shrink with the averaging length
    # within a run, so no within-run estimator can see it; S/N is unaffected
    if lower_bound_warning:
        warnings.append(issue(WarningRecord(
            "se-lower-bound", "the standard errors of T and of the stresses are lower bounds: independent "
                              "replicas (seeds) scatter 1.7-2x more at N = 300 and 1.1-1.7x at N = 1000 "
                              "(strain 20), by a run-to-run part that no within-run estimate sees; the "
                              "S/N SE is honest (docs/dem.md); run replicas >= 2 for honest SEs",
            value=case.particles), ValidityWarning, stacklevel=4))
    ov_max = float(np.max(raw["overlap_max"][sl]))
    ov_mean = float(np.mean(raw["overlap_mean"][sl]))
    if ov_mean > SOFT_CONTACT_LIMIT:
        warnings.append(issue(WarningRecord(
            "soft-contact", f"mean overlap {ov_mean:.3g} sigma exceeds {SOFT_CONTACT_LIMIT:g} sigma: the "
                            "pressure of these soft spheres is several % below the hard-sphere one "
                            "and S/N a few % (T is not affected; docs/dem.md); raise stiffness",
            value=ov_mean, limit=SOFT_CONTACT_LIMIT, where=dict(overlap_max=ov_max)), ValidityWarning, stacklevel=4))
    if abs(sslope.mean - 1.0) > max(0.02, 4 * sslope.stderr):
        warnings.append(issue(WarningRecord(
            "inhomogeneous", f"mean velocity profile slope {sslope.mean:.4f} of the imposed one: the "
                             "shear is not homogeneous (clustering or shear banding)",
            value=sslope.mean, limit=1.0), ValidityWarning, stacklevel=4))
    P = _tensor([s.mean for s in stats_t])
    Pse = _tensor([s.stderr for s in stats_t])
    pairs = _pairs(case, raw, cut, sT.mean)
    closures = _closures(case, sT.mean, sT.stderr, P, Pse, sSN.mean, sSN.stderr,
                         alpha_contact=pairs.get("alpha_contact"))
    steady_info = dict(rule="MSER on T, P_zz and P_xz; the latest cut", cut_block=cut,
                       cut_strain=float(raw["strain"][cut - 1]) if cut > 0 else 0.0, blocks=n,
                       blocks_used=n - cut, n_eff=n_eff,
                       tau_blocks=dict(T=sT.tau, P_zz=stats_t[2].tau, P_xz=stats_t[4].tau, S_over_N=sSN.tau))
    sTs = steady.mean_se(raw["T_snapshot"][sl]) if "T_snapshot" in raw else None
    run = dict(steps=int(raw["steps"]), dt=raw["dt"], block_steps=int(raw["block_steps"]),
               box=raw["box"], seconds=raw["seconds"], contacts_mean=float(np.mean(raw["contacts"][sl])),
               T_snapshot=sTs.mean if sTs else None, T_snapshot_stderr=sTs.stderr if sTs else None)
    return DemShearResult(
        case=case, P=P, P_stderr=Pse,
        P_kinetic=_tensor([s.mean for s in stats_k]), P_kinetic_stderr=_tensor([s.stderr for s in stats_k]),
        P_collisional=_tensor([s.mean for s in stats_c]),
        P_collisional_stderr=_tensor([s.stderr for s in stats_c]),
        T=sT.mean, T_stderr=sT.stderr, S_over_N=sSN.mean, S_over_N_stderr=sSN.stderr,
        pressure=sp.mean, pressure_stderr=sp.stderr, overlap_max=ov_max, overlap_mean=ov_mean,
        profile_slope=sslope.mean, profile_slope_stderr=sslope.stderr,
        steady=steady_info, run=run, closures=closures, warnings=warnings, series=raw,
        g_contact=pairs.pop("g_contact", None), g_contact_stderr=pairs.pop("g_contact_stderr", None),
        alpha_contact=pairs.pop("alpha_contact", None),
        alpha_contact_stderr=pairs.pop("alpha_contact_stderr", None), pairs=pairs or None)


def _pairs(case: DemShear, raw: dict, cut: int, T: float) -> dict:
    """Pair statistics at contact over the steady blocks (empty without them)."""
    if "pair_shells" not in raw:
        return {}
    keep = np.asarray(raw["pair_blocks"]) >= cut
    if keep.sum() < 2:
        return {}
    return contact_statistics(raw["pair_shells"][keep], case.particles, float(raw["box"]) ** 3, T,
                              case.shear_rate)


# observables combined over replicas: name -> (value of a replica result, its within-run SE)
_SCALARS = ("T", "S_over_N", "pressure", "profile_slope")
_TENSORS = ("P", "P_kinetic", "P_collisional")
_CONTACT = ("g_contact", "alpha_contact")         # present when the runs measured pair statistics


def combine_replicas(case: DemShear, reps: list) -> DemShearResult:
    """The result of R >= 2 independent replicas (each analysed by :func:`analyse`).

    Every value is the mean of the R replica means and its SE the sample standard
    deviation of the replica means / sqrt(R), a Student t with R - 1 dof
    (``se_dof``).  S/N is the mean of the per-replica ratios -P_xz/P_zz: each
    ratio of time averages is biased by O(1/n_eff) relative (a few 1e-4 here, far
    below its SE), and the mean of R unbiased-to-that-order, independent ratios
    keeps the plain t interval; the ratio of the mean stresses would need a delta
    method across replicas for the same O(1/n) gain.  ``within_run_stderr``
    holds sqrt(sum se_r^2)/R of the within-run SEs, for comparison.
    """
    R = len(reps)

    def stack(name):
        return np.array([getattr(r, name) for r in reps], dtype=float)

    def mean_se(a):
        return a.mean(axis=0), a.std(axis=0, ddof=1) / math.sqrt(R)

    def within(name):
        return np.sqrt(np.sum(stack(name + "_stderr") ** 2, axis=0)) / R

    vals, ses, means, wrs = {}, {}, {}, {}
    measured = tuple(n for n in _CONTACT if all(getattr(r, n) is not None for r in reps))
    for name in _SCALARS + _TENSORS + measured:
        a = stack(name)
        vals[name], ses[name] = mean_se(a)
        means[name] = a
        wrs[name] = within(name)
    dof = R - 1
    P, Pse = vals["P"], ses["P"]
    closures = _closures(case, float(vals["T"]), float(ses["T"]), P, Pse, float(vals["S_over_N"]),
                         float(ses["S_over_N"]), dof,
                         alpha_contact=float(vals["alpha_contact"]) if measured else None)
    # each code once, with the number of replicas that raised it (the first one's value)
    warnings, firsts, counts = [], {}, {}
    for r in reps:
        for w in r.warnings:
            firsts.setdefault(w.code, w)
            counts[w.code] = counts.get(w.code, 0) + 1
    for code, w in firsts.items():
        where = dict(w.where or {}, replicas=counts[code])
        warnings.append(issue(WarningRecord(code, f"in {counts[code]} of {R} replicas: {w.message}",
                                            value=w.value, limit=w.limit, where=where),
                              ValidityWarning, stacklevel=4))
    steady_info = dict(rule=reps[0].steady["rule"] + f"; per replica, {R} replicas",
                       cut_strain=max(r.steady["cut_strain"] for r in reps),
                       blocks_used=sum(r.steady["blocks_used"] for r in reps),
                       n_eff=sum(r.steady["n_eff"] for r in reps), replicas=[r.steady for r in reps])
    run = dict(steps=sum(r.run["steps"] for r in reps), dt=reps[0].run["dt"],
               block_steps=reps[0].run["block_steps"], box=reps[0].run["box"],
               seconds=sum(r.run["seconds"] for r in reps),
               contacts_mean=float(np.mean([r.run["contacts_mean"] for r in reps])),
               seeds=[dict(entropy=case.seed, spawn_key=[k]) for k in range(R)])
    ts = [r.run["T_snapshot"] for r in reps]
    if all(t is not None for t in ts):
        run["T_snapshot"], run["T_snapshot_stderr"] = (float(x) for x in mean_se(np.array(ts)))
    f = {k: (float(v) if np.ndim(v) == 0 else v) for k, v in vals.items()}
    g = {k: (float(v) if np.ndim(v) == 0 else v) for k, v in ses.items()}
    return DemShearResult(
        case=case, P=f["P"], P_stderr=g["P"], P_kinetic=f["P_kinetic"], P_kinetic_stderr=g["P_kinetic"],
        P_collisional=f["P_collisional"], P_collisional_stderr=g["P_collisional"],
        T=f["T"], T_stderr=g["T"], S_over_N=f["S_over_N"], S_over_N_stderr=g["S_over_N"],
        pressure=f["pressure"], pressure_stderr=g["pressure"],
        overlap_max=max(r.overlap_max for r in reps),
        overlap_mean=float(np.mean([r.overlap_mean for r in reps])),
        profile_slope=f["profile_slope"], profile_slope_stderr=g["profile_slope"],
        steady=steady_info, run=run, closures=closures, warnings=warnings, replicas=R, se_dof=dof,
        replica_means={k: v.tolist() for k, v in means.items()},
        within_run_stderr={k: (float(v) if np.ndim(v) == 0 else v.tolist()) for k, v in wrs.items()},
        replica_results=reps, pairs=_pooled_pairs(reps),
        **{k: f[k] for k in measured}, **{k + "_stderr": g[k] for k in measured})


def _pooled_pairs(reps: list) -> dict | None:
    """The replicas' shell profiles averaged, and each of their other pair
    statistics as the mean over replicas with the between-replica SE."""
    ps = [r.pairs for r in reps if r.pairs]
    if len(ps) != len(reps):
        return None
    with warnings.catch_warnings():
        # a shell that no replica's pairs reached is all-NaN: its mean is NaN, as it should be
        warnings.simplefilter("ignore", RuntimeWarning)
        prof = {k: np.nanmean([p["profile"][k] for p in ps], axis=0).tolist() for k in ("r", "g", "alpha")}
    out = dict(profile=prof, snapshots=sum(p["snapshots"] for p in ps))
    names = [k for k in ps[0] if k not in ("profile", "snapshots") and not k.endswith("_stderr")]
    for k in names:
        if all(k in p for p in ps):
            a = np.array([p[k] for p in ps], dtype=float)
            out[k] = float(a.mean())
            if k + "_stderr" in ps[0]:
                out[k + "_stderr"] = float(a.std(ddof=1) / math.sqrt(len(a)))
    return out
