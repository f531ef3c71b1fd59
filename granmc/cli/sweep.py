"""``granmc sweep``: a parameter study, resumable, local or on a Dask cluster.

::

    granmc sweep [SCENE.toml] [--base state|couette] [--PARAM SPEC ...] --out FILE
                 [--workers K] [--scheduler ADDRESS] [--seed S] [--threads N] [--quiet]

The base parameters are the flags of ``granmc estimate`` (``--base state``, the
default) or of ``granmc couette`` (``--base couette``), or the keys of a scene
file.  Any scalar one takes a SPEC (``a:b:n``, ``log:a:b:n``, ``a,b,c``; see
:mod:`granmc.sweeps.grid`); one value fixes it.  Gradient entries:
``--grad-u.xz``, ``--grad-T.z``, ``--grad-nu.x``.
"""
from __future__ import annotations

import argparse
import difflib
import os
import sys

from .common import UsageError

__all__ = ["register", "run", "parse_sweep_args", "build_sweep"]

_OWN = {"--out": "out", "--workers": "workers", "--scheduler": "scheduler", "--seed": "seed",
        "--base": "base", "--threads": "threads"}
_SWITCHES = {"--quiet": "quiet", "-q": "quiet", "--help": "help", "-h": "help"}

USAGE = ("usage: granmc sweep [SCENE.toml] [--base state|couette] [--PARAM SPEC ...] --out FILE "
         "[--workers K] [--scheduler ADDRESS] [--seed S] [--threads N] [--quiet]")


def register(sub) -> None:
    # The flags depend on the base kind (and on a scene file), so the sweep parses its
    # own argument list (parse_sweep_args): everything after "sweep" reaches run().
    p = sub.add_parser("sweep", add_help=False, prefix_chars="\0",
                       help="parameter sweep of estimate/couette (or a scene), resumable, local or Dask")
    p.add_argument("argv", nargs=argparse.REMAINDER)
    p.set_defaults(func=run)


def parse_sweep_args(argv: list[str]) -> tuple[dict, list[tuple[str, str]], str | None]:
    """Split argv into (own options, [(flag, SPEC), ...] in order, scene path)."""
    own = {"out": None, "workers": None, "scheduler": None, "seed": None, "base": None,
           "threads": None, "quiet": False, "help": False}
    pairs, scene, seen = [], None, set()
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok.startswith("-") and not _is_number(tok):
            flag, eq, val = tok.partition("=")
            if flag in _SWITCHES:
                own[_SWITCHES[flag]] = True
                i += 1
                continue
            if not eq:
                if i + 1 >= len(argv) or argv[i + 1].startswith("--"):
                    raise UsageError(f"{flag} needs a value")
                val = argv[i + 1]
                i += 1
            if flag in seen:
                raise UsageError(f"{flag} is given twice")
            seen.add(flag)
            if flag in _OWN:
                own[_OWN[flag]] = val
            else:
                pairs.append((flag, val))
        elif scene is None:
            scene = tok
        else:
            raise UsageError(f"unexpected argument {tok!r} (one scene file at most)")
        i += 1
    return own, pairs, scene


def _is_number(tok: str) -> bool:
    try:
        float(tok)
        return True
    except ValueError:
        return False


def _int(flag, text, lo):
    from ..theory.state import check_int
    try:
        v = float(text)
    except ValueError:
        raise UsageError(f"{flag} must be an integer >= {lo}, got {text!r}") from None
    return check_int(flag.lstrip("-"), v, lo, accept_float=True)


def _base_from(own, scene):
    from ..sweeps import runners
    if scene is not None:
        if own["base"] is not None:
            raise UsageError("give either a scene file or --base, not both")
        if not os.path.isfile(scene):
            raise UsageError(f"scene file {scene!r} not found")
        kind, base, seed = runners.scene_base(scene)
        if seed is not None and own["seed"] is None:
            own["seed"] = str(seed)
        runner = runners.get(kind)
        return kind, runner, runner.parameters(), dict(base)
    kind = own["base"] or "state"
    runner = runners.get(kind)
    return kind, runner, runner.parameters(), {}


