"""Mutation pass: plant one-line bugs, one at a time, in a scratch copy of the
tree and check that the named tests fail.  Not part of the test suite.

    /work/venv/bin/python scripts/mutation_pass.py            # every mutant
    /work/venv/bin/python scripts/mutation_pass.py M08 M16    # some
    /work/venv/bin/python scripts/mutation_pass.py --list

Each mutant is (id, file, original text, mutated text, tests).  The original
text must occur exactly once in the file (``line`` disambiguates otherwise), so
a mutant that no longer applies is reported as STALE instead of silently
testing nothing.  The copy is made at one fixed path with the file times
preserved, so the numba cache (NUMBA_CACHE_DIR, kept per path and source time)
is reused for mutants of pure-Python files; a mutant of a file with jitted
functions gets a fresh cache, because numba does not notice that a kernel
inlined from another file changed.  The table printed at the end is the one
recorded in docs/mutation.md.

Hypothesis runs without its shrink phase here (GRANMC_NO_SHRINK=1): the
failing example is the same, only not minimised (shrinking a planted bug
took minutes).  Every catching test uses fixed seeds (or ``derandomize=True``), so a catch is
deterministic; ``--repeat 2`` reruns each mutant to confirm.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WORK = Path("/tmp/granmc_mutation_work")
SHARED_CACHE = Path("/tmp/granmc_mutation_numba_cache")
PY = sys.executable

PROP_E = "tests/test_estimator_properties.py"

# id, file, original, mutated, tests, what it models, line (only when needed)
QMC = "granmc/integrals/qmc.py"
SOBOL = "granmc/integrals/sobol.py"       # split from qmc.py
SPECIAL = "granmc/integrals/special.py"
ENGINE = "granmc/integrals/engine.py"     # chunked sums, SEs, stop rule: split from estimator.py
TQMC = "tests/test_qmc.py"
MUTANTS = [
    ("M01", "granmc/theory/collision.py", "j = 0.5 * (1.0 + e) * gn\n", "j = 0.5 * (1.0 + e * e) * gn\n",
     ["tests/test_collision.py", PROP_E + "::test_estimate_agrees_with_closed_forms"],
     "collision rule (5)-(6): wrong impulse", None),
    ("M02", "granmc/theory/f2.py", "w -= alpha / SQRT_PI * kLk + 0.5 * xLk", "w -= alpha / SQRT_PI * kLk + 0.25 * xLk",
     [PROP_E + "::test_estimate_agrees_with_closed_forms"], "f2 weight (38): grad-u term halved", None),
    ("M03", "granmc/integrals/samplers.py", "fo = -(ai * k[i] * k[j] * (Lam[i, j] + Lam[j, i])",
     "fo = -(ai * k[i] * k[j] * (Lam[i, j] - Lam[j, i])",
     [PROP_E + "::test_estimate_agrees_with_closed_forms"], "symmetrised weight: wrong sign of Lam_ji", None),
    ("M04", "granmc/theory/closed_forms.py", "mu = k * (2.0 + st.alpha) / 5.0", "mu = k * (2.0 + st.alpha) / 4.0",
     ["tests/test_state_properties.py::test_closed_forms_whole_domain_against_mpmath"],
     "closed form (42): viscosity factor", None),
    ("M05", "granmc/theory/closed_forms.py", "k * st.T / st.sigma**2,", "k * st.T / st.sigma,",
     ["tests/test_state_properties.py::test_closed_forms_whole_domain_against_mpmath"],
     "closed form (40): sigma power of gamma0", None),
    ("M06", "granmc/theory/g0.py", "return (1.0 - 0.5 * nu) / (1.0 - nu) ** 3",
     "return (1.0 - 0.5 * nu) / (1.0 - nu) ** 2",
     ["tests/test_state_properties.py::test_closed_forms_whole_domain_against_mpmath"],
     "g0 (10), Carnahan-Starling: exponent", None),
    ("M07", "granmc/theory/f2.py", "T15 = T * math.sqrt(T)", "T15 = T * T",
     [PROP_E + "::test_estimate_agrees_with_closed_forms"], "f2 scale factor: T^(3/2) -> T^2", None),
    ("M08", "granmc/integrals/rng.py", "spawn_key=(start + i,)", "spawn_key=(start,)",
     ["tests/test_rng.py::test_chunk_states_are_the_spawned_seed_sequences"],
     "RNG: chunks of one call share a stream", None),
    ("M09", "granmc/integrals/rng.py", "xx = -_INV_R * math.log1p(-_uniform(rng))",
     "xx = -0.5 * _INV_R * math.log1p(-_uniform(rng))",
     ["tests/test_rng.py", "tests/test_rng.py::test_ziggurat_tail_is_the_normal_tail"],
     "ziggurat: tail beyond R too short", None),
    ("M10", "granmc/integrals/rng.py", ">> np.uint64(11)) * (1.0 / 9007199254740992.0)",
     ">> np.uint64(12)) * (1.0 / 9007199254740992.0)",
     ["tests/test_rng.py"], "uniform: 52 bits on [0, 1/2)", None),
    ("M11", SOBOL, "return np.random.SeedSequence(seed, spawn_key=(r,))",
     "return np.random.SeedSequence(seed, spawn_key=(0,))",
     ["tests/test_estimator.py::test_stderr_matches_spread_of_independent_seeds"],
     "RQMC: every scrambling the same stream", None),
    ("M12", ENGINE, "return mean, np.sqrt(var / n)", "return mean, 1.5 * np.sqrt(var / n)",
     ["tests/test_estimator.py::test_stderr_matches_spread_of_independent_seeds"], "SE bloated x1.5", None),
    ("M13", ENGINE, "return mean, np.sqrt(var / n)", "return mean, np.sqrt(var / (2 * n))",
     ["tests/test_estimator.py::test_stderr_matches_spread_of_independent_seeds"], "SE shrunk /sqrt(2)", None),
    ("M14", ENGINE, "var = var + se * se", "var = var + se",
     ["tests/test_estimator.py::test_stderr_matches_spread_of_independent_seeds"],
     "combination of terms: SEs added, not variances", None),
    ("M15", ENGINE, "        v = v + m\n", "        v = m\n",
     [PROP_E + "::test_estimate_agrees_with_closed_forms"],
     "combination of terms: only the last term kept", None),
    ("M16", ENGINE, "if rtol is not None and rel <= rtol:",
     "if rtol is not None and rel <= 2 * rtol:",
     ["tests/test_estimator.py::test_stop_rule_function", "tests/test_estimator.py::test_rtol_stop_rule"], "stop rule at 2 rtol", None),
    ("M17", "granmc/integrals/estimator.py", "    d = v - cf\n", "    d = cf - v\n",
     ["tests/test_estimator.py::test_z_scores_are_mc_minus_closed_over_se"], "z-score sign", None),
    ("M18", "granmc/integrals/qmc.py", "est.std(axis=0, ddof=1) / math.sqrt(self.n_scramble)",
     "est.std(axis=0, ddof=1) / self.n_scramble",
     ["tests/test_estimator.py::test_stderr_matches_spread_of_independent_seeds"], "RQMC SE / n instead of / sqrt(n)", None),
    ("M19", ENGINE, "chunk_states(self.seed, self.stream + self.nchunks + g0, g1 - g0)",
     "chunk_states(self.seed, self.stream + g0, g1 - g0)",
     ["tests/test_estimator.py::test_plain_estimate_continues_the_stream_sequence",
      "tests/test_estimator.py::test_estimate_streams_distinct_across_batches_and_terms",
      "tests/test_engine.py"],
     "RNG: every batch restarts the same streams", None),
    ("M20", "granmc/cli/estimate.py", 'grad_T=parse_vector("--grad-T", a.grad_T)',
     'grad_T=parse_vector("--grad-T", a.grad_nu)',
     ["tests/test_cli.py::test_cli_every_state_flag_arrives_in_inputs", "tests/test_cli.py::test_cli_nonzero_q_matches_its_closed_form"],
     "CLI: --grad-T reads --grad-nu", None),
    ("M21", "granmc/cli/estimate.py", "L[0, 2] = a.shear", "L[2, 0] = a.shear",
     ["tests/test_cli.py::test_cli_grad_nu_arrives_in_inputs_with_the_exact_f2"], "CLI: --shear in the wrong entry", None),
    ("M22", "granmc/cli/estimate.py", "sigma=a.sigma, m=a.mass,", "sigma=a.sigma, m=a.sigma,",
     ["tests/test_cli.py::test_cli_every_state_flag_arrives_in_inputs"], "CLI: --mass ignored", None),
    ("M23", "granmc/cli/__init__.py", "        return EXIT_BUG\n", "        return EXIT_USAGE\n",
     ["tests/test_cli.py::test_bugs_are_not_bad_input"], "CLI: a bug reported as bad input (exit 2)", None),
    ("M24", "granmc/integrals/rng.py", "neg = (r & np.uint64(1)) != 0", "neg = (r & np.uint64(3)) == 3",
     ["tests/test_rng.py"], "ziggurat: sign bit biased (3/4 positive)", None),
    ("M25", "granmc/integrals/samplers.py", "s1 = math.sqrt(1.0 - 0.5 * kt)", "s1 = math.sqrt(1.0 + 0.5 * kt)",
     ["tests/test_f2.py"], "exact f2 (37): T at particle 1 on the wrong side", None),
    # stop 7 (the command-line speed work): the rqmc tables, chi5 table, sin/cos, tally, map, validity
    ("M26", SOBOL, "spawn_key=(r, 0))))", "spawn_key=(r,))))", [TQMC],
     "rqmc: scrambling drawn from the wrong child seed sequence", None),
    ("M27", SOBOL, "m[:, :, np.arange(BITS), np.arange(BITS)] = 1.0",
     "m[:, :, np.arange(BITS), np.arange(BITS)] = 0.0", [TQMC], "rqmc: LMS matrix singular", None),
    ("M28", SPECIAL, "+ 0.5 * x2 * h * h * _D2_TAB[j])", "+ 0.25 * x2 * h * h * _D2_TAB[j])", [TQMC],
     "chi5 table: wrong quintic basis weight", None),
    ("M29", SPECIAL, "target = np.where(upper, log_ndtr(-z), log_ndtr(z))",
     "target = np.where(upper, np.log1p(-np.exp(log_ndtr(z))), log_ndtr(z))", [TQMC],
     "chi5 table: upper nodes from the rounded Phi(z)", None),
    ("M30", QMC, "_count(rate, weight_38_kernel(", "_count(1.0, weight_38_kernel(", [TQMC],
     "rqmc tally: negative weights not rate-weighted", None),
    ("M31", QMC, "self._count = not (has_T and not use_T)", "self._count = True", [TQMC],
     "rqmc tally: W tallied without xibar", None),
    ("M32", QMC, "self._shift2 = np.ascontiguousarray(shift2[:, self._dims])",
     "self._shift2 = np.ascontiguousarray(shift2)", [TQMC],
     "rqmc: direction numbers permuted, shift not", None),
    ("M33", QMC, "self._negs += sums[b, NOUT:]", "self._negs = sums[b, NOUT:]", [TQMC],
     "rqmc tally: only the last block counted", None),
    ("M34", "granmc/theory/validity.py", "i = int(np.flatnonzero(v >= top - 1e-12 * abs(top))[0])",
     "i = int(np.nanargmax(v))", ["tests/test_validity.py"],
     "validity: mirror-point tie decided by rounding", None),
    ("M35", SPECIAL, "cos_v = -cos_v if ((n + 1) & 2) else cos_v", "cos_v = -cos_v if (n & 2) else cos_v",
     [TQMC], "sincospi: cosine sign wrong in quadrants 1 and 3", None),
    ("M36", QMC, "h[2] = ct * k[2] - a * sh", "h[2] = ct * k[2] + a * sh", [TQMC],
     "spherical map: h about k in a wrong (non-orthonormal) frame", None),
    # the Monte Carlo engine (granmc/integrals/engine.py), shared by the estimator and wall_mc
    ("M37", ENGINE, "        set_threads(self._prev)\n", "        set_threads(self.threads)\n",
     ["tests/test_engine.py", "tests/test_estimator.py::test_threads_are_restored_after_an_error"],
     "engine: the run's thread count not restored", None),
    ("M38", ENGINE, "                    self.tally += tallies[j]\n",
     "                    self.tally = tallies[j]\n", ["tests/test_engine.py"],
     "engine: only the last chunk's tally kept", None),
    ("M39", ENGINE, "* (n / max(n - 1, 1))", "* (n / max(n, 1))", ["tests/test_engine.py"],
     "engine: SE from the biased variance (ddof 0)", None),
]


def _apply(path: Path, old: str, new: str, line) -> str | None:
    text = path.read_text()
    n = text.count(old)
    if n == 1:
        path.write_text(text.replace(old, new))
        return None
    if n > 1 and line:
        lines = text.splitlines(keepends=True)
        if old.strip() in lines[line - 1]:
            lines[line - 1] = lines[line - 1].replace(old.strip(), new.strip())
            path.write_text("".join(lines))
            return None
    return f"original text found {n} times"


def _copy():
    if WORK.exists():
        shutil.rmtree(WORK)
    ign = shutil.ignore_patterns(".git", "__pycache__", ".hypothesis", ".pytest_cache", "*.png")
    shutil.copytree(ROOT, WORK, ignore=ign, copy_function=shutil.copy2)


def run_one(m, repeat=1):
    mid, rel, old, new, tests, what, line = m
    _copy()
    target = WORK / rel
    err = _apply(target, old, new, line)
    if err:
        return dict(id=mid, status="STALE", detail=err, seconds=0.0, deterministic="-")
    jitted = "@jit" in target.read_text()
    cache = WORK / ".numba_cache" if jitted else SHARED_CACHE
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(WORK), GRANMC_NO_SHRINK="1")
    results = []
    t0 = time.perf_counter()
    for _ in range(repeat):
        p = subprocess.run([PY, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider", *tests],
                           cwd=WORK, env=env, capture_output=True, text=True)
        failed = re.findall(r"^FAILED (\S+)", p.stdout, re.M)
        results.append((p.returncode, failed[0] if failed else ""))
    caught = all(rc == 1 for rc, _ in results)
    status = "caught" if caught else ("SURVIVED" if all(rc == 0 for rc, _ in results) else "ERROR")
    det = "yes" if len({r for r in results}) == 1 and caught else ("?" if repeat == 1 else "no")
    return dict(id=mid, status=status, detail=results[0][1] or p.stdout[-300:], seconds=time.perf_counter() - t0,
                deterministic=det if repeat > 1 else "by construction")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ids", nargs="*")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args(argv)
    todo = [m for m in MUTANTS if not a.ids or m[0] in a.ids]
    if a.list:
        for m in todo:
            print(f"{m[0]}  {m[1]}: {m[2].strip()!r} -> {m[3].strip()!r}  [{m[5]}]")
        return 0
    rows = []
    for m in todo:
        r = run_one(m, a.repeat)
        rows.append((m, r))
        print(f"{r['id']} {r['status']:<8} {r['seconds']:6.1f}s  {r['detail']}", flush=True)
    print("\n| id | mutant (file: change) | models | caught by | deterministic |")
    print("|---|---|---|---|---|")
    for m, r in rows:
        print(f"| {m[0]} | `{m[1]}`: `{m[2].strip()}` -> `{m[3].strip()}` | {m[5]} | "
              f"{r['status']}: `{r['detail']}` | {r['deterministic']} |")
    return 0 if all(r["status"] == "caught" for _, r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
