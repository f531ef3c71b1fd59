"""Monte Carlo estimates of the collision integrals P (28), q (30), gamma (32).

Data flow: :class:`~granmc.theory.state.FlowState` -> :func:`~granmc.theory.f2.pair_model`
-> sampler kernels (:mod:`granmc.integrals.samplers`, :mod:`granmc.integrals.qmc`)
-> the Monte Carlo engine (:mod:`granmc.integrals.engine`: chunked streams, sums,
standard errors, stopping, threads, progress) -> this module, which chooses the
sampler and the integrals a case needs and reports an :class:`Estimate`, with
the closed forms (40)-(42) and the z-score of every component.

Randomness: one ``seed`` in; chunk ``j`` of ``CHUNK`` samples draws from its own
stream (:mod:`granmc.integrals.engine`), so a seed gives bit-identical numbers
for any thread count.

Warnings.  Every :class:`Estimate` has a ``warnings`` list of
:class:`~granmc.errors.WarningRecord` (empty when all is well); each record is
also issued as a Python warning of its class:

* ``not-converged`` (:class:`~granmc.errors.ConvergenceWarning`): an ``rtol``
  run stopped on ``max_samples``; value = achieved max relative SE, limit = rtol;
* ``negative-weight`` (:class:`~granmc.errors.NegativeWeightWarning`): f2 < 0
  at more than 1e-3 of the collisions; value = that fraction, limit = 1e-3;
* ``ignored-input`` (:class:`~granmc.errors.IgnoredInputWarning`): a non-zero
  ``grad_nu`` with the linear f2 (38), from which the density gradient drops out.

z-scores.  ``z = (MC - closed form)/SE``.  For the MC samplers it is
asymptotically standard normal.  For ``rqmc`` the SE comes from 16 scramblings,
so the raw ratio follows a Student t with 15 degrees of freedom; the reported z
is its *normal-equivalent*, sign(t) Phi^-1(F_15(|t|)) (:func:`normal_equivalent_z`),
so every reported z reads on the same N(0, 1) scale; ``Estimate.z_dof`` says 15
(``None`` for MC).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import samplers as _s
from .._numba import compile_seconds
from ..errors import (ConvergenceWarning, IgnoredInputWarning, InputError, NegativeWeightWarning,
                      WarningRecord, issue)
from ..names import (DEFAULT_MAX_SAMPLES, DEFAULT_SAMPLER, DEFAULT_SAMPLES, SAMPLER_CHOICES,
                     SAMPLER_FAMILY, SAMPLERS)
from ..results import NOUT, OUTPUT_NAMES, Result, flatten, sym_to_tensor
from ..theory.closed_forms import ClosedForm, closed_form
from ..theory.f2 import PairModel, pair_model
from ..theory.state import FlowState, check_int
from ..theory.validity import check_state
from . import engine
from .engine import CHUNK, ChunkedMC, Sampling, combine, max_rel, stop_rule
from .planning import SPLIT_SAMPLERS, Method, TermPlan, resolve_method
from .rng import chunk_states

__all__ = ["estimate", "Estimate", "SAMPLERS", "SAMPLER_CHOICES", "CHUNK", "GROUP_CHUNKS",
           "stop_rule", "normal_equivalent_z"]

# the cut of the estimator's kernel calls (granmc.integrals.engine), read each
# time an estimate makes its integrals, so that its runs can be cut finer
# apart from other engine users; no number depends on it
# (tests/test_estimate_bitident.py)
GROUP_CHUNKS = engine.GROUP_CHUNKS
THREAD_CHUNKS = engine.THREAD_CHUNKS
RQMC_SCRAMBLINGS = 16
RQMC_ORDER = 1.0   # SE ~ N^-order of rqmc's slowest component, P_xz; see docs/performance.md
DEFAULT_BATCH = 1 << 18            # first batch of rtol/time_budget runs, unless auto picks one
# split samplers whose run without the grad-T part tallies the negative weights aside
_SIDE_TALLY = SAMPLER_FAMILY.with_tag("side-tally")
_KIND = {"plain": _s.KIND_PLAIN, "importance": _s.KIND_IMPORTANCE, "symmetric": _s.KIND_SYMMETRIC,
         "tilted": _s.KIND_SYMMETRIC}
_TERMS = {"plain": {}, "importance": {}, "symmetric": {"iso": True},
          "tilted": {"iso": True, "tilt": True}}
NEGATIVE_WEIGHT_WARN = 1e-3


def _flat(cf: ClosedForm) -> np.ndarray:
    return flatten(cf.P, cf.q, cf.gamma)


def normal_equivalent_z(t, dof: int | None):
    """Map a Student-t variate with ``dof`` degrees of freedom to the standard
    normal variate with the same tail probability, keeping the sign:
    z = sign(t) Phi^-1(F_dof(|t|)), computed from the survival functions
    (accurate far in the tails).  ``dof=None`` returns ``t`` unchanged.
    Monotone in t; tends to t as dof -> infinity; +-inf stays +-inf."""
    t = np.asarray(t, dtype=float)
    if dof is None:
        return t
    # scipy.special, not scipy.stats (~1 s to import): t.sf(x, dof) is
    # stdtr(dof, -x) and norm.isf(p) is -ndtri(p) in scipy.stats itself
    # (tests/test_startup.py checks the identity against scipy.stats)
    from scipy.special import ndtri, stdtr
    with np.errstate(invalid="ignore"):
        z = np.sign(t) * (0.0 - ndtri(stdtr(dof, -np.abs(t))))
    return np.where(t == 0, 0.0, z)


@dataclass(frozen=True, repr=False)
class Estimate(Result):
    """A Monte Carlo estimate with its uncertainty and the closed-form comparison.

    Follows :class:`granmc.results.Result`: ``components()`` gives
    ``{name: (value, stderr)}`` in :data:`~granmc.results.OUTPUT_NAMES` order,
    ``inputs`` the state (``FlowState.as_dict``, g0 name and nu_max included),
    ``warnings`` the :class:`~granmc.errors.WarningRecord` list and
    ``to_dict()`` a JSON-ready dict.

    Attributes
    ----------
    P, P_stderr : (3, 3) ndarray
        Collisional pressure tensor (28) and its standard error.
    q, q_stderr : (3,) ndarray
        Collisional energy flux (30) and its standard error.
    gamma, gamma_stderr : float
        Collisional dissipation rate (32) and its standard error.
    closed_form : ClosedForm
        Eqs (40)-(42) at the same state (meaningful for ``f2="linear"``).
    z : dict
        ``{"P": 3x3, "q": 3, "gamma": float}``: (MC - closed form) / SE, on the
        N(0, 1) scale (for ``rqmc`` the normal-equivalent of the t_15 ratio, see
        ``z_dof``).  A component that is zero by symmetry and exactly zero in
        both has z = 0.
    samples : int
        Samples used (for the linear-response sampler: summed over its terms).
    seed, sampler, f2 : as used.
    seconds : float
        Wall time of the sampling, without ``compile_seconds``.
    compile_seconds : float
        Time numba spent compiling kernels during the call (0 when every kernel
        was already compiled or loaded from numba's cache; the first run on a
        machine compiles them once).
    stop_reason : str
        ``"samples"``, ``"rtol"``, ``"time_budget"`` or ``"max_samples"`` (the
        cap was hit first; for an ``rtol`` run the target was *not* reached).
    converged : bool
        False only when an ``rtol`` target was asked for and not reached
        (then ``warnings`` holds a ``not-converged`` record).
    negative_weight_fraction : float
        Fraction of the collisions (weighted by their rate (k.c12)_+) at which the
        pair-distribution weight is negative (for ``rqmc`` tallied over every
        QMC point, or from a side run of 2^16 tilted MC samples when the points
        lack xibar).
    rel_stderr : float
        Largest ``SE/|estimate|`` over the components not zero by symmetry.
    warnings : list of WarningRecord
        Empty when all is well (module docstring lists the codes).
    z_dof : int or None
        Degrees of freedom of the raw (MC - closed form)/SE ratio: 15 for
        ``rqmc`` (its z are normal-equivalents), ``None`` for MC (asymptotically normal).
    method : Method
        The sampler run and why (:func:`granmc.integrals.planning.resolve_method`).
    plan : TermPlan
        The parts of W and the outputs computed, and why
        (:func:`granmc.integrals.planning.plan_terms`).
    """

    P: np.ndarray
    P_stderr: np.ndarray
    q: np.ndarray
    q_stderr: np.ndarray
    gamma: float
    gamma_stderr: float
    closed_form: ClosedForm
    z: dict
    samples: int
    seed: int
    seconds: float
    sampler: str
    f2: str
    stop_reason: str
    converged: bool
    negative_weight_fraction: float
    rel_stderr: float
    state: FlowState = field(repr=False)
    warnings: list = field(default_factory=list)
    z_dof: int | None = None
    compile_seconds: float = 0.0
    method: Method | None = field(default=None, repr=False, compare=False)
    plan: TermPlan | None = field(default=None, repr=False, compare=False)

    @property
    def inputs(self) -> dict:
        """The state's inputs, named as the flags and scene keys (``mass``, not ``m``)."""
        d = self.state.as_dict()
        d["mass"] = d.pop("m")
        return d

    def components(self) -> dict:
        v, se, _ = self.flat()
        return {name: (float(a), float(b)) for name, a, b in zip(OUTPUT_NAMES, v, se)}

    def flat(self):
        """(values, stderrs, closed) as length-10 arrays in ``OUTPUT_NAMES`` order."""
        v = flatten(self.P, self.q, self.gamma)
        se = flatten(self.P_stderr, self.q_stderr, self.gamma_stderr)
        return v, se, _flat(self.closed_form)

    def table(self) -> str:
        """Readable table: component, MC +- SE, closed form, z."""
        v, se, cf = self.flat()
        z = normal_equivalent_z(_zscores(v, se, cf), self.z_dof)
        lines = [f"{'component':<10} {'MC estimate':>14} {'+- SE':>11} {'closed form':>14} {'z':>7}"]
        for name, a, b, c, zz in zip(OUTPUT_NAMES, v, se, cf, z):
            if np.isnan(a) and np.isnan(b):       # an output the run was not asked for
                lines.append(f"{name:<10} {'not requested':>26} {c:>14.7g} {'':>7}")
                continue
            lines.append(f"{name:<10} {a:>14.7g} {b:>11.3g} {c:>14.7g} {zz:>7.2f}")
        lines.append(f"samples {self.samples}  sampler {self.sampler}  f2 {self.f2}  seed {self.seed}  "
                     f"seconds {self.seconds:.3f}"
                     + (f" (+ compile {self.compile_seconds:.1f})" if self.compile_seconds else "")
                     + f"  stop {self.stop_reason}  "
                     f"max rel SE {self.rel_stderr:.3g}  negative-weight fraction "
                     f"{self.negative_weight_fraction:.3g}")
        return "\n".join(lines)

    def _payload(self) -> dict:
        cf = self.closed_form
        return {
            "P": self.P.tolist(), "P_stderr": self.P_stderr.tolist(),
            "q": self.q.tolist(), "q_stderr": self.q_stderr.tolist(),
            "gamma": self.gamma, "gamma_stderr": self.gamma_stderr,
            "closed_form": {"P": cf.P.tolist(), "q": cf.q.tolist(), "gamma": cf.gamma},
            "z": {"P": np.asarray(self.z["P"]).tolist(), "q": np.asarray(self.z["q"]).tolist(),
                  "gamma": self.z["gamma"]},
            "samples": self.samples, "seed": self.seed, "seconds": self.seconds,
            "compile_seconds": self.compile_seconds,
            "sampler": self.sampler, "f2": self.f2, "stop_reason": self.stop_reason,
            "converged": self.converged, "rel_stderr": self.rel_stderr,
            "negative_weight_fraction": self.negative_weight_fraction,
            "z_dof": self.z_dof,
            "z_kind": "normal" if self.z_dof is None else "normal-equivalent of t",
        }


