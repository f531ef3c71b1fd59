"""Ctrl-C stops a long estimate within about a second.

Real processes: a subprocess runs an estimate far too large to finish
(10^9-10^10 samples), gets SIGINT a few seconds into the sampling, and must
stop: ``KeyboardInterrupt`` out of ``estimate`` within 1 s, status 130 within
2 s plus what the interpreter needs to exit after loading numba (measured here:
1.2-1.9 s on a loaded 2-core machine for a process that only runs a trivial
numba function, none of it granmc's).  Before the runs were cut into
kernel calls (granmc.integrals.estimator.GROUP_CHUNKS) the numba kernel held
the process to the end: ~2 minutes for 10^9 tilted samples on 2 cores.
"""
from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import granmc as g

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
STATE = "dict(nu=0.3, e=0.8, alpha=1.0, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]])"
# the library: KeyboardInterrupt out of estimate, mapped to 130 as a shell does
SCRIPT = f"""
import sys, time, granmc as g
ticks = []
def tick(done, total):
    ticks.append(time.time())
    if len(ticks) == 1:
        print("sampling", flush=True)
try:
    g.estimate(g.FlowState(**{STATE}), {{kw}}, progress=tick)
except KeyboardInterrupt:
    # the longest kernel call between progress ticks: an interrupt waits for the call it lands in
    gap = max((b - a for a, b in zip(ticks, ticks[1:])), default=0.0)
    print("caught", time.time(), gap, flush=True)
    sys.exit(130)
sys.exit(0)
"""
BASELINE = """
import time, numba
@numba.njit
def f(x):
    return x + 1
f(1)
print("end", time.time(), flush=True)
"""


def _default_sigint():
    # a child of a job started in the background without job control inherits
    # SIGINT ignored (POSIX), and Python then installs no KeyboardInterrupt
    # handler: give the child the default disposition, as a terminal would
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _interrupt(cmd, wait_for_line: bool, after: float = 3.0):
    """(status, seconds from SIGINT to the "caught" line or None, to exit)."""
    p = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, preexec_fn=_default_sigint)
    try:
        if wait_for_line:
            # the first progress tick: sampling has begun, and a kernel call has
            # returned to Python (a run that never returns never ticks)
            ready, _, _ = select.select([p.stdout], [], [], 120)
            assert ready, "no progress tick within 120 s: the run does not return to Python"
            line = p.stdout.readline()
            assert line.strip() == "sampling", (line, p.stderr.read())
        time.sleep(after)
        assert p.poll() is None, "finished before the interrupt: the run is not large enough"
        t0 = time.time()
        p.send_signal(signal.SIGINT)
        caught = ""
        if wait_for_line:
            ready, _, _ = select.select([p.stdout], [], [], 60)
            assert ready, "no 'caught' line within 60 s of SIGINT: the run ignored the interrupt"
            caught = p.stdout.readline()
        rc = p.wait(timeout=60)
        dt = time.time() - t0
    finally:
        if p.poll() is None:
            p.kill()
    tc = float(caught.split()[1]) - t0 if caught.startswith("caught") else None
    gap = float(caught.split()[2]) if caught.startswith("caught") else None
    return rc, (tc, gap), dt


@pytest.fixture(scope="module")
def exit_seconds():
    """Seconds a process that has loaded numba needs to exit (the baseline)."""
    out = []
    for _ in range(2):
        p = subprocess.run([sys.executable, "-c", BASELINE], capture_output=True, text=True,
                           env=ENV, check=True)
        out.append(time.time() - float(p.stdout.split()[1]))
    return max(out)


@pytest.fixture(scope="module", autouse=True)
def warm_cache():
    # compile (or load) the kernels in numba's cache first, so the subprocesses
    # start sampling at once
    st = g.FlowState(nu=0.3, e=0.8, alpha=1.0, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]])
    for s in ("tilted", "plain", "rqmc"):
        g.estimate(st, sampler=s, samples=1 << 16)


@pytest.mark.slow
@pytest.mark.parametrize("kw", ["sampler='tilted', samples=10**10",
                                "sampler='plain', samples=10**10",
                                "sampler='linear-response', samples=10**10",
                                "sampler='rqmc', rtol=1e-9, max_samples=16 << 26",
                                "sampler='tilted', rtol=1e-9"])
def test_library_estimate_stops_on_sigint(kw, exit_seconds):
    rc, (tc, gap), dt = _interrupt([sys.executable, "-c", SCRIPT.replace("{kw}", kw)], True)
    assert rc == 130
    # within a second, or, on a machine so loaded that one kernel call takes longer,
    # within twice the longest call seen (the interrupt is taken between calls)
    assert tc is not None and tc < max(1.0, 2.0 * gap), \
        f"KeyboardInterrupt {tc} s after SIGINT (kernel calls up to {gap:.2f} s)"
    assert dt < 2.0 + exit_seconds, f"exited {dt:.2f} s after SIGINT (exit alone {exit_seconds:.2f})"


@pytest.mark.slow
def test_cli_estimate_stops_on_sigint(exit_seconds):
    # the reported command (``granmc estimate ... --samples 1e9``, 123 s after Ctrl-C once), 7 s in
    cmd = [sys.executable, "-m", "granmc", "estimate", "--nu", "0.3", "--e", "0.8", "--shear", "0.2",
           "--samples", "1e9"]
    rc, _, dt = _interrupt(cmd, wait_for_line=False, after=7.0)
    assert rc == 130
    assert dt < 2.0 + exit_seconds, f"exited {dt:.2f} s after SIGINT (exit alone {exit_seconds:.2f})"


@pytest.mark.slow
@pytest.mark.parametrize("after", [0.8, 2.0, 3.5])
def test_cli_sweep_one_worker_stops_cleanly_on_sigint(after, tmp_path):
    """Ctrl-C in ``granmc sweep --workers 1`` at any moment (starting up, between points,
    inside a point): status 130 and the one line 'granmc: interrupted' on stderr (no
    'Exception ignored in threading' block), and every finished row stays in the file."""
    out = tmp_path / "s.csv"
    cmd = [sys.executable, "-m", "granmc", "sweep", "--nu", "0.1,0.2,0.3,0.4,0.5", "--e",
           "0.7,0.8,0.9", "--samples", "2e7", "--out", str(out), "--workers", "1"]
    p = subprocess.Popen(cmd, cwd=tmp_path, env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    time.sleep(after)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert err.strip().splitlines() == ["granmc: interrupted"], err
    if out.exists():                     # rows written before the interrupt are whole
        import csv
        rows = list(csv.reader(ln for ln in out.read_text().splitlines() if not ln.startswith("#")))
        assert all(len(r) == len(rows[0]) for r in rows), rows
