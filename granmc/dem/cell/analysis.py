"""Analysis of the DEM shear cell's runs: the stresses, profiles and wall
states of one run with their standard errors, the validity warnings judged on
the final profiles, and the result :class:`DemCouetteResult`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import ValidityWarning, WarningRecord, issue
from ...integrals.estimator import normal_equivalent_z
from ...results import Result
from ... import series as steady
from ..contact import SOFT_CONTACT_LIMIT
from .case import DemCouette
from .layer import GAP_EDGES, VREL_EDGES, ideal_layer, wall_contact_values

__all__ = ["DemCouetteResult", "LAYER_REL", "ASYM_REL", "STEADY_Z", "STEADINESS", "drift", "diffusion_time"]

#: a bin's nu is "layered" when it departs from the 1-sigma moving average by more
#: than LAYER_REL * (central nu) and by more than 4 SE
LAYER_REL = 0.10
#: mirror bins differ ("inhomogeneous") when |u(z) + u(-z)| > ASYM_REL * U, or
#: |nu(z) - nu(-z)| > ASYM_REL * nu, and by more than 4 SE
ASYM_REL = 0.10
#: the steadiness tests (momentum balance, drift of the central and the wall shear
#: stress between the two halves of the kept run) fail at ``|z|`` above this; z uses the
#: within-run standard errors, pooled over replicas, so the tests have power at
#: replicas = 2 (docs/walls.md, "Steady state")
STEADY_Z = 3.0
#: the quantities the steadiness tests are made on, with what each is
STEADINESS = {"balance_S": "the wall traction minus the central shear stress",
              "balance_N": "the wall's normal traction minus the central normal stress",
              "drift_S": "the drift of the central shear stress (second half minus first half of the kept run)",
              "drift_S_wall": "the drift of the wall traction (second half minus first half of the kept run)"}



# ---------------------------------------------------------------------------
# statistics of one run
# ---------------------------------------------------------------------------
def _delta(f, X) -> tuple[float, float, float]:
    """f(mean of the columns of X) with its SE by the delta method on the block series.

    The linearised series y_t = grad f . (x_t - mean) carries the correlations of
    the columns and the autocorrelation; SE = SE(mean y) (:func:`steady.mean_se`).
    The gradient is by central differences.  Returns (value, stderr, n_eff).
    """
    X = np.asarray(X, float)
    m = X.mean(axis=0)
    val = float(f(m))
    if not math.isfinite(val):
        return math.nan, math.nan, math.nan
    g = np.empty_like(m)
    sd = X.std(axis=0)
    for i in range(m.size):
        h = 1e-6 * max(abs(m[i]), sd[i], 1e-12)
        a, b = m.copy(), m.copy()
        a[i] += h
        b[i] -= h
        g[i] = (f(a) - f(b)) / (2 * h)
    s = steady.mean_se((X - m) @ g)
    return val, s.stderr, s.n_eff


def _bin_T(c, a1, a2):
    """T of a bin from the mean count c, the mean sums a1 (3) of v and a2 (3) of v_k^2."""
    if c <= 0:
        return math.nan
    return float(np.sum(a2 / c - (a1 / c) ** 2)) / 3.0


def _central_T_series(case, raw, sl=slice(None)):
    """Per-block T of the central bins (pooled), for the steady-state cut only."""
    zc = raw["z_bins"]
    inside = np.abs(zc) <= case.z_central
    c = raw["prof_count"][sl][:, inside]
    p = raw["prof"][sl][:, inside, :]
    var = (p[..., 3:6] - p[..., 0:3] ** 2).sum(-1) / 3.0
    return (c * var).sum(-1) / c.sum(-1)


def drift(x) -> tuple[float, float]:
    """(second-half mean - first-half mean, its SE) of the block series x, each
    half's SE autocorrelation-corrected (:func:`granmc.series.mean_se`): 0 within
    SE in a steady state, the signature of a transient the cut left in."""
    x = np.asarray(x, float)
    h = x.size // 2
    a, b = steady.mean_se(x[:h]), steady.mean_se(x[h:])
    return float(b.mean - a.mean), float(math.hypot(a.stderr, b.stderr))


#: the cut keeps at least RELAX_CUTS relaxation times of the run out: for the kept
#: run as long again, the transient's share of the mean is below
#: exp(-4)/4 = 0.5 % of its amplitude (0.4 % of S in the cell of docs/walls.md)
RELAX_CUTS = 4.0


def relaxation(strain, S) -> dict | None:
    """The slow relaxation of the central shear stress: a least-squares fit of
    S(t) = S_inf + A exp(-t/tau) to the block series (strain t; the replicas'
    mean), from strain 2 on (after the thermal start-up).  Returns ``{tau,
    tau_stderr, amplitude, amplitude_stderr, S_inf}``, or None when there is no
    transient to measure (the fit fails, or A is within 3 SE of 0, or tau is not
    within (2 blocks, the run)): then the MSER cut and the drift tests decide."""
    import warnings as _w
    from scipy.optimize import OptimizeWarning, curve_fit
    t, y = np.asarray(strain, float), np.asarray(S, float)
    keep = t >= 2.0
    t, y = t[keep], y[keep]
    if t.size < 20:
        return None
    f = lambda t, a, b, tau: a + b * np.exp(-t / tau)        # noqa: E731
    tail = y[t.size // 2:].mean()
    try:
        # an unidentifiable fit (no transient) has no covariance: refused below
        with np.errstate(all="ignore"), _w.catch_warnings():
            _w.simplefilter("ignore", OptimizeWarning)
            p, cov = curve_fit(f, t, y, p0=(tail, y[:max(2, t.size // 20)].mean() - tail,
                                            0.1 * t[-1]), maxfev=4000)
    except (RuntimeError, ValueError):
        return None
    se = np.sqrt(np.abs(np.diag(cov))) if np.all(np.isfinite(cov)) else np.full(3, np.inf)
    # the residuals are autocorrelated: the fit's SEs are inflated by sqrt(2 tau_int)
    tau_int = steady.autocorr_time(y - f(t, *p))[0]
    se = se * math.sqrt(max(1.0, 2.0 * tau_int))
    dt = float(t[1] - t[0])
    if not (abs(p[1]) > 3 * se[1] and 2 * dt < p[2] < t[-1]):
        return None
    return dict(tau=float(p[2]), tau_stderr=float(se[2]), amplitude=float(p[1]),
                amplitude_stderr=float(se[1]), S_inf=float(p[0]))


def diffusion_time(case: DemCouette, nu: float, T: float) -> float:
    """The continuum's momentum-diffusion time across the cell, in strain units: the
    slowest decay of the velocity profile between no-slip walls, 1/rate with rate =
    pi^2 mu / (rho (L - sigma_w)^2), times the shear rate 2U/L; mu the Lun closure's
    shear viscosity at the centre's (nu, T), rho = rho_p nu.  A floor for the
    relaxation time where the run cannot measure it: slip lengthens the decay, and
    the measured tau of the central S was 1.16-2.1 times this (at nu_mean and the
    centre's T) in the three cells of docs/walls.md where the fit found it
    (docs/walls.md, "Steady state")."""
    from ...flow.closures import RHO_P, make_closure
    mu = float(np.asarray(make_closure("lun", case.e).shear_viscosity(nu, T), float))
    gap = case.L - case.wall_diameter
    return case.shear_rate * RHO_P * nu * gap * gap / (math.pi ** 2 * mu)


#: how often the cut may move on by a quarter of the kept run (``advance``)
MAX_ADVANCE = 2


def shear_series(case: DemCouette, raw: dict) -> tuple[np.ndarray, np.ndarray]:
    """The block series of the central shear stress S = -(P^k_xz + P^c_xz) and of
    the wall traction (the mean of the two walls': the force ON each wall's atoms,
    S = F_b,x / A = -F_t,x / A) of one run."""
    A = case.Lx * case.Ly
    Vc = A * 2.0 * case.z_central
    mid = raw["mid"]
    fb, ft = raw["force_bottom"], raw["force_top"]
    return -(mid[:, 8] / Vc - mid[:, 14] / Vc), (fb[:, 0] - ft[:, 0]) / (2 * A)


def _analyse(case: DemCouette, raw: dict, advance: int = 0,
             min_cut: int = 0) -> tuple[dict, dict, dict, list]:
    """One run -> (values, stderrs, info, warnings); values/stderrs map names to floats or arrays.

    ``min_cut``: the cut is at least this block (the measured relaxation's,
    :func:`relaxation`); ``advance``: the cut then moved on by ``advance``
    quarters of the run it keeps (:func:`granmc.dem.cell.run.run_dem_couette`
    advances it while the drift tests fail)."""
    warnings = []
    A = case.Lx * case.Ly
    Vc = A * 2.0 * case.z_central
    mid = raw["mid"]
    # central-region stress, compressive positive: P = (sum v v - sum W) / V_c
    Pk_xz, Pk_zz = mid[:, 8] / Vc, mid[:, 6] / Vc
    Pc_xz, Pc_zz = -mid[:, 14] / Vc, -mid[:, 12] / Vc
    S_t, Sw_all = shear_series(case, raw)
    N_t = Pk_zz + Pc_zz
    T_t = _central_T_series(case, raw)
    fb, ft = raw["force_bottom"], raw["force_top"]
    Nw_all = (ft[:, 2] - fb[:, 2]) / (2 * A)
    # the cut: the slowest transient is the velocity profile's (slip builds up over a
    # momentum-diffusion time across the gap); while it lasts the central S exceeds the
    # wall traction, so the wall series joins the central S, N and T
    cuts, oks = [], []
    for series in (S_t, N_t, T_t, Sw_all):
        d, ok = steady.mser_cut(series)
        cuts.append(d)
        oks.append(ok)
    cut = max(cuts)
    n = len(S_t)
    if not all(oks):
        warnings.append(WarningRecord(
            "not-steady", "the MSER cut (central S, N, T and the wall traction) fell at the end of the "
                          "searched first half of the run: the transient may not be over; run a longer strain",
            value=cut / n, limit=0.45))
    # the MSER cut can fall inside the slow relaxation of the velocity profile (tens of
    # strain units; measured in docs/walls.md, "Steady state"): where the kept run's two
    # halves still differ, the cut moves on by a quarter of the kept run, twice at most
    cut_mser = cut
    base = max(cut_mser, min(min_cut, n // 2))
    cut = base + advance * (n - base) // 4
    sl = slice(cut, None)
    val, se = {}, {}

    def put(name, v, s):
        val[name], se[name] = v, s

    sS, sN = steady.mean_se(S_t[sl]), steady.mean_se(N_t[sl])
    sSN = steady.ratio_se(S_t[sl], N_t[sl])
    put("S", sS.mean, sS.stderr)
    put("N", sN.mean, sN.stderr)
    put("S_over_N", sSN.mean, sSN.stderr)
    for name, s in (("S_kinetic", -Pk_xz), ("S_collisional", -Pc_xz), ("N_kinetic", Pk_zz),
                    ("N_collisional", Pc_zz)):
        m = steady.mean_se(s[sl])
        put(name, m.mean, m.stderr)
    Sw_t, Nw_t = Sw_all[sl], Nw_all[sl]
    for name, s in (("S_wall", Sw_t), ("N_wall", Nw_t)):
        m = steady.mean_se(s)
        put(name, m.mean, m.stderr)
    r = steady.ratio_se(Sw_t, Nw_t)
    put("S_over_N_wall", r.mean, r.stderr)
    # momentum balance: wall traction minus central stress, SE of the paired difference
    for name, a, b in (("S", Sw_t, S_t[sl]), ("N", Nw_t, N_t[sl])):
        m = steady.mean_se(a - b)
        put(f"balance_{name}", m.mean, m.stderr)
    # drift: the MSER cut can fall inside a slow transient (the velocity profile relaxes
    # over tens of strain units); the two halves of the kept run then differ
    for name, x in (("S", S_t[sl]), ("S_wall", Sw_t)):
        put(f"drift_{name}", *drift(x))
    # profiles
    cnt = raw["prof_count"][sl]
    prof = raw["prof"][sl]
    nb = cnt.shape[1]
    Vb = A * raw["bin_width"]
    sums = prof * cnt[..., None]          # mean sums per sample over the bin
    occupied = cnt.mean(axis=0) > 0
    prof_val = {k: np.full(nb, math.nan) for k in ("nu", "u", "T")}
    prof_se = {k: np.full(nb, math.nan) for k in ("nu", "u", "T")}
    for k in ("P_kinetic", "P_collisional"):
        prof_val[k] = np.full((nb, 6), math.nan)
        prof_se[k] = np.full((nb, 6), math.nan)
    pair = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    for b in range(nb):
        m = steady.mean_se(cnt[:, b])
        prof_val["nu"][b], prof_se["nu"][b] = m.mean * (math.pi / 6) / Vb, m.stderr * (math.pi / 6) / Vb
        if not occupied[b]:
            continue
        X = np.column_stack([cnt[:, b], sums[:, b, :]])    # c, c vx, c vy, c vz, c vxx, ..., c W6
        prof_val["u"][b], prof_se["u"][b], _ = _delta(lambda x: x[1] / x[0], X[:, :2])
        prof_val["T"][b], prof_se["T"][b], _ = _delta(lambda x: _bin_T(x[0], x[1:4], x[4:7]), X[:, :7])
        for k, (i, j) in enumerate(pair):
            col = 4 + k                   # c v_i v_j in the order xx, yy, zz, xy, xz, yz

            def pk(x, i=i, j=j, col=col):
                return (x[col] - x[1 + i] * x[1 + j] / x[0]) / Vb
            prof_val["P_kinetic"][b, k], prof_se["P_kinetic"][b, k], _ = _delta(pk, X[:, :10])
            w = steady.mean_se(-X[:, 10 + k] / Vb)
            prof_val["P_collisional"][b, k], prof_se["P_collisional"][b, k] = w.mean, w.stderr
    for k in prof_val:
        put("profile_" + k, prof_val[k], prof_se[k])
    # central T and nu, pooled over the central bins
    inside = np.flatnonzero(np.abs(raw["z_bins"]) <= case.z_central)
    Xc = np.concatenate([cnt[:, inside]] + [sums[:, inside, q] for q in range(6)], axis=1)
    k_in = len(inside)

    def tc(x):
        c = x[:k_in]
        a = x[k_in:].reshape(6, k_in)
        var = (a[3:6] / c - (a[0:3] / c) ** 2).sum(0) / 3.0
        return float(np.sum(c * var) / np.sum(c))
    v, s, _ = _delta(tc, Xc)
    put("T_centre", v, s)
    m = steady.mean_se(cnt[:, inside].sum(1) * (math.pi / 6) / (Vb * k_in))
    put("nu_centre", m.mean, m.stderr)
    # wall layers: slip = u_flow - u_wall, T, nu (the layer's thickness is 1 sigma of reachable centres)
    for side, key, uw in (("bottom", "wall_bottom", -case.U), ("top", "wall_top", case.U)):
        W = raw[key][sl]
        v, s, _ = _delta(lambda x: x[1] / x[0] - uw, W[:, :2])
        put(f"{side}_slip", v, s)
        v, s, _ = _delta(lambda x: _bin_T(x[0], x[1:4], x[4:7]), W)
        put(f"{side}_T", v, s)
        m = steady.mean_se(W[:, 0] * (math.pi / 6) / A)
        put(f"{side}_nu", m.mean, m.stderr)
        F = raw["force_" + side][sl] / A
        for comp, q in (("shear_stress", 0), ("normal_stress", 2)):
            m = steady.mean_se(-F[:, q])          # the stress the wall exerts on the flow
            put(f"{side}_{comp}", m.mean, m.stderr)
    # the flow-wall contacts and the first layer (granmc.dem.cell.layer)
    for name, (v, s) in wall_contact_values(case, raw, sl).items():
        put("contacts_" + name, v, s)
    n_eff = min(sS.n_eff, sN.n_eff, sSN.n_eff)
    if n_eff < 10:
        warnings.append(WarningRecord(
            "few-samples", f"only {n_eff:.3g} effectively independent samples (fewer than 10): the standard errors "
                           "are themselves uncertain; run a longer strain", value=n_eff, limit=10))
    ov_max = float(np.max(raw["overlap_max"][sl]))
    ov_mean = float(np.mean(raw["overlap_mean"][sl]))
    put("overlap_mean", ov_mean, math.nan)
    put("overlap_max", ov_max, math.nan)
    if ov_mean > SOFT_CONTACT_LIMIT:
        warnings.append(WarningRecord(
            "soft-contact", f"mean flow-flow overlap {ov_mean:.3g} sigma exceeds {SOFT_CONTACT_LIMIT:g} sigma: "
                            "the stresses of these soft spheres are several % below the hard-sphere ones "
                            "(docs/dem.md); raise stiffness", value=ov_mean, limit=SOFT_CONTACT_LIMIT,
            where=dict(overlap_max=ov_max)))
    info = dict(steady=dict(rule="MSER on the central S, N, T and the wall traction, the latest cut; moved on by "
                                 "a quarter of the kept run (twice at most) while the central or the wall S "
                                 "drifts between the kept run's halves by more than %g pooled SE" % STEADY_Z,
                            cut_block=cut, cut_block_mser=cut_mser, cut_block_relaxation=min_cut,
                            advance=advance,
                            cut_strain=float(raw["strain"][cut - 1]) if cut > 0 else 0.0, blocks=n,
                            blocks_used=n - cut, n_eff=n_eff,
                            tau_blocks=dict(S=sS.tau, N=sN.tau, S_over_N=sSN.tau)),
                run=dict(steps=int(raw["steps"]), dt=raw["dt"], block_steps=int(raw["block_steps"]),
                         nevery=int(raw["nevery"]), seconds=raw["seconds"], n_flow=int(raw["n_flow"]),
                         n_wall=int(raw["n_wall"]), contacts_mean=float(np.mean(raw["contacts"][sl]))))
    return val, se, info, warnings


# ---------------------------------------------------------------------------
# the result
# ---------------------------------------------------------------------------
_SCALARS = ("S", "N", "S_over_N", "S_kinetic", "S_collisional", "N_kinetic", "N_collisional",
            "S_wall", "N_wall", "S_over_N_wall", "T_centre", "nu_centre", "balance_S", "balance_N",
            "drift_S", "drift_S_wall")
_WALL_KEYS = ("slip", "T", "nu", "shear_stress", "normal_stress")
_PROFILE_KEYS = ("nu", "u", "T", "P_kinetic", "P_collisional")


@dataclass(repr=False)
class DemCouetteResult(Result):
    """The shear cell's stresses, profiles and wall states, with standard errors.

    ``S``, ``N``, ``S_over_N``: the shear stress -P_xz, the normal stress P_zz
    (compressive positive) and their ratio in the central region (volume
    average of the kinetic + collisional stress), with ``*_stderr``;
    ``S_wall``, ``N_wall``, ``S_over_N_wall``: the same from the mean force on
    the two walls (equal to the central ones in a steady state: momentum
    balance).  ``centre``: T, nu and the kinetic/collisional parts of S and N in
    the central region.  ``profiles``: ``z`` (bin centres), ``nu``, ``u``,
    ``T``, ``P_kinetic`` and ``P_collisional`` ((n_bins, 6), components xx, yy,
    zz, xy, xz, yz, compressive positive), each with ``*_stderr``; the
    collisional stress of a bin is the per-atom virial of its flow spheres, so
    next to a wall it lacks the wall spheres' half of the flow-wall contacts.
    ``walls``: ``bottom`` and ``top``, each with ``u_wall``, ``slip`` = u_flow
    - u_wall, ``T`` and ``nu`` of the wall layer (the flow centres within one
    diameter above the lowest reachable height ``z_range``), ``shear_stress``
    and ``normal_stress`` (the force per area the wall exerts on the flow,
    along x and z) and ``layered_band`` (distance from the wall-centre plane to
    the farthest layered bin), with ``*_stderr``.  ``momentum_balance``: for S
    and N, ``diff`` = wall value - central value with the SE of the paired
    difference, ``z`` on the within-run SEs pooled over replicas and
    ``z_between`` on the between-replica SE.  ``steadiness``: the steadiness
    tests (:data:`STEADINESS`: momentum balance of S and N, drift of the
    central and the wall shear stress between the halves of the kept run),
    each with ``value``, ``stderr`` (within-run, pooled), ``z``, and ``steady``
    (every ``|z| <=`` :data:`STEADY_Z`; else warning ``momentum-imbalance`` or
    ``not-steady``); :attr:`is_steady`.  SEs: within-run
    (autocorrelation-corrected) for one replica, between-replica sd/sqrt(R)
    (Student t, ``se_dof`` = R - 1) for R >= 2, as in ``DemShearResult``.
    """

    case: DemCouette
    S: float
    S_stderr: float
    N: float
    N_stderr: float
    S_over_N: float
    S_over_N_stderr: float
    S_wall: float
    S_wall_stderr: float
    N_wall: float
    N_wall_stderr: float
    S_over_N_wall: float
    S_over_N_wall_stderr: float
    centre: dict
    profiles: dict
    walls: dict
    momentum_balance: dict
    overlap_max: float
    overlap_mean: float
    steady: dict
    run: dict
    warnings: list = field(default_factory=list)
    replicas: int = 1
    se_dof: int | None = None
    replica_means: dict | None = None
    replica_results: list | None = field(default=None, repr=False, compare=False)
    series: dict | None = field(default=None, repr=False, compare=False)
    steadiness: dict | None = None
    wall_contacts: dict | None = None

    @property
    def is_steady(self) -> bool:
        """Whether every steadiness test passed (``steadiness``; docs/walls.md, "Steady state")."""
        return bool(self.steadiness and self.steadiness["steady"])

    @property
    def inputs(self) -> dict:
        d = self.case.to_dict()
        c, w = self.case.contact(), self.case.wall_contact()
        d.update(n_flow=self.case.n_flow, nu_actual=self.case.nu_actual, shear_rate=self.case.shear_rate,
                 stiffness=c.stiffness, contact_time=c.contact_time, lammps_damp=c.lammps_damp,
                 wall_contact_time=w.contact_time, wall_lammps_damp=w.lammps_damp,
                 z_central=self.case.z_central, h_min=self.case.h_min)
        return d

    def components(self) -> dict:
        out = {k: (getattr(self, k), getattr(self, k + "_stderr"))
               for k in ("S", "N", "S_over_N", "S_wall", "N_wall", "S_over_N_wall")}
        out["T_centre"] = (self.centre["T"], self.centre["T_stderr"])
        for side in ("bottom", "top"):
            for k in ("slip", "T", "nu"):
                out[f"{side}_{k}"] = (self.walls[side][k], self.walls[side][k + "_stderr"])
        return out

    def _payload(self) -> dict:
        return dict(S=self.S, S_stderr=self.S_stderr, N=self.N, N_stderr=self.N_stderr,
                    S_over_N=self.S_over_N, S_over_N_stderr=self.S_over_N_stderr,
                    S_wall=self.S_wall, S_wall_stderr=self.S_wall_stderr, N_wall=self.N_wall,
                    N_wall_stderr=self.N_wall_stderr, S_over_N_wall=self.S_over_N_wall,
                    S_over_N_wall_stderr=self.S_over_N_wall_stderr, centre=self.centre,
                    profiles=self.profiles, walls=self.walls, momentum_balance=self.momentum_balance,
                    overlap_max=self.overlap_max,
                    overlap_mean=self.overlap_mean, steady=self.steady, run=self.run,
                    replicas=self.replicas, se_dof=self.se_dof, replica_means=self.replica_means,
                    steadiness=self.steadiness, wall_contacts=self.wall_contacts)


def _layered_band(case, z, nu, nu_se, nu_c, k_se=4.0) -> dict:
    """Distance from each wall-centre plane to the farthest bin whose nu departs from its
    1-sigma moving average by more than max(LAYER_REL nu_c, 4 SE); 0 when none does."""
    dz = z[1] - z[0]
    w = max(3, int(round(1.0 / dz)) | 1)          # odd window of about one diameter
    ok = np.isfinite(nu) & (nu > 0)
    smooth = np.full_like(nu, math.nan)
    h = w // 2
    for i in range(len(nu)):
        lo, hi = max(0, i - h), min(len(nu), i + h + 1)
        sel = ok[lo:hi]
        if ok[i] and sel.sum() == hi - lo:          # a full window of occupied bins
            smooth[i] = nu[lo:hi].mean()
    dev = np.abs(nu - smooth)
    se = np.where(np.isfinite(nu_se), nu_se, 0.0) * math.sqrt(1.0 + 1.0 / w)
    flag = np.isfinite(dev) & (dev > np.maximum(LAYER_REL * nu_c, k_se * se))
    out = {}
    for side, dist in (("bottom", z + 0.5 * case.L), ("top", 0.5 * case.L - z)):
        near = dist <= 0.5 * case.L
        d = dist[flag & near]
        out[side] = float(d.max() + 0.5 * dz) if d.size else 0.0
    return out


def _steadiness(val, se, within_scalar):
    """The steadiness tests: each quantity of :data:`STEADINESS` (0 in a steady state)
    with its within-run SE (pooled over replicas: sqrt(sum se_r^2)/R) and z."""
    tests = {}
    for k, what in STEADINESS.items():
        d = float(val[k])
        s = float(within_scalar[k] if within_scalar else se[k])
        tests[k] = dict(value=d, stderr=s, z=d / s if s > 0 else math.nan, what=what)
    ok = all(not (math.isfinite(t["z"]) and abs(t["z"]) > STEADY_Z) for t in tests.values())
    return dict(tests=tests, steady=ok, threshold=STEADY_Z,
                rule="|z| <= %g for each test, z with the within-run SEs pooled over replicas" % STEADY_Z)


def _build(case, val, se, infos, warnings, *, R, dof=None, replica_means=None, reps=None, series=None,
           within=None, within_scalar=None, relax=None, tau_floor=None):
    z = np.asarray(infos[0]["z_bins"])
    prof = {"z": z}
    for k in _PROFILE_KEYS:
        prof[k] = np.asarray(val["profile_" + k])
        prof[k + "_stderr"] = np.asarray(se["profile_" + k])
    # the SE scale of the profile screens: with R >= 2 the between-replica SE has only
    # R - 1 dof (useless for a 4-SE test at R = 2), so the larger of it and the
    # within-run SE of the replica mean is used
    k_se = 4.0
    scr = {k: np.fmax(prof[k + "_stderr"], within[k]) if within else prof[k + "_stderr"] for k in ("nu", "u")}
    band = _layered_band(case, z, prof["nu"], scr["nu"], val["nu_centre"], k_se)
    walls = {}
    for side, uw, zr in (("bottom", -case.U, (-0.5 * case.L + case.h_min, -0.5 * case.L + case.wall_layer)),
                         ("top", case.U, (0.5 * case.L - case.wall_layer, 0.5 * case.L - case.h_min))):
        d = dict(u_wall=uw, z_range=list(zr), layered_band=band[side])
        for k in _WALL_KEYS:
            d[k], d[k + "_stderr"] = float(val[f"{side}_{k}"]), float(se[f"{side}_{k}"])
        walls[side] = d
    centre = {}
    for k in ("T_centre", "nu_centre"):
        centre[k.split("_")[0]], centre[k.split("_")[0] + "_stderr"] = float(val[k]), float(se[k])
    for k in ("S_kinetic", "S_collisional", "N_kinetic", "N_collisional"):
        centre[k], centre[k + "_stderr"] = float(val[k]), float(se[k])
    centre["z_range"] = [-case.z_central, case.z_central]
    contacts = _wall_contacts(case, val, se)
    steadiness = _steadiness(val, se, within_scalar)
    tests_ok = steadiness["steady"]
    steadiness["relaxation"] = relax
    steadiness["diffusion_time"] = tau_floor
    if relax is None and tau_floor is not None and 2 * RELAX_CUTS * tau_floor > case.strain:
        # no transient measured, but the run is too short for one to be ruled out
        warnings.append(WarningRecord(
            "not-steady", f"the relaxation of the central shear stress could not be measured on this run, "
                          f"and the continuum's momentum-diffusion time across the gap is {tau_floor:.3g} "
                          f"strain units (a floor: the measured relaxation times were 1.16-2.1 times it): a run "
                          f"keeping {RELAX_CUTS:g} of them out and as long again needs strain >= "
                          f"{2 * RELAX_CUTS * tau_floor:.3g}, not {case.strain:g}",
            value=tau_floor, limit=case.strain / (2 * RELAX_CUTS)))
    if relax is not None and 2 * RELAX_CUTS * relax["tau"] > case.strain:
        warnings.append(WarningRecord(
            "not-steady", f"the central shear stress relaxes over tau = {relax['tau']:.3g} strain units "
                          f"(measured on this run): a run keeping {RELAX_CUTS:g} tau out and as long "
                          f"again needs strain >= {2 * RELAX_CUTS * relax['tau']:.3g}, not {case.strain:g}",
            value=relax["tau"], limit=case.strain / (2 * RELAX_CUTS)))
    # the cut's own verdicts: MSER's minimum at the end of its searched half, or a run
    # shorter than 2 RELAX_CUTS measured relaxation times
    steadiness["cut_ok"] = not any(w.code == "not-steady" for w in warnings)
    steadiness["steady"] = tests_ok and steadiness["cut_ok"]
    balance = {}
    for k in ("S", "N"):
        d, s = float(val[f"balance_{k}"]), float(se[f"balance_{k}"])
        t = steadiness["tests"][f"balance_{k}"]
        # z: the within-run SEs pooled over replicas (normal); z_between: the
        # between-replica t (R - 1 dof) on the normal scale, powerless at R = 2
        zb = float(normal_equivalent_z(d / s, dof)) if s > 0 else math.nan
        balance[k] = dict(diff=d, stderr=s, z=t["z"], within_stderr=t["stderr"], z_between=zb,
                          z_dof=dof)
    worst = max(steadiness["tests"].items(),
                key=lambda kv: abs(kv[1]["z"]) if math.isfinite(kv[1]["z"]) else 0.0)
    if not tests_ok:
        k, t = worst
        code = "momentum-imbalance" if k.startswith("balance") else "not-steady"
        warnings.append(WarningRecord(
            code, f"{t['what']} is {t['value']:.3g}, {t['z']:+.1f} within-run SE from 0 (|z| > "
                  f"{STEADY_Z:g}): the cell is not steady (the velocity profile is still relaxing); "
                  "the averages include the transient: run a longer strain (max_strain extends it)",
            value=t["value"], limit=0.0, where=dict(test=k, z=t["z"])))
    # validity on the final profiles
    edge = 0.5 * case.L - case.z_central
    bmax = max(band.values())
    if bmax > 0:
        inside = bmax > edge
        warnings.append(WarningRecord(
            "layering", f"the solid fraction is layered up to {bmax:.2f} sigma from a wall-centre plane "
                        + ("reaching into the central region (from " f"{edge:.2f} sigma): raise L or wall_band"
                           if inside else "(outside the central region)")
                        + "; kinetic theory does not describe the layered band",
            value=bmax, limit=edge, where=dict(bottom=band["bottom"], top=band["top"])))
    worst = None
    u, use = prof["u"], scr["u"]
    nu, nse = prof["nu"], scr["nu"]
    nb = len(z)
    for b in range(nb // 2):
        m = nb - 1 - b
        for name, dev, s, rel in (("u", u[b] + u[m], math.hypot(use[b], use[m]), ASYM_REL * case.U),
                                  ("nu", nu[b] - nu[m], math.hypot(nse[b], nse[m]),
                                   ASYM_REL * 0.5 * (nu[b] + nu[m]))):
            if not (math.isfinite(dev) and math.isfinite(s)) or s <= 0:
                continue
            zz = abs(dev) / s
            if abs(dev) > rel and zz > k_se and (worst is None or zz > worst[2]):
                worst = (name, float(z[m]), zz, float(dev))
    if worst is not None:
        warnings.append(WarningRecord(
            "inhomogeneous", f"the {worst[0]} profile is not {'anti' if worst[0] == 'u' else ''}symmetric about "
                             f"the mid-plane at |z| = {worst[1]:.2f} ({worst[2]:.1f} SE): a shear band, a plug "
                             "or clustering; the cell is not in plane Couette flow",
            value=worst[3], limit=0.0, where=dict(z=worst[1], profile=worst[0])))
    if R == 1:
        warnings.append(WarningRecord(
            "se-lower-bound", "the standard errors are within-run ones: against 6 replicas (144 spheres, "
                              "strain 20) those of N and of the wall slip were 1.7x and 2.1x too small, those "
                              "of S and of the central T honest, that of S/N 2.4x too large (docs/dem.md); "
                              "run replicas >= 2 for honest SEs", value=case.n_flow))
    records = [issue(w, ValidityWarning, stacklevel=4) for w in warnings]
    info0 = infos[0]
    if R == 1:
        steady_info, run = info0["steady"], info0["run"]
    else:
        steady_info = dict(rule=info0["steady"]["rule"] + f"; per replica, {R} replicas",
                           cut_strain=max(i["steady"]["cut_strain"] for i in infos),
                           blocks_used=sum(i["steady"]["blocks_used"] for i in infos),
                           n_eff=sum(i["steady"]["n_eff"] for i in infos),
                           replicas=[i["steady"] for i in infos])
        run = dict(steps=sum(i["run"]["steps"] for i in infos), dt=info0["run"]["dt"],
                   block_steps=info0["run"]["block_steps"], nevery=info0["run"]["nevery"],
                   seconds=sum(i["run"]["seconds"] for i in infos), n_flow=info0["run"]["n_flow"],
                   n_wall=info0["run"]["n_wall"],
                   contacts_mean=float(np.mean([i["run"]["contacts_mean"] for i in infos])),
                   seeds=[dict(entropy=case.seed, spawn_key=[k]) for k in range(R)])
    f = float
    return DemCouetteResult(
        case=case, S=f(val["S"]), S_stderr=f(se["S"]), N=f(val["N"]), N_stderr=f(se["N"]),
        S_over_N=f(val["S_over_N"]), S_over_N_stderr=f(se["S_over_N"]),
        S_wall=f(val["S_wall"]), S_wall_stderr=f(se["S_wall"]), N_wall=f(val["N_wall"]),
        N_wall_stderr=f(se["N_wall"]), S_over_N_wall=f(val["S_over_N_wall"]),
        S_over_N_wall_stderr=f(se["S_over_N_wall"]), centre=centre, profiles=prof, walls=walls,
        momentum_balance=balance, overlap_max=f(val["overlap_max"]), overlap_mean=f(val["overlap_mean"]),
        steady=steady_info, run=run,
        warnings=records, replicas=R, se_dof=dof, replica_means=replica_means, replica_results=reps,
        series=series, steadiness=steadiness, wall_contacts=contacts)


def _wall_contacts(case, val, se) -> dict:
    """The ``wall_contacts`` of the result (:mod:`granmc.dem.cell.layer`), both walls pooled."""
    out = {}
    for k in val:
        if k.startswith("contacts_"):
            name = k[len("contacts_"):]
            v, s = val[k], se[k]
            if np.ndim(v):
                out[name], out[name + "_stderr"] = np.asarray(v, float), np.asarray(s, float)
            else:
                out[name], out[name + "_stderr"] = float(v), float(s)
    ideal = ideal_layer(case.wall_spacing, case.wall_lattice, case.wall_diameter, case.wall_layer)
    out.update(registry_ideal=ideal["registry"], sunk_fraction_ideal=ideal["sunk_fraction"],
               gap_edges=GAP_EDGES.copy(), vrel_edges=VREL_EDGES.copy(),
               contact_time=case.wall_contact().contact_time)
    return out
