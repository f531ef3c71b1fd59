"""`granmc estimate` end to end: through a real subprocess, and through
``granmc.cli.main`` for the plumbing (every flag as it arrives in the estimator
call and in ``inputs`` of --json, a non-zero q against its closed form, the exit codes)."""
import contextlib
import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    p = subprocess.run([sys.executable, "-m", "granmc", "estimate", *args],
                       capture_output=True, text=True, timeout=300)
    return p.returncode, p.stdout, p.stderr


@pytest.mark.slow
def test_json_keys_and_agreement():
    rc, out, err = run("--nu", "0.35", "--e", "0.7", "--alpha", "1.5", "--T", "2",
                       "--grad-u", "0.02,-0.05,0.3;0.01,0.04,0;-0.1,0.02,-0.03",
                       "--grad-T", "0.05,-0.02,0.1", "--samples", "2e6", "--seed", "11", "--json")
    assert rc == 0, err
    d = json.loads(out)
    for key in ("P", "P_stderr", "q", "q_stderr", "gamma", "gamma_stderr", "closed_form", "z",
                "samples", "seed", "seconds", "inputs"):
        assert key in d
    assert set(d["closed_form"]) >= {"P", "q", "gamma"} and set(d["z"]) >= {"P", "q", "gamma"}
    assert np.shape(d["P"]) == (3, 3) and np.shape(d["q"]) == (3,)
    assert d["samples"] == 2_000_000 and d["seed"] == 11
    assert d["inputs"]["grad_u"][0][2] == 0.3 and d["inputs"]["nu"] == 0.35
    P, SE, CF = (np.array(x) for x in (d["P"], d["P_stderr"], d["closed_form"]["P"]))
    assert np.all(np.abs(P - CF) <= 4 * SE + 1e-14 * np.abs(CF).max())
    q, qse, qcf = (np.array(x) for x in (d["q"], d["q_stderr"], d["closed_form"]["q"]))
    assert np.all(np.abs(q - qcf) <= 4 * qse)
    assert abs(d["gamma"] - d["closed_form"]["gamma"]) <= 4 * d["gamma_stderr"]


@pytest.mark.slow
def test_shear_shorthand_and_table():
    rc, out, err = run("--nu", "0.3", "--e", "0.8", "--alpha", "1", "--shear", "0.2",
                       "--samples", "200000")
    assert rc == 0, err
    assert "P_xz" in out and "closed form" in out and "gamma" in out
    # the same run spelled with --grad-u, in this process (granmc.cli.main, the
    # function the process runs): the same table
    from granmc.cli import main
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(io.StringIO()):
        rc2 = main(["estimate", "--nu", "0.3", "--e", "0.8", "--alpha", "1", "--grad-u",
                    "0,0,0.2;0,0,0;0,0,0", "--samples", "200000"])
    out2 = buf.getvalue()
    assert rc2 == 0
    assert out.splitlines()[:-1] == out2.splitlines()[:-1]  # same numbers; last line has seconds


