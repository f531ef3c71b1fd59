"""granmc plot: a PNG from a sweep file, read back; the missing-matplotlib message."""
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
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


@pytest.mark.slow
def test_plot_writes_png(state_csv, tmp_path, capsys):
    fig = tmp_path / "f.png"
    assert main(["plot", str(state_csv), "--x", "nu", "--y", "P_xz", "--y", "gamma", "--hue", "e",
                 "--out", str(fig)]) == 0
    assert capsys.readouterr().out.strip() == str(fig)
    img = mpl_image.imread(str(fig))
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 300
    assert img.std() > 0.01                           # not a blank canvas


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_plot_where_fixes_a_parameter(state_csv, tmp_path):
    assert main(["plot", str(state_csv), "--x", "nu", "--y", "P_xz", "--where", "e=0.9",
                 "--out", str(tmp_path / "w.png")]) == 0


@pytest.mark.slow
def test_missing_matplotlib_one_line_install_hint(state_csv, tmp_path):
    code = ("import sys; sys.modules['matplotlib'] = None; from granmc.cli import main; "
            f"sys.exit(main(['plot', {str(state_csv)!r}, '--x', 'nu', '--y', 'P_xz', '--hue', 'e']))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and 'pip install ".[plot]"' in r.stderr


@pytest.mark.slow
def test_plot_parquet(tmp_path):
    out = tmp_path / "s.parquet"
    assert main(["sweep", "--e", "0.5,0.7,0.9", "--shear", "0.1", "--samples", "20000", "--out", str(out),
                 "--workers", "1", "--quiet"]) == 0
    fig = tmp_path / "p.png"
    assert main(["plot", str(out), "--x", "e", "--y", "gamma", "--out", str(fig)]) == 0
    assert mpl_image.imread(str(fig)).shape[0] > 100


# ---------------------------------------------------------------- readable figures
def _keep_figure(monkeypatch):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    saved = {}
    monkeypatch.setattr(plt, "close", lambda fig: saved.setdefault("fig", fig))
    return saved


@pytest.mark.slow
def test_sweep_title_names_fixed_inputs_and_z_panel(state_csv, tmp_path, monkeypatch):
    from granmc.sweeps import plotting
    saved = _keep_figure(monkeypatch)
    plotting.plot_sweep(str(state_csv), "nu", ["P_xz", "gamma"], where=["e=0.9"], out=str(tmp_path / "t.png"))
    fig = saved["fig"]
    title = fig._suptitle.get_text()
    for s in ("α = 1", "T = 1", "∂u_x/∂z = 0.1", "e = 0.9", "20,000 samples per point", "m = σ = 1"):
        assert s in title, (s, title)
    main_p, z_p, main_g, z_g = fig.axes                   # a z panel under each estimate
    assert "SE" in z_p.get_ylabel() and "SE" in z_g.get_ylabel()
    assert "max |z|" in z_p.texts[0].get_text()
    # error bars above the markers, with caps (the errorbar containers)
    bars = [c for c in main_p.containers if type(c).__name__ == "ErrorbarContainer"]
    assert bars and all(c.has_yerr and len(c[1]) == 2 for c in bars)      # caps on both ends
    # the z values drawn are (MC - closed)/SE of the file's rows
    from granmc.sweeps.store import read_rows
    rows = [r for r in read_rows(str(state_csv))[1] if r["e"] == "0.9"]
    want = sorted((float(r["nu"]), (float(r["P_xz"]) - float(r["P_xz_closed"])) / float(r["P_xz_stderr"]))
                  for r in rows)
    line = z_p.lines[0]
    got = sorted(zip(line.get_xdata(), line.get_ydata()))
    assert np.allclose(got, want, rtol=1e-12)


def test_z_scores():
    from granmc.sweeps.plotting import z_scores
    z = z_scores([1.0, 2.0, 3.0, 4.0], [0.5, 2.0, 3.0, math.nan], [0.25, 0.0, math.nan, 1.0])
    assert z[0] == 2.0 and all(math.isnan(t) for t in z[1:])


@pytest.mark.slow
def test_couette_plot_counts_points_without_solution(tmp_path, capsys, monkeypatch):
    out = tmp_path / "c.csv"
    assert main(["sweep", "--base", "couette", "--e", "0.7:1:4", "--alpha", "0,1", "--L", "20",
                 "--U", "5", "--Q", "0", "--N", "1", "--out", str(out), "--quiet", "--workers", "1"]) == 0
    capsys.readouterr()
    assert main(["plot", str(out), "--x", "e", "--y", "S_over_N", "--hue", "alpha",
                 "--out", str(tmp_path / "c.png")]) == 0
    err = capsys.readouterr().err
    assert "no solution at 2 of 8 points: e = 1 (α = 0), e = 1 (α = 1)" in err
    from granmc.sweeps import plotting
    saved = _keep_figure(monkeypatch)
    plotting.plot_sweep(str(out), "e", ["S_over_N"], hue="alpha", out=str(tmp_path / "d.png"))
    (ax,) = saved["fig"].axes                              # no closed form: no z panel
    assert "no solution at 2 of 8" in saved["fig"]._suptitle.get_text()
    assert any("no solution (2)" in t.get_text() for t in ax.get_legend().get_texts())
    joined = [ln for ln in ax.lines if ln.get_linestyle() == "-" and len(ln.get_xdata()) == 3]
    assert len(joined) == 2                                # the solutions joined, one line per alpha
    # every row without a solution: a message of its own, not "no row matched"
    assert main(["plot", str(out), "--x", "alpha", "--y", "S_over_N", "--where", "e=1",
                 "--out", str(tmp_path / "e.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "every one of the 2 rows matching --where has an error" in err and "\n" not in err


def test_where_says_what_it_matched(state_csv, tmp_path, capsys):
    assert main(["plot", str(state_csv), "--x", "nu", "--y", "P_xz", "--where", "e=0.9",
                 "--out", str(tmp_path / "w.png")]) == 0
    assert "--where e=0.9: 3 of 6 rows" in capsys.readouterr().err
    assert main(["plot", str(state_csv), "--x", "e", "--y", "P_xz", "--where", "nu=0.25",
                 "--out", str(tmp_path / "w.png")]) == 0
    assert "--where nu=0.25: 2 of 6 rows" in capsys.readouterr().err
    assert main(["plot", str(state_csv), "--x", "e", "--y", "P_xz", "--where", "nu=0.15",
                 "--out", str(tmp_path / "w.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "no row of" in err and "has nu = 0.15 (values present: 0.1, 0.25, 0.4)" in err and "\n" not in err


def test_where_matches_a_rounded_grid_value(tmp_path, capsys):
    """0.05:0.25:5 used to store 0.15000000000000002: --where nu=0.15 matched nothing."""
    out = tmp_path / "r.csv"
    assert main(["sweep", "--nu", "0.05:0.25:5", "--e", "0.8", "--shear", "0.1", "--samples", "5000",
                 "--out", str(out), "--workers", "1", "--quiet"]) == 0
    from granmc.sweeps.store import read_rows
    assert [r["nu"] for r in read_rows(str(out))[1]] == ["0.05", "0.1", "0.15", "0.2", "0.25"]
    capsys.readouterr()
    assert main(["plot", str(out), "--x", "nu", "--y", "gamma", "--where", "nu=0.15",
                 "--out", str(tmp_path / "r.png")]) == 0
    assert "--where nu=0.15: 1 of 5 rows" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--out"])
def test_plot_missing_folder_is_input_error_exit_2(state_csv, tmp_path, capsys, flag):
    bad = tmp_path / "nodir" / "x.png"
    assert main(["plot", str(state_csv), "--x", "nu", "--y", "P_xz", "--hue", "e", flag, str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"--out {bad}: directory {bad.parent} does not exist") and "\n" not in err


def test_output_path_checked_before_any_work(tmp_path, monkeypatch):
    """plot_sweep and plot_profiles refuse a missing folder before they read
    or import anything (a missing sweep file is not even opened)."""
    import sys as _sys
    from granmc.errors import InputError
    from granmc.flow.plotting import plot_profiles
    from granmc.sweeps.plotting import plot_sweep
    monkeypatch.setitem(_sys.modules, "matplotlib", None)
    with pytest.raises(InputError, match="directory .* does not exist"):
        plot_sweep(str(tmp_path / "no.csv"), "nu", ["P_xz"], out=str(tmp_path / "nodir" / "x.png"))
    with pytest.raises(InputError, match=r"^--plot .*: directory .* does not exist"):
        plot_profiles(None, str(tmp_path / "nodir" / "s.png"))
    with pytest.raises(InputError, match="is a directory"):
        plot_profiles(None, str(tmp_path))


def test_shear_plot_missing_folder_exit_2(tmp_path, capsys):
    bad = tmp_path / "nodir" / "s.png"
    assert main(["couette", "--e", "0.9", "--L", "10", "--U", "1", "--Q", "0.001", "--N", "0.05",
                 "--points", "41", "--plot", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "does not exist" in err and "\n" not in err


def _profile_fig(res, tmp_path, monkeypatch):
    from granmc.flow.plotting import plot_profiles
    saved = _keep_figure(monkeypatch)
    plot_profiles(res, str(tmp_path / "p.png"))
    return saved["fig"]


def test_profile_labels_units_title_and_packing(tmp_path, monkeypatch):
    from granmc.flow.closures import ClosedFormClosure
    from granmc.flow.couette_plates import solve_couette
    res = solve_couette(ClosedFormClosure(0.9, 1.0), L=20, U=1, Q=0.002, N=1, points=81)
    fig = _profile_fig(res, tmp_path, monkeypatch)
    u, T, nu = fig.axes
    assert r"[$\sigma$]" in u.get_ylabel() and r"$\sigma\,\tau^{-1}$" in u.get_xlabel()
    assert r"$\sigma^2\tau^{-2}$" in T.get_xlabel() and "solid fraction" in nu.get_xlabel()
    title = fig._suptitle.get_text()
    assert "λ (61) = " in title and "lambda=" not in title
    for s in ("closure 'closed'", "e = 0.9", "α = 1", "L = 20", "U = 1", "Q = 0.002", "N = 1", "m = σ = 1"):
        assert s in title, s
    assert res.nu.max() > 0.64                              # this case passes random close packing
    assert any(ln.get_xdata()[0] == 0.64 for ln in nu.lines)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert any("random close packing" in t for t in legend)
    assert any("denser than random close packing" in t for t in legend)


@pytest.mark.slow
def test_profile_gravity_marks_g0_nu_max(tmp_path, monkeypatch):
    from granmc.flow.closures import ClosedFormClosure
    from granmc.flow.couette_plates import solve_couette, solve_couette_gravity
    g = solve_couette_gravity(ClosedFormClosure(0.9, 1.0), L=20, U=3, N=1, G=0.001, Q_bottom=0.001,
                              Q_top=0.002, density="full", points=81)
    assert 0.64 < g.nu.max() < 0.7405                       # dense, not impossible
    fig = _profile_fig(g, tmp_path, monkeypatch)
    title = fig._suptitle.get_text()
    assert "gravity" in title and "G = 0.001 (full density)" in title and "ρ̄ = " in title
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    # Carnahan-Starling's g0 is finite up to 1: the limit marked is the densest packing
    assert any("densest packing of spheres ν = 0.7405" in t for t in legend), legend
    assert not any("carnahan-starling diverges" in t for t in legend)
    assert any("random close packing ν = 0.64" in t for t in legend)
    # a dilute profile far from both limits marks neither
    dil = solve_couette(ClosedFormClosure(0.9, 1.0), L=10, U=1, Q=0.001, N=0.05, points=41)
    assert dil.nu.max() < 0.49
    fig = _profile_fig(dil, tmp_path, monkeypatch)
    assert not any("packing" in t.get_text() for t in fig.legends[0].get_texts())


@pytest.mark.slow
@pytest.mark.parametrize("nu_max, want", [(0.64, "random close packing ν = 0.64 = ν_max of g0 lun-savage"),
                                          (0.63, "g0 lun-savage diverges: ν_max = 0.63")])
def test_profile_marks_lun_savage_nu_max(tmp_path, monkeypatch, nu_max, want):
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_plates import solve_couette_gravity
    lun = make_closure("lun", 0.9, g0="lun-savage", nu_max=nu_max)
    g = solve_couette_gravity(lun, L=20, U=1, N=1, G=0.002, Q_bottom=0.001, Q_top=0.002,
                              density="full", points=81)
    fig = _profile_fig(g, tmp_path, monkeypatch)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert want in legend, legend
    assert "closure 'lun' (Lun et al. (1984))" in fig._suptitle.get_text()


def test_profile_draws_propagated_se_band(tmp_path, monkeypatch):
    from granmc.flow.closures import ClosedFormClosure
    from granmc.flow.couette_plates import solve_couette
    res = solve_couette(ClosedFormClosure(0.9, 1.0), L=10, U=1, Q=0.001, N=0.05, points=41)
    res.stderr = {"S_over_N": 0.001, "T": 0.05 * res.T, "u": 0.01 + 0 * res.u, "nu": 0.01 + 0 * res.nu}
    fig = _profile_fig(res, tmp_path, monkeypatch)
    assert all(len(a.collections) == 1 for a in fig.axes)           # one band per profile
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "± 1 SE (MC closure)" in legend and "S/N = " in fig._suptitle.get_text()
    assert " ± 0.001" in fig._suptitle.get_text()


def test_sweep_plot_draws_the_closed_form_as_a_curve(tmp_path):
    """granmc plot: the closed form of a state sweep is evaluated on a fine grid between
    the sweep's points (not drawn as straight segments between them), and the curve goes
    through the closed forms the file stores."""
    pytest.importorskip("matplotlib", reason="granmc plot needs the plot extra (the test extra has it)")
    from granmc.cli import main
    from granmc.sweeps.plotting import _closed_on_fine_grid
    from granmc.sweeps.store import read_rows
    out = tmp_path / "s.csv"
    assert main(["sweep", "--nu", "0.1:0.5:3", "--e", "0.8", "--shear", "0.3", "--samples", "2e3",
                 "--out", str(out), "--quiet", "--workers", "1"]) == 0
    definition, rows = read_rows(str(out))
    fine = _closed_on_fine_grid(definition, rows, "nu", "P_xz")
    assert fine is not None
    grid, vals = fine
    assert len(grid) == 161 and grid[0] == 0.1 and grid[-1] == pytest.approx(0.5)
    for r in rows:          # the grid's ends and the midpoint 0.3 are sweep points
        i = int(np.argmin(np.abs(np.asarray(grid) - float(r["nu"]))))
        assert vals[i] == pytest.approx(float(r["P_xz_closed"]), rel=1e-12)
    # and it is a curve: P_xz ~ nu^2 g0 is far from linear between 0.1 and 0.3
    mid = vals[40]          # nu = 0.2
    assert abs(mid - 0.5 * (vals[0] + vals[80])) > 0.01 * abs(vals[80])
    assert plt_out(tmp_path, out)


def plt_out(tmp_path, csv_path):
    from granmc.cli import main
    png = tmp_path / "s.png"
    return main(["plot", str(csv_path), "--x", "nu", "--y", "P_xz", "--out", str(png)]) == 0 and png.exists()


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(p.name for p in (Path(__file__).resolve().parents[1] / "examples").glob("plot_*.py")))
def test_gallery_example_run_as_a_script_saves_its_figure(script, tmp_path):
    """``python examples/plot_x.py`` on a machine without a display writes x.png and says
    so (with a display, it opens the figure): a user running an example gets a figure."""
    import subprocess
    import sys
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(root))
    p = subprocess.run([sys.executable, str(root / "examples" / script)], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    png = script[len("plot_"):-len(".py")] + ".png"
    assert (tmp_path / png).stat().st_size > 10_000 and f"wrote {png}" in p.stdout


def test_a_corrupt_row_a_row_in_writing_and_text_columns(state_csv, tmp_path, capsys):
    """A complete line that is not a row is refused, as resuming the sweep refuses
    it (it was dropped in silence); the piece after the last newline, a row being
    written, is left out; a text column is refused rather than drawn empty; a file
    that is not a sweep is named as the input, not as an --out to change."""
    text = state_csv.read_text()
    fig = str(tmp_path / "f.png")
    bad = tmp_path / "bad.csv"
    bad.write_text(text + "99,0.4,abc\n")
    assert main(["plot", str(bad), "--x", "nu", "--y", "P_xz", "--hue", "e", "--out", fig]) == 2
    err = capsys.readouterr().err
    assert f"line {text.count(chr(10)) + 1} is corrupt" in err and err.count("\n") == 1
    writing = tmp_path / "writing.csv"
    writing.write_text(text + "99,0.4")
    assert main(["plot", str(writing), "--x", "nu", "--y", "P_xz", "--hue", "e", "--out", fig]) == 0
    capsys.readouterr()
    for col, why in (("method", "e.g. '"), ("error", "every value empty")):
        assert main(["plot", str(state_csv), "--x", "nu", "--y", col, "--hue", "e", "--out", fig]) == 2
        err = capsys.readouterr().err
        assert f"column {col!r}" in err and "not numeric" in err and why in err and err.count("\n") == 1
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    assert main(["plot", str(other), "--x", "a", "--y", "b", "--out", fig]) == 2
    err = capsys.readouterr().err
    assert "is not a granmc sweep file" in err and "--out" not in err
