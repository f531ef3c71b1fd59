"""granmc plot: a PNG from a sweep file, read back; the missing-matplotlib message."""
import os
import subprocess
import sys

import pytest

from granmc.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
import matplotlib.image as mpl_image


@pytest.fixture(scope="module")
def state_csv(tmp_path_factory):
    out = tmp_path_factory.mktemp("plot") / "s.csv"
    assert main(["sweep", "--nu", "0.1:0.4:3", "--e", "0.7,0.9", "--shear", "0.1", "--samples", "20000",
                 "--out", str(out), "--workers", "1", "--quiet"]) == 0
    return out


def test_plot_writes_png(state_csv, tmp_path, capsys):
    fig = tmp_path / "f.png"
    assert main(["plot", str(state_csv), "--x", "nu", "--y", "P_xz", "--y", "gamma", "--hue", "e",
                 "--out", str(fig)]) == 0
    assert capsys.readouterr().out.strip() == str(fig)
    img = mpl_image.imread(str(fig))
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    assert img.std() > 0.01                           # not a blank canvas


def test_plot_axes_labels_and_lines(state_csv, tmp_path, monkeypatch):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from granmc.sweeps import plotting
    saved = {}
    monkeypatch.setattr(plt, "close", lambda fig: saved.setdefault("fig", fig))
    plotting.plot_sweep(str(state_csv), "nu", ["P_xz"], hue="e", out=str(tmp_path / "g.png"))
    ax, zax = saved["fig"].axes                       # the estimates, their z-scores under them
    assert r"$\nu$" in zax.get_xlabel() and "SE" in zax.get_ylabel()
    assert "$P_{xz}$" in ax.get_ylabel() and r"\sigma" in ax.get_ylabel()
    assert len(ax.lines) >= 2                         # a closed-form line per hue value
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("0.7" in t for t in labels) and any("closed form" in t for t in labels)


def test_plot_couette_s_over_n(tmp_path):
    out = tmp_path / "c.csv"
    assert main(["sweep", "--base", "couette", "--e", "0.7:0.95:4", "--alpha", "0,1", "--L", "20",
                 "--U", "5", "--Q", "0", "--N", "1", "--out", str(out), "--quiet", "--workers", "1"]) == 0
    fig = tmp_path / "c.png"
    assert main(["plot", str(out), "--x", "e", "--y", "S_over_N", "--hue", "alpha", "--out", str(fig)]) == 0
    assert mpl_image.imread(str(fig)).shape[0] > 100


@pytest.mark.parametrize("args, msg", [
    (["--x", "nu", "--y", "nope"], "not a column"),
    (["--x", "nu", "--y", "P_xz"], "also varies e"),
    (["--x", "nu", "--y", "P_xz", "--where", "e"], "NAME=VALUE"),
])
def test_plot_bad_input(state_csv, tmp_path, capsys, args, msg):
    assert main(["plot", str(state_csv), *args, "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and "\n" not in err


def test_plot_where_fixes_a_parameter(state_csv, tmp_path):
    assert main(["plot", str(state_csv), "--x", "nu", "--y", "P_xz", "--where", "e=0.9",
                 "--out", str(tmp_path / "w.png")]) == 0


def test_missing_matplotlib_one_line_install_hint(state_csv, tmp_path):
    code = ("import sys; sys.modules['matplotlib'] = None; from granmc.cli import main; "
            f"sys.exit(main(['plot', {str(state_csv)!r}, '--x', 'nu', '--y', 'P_xz', '--hue', 'e']))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and 'pip install ".[plot]"' in r.stderr


def test_plot_parquet(tmp_path):
    out = tmp_path / "s.parquet"
    assert main(["sweep", "--e", "0.5,0.7,0.9", "--shear", "0.1", "--samples", "20000", "--out", str(out),
                 "--workers", "1", "--quiet"]) == 0
    fig = tmp_path / "p.png"
    assert main(["plot", str(out), "--x", "e", "--y", "gamma", "--out", str(fig)]) == 0
    assert mpl_image.imread(str(fig)).shape[0] > 100
