"""Plug-in families: one entry per closure, wall model, ... (base layer).

A :class:`Family` is the one definition of a family's members.  Each
:class:`Entry` says its name, a one-line help, the inputs it takes of its
own (beyond those every member takes), and where its implementation lives
(``"module:attribute"``, imported only when a member is built, so that the
command line's ``--help`` and the input specifications need no numpy).  The
names a user chooses from, the ``granmc list`` descriptions, the choices of
the inputs, the rules "this input applies only to ...", and the builders
(:func:`granmc.flow.closures.make_closure`, :func:`granmc.flow.walls.make_wall`)
all read the family, so a new member is its implementation plus one entry in
:mod:`granmc.names`.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field

__all__ = ["Entry", "Family"]


@dataclass(frozen=True)
class Entry:
    """One member of a family.

    Attributes
    ----------
    name : str
        What the user writes (``--closure lun``, ``model = "bumpy"``).
    help : str
        One line for listings and the docs.
    impl : str
        ``"package.module:attribute"``: the class or factory that builds it.
    params : tuple of str
        Its own inputs that it requires (walls) or accepts (closures).
    optional : tuple of str
        Its own inputs that may be left out.
    tags : frozenset of str
        Properties the rest of the package asks about (e.g. ``"stochastic"``).
    """

    name: str
    help: str
    impl: str
    params: tuple = ()
    optional: tuple = ()
    tags: frozenset = field(default_factory=frozenset)

    def takes(self, param: str) -> bool:
        return param in self.params or param in self.optional

    def load(self):
        """The implementation (imported on first use)."""
        module, _, attr = self.impl.partition(":")
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj


class Family:
    """The members of one plug-in family, in the order users see them."""

    def __init__(self, kind: str, entries):
        self.kind = kind
        self.entries = tuple(entries)
        self._by_name = {e.name: e for e in self.entries}
        if len(self._by_name) != len(self.entries):
            raise ValueError(f"duplicate {kind} names")

    @property
    def names(self) -> tuple:
        return tuple(e.name for e in self.entries)

    def descriptions(self) -> dict:
        return {e.name: e.help for e in self.entries}

    def __contains__(self, name) -> bool:
        return name in self._by_name

    def __iter__(self):
        return iter(self.entries)

    def get(self, name: str) -> Entry:
        """The entry, or InputError naming every member."""
        try:
            return self._by_name[name]
        except (KeyError, TypeError):
            from .errors import InputError
            raise InputError(f"{self.kind} must be one of {', '.join(self.names)}; "
                             f"got {name!r}") from None

    def with_param(self, param: str) -> tuple:
        """Names of the members that take ``param``."""
        return tuple(e.name for e in self.entries if e.takes(param))

    def with_tag(self, tag: str, present: bool = True) -> tuple:
        return tuple(e.name for e in self.entries if (tag in e.tags) == present)