def _zscores(v, se, cf):
    d = v - cf
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(se > 0, d / np.where(se > 0, se, 1.0), np.where(d == 0, 0.0, np.sign(d) * np.inf))
    return z


class _Accumulator(ChunkedMC):
    """One collision integral on the engine: sampler ``kind`` on ``model``
    with the parts of W in ``terms`` (:func:`granmc.integrals.samplers.run_chunks`),
    streams from chunk index ``stream`` on; ``negs`` is the collision-rate-weighted
    negative-weight tally (W < 0, all)."""

    def __init__(self, model: PairModel, kind: int, seed: int, stream: int, terms: dict):
        self.model, self.kind, self.terms = model, kind, terms
        super().__init__(self._chunks, seed, stream, nout=NOUT, ntally=2,
                         group_chunks=GROUP_CHUNKS, thread_chunks=THREAD_CHUNKS)

    def _chunks(self, states, counts):
        return _s.run_chunks(states, counts, self.kind, self.model, **self.terms)

    @property
    def negs(self) -> np.ndarray:
        return self.tally


class _RQMCAccumulator:
    """Randomized QMC (:class:`granmc.integrals.qmc.RQMCRun`): ``run(n)`` extends every
    scrambling to the smallest 2**m points that make at least n more in all."""

    order = RQMC_ORDER                # measured for P_xz, see granmc/integrals/qmc.py
    # one doubling per adaptive step: an extension evaluates only the new points,
    # so a step costs nothing the next one would not, while a predicted jump of
    # two doublings overshot by 2x whenever the prediction from 2^12 points
    # (order 1.0) landed just past a power of two (docs/performance.md)
    max_growth = 2

    def __init__(self, model: PairModel, seed: int, n_scramble: int = RQMC_SCRAMBLINGS, **terms):
        from .qmc import RQMCRun
        self.model, self.seed = model, seed
        self._run = RQMCRun(model, n_scramble=n_scramble, seed=seed, **terms)
        self.negs = np.zeros(2)
        self.tick = None

    @property
    def n(self) -> int:
        return self._run.points

    def _m_after(self, nsamples: int) -> int:
        from .qmc import M_MIN
        ns = self._run.n_scramble
        want = max(self.n + nsamples, ns << M_MIN)
        return max(M_MIN, math.ceil(math.log2(want / ns)))

    def points_after(self, nsamples: int) -> int:
        """The point count after :meth:`run` (``nsamples``): 16 x 2^m."""
        return self._run.n_scramble << self._m_after(nsamples)

    def first_batch_within(self, nsamples: int, max_samples: int) -> int:
        """The first batch, ``nsamples`` rounded down where rounding it up to
        16 x 2^m would pass ``max_samples`` (a cap is honoured, never rounded
        past); InputError when even the smallest run, 16 x 2^M_MIN, passes it."""
        from .qmc import M_MIN
        ns = self._run.n_scramble
        if self.points_after(nsamples) <= max_samples:
            return nsamples
        if max_samples < ns << M_MIN:
            raise InputError(f"max_samples must be >= {ns << M_MIN} with sampler rqmc (its smallest "
                             f"run, {ns} scramblings x 2^{M_MIN} points), got {max_samples}")
        return ns << int(math.floor(math.log2(max_samples / ns)))

    def run(self, nsamples: int) -> None:
        from .qmc import M_MAX
        ns = self._run.n_scramble
        m = self._m_after(nsamples)
        if m > M_MAX:
            raise InputError(f"rqmc: more than {ns} x 2^{M_MAX} points requested")
        self._run.extend(m, tick=self.tick)
        tally = self._run.negative_tally
        if tally is not None:
            self.negs = tally
        elif self.negs[1] == 0:
            # the points lack xibar (grad T term not run): a side run tallies W
            self.negs = _negative_tally(self.model, self.seed)

    def mean_se(self):
        return self._run.result()


