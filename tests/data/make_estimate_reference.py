"""Record the estimator's numbers for fixed seeds (tests/test_estimate_bitident.py).

Run once, with the code *before* the chunked (interruptible) runs were
introduced, to freeze what every sampler returned; the test then demands the
same bits.  Usage: python tests/data/make_estimate_reference.py [out.json]
"""
import json
import sys


import granmc as g

CH = 1 << 15
STATE = dict(nu=0.3, e=0.8, alpha=1.0, grad_u=[[0, 0, 0.2], [0, 0, 0], [0, 0, 0]],
             grad_T=[0, 0, 0.1])
EXACT = dict(STATE, grad_nu=[0, 0, 0.05])
N = 5 * CH + 777
CASES = {
    "plain": (STATE, dict(sampler="plain", samples=N, seed=7)),
    "importance": (STATE, dict(sampler="importance", samples=N, seed=7)),
    "symmetric": (STATE, dict(sampler="symmetric", samples=N, seed=7)),
    "tilted": (STATE, dict(sampler="tilted", samples=N, seed=7)),
    "linear-response": (STATE, dict(sampler="linear-response", samples=N, seed=7)),
    "rqmc": (STATE, dict(sampler="rqmc", samples=16 << 14, seed=7)),
    "exact": (EXACT, dict(sampler="plain", f2="exact", samples=N, seed=7)),
    "tilted-rtol": (STATE, dict(sampler="tilted", rtol=4e-3, seed=3)),
    "linear-response-rtol": (STATE, dict(sampler="linear-response", rtol=5e-3, seed=3)),
    "rqmc-rtol": (STATE, dict(sampler="rqmc", rtol=1e-3, seed=3)),
    "tilted-P_xz": (STATE, dict(sampler="tilted", samples=N, seed=11, outputs=["P_xz"])),
}


def record(est) -> dict:
    d = {"samples": int(est.samples),
         "negative_weight_fraction": float(est.negative_weight_fraction).hex(),
         "rel_stderr": float(est.rel_stderr).hex()}
    v, se, _ = est.flat()
    d["values"] = [float(x).hex() for x in v]
    d["stderrs"] = [float(x).hex() for x in se]
    return d


def run(name):
    st, kw = CASES[name]
    return g.estimate(g.FlowState(**st), **kw)


if __name__ == "__main__":
    import warnings
    warnings.simplefilter("ignore")
    out = {name: record(run(name)) for name in CASES}
    path = sys.argv[1] if len(sys.argv) > 1 else "tests/data/estimate_reference.json"
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    print("wrote", path, {k: v["samples"] for k, v in out.items()})
