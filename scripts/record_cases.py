"""Record (or check) the bit-identity cases of issue 15.

Each case is a ``granmc`` command line run in-process with ``--json`` (or a
small sweep written to CSV).  ``--record`` writes every case's numbers to
``tests/data/recorded_cases.json``; ``tests/test_recorded_cases.py`` reruns
each case and compares its numbers bit for bit.  Timing fields and free text
(``seconds``, messages, the echoed inputs) are not compared: only the numbers
a user computes with (estimates, standard errors, closed forms, z-scores,
sample counts, profiles and sweep output columns).

Run ``python scripts/record_cases.py --record`` only on code whose numbers are
the reference (it was run on main before the one-spec refactor).
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DATA = os.path.join(ROOT, "tests", "data", "recorded_cases.json")

# (name, argv); scene paths are relative to the repository root
CASES = [
    ("estimate-default", ["estimate", "--nu", "0.3", "--e", "0.8", "--alpha", "1", "--shear", "0.2",
                          "--grad-T", "0,0,0.1", "--samples", "200000", "--seed", "3"]),
    ("estimate-rtol-auto", ["estimate", "--nu", "0.3", "--e", "0.8", "--shear", "0.2",
                            "--rtol", "1e-2", "--seed", "1"]),
    ("estimate-rqmc", ["estimate", "--nu", "0.4", "--e", "0.9", "--shear", "0.3", "--rtol", "2e-3",
                       "--sampler", "rqmc", "--seed", "5"]),
    ("estimate-plain-exact", ["estimate", "--nu", "0.25", "--e", "0.7", "--grad-u",
                              "0,0,0.1;0,0,0;0,0,-0.05", "--f2", "exact", "--grad-nu", "0,0,0.02",
                              "--samples", "100000", "--sampler", "plain", "--seed", "2"]),
    ("estimate-g0-outputs", ["estimate", "--nu", "0.5", "--e", "0.85", "--g0", "lun-savage",
                             "--nu-max", "0.62", "--shear", "0.1", "--outputs", "P_xz,gamma",
                             "--samples", "100000", "--sampler", "tilted", "--seed", "7"]),
    ("shear-closed", ["shear", "--e", "0.9", "--L", "10", "--U", "1", "--Q", "0.001", "--N", "0.05",
                      "--points", "41"]),
    ("shear-lun", ["shear", "--closure", "lun", "--e", "0.95", "--L", "10", "--U", "2", "--Q", "0",
                   "--N", "2", "--points", "41"]),
    ("shear-lun-mfix-general", ["shear", "--closure", "lun-mfix", "--e", "0.9", "--L", "8", "--U", "1",
                                "--Q", "0.01", "--N", "0.5", "--points", "41", "--path", "general",
                                "--g0", "torquato"]),
    ("shear-mc", ["shear", "--closure", "mc", "--e", "0.9", "--L", "10", "--U", "1", "--Q", "0.001",
                  "--N", "0.05", "--points", "41", "--mc-rtol", "1e-2", "--seed", "4"]),
    ("shear-gravity-mean", ["shear", "--e", "0.9", "--L", "10", "--U", "1", "--N", "1", "--points", "41",
                            "--gravity", "0.01", "--rho-bar", "0.5", "--Q-bottom", "0.001",
                            "--Q-top", "0.001"]),
    ("shear-gravity-full", ["shear", "--e", "0.9", "--L", "10", "--U", "1", "--N", "1", "--points", "41",
                            "--gravity", "0.01", "--density", "full", "--Q", "0.001"]),
    ("coefficients-lun", ["coefficients", "--closure", "lun", "--nu", "0.3", "--e", "0.9", "--T", "2"]),
    ("coefficients-mc", ["coefficients", "--closure", "mc", "--nu", "0.3", "--e", "0.9", "--mc-rtol",
                         "1e-2", "--seed", "3"]),
]
SCENES = ["state_simple_shear.toml", "state_grad_T.toml", "state_exact_grad_nu.toml",
          "couette_lun.toml", "couette_mc_closure.toml", "couette_lambda_positive.toml",
          "couette_lambda_negative.toml", "couette_g0_packing.toml", "gravity_mean_density.toml",
          "gravity_full_density.toml"]
for s in SCENES:
    CASES.append((f"run-{s}", ["run", os.path.join("scenes", s)]))
# sweeps: (name, argv after "sweep"), written to a temporary CSV
SWEEPS = [
    ("sweep-state", ["--nu", "0.2,0.4", "--e", "0.8", "--shear", "0.1:0.2:2", "--samples", "50000",
                     "--sampler", "tilted", "--seed", "11"]),
    ("sweep-couette", ["--base", "couette", "--e", "0.9,0.95", "--L", "10", "--U", "1", "--Q", "0.001",
                       "--N", "0.05:0.1:2", "--points", "41", "--seed", "2"]),
    ("sweep-scene", ["scenes/couette_lun.toml", "--N", "0.5,1", "--seed", "1"]),
]

# keys that are not numbers a user computes with
SKIP = {"seconds", "compile_seconds", "inputs", "warnings", "error", "message", "scene", "command",
        "method", "computed", "skipped", "g0", "closure", "path", "sampler", "f2", "stop_reason",
        "z_kind", "reason", "steady", "run"}


def numbers(obj):
    """The numbers of a JSON object, keyed by their path (free text dropped)."""
    out = {}

    def walk(o, path):
        if isinstance(o, dict):
            for k, v in o.items():
                if k in SKIP:
                    continue
                walk(v, f"{path}.{k}" if path else k)
        elif isinstance(o, list):
            for i, v in enumerate(o):
                walk(v, f"{path}[{i}]")
        elif isinstance(o, bool) or o is None:
            out[path] = o
        elif isinstance(o, (int, float)):
            out[path] = o
    walk(obj, "")
    return out


def run_case(argv):
    from granmc.cli import main
    buf, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(err):
        rc = main(argv + ["--json"])
    return rc, numbers(json.loads(buf.getvalue()))


SWEEP_SKIP = {"seconds", "warnings", "error", "method"}


def run_sweep_case(argv):
    from granmc.cli import main
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "s.csv")
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            rc = main(["sweep", *argv, "--out", out, "--workers", "1", "--quiet"])
        with open(out, newline="") as f:
            rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    head, body = rows[0], rows[1:]
    keep = [i for i, h in enumerate(head) if h not in SWEEP_SKIP]
    return rc, {"columns": [head[i] for i in keep], "rows": [[r[i] for i in keep] for r in body]}


def compute(names=None):
    os.chdir(ROOT)
    res = {}
    for name, argv in CASES:
        if names and name not in names:
            continue
        rc, nums = run_case(argv)
        res[name] = {"argv": argv, "rc": rc, "numbers": nums}
    for name, argv in SWEEPS:
        if names and name not in names:
            continue
        rc, table = run_sweep_case(argv)
        res[name] = {"argv": ["sweep", *argv], "rc": rc, "table": table}
    return res


if __name__ == "__main__":
    sys.path.insert(0, ROOT)
    if "--record" in sys.argv:
        res = compute()
        with open(DATA, "w") as f:
            json.dump(res, f, indent=0, sort_keys=True)
        print(f"recorded {len(res)} cases in {DATA}")
    else:
        with open(DATA) as f:
            ref = json.load(f)
        res = compute()
        def same(a, b):          # every recorded number back; new keys may be added
            if "table" in a:
                return a == b
            return a["rc"] == b["rc"] and all(b["numbers"].get(k) == v for k, v in a["numbers"].items())
        bad = [k for k in ref if not same(ref[k], res[k])]
        print("all identical" if not bad else f"differ: {bad}")
