"""Sweep grid values as the user wrote them (issue 18): a range point is its
exact value rounded once, never two points merged; files written with the old
numpy.linspace values still resume."""
import math
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from granmc.cli import main
from granmc.errors import InputError
from granmc.sweeps.engine import run_sweep
from granmc.sweeps.grid import Sweep, legacy_digests, parse_spec
from granmc.sweeps.store import SweepMismatchError, read_rows

COUETTE = ["--base", "couette", "--alpha", "0,1", "--L", "20", "--U", "5", "--Q", "0", "--N", "1",
           "--quiet", "--workers", "1"]


def test_values_as_written():
    assert parse_spec("nu", "0.1:0.2:3") == [0.1, 0.15, 0.2]            # linspace: 0.15000000000000002
    assert parse_spec("nu", "0.05:0.25:5") == [0.05, 0.1, 0.15, 0.2, 0.25]
    assert parse_spec("e", "0.7:0.95:6") == [0.7, 0.75, 0.8, 0.85, 0.9, 0.95]
    assert parse_spec("T", "log:1e-3:1e3:7") == [1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1e3]
    assert parse_spec("U", "0.3:0.1:3") == [0.3, 0.2, 0.1]             # descending
    assert parse_spec("nu", "0:1:4") == [0.0, 1 / 3, 2 / 3, 1.0]       # no short decimal: nearest double
    assert parse_spec("T", "log:2:32:5") == [2.0, 4.0, 8.0, 16.0, 32.0]   # geomspace: 7.999999999999999
    assert parse_spec("T", "log:1:10:3")[1] == math.sqrt(10)           # irrational: nearest double
    assert parse_spec("points", "11:31:3", int) == [11, 21, 31]
    assert [repr(v) for v in parse_spec("nu", "0.1:0.2:3")] == ["0.1", "0.15", "0.2"]


@settings(max_examples=200, deadline=None)
@given(st.integers(-10**6, 10**6), st.integers(1, 10**4), st.integers(2, 60), st.integers(0, 6))
def test_property_short_decimal_points_are_stored_as_that_decimal(i0, step, n, d):
    """a = i0 10^-d and step s 10^-d: every point (i0 + k s) 10^-d is a short
    decimal; its stored double prints as exactly that decimal."""
    a = Decimal(i0).scaleb(-d)
    b = Decimal(i0 + (n - 1) * step).scaleb(-d)
    vals = parse_spec("x", f"{a}:{b}:{n}")
    assert len(vals) == n and len(set(vals)) == n
    for k, v in enumerate(vals):
        assert Decimal(repr(v)) == Decimal(i0 + k * step).scaleb(-d)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.integers(2, 50))
@example(0.0, 5e-324, 3)          # points closer than a double's resolution: refused
def test_property_nearest_double_and_close_to_linspace(a, b, n):
    """Each point is the double nearest to a + k(b-a)/(n-1) (exact rational of
    the texts), both ends are the ends as written, and it is within a few
    ulps of numpy.linspace (so nothing but the last bits changed)."""
    if a == b:
        return
    ta, tb = repr(a), repr(b)
    fa, fb = Fraction(ta), Fraction(tb)
    exact = [float(fa + k * (fb - fa) / (n - 1)) for k in range(n)]
    if len(set(exact)) < n:
        # e.g. 0.0:5e-324:3 (found by hypothesis): two points round to one double,
        # which parse_spec refuses, naming the spec, instead of repeating a point
        with pytest.raises(InputError, match="closer than the resolution of a double"):
            parse_spec("x", f"{ta}:{tb}:{n}")
        return
    vals = parse_spec("x", f"{ta}:{tb}:{n}")
    assert vals == exact
    assert vals[0] == float(ta) and vals[-1] == float(tb)
    lin = np.linspace(a, b, n)
    assert np.all(np.abs(np.array(vals) - lin) <= 4 * np.spacing(np.maximum(abs(a), abs(b))))


@settings(max_examples=100, deadline=None)
@given(st.floats(1e-6, 1e6), st.floats(1e-6, 1e6), st.integers(2, 40))
def test_property_log_points_nearest_double(a, b, n):
    """log:a:b:n point k is the double nearest to a (b/a)^(k/(n-1)), computed
    here by another route (a 60-digit power, not exp/ln)."""
    from decimal import localcontext
    if a == b:
        return
    vals = parse_spec("T", f"log:{a!r}:{b!r}:{n}")
    with localcontext() as ctx:
        ctx.prec = 60
        da, db = Decimal(repr(a)), Decimal(repr(b))
        ref = [float(da * (db / da) ** (Decimal(k) / (n - 1))) for k in range(n)]
    assert vals == ref