def _negative_tally(model: PairModel, seed: int) -> np.ndarray:
    """Negative-weight tally of the whole W from a short tilted MC run (4 x 2^14
    samples) on streams disjoint from every MC run: for samplers or term plans
    whose own runs do not draw every variable W needs."""
    st = chunk_states(seed, 1 << 50, 4)
    _, _, negs = _s.run_chunks(st, np.full(4, 1 << 14), _s.KIND_SYMMETRIC, model,
                               tilt=True, count=True)
    return negs.sum(axis=0)


def _check_count(name, v, lo=1):
    return None if v is None else check_int(name, v, lo, accept_float=True)


def _check_request(sampler, samples, rtol, time_budget, max_samples, batch, seed):
    """The accuracy inputs checked, with the default count when no target is given."""
    if sampler not in SAMPLER_CHOICES:
        raise InputError(f"sampler must be one of {SAMPLER_CHOICES}, got {sampler!r}")
    modes = sum(x is not None for x in (samples, rtol, time_budget))
    if modes > 1:
        raise InputError("give at most one of samples, rtol, time_budget")
    samples = _check_count("samples", samples, lo=2)
    max_samples = _check_count("max_samples", max_samples, lo=2)
    batch = _check_count("batch", batch, lo=2)
    if rtol is not None:
        rtol = float(rtol)
        if not (math.isfinite(rtol) and 0 < rtol < 1):
            raise InputError(f"rtol must be in (0, 1), got {rtol}")
    if time_budget is not None:
        time_budget = float(time_budget)
        if not (math.isfinite(time_budget) and time_budget > 0):
            raise InputError(f"time_budget must be > 0 seconds, got {time_budget}")
    seed = check_int("seed", seed, 0, accept_float=True)
    if modes == 0:
        samples = DEFAULT_SAMPLES
    return samples, rtol, time_budget, max_samples, batch, seed


