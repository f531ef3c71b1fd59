"""The couette problem's inputs (granmc.flow.couette): walls, load control,
branches -- one spec for the command line, scenes and sweeps."""
import json

import pytest

from granmc.cli import main
from granmc.errors import InputError
from granmc.flow.couette import COUETTE_SPEC, CouetteProblem, wall_settings
from granmc.scenes import loads, resolve

BASE = dict(e=0.9, L=20.0, U=1.0)


def test_wall_tables_inherit_and_override():
    sc = resolve(loads('kind = "couette"\ne = 0.9\nL = 20.0\nU = 1.0\nN = 1.0\n'
                       '[wall]\nmodel = "johnson-jackson"\nspecularity = 0.5\ne_wall = 0.9\n'
                       '[wall.top]\nspecularity = 0.1\n'))
    w = wall_settings(sc)
    assert w["bottom"] == ("johnson-jackson", {"specularity": 0.5, "e_wall": 0.9})
    assert w["top"] == ("johnson-jackson", {"specularity": 0.1, "e_wall": 0.9})
    sc2 = resolve(loads('kind = "couette"\ne = 0.9\nL = 20.0\nU = 1.0\nN = 1.0\n'
                        '[wall]\nmodel = "johnson-jackson"\nspecularity = 0.5\ne_wall = 0.9\n'
                        '[wall.top]\nmodel = "bumpy"\ne_wall = 0.86\ndiameter = 1.0\nspacing = 1.0\n'))
    w2 = wall_settings(sc2)
    assert w2["top"] == ("bumpy", {"e_wall": 0.86, "diameter": 1.0, "spacing": 1.0})
    bottom, top = CouetteProblem(sc2).walls()
    assert bottom.name == "johnson-jackson" and top.name == "bumpy"


@pytest.mark.parametrize("values, msg", [
    (dict(wall="johnson-jackson", e_wall=0.9, N=1.0), "specularity is required for wall model"),
    (dict(wall="johnson-jackson", specularity=1.5, e_wall=0.9, N=1.0), "specularity must be in [0, 1]"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.0, N=1.0), "e_wall must be in (0, 1]"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=1.0, nu_mean=0.3), "exactly one of N"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9), "exactly one of N"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=1.0, Q=0.1), "Q is not an input"),
    (dict(wall="specified", Q=0.0, nu_mean=0.3), "nu_mean needs physical walls"),
    (dict(wall="specified", Q=0.0, N=1.0, specularity=0.5), "not a parameter of wall model 'specified'"),
    (dict(wall="bumpy", e_wall=0.9, wall_diameter=1.0, N=1.0), "spacing is required"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, nu_mean=0.3, gravity=0.01),
     "gravity with physical walls needs pressure control"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=1.0, gravity=0.01),
     "rho_bar is required with density mean"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=1.0, gravity=0.01, density="full",
          Q_top=0.1), "Q_top is not an input with physical walls"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=1.0, rho_bar=0.5), "needs gravity"),
    (dict(Q=0.0, N=1.0, branches="none", branch=1), "branch needs branches auto or all"),
    (dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=1.0, branch=1),
     "branch (returning a chosen state of the list) is not available with physical walls"),
])
def test_bad_wall_input(values, msg):
    with pytest.raises(InputError) as exc:
        CouetteProblem.from_values(**BASE, **values)
    assert msg in str(exc.value)


def test_gravity_between_physical_walls_runs_as_a_scene():
    """The scene/command-line route gives the library's solve, number for number."""
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_walls import solve_couette_walls
    from granmc.flow.walls import JohnsonJacksonWall
    jj = dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=0.02, gravity=0.001,
              density="full", closure="lun", points=41)          # nu 0.11-0.38
    run = CouetteProblem.from_values(**BASE, **jj).run()
    ref = solve_couette_walls(make_closure("lun", 0.9), L=20.0, U=1.0, N=0.02, G=0.001,
                              density="full", bottom=JohnsonJacksonWall(0.5, 0.9), points=41)
    assert run.result.S_over_N == ref.S_over_N and list(run.result.T) == list(ref.T)
    assert run.payload["G"] == 0.001 and "gravity" not in [k["name"] for k in run.skipped]