def test_points_never_merged():
    with pytest.raises(InputError, match="closer than the resolution"):
        parse_spec("nu", "1:1.0000000000000002:5")
    with pytest.raises(InputError, match="closer than the resolution"):
        parse_spec("T", "log:1:1.0000000000000002:5")


def test_legacy_digests():
    old = Sweep("couette", {"L": 20.0}, [("e", np.linspace(0.7, 0.95, 6).tolist()), ("alpha", [0.0, 1.0])])
    new = Sweep("couette", {"L": 20.0}, [("e", parse_spec("e", "0.7:0.95:6")), ("alpha", [0.0, 1.0])])
    assert old.digest != new.digest
    assert old.digest in legacy_digests(new.definition())
    assert new.digest not in legacy_digests(new.definition())
    clean = Sweep("couette", {"L": 20.0}, [("e", parse_spec("e", "0.6:0.9:4"))])    # linspace exact here
    assert legacy_digests(clean.definition()) == set()
    geo = Sweep("state", {}, [("T", np.geomspace(2, 32, 5).tolist())])       # 7.999999999999999
    assert geo.digest in legacy_digests(Sweep("state", {}, [("T", parse_spec("T", "log:2:32:5"))])
                                         .definition())


def _old_file(tmp_path, spec_e="0.7:0.95:6", drop=3):
    """A sweep file as the old code wrote it (numpy.linspace e values),
    interrupted ``drop`` rows before the end."""
    from granmc.cli.sweep import build_sweep
    out = tmp_path / "old.csv"
    new = build_sweep(["--e", spec_e, *COUETTE, "--out", str(out)])[0]
    a, b, n = (float(t) for t in spec_e.split(":"))
    axes = [(nm, np.linspace(a, b, int(n)).tolist() if nm == "e" else v) for nm, v in new.axes]
    old = Sweep(new.kind, new.base, axes, new.seed)
    run_sweep(old, str(out), workers=1, quiet=True)
    lines = out.read_text().splitlines(keepends=True)
    out.write_text("".join(lines[:-drop]))
    return out, old


@pytest.mark.slow
def test_old_unrounded_file_resumes(tmp_path, capsys):
    out, old = _old_file(tmp_path)
    before = read_rows(str(out))[1]
    assert any(r["e"] == "0.7999999999999999" for r in before)
    assert main(["sweep", "--e", "0.7:0.95:6", *COUETTE, "--out", str(out)]) == 0
    d, after = read_rows(str(out))
    assert sorted(int(r["point"]) for r in after) == list(range(12))
    assert all(r in after for r in before)                      # old rows kept as they were
    new_rows = [r for r in after if r not in before]
    assert len(new_rows) == 3 and all(r["e"] in ("0.9", "0.95") for r in new_rows)   # new rows rounded
    assert d == old.definition()                                # the header is the file's own
    # --where with the rounded value finds old and new rows alike
    assert main(["plot", str(out), "--x", "alpha", "--y", "S_over_N", "--where", "e=0.8",
                 "--out", str(tmp_path / "w.png")]) == 0
    assert "--where e=0.8: 2 of 12 rows" in capsys.readouterr().err


def test_old_file_of_another_sweep_still_refused(tmp_path, capsys):
    out, _ = _old_file(tmp_path)
    rc = main(["sweep", "--e", "0.7:0.9:6", *COUETTE, "--out", str(out)])
    assert rc == 2 and "different sweep" in capsys.readouterr().err


@pytest.mark.slow
def test_old_unrounded_parquet_file_is_recognised(tmp_path):
    pytest.importorskip("pyarrow", reason="the parquet extra (part of .[test]) is not installed")
    from granmc.cli.sweep import build_sweep
    out = tmp_path / "old.parquet"
    new = build_sweep(["--e", "0.7:0.95:6", *COUETTE, "--out", str(out)])[0]
    old = Sweep(new.kind, new.base, [(n, np.linspace(0.7, 0.95, 6).tolist() if n == "e" else v)
                                     for n, v in new.axes], new.seed)
    assert old.digest != new.digest
    run_sweep(old, str(out), workers=1, quiet=True)
    rep = run_sweep(new, str(out), workers=1, quiet=True)       # a rerun with today's values
    assert (rep.skipped, rep.computed) == (12, 0)
    other = Sweep(new.kind, dict(new.base, U=4.0), new.axes, new.seed)
    with pytest.raises(SweepMismatchError):
        run_sweep(other, str(out), workers=1, quiet=True)
