"""The result protocol (granmc.results, granmc.errors.WarningRecord): every
result (estimate, quadrature reference, closed form) has the same components,
stderr and JSON form."""
import json

import numpy as np

import granmc as g
from granmc.errors import WarningRecord
from granmc.results import OUTPUT_NAMES
from granmc.theory.validity import VALIDITY_CODES

from conftest import state


def _own(ws):
    """The estimator's own records: the validity report (dense, dilute,
    strong-gradient) is tested in tests/test_validity.py."""
    return [w for w in ws if (w["code"] if isinstance(w, dict) else w.code) not in VALIDITY_CODES]


# ----------------------------------------------------------------- result protocol
def _check_protocol(r, stderr_is_none):
    comps = r.components()
    assert tuple(comps) == OUTPUT_NAMES
    for name, (v, se) in comps.items():
        assert np.isfinite(v)
        assert (se is None) if stderr_is_none else (np.isfinite(se) and se >= 0)
    d = r.to_dict()
    assert _own(d["warnings"]) == [] and d["inputs"] == r.inputs
    assert d["inputs"]["g0"] == "carnahan-starling"
    json.dumps(d, allow_nan=False)
    return comps


def test_result_protocol_estimate_quadrature_closed_form():
    st = state("mixed")
    r = g.estimate(st, samples=50_000, seed=2)
    comps = _check_protocol(r, False)
    assert comps["P_xz"] == (r.P[0, 2], r.P_stderr[0, 2]) and comps["gamma"][1] == r.gamma_stderr
    q = g.reference(st)
    comps = _check_protocol(q, False)
    assert comps["q_z"][0] == q.q[2]
    cf = g.closed_form(st)
    comps = _check_protocol(cf, True)
    assert comps["P_yz"][0] == cf.P[1, 2]
    # the quadrature error is per component now
    assert len(q.to_dict()["error"]) == 10


def test_warning_record_dict():
    d = WarningRecord("x", "m", value=float("inf"), limit=2.0).to_dict()
    assert d == {"code": "x", "message": "m", "value": None, "limit": 2.0}
