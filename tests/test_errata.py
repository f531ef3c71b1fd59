"""Monte Carlo proofs of misprints that concern the constitutive relations.

The MC estimator computes P from the post-collision velocities (5)-(6); it
knows nothing of (40)-(42) or (46)-(50)."""
import math

import numpy as np
import pytest

import granmc as g
from granmc.theory.closed_forms import kappa
from granmc.integrals.estimator import estimate


@pytest.mark.slow
@pytest.mark.parametrize("nu, e, alpha, T, G", [(0.3, 0.9, 1.0, 1.0, 0.1), (0.5, 0.6, 2.5, 0.3, 0.05)])
def test_eq50_shear_stress_factor_is_one_fifth(nu, e, alpha, T, G):
    """(46): P_xz = -(1/5) kappa (2+alpha) u', so S = -P_xz = (1/5) kappa (2+alpha) u';
    the printed (50) has 1/2."""
    st = g.FlowState.simple_shear(nu, e, alpha, T, G=G)
    r = estimate(st, samples=4_000_000, seed=50, sampler="tilted")
    S = -r.P[0, 2]
    k = kappa(nu, e, T)
    assert abs(S - 0.2 * k * (2 + alpha) * G) <= 4 * r.P_stderr[0, 2]
    assert abs(S - 0.5 * k * (2 + alpha) * G) > 100 * r.P_stderr[0, 2]


def test_eq47_normal_stresses_equal_in_simple_shear():
    """(47) as transcribed reads "P_zz = P_zz"; the intended statement
    P_xx = P_yy = P_zz = pi^(1/2) kappa T^(1/2) / sigma holds (tr D = 0)."""
    nu, e, alpha, T = 0.3, 0.8, 1.0, 1.7
    r = estimate(g.FlowState.simple_shear(nu, e, alpha, T, G=0.2), samples=2_000_000, seed=47,
                 sampler="tilted")
    p = math.sqrt(math.pi) * kappa(nu, e, T) * math.sqrt(T)
    for i in range(3):
        assert abs(r.P[i, i] - p) <= 4 * r.P_stderr[i, i]


def test_eq41_conduction_sign_from_exact_f2():
    """The gradient term of (38) uses the corrected (A11).  The untruncated pair
    distribution (37), sampled with no use of (A11) at all, gives the same heat flux
    q = -kappa grad T to first order; the printed (A11) would give +kappa/2 grad T."""
    nu, e, alpha, T = 0.3, 0.8, 1.0, 1.0
    gT = np.array([0.0, 0.0, 0.1])
    r = estimate(g.FlowState(nu=nu, e=e, alpha=alpha, T=T, grad_T=gT), samples=4_000_000,
                 seed=41, f2="exact")
    k = kappa(nu, e, T)
    # O(grad^2) corrections (~1e-3 relative here, see test_quadrature) are far below the SE
    assert abs(r.q[2] - (-k * gT[2])) <= 4 * r.q_stderr[2]
    assert abs(r.q[2] - (0.5 * k * gT[2])) > 20 * r.q_stderr[2]
