"""The one specification of every input (granmc.spec) and what is generated from it."""
import os
import subprocess
import sys

import pytest

from granmc.cli import build_parser
from granmc.errors import InputError
from granmc.scenes import get_kind, kind_names, resolve
from granmc.spec import Input, Spec
from granmc.sweeps import runners

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _flags(command):
    p = build_parser()
    sub = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    return {s for a in sub.choices[command]._actions for s in a.option_strings}


@pytest.mark.parametrize("kind", ["state", "couette", "dem-shear", "dem-couette", "dsmc-cooling",
                                  "dsmc-shear"])
def test_scene_keys_sweep_parameters_and_flags_are_one_set(kind):
    spec = get_kind(kind)
    keys = {i.key for i in spec.inputs}
    sweepable = {n for n in runners.get(kind).parameters() if "." not in n}
    # every input is a scene key; the sweepable ones are the sweep parameters by flat name
    assert sweepable == {i.dest for i in spec.inputs if i.sweep}
    # f1: which uniform-shear rheology a homogeneous-shear run prints beside it (not a row column)
    assert {i.dest for i in spec.inputs if not i.sweep} <= {"seed", "threads", "plot", "f1", "follow",
                                                            "to", "follow_points"}
    assert len(keys) == len(spec.inputs)
    if spec.command:
        own = {"-h", "--help", "--json", "--strict"}
        assert _flags(spec.command) - own == {i.flag for i in spec.inputs if i.cli}


def test_coefficients_flags_come_from_its_spec():
    from granmc.flow.couette import COEFFICIENTS_SPEC, COUETTE_SPEC
    assert _flags("coefficients") - {"-h", "--help", "--json", "--strict"} == \
        {i.flag for i in COEFFICIENTS_SPEC.inputs}
    # the closure inputs are the very same objects in both specs (written once)
    by = COUETTE_SPEC.by_dest()
    for i in COEFFICIENTS_SPEC.inputs:
        if i.dest in ("e", "alpha", "g0", "nu_max", "mfix_alpha", "mc_rtol", "seed"):
            assert i is by[i.dest]


def test_names_match_their_implementations():
    from granmc import names
    from granmc.flow.closures import CLOSURE_NAMES
    from granmc.integrals.estimator import SAMPLERS
    from granmc.theory.g0 import G0_MODELS
    assert tuple(G0_MODELS) == names.G0_NAMES
    assert SAMPLERS == names.SAMPLERS and CLOSURE_NAMES == names.CLOSURE_NAMES
    for cat, items in names.DESCRIPTIONS.items():
        assert set(items) == set({"g0": names.G0_NAMES, "f2": names.F2_KINDS,
                                  "sampler": names.SAMPLER_CHOICES,
                                  "closure": names.CLOSURE_NAMES, "wall": names.WALL_NAMES}[cat])


def test_wall_names_match_their_implementations():
    """Every wall name users choose from builds the wall model of that name, and
    an unknown one is refused with exactly those names; the lattices are the
    wall integrals' own."""
    from granmc import names
    from granmc.flow.walls import make_wall
    from granmc.integrals.wall import LATTICES
    params = {"specified": dict(Q=0.001), "johnson-jackson": dict(specularity=0.5, e_wall=0.9),
              "bumpy": dict(diameter=1.0, spacing=1.0, e_wall=0.9)}
    assert set(params) == set(names.WALL_NAMES)
    for name in names.WALL_NAMES:
        assert make_wall(name, **params[name]).name == name
    with pytest.raises(InputError) as exc:
        make_wall("smooth")
    listed = str(exc.value).split("one of ", 1)[1].split(";", 1)[0]
    assert listed.split(", ") == list(names.WALL_NAMES)
    assert names.WALL_LATTICES == LATTICES


def test_defaults_written_once():
    """Defaults that had drifted apart between the commands, scenes and library have one source each."""
    import inspect
    from granmc.dem import DemShear
    from granmc.dem.shear.problem import DEM_SHEAR_SPEC
    from granmc.flow.mc_closure import MCClosure
    from granmc.flow.couette import COUETTE_SPEC, MC_RTOL
    from granmc.flow.couette_plates import solve_couette
    sig = inspect.signature(MCClosure.from_estimator)
    assert sig.parameters["rtol"].default == MC_RTOL.default == 2e-3
    assert COUETTE_SPEC.by_dest()["points"].lo == 5
    with pytest.raises(InputError, match="points must be an integer in \\[5"):
        from granmc.flow.closures import make_closure
        solve_couette(make_closure("closed", 0.9), L=10, U=1, Q=0.001, N=0.05, points=4)
    assert DemShear(nu=0.3, e=0.9).replicas == DEM_SHEAR_SPEC.by_dest()["replicas"].default == 4


def test_grad_nu_with_linear_f2_is_an_error_everywhere(capsys, tmp_path):
    from granmc.cli import main
    assert main(["estimate", "--grad-nu", "0,0,0.1"]) == 2
    assert "grad_nu has no effect with f2 = linear" in capsys.readouterr().err
    s = tmp_path / "s.toml"
    s.write_text('kind = "state"\ngrad_nu = [0.0, 0.0, 0.1]\n')
    assert main(["run", str(s)]) == 2
    assert "grad_nu: has no effect with f2 = linear" in capsys.readouterr().err
    assert main(["sweep", "--nu", "0.2,0.3", "--grad-nu", "0,0,0.1", "--out",
                 str(tmp_path / "x.csv")]) == 2
    assert "grad_nu has no effect with f2 = linear" in capsys.readouterr().err


