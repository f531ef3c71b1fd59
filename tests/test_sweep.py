"""granmc sweep: grid, seeds, durable resumable store, engines (serial, process
pool, Dask LocalCluster), runners, and the CLI.  Small samples throughout."""
import errno
import json
import os
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from granmc.cli import main
from granmc.results import OUTPUT_NAMES
from granmc.sweeps import runners
from granmc.sweeps.engine import compute_row, run_sweep
from granmc.sweeps.grid import Sweep, parse_spec, point_seed, product
from granmc.sweeps.store import CsvStore, SweepMismatchError, read_rows

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = ["--alpha", "1", "--shear", "0.1", "--samples", "20000"]


def sweep_cli(*args):
    """granmc sweep in this process: (exit status, stderr lines)."""
    return main(["sweep", *args])


def rows_of(path):
    return read_rows(str(path))[1]


def no_seconds(rows):
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def state_sweep(**kw):
    argv = ["--nu", "0.1:0.4:4", "--e", "0.7,0.9", *BASE, "--out", "x.csv"]
    from granmc.cli.sweep import build_sweep
    return build_sweep(argv)[0]


# ---------------------------------------------------------------- grid
def test_spec_forms():
    assert parse_spec("nu", "0.1:0.3:3") == [0.1, 0.2, 0.3]
    assert parse_spec("nu", "0.1:0.3:3")[1] == np.linspace(0.1, 0.3, 3)[1]
    assert parse_spec("T", "log:1:100:3") == [1.0, 10.0, 100.0]
    assert parse_spec("e", "0.5,0.9") == [0.5, 0.9]
    assert parse_spec("e", "0.5") == [0.5]
    assert parse_spec("points", "11:31:3", int) == [11, 21, 31]
    assert parse_spec("sampler", "tilted,rqmc", str, ("tilted", "rqmc")) == ["tilted", "rqmc"]
    assert parse_spec("U", "-1:1:3") == [-1.0, 0.0, 1.0]


@pytest.mark.parametrize("spec", ["", "a:b:3", "0:1", "0:1:0", "0:1:2.5", "log:0:1:3", "0.1,0.1",
                                  "0:1:1", "nan", "1,inf"])
def test_bad_specs(spec):
    with pytest.raises(ValueError):
        parse_spec("nu", spec)


def test_bad_int_and_choice():
    with pytest.raises(ValueError):
        parse_spec("points", "10:20:4", int)
    with pytest.raises(ValueError):
        parse_spec("sampler", "tilted,nope", str, ("tilted",))


def test_product_order_last_fastest_and_seeds():
    axes = [("a", [1, 2]), ("b", [10, 20, 30])]
    pts = list(product(axes))
    assert [p for _, p in pts][:4] == [{"a": 1, "b": 10}, {"a": 1, "b": 20}, {"a": 1, "b": 30},
                                       {"a": 2, "b": 10}]
    assert [i for i, _ in pts] == list(range(6))
    sw = Sweep("state", {}, axes, seed=7)
    assert [p.swept for p in sw.points()] == [p for _, p in pts]
    child = np.random.SeedSequence(7).spawn(6)[4]
    assert point_seed(7, 4) == int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))
    assert sw.point(4).seed == point_seed(7, 4) and sw.point(4).swept == {"a": 2, "b": 20}
    assert len({point_seed(7, i) for i in range(1000)}) == 1000
    assert point_seed(8, 4) != point_seed(7, 4)


def test_digest_changes_with_definition():
    a = Sweep("state", {"x": 1.0}, [("e", [0.5, 0.9])], 0)
    assert a.digest == Sweep("state", {"x": 1.0}, [("e", [0.5, 0.9])], 0).digest
    for b in (Sweep("state", {"x": 2.0}, [("e", [0.5, 0.9])], 0),
              Sweep("state", {"x": 1.0}, [("e", [0.5, 0.8])], 0),
              Sweep("state", {"x": 1.0}, [("e", [0.5, 0.9])], 1),
              Sweep("couette", {"x": 1.0}, [("e", [0.5, 0.9])], 0)):
        assert b.digest != a.digest


