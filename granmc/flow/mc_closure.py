"""The Monte Carlo closure ``mc``: the coefficients of (40)-(42) estimated by
the collision integrals (:func:`granmc.integrals.estimator.estimate`), with
their standard errors, which the solver propagates.

An entry of :data:`granmc.names.CLOSURES`; the interface is that of
:class:`granmc.flow.closures.Closure`.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConvergenceError, WarningRecord
from ..names import DEFAULT_MC_RTOL as MC_RTOL_DEFAULT
from ..theory.g0 import get_g0
from ..theory.state import check_real
from .closures import RHO_P, Perturbation, ScalingClosure

__all__ = ["MCClosure"]


class MCClosure(ScalingClosure):
    """Coefficients estimated by the Monte Carlo collision integrals.

    Holds the four dimensionless constants and their standard errors.  Build
    it from the estimator with :meth:`from_estimator`, or directly.

    Parameters
    ----------
    e, alpha : float
        Restitution and anisotropy used by the estimator.
    a_p, a_mu, a_k, a_g : float
        Dimensionless coefficients (see module docstring).
    stderr : dict, optional
        Standard errors with the same keys.
    info : dict, optional
        Estimator metadata (samples, seconds, converged, ...).
    g0, nu_max :
        g0 model of Phi (the MC integrals of (38) are proportional to g0).
    warnings : sequence of WarningRecord, optional
        Carried into every result solved with this closure.
    """

    name = "mc"

    def __init__(self, e: float, alpha: float, a_p: float, a_mu: float, a_k: float, a_g: float,
                 stderr: dict | None = None, info: dict | None = None, *, g0=None, nu_max=None,
                 warnings=()):
        super().__init__(e, alpha, g0=g0, nu_max=nu_max)
        self.a = dict(a_p=check_real("a_p", a_p, lo=0.0, lo_open=True),
                      a_mu=check_real("a_mu", a_mu, lo=0.0, lo_open=True),
                      a_k=check_real("a_k", a_k, lo=0.0, lo_open=True),
                      a_g=check_real("a_g", a_g, lo=0.0))
        se = dict(stderr or {})
        self.stderr = {k: check_real(f"stderr[{k}]", se.get(k, 0.0), lo=0.0) for k in self.a}
        self.info = dict(info or {})
        self.warnings = tuple(warnings)

    @classmethod
    def from_inputs(cls, e: float, *, alpha: float | None = None, g0=None, nu_max=None,
                    **estimator_kw) -> "MCClosure":
        """The closure ``mc`` of :data:`granmc.names.CLOSURES`: :meth:`from_estimator`
        (alpha defaults to 1)."""
        return cls.from_estimator(e, 1.0 if alpha is None else alpha, g0=g0, nu_max=nu_max,
                                  **estimator_kw)

    @classmethod
    def from_estimator(cls, e: float, alpha: float = 1.0, *, rtol: float = MC_RTOL_DEFAULT, seed: int = 0,
                       samples: int | None = None, threads: int | None = None,
                       nu: float = 0.3, T: float = 1.0, shear_rate: float = 0.1,
                       grad_T: float = 0.1, g0=None, nu_max=None,
                       max_samples: int | None = None,
                       allow_unconverged: bool = False) -> "MCClosure":
        """Estimate the coefficients with :func:`granmc.integrals.estimator.estimate`.

        Each coefficient comes from its own estimator run, on independent
        streams (seeds spawned from ``seed``), so that the four are statistically
        independent and the error propagation of the solver (which adds their
        effects in quadrature) is exact to first order:

        * ``a_p = P_zz / (Phi T)`` and ``a_g = gamma / (Phi T^{3/2})`` from two
          runs at rest;
        * ``a_mu = -P_xz / (shear_rate Phi T^{1/2})`` in simple shear ``u_x = shear_rate z``;
        * ``a_k = -q_z / (grad_T Phi T^{1/2})`` with ``T' = grad_T``.

        For the linearised f2 (38) the quotients are state independent (and
        independent of the g0 model, which (38) carries as a factor).

        A run that misses ``rtol`` (stopped by the estimator's sample cap) is
        refused with :class:`ConvergenceError` (reason ``"not_converged"``)
        unless ``allow_unconverged=True``; then the closure carries a
        ``not-converged`` warning into every result.
        """
        from ..integrals.estimator import estimate
        from ..theory.state import FlowState

        e = check_real("e", e, lo=0.0, hi=1.0)
        alpha = check_real("alpha", alpha, lo=0.0)
        shear_rate = check_real("shear_rate", shear_rate, lo=0.0, lo_open=True)
        grad_T = check_real("grad_T", grad_T, lo=0.0, lo_open=True)
        kw = {}
        if samples is not None:
            kw["samples"] = samples
        elif rtol is not None:
            kw["rtol"] = rtol
        if threads is not None:
            kw["threads"] = threads
        if max_samples is not None:
            kw["max_samples"] = max_samples
        seeds = [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(4)]
        g0_model = get_g0(g0, nu_max)
        rest = FlowState(nu=nu, e=e, alpha=alpha, T=T, g0=g0_model)
        shear = FlowState.simple_shear(nu, e, alpha=alpha, T=T, G=shear_rate, g0=g0_model)
        cond = FlowState(nu=nu, e=e, alpha=alpha, T=T, grad_T=[0.0, 0.0, grad_T], g0=g0_model)
        # tilted MC: the perturbation factors assume normal (not t-distributed) SEs, and
        # the numbers stay those of 0.2.0.dev0 (the estimator's own default is auto)
        runs = [estimate(st, seed=sd, sampler="tilted", **kw)
                for st, sd in zip((rest, rest, shear, cond), seeds)]
        rp, rg, rm, rk = runs
        F = RHO_P * g0_model.nu2g0(rest.nu)
        sT = math.sqrt(rest.T)
        a = dict(a_p=rp.P[2, 2] / (F * rest.T), a_mu=-rm.P[0, 2] / (shear_rate * F * sT),
                 a_k=-rk.q[2] / (grad_T * F * sT), a_g=rg.gamma / (F * rest.T * sT))
        se = dict(a_p=rp.P_stderr[2, 2] / (F * rest.T), a_mu=rm.P_stderr[0, 2] / (shear_rate * F * sT),
                  a_k=rk.q_stderr[2] / (grad_T * F * sT), a_g=rg.gamma_stderr / (F * rest.T * sT))
        converged = all(r.converged for r in runs)
        info = dict(samples=sum(r.samples for r in runs), seconds=sum(r.seconds for r in runs),
                    rtol=rtol, seed=seed, nu=rest.nu, T=rest.T, converged=converged)
        warns = []
        if not converged:
            msg = (f"the Monte Carlo coefficients missed rtol={rtol:g} (estimator stopped at "
                   "its sample cap)")
            if not allow_unconverged:
                raise ConvergenceError(msg + "; pass allow_unconverged=True to use them anyway",
                                       "not_converged")
            warns.append(WarningRecord("not-converged", msg, limit=rtol))
        return cls(e, alpha, stderr={k: float(v) for k, v in se.items()}, info=info,
                   g0=g0_model, warnings=warns, **{k: float(v) for k, v in a.items()})

    def with_coefficients(self, **a) -> "MCClosure":
        """A copy with some coefficients replaced (for error propagation)."""
        d = dict(self.a)
        d.update(a)
        return MCClosure(self.e, self.alpha, stderr=self.stderr, info=self.info, g0=self.g0,
                         warnings=self.warnings, **d)

    def perturbations(self) -> list:
        """+-1 stderr in each coefficient (the minus side clipped at half the value)."""
        out = []
        for key, se in self.stderr.items():
            if se <= 0:
                continue
            a = self.a[key]
            lo = max(a - se, 0.5 * a)
            out.append(Perturbation(key, se, self.with_coefficients(**{key: a + se}),
                                    self.with_coefficients(**{key: lo}),
                                    factor=2.0 * se / ((a + se) - lo)))
        return out
