"""Where on the cap (granmc.integrals.wall_cap): the cap cells' shell volumes
against an independent Monte Carlo of the same region and against the gap bins'
volumes, the kernel's cell index against numpy's, the first-order profile's
limits and symmetry, and the weighted wall integrals against a Monte Carlo over
the cap coded here from the definitions (uniform points on the exposed caps, the
approach moments in closed form)."""
import math

import numpy as np
import pytest

from granmc.dem.cell.layer import shell_volumes
from granmc.errors import InputError
from granmc.integrals.wall import WallGeometry, approach_moment, reduced_integrals
from granmc.integrals.wall_cap import (CAP_BANDS, CAP_CELLS, CAP_SHELL, _cap_cell_one, cap_band_edges, cap_cell,
                                       cap_profile_first_order, cap_shell_volumes, friction_coefficient,
                                       weighted_reduced_integrals)
from granmc.integrals.wall_layer import _nearest_offset, excluded_overlap, lattice_basis, nearest_site_offset

GEOMS = [(1.0, 1.0, "square"), (1.0, 1.2, "square"), (1.0, 1.0, "hexagonal"), (1.5, 1.3, "hexagonal")]


def _shell_points(g, n, seed):
    """Uniform points of the box over one lattice cell up to the shell's top, and
    which lie in the contact shell: the offset and height of those."""
    rng = np.random.default_rng(seed)
    f = rng.random((n, 2))
    top = g.d + CAP_SHELL
    h = rng.random(n) * top
    off = nearest_site_offset(f, g.spacing, g.lattice)
    r = np.sqrt((off ** 2).sum(1) + h * h)
    ins = (r >= g.d) & (r < g.d + CAP_SHELL)
    return off[ins], h[ins], top


@pytest.mark.parametrize("sw, s, lattice", GEOMS)
def test_cell_volumes_against_monte_carlo_and_the_gap_bin(sw, s, lattice):
    g = WallGeometry(sw, s, lattice)
    v = cap_shell_volumes(g)
    assert v.shape == (CAP_CELLS,) and np.all(v > 0)
    assert v.sum() == pytest.approx(shell_volumes(s, lattice, sw)[0], rel=1e-12)
    n = 1_000_000
    off, h, top = _shell_points(g, n, 3)
    k = np.bincount(cap_cell(off, h, cap_band_edges(g)), minlength=CAP_CELLS)
    mc, se = k / n * top, np.sqrt(k) / n * top
    assert np.all(np.abs(v - mc) < 4.5 * se)
    # the side split is the mirror's: upstream and downstream volumes are equal
    assert v[:CAP_BANDS] == pytest.approx(v[CAP_BANDS:], rel=2e-2)


@pytest.mark.parametrize("sw, s, lattice", GEOMS)
def test_the_band_edges_share_the_shell_equally(sw, s, lattice):
    """The prefix-sum volume below each n_z level is the direct sum of the band
    intervals, and the edges it gives split the shell's volume into equal bands
    (at 400 columns a side, not the 200 the edges were found on)."""
    from granmc.integrals.wall_cap import _cell_intervals, _columns, _shell_volume_below
    g = WallGeometry(sw, s, lattice)
    levels = np.linspace(g.nz_min, 1.0, 301)
    _, _, rho2 = _columns(g, 60)
    lo, hi = _cell_intervals(g, rho2, CAP_SHELL, levels)
    direct = np.concatenate([[0.0], np.cumsum(np.maximum(hi - lo, 0.0).sum(1))])
    fast = _shell_volume_below(g, rho2, CAP_SHELL, levels)
    assert np.max(np.abs(fast - direct)) < 1e-12 * direct[-1]
    assert np.all(np.diff(fast) >= -1e-12 * direct[-1])
    v = cap_shell_volumes(g)
    bands = v[:CAP_BANDS] + v[CAP_BANDS:]
    assert bands == pytest.approx(np.full(CAP_BANDS, bands.mean()), rel=2e-3)


@pytest.mark.parametrize("sw, s, lattice", GEOMS)
def test_the_kernels_cell_is_numpys(sw, s, lattice):
    g = WallGeometry(sw, s, lattice)
    rng = np.random.default_rng(4)
    f = rng.random((20_000, 2))
    top = g.d + CAP_SHELL
    hh = rng.random(20_000) * top
    B = lattice_basis(s, lattice)
    edges = cap_band_edges(g)
    want = cap_cell(nearest_site_offset(f, s, lattice), hh, edges)
    got = np.array([_cap_cell_one(*_nearest_offset(f[i, 0], f[i, 1], B)[:2], hh[i], edges) for i in range(len(f))])
    assert np.array_equal(got, want)
    assert set(np.unique(want)) == set(range(CAP_CELLS))