def test_walls_search_unless_told_not_to():
    jj = dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, N=0.1)
    run = CouetteProblem.from_values(**BASE, **jj, branches="none").run()
    assert [k["name"] for k in run.skipped] == ["gravity", "branch search"]
    assert run.result.branches == []
    run = CouetteProblem.from_values(**BASE, **jj).run()                      # auto: the search
    assert "branch search" not in [k["name"] for k in run.skipped]
    assert run.result.branch_search["method"] == "deflated Newton" and run.result.branches
    run = CouetteProblem.from_values(**BASE, Q=0.0, N=1.0).run()
    assert "branch search" not in [k["name"] for k in run.skipped]


def test_bad_wall_input_is_one_line_exit_2(capsys):
    assert main(["couette", "--e", "0.9", "--L", "20", "--U", "1", "--N", "1", "--wall",
                 "johnson-jackson", "--specularity", "2", "--e-wall", "0.9"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "granmc: error: specularity must be in [0, 1], got 2"
    assert main(["couette", "--e", "0.9", "--L", "20", "--U", "1", "--N", "1", "--wall", "bumpy",
                 "--wall-spacing", "3", "--wall-diameter", "1", "--e-wall", "0.86"]) == 2
    assert "a flow sphere passes between the wall spheres" in capsys.readouterr().err


def test_specified_walls_are_todays_solver_bit_for_bit():
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_plates import solve_couette
    r = CouetteProblem.from_values(e=0.9, L=10.0, U=1.0, Q=0.001, N=0.05, points=41,
                                 branches="none").run().result
    ref = solve_couette(make_closure("closed", 0.9), L=10.0, U=1.0, Q=0.001, N=0.05, points=41)
    assert r.S_over_N == ref.S_over_N and (r.T == ref.T).all() and (r.nu == ref.nu).all()


def test_jj_walls_through_the_cli_report_the_walls(capsys):
    rc = main(["couette", "--e", "0.9", "--L", "20", "--U", "1", "--nu-mean", "0.3", "--points", "61",
               "--wall", "johnson-jackson", "--specularity", "0.5", "--e-wall", "0.9", "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    for side in ("bottom", "top"):
        w = d["walls"][side]
        assert w["model"] == "johnson-jackson" and w["specularity"] == 0.5
        assert {"slip", "T", "nu", "shear_stress", "energy_flux"} <= set(w)
    assert d["walls"]["bottom"]["slip"] == pytest.approx(-d["walls"]["top"]["slip"], rel=1e-8)
    assert abs(d["nu_mean"] - 0.3) < 1e-9


def test_every_wall_input_is_a_flag_a_scene_key_and_a_sweep_parameter():
    from granmc.sweeps import runners
    params = runners.get("couette").parameters()
    for inp in COUETTE_SPEC.inputs:
        if inp.table and inp.table.startswith("wall"):
            assert inp.dest in params and inp.flag.startswith("--")


def test_a_closed_cell_is_tested_as_one():
    """nu_mean given (volume control): the returned state's stability is tested with the
    mass held fixed, not against a reservoir at N; N given: a loaded lid; either
    overridden by stability."""
    jj = dict(wall="johnson-jackson", specularity=0.5, e_wall=0.9, closure="lun")
    vol = CouetteProblem.from_values(**BASE, **jj, nu_mean=0.3).run().result
    assert [b.control for b in vol.branches] == ["volume"]
    pres = CouetteProblem.from_values(**BASE, **jj, N=0.1).run().result
    assert [b.control for b in pres.branches] == ["lid"]
    res = CouetteProblem.from_values(**BASE, **jj, N=0.1, stability="reservoir").run().result
    assert [b.control for b in res.branches] == ["reservoir"]