@pytest.mark.slow
def test_rtol_and_max_samples_reported():
    rc, out, err = run("--shear", "0.2", "--rtol", "1e-6", "--max-samples", "100000", "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["converged"] is False and d["stop_reason"] == "max_samples"
    assert "not reached" in err


@pytest.mark.parametrize("args, fragment", [
    (["--nu", "0"], "nu must be in (0, 0.74048)"),
    (["--nu", "1"], "nu must be in (0, 0.74048)"),
    (["--nu", "-0.2"], "nu must be in (0, 0.74048)"),
    (["--e", "1.5"], "e must be in [0, 1]"),
    (["--e", "-0.1"], "e must be in [0, 1]"),
    (["--T", "0"], "T must be in (0, inf)"),
    (["--T", "-1"], "T must be in (0, inf)"),
    (["--T", "nan"], "T must be finite"),
    (["--nu", "inf"], "nu must be finite"),
    (["--alpha", "-1"], "alpha must be in [0, inf)"),
    (["--grad-u", "1,2,3;4,5,6"], "grad_u must be 3 rows"),
    (["--grad-u", "1,2;3,4;5,6"], "grad_u must be 3 rows of 3 numbers"),
    (["--grad-u", "1,2,x;0,0,0;0,0,0"], "grad_u must be a number, got 'x'"),
    (["--grad-u", "1,2,nan;0,0,0;0,0,0"], "must be finite"),
    (["--grad-T", "1,2"], "grad_T must be 3 numbers"),
    (["--grad-T", "a,b,c"], "grad_T must be a number, got 'a'"),
    (["--samples", "0"], "samples must be an integer >= 2"),
    (["--rtol", "0"], "rtol must be in (0, 1)"),
    (["--seed", "-1"], "seed must be an integer >= 0"),
    (["--shear", "0.1", "--grad-u", "0,0,0;0,0,0;0,0,0"], "shear cannot be given together with grad_u"),
    (["--sampler", "nope"], "sampler must be one of"),
    (["--samples", "10", "--rtol", "0.1"], "give at most one of rtol, samples"),
])
def test_bad_input_one_line_exit_2(args, fragment, capsys):
    from granmc.cli import main
    rc = main(["estimate", *args])
    out, err = capsys.readouterr()
    assert rc == 2
    assert "Traceback" not in err
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1 and lines[0].startswith("granmc: error:"), err
    assert fragment in lines[0], lines[0]


@pytest.mark.slow
def test_bad_input_subprocess_has_no_traceback():
    rc, out, err = run("--nu", "1.5", "--json")
    assert rc == 2 and out == ""
    assert err.strip() == "granmc: error: nu must be in (0, 0.74048), got 1.5"


def _json_main(capsys, *args):
    from granmc.cli import main
    rc = main(["estimate", *args, "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


@pytest.mark.parametrize("sampler", ["plain", "importance", "symmetric", "tilted",
                                     "linear-response", "rqmc"])
def test_every_sampler_from_the_cli(sampler, capsys):
    d = _json_main(capsys, "--shear", "0.2", "--grad-T", "0,0,0.1", "--samples", "4e5",
                   "--sampler", sampler, "--seed", "3")
    assert d["sampler"] == sampler and d["samples"] >= 400_000
    P, SE, CF = (np.array(x) for x in (d["P"], d["P_stderr"], d["closed_form"]["P"]))
    assert np.all(np.abs(P - CF) <= 4 * SE + 1e-14)


def test_exact_f2_time_budget_and_threads_from_the_cli(capsys):
    d = _json_main(capsys, "--shear", "0.5", "--f2", "exact", "--grad-nu", "0,0,0.2",
                   "--time-budget", "0.3", "--threads", "1")
    assert d["f2"] == "exact" and d["stop_reason"] == "time_budget"
    assert d["inputs"]["grad_nu"] == [0.0, 0.0, 0.2]
    assert 0.0 <= d["negative_weight_fraction"] < 1e-3
    # the density gradient lowers the stresses of (37) at second order
    assert d["P"][2][2] < d["closed_form"]["P"][2][2]


# ---------------------------------------------------------------- flags, warnings, exits
def test_every_flag_arrives_in_inputs(capsys):
    d = _json_main(capsys, "--nu", "0.35", "--e", "0.7", "--alpha", "1.5", "--T", "2",
                   "--grad-u", "0.02,-0.05,0.3;0.01,0.04,0;-0.1,0.02,-0.03",
                   "--grad-T", "0.05,-0.02,0.1", "--grad-nu", "0.01,0.02,-0.03",
                   "--sigma", "1.1", "--mass", "0.9", "--g0", "lun-savage", "--nu-max", "0.6",
                   "--f2", "exact", "--samples", "2e4", "--seed", "11")
    assert d["inputs"] == {"nu": 0.35, "e": 0.7, "alpha": 1.5, "T": 2.0,
                           "grad_u": [[0.02, -0.05, 0.3], [0.01, 0.04, 0.0], [-0.1, 0.02, -0.03]],
                           "grad_T": [0.05, -0.02, 0.1], "grad_nu": [0.01, 0.02, -0.03],
                           "sigma": 1.1, "mass": 0.9, "g0": "lun-savage", "nu_max": 0.6}
    assert d["f2"] == "exact" and d["seed"] == 11 and d["samples"] == 20_000
    assert d["sampler"] == "plain" and [w["code"] for w in d["warnings"]] == ["inelastic"]   # e 0.7



def test_json_always_has_warnings_and_text_mode_prints_them(capsys):
    from granmc.cli import main
    d = _json_main(capsys, "--nu", "0.5", "--e", "0.9", "--shear", "0.2", "--samples", "1e5")   # a valid state
    assert d["warnings"] == []
    rc = main(["estimate", "--nu", "0.5", "--shear", "0.2", "--rtol", "1e-6", "--max-samples", "1e5"])
    out, err = capsys.readouterr()
    assert rc == 0 and "P_xz" in out
    assert err.startswith("granmc: warning [not-converged]: rtol 1e-06 not reached")


def test_strict_exit_4_after_the_output(capsys):
    from granmc.cli import EXIT_STRICT, main
    assert EXIT_STRICT == 4
    rc = main(["estimate", "--nu", "0.5", "--e", "0.9", "--shear", "0.2", "--rtol", "1e-6",
               "--max-samples", "1e5", "--json", "--strict"])
    out, err = capsys.readouterr()
    assert rc == 4
    d = json.loads(out)
    assert [w["code"] for w in d["warnings"]] == ["not-converged"]
    assert d["warnings"][0]["limit"] == 1e-6 and d["warnings"][0]["value"] == d["rel_stderr"]
    rc = main(["estimate", "--shear", "5", "--samples", "1e5", "--strict"])
    out, err = capsys.readouterr()
    assert rc == 4 and "P_xz" in out and "[negative-weight]" in err
    rc = main(["estimate", "--nu", "0.5", "--e", "0.9", "--shear", "0.2", "--samples", "1e5", "--strict"])
    assert rc == 0
    rc = main(["estimate", "--nu", "0.5", "--shear", "0.2", "--samples", "1e5", "--strict"])  # e 0.8
    out, err = capsys.readouterr()
    assert rc == 4 and "[inelastic]" in err
    rc = main(["estimate", "--shear", "0.2", "--samples", "1e5", "--strict"])   # nu 0.3: dilute
    out, err = capsys.readouterr()
    assert rc == 4 and "[dilute]" in err


@pytest.mark.parametrize("args, fragment", [
    (["--grad-nu", "0,0,0.1"], "grad_nu has no effect with f2 = linear"),
    (["--g0", "torquato", "--nu", "0.64"], "for g0 model 'torquato'"),
    (["--g0", "lun-savage", "--nu-max", "0.5", "--nu", "0.5"], "for g0 model 'lun-savage'"),
    (["--g0", "ma-ahmadi", "--nu-max", "0.6"], "nu_max applies only to g0 'lun-savage'"),
    (["--nu-max", "0.6"], "nu_max applies only to g0 'lun-savage'"),
    (["--g0", "lun-savage", "--nu-max", "1.5"], "nu_max must be in (0, 0.74048]"),
    (["--g0", "bogus"], "g0 must be one of"),
])
def test_g0_and_grad_nu_bad_input(args, fragment, capsys):
    from granmc.cli import main
    rc = main(["estimate", *args])
    out, err = capsys.readouterr()
    lines = [l for l in err.splitlines() if l.strip()]
    assert rc == 2 and out == "" and len(lines) == 1 and fragment in lines[0], err


@pytest.mark.parametrize("exc, code", [(ZeroDivisionError("x"), 70), (ValueError("plain"), 70),
                                       (KeyError("k"), 70), (__import__("granmc").InputError("bad"), 2)])
def test_bugs_are_not_bad_input(monkeypatch, capsys, exc, code):
    """Exit 70 for a bug (any exception but InputError, a bare ValueError too),
    exit 2 for bad input, one line each.  The exception is planted in the
    estimator, so it travels the whole path (StateProblem.run, the CLI's handler);
    merged with test_guards.py's test_bug_is_exit_70_bad_input_is_exit_2."""
    from granmc.cli import main
    import granmc.integrals.estimator as estimator_module   # StateProblem.run calls it

    def boom(*a, **k):
        raise exc
    monkeypatch.setattr(estimator_module, "estimate", boom)
    rc = main(["estimate", "--samples", "1e4"])
    out, err = capsys.readouterr()
    lines = [l for l in err.splitlines() if l.strip()]
    assert rc == code and len(lines) == 1 and "Traceback" not in err
    if code == 70:
        assert "internal error (a bug in granmc" in lines[0] and type(exc).__name__ in lines[0]
    else:
        assert lines[0] == "granmc: error: bad"


@pytest.mark.slow
def test_closed_pipe_exits_quietly():
    # the literal shell pipeline ...
    p = subprocess.run(["bash", "-o", "pipefail", "-c",
                        f"'{sys.executable}' -m granmc estimate --nu 0.5 --e 0.9 --json --samples 1e5 | head -c 50"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0 and len(p.stdout) == 50 and p.stderr == "", p.stderr
    # ... and a reader that is gone before the first write (EPIPE for certain)
    for extra in (["--json"], []):
        proc = subprocess.Popen([sys.executable, "-m", "granmc", "estimate", "--nu", "0.5", "--e", "0.9",
                                 "--samples", "1e5", *extra], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)
        proc.stdout.close()
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=300) == 0 and err == "", err


# ------------------------------------------------------------------ CLI plumbing
def _main_json(argv):
    from granmc.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    assert rc == 0, err.getvalue()
    return json.loads(out.getvalue())


def test_cli_every_state_flag_arrives_in_inputs():
    d = _main_json(["estimate", "--nu", "0.37", "--e", "0.61", "--alpha", "1.7", "--T", "2.3",
                    "--grad-u", "0.011,0.012,0.013;0.021,0.022,0.023;0.031,0.032,0.033",
                    "--grad-T", "0.041,-0.042,0.043", "--sigma", "1.3", "--mass", "0.7",
                    "--samples", "3e4", "--seed", "13", "--sampler", "importance", "--json"])
    i = d["inputs"]
    assert (i["nu"], i["e"], i["alpha"], i["T"], i["sigma"], i["mass"]) == (0.37, 0.61, 1.7, 2.3, 1.3, 0.7)
    assert i["grad_u"] == [[0.011, 0.012, 0.013], [0.021, 0.022, 0.023], [0.031, 0.032, 0.033]]
    assert i["grad_T"] == [0.041, -0.042, 0.043]
    assert i["grad_nu"] == [0.0, 0.0, 0.0]
    assert d["samples"] == 30000 and d["seed"] == 13 and d["sampler"] == "importance" and d["f2"] == "linear"


def test_cli_grad_nu_arrives_in_inputs_with_the_exact_f2():
    d = _main_json(["estimate", "--shear", "0.05", "--grad-T", "0.01,0.02,0.03",
                    "--grad-nu", "0.004,-0.005,0.006", "--f2", "exact", "--samples", "2e4", "--json"])
    i = d["inputs"]
    assert i["grad_nu"] == [0.004, -0.005, 0.006] and i["grad_T"] == [0.01, 0.02, 0.03]
    assert i["grad_u"] == [[0.0, 0.0, 0.05], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    assert d["f2"] == "exact" and d["sampler"] == "plain"


def test_cli_run_flags_reach_the_estimator(monkeypatch):
    import granmc.integrals.estimator as cli_est   # StateProblem.run calls it
    calls = []
    real = cli_est.estimate

    def spy(st, **kw):
        calls.append((st, kw))
        return real(st, **{**kw, "threads": None})

    monkeypatch.setattr(cli_est, "estimate", spy)
    _main_json(["estimate", "--rtol", "0.2", "--max-samples", "70000", "--seed", "5", "--threads", "1",
                "--sampler", "plain", "--json"])
    _main_json(["estimate", "--time-budget", "0.05", "--max-samples", "60000", "--json"])
    (_, a), (_, b) = calls
    assert a["rtol"] == 0.2 and a["max_samples"] == 70000 and a["seed"] == 5 and a["threads"] == 1
    assert a["sampler"] == "plain" and a.get("samples") is None and a.get("time_budget") is None
    assert b["time_budget"] == 0.05 and b["max_samples"] == 60000 and b.get("rtol") is None


@pytest.mark.slow
def test_cli_nonzero_q_matches_its_closed_form():
    """q = -kappa grad T (41) with kappa computed here from its definition, not
    read back: a swapped --grad-T/--grad-nu gives q = 0 and fails."""
    nu, e, T, s, m, gT = 0.35, 0.7, 2.0, 1.0, 1.0, np.array([0.05, -0.02, 0.1])
    d = _main_json(["estimate", "--nu", str(nu), "--e", str(e), "--alpha", "1.5", "--T", str(T),
                    "--grad-T", "0.05,-0.02,0.1", "--samples", "1e6", "--seed", "11", "--json"])
    g0 = (1 - nu / 2) / (1 - nu) ** 3
    rho = m * 6 * nu / (math.pi * s ** 3)
    kappa = 2 * rho * nu * g0 * s * (1 + e) * math.sqrt(T / math.pi)
    q_cf = -kappa * gT
    np.testing.assert_allclose(d["closed_form"]["q"], q_cf, rtol=1e-12)
    import granmc as g           # and the library's own kappa (merged from test_nonzero_q_agrees_with_its_closed_form)
    np.testing.assert_allclose(q_cf, -g.kappa(nu, e, T) * gT, rtol=1e-12)
    q, se = np.array(d["q"]), np.array(d["q_stderr"])
    assert np.all(np.abs(q_cf) > 20 * se)            # the comparison has power
    assert np.all(np.abs(q - q_cf) <= 5 * se)


def _cli(*args):
    """(exit code, stdout, stderr) of ``granmc estimate ARGS --samples 20000 --json``,
    through ``granmc.cli.main`` in this process: these cases are about the
    numbers and the one-line errors, which main writes and returns exactly as
    the process does (``__main__`` only passes its return value to sys.exit);
    the process itself is tested above (exit codes, stderr, a closed pipe) and
    in tests/test_interrupt.py (Ctrl-C)."""
    from granmc.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["estimate", *args, "--samples", "20000", "--json"])
    return rc, out.getvalue(), err.getvalue()


def _numbers(x):
    if isinstance(x, dict):
        for v in x.values():
            yield from _numbers(v)
    elif isinstance(x, list):
        for v in x:
            yield from _numbers(v)
    else:
        yield x


def _check_cli(rc, out, err, want_rc, what):
    """An extreme input has one documented outcome: exit 0 with every number
    finite and the warnings ``what`` among the result's (and on stderr), or
    exit 2 with one line naming the parameter ``what``."""
    assert rc == want_rc, (rc, err)
    if rc == 0:
        d = json.loads(out)
        for key in ("P", "P_stderr", "q", "q_stderr", "gamma", "gamma_stderr", "closed_form", "z"):
            vals = list(_numbers(d[key]))
            assert all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals), (key, vals)
        codes = {w["code"] for w in d["warnings"]}
        assert set(what) <= codes, (what, codes)
        assert all(f"granmc: warning [{c}]" in err for c in what), err
    else:
        assert out == ""
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"granmc: error: {what} "), err


@pytest.mark.parametrize("args, want_rc, what", [
    (("--shear", "1e6"), 0, ("negative-weight", "strong-gradient")),        # finite, flagged
    (("--shear", "1e300"), 2, "grad_u"),                                     # past the 1e100 bound
    (("--T", "1e-12", "--grad-u", "1,1,1;1,1,1;1,1,1"), 0, ("negative-weight", "strong-gradient")),
    (("--grad-T", "1e300,0,0"), 2, "grad_T"),
    (("--nu", "0.74", "--e", "1"), 0, ("dense",)),                           # past rcp: a loud warning
    (("--nu", "0.999999", "--e", "1"), 2, "nu"),                             # past the densest packing
    (("--T", "1e-12", "--grad-T", "1,0,0", "--f2", "exact"), 2, "grad_T"),   # T < 0 at a centre
    (("--T", "1e250"), 2, "T,"),                                             # n^2 g0 m sigma^3 T^1.5 overflows
])
def test_cli_extremes(args, want_rc, what):
    _check_cli(*_cli(*args), want_rc, what)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full (Linux)")
@pytest.mark.parametrize("argv", [["list"], ["estimate", "--nu", "0.3", "--e", "0.8", "--samples", "1000",
                                            "--json"]])
def test_a_full_disk_is_not_a_bug(argv):
    # stdout on a full device: one line naming the cause and status 74 (EX_IOERR),
    # not "internal error" (70), and never 0 -- also through the fast exit
    with open("/dev/full", "w") as full:
        p = subprocess.run([sys.executable, "-m", "granmc", *argv], cwd=ROOT, stdout=full,
                           stderr=subprocess.PIPE, text=True)
    assert p.returncode == 74, p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith(
        "granmc: error: cannot write the output: [Errno 28]")
    assert "internal error" not in p.stderr


COUETTE = ["couette", "--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1"]
BUMPY_BOTTOM = ["couette", "--e", "0.9", "--L", "20", "--U", "1", "--N", "1", "--bottom-wall", "bumpy",
                "--bottom-e-wall", "0.9", "--bottom-wall-diameter", "1", "--bottom-wall-spacing", "1"]


@pytest.mark.parametrize("argv, fragment", [
    (COUETTE[:6] + ["1e300"] + COUETTE[7:], "U must be in [-1e+100, 1e+100]"),
    (COUETTE[:-1] + ["1e300"], "N must be in [1e-100, 1e+100]"),
    (COUETTE[:-1] + ["1e-300"], "N must be in [1e-100, 1e+100]"),
    (COUETTE[:4] + ["1e-300"] + COUETTE[5:], "L must be in [1e-100, 1e+100]"),
    (BUMPY_BOTTOM, "give the top wall's model too"),
    (["couette", "--e", "0.9", "--L", "20", "--U", "1", "--wall", "johnson-jackson", "--specularity",
      "0.5", "--e-wall", "0.9", "--N", "1", "--nu-mean", "0.3"],
     "error: give exactly one of N (pressure control) and nu_mean"),
    (["sweep", "--nu", "0.1,0.2", "--e", "0.9", "--samples", "1e4", "--out", "s.xlsx"],
     "the sweep file must end in .csv or .parquet"),
    (["coefficients", "--closure", "closed", "--nu", "0.3", "--e", "0.9", "--T", "1e300"],
     "dissipation overflow float64 at T=1e+300"),
    (["coefficients", "--closure", "garzo-dufty", "--nu", "0.3", "--e", "0.5", "--T", "1e-300"],
     "the coefficients' units leave float64 at T=1e-300"),
    # no state denser than the densest packing of spheres, whatever g0 allows
    (["coefficients", "--closure", "lun", "--nu", "0.999", "--e", "0.9"], "nu must be in [0, 0.74048)"),
    (["couette", "--e", "0.9", "--L", "10", "--U", "1", "--wall", "johnson-jackson", "--specularity",
      "0.5", "--e-wall", "0.9", "--nu-mean", "0.99"], "nu_mean must be in (0, 0.74048)"),
])
def test_extremes_and_mixes_one_line_exit_2(argv, fragment, capsys, tmp_path, monkeypatch):
    from granmc.cli import main
    monkeypatch.chdir(tmp_path)
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2 and fragment in err and err.count("\n") == 1, err
    assert not list(tmp_path.iterdir())            # nothing written


def test_plot_refuses_a_suffix_it_cannot_write(tmp_path, capsys):
    pytest.importorskip("matplotlib", reason="granmc plot needs the plot extra (the test extra has it)")
    from granmc.cli import main
    csv = tmp_path / "s.csv"
    assert main(["sweep", "--nu", "0.1,0.2", "--e", "0.9", "--samples", "1e3", "--out", str(csv)]) == 0
    capsys.readouterr()
    rc = main(["plot", str(csv), "--x", "nu", "--y", "P_xz", "--out", str(tmp_path / "s.txt")])
    err = capsys.readouterr().err
    assert rc == 2 and "the figure format is given by the suffix" in err and err.count("\n") == 1
    # the Couette profiles' --plot and a scene's plot: refused before the solve, not after it
    rc = main(["couette", "--e", "0.9", "--L", "10", "--U", "1", "--Q", "0.001", "--N", "0.05",
               "--branches", "none", "--plot", str(tmp_path / "p.txt")])
    err = capsys.readouterr().err
    assert rc == 2 and "the figure format is given by the suffix" in err and err.count("\n") == 1, err
    scene = tmp_path / "c.toml"
    scene.write_text('kind = "couette"\ne = 0.9\nL = 10.0\nU = 1.0\nQ = 0.001\nN = 0.05\n'
                     f'plot = "{tmp_path / "x.bmp"}"\n')
    rc = main(["run", str(scene)])
    err = capsys.readouterr().err
    assert rc == 2 and "the figure format is given by the suffix" in err and err.count("\n") == 1, err
    assert not list(tmp_path.glob("p.*")) and not list(tmp_path.glob("x.*"))


def test_rqmc_says_it_rounded_the_sample_count(capsys):
    from granmc.cli import main
    rc = main(["estimate", "--nu", "0.3", "--e", "0.9", "--samples", "100000", "--sampler", "rqmc"])
    err = capsys.readouterr().err
    assert rc == 0 and "[samples-rounded]" in err and "samples 100000 became 131072" in err
    main(["estimate", "--nu", "0.3", "--e", "0.9", "--samples", "131072", "--sampler", "rqmc"])
    assert "samples-rounded" not in capsys.readouterr().err


#: extremes and corners of every command a user can type; each must end with a
#: documented status and print nothing but granmc's own lines
_COUETTE = ["couette", "--e", "0.9", "--L", "20", "--U", "1", "--Q", "0.002", "--N", "1", "--points", "21"]
_CORNERS = (
    [["coefficients", "--closure", cl, "--nu", "0.3", "--e", "0.9", "--T", T]
     for cl in ("closed", "lun", "lun-collisional", "lun-mfix", "garzo-dufty")
     for T in ("1e-200", "1e-100", "1e100", "1e200", "1e300")]
    + [["coefficients", "--closure", "lun", "--g0", g0, "--nu", nu, "--e", "0.5"]
       for g0 in ("carnahan-starling", "lun-savage", "torquato", "ma-ahmadi")
       for nu in ("1e-300", "1e-8", "0.6399", "0.74")]
    + [_COUETTE[:2] + [e] + _COUETTE[3:] for e in ("0", "1e-12", "1")]
    + [_COUETTE[:6] + [U] + _COUETTE[7:] for U in ("1e-8", "1e8")]
    + [_COUETTE[:10] + [N] + _COUETTE[11:] for N in ("1e-8", "1e8")]
    + [_COUETTE[:4] + [L] + _COUETTE[5:] for L in ("1e-4", "1e4")]
    + [["couette", "--e", "0.9", "--L", "20", "--U", "8", "--N", "1", "--gravity", "0.002",
        "--density", "mean", "--rho-bar", "0.8", "--Q-bottom", "0.001", "--Q-top", "0.002",
        "--closure", "lun", "--branches", "all"]]
    + [["estimate", *a, "--samples", "2000"] for a in (
        ["--nu", "1e-300"], ["--nu", "0.7404"], ["--e", "0"], ["--T", "1e-100"], ["--T", "1e100"],
        ["--sigma", "1e-30"], ["--mass", "1e30"], ["--shear", "1e50"], ["--grad-T", "1e50,0,0"])]
)


@pytest.mark.parametrize("argv", _CORNERS, ids=lambda a: " ".join(a[:1] + a[3:9]))
def test_no_library_warning_reaches_the_user(argv):
    """Huge, tiny and boundary values of every command: a documented status, and no
    warning of numpy, scipy or numba (overflow in an intermediate, a singular matrix) on
    the user's terminal: only granmc's own one-line warnings and errors."""
    import contextlib
    import io
    import warnings
    from granmc.cli import main
    from granmc.errors import GranmcWarning
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    assert rc in (0, 2, 3, 4, 5), (rc, err.getvalue())
    foreign = [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in seen
               if not issubclass(w.category, GranmcWarning)]
    assert foreign == []
    assert all(ln.startswith("granmc: ") for ln in err.getvalue().splitlines() if ln.strip())


def test_a_state_past_the_densest_packing_is_refused(capsys):
    """Perfectly inelastic spheres between slow plates pack the centre to nu = 0.897 under
    Carnahan-Starling's g0 (finite up to nu = 1): that is no flow of spheres, and the
    command says so (exit 3, reason packing), not 'not converged'."""
    from granmc.cli import main
    rc = main(_COUETTE[:2] + ["0"] + _COUETTE[3:] + ["--json"])
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert rc == 3 and d["converged"] is False and d["reason"] == "packing"
    assert err.startswith("granmc: couette: refused: no physical steady state: nu reaches 0.8968")
    assert "densest packing of spheres 0.7405" in err and err.count("\n") == 1


def test_a_message_speaks_the_language_of_its_interface(capsys, tmp_path):
    """No stable state: the library says select=N, the command line --branch N, a scene
    branch = N; none of them names the others' spelling."""
    import granmc
    from granmc.cli import main
    from granmc.errors import ConvergenceError
    args = dict(L=30, U=1, Q=0.001, N=0.05)
    with pytest.raises(ConvergenceError) as ei:
        granmc.solve_couette(granmc.make_closure("lun", 0.95), stability="reservoir", **args)
    assert "select=N returns state N" in str(ei.value) and "--branch" not in str(ei.value)
    argv = ["couette", "--closure", "lun", "--e", "0.95", "--stability", "reservoir"] + [
        x for k, v in args.items() for x in (f"--{k}", str(v))]
    assert main(argv) == 5
    err = capsys.readouterr().err
    assert "--branch N returns state N" in err and "select=" not in err
    scene = tmp_path / "s.toml"
    scene.write_text('kind = "couette"\nclosure = "lun"\ne = 0.95\nL = 30\nU = 1\nQ = 0.001\nN = 0.05\n'
                     'stability = "reservoir"\n')
    assert main(["run", str(scene)]) == 5
    err = capsys.readouterr().err
    assert "branch = N in the scene returns state N" in err and "select=" not in err and "--branch" not in err


#: every scene kind at a huge, a tiny and a boundary value of one of its inputs
_SCENE_CORNERS = [
    ('kind = "state"\nnu = 1e-300\n[accuracy]\nsamples = 2000', 0),
    ('kind = "state"\nnu = 0.3\nT = 1e300', 2),
    ('kind = "couette"\ne = 0.9\nL = 20\nU = 1e300\nQ = 0.002\nN = 1', 2),
    ('kind = "couette"\ne = 0\nL = 20\nU = 1\nQ = 0.002\nN = 1', 3),           # past packing: refused
    ('kind = "coefficients"\nclosure = "lun"\nnu = 0.3\ne = 0.9\nT = 1e300', 2),
    ('kind = "dsmc-shear"\nnu = 1e-50\ne = 0.9', 2),                         # hung before
    ('kind = "dsmc-shear"\nnu = 0.3\ne = 0.9\nshear_rate = 1e300', 2),        # OverflowError before
    ('kind = "dsmc-cooling"\nnu = 0.3\ne = 0.9\nT = 1e-300', 2),
    ('kind = "dsmc-shear"\nnu = 0.74049\ne = 0.9', 2),
    ('kind = "dem-shear"\nnu = 0.3\ne = 0.9\nstiffness = 1e300', 2),          # LAMMPS error before
    ('kind = "dem-shear"\nnu = 1e-300\ne = 0.9', 2),
    ('kind = "dem-couette"\nnu_mean = 0.3\ne = 0.8\ne_wall = 0.8\nL = 1e300\nU = 1\nLx = 6\nLy = 6', 2),
]


@pytest.mark.parametrize("text, want", _SCENE_CORNERS, ids=[t.split("\n")[0][8:-1] + "-" + t.split("\n")[-1]
                                                           for t, _ in _SCENE_CORNERS])
def test_every_scene_kind_at_its_extremes_answers_in_one_line(text, want, tmp_path):
    """granmc run on each kind at an extreme: the documented status (2 for bad input, one
    line; 3 for a refused state), never an internal error or a hang, and no numpy, scipy,
    numba or LAMMPS text on the terminal."""
    import contextlib
    import io
    import warnings
    from granmc.cli import main
    from granmc.errors import GranmcWarning
    scene = tmp_path / "s.toml"
    scene.write_text(text + "\n")
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(["run", str(scene)])
    assert rc == want, err.getvalue()
    assert [w for w in seen if not issubclass(w.category, GranmcWarning)] == []
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    assert all(ln.startswith("granmc: ") for ln in lines), lines
    if want == 2:
        assert len(lines) == 1 and lines[0].startswith("granmc: error: "), lines


def test_a_zero_coefficient_prints_without_a_sign(capsys):
    """garzo-dufty's dilatational cooling vanishes at e = 1: printed 0, not -0."""
    from granmc.cli import main
    assert main(["coefficients", "--closure", "garzo-dufty", "--nu", "0.3", "--e", "1"]) == 0
    out = capsys.readouterr().out
    assert "dilatational_cooling" in out and "-0" not in out


def test_a_line_search_far_out_warns_nothing(capsys):
    """A g0 that diverges at once (nu_max = 1e-6) sends Newton's trial steps far out:
    the merit is inf there and the step is halved, with no numpy overflow warning
    (on the command line it was printed above the one-line error)."""
    import warnings
    from granmc.cli import main
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        rc = main(["couette", "--e", "0.9", "--L", "10", "--U", "1", "--Q", "0.001", "--N", "0.05",
                   "--g0", "lun-savage", "--nu-max", "1e-6"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "lun-savage" in err
    assert not [w for w in got if issubclass(w.category, RuntimeWarning)], [str(w.message) for w in got]