def test_same_message_from_cli_scene_and_sweep(capsys, tmp_path):
    from granmc.cli import main
    body = "must be in (0, 0.74048), got 1.5"
    assert main(["estimate", "--nu", "1.5"]) == 2
    assert capsys.readouterr().err.strip() == f"granmc: error: nu {body}"
    s = tmp_path / "s.toml"
    s.write_text('kind = "state"\nnu = 1.5\n')
    assert main(["run", str(s)]) == 2
    assert capsys.readouterr().err.strip() == f"granmc: error: {s}: nu: {body}"
    assert main(["sweep", "--nu", "0.5,1.5", "--out", str(tmp_path / "x.csv")]) == 2
    assert capsys.readouterr().err.strip() == f"granmc: error: nu {body}"


def test_swept_couette_scene_keeps_on_off_settings(tmp_path):
    """allow_unconverged = true survives a sweep of the scene (it was dropped)."""
    s = tmp_path / "c.toml"
    s.write_text('kind = "couette"\ne = 0.9\nL = 10.0\nU = 1.0\nQ = 0.001\nN = 0.05\n'
                 'closure = "mc"\n[accuracy]\nrtol = 1e-2\nallow_unconverged = true\nseed = 3\n')
    kind, base, seed = runners.scene_base(str(s))
    assert kind == "couette" and base["mc_allow_unconverged"] is True and seed == 3
    from granmc.sweeps.grid import Sweep
    sw = Sweep(kind, {k: v for k, v in base.items() if k != "N"}, [("N", [0.05, 0.1])], seed)
    pr = runners.get("couette").build(next(sw.points()).params)
    assert pr.scene["accuracy"]["allow_unconverged"] is True
    assert pr.scene["accuracy"]["rtol"] == 1e-2


def test_problem_replace_validates_again():
    from granmc.integrals.problem import StateProblem
    p = StateProblem.from_values(nu=0.3, shear=0.2, rtol=1e-2)
    assert p.scene["grad_u"][0][2] == 0.2 and p.rtol == 1e-2 and p.samples is None
    q = p.replace(nu=0.4)
    assert q.nu == 0.4 and q.scene["grad_u"][0][2] == 0.2
    with pytest.raises(InputError, match="nu must be in"):
        p.replace(nu=2.0)
    with pytest.raises(InputError, match="not an input of a state problem"):
        StateProblem.from_values(sheer=0.2)


def test_dry_run_round_trip_for_every_kind():
    for kind in kind_names():
        spec = get_kind(kind)
        raw = {"kind": kind}
        if kind == "couette":
            raw.update(e=0.9, L=10.0, U=1.0, Q=0.0, N=1.0)
        if kind == "dem-shear":
            raw.update(nu=0.3, e=0.9)
        if kind == "dem-couette":
            raw.update(nu_mean=0.3, e=0.9, e_wall=0.8, L=10.0, U=1.0, Lx=6.0, Ly=6.0)
        if kind.startswith("dsmc-"):
            raw.update(nu=0.3, e=0.9)
        sc = resolve(raw)
        import tomllib
        assert resolve(tomllib.loads(spec.dumps(sc))) == sc


def test_docs_inputs_table_is_generated():
    sys.path.insert(0, os.path.join(ROOT, "scripts"))
    import gen_inputs_doc
    with open(gen_inputs_doc.OUT) as f:
        assert f.read() == gen_inputs_doc.render(), "docs/inputs.md is stale: run scripts/gen_inputs_doc.py"


def test_wrong_table_and_mistyped_flag_hints(capsys, tmp_path):
    from granmc.cli import main
    s = tmp_path / "c.toml"
    s.write_text('kind = "couette"\ne = 0.9\nL = 1.0\nU = 1.0\nQ = 0.0\nN = 1.0\nallow_unconverged = true\n')
    assert main(["run", str(s)]) == 2
    assert "it belongs in [accuracy]" in capsys.readouterr().err
    assert main(["estimate", "--sheer", "0.2"]) == 2
    assert "did you mean --shear?" in capsys.readouterr().err


def test_input_validation_of_the_spec_itself():
    with pytest.raises(ValueError, match="unknown input type"):
        Input("x", "complex")
    with pytest.raises(ValueError, match="repeated"):
        Spec("k", (Input("x", "float"), Input("x", "int")))
    i = Input("Q_bottom", "float")
    assert i.flag == "--Q-bottom" and i.dest == "Q_bottom" and i.key == "Q_bottom"


def test_help_and_usage_errors_import_nothing_heavy():
    code = ("import sys\nfrom granmc.cli import main\n"
            "for argv in (['--help'], ['estimate', '--help'], ['couette', '--help'], ['estimate', '--sheer', '1']):\n"
            "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
            "bad = [m for m in ('numpy', 'numba', 'scipy', 'matplotlib') if m in sys.modules]\n"
            "print('HEAVY:' + ','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip().splitlines()[-1] == "HEAVY:", out.stderr


def test_version_flag_is_the_package_version(capsys):
    import granmc
    from granmc.cli import main
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"granmc {granmc.__version__}"
