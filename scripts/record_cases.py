"""Record the reference cases, and compare a run with them.

Each case is a ``granmc`` command line run in-process with ``--json`` (or a
small sweep written to CSV).  Timing fields and free text (``seconds``,
messages, the echoed inputs) are not compared: only the numbers a user computes
with (estimates, standard errors, closed forms, z-scores, sample counts,
profiles and sweep output columns).

Two comparisons, for two questions:

* **Same machine, before and after a refactor: bit for bit.**
  ``python scripts/record_cases.py --record --out before.json`` on the code
  before the change, then ``python scripts/record_cases.py --compare
  before.json`` after it: every number must come back identical (new keys may
  be added to a result, none may change).  Only this catches a refactor that
  moves a result by rounding.
* **Another machine: within the solver's own error.**  The file the suite
  reads (``tests/data/recorded_cases.json``) was recorded on one CPU.  The
  Monte Carlo cases (the numba kernels and their closed forms) must come back
  bit for bit on every x86-64 CPU.  The cases that run a Newton solver go
  through sparse and dense linear algebra (SuperLU, LAPACK, the BLAS kernel
  picked for the CPU) and numpy's CPU-dispatched ufuncs, which do not round
  alike on every processor; they are compared within the forward-error bound
  of :func:`tolerances` (``python scripts/record_cases.py --check``, and
  ``tests/test_recorded_cases.py``).

Re-record the suite's file (``--record`` with no ``--out``) only on code whose
numbers are the reference.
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
    ("couette-closed", ["couette", "--e", "0.9", "--L", "10", "--U", "1", "--Q", "0.001", "--N", "0.05",
                      "--points", "41"]),
    ("couette-lun", ["couette", "--closure", "lun", "--e", "0.95", "--L", "10", "--U", "2", "--Q", "0",
                   "--N", "2", "--points", "41"]),
    ("couette-lun-mfix-general", ["couette", "--closure", "lun-mfix", "--e", "0.9", "--L", "8", "--U", "1",
                                "--Q", "0.01", "--N", "0.5", "--points", "41", "--path", "general",
                                "--g0", "torquato"]),
    ("couette-mc", ["couette", "--closure", "mc", "--e", "0.9", "--L", "10", "--U", "1", "--Q", "0.001",
                  "--N", "0.05", "--points", "41", "--mc-rtol", "1e-2", "--seed", "4"]),
    ("couette-gravity-mean", ["couette", "--e", "0.9", "--L", "10", "--U", "1", "--N", "1", "--points", "41",
                            "--gravity", "0.01", "--rho-bar", "0.5", "--Q-bottom", "0.001",
                            "--Q-top", "0.001"]),
    ("couette-gravity-full", ["couette", "--e", "0.9", "--L", "10", "--U", "4", "--N", "1", "--points", "41",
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


# ---------------------------------------------------------------- solver error
# The tolerance of a solver case, and why.  Newton stops at an iterate x whose
# residual, in the solver's own scaled max-norm ||D F(x)||_inf (D: the row
# scales of ``problem.scaled_norm``), is r.  To first order x - x* = -(D J)^-1
# D F(x), so |x - x*| <= ||(D J)^-1||_inf r componentwise in the unknowns
# (ln T, logit nu, S, ...: relative measures of the fields by construction).
# Two machines each stop within that bound of the same discrete solution x*,
# so their fields differ by at most 2 ||(D J)^-1||_inf max(r_ref, r_new).
# The residual used is never below the solver's round-off level (the
# NewtonPolicy's residual_roundoff, 1e-13): a residual printed as 1e-16 on
# one machine says nothing about another machine's rounding.  Fields other
# than the unknowns (u: a trapezoidal integral of S/mu; q_z: a difference
# quotient of T; lambda, S/N, profile extremes; the propagated standard
# errors, differences of re-solves) inherit that error with an amplification
# of a few, which SAFETY covers: the largest difference measured across BLAS
# kernels, numpy dispatch levels and CPUs is recorded in the test's docstring.
SAFETY = 16.0
RESIDUAL_FLOOR = 1e-13          # NewtonPolicy.residual_roundoff
EXACT_KEYS = {"seed", "samples", "point", "z_dof", "rc"}
# Newton's iteration count is the solver's path, not a result: where a
# residual lands within rounding of a stopping threshold, or a continuation
# step is accepted or halved by rounding, another CPU takes one step more or
# less (run-couette_g0_packing.toml: 23 here, 24 under OpenBLAS Sandybridge).
ITERATION_SLACK = 2
# A stability eigenvalue comes from a dense eigensolver, whose error is not the Newton
# solve's: its backward error is about n eps rho(M^-1 A), 2.4e-13 for the recorded gravity
# cases (n = 91 unknowns, spectral radius 12), times the eigenvalue's condition number.
# Two OpenBLAS kernels were measured 6.6e-13 apart; the floor allows 15x that.
EIGEN_ATOL = 1e-11


def _solve_sensitivity(prob, x, res):
    """``||(D J)^-1||_inf`` at the solution x of ``prob`` and its residual r."""
    import numpy as np
    x = np.array(x, float)
    R, J, se = prob.residual(x, jac=True)
    n = len(R)
    D = np.empty(n)
    unit = np.zeros(n)
    for i in range(n):          # the scaled norm is a max of |D_i R_i|: read D off unit vectors
        unit[i] = 1.0
        D[i] = prob.scaled_norm(unit, se)
        unit[i] = 0.0
    A = D[:, None] * (J.toarray() if hasattr(J, "toarray") else np.asarray(J))
    inv = np.linalg.inv(A)
    return {"inv_norm": float(np.max(np.sum(np.abs(inv), axis=1))), "residual": float(res),
            "unknowns": n}


@contextlib.contextmanager
def captured_solves():
    """Every solution the shear solvers finish inside the block, as a list of
    ``{"inv_norm", "residual", "unknowns"}`` (:func:`_solve_sensitivity`)."""
    from granmc.flow import solution
    out = []
    real = solution.finish

    def spy(prob, x, it, res, policy, **kw):
        r = real(prob, x, it, res, policy, **kw)
        out.append(_solve_sensitivity(prob, x, res))
        return r
    solution.finish = spy
    try:
        yield out
    finally:
        solution.finish = real


def tolerances(solves_now, ref_residual=None):
    """The relative tolerance of a solver case (module comment above), or None
    for a case that runs no solver (compared bit for bit)."""
    if not solves_now:
        return None
    inv = max(s["inv_norm"] for s in solves_now)
    r = max([RESIDUAL_FLOOR] + [s["residual"] for s in solves_now]
            + ([ref_residual] if ref_residual is not None else []))
    return SAFETY * 2.0 * inv * r


def _field(key):
    """'stderr.T[3]' -> ('T', True); 'S_over_N_stderr' -> ('S_over_N', True); 'T[3]' -> ('T', False)."""
    import re
    base = re.sub(r"\[\d+\]", "", key)
    if base.startswith("stderr."):
        return base[len("stderr."):], True
    if base.endswith("_stderr"):
        return base[:-len("_stderr")], True
    return base, False


def _scales(numbers):
    """The scale of each field: its largest |value| (a profile is compared
    relative to its own size, so zero crossings of u and q_z are no problem);
    the heat flux also against the shear work S max|u| that it carries."""
    sc = {}
    for k, v in numbers.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        f, _ = _field(k)
        sc[f] = max(sc.get(f, 0.0), abs(float(v)))
    if "q_z" in sc and "S" in sc and "u" in sc:
        sc["q_z"] = max(sc["q_z"], sc["S"] * sc["u"])
    return sc


def compare_numbers(ref, new, rtol):
    """Differences of ``new`` from ``ref`` (dicts key -> number) beyond the
    tolerance: ``{key: (ref, new, allowed)}``.  ``rtol=None``: bit for bit.
    With a tolerance: text, booleans, counts and seeds exactly; iteration
    counts within ``ITERATION_SLACK``; the Newton residual (rounding noise)
    only as below the solver's acceptance; floats within ``rtol`` times the
    field's scale.  Also returns the largest |difference| / allowed over the
    floats (how close the case came to failing)."""
    bad, worst = {}, 0.0
    scales = _scales(ref)
    for k, v in ref.items():
        w = new.get(k)
        f, _ = _field(k)
        leaf = f.split(".")[-1]
        number = isinstance(v, (int, float)) and not isinstance(v, bool)
        if rtol is None or not number or leaf in EXACT_KEYS:
            if w != v or type(w) is not type(v):
                bad[k] = (v, w, 0.0)
        elif not isinstance(w, (int, float)) or isinstance(w, bool):
            bad[k] = (v, w, 0.0)
        elif leaf == "iterations" or leaf.endswith("_iterations"):   # also the search's total
            if abs(w - v) > ITERATION_SLACK:
                bad[k] = (v, w, ITERATION_SLACK)
        elif leaf == "residual":
            if not w <= 1e-8:                       # NewtonPolicy.residual_converged
                bad[k] = (v, w, 1e-8)
        elif isinstance(v, int) and isinstance(w, int):
            if w != v:
                bad[k] = (v, w, 0.0)
        else:
            allowed = rtol * scales.get(f, abs(v))
            if "eigenvalue" in leaf:
                allowed = max(allowed, EIGEN_ATOL)
            d = abs(float(w) - float(v))
            if not d <= allowed:
                bad[k] = (v, w, allowed)
            elif allowed > 0:
                worst = max(worst, d / allowed)
    return bad, worst


def _table_numbers(table):
    """A sweep table as {'column[row]': number or text}."""
    out = {}
    for i, row in enumerate(table["rows"]):
        for c, cell in zip(table["columns"], row):
            try:
                val = int(cell) if c in EXACT_KEYS or c == "iterations" else float(cell)
            except ValueError:
                val = cell
            out[f"{c}[{i}]"] = val
    return out


def check_case(name, ref, *, exact=False):
    """Rerun the recorded case ``ref`` and return ``(differences, rtol, worst)``:
    the numbers outside the tolerance (empty: the case agrees), the relative
    tolerance used (None: bit for bit) and the largest |difference| / allowed."""
    with captured_solves() as solves:
        if "table" in ref:
            rc, table = run_sweep_case(ref["argv"][1:])
        else:
            rc, nums = run_case(ref["argv"])
    if rc != ref["rc"]:
        return {"rc": (ref["rc"], rc, 0.0)}, None, 0.0
    if "table" in ref:
        cols = ref["table"]["columns"]
        missing = [c for c in cols if c not in table["columns"]]
        if missing or len(table["rows"]) != len(ref["table"]["rows"]):
            return {"columns/rows": (cols, table["columns"], 0.0)}, None, 0.0
        idx = [table["columns"].index(c) for c in cols]
        nums = _table_numbers({"columns": cols, "rows": [[r[i] for i in idx] for r in table["rows"]]})
        refnums = _table_numbers(ref["table"])
    else:
        refnums = ref["numbers"]
        missing = sorted(set(refnums) - set(nums))
        if missing:
            return {f"missing {k}": (refnums[k], None, 0.0) for k in missing[:5]}, None, 0.0
    rtol = None if exact else tolerances(solves, refnums.get("residual"))
    bad, worst = compare_numbers(refnums, nums, rtol)
    return bad, rtol, worst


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


def _main(argv):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--record", action="store_true", help="record every case")
    g.add_argument("--compare", metavar="FILE",
                   help="rerun and compare with FILE bit for bit (same machine, across a refactor)")
    g.add_argument("--check", action="store_true",
                   help="rerun and compare with the suite's file within the solver's error bound")
    ap.add_argument("--out", default=DATA, help=f"where --record writes [{DATA}]")
    ap.add_argument("names", nargs="*", help="only these cases")
    a = ap.parse_args(argv)
    sys.path.insert(0, ROOT)
    if a.record:
        res = compute(a.names or None)
        with open(a.out, "w") as f:
            json.dump(res, f, indent=0, sort_keys=True)
        print(f"recorded {len(res)} cases in {a.out}")
        return 0
    with open(a.compare or DATA) as f:
        ref = json.load(f)
    os.chdir(ROOT)
    bad = 0
    for name in sorted(ref):
        if a.names and name not in a.names:
            continue
        diff, rtol, worst = check_case(name, ref[name], exact=bool(a.compare))
        how = "bit for bit" if rtol is None else f"rtol {rtol:.3g}, largest difference {worst:.2g} of allowed"
        print(f"{name:40s} {'ok' if not diff else f'{len(diff)} differ'}  ({how})"
              + (f"  e.g. {list(diff.items())[:2]}" if diff else ""))
        bad += bool(diff)
    print("all agree" if not bad else f"{bad} case(s) differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
