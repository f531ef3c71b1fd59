"""The first layer's equilibrium structure next to a bumpy wall
(granmc.integrals.wall_layer): the excluded-overlap kernel V(r) against a flat
wall's closed form and an independent Monte Carlo, the exact normal-balance sum
rule on every lattice, the lattice symmetries, and the layer's observables
against the shear cell's own (independent) excluded-volume routes."""
import math

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.integrals.wall import WallGeometry, cap_nodes
from granmc.integrals.wall_layer import (excluded_overlap, floor_height, lattice_basis, layer_structure,
                                         lowest_height)

WALLS = [(1.0, 1.0, "square"), (1.0, 1.2, "square"), (1.0, 1.0, "hexagonal"), (1.5, 1.1, "square"),
         (1.5, 1.3, "hexagonal")]


def _cap_volume(t):
    """Volume of the unit ball below a plane at distance t under its centre."""
    t = np.clip(t, -1.0, 1.0)
    return math.pi * (1.0 - t) ** 2 * (2.0 + t) / 3.0


def test_a_flat_wall_gives_the_balls_cap_below_the_plane():
    """s -> 0 at fixed sigma_w is a flat wall at h = d (the floor's ripple is
    s^2/(4 d) = 6e-4 here): V is the cap of the unit ball below it, 2 pi/3 at
    contact, so the first-order contact density is n_b exp(2 pi n_b/3)."""
    g = WallGeometry(1.0, 0.05, "square")
    t = np.array([0.0, 0.3, 0.7, 0.95, 1.2])
    pts = np.column_stack([np.full(5, 0.013), np.full(5, 0.021), g.d + t])
    V = excluded_overlap(g, pts)
    assert np.all(np.abs(V - _cap_volume(t)) < 3e-3), (V, _cap_volume(t))
    assert V[-1] == 0.0
    n_b = 0.3
    st = layer_structure(g, n_b, columns=16)
    assert st.contact_density_normal == pytest.approx(n_b * math.exp(n_b * 2 * math.pi / 3), rel=3e-3)


@pytest.mark.parametrize("sw, s, lattice", WALLS)
def test_the_overlap_kernel_agrees_with_an_independent_monte_carlo(sw, s, lattice):
    """V at points in the first layer by quadrature against the fraction of points
    uniform in the unit ball that lie below the floor (numpy, floor from the
    fractional coordinates): within 4 SE plus the quadrature's 2e-3."""
    g = WallGeometry(sw, s, lattice)
    rng = np.random.default_rng(5)
    B = lattice_basis(s, lattice)
    f = rng.random((4, 2))
    xy = f @ B.T
    h = floor_height(g, f) + rng.random(4) * 0.6
    V = excluded_overlap(g, np.column_stack([xy, h]))
    n = 200_000
    u = rng.normal(size=(n, 3))
    u *= (rng.random(n) ** (1 / 3) / np.linalg.norm(u, axis=1))[:, None]
    Binv = np.linalg.inv(B)
    for k in range(4):
        q = np.array([xy[k, 0], xy[k, 1], h[k]]) + u
        fq = np.mod(q[:, :2] @ Binv.T, 1.0)
        below = q[:, 2] < floor_height(g, fq)
        p = below.mean()
        mc, se = 4 * math.pi / 3 * p, 4 * math.pi / 3 * math.sqrt(p * (1 - p) / n)
        assert abs(V[k] - mc) <= 4 * se + 2e-3, (k, V[k], mc, se)


@pytest.mark.parametrize("sw, s, lattice", WALLS)
def test_the_normal_balance_sum_rule_holds_on_every_lattice(sw, s, lattice):
    """An equilibrium fluid's wall traction is T int_cap n_c n_z dS / A (hard-body
    contact theorem) and equals its pressure n_b T (1 + 2 pi n_b/3 + ...): to
    second order that needs (1/A) int_cap V n_z dS = 2 pi/3 exactly, whatever
    the wall's shape.  Nothing in the kernel knows this."""
    g = WallGeometry(sw, s, lattice)
    nx, ny, nz, w = cap_nodes(g, 24)
    V = excluded_overlap(g, np.column_stack([g.d * nx, g.d * ny, g.d * nz]), radial=24, angular=96)
    assert float(w @ (nz * V)) == pytest.approx(2 * math.pi / 3, rel=1e-4)
    assert float(w @ nz) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("sw, s, lattice", [(1.0, 1.2, "square"), (1.5, 1.3, "hexagonal")])
def test_the_first_order_traction_is_the_second_virial_pressure(sw, s, lattice):
    """The sum rule through layer_structure: at small n_b the n_z-weighted contact
    density is n_b (1 + 2 pi n_b/3) (third order ~1e-3 relative at n_b = 0.02),
    while the area mean is not weighted by n_z (larger caps than cells)."""
    g = WallGeometry(sw, s, lattice)
    n_b = 0.02
    st = layer_structure(g, n_b, columns=8)
    assert st.contact_density_normal / n_b == pytest.approx(1 + 2 * math.pi * n_b / 3, abs=2e-3)
    assert abs(st.contact_density_exact / n_b - 1.0) < 0.1