def estimate(state: FlowState, *, samples: int | None = None, rtol: float | None = None,
             time_budget: float | None = None, max_samples: int = DEFAULT_MAX_SAMPLES,
             seed: int = 0, threads: int | None = None, sampler: str | None = None,
             f2: str = "linear", batch: int | None = None, outputs=None,
             progress: bool | Callable[[int, int | None], None] = False) -> Estimate:
    """Monte Carlo estimate of P (28), q (30) and gamma (32) for ``state``.

    Parameters
    ----------
    state : FlowState
        nu, e, alpha, T, the velocity gradient L[i][j] = du_i/dx_j, grad T,
        grad nu (exact f2 only) and the g0 model.
    samples : int, optional
        Fixed sample count.  Exactly one of ``samples``, ``rtol``, ``time_budget``
        may be given; with none, ``samples = 2**22`` (:data:`granmc.names.DEFAULT_SAMPLES`).
    rtol : float, optional
        Sample batch by batch until every component that is not zero by
        symmetry has ``SE/|estimate| <= rtol``, or ``max_samples`` is reached
        (then ``converged`` is False and ``stop_reason == "max_samples"``).
    time_budget : float, optional
        Sample batch by batch for about this many seconds.
    max_samples : int
        Cap for ``rtol`` and ``time_budget`` runs.
    seed : int
        Non-negative; the single seed of every random stream.
    threads : int, optional
        numba threads for this call (default: all).  Does not change the
        numbers, and numba's thread count is restored on return.
    sampler : {"plain", "importance", "symmetric", "tilted", "linear-response", "rqmc", "auto"}, optional
        Default ``"auto"``, as on the command line.  ``"auto"`` picks the sampler
        that reaches the accuracy asked fastest with a calibrated error bar
        (:func:`granmc.integrals.planning.choose_sampler`), and its first batch.
        See :mod:`granmc.integrals.samplers`: ``tilted`` is ``symmetric`` with the
        relative speed drawn from g^4 exp(-g^2/4); ``linear-response`` estimates
        the isotropic, velocity-gradient and temperature-gradient parts of (38)
        as separate tilted integrals (only those the case has); ``rqmc`` is
        randomized quasi-Monte Carlo on the tilted integrand (scrambled Sobol'
        points, 16 scramblings, SE from their spread; ``samples`` is rounded up
        to 16 x 2^m).
    f2 : {"linear", "exact"}
        Pair distribution (38) or (37).  The exact model has its own sampler
        (k first, then the Maxwellians at the particle centres), selected by
        ``sampler="plain"`` or the default.
    batch : int, optional
        First batch size for ``rtol``/``time_budget`` runs (default 2**18, or the
        first batch ``"auto"`` chose with the sampler).
    outputs : list of str, optional
        Outputs to compute (names of :data:`granmc.results.OUTPUT_NAMES`, or
        ``"P"``/``"q"``); default all.  Only the parts of W those outputs need
        are computed (:func:`granmc.integrals.planning.plan_terms`), only they
        enter the ``rtol`` stop rule, and the others are NaN.
    progress : bool or callable, optional
        ``True``: a progress bar (tqdm) on stderr, only if stderr is a terminal
        and only once the sampling has run for
        :data:`granmc.integrals.engine.PROGRESS_DELAY` seconds.
        A callable is called as ``progress(done, total)`` after every kernel
        call (samples so far; the fixed sample count, or ``None`` for ``rtol``
        and ``time_budget`` runs).  Default off.

    Returns
    -------
    Estimate
        With ``warnings`` (a list of :class:`~granmc.errors.WarningRecord`,
        empty when all is well) and ``inputs`` (the state, g0 model included).

    Warns
    -----
    ConvergenceWarning
        ``rtol`` not reached within ``max_samples`` (record ``not-converged``).
    NegativeWeightWarning
        f2 < 0 at more than 1e-3 of the collisions (record ``negative-weight``).
    IgnoredInputWarning
        ``state.grad_nu != 0`` with ``f2="linear"`` (record ``ignored-input``).

    Notes
    -----
    A long run is cut into kernel calls of :data:`GROUP_CHUNKS` chunks (rqmc:
    ``granmc.integrals.qmc.GROUP_POINTS`` points) that return to Python in
    between (:mod:`granmc.integrals.engine`), so Ctrl-C (``KeyboardInterrupt``)
    stops it within about a second; the cut changes no number.  Kernel compilation (first run on a machine) is
    timed apart in ``compile_seconds``; :func:`granmc._numba.set_compile_callback`
    announces it.

    g0 is the model ``state.g0`` carries; it enters through the scale factors
    of :func:`~granmc.theory.f2.pair_model` and the closed forms alike.
    """
    if not isinstance(state, FlowState):
        raise TypeError("state must be a granmc.FlowState")
    c_start = compile_seconds()
    sampler = DEFAULT_SAMPLER if sampler is None else sampler
    samples, rtol, time_budget, max_samples, batch, seed = _check_request(
        sampler, samples, rtol, time_budget, max_samples, batch, seed)
    model = pair_model(state, f2)
    if f2 == "exact" and sampler not in ("plain", "auto"):
        raise InputError(f"the exact f2 (37) supports only the plain sampler, got {sampler!r}")
    method, plan = resolve_method(model, sampler, samples=samples, rtol=rtol,
                                  time_budget=time_budget, outputs=outputs, max_samples=max_samples)
    sampler = method.sampler
    records = []
    if f2 == "linear" and np.any(state.grad_nu != 0.0):
        records.append(issue(WarningRecord(
            "ignored-input", "grad_nu has no effect with the linear f2 (38): the density gradient "
            "drops out of it; use f2='exact' (37) for its effect"), IgnoredInputWarning))
    accs, side_tally = _integrals(model, sampler, seed, plan)
    scale = np.array([model.scale_P] * 6 + [model.scale_q] * 3 + [model.scale_gamma])
    with Sampling(threads, progress, samples, label="granmc estimate") as run:
        stop = run.sample(accs, samples=samples, rtol=rtol, time_budget=time_budget,
                          max_samples=max_samples, batch=batch or method.batch or DEFAULT_BATCH,
                          active=plan.active, scale=scale)
        side = _negative_tally(model, seed) if side_tally else 0.0

    v, se = combine(accs)
    v, se = v * scale, se * scale
    v[~plan.requested] = np.nan        # not requested: not computed, never reported as a number
    se[~plan.requested] = np.nan
    cf = closed_form(state)
    _check_finite(state, v, se, cf, plan.requested)
    rel = max_rel(v, se, plan.active)
    n_total = sum(a.n for a in accs)
    negfrac = _negative_fraction(sum(a.negs for a in accs) + side, records)
    converged = not (rtol is not None and stop == "max_samples")
    if not converged:
        need = ""
        if math.isfinite(rel) and rel > rtol:      # the law the adaptive run steps by
            n_need, order = engine.projected_samples(accs, n_total, rel, rtol)
            need = f"; about {n_need:.2g} samples would reach it (SE ~ N^-{order:g})"
        records.append(issue(WarningRecord(
            "not-converged", f"rtol {rtol:g} not reached within max_samples {max_samples}: "
            f"max relative SE {rel:.3g} after {n_total} samples{need}", value=rel, limit=rtol),
            ConvergenceWarning))
    if samples is not None and sampler == "rqmc" and n_total != int(samples):
        records.append(issue(WarningRecord(
            "samples-rounded", f"rqmc runs {RQMC_SCRAMBLINGS} scramblings x 2^m points: samples "
            f"{int(samples)} became {n_total}", value=n_total, limit=int(samples)),
            IgnoredInputWarning))
    # the validity report of the state (granmc.theory.validity: dense, dilute, strong-gradient)
    records += check_state(state, closure="closed", outputs=outputs, f2=f2)
    z_dof = RQMC_SCRAMBLINGS - 1 if sampler == "rqmc" else None
    z = normal_equivalent_z(_zscores(v, se, _flat(cf)), z_dof)
    return Estimate(
        P=sym_to_tensor(v[:6]), P_stderr=sym_to_tensor(se[:6]), q=v[6:9].copy(),
        q_stderr=se[6:9].copy(), gamma=float(v[9]), gamma_stderr=float(se[9]),
        closed_form=cf, z={"P": sym_to_tensor(z[:6]), "q": z[6:9], "gamma": float(z[9])},
        samples=int(n_total), seed=seed, seconds=run.seconds, sampler=sampler, f2=f2,
        stop_reason=stop, converged=converged, negative_weight_fraction=negfrac,
        rel_stderr=rel, state=state, warnings=records, z_dof=z_dof,
        compile_seconds=compile_seconds() - c_start, method=method, plan=plan)


