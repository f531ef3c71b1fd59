"""``granmc run``: run a scene file (:mod:`granmc.scenes`)."""
from __future__ import annotations

import sys

from .common import emit_json

__all__ = ["register", "run"]


def register(sub) -> None:
    from ..scenes.schema import kind_names
    p = sub.add_parser("run", help="run a scene file (TOML): a state or a flow",
                       description="Run a scene: a TOML file whose 'kind' "
                                   f"({', '.join(kind_names())}) names what it describes. "
                                   "Exit status: 0 ok, 2 bad scene, 3 not converged, "
                                   "4 --strict with warnings.")
    p.add_argument("scene", metavar="SCENE.toml", help="the scene file")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: the equivalent command's JSON plus scene, method, "
                        "computed, skipped, warnings")
    p.add_argument("--dry-run", action="store_true",
                   help="print the resolved scene as TOML (every default filled in) and stop")
    p.add_argument("--strict", action="store_true",
                   help="exit with status 4 if the result carries any warning")
    p.set_defaults(func=run)


def run(a) -> int:
    import shlex
    from ..errors import ConvergenceError
    from ..scenes import dumps, execute, get_kind, load_resolved
    from . import EXIT_NOT_CONVERGED, EXIT_STRICT
    sc = load_resolved(a.scene)
    if a.dry_run:
        sys.stdout.write(dumps(sc, header=f"resolved from {a.scene}: every default filled in; "
                                          "`granmc run` on this file gives the same result"))
        return 0
    try:
        sr = execute(sc)
    except ConvergenceError as exc:
        if a.json:       # as the equivalent command prints it, plus the scene
            cmd = get_kind(sc["kind"]).command
            emit_json({"converged": False, "reason": exc.reason, "error": str(exc), "warnings": [],
                       "scene": sc, "command": "granmc " + shlex.join(cmd(sc)) if cmd else None})
        print(f"granmc: run: not converged: {exc}", file=sys.stderr)
        return EXIT_NOT_CONVERGED
    if a.json:
        emit_json(sr.to_dict())
    else:
        print(sr.text)
        print(sr.record_text())
        for w in sr.warnings:
            print(f"granmc: run: warning [{w.code}]: {w.message}", file=sys.stderr)
    if a.strict and sr.warnings:
        return EXIT_STRICT
    return 0