@pytest.mark.parametrize("sw, s, lattice", [(1.0, 1.2, "square"), (1.0, 1.0, "hexagonal")])
def test_the_layers_quadrature_agrees_with_a_monte_carlo_of_the_layer(sw, s, lattice):
    """The first-order sunk fraction and registry against points uniform in the
    first layer's accessible volume (rejection below the floor) weighted by
    exp(n_b V): the bookkeeping of the height intervals, the sunk split and the
    registry's unit checked by an independent route, within 4 SE."""
    from granmc.integrals.wall_layer import SUNK_DEPTH, registry_phase
    g = WallGeometry(sw, s, lattice)
    n_b = 0.573
    st = layer_structure(g, n_b)
    rng = np.random.default_rng(9)
    n = 30_000
    f = rng.random((n, 2))
    h = lowest_height(g) + rng.random(n) * (st.layer_top - lowest_height(g))
    keep = h >= floor_height(g, f)
    f, h = f[keep], h[keep]
    w = np.exp(n_b * excluded_overlap(g, np.column_stack([f @ lattice_basis(s, lattice).T, h])))
    psi, hollow = registry_phase(f, lattice)
    for got, x in ((st.sunk_fraction, (h < g.d - SUNK_DEPTH).astype(float)), (st.registry, psi / hollow)):
        m = float(np.sum(w * x) / np.sum(w))
        se = float(np.sqrt(np.sum((w * (x - m)) ** 2)) / np.sum(w))
        assert abs(got - m) <= 4 * se, (got, m, se)
    assert st.sunk_fraction > 1.5 * layer_structure(g, n_b, model="excluded-volume").sunk_fraction


@pytest.mark.parametrize("sw, s, lattice", [(1.0, 1.2, "square"), (1.5, 1.3, "hexagonal")])
def test_the_overlap_has_the_lattices_symmetry(sw, s, lattice):
    """The disk's angular nodes map onto themselves under the lattice's rotations
    and the mirror x -> -x: V at a point and at its images agree to rounding."""
    g = WallGeometry(sw, s, lattice)
    p = np.array([0.23 * s, 0.11 * s, 1.2])
    turn = math.pi / 2 if lattice == "square" else math.pi / 3
    c, si = math.cos(turn), math.sin(turn)
    images = [p, np.array([c * p[0] - si * p[1], si * p[0] + c * p[1], p[2]]), np.array([-p[0], p[1], p[2]]),
              p + np.array([*lattice_basis(s, lattice)[:, 1], 0.0])]
    V = excluded_overlap(g, np.array(images))
    assert np.ptp(V) < 1e-12 * V[0] and V[0] > 0.1


@pytest.mark.parametrize("sw, s, lattice", WALLS)
def test_excluded_volume_alone_matches_the_shear_cells_own_routes(sw, s, lattice):
    """The uniform density's registry, sunk fraction and gap-shell volumes against
    granmc.dem.cell.layer's ideal_layer and shell_volumes (a 400 x 400 midpoint
    rule of their own closed forms in h); the first-order density at n_b -> 0 is
    the uniform one."""
    from granmc.dem.cell.layer import ideal_layer, shell_volumes
    from granmc.dem.cell.engine import lowest_centre_height
    g = WallGeometry(sw, s, lattice)
    assert lowest_height(g) == pytest.approx(lowest_centre_height(sw, s, lattice), abs=1e-12)
    ev = layer_structure(g, 0.5, model="excluded-volume")
    ref = ideal_layer(s, lattice, sw, ev.layer_top)
    assert ev.registry == pytest.approx(ref["registry"], rel=2e-3)
    assert ev.sunk_fraction == pytest.approx(ref["sunk_fraction"], rel=3e-3)
    assert np.allclose(ev.shell_volumes, shell_volumes(s, lattice, sw), rtol=3e-4)
    assert ev.contact_density == pytest.approx(0.5, rel=1e-9)
    lo = layer_structure(g, 1e-7, columns=16)
    assert lo.registry == pytest.approx(layer_structure(g, 0.5, model="excluded-volume", columns=16).registry,
                                        rel=1e-5)


@pytest.mark.slow
def test_the_error_estimate_covers_a_finer_resolution():
    g = WallGeometry(1.0, 1.0, "square")
    st = layer_structure(g, 0.573)
    fine = layer_structure(g, 0.573, columns=64, radial=20, angular=64, heights=8, cap_order=32)
    for k in st.SCALARS:
        assert abs(getattr(st, k) - getattr(fine, k)) <= 2 * st.error[k] + 1e-9, k
    assert st.error["sunk_fraction"] < 0.02 * st.sunk_fraction


def test_bad_input_is_refused_with_the_parameters_name():
    g = WallGeometry(1.0, 1.0, "square")
    with pytest.raises(InputError, match="model"):
        layer_structure(g, 0.5, model="percus-yevick")
    with pytest.raises(InputError, match="n_b"):
        layer_structure(g, -0.1)
    with pytest.raises(InputError, match="layer_top"):
        layer_structure(g, 0.5, layer_top=0.1)
    with pytest.raises(InputError, match="points"):
        excluded_overlap(g, np.zeros((3, 2)))
