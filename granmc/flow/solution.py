"""A discrete plane-Couette solution as a result: the one result type of
every Couette solver, and the steps that turn a solver's unknowns into it.

:class:`CouetteResult` carries the profiles and numbers every Couette solver
returns (:mod:`granmc.flow.couette_plates` between specified plates,
:mod:`granmc.flow.couette_walls` between wall models); :func:`finish` checks a
converged discrete solution (T > 0, below packing, resolved) and builds the
result from it; :func:`check_common` validates the inputs every solver
shares; :func:`with_stderr` propagates a closure's own uncertainty by
re-solving.  Nothing here knows which solver or boundary conditions produced
the solution.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .closures import RHO_P, Closure, ClosureScaling
from .newton import NewtonPolicy, max_log_T_jump
from .discrete import CouetteSystem, ScalingCouetteSystem
from ..errors import ConvergenceError, InputError, WarningRecord
from ..results import Result
from ..theory.inputs import DENSEST_PACKING
from ..theory.state import check_int, check_real
from ..theory.validity import check_profile
from ..names import PATHS

__all__ = ["CouetteResult", "lambda_parameter", "finish", "check_common", "with_stderr",
           "stability_warnings", "multiple_states_warning"]


@dataclass(repr=False)
class CouetteResult(Result):
    """Solution of the plane shear flow (follows :class:`granmc.results.Result`).

    Attributes
    ----------
    S, N, S_over_N : float
        Shear stress S = -P_xz (50), normal stress N (pressure at the bottom
        plate with gravity), their ratio.
    lam : float or None
        lambda of (61), generalised to a scaling closure:
        ``lambda = L^2 [ (S/N)^2/mu_hat - g_hat ] / (2 k_hat)``, evaluated with
        N; ``None`` for a closure without the scaling structure.
    z, u, T, nu, q_z, P_zz : ndarray
        Grid and profiles; q_z = -kappa T' (48) by second-order differences
        (the wall values are the prescribed fluxes).
    iterations : int
        Newton iterations (summed over continuation steps).
    residual : float
        Final max-norm of the scaled residual.
    rho_bar : float or None
        Mean density (gravity: the input for "mean", computed for "full").
    gravity, density :
        G and "mean"/"full" (0 and None without gravity).
    closure, g0, path : str
        Closure name, g0 model name, solver path used ("scaling"/"general").
    stderr : dict
        Propagated closure uncertainty ("S_over_N", "S", "lambda", "T", "u",
        "nu"); empty for a deterministic closure.
    inputs : dict
        The solver inputs.
    warnings : list of WarningRecord
        E.g. ``not-converged`` from an MC closure used with
        ``allow_unconverged=True``, ``multiple-steady-states``.  Empty when all
        is well.
    walls : dict or None
        Wall models (:func:`granmc.flow.couette_walls.solve_couette_walls`):
        ``{"bottom": {...}, "top": {...}}``, each with ``model``, its
        parameters, ``slip``, ``T``, ``nu``, ``shear_stress``, ``energy_flux``.
    nu_mean : float or None
        Gap average of nu (trapezoidal), with wall models.
    branches : list of Branch
        Every steady state found (:mod:`granmc.flow.branches`), densest first,
        with its stability; empty with ``branches="none"``.
    branch_search : dict or None
        What the branch search tried (starts, deflations, iterations).
    """

    S: float
    N: float
    S_over_N: float
    lam: float | None
    z: np.ndarray
    u: np.ndarray
    T: np.ndarray
    nu: np.ndarray
    q_z: np.ndarray
    P_zz: np.ndarray
    iterations: int
    residual: float
    rho_bar: float | None = None
    gravity: float = 0.0
    density: str | None = None
    closure: str = ""
    g0: str = ""
    path: str = ""
    seconds: float = 0.0
    stderr: dict = field(default_factory=dict)
    inputs: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    walls: dict | None = None
    nu_mean: float | None = None
    branches: list = field(default_factory=list)
    branch_search: dict | None = None

    def components(self) -> dict:
        se = self.stderr or {}
        out = {"S": (self.S, se.get("S")), "S_over_N": (self.S_over_N, se.get("S_over_N"))}
        if self.lam is not None:
            out["lambda"] = (self.lam, se.get("lambda"))
        if self.rho_bar is not None:
            out["rho_bar"] = (self.rho_bar, None)
        return out

    def _payload(self) -> dict:
        d = {"S": self.S, "N": self.N, "S_over_N": self.S_over_N, "lambda": self.lam,
             "S_over_N_stderr": self.stderr.get("S_over_N") if self.stderr else None,
             "z": self.z, "u": self.u, "T": self.T, "nu": self.nu, "q_z": self.q_z,
             "P_zz": self.P_zz, "iterations": self.iterations, "residual": self.residual,
             "closure": self.closure, "g0": self.g0, "path": self.path, "seconds": self.seconds}
        if self.gravity:
            d.update(G=self.gravity, density=self.density, rho_bar=self.rho_bar)
        if self.stderr:
            d["stderr"] = {k: v for k, v in self.stderr.items() if k != "S_over_N"}
        if self.walls is not None:
            d.update(walls=self.walls, nu_mean=self.nu_mean)
        if self.branches:
            d["branches"] = [b.to_dict() for b in self.branches]
            d["branch_search"] = self.branch_search
        return d


def lambda_parameter(sc: ClosureScaling, S_over_N: float, gap: float) -> float:
    """lambda of (61) for a scaling closure with constants ``sc``:
    ``gap^2 [ (S/N)^2 / mu_hat - g_hat ] / (2 k_hat)``.  For (40)-(42) this is
    ``(L/sigma)^2 [5 pi/(2 (2+alpha)) (S/N)^2 - 3 (1-e)]``."""
    return gap * gap * (S_over_N ** 2 / sc.mu_hat - sc.g_hat) / (2.0 * sc.k_hat)


def state_refusal(prob, x, policy: NewtonPolicy) -> str:
    """Why the steady-state solver would refuse the solution x of ``prob`` ("" if it
    would not): the checks of :func:`finish` (a positive finite temperature, below
    the g0 model's divergence and the densest packing of spheres, lambda < pi^2,
    resolved on the grid), for the points that a continuation reaches."""
    N = prob.N_of(x) if hasattr(prob, "N_of") else prob.N
    try:
        with np.errstate(all="ignore"):
            _refuse(prob, x, prob.fields(x), policy, N)
    except ConvergenceError as exc:
        return str(exc)
    except ValueError as exc:     # an InputError: nu outside a closure's range
        return f"no physical steady state ({exc})"
    return ""


def _refuse(prob, x, f, policy, N):
    """Raise the ConvergenceError of a solution x (fields f) that the solver refuses;
    return its lambda (None without a scaling closure)."""
    T, nu, S = f["T"], f["nu"], f["S"]
    cl = prob.closure
    if not (np.all(np.isfinite(T)) and np.all(T > 0) and math.isfinite(S)):
        raise ConvergenceError("solver produced a non-positive or non-finite temperature",
                               "no_positive_solution")
    if np.any(nu >= cl.g0.nu_max) or (isinstance(prob, CouetteSystem) and not prob.admissible(x)):
        raise ConvergenceError(f"no solution below the packing limit nu_max = {cl.g0.nu_max:g} "
                               f"of g0 model {cl.g0.name!r}", "packing")
    sc = cl.scaling()
    lam = None if sc is None else float(lambda_parameter(sc, S / N, prob.gap))
    if prob.mode == "none" and lam is not None and lam >= math.pi ** 2 * (1.0 - 1e-9):
        # w'' + (lambda/L^2) w = 0 with the flux data has a positive solution only
        # for lambda < pi^2; a discrete solution beyond that is a grid artefact.
        raise ConvergenceError(
            f"no positive-temperature solution: lambda = {lam:.6g} >= pi^2 = {math.pi**2:.6g}; "
            "the temperature would vanish at the walls (reduce Q or L)",
            "no_positive_solution", lam=lam)
    jump = max_log_T_jump(prob, x)
    if jump > policy.log_T_jump_limit:
        raise ConvergenceError(
            f"under-resolved or no positive-temperature solution: T changes by a factor "
            f"{math.exp(jump):.3g} between neighbouring grid points (min T = {T.min():.3g}); "
            "increase points, or the T > 0 branch does not exist for these data",
            "under_resolved", lam=lam)
    if nu.max() > DENSEST_PACKING:
        # a g0 finite past the densest packing of spheres (Carnahan-Starling) lets the
        # equations continue into states no sphere packing has: not a flow, refused
        raise ConvergenceError(
            f"no physical steady state: nu reaches {nu.max():.4g} at z = {prob.z[int(nu.argmax())]:g}, "
            f"denser than the densest packing of spheres {DENSEST_PACKING:.4f}; a g0 that "
            "diverges at packing (torquato, lun-savage), or a hotter flow (faster walls, a lower "
            "N), stays below it",
            "packing")
    return lam


def finish(prob, x, it, res, policy, *, u0, t0, inputs):
    f = prob.fields(x)
    T, nu, P, S = f["T"], f["nu"], f["P"], f["S"]
    cl = prob.closure
    lam = _refuse(prob, x, f, policy, prob.N)
    mu = cl.shear_viscosity(nu, T)
    kap = cl.conductivity(nu, T)
    w = np.sqrt(T)
    up = S / mu
    u = u0 + np.concatenate([[0.0], np.cumsum(0.5 * prob.h * (up[1:] + up[:-1]))])
    q = -2.0 * kap * w * np.gradient(w, prob.h, edge_order=2)      # -kappa T' = -2 kappa w w'
    if cl.has_density_flux:                                         # - mu_n n'
        q = q - cl.density_conductivity(nu, T) * RHO_P * np.gradient(nu, prob.h, edge_order=2)
    q[0] = -prob.Qb
    q[-1] = prob.Qt
    rho_bar = float(np.dot(prob.quad_w, RHO_P * nu) / prob.gap) if prob.mode == "full" else prob.rho_bar
    return CouetteResult(S=float(S), N=prob.N, S_over_N=float(S / prob.N), lam=lam, z=prob.z, u=u,
                       T=T, nu=nu, q_z=q, P_zz=np.asarray(P, float) * np.ones(prob.n),
                       iterations=int(it), residual=float(res), rho_bar=rho_bar,
                       gravity=prob.gravity, density=None if prob.mode == "none" else prob.mode,
                       closure=cl.name, g0=cl.g0.name,
                       path="scaling" if isinstance(prob, ScalingCouetteSystem) else "general",
                       seconds=time.perf_counter() - t0, inputs=inputs,
                       warnings=list(cl.warnings) + check_profile(
                           prob.z, u, T, nu, e=cl.e, closure=cl.name, g0=cl.g0))


#: the magnitudes of L, |U| and N the solver takes (see check_common)
MAGNITUDE_MIN, MAGNITUDE_MAX = 1e-100, 1e100


def check_common(closure, gap, U, N, points, tol, max_iter, path, policy, branch):
    if branch not in ("dense", "dilute"):
        raise InputError(f"branch must be 'dense' or 'dilute', got {branch!r}")
    if not isinstance(closure, Closure):
        raise InputError(f"closure must be a granmc.flow.closures.Closure, got {type(closure).__name__}")
    # the solver forms squares and products of these (T ~ (U sigma / L)^2 / (1 - e),
    # N L^2, ...): beyond 1e+-100 they over- or underflow double precision
    gap = check_real("L", gap, lo=MAGNITUDE_MIN, hi=MAGNITUDE_MAX)
    U = check_real("U", U, lo=-MAGNITUDE_MAX, hi=MAGNITUDE_MAX)
    N = check_real("N", N, lo=MAGNITUDE_MIN, hi=MAGNITUDE_MAX)
    pts = check_int("points", points, 5, 1_000_001, accept_float=True)
    tol = check_real("tol", tol, lo=0.0, hi=1e-3, lo_open=True)
    mi = check_int("max_iter", max_iter, 1, 10000, accept_float=True)
    if path not in PATHS:
        raise InputError(f"path must be one of {', '.join(PATHS)}, got {path!r}")
    if policy is None:
        policy = NewtonPolicy(tol=tol, max_iter=mi)
    elif not isinstance(policy, NewtonPolicy):
        raise InputError(f"policy must be a NewtonPolicy, got {type(policy).__name__}")
    return gap, U, N, pts, policy


def with_stderr(closure, res: CouetteResult, solve_again) -> CouetteResult:
    """Propagate the closure's uncertainty by re-solving at +-1 stderr of each input."""
    perts = closure.perturbations()
    if not perts:
        return res
    scal = {"S_over_N": "S_over_N", "S": "S", "lambda": "lam"}
    var = {k: 0.0 for k in scal}
    prof = {k: np.zeros_like(res.T) for k in ("T", "u", "nu")}
    for pt in perts:
        plus, minus = solve_again(pt.plus), solve_again(pt.minus)
        for k, attr in scal.items():
            a, b = getattr(plus, attr), getattr(minus, attr)
            if a is not None:
                var[k] += (pt.factor * 0.5 * (a - b)) ** 2
        for k in prof:
            prof[k] += (pt.factor * 0.5 * (getattr(plus, k) - getattr(minus, k))) ** 2
    res.stderr = {k: math.sqrt(v) for k, v in var.items() if not (k == "lambda" and res.lam is None)}
    res.stderr.update({k: np.sqrt(v) for k, v in prof.items()})
    return res


