"""Scenes: loading, validation, --dry-run round trip,
the scene/command equivalence, and every example scene in scenes/."""
import json
import pathlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import reusing_lammps_runs, same_printout
from granmc.cli import main
from granmc.scenes import SceneError, dumps, execute, loads, resolve
from granmc.scenes.schema import KINDS, register_kind
from granmc.spec import Input, Spec, toml_value

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENES = sorted((ROOT / "scenes").glob("*.toml"))
RECORD = ("scene", "method", "computed", "skipped", "warnings", "command")


def run_cli(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def strip(d, also=()):
    """The command's numbers as JSON text: everything but timing (and the given keys)."""
    from granmc.results import jsonable
    return json.dumps(jsonable({k: v for k, v in d.items() if k not in ("seconds",) + tuple(also)}),
                      sort_keys=True)


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


SHEAR = """kind = "state"
nu = 0.3
grad_u = [[0, 0, 0.2], [0, 0, 0], [0, 0, 0]]
[accuracy]
samples = 40000
seed = 7
"""


# ----------------------------------------------------------------- resolution
def test_defaults_are_the_cli_defaults():
    sc = resolve(loads('kind = "state"'))
    assert (sc["nu"], sc["e"], sc["alpha"], sc["T"], sc["sigma"], sc["mass"]) == (0.3, 0.8, 1.0, 1.0, 1.0, 1.0)
    assert sc["f2"] == "linear" and sc["g0"] == "carnahan-starling"
    acc = sc["accuracy"]
    assert acc == {"samples": 1 << 22, "max_samples": 2_000_000_000, "sampler": "auto", "seed": 0}
    from granmc.cli import build_parser
    from granmc.cli.args import problem_from_args
    from granmc.flow.couette import CouetteProblem
    from granmc.integrals.problem import StateProblem
    # the command line has no defaults of its own: an empty command line is the default scene
    assert problem_from_args(build_parser().parse_args(["estimate"]), StateProblem).scene == sc
    c = resolve(loads('kind = "couette"\ne = 0.9\nL = 10\nU = 1\nQ = 0.001\nN = 0.05'))
    b = problem_from_args(build_parser().parse_args(["couette", "--e", "0.9", "--L", "10", "--U", "1",
                                                     "--Q", "0.001", "--N", "0.05"]), CouetteProblem)
    assert b.scene == c and c["points"] == 201 and c["closure"] == "closed"
    assert "accuracy" not in c                  # only for closure = "mc"
    m = resolve(loads('kind = "couette"\ne = 0.9\nL = 10\nU = 1\nQ = 0.001\nN = 0.05\nclosure = "mc"'))
    # granmc couette's effective defaults for --closure mc (cli/couette.py: rtol 2e-3, seed 0)
    assert m["accuracy"] == {"rtol": 2e-3, "seed": 0, "allow_unconverged": False}
    assert c["path"] == "auto" and "alpha" in c


def test_integer_literal_accepted_for_float_and_float_for_count():
    sc = resolve(loads('kind = "state"\nT = 2\n[accuracy]\nsamples = 1e5'))
    assert sc["T"] == 2.0 and isinstance(sc["T"], float)
    assert sc["accuracy"]["samples"] == 100000 and isinstance(sc["accuracy"]["samples"], int)


def test_gravity_Q_resolves_to_both_plates():
    sc = resolve(loads('kind = "couette"\ne = 0.9\nL = 20\nU = 1\nN = 1\ngravity = 0.002\n'
                       'Q = 0.001\nrho_bar = 0.8'))
    assert "Q" not in sc and sc["Q_bottom"] == sc["Q_top"] == 0.001 and sc["density"] == "mean"


# ----------------------------------------------------------------- validation
BAD = [
    ('kind = "stat"', "kind", "did you mean 'state'"),
    ('nu = 0.3', "kind", "required"),
    ('kind = "state"\nnuu = 0.3', "nuu", "did you mean 'nu'"),
    ('kind = "state"\nnu = "0.3"', "nu", "must be a number"),
    ('kind = "state"\nnu = 1.5', "nu", "(0, 0.74048)"),
    ('kind = "state"\ne = -0.1', "e", "[0, 1]"),
    ('kind = "state"\nT = 0', "T", "(0, inf)"),
    ('kind = "state"\ngrad_u = [1, 2, 3]', "grad_u", "3 rows of 3"),
    ('kind = "state"\ngrad_T = [0, 0]', "grad_T", "3 numbers"),
    ('kind = "state"\nf2 = "exakt"', "f2", "did you mean 'exact'"),
    ('kind = "state"\noutputs = ["gama"]', "outputs", "did you mean 'gamma'"),
    ('kind = "state"\n[accuracy]\nrtol = 1e-3\nsamples = 100', "accuracy", "at most one"),
    ('kind = "state"\n[accuracy]\nsampler = "tilt"', "accuracy.sampler", "did you mean 'tilted'"),
    ('kind = "state"\n[accuracy]\nseed = -1', "accuracy.seed", ">= 0"),
    ('kind = "state"\n[accuracy]\nseed = 1.5', "accuracy.seed", "integer"),
    ('kind = "state"\n[accuracy]\nsamples = true', "accuracy.samples", "integer"),
    ('kind = "state"\n[accuracy]\nrtoll = 0.1', "accuracy.rtoll", "did you mean 'rtol'"),
    ('kind = "state"\nrtol = 0.1', "rtol", "it belongs in [accuracy]"),
    ('kind = "state"\nseed = 1', "seed", "seed"),
    ('kind = "state"\naccuracy = 3', "accuracy", "must be a table"),
    ('kind = "state"\nf2 = "exact"\n[accuracy]\nsampler = "tilted"', "accuracy.sampler", "plain"),
    ('kind = "state"\ngrad_nu = [0, 0, 0.1]', "grad_nu", "no effect"),
    ('kind = "state"\nnu_max = 0.6', "nu_max", "lun-savage"),
    ('kind = "couette"\nL = 10\nU = 1\nQ = 0\nN = 1', "e", "required"),
    ('kind = "couette"\ne = 0.9\nL = 10\nU = 1\nN = 1', "Q", "required without gravity"),
    ('kind = "couette"\ne = 0.9\nL = 10\nU = 1\nN = 1\nQ = 0\nrho_bar = 1', "rho_bar", "needs gravity"),
    ('kind = "couette"\ne = 0.9\nL = 10\nU = 1\nN = 1\ngravity = 0.01\nQ = 0', "rho_bar", "required"),
    ('kind = "couette"\ne = 0.9\nL = 10\nU = 1\nN = 1\ngravity = 0.01\nQ = 0\ndensity = "full"\nrho_bar = 1',
     "rho_bar", "not an input"),
    ('kind = "couette"\ne = 0.9\nL = 10\nU = 1\nN = 1\nQ = 0\n[accuracy]\nrtol = 0.01', "accuracy", "mc"),
    ('kind = "couette"\ne = 0.9\nL = -1\nU = 1\nN = 1\nQ = 0', "L", "(0, inf)"),
    ('kind = "couette"\ne = 0.9\nL = 1\nU = 1\nN = 1\nQ = 0\nclosure = "lun"\nalpha = 1', "alpha", "no alpha"),
    ('kind = "couette"\ne = 0.9\nL = 1\nU = 1\nN = 1\nQ = 0\nclosure = "closd"', "closure", "did you mean 'closed'"),
    ('kind = "state"\nnu = 0.3\n[accuracy\n', None, "invalid TOML"),
]


@pytest.mark.parametrize("text,key,reason", BAD)
def test_bad_scene_one_line_exit_2(tmp_path, capsys, text, key, reason):
    p = write(tmp_path, text)
    rc, out, err = run_cli(capsys, "run", str(p))
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert str(p) in lines[0] and reason in lines[0], lines[0]
    if key is not None:
        assert f": {key}: " in lines[0], lines[0]


def test_missing_file(capsys, tmp_path):
    rc, _, err = run_cli(capsys, "run", str(tmp_path / "nope.toml"))
    assert rc == 2 and "no such file" in err


# ----------------------------------------------------------------- dry run and equivalence
def test_dry_run_round_trip_and_same_result(tmp_path, capsys):
    p = write(tmp_path, SHEAR)
    rc, dry, _ = run_cli(capsys, "run", str(p), "--dry-run")
    assert rc == 0 and "max_samples = 2000000000" in dry and 'sampler = "auto"' in dry
    q = write(tmp_path, dry, "resolved.toml")
    assert resolve(loads(dry)) == resolve(loads(SHEAR))
    _, a, _ = run_cli(capsys, "run", str(p), "--json")
    _, b, _ = run_cli(capsys, "run", str(q), "--json")
    da, db = json.loads(a), json.loads(b)
    assert strip(da) == strip(db)


def test_dry_run_json_is_the_resolved_scene(tmp_path, capsys):
    p = write(tmp_path, SHEAR)
    rc, out, _ = run_cli(capsys, "run", str(p), "--dry-run", "--json")
    assert rc == 0
    d = json.loads(out)              # one JSON object, not the TOML text
    assert d["kind"] == "state" and d["accuracy"]["max_samples"] == 2_000_000_000
    assert resolve(d) == resolve(loads(SHEAR))


def test_an_integer_input_takes_an_integral_float_as_the_python_functions_do(tmp_path, capsys):
    couette = 'kind = "couette"\ne = 0.9\nL = 10.0\nU = 1.0\nQ = 0.001\nN = 0.05\n'
    rc, dry, _ = run_cli(capsys, "run", str(write(tmp_path, couette + "points = 101.0\n")), "--dry-run")
    assert rc == 0 and "\npoints = 101\n" in dry
    rc, _, err = run_cli(capsys, "run", str(write(tmp_path, couette + "points = 101.5\n")), "--dry-run")
    assert rc == 2 and "points: must be an integer, got a float 101.5" in err
    rc, _, err = run_cli(capsys, "run", str(write(tmp_path, couette + "points = 1e300\n")), "--dry-run")
    assert rc == 2 and "points: must be an integer in [5, " in err


def test_scene_equals_its_command_bit_for_bit(tmp_path, capsys):
    import shlex
    p = write(tmp_path, SHEAR.replace("[accuracy]", 'outputs = ["P_xz", "gamma"]\n[accuracy]'))
    _, a, _ = run_cli(capsys, "run", str(p), "--json")
    d = json.loads(a)
    argv = shlex.split(d["command"])[1:]
    assert "--outputs=P_xz,gamma" in argv
    _, b, _ = run_cli(capsys, *argv, "--json")
    c = json.loads(b)
    assert strip(d, RECORD) == strip(c, ("warnings",))
    assert set(RECORD) <= set(d)


def test_text_output_is_table_then_record(tmp_path, capsys):
    p = write(tmp_path, SHEAR)
    rc, out, err = run_cli(capsys, "run", str(p))
    assert rc == 0
    assert out.splitlines()[0].startswith("component")
    assert "\nmethod " in out and "\nskipped " in out and "grad_T: grad_T is zero" in out
    assert "[dilute]" in err                   # warnings to stderr in text mode


def test_strict_exit_4(tmp_path, capsys):
    p = write(tmp_path, SHEAR)                  # nu = 0.3, e = 0.8: dilute
    rc, _, _ = run_cli(capsys, "run", str(p), "--json", "--strict")
    assert rc == 4
    p = write(tmp_path, SHEAR.replace("nu = 0.3", "nu = 0.5\ne = 0.9"))
    rc, out, _ = run_cli(capsys, "run", str(p), "--json", "--strict")
    assert rc == 0 and json.loads(out)["warnings"] == []


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENES, ids=[p.name for p in SCENES])
def test_every_example_scene_runs(path, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                 # a plot path would land here
    with reusing_lammps_runs():           # dem_shear.toml runs in test_scenes_dem.py too
        rc, out, err = run_cli(capsys, "run", str(path), "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert set(RECORD) <= set(d)
    for w in d["warnings"]:
        assert {"code", "message"} <= set(w)
    rc, dry, _ = run_cli(capsys, "run", str(path), "--dry-run")
    assert rc == 0 and resolve(loads(dry)) == resolve(loads(path.read_text()))


def test_example_scenes_cover_the_capabilities():
    scs = {p.name: loads(p.read_text()) for p in SCENES}     # as written (not resolved)
    kinds = [s["kind"] for s in scs.values()]
    assert "state" in kinds and "couette" in kinds
    assert any(s["kind"] == "state" and any(s.get("grad_T", [0])) for s in scs.values())
    assert any(s["kind"] == "state" and s.get("f2") == "exact" and any(s.get("grad_nu", [0]))
               for s in scs.values())
    assert any(s.get("density") == "mean" for s in scs.values())
    assert any(s.get("density") == "full" for s in scs.values())
    assert any(s.get("closure") == "mc" for s in scs.values())
    assert any(s.get("closure") == "lun" for s in scs.values())
    assert any(s.get("g0") in ("torquato", "lun-savage", "ma-ahmadi") for s in scs.values())
    signs = {np.sign(s["Q"]) for s in scs.values() if s["kind"] == "couette" and "Q" in s}
    assert {1.0, -1.0} <= signs                 # lambda > 0 and lambda < 0


def test_lambda_signs_of_the_examples(capsys):
    for name, sign in (("couette_lambda_positive.toml", 1), ("couette_lambda_negative.toml", -1)):
        rc, out, _ = run_cli(capsys, "run", str(ROOT / "scenes" / name), "--json")
        assert rc == 0 and np.sign(json.loads(out)["lambda"]) == sign


# ----------------------------------------------------------------- the registry
def test_a_new_kind_registers_without_touching_the_others():
    from granmc.problem import Problem
    from granmc.results import Run

    class Echo(Problem):
        def run(self):
            return Run(kind="echo-test", result=None, payload={"twice": 2 * self.x}, text="",
                       scene=self.scene)

    def check(sc, fail, given):
        if sc["x"] == 13:
            fail("x", "unlucky")

    Echo.spec = Spec("echo-test", (Input("x", "float", 1.0, lo=0.0),), check=check, build=Echo)
    register_kind(Echo.spec, replace=True)
    try:
        sc = resolve(loads('kind = "echo-test"\nx = 2'))
        assert execute(sc).to_dict()["twice"] == 4.0
        assert resolve(loads(dumps(sc))) == sc
        with pytest.raises(SceneError, match="x: unlucky"):
            resolve(loads('kind = "echo-test"\nx = 13'))
        with pytest.raises(SceneError, match="did you mean 'x'"):
            resolve(loads('kind = "echo-test"\nxx = 13'))
        assert resolve(loads('kind = "state"'))["nu"] == 0.3
    finally:
        KINDS.pop("echo-test")


# ----------------------------------------------------------------- property tests
_num = st.floats(-0.3, 0.3, allow_nan=False)
_row = st.lists(st.one_of(st.just(0.0), _num), min_size=3, max_size=3)


@st.composite
def state_scenes(draw):
    sc = {"kind": "state"}
    for k, lo, hi in (("nu", 0.05, 0.6), ("e", 0.0, 1.0), ("alpha", 0.0, 2.0), ("T", 0.1, 5.0)):
        if draw(st.booleans()):
            sc[k] = draw(st.floats(lo, hi, allow_nan=False))
    if draw(st.booleans()):
        sc["grad_u"] = draw(st.lists(_row, min_size=3, max_size=3))
    if draw(st.booleans()):
        sc["grad_T"] = draw(_row)
    if draw(st.booleans()):
        names = ["P_xx", "P_yy", "P_zz", "P_xy", "P_xz", "P_yz", "q_x", "q_y", "q_z", "gamma", "P", "q"]
        sc["outputs"] = draw(st.lists(st.sampled_from(names), min_size=1, max_size=4, unique=True))
    acc = {"samples": draw(st.integers(1 << 12, 1 << 14)), "seed": draw(st.integers(0, 2**31))}
    acc["sampler"] = draw(st.sampled_from(["auto", "tilted", "symmetric", "plain", "rqmc",
                                           "linear-response", "importance"]))
    sc["accuracy"] = acc
    return sc


def _toml(d):
    top = [f"{k} = {toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    tabs = [f"[{k}]\n" + "\n".join(f"{a} = {toml_value(b)}" for a, b in v.items())
            for k, v in d.items() if isinstance(v, dict)]
    return "\n".join(top) + "\n" + "\n".join(tabs) + "\n"


@pytest.mark.slow
@settings(max_examples=12, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(state_scenes())
def test_property_dry_run_round_trip_same_result(raw):
    sc = resolve(loads(_toml(raw)))
    again = resolve(loads(dumps(sc)))
    assert again == sc
    a, b = execute(sc), execute(again)
    assert strip(a.to_dict()) == strip(b.to_dict())


@settings(max_examples=8, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(state_scenes())
def test_property_scene_equals_command(capsys, raw):
    sc = resolve(loads(_toml(raw)))
    d = execute(sc).to_dict()
    import shlex
    rc, out, _ = run_cli(capsys, *shlex.split(d["command"])[1:], "--json")
    assert rc == 0
    assert strip(d, RECORD) == strip(json.loads(out), ("warnings",))


_BAD_EDITS = st.sampled_from([
    ("nu", 1.5), ("nu", "x"), ("e", 2.0), ("T", -1.0), ("alpha", -0.5), ("grad_u", [1, 2]),
    ("grad_T", "0,0,1"), ("sigma", 0.0), ("f2", "lin"), ("g0", "carnahan"), ("outputs", ["P_q"]),
    ("nuu", 0.3), ("Tt", 1.0), ("samples", 100), ("outputs", []),
])


@settings(max_examples=15, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(state_scenes(), _BAD_EDITS)
def test_property_invalid_scene_one_line_exit_2(tmp_path_factory, raw, edit):
    import contextlib
    import io
    k, v = edit
    raw = dict(raw)
    raw[k] = v
    p = tmp_path_factory.mktemp("bad") / "bad.toml"
    p.write_text(_toml(raw))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        rc = main(["run", str(p)])
    lines = err.getvalue().strip().splitlines()
    assert rc == 2 and len(lines) == 1 and str(p) in lines[0] and f"{k}" in lines[0], lines


@pytest.mark.rounding
def test_readme_example_output_is_real(capsys):
    text = (ROOT / "README.md").read_text()
    marker = "`granmc run scenes/couette_lambda_positive.toml` prints (stdout):\n\n```\n"
    a = text.index(marker) + len(marker)
    shown = text[a:text.index("```\n", a)]
    rc, out, _ = run_cli(capsys, "run", str(ROOT / "scenes" / "couette_lambda_positive.toml"))
    # the text exactly, each printed float to one unit of its last digit, the
    # residual (rounding noise) as below 1e-10: conftest.same_printout
    assert rc == 0 and same_printout(out, shown) == []
    assert "residual" in shown and "branches  1 steady state, 1 stable" in shown


@pytest.mark.slow
def test_not_converged_exit_3_with_json(tmp_path, capsys):
    p = write(tmp_path, 'kind = "couette"\ne = 0.9\nL = 10\nU = 1\nQ = 0.0005\nN = 0.05\nclosure = "lun"')
    rc, out, err = run_cli(capsys, "run", str(p), "--json")
    assert rc == 3 and "not converged" in err
    d = json.loads(out)
    assert d["converged"] is False and d["scene"]["closure"] == "lun" and d["warnings"] == []
    import shlex
    rc2, out2, _ = run_cli(capsys, *shlex.split(d["command"])[1:], "--json")
    assert rc2 == 3 and {k: v for k, v in json.loads(out2).items()} == \
        {k: d[k] for k in ("converged", "reason", "error", "warnings")}


@pytest.mark.slow
def test_plot_key_writes_the_profile(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    p = write(tmp_path, 'kind = "couette"\ne = 0.9\nL = 10\nU = 1\nQ = 0.001\nN = 0.05\npoints = 41\n'
                        'plot = "profiles.png"')
    rc, out, _ = run_cli(capsys, "run", str(p), "--json")
    assert rc == 0 and (tmp_path / "profiles.png").stat().st_size > 0
    assert "--plot=profiles.png" in json.loads(out)["command"]


def test_same_printout_allows_one_unit_in_the_last_digit_only():
    a = "S         0.01743307112\nsolved    in 5 Newton iterations (scaling path, residual 4.23e-13)\n"
    assert same_printout(a, a) == []
    assert same_printout(a, a.replace("07112", "07113")) == []          # one unit
    assert same_printout(a, a.replace("07112", "07114"))                # two units
    assert same_printout(a, a.replace("5 Newton", "6 Newton"))          # integers exactly
    assert same_printout(a, a.replace("4.23e-13", "9.1e-14")) == []     # residual: noise
    assert same_printout(a, a.replace("4.23e-13", "2e-9"))
    assert same_printout(a, a.replace("scaling", "general"))
    assert same_printout("x 1.5e-03", "x 1.6e-03") == []                 # one unit of 1e-4
    assert same_printout("x 1.5e-03", "x 1.7e-03")
