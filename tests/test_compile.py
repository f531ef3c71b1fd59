"""``granmc compile``: every numba kernel compiled and cached up front."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from granmc.cli import main
from granmc.cli.compile import STEPS

ROOT = Path(__file__).resolve().parents[1]


def test_compile_runs_every_step(capsys):
    assert main(["compile", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith(f"granmc: {len(STEPS)} kernel groups ready in ")
    for name, _, _ in STEPS:
        assert f"{name} " in out
    assert err == ""                       # --quiet: no bar, no notice, no warning


@pytest.mark.slow
def test_after_compile_no_command_compiles(tmp_path):
    """From an empty cache: ``granmc compile``, then the first calls that compiled before
    (an rqmc estimate, an estimate with an rtol, a bumpy-wall solve, a DSMC scene) print no
    'compiling kernels' notice: compile left nothing for them."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    run = lambda *a: subprocess.run([sys.executable, "-m", "granmc", *a], env=env, cwd=tmp_path,
                                    capture_output=True, text=True)
    p = run("compile")
    assert p.returncode == 0, p.stderr
    assert "kernel groups ready" in p.stdout
    scene = tmp_path / "cool.toml"
    scene.write_text('kind = "dsmc-cooling"\nnu = 0.1\ne = 0.9\nparticles = 200\ncollisions = 40\n'
                     'replicas = 2\n')
    for args in (["estimate", "--nu", "0.3", "--e", "0.9", "--shear", "0.1", "--sampler", "rqmc",
                  "--samples", "65536"],
                 ["estimate", "--nu", "0.4", "--e", "0.9", "--rtol", "1e-2"],
                 ["couette", "--e", "0.9", "--L", "20", "--U", "1", "--N", "0.05", "--closure", "lun",
                  "--g0", "lun-savage", "--wall", "bumpy", "--wall-spacing", "1", "--wall-diameter",
                  "1", "--e-wall", "0.86"],
                 ["run", str(scene)]):
        p = run(*args)
        assert p.returncode == 0, (args, p.stderr)
        assert "compiling" not in p.stderr, (args, p.stderr)