def stability_warnings(branch, control: str) -> list:
    """The records for a returned steady state that is not linearly stable:
    ``marginal-stability`` (the leading eigenvalue zero to rounding) or
    ``unstable-steady-state``; none for a stable one."""
    s0 = branch.leading_eigenvalue
    if branch.stable:
        return []
    if branch.marginal and not getattr(branch, "settled", True) and len(branch.resolution) > 1:
        nums = ", ".join(f"{r:.3g} ({n} points)" for n, r in branch.resolution)
        return [WarningRecord(
            "marginal-stability",
            f"the returned steady state's stability is not settled by grid refinement "
            f"({control} control): the leading Re s is {nums}; no two successive grids agree "
            "on its sign", value=s0.real, limit=0.0)]
    if branch.marginal:
        return [WarningRecord(
            "marginal-stability",
            f"the returned steady state is neutrally stable ({control} control): the leading "
            f"eigenvalue {s0.real:.3g} is zero to rounding ({branch.leading_mode}); a small "
            "change of the data decides", value=s0.real, limit=0.0)]
    return [WarningRecord(
        "unstable-steady-state",
        f"the returned steady state is not linearly stable ({control} control): leading "
        f"eigenvalue {s0.real:.4g} {s0.imag:+.4g}i ({branch.leading_mode})",
        value=s0.real, limit=0.0)]


def multiple_states_warning(branches: list, pick: int, rule: str, control: str) -> WarningRecord:
    """``multiple-steady-states``: how many states the search found, how many
    are stable, and which one is returned by which ``rule``."""
    nstab = sum(b.stable for b in branches)
    return WarningRecord(
        "multiple-steady-states",
        f"{len(branches)} steady states found for these data, {nstab} linearly stable "
        f"({control} control); returned branch {pick} ({rule}, mean nu = "
        f"{branches[pick].nu_mean:.4g}); the others are in result.branches",
        value=len(branches), where={"stable": nstab, "returned": pick})
