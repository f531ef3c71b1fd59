"""The shear cell's predictions compare like with like (granmc.dem.cell.predict).

The DEM measures T pooled over the central bins and slip and T over the wall
layer; :func:`pooled` computes the same observables from a continuum profile.
Checked against integrals done by hand and, on a solved cell, against
adaptive quadrature, and wired into the entries of :func:`predict_cell` (the
comparison once used T(0) and the boundary values).
"""
from __future__ import annotations

import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from granmc.dem.cell.predict import _entry, pooled
from granmc.errors import InputError


def _sol(z, nu, u, T):
    return SimpleNamespace(z=np.asarray(z, float), nu=np.asarray(nu, float),
                           u=np.asarray(u, float), T=np.asarray(T, float))


Z = np.linspace(-2.0, 2.0, 4001)


def test_uniform_fields_are_returned():
    s = _sol(Z, np.full_like(Z, 0.3), np.full_like(Z, 0.2), np.full_like(Z, 0.05))
    u, T = pooled(s, [-1.0, -0.5, 0.0, 1.5])
    assert u == pytest.approx(0.2, rel=1e-14) and T == pytest.approx(0.05, rel=1e-14)


def test_velocity_spread_within_a_bin_counts_as_temperature():
    # u = G z, uniform nu and T: one bin of width w has var(u) = G^2 w^2 / 12, a
    # third of it in T; two bins of width w/2 a quarter of that (per-bin means)
    G, T0 = 0.4, 0.01
    s = _sol(Z, np.ones_like(Z), G * Z, np.full_like(Z, T0))
    u1, T1 = pooled(s, [-1.0, 1.0], sub=2000)
    assert u1 == pytest.approx(0.0, abs=1e-15)
    assert T1 == pytest.approx(T0 + G ** 2 * 2.0 ** 2 / 36.0, rel=1e-6)
    _, T2 = pooled(s, [-1.0, 0.0, 1.0], sub=2000)
    assert T2 == pytest.approx(T0 + G ** 2 * 1.0 ** 2 / 36.0, rel=1e-6)


def test_count_weighting():
    # nu = 1 + z, T = z on [0, 1]: int nu T / int nu = (1/2 + 1/3) / (3/2) = 5/9
    z = np.linspace(0.0, 1.0, 1001)
    s = _sol(z, 1.0 + z, np.zeros_like(z), z)
    assert pooled(s, [0.0, 1.0], sub=1000)[1] == pytest.approx(5.0 / 9.0, rel=1e-6)
    # bins are clipped to the domain; none inside is refused
    assert pooled(s, [-1.0, 1.0], sub=1000)[1] == pytest.approx(5.0 / 9.0, rel=1e-6)
    with pytest.raises(InputError, match="no part of the bins"):
        pooled(s, [2.0, 3.0])


def _pooled_by_quadrature(sol, edges):
    """The DEM's pooled (u, T) of a solution over bins, by scipy's adaptive
    quadrature of its piecewise-linear profiles (the solution's nodes as break
    points): per bin c = int nu, u_b = int nu u / c, T_b = int nu (T + (u - u_b)^2/3) / c;
    then the count-weighted means over the bins."""
    from scipy.integrate import quad

    def f(name):
        return lambda z: float(np.interp(z, sol.z, getattr(sol, name)))
    nu, u, T = f("nu"), f("u"), f("T")
    C = U = E = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        inner = [z for z in sol.z if a < z < b] or None

        def integral(g):
            return quad(g, a, b, points=inner, limit=200, epsabs=0.0, epsrel=1e-12)[0]
        c = integral(nu)
        ub = integral(lambda z: nu(z) * u(z)) / c
        Tb = integral(lambda z: nu(z) * (T(z) + (u(z) - ub) ** 2 / 3.0)) / c
        C, U, E = C + c, U + c * ub, E + c * Tb
    return U / C, E / C