def build_sweep(argv: list[str]):
    """(Sweep, own options) from a ``granmc sweep`` argument list."""
    from ..sweeps.grid import Sweep, parse_spec
    own, pairs, scene = parse_sweep_args(argv)
    if own["help"]:
        return None, own
    kind, runner, params, base = _base_from(own, scene)
    by_flag = {p.flag: p for p in params.values()}
    axes = []
    for flag, spec in pairs:
        p = by_flag.get(flag)
        if p is None:
            near = difflib.get_close_matches(flag, list(by_flag), n=1, cutoff=0.6)
            hint = f"did you mean {near[0]}? " if near else ""
            raise UsageError(f"{flag} is not a parameter of a {kind} sweep "
                             f"({hint}see granmc sweep --base {kind} --help)")
        if not p.scalar:
            base[p.name] = spec
            continue
        vals = parse_spec(p.flag.lstrip("-"), spec, p.type, p.choices)
        if len(vals) == 1:
            base[p.name] = vals[0]
        else:
            axes.append((p.name, vals))
            base.pop(p.name, None)
    if own["out"] is None:
        raise UsageError("--out FILE is required (CSV, or Parquet when it ends in .parquet)")
    seed = _int("--seed", own["seed"] if own["seed"] is not None else "0", 0)
    return Sweep(kind, base, axes, seed), own


def _help(own) -> str:
    from ..sweeps import runners
    kind = own["base"] or "state"
    lines = [USAGE, "",
             "SPEC: a:b:n (n points, ends included) | log:a:b:n | a,b,c | a (fixed).",
             "The grid is the product of the swept parameters in command-line order, last fastest.",
             "Gradient entries: --grad-u.ij (L[i][j] = du_i/dx_j, i, j in x,y,z), --grad-T.k, --grad-nu.k.",
             "",
             "  --out FILE          CSV, or Parquet (pyarrow) when FILE ends in .parquet; rerun to resume",
             "  --workers K         local worker processes [all cores]",
             "  --scheduler ADDR    Dask distributed scheduler tcp://HOST:PORT",
             "  --seed S            sweep seed; point i gets SeedSequence(S, spawn_key=(i,)) [0]",
             "  --threads N         numba threads per worker [cores // workers]",
             "  --quiet             no progress bar", "",
             f"parameters of a {kind} sweep (--base {'|'.join(runners.kinds())}):"]
    for p in runners.get(kind).parameters().values():
        if "." in p.name and not p.name.endswith((".xx", ".x")):
            continue
        d = "" if p.default is None or "[" in p.help else f" [{p.default}]"
        ch = f" {{{','.join(p.choices)}}}" if p.choices else ""
        lines.append(f"  {p.flag:<16}{ch} {p.help}{d}")
    return "\n".join(lines)


def run(a) -> int:
    from ..sweeps.engine import run_sweep
    sweep, own = build_sweep(a.argv)
    if sweep is None:
        print(_help(own))
        return 0
    from ..paths import check_output_path
    check_output_path("--out", own["out"])
    workers = _int("--workers", own["workers"], 1) if own["workers"] is not None else None
    threads = _int("--threads", own["threads"], 1) if own["threads"] is not None else None
    try:
        rep = run_sweep(sweep, own["out"], workers=workers, scheduler=own["scheduler"],
                        threads=threads, quiet=own["quiet"])
    except OSError as exc:
        raise UsageError(f"cannot write {own['out']}: {exc.strerror or exc} (finished rows are "
                         f"kept; rerun the same command to resume)") from None
    if not own["quiet"]:
        print(f"granmc: sweep: {rep.total} points in {rep.out}: {rep.computed} computed, "
              f"{rep.skipped} already there, {rep.failed} without a solution (error column); "
              f"{rep.seconds:.1f} s", file=sys.stderr)
    return 0
