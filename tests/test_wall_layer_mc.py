"""Hard spheres at equilibrium between bumpy walls (granmc.integrals.wall_layer_mc):
the dilute limit against the first-order theory (both exact to second order in
the density) with the power to tell it from excluded volume alone, the flat-wall
contact theorem, the streams' independence of the thread count, and refused input."""
import math

import numpy as np
import pytest

from granmc.errors import InputError
from granmc.integrals.wall import WallGeometry
from granmc.integrals.wall_cap import cap_profile_first_order
from granmc.integrals.wall_layer import floor_height, layer_structure, lowest_height
from granmc.integrals.wall_layer_mc import layer_mc
from granmc.theory.g0 import g0


@pytest.mark.slow
@pytest.mark.parametrize("sw, s, lattice, Lx, Ly", [(1.0, 1.2, "square", 6.0, 6.0),
                                                    (1.5, 1.3, "hexagonal", 6.5, 3 * 1.3 * math.sqrt(3))])
def test_the_dilute_layer_is_the_first_order_theorys(sw, s, lattice, Lx, Ly):
    """At nu_b ~ 0.05 the sunk fraction and the registry agree with the first-order
    density at the run's own centre density (4 SE plus 2 % for the third order),
    and the sunk fraction differs from excluded volume alone by more than 5 SE."""
    g = WallGeometry(sw, s, lattice)
    r = layer_mc(g, 30, Lx=Lx, Ly=Ly, L=10.0, seed=2, sweeps=40_000)
    assert 0.03 < r.nu_b < 0.07
    n_b = 6 * r.nu_b / math.pi
    fo = layer_structure(g, n_b, columns=32)
    ev = layer_structure(g, n_b, model="excluded-volume", columns=32)
    for got, se, want in ((r.sunk_fraction, r.sunk_fraction_stderr, fo.sunk_fraction),
                          (r.registry, r.registry_stderr, fo.registry)):
        assert abs(got - want) <= 4 * se + 0.02 * want, (got, se, want)
    assert r.sunk_fraction - ev.sunk_fraction > 5 * r.sunk_fraction_stderr
    assert 0.3 < r.acceptance < 0.9
    # where on the cap the contact shell's centres sit: the first-order profile
    cap = cap_profile_first_order(g, n_b)
    assert np.all(np.abs(r.cap_profile - cap) <= 4 * r.cap_profile_stderr + 0.02 * cap)
    # the first layer's solid fraction: its count per unit area (a layer one diameter thick)
    grid = (np.stack(np.meshgrid(np.arange(64), np.arange(64)), -1).reshape(-1, 2) + 0.5) / 64
    room = np.mean(lowest_height(g) + 1.0 - floor_height(g, grid))
    want = math.pi / 6 * fo.layer_density * room
    assert abs(r.nu_layer - want) <= 4 * r.nu_layer_stderr + 0.02 * want, (r.nu_layer, want)


@pytest.mark.slow
@pytest.mark.parametrize("n, bias", [(60, 0.01), (186, 0.05)])
def test_a_flat_wall_meets_the_contact_theorem(n, bias):
    """s = 0.1 (a floor ripple of 0.0025): the density at contact is the bulk's
    pressure over T, n_b Z(nu_b) (Carnahan-Starling), within 4 SE plus the
    extrapolation's bias.  That bias is low and grows with the profile's
    steepness: a quadratic over the first 0.2 sigma misses exp(-8 g) by 2 %;
    measured here, -0.4 % at nu_b = 0.1 and -3 % at 0.32.  The dense case is
    the one where the periodic images matter (without them: -17 %)."""
    g = WallGeometry(1.0, 0.1, "square")
    r = layer_mc(g, n, Lx=6.0, Ly=6.0, L=10.0, seed=4, sweeps=20_000)
    n_b = 6 * r.nu_b / math.pi
    want = n_b * (1 + 4 * r.nu_b * float(g0(r.nu_b)))
    assert abs(r.contact_density - want) <= 4 * r.contact_density_stderr + bias * want


