"""Chunked (interruptible) runs change no number.

``tests/data/estimate_reference.json`` holds what every sampler returned for
fixed seeds *before* long runs were cut into kernel calls that return to Python
(recorded by ``tests/data/make_estimate_reference.py`` from that code).  Here
the same cases run with one chunk per kernel call (rqmc: one block of every
scrambling per call), the finest cut there is, and with the default cut; every
value, standard error, sample count and tally must be the same bits.
"""
from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import pytest

from granmc.integrals import estimator as est_mod
from granmc.integrals import qmc

DATA = Path(__file__).parent / "data"
sys.path.insert(0, str(DATA))
import make_estimate_reference as ref  # noqa: E402

REF = json.loads((DATA / "estimate_reference.json").read_text())


@pytest.fixture(params=["finest", "default"])
def cut(request, monkeypatch):
    if request.param == "finest":
        monkeypatch.setattr(est_mod, "GROUP_CHUNKS", 1)
        monkeypatch.setattr(est_mod, "THREAD_CHUNKS", 1)
        monkeypatch.setattr(qmc, "GROUP_POINTS", 1)
    return request.param


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ref.CASES))
def test_same_bits_as_before_chunking(name, cut):
    calls = []
    st, kw = ref.CASES[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import granmc as g
        e = g.estimate(g.FlowState(**st), **kw, progress=lambda d, t: calls.append(d))
    assert ref.record(e) == REF[name]
    if cut == "finest":
        # really cut: a call per chunk and thread (per block of every scrambling for rqmc)
        assert len(calls) >= 3
    # progress counts every sample of the result, in order
    assert calls == sorted(calls) and calls[-1] == e.samples
