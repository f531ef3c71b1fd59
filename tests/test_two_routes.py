"""The weight W of (38) is coded twice on purpose: in the MC/RQMC kernels
(granmc.theory.f2.weight_38_kernel, reduced velocities, numba) and in the
quadrature (granmc.integrals.quadrature._weight_38, physical velocities,
numpy).  They must agree pointwise; a third coding (f2.linear_weight) too."""
import math

import numpy as np

import granmc as g
from granmc.integrals.quadrature import _weight_38
from granmc.theory.f2 import weight_38_kernel, linear_weight, pair_model


def test_weight_codings_agree_pointwise():
    rng = np.random.default_rng(20261214)
    for case in range(20):
        T = float(rng.uniform(0.1, 5.0))
        sigma = float(rng.uniform(0.3, 3.0))
        st = g.FlowState(nu=0.3, e=0.8, alpha=float(rng.uniform(0, 3)), T=T, sigma=sigma,
                         grad_u=rng.normal(scale=0.3, size=(3, 3)),
                         grad_T=rng.normal(scale=0.2, size=3))
        model = pair_model(st)
        xi1 = rng.normal(size=(200, 3))
        xi2 = rng.normal(size=(200, 3))
        k = rng.normal(size=(200, 3))
        k /= np.linalg.norm(k, axis=1, keepdims=True)
        mc = np.array([weight_38_kernel(a, b, c, model.Lam, model.tau, model.alpha, True, True)
                       for a, b, c in zip(xi1, xi2, k)])
        c1, c2 = math.sqrt(T) * xi1, math.sqrt(T) * xi2       # u(r) = 0
        quad = _weight_38(c1 - c2, 0.5 * (c1 + c2), k, st.grad_u, st.grad_T, T, sigma, st.alpha)
        np.testing.assert_allclose(mc, quad, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(linear_weight(xi1, xi2, k, model), quad, rtol=1e-12, atol=1e-13)
        # and W is not trivially 1 here
        assert np.std(quad) > 1e-2


def test_weight_parts_switch_off():
    st = g.FlowState(nu=0.3, e=0.8, grad_u=[[0, 0, 0.3], [0, 0, 0], [0, 0, 0]], grad_T=[0, 0, 0.2])
    model = pair_model(st)
    x1, x2, k = np.array([0.3, -1.0, 0.5]), np.array([-0.2, 0.4, 1.1]), np.array([0.0, 0.6, 0.8])
    full = weight_38_kernel(x1, x2, k, model.Lam, model.tau, model.alpha, True, True)
    only_L = weight_38_kernel(x1, x2, k, model.Lam, model.tau, model.alpha, True, False)
    only_T = weight_38_kernel(x1, x2, k, model.Lam, model.tau, model.alpha, False, True)
    assert abs((full - 1.0) - (only_L - 1.0) - (only_T - 1.0)) < 1e-15
    assert only_L != 1.0 and only_T != 1.0
