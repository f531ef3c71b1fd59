"""The collision rule (1)-(6) and the energy change (7)/(8)."""
import numpy as np
import pytest

from granmc.theory.collision import collide, energy_change


def _random(n, seed=0):
    rng = np.random.default_rng(seed)
    c1 = rng.normal(size=(n, 3)) * 3
    c2 = rng.normal(size=(n, 3)) * 3
    k = rng.normal(size=(n, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    return c1, c2, k


@pytest.mark.parametrize("e", [0.0, 0.37, 0.8, 1.0])
def test_momentum_normal_tangential(e):
    c1, c2, k = _random(1000)
    c1p, c2p = collide(c1, c2, k, e)
    np.testing.assert_allclose(c1p + c2p, c1 + c2, atol=1e-12)            # (1)
    gn = np.sum(k * (c1 - c2), 1)
    gnp = np.sum(k * (c1p - c2p), 1)
    np.testing.assert_allclose(gnp, -e * gn, atol=1e-12)                   # (3)
    t = (c1 - c2) - gn[:, None] * k
    tp = (c1p - c2p) - gnp[:, None] * k
    np.testing.assert_allclose(tp, t, atol=1e-12)                          # smooth: tangential kept
    J = 0.5 * (1 + e) * gn[:, None] * k                                    # (4), m = 1
    np.testing.assert_allclose(c1p, c1 - J, atol=1e-12)


@pytest.mark.parametrize("e", [0.0, 0.5, 0.9, 1.0])
@pytest.mark.parametrize("m", [1.0, 2.5])
def test_energy_change_is_quarter_not_half(e, m):
    """Errata (8): dE = (1/4) m (e^2-1)(k.c12)^2; the printed 1/2 is wrong."""
    c1, c2, k = _random(500, 1)
    dE = energy_change(c1, c2, k, e, m)
    gn = np.sum(k * (c1 - c2), 1)
    np.testing.assert_allclose(dE, 0.25 * m * (e * e - 1) * gn**2, rtol=1e-10, atol=1e-10)
    if e < 1:
        printed = 0.5 * m * (e * e - 1) * gn**2
        assert np.all(np.abs(printed - dE) > 0.4 * np.abs(dE))


def test_kernel_rule_matches_numpy():
    from granmc.theory.collision import collide_kernel
    c1, c2, k = _random(50, 2)
    for i in range(50):
        a, b = np.empty(3), np.empty(3)
        gn = collide_kernel(c1[i], c2[i], k[i], 0.7, a, b)
        ra, rb = collide(c1[i], c2[i], k[i], 0.7)
        np.testing.assert_allclose(a, ra, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(b, rb, rtol=1e-14, atol=1e-14)
        assert gn == pytest.approx(np.dot(k[i], c1[i] - c2[i]))


@pytest.mark.parametrize("e", [0.0, 0.3, 0.8, 0.99])
def test_energy_change_factorises(e):
    """dE(e) = (1 - e^2) dE(0), both from the literal collision rule: the basis of
    the kernels' factored gamma integrand (samplers._raw)."""
    c1, c2, k = _random(400, 3)
    np.testing.assert_allclose(energy_change(c1, c2, k, e),
                               (1 - e * e) * energy_change(c1, c2, k, 0.0), rtol=1e-9, atol=1e-9)