@pytest.mark.filterwarnings("ignore::granmc.errors.GranmcWarning")
def test_entries_compare_the_dems_observables():
    # a cell between bumpy walls at e = 0.8, where the walls heat the flow and T
    # is 3x higher at the walls than at z = 0 (docs/walls.md)
    from granmc.flow.bumpy import BumpyWall
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_walls import solve_couette_walls
    sol = solve_couette_walls(make_closure("lun", 0.8), L=9.0, U=1.0,
                              bottom=BumpyWall(1.0, 1.0, 0.8), nu_mean=0.3, points=121,
                              propagate=False)
    zb = np.arange(-4.875, 5.0, 0.25)                    # DEM bin centres, width 0.25
    walls = {"bottom": dict(u_wall=-1.0, z_range=[-4.293, -3.293], slip=0.3, slip_stderr=0.01,
                            T=0.02, T_stderr=0.001, layered_band=1.5),
             "top": dict(layered_band=1.0)}
    # DEM profiles equal to the solution at the bin centres: the profile RMS is 0
    Tc_dem = 0.0128
    prof = dict(z=zb, nu=np.interp(zb, sol.z, sol.nu), u=np.interp(zb, sol.z, sol.u),
                T=np.interp(zb, sol.z, sol.T))
    dem = SimpleNamespace(S_over_N=0.34, S_over_N_stderr=0.003, N=0.02, N_stderr=0.001,
                          walls=walls, centre=dict(T=Tc_dem, T_stderr=0.0005, z_range=[-2.5, 2.5]),
                          profiles=prof)
    case = SimpleNamespace(L=10.0, U=1.0, wall_diameter=1.0)
    e = _entry(sol, dem, case, None)
    # the expected observables by adaptive quadrature of the piecewise-linear profiles
    # (pooled uses the trapezoidal rule on 64 points a bin: 1e-6 .. 1e-5 from these)
    _, Tc = _pooled_by_quadrature(sol, np.arange(-2.5, 2.5 + 0.125, 0.25))   # 20 central bins
    uw, Tw = _pooled_by_quadrature(sol, [-4.293, -3.293])                     # the wall layer
    assert e["T_centre"]["predicted"] == pytest.approx(Tc, rel=1e-4)
    assert e["slip"]["predicted"] == pytest.approx(uw + 1.0, rel=1e-4)
    assert e["T_wall"]["predicted"] == pytest.approx(Tw, rel=1e-4)
    T0 = float(np.interp(0.0, sol.z, sol.T))
    assert e["at_boundary"]["T_at_z0"] == T0
    assert e["at_boundary"]["slip"] == sol.walls["bottom"]["slip"]
    # the pooled centre is well above T(0) here; the layer lies inside the flow, where
    # u has moved further from the wall's, so its slip is above the boundary's
    assert Tc > 1.1 * T0
    assert 0.0 < e["at_boundary"]["slip"] < e["slip"]["predicted"]
    assert e["T_centre"]["rel_dev"] == pytest.approx((e["T_centre"]["predicted"] - Tc_dem) / Tc_dem, rel=1e-12)
    assert math.isfinite(e["T_centre"]["z"])
    assert e["profile_rms"] == {"nu": 0.0, "u": 0.0, "T": 0.0}


def test_walls_doc_table_is_the_script_output():
    """docs/walls.md's shear-cell table is what scripts/walls_table.py prints from its rows,
    Garzó-Dufty column included."""
    import importlib.util
    import os
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    spec = importlib.util.spec_from_file_location("walls_table", os.path.join(root, "scripts", "walls_table.py"))
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    table = m.table(os.path.join(root, "docs", "walls_table.jsonl"))
    assert "garzo-dufty/bumpy" in table.splitlines()[0]
    assert table in open(os.path.join(root, "docs", "walls.md")).read()


def test_layering_doc_table_is_the_script_output():
    """docs/walls.md's layering table is what scripts/layering.py prints from its rows, and
    its figures exist."""
    import importlib.util
    import os
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    spec = importlib.util.spec_from_file_location("layering", os.path.join(root, "scripts", "layering.py"))
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    table = m.table(os.path.join(root, "docs", "layering.jsonl"))
    assert len(table.splitlines()) == 2 + len(m.CELLS)
    assert table in open(os.path.join(root, "docs", "walls.md")).read()
    for f in ("layering_nu.png", "layering_registry.png", "layering_velocity_gap.png"):
        assert os.path.getsize(os.path.join(root, "docs", f)) > 10_000


@pytest.mark.slow
def test_layer_equilibrium_doc_table_is_the_script_output():
    """docs/walls.md's equilibrium-layer table is what scripts/layer_equilibrium.py
    prints from its rows and the layering rows (the theory's columns recomputed),
    and its figure exists."""
    m = _script("layer_equilibrium")
    _in_walls_doc(m.table(_docs("layer_equilibrium.jsonl")), 5, "layer_equilibrium_nu.png")
    _in_walls_doc(m.stiffer_table(_docs("layer_equilibrium.jsonl"), _docs("layer_equilibrium_stiffer.jsonl")), 3 + 1)


@pytest.mark.slow
@pytest.mark.rounding
def test_cap_contacts_doc_table_is_the_script_output():
    """docs/walls.md's where-on-the-cap tables are what scripts/cap_contacts.py prints
    from its rows (the friction coefficients and the needed slip recomputed from the
    stored profiles by today's code), and its figure exists."""
    m = _script("cap_contacts")
    _in_walls_doc(m.table(_docs("cap_contacts.jsonl")), 10, "cap_contacts.png")
    _in_walls_doc(m.needed_slip_table(_docs("cap_contacts.jsonl")), 10)


_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _docs(name):
    return os.path.join(_ROOT, "docs", name)


def _in_walls_doc(table, rows, figure=None):
    """The printed table has its header and ``rows`` rows and stands in docs/walls.md
    as printed; the figure, if named, exists."""
    assert len(table.splitlines()) == 2 + rows
    assert table in open(_docs("walls.md")).read()
    if figure is not None:
        assert os.path.getsize(_docs(figure)) > 10_000


def _script(name):
    """scripts/<name>.py as a module."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, os.path.join(_ROOT, "scripts", name + ".py"))
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m
