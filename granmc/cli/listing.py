"""``granmc list``: what exists -- closures, g0 models, samplers, pair
distributions, scene kinds -- each with its one-line description."""
from __future__ import annotations

__all__ = ["register", "run", "CATEGORIES"]

CATEGORIES = ("closures", "g0", "samplers", "f2", "walls", "kinds")


def register(sub) -> None:
    p = sub.add_parser("list", help="list the closures, g0 models, samplers, f2 models, wall models, scene kinds",
                       description="What granmc offers, with a one-line description of each.")
    p.add_argument("what", nargs="?", choices=CATEGORIES, default=None,
                   help="one category (default: all)")
    p.set_defaults(func=run)


def _rows(what):
    from ..names import DESCRIPTIONS
    if what == "closures":
        return DESCRIPTIONS["closure"].items()
    if what in ("g0", "f2"):
        return DESCRIPTIONS[what].items()
    if what == "samplers":
        return DESCRIPTIONS["sampler"].items()
    if what == "walls":
        return DESCRIPTIONS["wall"].items()
    from ..scenes.schema import get_kind, kind_names
    return [(k, get_kind(k).help) for k in kind_names()]


def run(a) -> int:
    for what in ([a.what] if a.what else CATEGORIES):
        print(f"{what}:")
        for name, text in _rows(what):
            print(f"  {name:<18} {text}")
    return 0
