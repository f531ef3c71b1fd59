"""The estimator's caps and its printed output: max_samples is
honoured by rqmc's doubling, unrequested outputs are named, inputs use the
flags' names."""
import json

import granmc as g
from granmc.cli import main


def test_rqmc_never_passes_max_samples():
    st = g.FlowState.simple_shear(nu=0.3, e=0.8, G=0.2)
    r = g.estimate(st, rtol=1e-6, max_samples=1_000_000, sampler="rqmc", seed=1)
    assert r.samples <= 1_000_000 and r.stop_reason == "max_samples" and not r.converged
    assert [w.code for w in r.warnings].count("not-converged") == 1


def test_table_names_unrequested_outputs(capsys):
    assert main(["estimate", "--shear", "0.1", "--outputs", "P_xz", "--samples", "4e4"]) == 0
    out = capsys.readouterr().out
    rows = {ln.split()[0]: ln for ln in out.splitlines()[1:11]}
    assert "not requested" in rows["P_xx"] and "nan" not in out
    assert "not requested" not in rows["P_xz"]


def test_json_inputs_use_the_flag_names(capsys):
    assert main(["estimate", "--mass", "0.5", "--samples", "4e4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["inputs"]["mass"] == 0.5 and "m" not in d["inputs"]