def test_the_same_seed_gives_the_same_numbers_on_any_thread_count():
    from granmc._numba import get_threads, set_threads
    g = WallGeometry(1.0, 1.0, "square")
    old = get_threads()
    try:
        set_threads(1)
        a = layer_mc(g, 100, Lx=6.0, Ly=6.0, L=10.0, seed=8, sweeps=200, equilibration=40, blocks=10,
                     replicas=3)
        set_threads(2)
        b = layer_mc(g, 100, Lx=6.0, Ly=6.0, L=10.0, seed=8, sweeps=200, equilibration=40, blocks=10,
                     replicas=3)
    finally:
        set_threads(old)
    assert (a.sunk_fraction, a.registry, a.nu_b) == (b.sunk_fraction, b.registry, b.nu_b)
    assert np.array_equal(a.density_by_gap, b.density_by_gap)
    assert np.array_equal(a.cap_profile, b.cap_profile) and a.nu_layer == b.nu_layer
    c = layer_mc(g, 100, Lx=6.0, Ly=6.0, L=10.0, seed=9, sweeps=200, equilibration=40, blocks=10, replicas=3)
    assert c.sunk_fraction != a.sunk_fraction


def test_bad_input_is_refused_with_the_parameters_name():
    g = WallGeometry(1.0, 1.0, "square")
    with pytest.raises(InputError, match="Lx"):
        layer_mc(g, 50, Lx=6.3, Ly=6.0, L=10.0)
    with pytest.raises(InputError, match="Ly"):
        layer_mc(WallGeometry(1.0, 1.0, "hexagonal"), 50, Lx=6.0, Ly=6.0, L=10.0)
    with pytest.raises(InputError, match="do not fit"):
        layer_mc(g, 400, Lx=6.0, Ly=6.0, L=10.0)
    with pytest.raises(InputError, match="blocks"):
        layer_mc(g, 50, Lx=6.0, Ly=6.0, L=10.0, sweeps=1000, blocks=30)
    with pytest.raises(InputError, match="L must"):
        layer_mc(g, 50, Lx=6.0, Ly=6.0, L=2.5)


def test_a_jammed_start_is_refused_not_reported():
    """At n = 309 (nu_b ~ 0.49, the hard-sphere freezing point) the start grid does
    not melt: the spheres rattle in their cages and the moves shrink to nothing.
    The numbers such a chain gives are the start lattice's, so it is refused."""
    from granmc.errors import ConvergenceError
    g = WallGeometry(1.0, 1.0, "square")
    with pytest.raises(ConvergenceError, match="cages") as exc:
        layer_mc(g, 309, Lx=6.0, Ly=6.0, L=10.0, seed=1, sweeps=2000, equilibration=200, blocks=20)
    assert max(exc.value.details["rms_displacement"]) < 1.0
    ok = layer_mc(g, 186, Lx=6.0, Ly=6.0, L=10.0, seed=1, sweeps=2000, equilibration=200, blocks=20)
    assert min(ok.extra["rms_displacement"]) > 2.0


@pytest.mark.slow
def test_the_dense_layer_packs_the_hollows_beyond_first_order():
    """At nu_b ~ 0.27 the contact shell is densest in the hollows and thins toward
    the tops (every band denser than the band two above it), more steeply than the
    first-order theory (which carries only part of the dense fluid's packing:
    measured 2.2-2.6 against 1.37 for the rim over the top over three seeds), and
    alike on the two sides (at rest no face is upstream)."""
    g = WallGeometry(1.5, 1.3, "hexagonal")
    r = layer_mc(g, 190, Lx=6.5, Ly=3 * 1.3 * math.sqrt(3), L=10.0, seed=3, sweeps=20_000)
    p, se = r.cap_profile, r.cap_profile_stderr
    b = len(p) // 2
    both = 0.5 * (p[:b] + p[b:])
    assert np.all(both[:-2] > both[2:]), p
    fo = cap_profile_first_order(g, 6 * r.nu_b / math.pi)
    assert both[0] / both[-1] > 1.3 * fo[0] / fo[b - 1]
    assert np.all(np.abs(p[:b] - p[b:]) < 4.5 * np.hypot(se[:b], se[b:]))
