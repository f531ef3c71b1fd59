"""scripts/error_budget.py: each finished point survives a kill -9, a rerun
resumes without repeating it, and the table reads the file."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "scripts", "error_budget.py")


@pytest.mark.slow
def test_kill_and_resume(tmp_path):
    out = tmp_path / "budget.jsonl"
    argv = [sys.executable, SCRIPT, "--out", str(out), "--quick", "--nu", "0.3", "--e", "0.7,0.9"]
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    t0 = time.time()
    while time.time() - t0 < 120 and not (out.exists() and out.read_text().count("\n") >= 1):
        time.sleep(0.05)
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    first = [json.loads(x) for x in out.read_text().splitlines() if x.strip()]
    assert len(first) == 1, "the kill came after the first point and before the second"
    done = subprocess.run(argv, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "1 points already" in done.stderr
    rows = [json.loads(x) for x in out.read_text().splitlines() if x.strip()]
    assert sorted((r["nu"], r["e"]) for r in rows) == [(0.3, 0.7), (0.3, 0.9)]
    assert rows[0] == first[0]                       # the finished point was not redone
    tab = subprocess.run([sys.executable, SCRIPT, "--table", str(out)], capture_output=True,
                         text=True, cwd=ROOT, timeout=60)
    assert tab.returncode == 0 and tab.stdout.count("\n| 0.3 |") == 2


def test_strong_inelastic_table_in_the_docs_is_the_scripts():
    """docs/dsmc.md's closure table is what the script prints from docs/error_budget.jsonl,
    and the stored Lun predictions equal the recomputed ones (the recomputation is sound)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("error_budget", SCRIPT)
    eb = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(eb)
    rows = eb.load(os.path.join(ROOT, "docs", "error_budget.jsonl"))
    for d in rows:
        p = eb._prediction("lun", d)
        assert p.T == pytest.approx(d["closures"]["lun"]["T"], rel=1e-9)
        assert p.S_over_N == pytest.approx(d["closures"]["lun"]["S_over_N"], rel=1e-9)
    text = open(os.path.join(ROOT, "docs", "dsmc.md")).read()
    start = text.index("<!-- STRONG_INELASTIC_TABLE")
    body = text[text.index("\n", start) + 1:text.index("<!-- /STRONG_INELASTIC_TABLE -->")].strip()
    assert body == eb.closure_table(rows).strip()