# ---------------------------------------------------------------- reproducibility
def test_row_reproduced_bit_for_bit_by_granmc_estimate(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert sweep_cli("--nu", "0.2,0.35", "--grad-u.xz", "0.05:0.15:2", "--grad-T.z", "0.02",
                     "--e", "0.8", "--samples", "20000", "--seed", "5", "--out", str(out),
                     "--workers", "1", "--quiet") == 0
    rows = rows_of(out)
    assert [r["point"] for r in rows] == ["0", "1", "2", "3"]
    for r in (rows[1], rows[2]):
        assert int(r["seed"]) == point_seed(5, int(r["point"]))
        capsys.readouterr()
        gu = f"0,0,{r['grad_u.xz']};0,0,0;0,0,0"
        assert main(["estimate", "--nu", r["nu"], "--grad-u", gu, "--grad-T", "0,0,0.02", "--e", "0.8",
                     "--samples", "20000", "--seed", r["seed"], "--json"]) == 0
        d = json.loads(capsys.readouterr().out)
        P, q = np.array(d["P"]), np.array(d["q"])
        Ps, qs = np.array(d["P_stderr"]), np.array(d["q_stderr"])
        cP, cq = np.array(d["closed_form"]["P"]), np.array(d["closed_form"]["q"])
        ij = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
        for name in OUTPUT_NAMES:
            if name.startswith("P_"):
                v, s, c = P[ij[name[2:]]], Ps[ij[name[2:]]], cP[ij[name[2:]]]
            elif name.startswith("q_"):
                k = "xyz".index(name[2])
                v, s, c = q[k], qs[k], cq[k]
            else:
                v, s, c = d["gamma"], d["gamma_stderr"], d["closed_form"]["gamma"]
            assert float(r[name]) == v and float(r[name + "_stderr"]) == s
            assert float(r[name + "_closed"]) == c
        assert int(r["samples"]) == d["samples"] and r["method"] == d["sampler"]
    assert rows[0]["q_z"] != "0.0"         # the grad_T.z entry reached the state


@pytest.mark.slow
def test_workers_1_2_and_local_cluster_identical(tmp_path):
    import distributed
    sw = state_sweep()
    run_sweep(sw, str(tmp_path / "w1.csv"), workers=1, quiet=True)
    run_sweep(sw, str(tmp_path / "w2.csv"), workers=2, quiet=True)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", host="127.0.0.1", dashboard_address=None) as cl:
        run_sweep(sw, str(tmp_path / "dask.csv"), scheduler=cl.scheduler_address, quiet=True)
        # resuming through Dask: drop two rows, rerun, get them back identical
        lines = (tmp_path / "dask.csv").read_text().splitlines(keepends=True)
        (tmp_path / "dask2.csv").write_text("".join(lines[:-2]))
        rep = run_sweep(sw, str(tmp_path / "dask2.csv"), scheduler=cl.scheduler_address, quiet=True)
        assert (rep.skipped, rep.computed) == (len(sw) - 2, 2)
    ref = no_seconds(rows_of(tmp_path / "w1.csv"))
    assert len(ref) == len(sw) == 8
    for name in ("w2.csv", "dask.csv", "dask2.csv"):
        assert no_seconds(rows_of(tmp_path / name)) == ref, name
    assert [int(r["seed"]) for r in ref] == [point_seed(0, i) for i in range(8)]


def test_no_recompilation_per_point():
    from numba.core.registry import CPUDispatcher
    import granmc.integrals.samplers as smp
    import granmc.integrals.rng as rng

    def n_signatures():
        return sum(len(f.signatures) for m in (smp, rng) for f in vars(m).values()
                   if isinstance(f, CPUDispatcher))
    sw = Sweep("state", state_sweep().base, [("nu", [0.1, 0.3, 0.5]), ("e", [0.2, 1.0])], 3)
    runner = runners.get("state")
    runner.warmup(sw)
    before = n_signatures()
    assert before > 0
    for p in sw.points():
        compute_row(runner, sw, p)
    assert n_signatures() == before


# ---------------------------------------------------------------- resume and durability
def test_resume_skips_done_points_and_rows_match(tmp_path):
    sw = state_sweep()
    full = tmp_path / "full.csv"
    run_sweep(sw, str(full), workers=1, quiet=True)
    part = tmp_path / "part.csv"
    lines = full.read_text().splitlines(keepends=True)
    # header + 3 rows, then a row cut mid-line (as kill -9 during a write leaves it)
    part.write_text("".join(lines[:5]) + lines[5][:17])
    seen = []
    rep = run_sweep(sw, str(part), workers=1, quiet=True, progress=seen.append)
    assert (rep.skipped, rep.computed) == (3, 5)
    assert sorted(int(r["point"]) for r in seen) == [3, 4, 5, 6, 7]
    assert no_seconds(rows_of(part)) == no_seconds(rows_of(full))
    rep = run_sweep(sw, str(part), workers=1, quiet=True)
    assert (rep.skipped, rep.computed) == (8, 0)
    assert part.read_text().count("\n") == 10


def test_changed_definition_refused(tmp_path, capsys):
    out = str(tmp_path / "s.csv")
    args = ["--e", "0.7,0.9", *BASE, "--out", out, "--workers", "1", "--quiet"]
    assert sweep_cli(*args) == 0
    before = open(out).read()
    capsys.readouterr()
    assert sweep_cli("--e", "0.7,0.8", *args[2:]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "different sweep" in err
    assert sweep_cli(*args[:-4], "--seed", "1", *args[-4:]) == 2          # another seed
    assert open(out).read() == before
    other = tmp_path / "other.csv"
    other.write_text("a,b\n1,2\n")
    assert sweep_cli("--e", "0.7,0.9", *BASE, "--out", str(other), "--quiet") == 2
    assert "not a granmc sweep file" in capsys.readouterr().err
    with pytest.raises(SweepMismatchError):
        run_sweep(Sweep("state", {**state_sweep().base, "nu": 0.2}, [("e", [0.7, 0.9])], 0), out,
                  quiet=True)


def test_corrupt_or_duplicated_rows_refused(tmp_path):
    sw = state_sweep()
    out = tmp_path / "s.csv"
    run_sweep(sw, str(out), workers=1, quiet=True)
    lines = out.read_text().splitlines(keepends=True)
    (tmp_path / "dup.csv").write_text("".join(lines + [lines[3]]))
    with pytest.raises(SweepMismatchError, match="twice"):
        run_sweep(sw, str(tmp_path / "dup.csv"), workers=1, quiet=True)
    (tmp_path / "short.csv").write_text("".join(lines[:3] + ["4,0.2\n"]))
    with pytest.raises(SweepMismatchError, match="corrupt"):
        run_sweep(sw, str(tmp_path / "short.csv"), workers=1, quiet=True)
    # two rows run together (a lost newline): more fields than the header's
    ncols = len(lines[1].split(","))
    (tmp_path / "long.csv").write_text("".join(lines[:3] + [lines[3].rstrip("\n") + ",0.2\n"]))
    with pytest.raises(SweepMismatchError, match=f"{ncols + 1} fields, expected {ncols}"):
        run_sweep(sw, str(tmp_path / "long.csv"), workers=1, quiet=True)


def test_full_disk_leaves_no_corrupt_row(tmp_path, monkeypatch, capsys):
    out = tmp_path / "s.csv"
    calls = {"n": 0}
    real = os.write

    def failing(fd, data):                     # 4th row: half written, then ENOSPC
        calls["n"] += 1
        if calls["n"] == 4:
            return real(fd, bytes(data[: len(data) // 2]))
        if calls["n"] > 4:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data)
    monkeypatch.setattr(CsvStore, "_write", staticmethod(failing))
    args = ["--nu", "0.1:0.4:4", "--e", "0.7,0.9", *BASE, "--out", str(out), "--workers", "1", "--quiet"]
    assert sweep_cli(*args) == 2
    err = capsys.readouterr().err.strip()
    assert "No space left on device" in err and "resume" in err and "\n" not in err
    text = out.read_text()
    assert text.endswith("\n") and text.count("\n") == 2 + 3       # 3 complete rows, nothing else
    assert [r["point"] for r in rows_of(out)] == ["0", "1", "2"]
    monkeypatch.undo()
    assert sweep_cli(*args) == 0
    rows = rows_of(out)
    assert [int(r["point"]) for r in rows] == list(range(8))
    ref = tmp_path / "ref.csv"
    run_sweep(state_sweep(), str(ref), workers=1, quiet=True)
    assert no_seconds(rows) == no_seconds(rows_of(ref))


def _children(pid):
    kids = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        kids.append(int(d))
            except (OSError, IndexError, ValueError):
                pass
    return kids


@pytest.mark.slow
def test_kill_9_at_random_moments(tmp_path):
    """kill -9 a real `granmc sweep` several times; every point ends up exactly once."""
    out = tmp_path / "k.csv"
    args = [sys.executable, "-m", "granmc", "sweep", "--nu", "0.1:0.5:5", "--e", "0.2:0.9:6",
            "--alpha", "1", "--shear", "0.1", "--samples", "100000", "--out", str(out), "--quiet"]
    rnd = random.Random(2024)
    counts = []
    for k in range(4):
        workers = "2" if k == 1 else "1"
        p = subprocess.Popen(args + ["--workers", workers], cwd=ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE)
        # kill at a random moment: after 1-4 new rows, plus a random fraction of a point
        target = 2 + (counts[-1] if counts else 0) + rnd.randint(1, 4)
        t0 = time.time()
        while time.time() - t0 < 60 and p.poll() is None:
            if out.exists() and out.read_text().count("\n") >= target:
                break
            time.sleep(0.005)
        time.sleep(rnd.uniform(0.0, 0.05))
        kids = _children(p.pid)
        p.send_signal(signal.SIGKILL)
        p.wait()
        deadline = time.time() + 5
        while any(os.path.exists(f"/proc/{c}") and not _zombie(c) for c in kids) and time.time() < deadline:
            time.sleep(0.1)
        assert not [c for c in kids if os.path.exists(f"/proc/{c}") and not _zombie(c)], "orphaned worker"
        counts.append(len(rows_of(out)))
    assert counts == sorted(set(counts)) and counts[-1] < 30, counts   # each run added rows, none finished
    r = subprocess.run(args + ["--workers", "1"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = rows_of(out)
    assert sorted(int(x["point"]) for x in rows) == list(range(30))
    assert out.read_text().count("\n") == 32
    # spot check: a row equals the same point computed afresh
    from granmc.cli.sweep import build_sweep
    sw = build_sweep(args[4:])[0]
    runner = runners.get("state")
    for i in (0, 17, 29):
        fresh = compute_row(runner, sw, sw.point(i))
        assert float(rows[i]["P_xz"]) == fresh["P_xz"] and int(rows[i]["seed"]) == fresh["seed"]


def _zombie(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


# ---------------------------------------------------------------- outputs, formats, CLI
@pytest.mark.slow
def test_parquet_output(tmp_path):
    import pyarrow.parquet as pq
    sw = state_sweep()
    out = tmp_path / "s.parquet"
    run_sweep(sw, str(out), workers=1, quiet=True)
    assert not (tmp_path / "s.parquet.partial.csv").exists()
    t = pq.read_table(out).to_pylist()
    assert [r["point"] for r in t] == list(range(8))
    ref = tmp_path / "s.csv"
    run_sweep(sw, str(ref), workers=1, quiet=True)
    for a, b in zip(t, rows_of(ref)):
        assert a["P_xz"] == float(b["P_xz"]) and a["seed"] == int(b["seed"]) and a["nu"] == float(b["nu"])
        assert a["warnings"] == b["warnings"]
    assert run_sweep(sw, str(out), workers=1, quiet=True).computed == 0
    with pytest.raises(SweepMismatchError):
        run_sweep(Sweep("state", sw.base, [("e", [0.1, 0.2])], 0), str(out), quiet=True)


def test_couette_sweep_rows(tmp_path, capsys):
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_plates import solve_couette
    out = tmp_path / "c.csv"
    assert sweep_cli("--base", "couette", "--e", "0.8,0.9", "--U", "0,5", "--L", "20", "--Q", "0.01",
                     "--N", "1", "--out", str(out), "--workers", "1", "--quiet") == 0
    rows = rows_of(out)
    assert [(r["e"], r["U"]) for r in rows] == [("0.8", "0.0"), ("0.8", "5.0"), ("0.9", "0.0"), ("0.9", "5.0")]
    for r in rows:
        if r["U"] == "0.0":                    # no shear work and Q > 0: no T > 0 solution
            assert r["error"].startswith("no_positive_solution") and r["S_over_N"] == ""
        else:
            res = solve_couette(make_closure("closed", float(r["e"]), 1.0), L=20, U=5, Q=0.01, N=1)
            assert float(r["S_over_N"]) == res.S_over_N and float(r["lambda"]) == res.lam
            assert float(r["profile_T_max"]) == res.T.max() and float(r["profile_nu_min"]) == res.nu.min()
            assert r["S_over_N_stderr"] == "" and r["method"] == "closed" and r["error"] == ""
    assert sweep_cli("--base", "couette", "--e", "0.8", "--U", "1", "--L", "20", "--N", "1",
                     "--out", str(tmp_path / "x.csv"), "--quiet") == 2
    assert "Q is required without gravity" in capsys.readouterr().err


def test_couette_sweep_passes_g0_and_closure_options(tmp_path):
    """--g0, --nu-max, --mfix-alpha reach every point's closure, as in granmc couette
    (they were once recorded in the definition but not used)."""
    from granmc.flow.closures import make_closure
    from granmc.flow.couette_plates import solve_couette
    out = tmp_path / "g.csv"
    assert sweep_cli("--base", "couette", "--e", "0.9", "--U", "1", "--L", "20", "--Q", "0.002",
                     "--N", "1", "--closure", "lun-mfix", "--mfix-alpha", "1.3", "--g0", "lun-savage",
                     "--nu-max", "0.6,0.62", "--out", str(out), "--workers", "1", "--quiet") == 0
    rows = rows_of(out)
    assert [r["nu_max"] for r in rows] == ["0.6", "0.62"]
    for r in rows:
        c = make_closure("lun-mfix", 0.9, g0="lun-savage", nu_max=float(r["nu_max"]), mfix_alpha=1.3)
        res = solve_couette(c, L=20, U=1, Q=0.002, N=1)
        assert float(r["S_over_N"]) == res.S_over_N
        assert float(r["profile_nu_max"]) == res.nu.max() < float(r["nu_max"])
    assert rows[0]["S_over_N"] != rows[1]["S_over_N"]


@pytest.mark.slow
def test_couette_mc_closure_has_stderr(tmp_path):
    out = tmp_path / "m.csv"
    assert sweep_cli("--base", "couette", "--closure", "mc", "--mc-rtol", "0.05", "--e", "0.8,0.9",
                     "--U", "5", "--L", "20", "--Q", "0", "--N", "1", "--out", str(out),
                     "--workers", "1", "--quiet") == 0
    for r in rows_of(out):
        assert float(r["S_over_N_stderr"]) > 0 and float(r["lambda_stderr"]) > 0
        assert int(r["samples"]) > 0 and r["method"] == "mc"


@pytest.mark.parametrize("args, msg", [
    (["--nu", "0.1:1.2:3"], "nu must be in"),
    (["--time-budget", "1"], "not reproducible"),
    (["--shear", "0.1", "--grad-u.xz", "0.1,0.2"], "either shear or grad_u.ij"),
    (["--L", "3"], "not a parameter of a state sweep"),
    (["--grad-u.xq", "1"], "not a parameter"),
    (["--nuu", "0.1"], "(did you mean --nu? see granmc sweep --base state --help)"),
    (["--nu", "0.1"], "--out"),
    (["--nu"], "needs a value"),
    (["--base", "dem"], "no sweep runner"),
    (["nosuch.toml"], "scene"),
    (["--e", "0.5", "--out", "/nonexistent/dir/x.csv"], "does not exist"),
    (["--e", "0.5", "--workers", "0"], "workers must be"),
])
def test_bad_input_one_line_exit_2(tmp_path, capsys, args, msg):
    out = [] if msg == "--out" or "--out" in args else ["--out", str(tmp_path / "s.csv")]
    assert sweep_cli(*args, *out) == 2
    err = capsys.readouterr().err.strip()
    assert msg in err and "\n" not in err
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.slow
def test_progress_off_when_not_a_tty_and_quiet(tmp_path):
    args = [sys.executable, "-m", "granmc", "sweep", "--e", "0.7,0.9", *BASE, "--workers", "1"]
    r = subprocess.run(args + ["--out", str(tmp_path / "a.csv")], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "2 computed" in r.stderr      # the summary, no bar
    r = subprocess.run(args + ["--out", str(tmp_path / "b.csv"), "--quiet"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == ""


def test_help_lists_parameters(capsys):
    assert sweep_cli("--help") == 0
    out = capsys.readouterr().out
    assert "--samples" in out and "a:b:n" in out and "--grad-u.ij" in out
    assert sweep_cli("--base", "couette", "--help") == 0
    assert "--closure" in capsys.readouterr().out


# ---------------------------------------------------------------- the registry
class _Toy(runners.Runner):
    kind = "toy"

    def outputs(self, sweep):
        return [("y", float)]

    def run(self, point):
        rng = np.random.default_rng(point.seed)
        return dict(y=point.params["a"] * 2 + rng.random(), samples=1, seconds=0.0, method="toy",
                    warnings="")


def test_registering_a_new_kind(tmp_path):
    runners.register("toy", _Toy())
    try:
        with pytest.raises(ValueError):
            runners.register("toy", _Toy())
        sw = Sweep("toy", {}, [("a", [1.0, 2.0, 3.0])], seed=4)
        rep = run_sweep(sw, str(tmp_path / "t.csv"), workers=1, quiet=True)
        assert rep.computed == 3
        rows = rows_of(tmp_path / "t.csv")
        assert [float(r["y"]) for r in rows] == [
            a * 2 + np.random.default_rng(point_seed(4, i)).random() for i, a in enumerate([1, 2, 3])]
    finally:
        runners._RUNNERS.pop("toy", None)


def test_point_specific_input_error_is_an_error_row(tmp_path, capsys):
    # rho_bar G L >= N at the larger G only: that point gets an error row, the sweep goes on
    out = tmp_path / "g.csv"
    assert sweep_cli("--base", "couette", "--e", "0.9", "--L", "20", "--U", "8", "--N", "1",
                     "--gravity", "0.001,0.1", "--Q", "0.001", "--rho-bar", "0.5",
                     "--out", str(out), "--workers", "1") == 0
    a, b = rows_of(out)
    assert a["error"] == "" and float(a["S_over_N"]) > 0
    assert b["error"].startswith("input: N must exceed") and b["S_over_N"] == ""
    assert "1 without a solution" in capsys.readouterr().err
    for bad, msg in ((["--samples", "1"], "samples must be"), (["--rtol", "2"], "rtol must be")):
        assert sweep_cli("--e", "0.7,0.9", *bad, "--out", str(tmp_path / "x.csv")) == 2
        assert msg in capsys.readouterr().err
    assert sweep_cli("--base", "couette", "--e", "0.9,1.1", "--L", "20", "--U", "1", "--N", "1",
                     "--Q", "0", "--out", str(tmp_path / "y.csv")) == 2
    assert "e must be in [0, 1]" in capsys.readouterr().err


@pytest.mark.slow
def test_progress_bar_on_a_terminal(tmp_path):
    import fcntl
    import pty
    import struct
    import termios
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    p = subprocess.Popen([sys.executable, "-m", "granmc", "sweep", "--e", "0.7,0.9", *BASE, "--workers", "1",
                          "--out", str(tmp_path / "t.csv")], cwd=ROOT, stderr=slave,
                         stdout=subprocess.DEVNULL)
    os.close(slave)
    buf = b""
    while True:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        buf += chunk
    assert p.wait(timeout=120) == 0
    os.close(master)
    text = buf.decode("utf-8", "replace")
    assert "2/2" in text and "pt/s" in text and "2 computed" in text
