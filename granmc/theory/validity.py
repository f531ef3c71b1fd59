"""Where the theory stops holding: the validity report of a state or a profile.

Every check returns a list of :class:`~granmc.errors.WarningRecord` (empty when
the theory holds) with ``code``, ``message``, ``value`` and ``limit``; along a
profile ``where = {"z": ...}`` is the worst point.  The estimator adds the
codes ``negative-weight`` and ``not-converged`` itself; this module adds:

``dense``
    nu >= ``DENSE_NU`` = 0.64 (random close packing of equal spheres) anywhere,
    or nu at or past the validity limit ``nu_max`` of the g0 model in use
    (:mod:`granmc.theory.g0`), whichever is lower.  There g0 and the binary-
    collision picture of J&S lose their meaning; nu > 0.74 (face-centred cubic
    packing) is impossible for spheres.  value = max nu, limit = min(0.64, nu_max).

``dilute``
    The streaming (kinetic) pressure rho T, which J&S neglect, against the
    collisional pressure 2 (1+e) rho nu g0 T of (40): their ratio is
    1 / (2 (1+e) nu g0(nu)).  Flagged when it exceeds ``DILUTE_RATIO`` = 0.25
    anywhere and the closure is collisional (``COLLISIONAL`` : the J&S closed
    forms, their Monte Carlo estimate, Lun's collisional part); the full Lun
    et al. (1984) closure (``--closure lun``) carries the streaming terms.
    value = the largest ratio, limit = 0.25.

``strong-gradient``
    The linear f2 (38) departs from the exact (37) by more than 1%.  The
    thresholds are the measurements of ``docs/exact_vs_linear.md`` (deterministic
    quadrature of both, ``benchmarks/exact_vs_linear.py``), the measure of the
    velocity gradient being s = sigma ||L||_F / T^(1/2) (Frobenius norm; the
    shear rate G for simple shear):

    * simple shear (L L = 0: every Couette profile): 1% on P_zz, P_xx, gamma at
      s = 0.318 (``STRONG_SHEAR`` = 0.32); P_xz follows at 0.56, q_z at 0.40;
    * any other velocity gradient: the smallest threshold measured over the
      shapes of that benchmark's check (``docs/exact_vs_linear.md``, "Other
      velocity gradients"): pure dilatation, 1% on gamma at s = 0.133
      (``STRONG_GENERAL`` = 0.133; planar extension 0.219, axisymmetric extension 0.198);
    * with a temperature gradient and q among the outputs: (37) has a heat-flux
      component q_x proportional to G tau that (38) lacks; |q_37 - q_38| / |q_37|
      = 0.29 s independently of |grad T| (measured for tau = 0.01 ... 1.9), so
      1% at s = 0.0345 (``STRONG_SHEAR_Q``);
    * the temperature gradient alone: (37) equals (38) to rounding for every
      tau = sigma |grad T| / T < 2 (measured), so there is no 1% threshold; the
      limit is tau = 2 (``STRONG_GRAD_T``), where T would be <= 0 at a particle
      centre and (37) itself does not exist.

    value = the measure, limit = its threshold; along a profile the worst ratio.

``inelastic``
    e < ``INELASTIC_E`` = 0.85.  The closed forms (40)-(42) and the Lun
    closures are first order in 1 - e, and the Maxwellian f1 (35) and the
    pair distribution (36) hold only near e = 1 (J&S, section 7).  The
    threshold is measured, in homogeneous shear against the Enskog DSMC (the
    error budget of ``docs/dsmc.md``, ``scripts/error_budget.py``): the full
    Lun et al. (1984) closure, the most complete of them, misses T by 2-4 % at
    e = 0.95, 6-11 % at 0.9, 13-22 % at 0.8 and 39-77 % at 0.5 (nu 0.1-0.5),
    so 10 % is crossed near e = 0.85.  The Garzó-Dufty closure
    (``NAVIER_STOKES_ANY_E``) is exact in e at Navier-Stokes order, but in
    steady shear the shear rate over the collision rate grows with 1 - e and
    that order is not enough: it over-predicts the DSMC's T by 3-6 % at
    e = 0.95, 15-32 % at 0.8 and 41-108 % at 0.5, more than Lun's, with a
    better S/N (docs/dsmc.md).  Its warning says so, at the same threshold.
    value = e, limit = 0.85.

``rarefied``
    Along a profile between walls a distance L apart: the Knudsen number
    Kn = l / L, with l = sigma / (6 sqrt(2) nu g0(nu)) the Enskog mean free
    path of hard spheres (the mean speed (8T/pi)^(1/2) over the collision
    frequency 4 pi^(1/2) n sigma^2 g0 T^(1/2), n = 6 nu / (pi sigma^3)),
    at its largest.  Flagged when Kn >= ``RAREFIED_KN`` = 1: a particle
    crosses the gap before it collides, and a continuum theory built on
    collisions (the balance laws with local closures) does not describe the
    flow.  The steady-state search refuses such a state as a candidate
    (:mod:`granmc.flow.branches`).  value = Kn, limit = 1.

Where the records go.  ``CouetteResult.warnings`` (every plane shear solution),
``Estimate.warnings``, ``granmc coefficients``, ``granmc run`` and sweep rows
carry them next to the solver's and estimator's own records, and the command
line prints them to stderr in text mode (``--strict``: exit status 4).  Unlike
those, they are not also issued as Python warnings: they follow from the inputs
alone (call these functions to check inputs beforehand), and they would repeat
on every perturbed re-solve of an MC closure and on every point of a sweep.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import WarningRecord
from .g0 import get_g0

__all__ = ["check_state", "check_fields", "check_profile",
           "check_dense", "DENSE_NU", "DILUTE_RATIO", "STRONG_SHEAR", "STRONG_GENERAL", "STRONG_SHEAR_Q",
           "STRONG_GRAD_T", "RAREFIED_KN", "INELASTIC_E", "COLLISIONAL", "VALIDITY_CODES",
           "mean_free_path",
           "knudsen_number"]

DENSE_NU = 0.64            # random close packing of equal spheres
DILUTE_RATIO = 0.25        # streaming / collisional pressure
STRONG_SHEAR = 0.32        # 1% departure of (38) from (37), simple shear (0.318 measured)
STRONG_GENERAL = 0.133     # smallest 1% threshold over gradient shapes (pure dilatation)
STRONG_SHEAR_Q = 0.0345    # 1% on the q vector with grad T (q_x ~ G tau missing from (38))
STRONG_GRAD_T = 2.0        # (37) needs T > 0 at both particle centres: sigma|grad T|/T < 2
RAREFIED_KN = 1.0          # mean free path / gap: particles cross the gap without colliding
#: closures whose coefficients are exact in e at Navier-Stokes order (their own inelastic text)
NAVIER_STOKES_ANY_E = frozenset({"garzo-dufty"})
INELASTIC_E = 0.85         # Lun's T off the Enskog DSMC by 10 % in homogeneous shear (error budget)
COLLISIONAL = ("closed", "mc", "lun-collisional", "js")
VALIDITY_CODES = ("dense", "dilute", "inelastic", "strong-gradient", "rarefied")


def _g0_model(g0, nu_max=None):
    return get_g0(g0, nu_max)


def _worst(values, z):
    """The largest value and where it is.  Values within 1e-12 (relative) of the
    largest count as tied and the first of them is reported: on a symmetric
    profile the two mirror points differ only by rounding, which would make the
    reported z flip between machines."""
    v = np.asarray(values, dtype=float).reshape(-1)
    top = np.nanmax(v)
    # an infinite largest (the streaming-to-collisional ratio at nu = 0) ties only with itself
    i = int(np.flatnonzero((v == top) if math.isinf(top) else (v >= top - 1e-12 * abs(top)))[0])
    return float(v[i]), (None if z is None else {"z": float(np.asarray(z).reshape(-1)[i])})


def check_dense(nu, *, g0=None, nu_max=None, z=None) -> list[WarningRecord]:
    """The ``dense`` record where nu reaches random close packing (0.64) or the g0 model's
    validity limit, whichever is lower: g0 and binary collisions lose their meaning there.
    Any solver of the Enskog equation (its DSMC included) carries it, not only the closures."""
    model = _g0_model(g0, nu_max)
    nu = np.atleast_1d(np.asarray(nu, dtype=float))
    limit = min(DENSE_NU, float(model.nu_max))
    vmax, w = _worst(nu, z)
    if vmax < limit:
        return []
    why = ("random close packing 0.64" if limit == DENSE_NU
           else f"the validity limit nu_max = {model.nu_max:g} of g0 model {model.name!r}")
    where = f" at z = {w['z']:.4g}" if w else ""
    return [WarningRecord(
        "dense", f"nu = {vmax:.4g}{where} is at or past {why}: g0 and binary "
                 "collisions lose their meaning there (nu > 0.74 is impossible for spheres)",
        value=vmax, limit=limit, where=w)]


def check_fields(nu, T, e, *, shear=None, grad_T=None, closure: str = "closed", g0=None,
                 nu_max=None, simple_shear: bool = True, q_requested: bool = False,
                 sigma: float = 1.0, z=None) -> list[WarningRecord]:
    """The validity checks on fields given pointwise (scalars or arrays along a profile).

    Parameters
    ----------
    nu, T : float or array
        Solid fraction and fluctuation energy.
    e : float
        Coefficient of restitution.
    shear : float or array, optional
        ||L||_F, the Frobenius norm of the velocity gradient (|du/dz| along a
        Couette profile).
    grad_T : float or array, optional
        |grad T|.
    closure : str
        Closure name (``"closed"`` for the J&S integrals of a state).
    g0, nu_max : optional
        g0 model name (or object) and its nu_max (:func:`granmc.theory.g0.get_g0`).
    simple_shear : bool
        The velocity gradient is a simple shear (L L = 0), as along a Couette profile.
    q_requested : bool
        q is an output (the q_x coupling threshold applies with grad T).
    sigma : float
        Particle diameter.
    z : array, optional
        Positions of the profile points: the records then carry ``where = {"z": ...}``.
    """
    model = _g0_model(g0, nu_max)
    nu = np.atleast_1d(np.asarray(nu, dtype=float))
    T = np.atleast_1d(np.asarray(T, dtype=float))
    out: list[WarningRecord] = []
    where_txt = (lambda w: f" at z = {w['z']:.4g}" if w else "")

    out += check_dense(nu, g0=model, z=z)

    # dilute
    if closure in COLLISIONAL:
        with np.errstate(divide="ignore", invalid="ignore"):
            ok = nu < model.nu_max
            g = np.where(ok, model(np.where(ok, nu, 0.0)), np.inf)
            ratio = 1.0 / (2.0 * (1.0 + e) * nu * g)
        rmax, w = _worst(ratio, z)
        if rmax > DILUTE_RATIO:
            out.append(WarningRecord(
                "dilute", f"streaming pressure rho T, which the collisional closure {closure!r} "
                          f"neglects, is {rmax:.3g} of the collisional pressure{where_txt(w)} "
                          f"(> {DILUTE_RATIO:g}, i.e. 1/(2(1+e) nu g0) > {DILUTE_RATIO:g}); "
                          "the full Lun et al. (1984) closure includes it (closure = lun in "
                          "granmc couette, granmc coefficients and couette scenes)",
                value=rmax, limit=DILUTE_RATIO, where=w))

    # inelastic
    if e < INELASTIC_E and closure in NAVIER_STOKES_ANY_E:
        out.append(WarningRecord(
            "inelastic", f"e = {e:g} < {INELASTIC_E:g}: {closure!r} holds for any e to Navier-Stokes "
                         "order, but the shear rate of a steady shear flow grows with 1 - e "
                         "relative to the collision rate, so that order does not suffice: against "
                         "the Enskog DSMC of homogeneous shear it over-predicts T by 15-32 % at "
                         "e = 0.8 and 41-108 % at 0.5 (docs/dsmc.md)",
            value=float(e), limit=INELASTIC_E))
    elif e < INELASTIC_E:
        out.append(WarningRecord(
            "inelastic", f"e = {e:g} < {INELASTIC_E:g}: the closures are first order in 1 - e and "
                         "the Maxwellian f1 and the pair distribution hold only near e = 1; against "
                         "the Enskog DSMC of homogeneous shear even the full Lun closure misses T by "
                         "more than 10 % below e = 0.85 (13-22 % at 0.8, 39-77 % at 0.5; docs/dsmc.md)",
            value=float(e), limit=INELASTIC_E))

    # strong gradient: the worst ratio measure/limit over the measures present
    cands = []
    if shear is not None:
        s = sigma * np.atleast_1d(np.asarray(shear, dtype=float)) / np.sqrt(T)
        lim = STRONG_SHEAR if simple_shear else STRONG_GENERAL
        what = ("sigma ||grad u|| / T^(1/2)", "(38) departs from (37) by more than 1% on P_ii and "
                "gamma" if simple_shear else "(38) departs from (37) by more than 1% for some "
                "gradient shape (smallest measured threshold, pure dilatation)")
        cands.append((s, lim, what))
        if q_requested and grad_T is not None and np.any(np.asarray(grad_T) != 0):
            cands.append((s, STRONG_SHEAR_Q, ("sigma ||grad u|| / T^(1/2)", "with grad T, (37) has a "
                          "heat flux q_x ~ G tau that (38) lacks: q departs by more than 1%")))
    if grad_T is not None:
        tau = sigma * np.atleast_1d(np.asarray(grad_T, dtype=float)) / T
        cands.append((tau, STRONG_GRAD_T, ("sigma |grad T| / T", "T would be <= 0 at a particle "
                      "centre: neither (37) nor its linearisation (38) holds")))
    best = None
    for vals, lim, what in cands:
        r, w = _worst(vals / lim, z)
        if r >= 1.0 and (best is None or r > best[0]):
            best = (r, r * lim, lim, what, w)
    if best is not None:
        r, val, lim, (name, why), w = best
        out.append(WarningRecord(
            "strong-gradient", f"{name} = {val:.3g}{where_txt(w)} >= {lim:g}: {why} "
                               "(thresholds: docs/exact_vs_linear.md)",
            value=val, limit=lim, where=w))
    return out


def mean_free_path(nu, g0=None, nu_max=None, sigma: float = 1.0):
    """The Enskog mean free path of hard spheres, ``sigma / (6 sqrt(2) nu g0(nu))``
    (module docstring, ``rarefied``); infinite at nu = 0."""
    model = _g0_model(g0, nu_max)
    nu = np.asarray(nu, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return sigma / (6.0 * math.sqrt(2.0) * nu * model(nu))


def knudsen_number(z, nu, g0=None, nu_max=None, sigma: float = 1.0) -> tuple[float, dict]:
    """Largest mean free path along a profile over the gap ``z[-1] - z[0]``, and where."""
    z = np.asarray(z, dtype=float)
    return _worst(mean_free_path(nu, g0, nu_max, sigma) / (z[-1] - z[0]), z)


def check_state(state, *, closure: str = "closed", g0=None, nu_max=None,
                outputs=None, f2: str = "linear") -> list[WarningRecord]:
    """Validity report of a homogeneous :class:`~granmc.theory.state.FlowState`.

    ``g0``/``nu_max`` default to the state's own model when it carries one.
    ``outputs`` (names, default all) decides whether the q threshold applies.
    With ``f2="exact"`` the integrals use (37) itself, so the thresholds on the
    departure of (38) from (37) do not apply (``strong-gradient`` is not checked).
    """
    if g0 is None:
        g0 = getattr(state, "g0", None)
        if g0 is not None and not isinstance(g0, str) and hasattr(g0, "nu_max"):
            nu_max = None
    L = np.asarray(state.grad_u, dtype=float)
    simple = bool(np.allclose(L @ L, 0.0, atol=0.0, rtol=0.0))
    q_req = outputs is None or any(str(o).startswith("q") for o in outputs)
    exact = f2 == "exact"
    return check_fields(state.nu, state.T, state.e,
                        shear=None if exact else float(np.linalg.norm(L)),
                        grad_T=None if exact else float(np.linalg.norm(state.grad_T)),
                        closure=closure, g0=g0,
                        nu_max=nu_max, simple_shear=simple, q_requested=q_req, sigma=state.sigma)


def check_profile(z, u, T, nu, *, e: float, closure: str = "closed", g0=None, nu_max=None,
                  sigma: float = 1.0) -> list[WarningRecord]:
    """Validity report along a plane shear profile u(z), T(z), nu(z): every grid
    point is checked and each record names the worst point's z.  The velocity
    gradient of plane shear is a simple shear, ||L|| = |du/dz|, |grad T| = |dT/dz|
    (second-order differences, :func:`numpy.gradient`)."""
    z = np.asarray(z, dtype=float)
    dudz = np.abs(np.gradient(np.asarray(u, dtype=float), z, edge_order=2))
    dTdz = np.abs(np.gradient(np.asarray(T, dtype=float), z, edge_order=2))
    out = check_fields(nu, T, e, shear=dudz, grad_T=dTdz, closure=closure, g0=g0,
                       nu_max=nu_max, simple_shear=True, q_requested=False, sigma=sigma, z=z)
    kn, w = knudsen_number(z, nu, g0, nu_max, sigma)
    if kn >= RAREFIED_KN:
        out.append(WarningRecord(
            "rarefied", f"the mean free path is {kn:.3g} gap widths at z = {w['z']:.4g} (Knudsen "
                        f"number >= {RAREFIED_KN:g}): particles cross the gap before they collide, "
                        "and the continuum balance laws do not describe the flow",
            value=kn, limit=RAREFIED_KN, where=w))
    return out