def _integrals(model: PairModel, sampler: str, seed: int, plan: TermPlan):
    """The integrals (engine terms) of a run, and whether a side run must tally
    the negative weights (a split run without the grad-T part cannot)."""
    side_tally = (sampler in _SIDE_TALLY
                  and model.has_temperature_gradient and not plan.use_T)
    if model.kind == "exact":
        return [_Accumulator(model, _s.KIND_EXACT, seed, 0, {})], side_tally
    if sampler == "linear-response":
        return _linear_response_terms(model, seed, plan), side_tally
    if sampler == "rqmc":
        return [_RQMCAccumulator(model, seed, iso=plan.iso, use_L=plan.use_L,
                                 use_T=plan.use_T)], side_tally
    terms = _TERMS[sampler]
    if sampler in SPLIT_SAMPLERS:
        # the split is exact sample by sample: compute only the parts of W the
        # requested outputs receive
        terms = dict(terms, iso=plan.iso, use_L=plan.use_L, use_T=plan.use_T,
                     count=not side_tally)
    return [_Accumulator(model, _KIND[sampler], seed, 0, terms)], side_tally


def _check_finite(state: FlowState, v, se, cf: ClosedForm, req) -> None:
    if not (np.all(np.isfinite(v[req])) and np.all(np.isfinite(se[req]))
            and np.all(np.isfinite(_flat(cf)))):
        raise InputError("the collision integrals overflow float64 for these inputs "
                         f"(nu={state.nu:g}, T={state.T:g}, sigma={state.sigma:g}, m={state.m:g}, "
                         f"max|grad_u|={np.max(np.abs(state.grad_u)):g}); rescale the units")