def test_first_order_profile_limits_and_symmetry():
    g = WallGeometry(1.0, 1.2, "square")
    assert np.allclose(cap_profile_first_order(g, 0.0), 1.0, rtol=1e-12)
    p = cap_profile_first_order(g, 0.5)
    v = cap_shell_volumes(g, columns=64)
    assert p @ v / v.sum() == pytest.approx(1.0, rel=1e-12)       # the shell's mean is the unit
    assert p[:CAP_BANDS] == pytest.approx(p[CAP_BANDS:], rel=1e-3)  # no side at rest
    assert np.all(np.diff(p[:CAP_BANDS]) < 0)                     # densest in the hollows, least on top
    # the dilute limit: 1 + n_b (V - <V>) per cell, so doubling a small n_b doubles the departure
    a, b = cap_profile_first_order(g, 0.01) - 1.0, cap_profile_first_order(g, 0.02) - 1.0
    assert b == pytest.approx(2.0 * a, rel=0.03)
    with pytest.raises(InputError, match="n_b"):
        cap_profile_first_order(g, 2.0)


def _cap_points(g, profile, n, rng):
    """Uniform points on the exposed cap: directions uniform on the upper hemisphere,
    kept (weight w = the profile's cell value, else 0) where the contact point's
    horizontal position is nearest its own site; area d^2 2 pi per cell area."""
    z = rng.random(n)
    ph = 2 * np.pi * rng.random(n)
    st = np.sqrt(1 - z * z)
    nx, ny = st * np.cos(ph), st * np.sin(ph)
    B = lattice_basis(g.spacing, g.lattice)
    p = g.d * np.column_stack([nx, ny])
    f = np.mod(np.linalg.solve(B, p.T).T, 1.0)
    own = np.hypot(*nearest_site_offset(f, g.spacing, g.lattice).T)
    keep = np.abs(own - np.hypot(p[:, 0], p[:, 1])) < 1e-9     # the nearest site is the sphere's own
    w = np.where(keep, np.asarray(profile)[cap_cell(p, g.d * z, cap_band_edges(g))], 0.0)
    return nx, ny, z, keep, w


def _cap_mc(g, s_hat, profile, n, seed):
    """(1/A) int_cap w(n) {n_x J2, n_z J2, J3, J1} dS by uniform cap points."""
    nx, _, z, keep, w = _cap_points(g, profile, n, np.random.default_rng(seed))
    scale = g.d ** 2 * 2 * np.pi / g.cell_area
    m = -s_hat * nx
    vals = {"Sx": w * nx * approach_moment(2, m), "Sz": w * z * approach_moment(2, m),
            "D": w * approach_moment(3, m), "R": w * approach_moment(1, m)}
    area_mean = np.mean(np.where(keep, 1.0, 0.0)) * scale
    norm = np.mean(w) * scale / area_mean              # the profile's area mean over the cap
    return {k: (np.mean(v) * scale / norm, np.std(v) * scale / norm / math.sqrt(n)) for k, v in vals.items()}


@pytest.mark.parametrize("sw, s, lattice", [(1.0, 1.2, "square"), (1.0, 1.0, "hexagonal")])
def test_weighted_integrals_against_a_cap_monte_carlo(sw, s, lattice):
    g = WallGeometry(sw, s, lattice)
    prof = np.linspace(3.0, 0.5, CAP_CELLS)          # uneven in band and in side
    got = weighted_reduced_integrals(g, 1.3, prof)
    mc = _cap_mc(g, 1.3, prof, 2_000_000, 5)
    for k in ("Sx", "Sz", "D", "R"):
        v, se = mc[k]
        assert abs(got[k] - v) < 4 * se + got["error"][k], k


def test_a_uniform_profile_is_the_wall_model():
    g = WallGeometry(1.0, 1.2, "square")
    r = reduced_integrals(g, 2.0)
    w = weighted_reduced_integrals(g, 2.0, 3.0 * np.ones(CAP_CELLS))   # the scale is the normalisation's
    for k in ("Sx", "Sz", "D", "R"):
        assert w[k] == pytest.approx(r[k], rel=1e-12)
    mu, err = friction_coefficient(g, 2.0)
    assert mu == pytest.approx(abs(r["Sx"]) / r["Sz"], rel=1e-12) and err < 1e-12


