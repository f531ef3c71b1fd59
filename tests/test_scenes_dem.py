"""Scene kind dem-shear (granmc.dem.shear.problem): granmc run on a small LAMMPS case."""
import json
import pathlib

import pytest

from conftest import reusing_lammps_runs
from granmc.cli import main
from granmc.dem import INSTALL_HINT, DemUnavailable

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "dem_shear.toml"


def run_cli(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err




@pytest.fixture(scope="module")
def json_run():
    import contextlib
    import io
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), reusing_lammps_runs():
        rc = main(["run", str(SCENE), "--json"])
    return rc, json.loads(out.getvalue()), err.getvalue()


@pytest.mark.slow
def test_json_keys_and_closures(json_run):
    rc, d, err = json_run
    assert rc == 0, err
    for k in ("P", "P_stderr", "T", "T_stderr", "S_over_N", "S_over_N_stderr", "overlap_max",
              "closures", "scene", "method", "warnings", "computed", "skipped"):
        assert k in d
    assert d["scene"]["kind"] == "dem-shear" and d["scene"]["g0"] == "carnahan-starling"
    assert d["T"] > 0 and d["T_stderr"] > 0 and d["S_over_N_stderr"] > 0
    assert set(d["closures"]) == {"closed(alpha=1)", "lun", "lun-collisional", "lun-mfix", "garzo-dufty",
                                  "closed(alpha=contact)", "uniform-shear(grad)"}
    # the default f1 = "grad": the Grad uniform-shear state at the scene's state, beside the DEM
    from granmc.flow.uniform_shear import grad_uniform_shear
    g = grad_uniform_shear(0.3, 0.9)
    assert d["closures"]["uniform-shear(grad)"]["T"]["predicted"] == g.T
    assert d["closures"]["uniform-shear(grad)"]["T"]["dem"] == d["T"]
    for block in d["closures"].values():
        s = block["S_over_N"]
        assert s["dem"] == d["S_over_N"] and s["predicted"] > 0
    # J&S at alpha = 1, e = 0.9: T = 3/(30 * 0.1) = 1 (gamma_dot = 1)
    assert abs(d["closures"]["closed(alpha=1)"]["T"]["predicted"] - 1.0) < 1e-9
    assert {w["code"] for w in d["warnings"]} <= {"few-samples", "soft-contact", "not-steady"}
    # the scene's 4 replicas: between-replica SEs, Student t with 3 dof, no se-lower-bound
    assert d["scene"]["replicas"] == 4 and d["replicas"] == 4 and d["se_dof"] == 3
    assert len(d["replica_means"]["T"]) == 4 and d["within_run_stderr"]["T"] > 0
    assert d["closures"]["lun"]["T"]["z_dof"] == 3


@pytest.mark.slow
def test_text_table(capsys):
    with reusing_lammps_runs():      # the scene's LAMMPS runs are json_run's
        rc, out, _ = run_cli(capsys, "run", str(SCENE))
    assert rc == 0
    assert out.startswith("T ") and "S/N" in out and "lun-collisional" in out
    assert "scene     kind dem-shear" in out


def test_g0_and_alpha_reach_the_predictions(tmp_path, monkeypatch, capsys):
    """The scene's g0 and alpha are the closures' (without running LAMMPS)."""
    from granmc.dem import closure_set
    from granmc.scenes import load_resolved
    from granmc.dem.shear.problem import make_case
    p = tmp_path / "s.toml"
    p.write_text('kind = "dem-shear"\nnu = 0.5\ne = 0.8\nalpha = 0.5\ng0 = "lun-savage"\n')
    sc = load_resolved(p)
    assert sc["nu_max"] == 0.64
    case = make_case(sc)
    assert (case.g0, case.nu_max, case.alpha) == ("lun-savage", 0.64, 0.5)
    cs = closure_set(case.e, case.alpha, case.g0, case.nu_max)
    assert "closed(alpha=0.5)" in cs and cs["lun"].g0.name == "lun-savage"


@pytest.mark.parametrize("text, key", [
    ('nu = 0.3\ne = 0.9\nstiffness = 1e4\nmax_overlap = 0.01', "max_overlap"),
    ('nu = 0.3\ne = 1.0', "e"),
    ('nu = 0.3\ne = 0.9\ng0 = "torquato"\nnu_max = 0.6', "nu_max"),
    ('nu = 0.3\ne = 0.9\nstrain = 0.2', "strain"),
    ('e = 0.9', "nu"),
    ('nu = 0.3\ne = 0.9\nreplicas = 0', "replicas"),
])
def test_bad_scene_one_line_exit_2(tmp_path, capsys, text, key):
    p = tmp_path / "bad.toml"
    p.write_text('kind = "dem-shear"\n' + text + "\n")
    rc, _, err = run_cli(capsys, "run", str(p))
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and key in lines[0], lines


@pytest.mark.slow
def test_without_the_dem_extra_every_dem_command_says_how_to_install(tmp_path):
    """With ``import lammps`` failing for real (a stand-in package that raises
    ModuleNotFoundError, as a missing extra does): running either DEM scene and
    sweeping either kind gives the one-line install hint with exit 2, and a sweep
    makes no file (the shear cell's engine imported lammps itself: exit 70)."""
    import os
    import subprocess
    import sys
    fake = tmp_path / "fake" / "lammps"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('raise ModuleNotFoundError("No module named \'lammps\'", '
                                      'name="lammps")\n')
    cell = ROOT / "scenes" / "dem_couette.toml"
    code = ("import sys\nfrom granmc.cli import main\n"
            f"for argv in [['run', {str(SCENE)!r}], ['run', {str(cell)!r}],\n"
            f"             ['sweep', {str(SCENE)!r}, '--nu', '0.2,0.3', '--out', 'a.csv'],\n"
            f"             ['sweep', {str(cell)!r}, '--e', '0.8,0.9', '--out', 'b.csv']]:\n"
            "    print('rc', main(argv), flush=True)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(fake.parent), str(ROOT)]))
    p = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=300)
    assert p.stdout.split() == ["rc", "2"] * 4, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 4 and all(ln.startswith("granmc: error: ") and 'pip install ".[dem]"' in ln
                                   for ln in lines), lines
    assert not (tmp_path / "a.csv").exists() and not (tmp_path / "b.csv").exists()


def test_without_lammps_one_line_install_hint_exit_2(monkeypatch, capsys):
    import granmc.dem.shear.engine as eng

    def missing(**kw):
        raise DemUnavailable(INSTALL_HINT)
    monkeypatch.setattr(eng, "run_lammps_shear", missing)
    rc, out, err = run_cli(capsys, "run", str(SCENE))
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and 'pip install ".[dem]"' in lines[0], lines
    assert out == ""