def _negative_fraction(negs: np.ndarray, records: list) -> float:
    """The rate-weighted fraction of collisions with f2 < 0 (a record above
    :data:`NEGATIVE_WEIGHT_WARN`)."""
    if negs[1] == 0:
        raise InputError("no impending collision (k . c12 > 0) was sampled: at these gradients "
                         "f2 has (numerically) no collisions; the integrals are not defined")
    negfrac = float(negs[0] / negs[1])
    if negfrac > NEGATIVE_WEIGHT_WARN:
        records.append(issue(WarningRecord(
            "negative-weight",
            f"pair-distribution weight negative at {negfrac:.2%} of collisions: f2 is unphysical "
            f"at these inputs (a first-order term of (38) is not small: sigma |grad u| / T^(1/2), "
            f"alpha times it, or sigma |grad T| / T)",
            value=negfrac, limit=NEGATIVE_WEIGHT_WARN), NegativeWeightWarning))
    return negfrac


def _linear_response_terms(model: PairModel, seed: int, plan):
    """One accumulator per term of W the plan needs: isotropic, grad u, grad T
    (:func:`granmc.integrals.planning.plan_terms`).

    Each term uses its own block of chunk streams, so the terms are independent
    and their variances add."""
    # negative weights are tallied in one run only: the grad-T run if there is
    # one (it draws xibar, which W needs), else the first run -- or, when the
    # case has grad T but the plan drops that term, a side run (``estimate``)
    terms = []
    if plan.iso:
        terms.append(dict(iso=True, use_L=False, use_T=False, tilt=True, count=False))
    if plan.use_L:
        terms.append(dict(iso=False, use_L=True, use_T=False, tilt=True, count=False))
    if plan.use_T:
        terms.append(dict(iso=False, use_L=False, use_T=True, tilt=True, count=True))
    elif not model.has_temperature_gradient:
        terms[0]["count"] = True
    return [_Accumulator(model, _s.KIND_SYMMETRIC, seed, i << 40, t) for i, t in enumerate(terms)]