def test_packing_into_the_hollows_and_upstream_raises_the_friction():
    """Weight on tilted normals (the rim bands) or on the upstream faces gives the
    flow's collisions more tangential impulse per normal impulse."""
    g = WallGeometry(1.0, 1.0, "square")
    mu0, _ = friction_coefficient(g, 1.5)
    rim = np.tile(np.linspace(2.0, 0.5, CAP_BANDS), 2)
    upstream = np.concatenate([np.full(CAP_BANDS, 1.5), np.full(CAP_BANDS, 0.5)])
    assert friction_coefficient(g, 1.5, rim)[0] > 1.05 * mu0
    assert friction_coefficient(g, 1.5, upstream)[0] > 1.05 * mu0
    downstream = upstream[::-1].copy()
    assert friction_coefficient(g, 1.5, downstream)[0] < mu0


def test_bad_profiles_are_refused():
    g = WallGeometry(1.0, 1.0, "square")
    with pytest.raises(InputError, match="profile"):
        friction_coefficient(g, 1.0, np.ones(5))
    with pytest.raises(InputError, match="profile"):
        friction_coefficient(g, 1.0, -np.ones(CAP_CELLS))
    with pytest.raises(InputError, match="profile"):
        friction_coefficient(g, 1.0, np.zeros(CAP_CELLS))


@pytest.mark.parametrize("sw, s, lattice", [(1.0, 1.2, "square"), (1.5, 1.3, "hexagonal")])
def test_first_order_profile_against_a_shell_monte_carlo(sw, s, lattice):
    """The cells' mean of n_b exp(n_b V) by uniform points in the contact shell (V
    from granmc.integrals.wall_layer, checked there), against the quadrature."""
    g = WallGeometry(sw, s, lattice)
    n_b = 0.5
    off, h, _ = _shell_points(g, 400_000, 6)
    off, h = off[:24_000], h[:24_000]
    pts = np.column_stack([off, h])         # relative to the point's own site, a site of the lattice
    dens = np.exp(n_b * excluded_overlap(g, pts))
    cell = cap_cell(off, h, cap_band_edges(g))
    m = np.array([dens[cell == k].mean() for k in range(CAP_CELLS)])
    se = np.array([dens[cell == k].std() / math.sqrt(np.sum(cell == k)) for k in range(CAP_CELLS)])
    want, want_se = m / dens.mean(), se / dens.mean()
    got = cap_profile_first_order(g, n_b)
    assert np.all(np.abs(got - want) < 4 * want_se + 2e-3)
    assert np.ptp(got) > 0.2                    # the test has power: the profile is far from flat


def test_an_anisotropic_gaussian_against_sampled_velocities():
    """With a covariance, the integrals against velocities drawn from that Gaussian
    at uniform cap points (b = -c.n, the moments summed over b > 0): an independent
    route to sigma^p J_p(m/sigma).  The identity gives the Maxwellian's."""
    g = WallGeometry(1.0, 1.2, "square")
    prof = np.linspace(2.0, 0.5, CAP_CELLS)
    cov = np.array([0.9, 0.8, 1.3, -0.2])
    s_hat = 1.1
    got = weighted_reduced_integrals(g, s_hat, prof, covariance=cov)
    rng = np.random.default_rng(7)
    n = 1_500_000
    nx, ny, z, keep, w = _cap_points(g, prof, n, rng)
    M = np.array([[cov[0], 0, cov[3]], [0, cov[1], 0], [cov[3], 0, cov[2]]])
    c = rng.standard_normal((n, 3)) @ np.linalg.cholesky(M).T + np.array([s_hat, 0, 0])
    b = -(c[:, 0] * nx + c[:, 1] * ny + c[:, 2] * z)
    bp = np.where(b > 0, b, 0.0)
    scale = g.d ** 2 * 2 * np.pi / g.cell_area
    norm = np.mean(w) / np.mean(keep)
    for key, v in (("Sx", w * bp ** 2 * nx), ("Sz", w * bp ** 2 * z), ("D", w * bp ** 3), ("R", w * bp)):
        mc, se = np.mean(v) * scale / norm, np.std(v) * scale / norm / math.sqrt(n)
        assert abs(got[key] - mc) < 4 * se + got["error"][key], key
    same = weighted_reduced_integrals(g, s_hat, prof, covariance=[1, 1, 1, 0])
    plain = weighted_reduced_integrals(g, s_hat, prof)
    assert all(same[k] == pytest.approx(plain[k], rel=1e-12) for k in ("Sx", "Sz", "D", "R"))
    with pytest.raises(InputError, match="covariance"):
        friction_coefficient(g, 1.0, covariance=[1, 1, 1, 2])
