"""Bit identity across refactors: every recorded case gives the same numbers.

The cases and their numbers were recorded by ``scripts/record_cases.py
--record`` on the code before the one-spec refactor (issue 15).  Each case is
rerun in-process; every number recorded must come back identical (new keys
may be added to a result, none may change).
"""
import json
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import record_cases  # noqa: E402

with open(record_cases.DATA) as f:
    REF = json.load(f)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(REF))
def test_recorded_case_is_bit_identical(name, monkeypatch):
    monkeypatch.chdir(ROOT)
    ref = REF[name]
    if "table" in ref:
        rc, table = record_cases.run_sweep_case(ref["argv"][1:])
        assert rc == ref["rc"]
        cols = ref["table"]["columns"]
        idx = [table["columns"].index(c) for c in cols]
        assert [[r[i] for i in idx] for r in table["rows"]] == ref["table"]["rows"]
        return
    rc, nums = record_cases.run_case(ref["argv"])
    assert rc == ref["rc"]
    missing = sorted(set(ref["numbers"]) - set(nums))
    assert not missing, f"numbers no longer reported: {missing[:5]}"
    diff = {k: (v, nums[k]) for k, v in ref["numbers"].items() if nums[k] != v}
    assert not diff, f"{len(diff)} numbers changed, e.g. {list(diff.items())[:3]}"
