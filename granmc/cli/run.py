"""``granmc run``: run a scene file (:mod:`granmc.scenes`)."""
from __future__ import annotations

import sys

from .common import add_strict, emit, emit_json

__all__ = ["register", "run"]


def register(sub) -> None:
    p = sub.add_parser("run", help="run a scene file (TOML): a state, a flow or a DEM case",
                       description="Run a scene: a TOML file whose 'kind' names what it describes "
                                   "(granmc list kinds). Exit status: 0 ok, 2 bad scene, 3 not "
                                   "converged, 4 --strict with warnings.")
    p.add_argument("scene", metavar="SCENE.toml", help="the scene file")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: the result plus scene, method, computed, skipped, "
                        "warnings, command")
    p.add_argument("--dry-run", action="store_true",
                   help="print the resolved scene as TOML (every default filled in; one JSON "
                        "object with --json) and stop")
    add_strict(p)
    p.set_defaults(func=run)


def run(a) -> int:
    from ..scenes import dumps, load_resolved, problem
    sc = load_resolved(a.scene)
    if a.dry_run:
        if a.json:
            emit_json(sc)
            return 0
        sys.stdout.write(dumps(sc, header=f"resolved from {a.scene}: every default filled in; "
                                          "`granmc run` on this file gives the same result"))
        return 0
    a.scene_dict = sc          # for the not-converged JSON
    pr = problem(sc)
    run = pr.run(progress=True)          # a bar on a terminal's stderr, where the kind has one
    return emit(run, a, record=True)
