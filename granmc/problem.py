"""Typed problem objects: a resolved input specification that can run itself.

A problem kind has one :class:`granmc.spec.Spec`; its problem class (a
subclass of :class:`Problem`, e.g.
:class:`granmc.integrals.problem.StateProblem`) holds one resolved set of
inputs and knows how to run it.  The command line, a scene and a sweep point
all build the same object and call :meth:`Problem.run`, which returns a
:class:`granmc.results.Run`; nothing below the command line builds or parses
an argument list.

Base layer: imports only :mod:`granmc.spec` and :mod:`granmc.errors`.
"""
from __future__ import annotations

from .errors import InputError
from .spec import Spec

__all__ = ["Problem", "raise_input_error"]


def raise_input_error(spec: Spec):
    """A ``fail(key, reason)`` for :meth:`Spec.resolve` that raises
    :class:`~granmc.errors.InputError` ``"<name> <reason>"`` (``name`` the
    input's flat name, as the library's own messages)."""
    by_key = spec.by_key()

    def fail(key, reason):
        inp = by_key.get(key)
        name = inp.dest if inp is not None else key
        raise InputError(reason if name in (None, *spec.tables) else f"{name} {reason}")
    return fail


class Problem:
    """One resolved problem of a kind (subclasses set :attr:`spec`).

    Parameters
    ----------
    scene : dict
        The resolved, validated scene dict (:meth:`granmc.spec.Spec.resolve`).
    given : dict, optional
        The inputs as the user gave them (flat names), for :meth:`replace`.

    Every input is an attribute by its flat name (``problem.nu``,
    ``problem.rtol``; None when not set).
    """

    spec: Spec = None

    def __init__(self, scene: dict, given: dict | None = None):
        self.scene = scene
        self.given = dict(given) if given is not None else self.spec.flatten(scene)

    @classmethod
    def from_values(cls, fail=None, **values) -> "Problem":
        """Validate ``values`` (flat names; None = not given) and build the problem."""
        given = {k: v for k, v in values.items() if v is not None}
        unknown = sorted(set(given) - set(cls.spec.by_dest()))
        if unknown:
            from .spec import nearest
            raise InputError(f"{unknown[0]} is not an input of a {cls.spec.kind} problem"
                             f"{nearest(unknown[0], cls.spec.by_dest())}")
        scene = cls.spec.resolve_flat(given, fail or raise_input_error(cls.spec))
        return cls(scene, given)

    def replace(self, **changes) -> "Problem":
        """A new problem with some inputs changed (validated again)."""
        return type(self).from_values(**{**self.given, **changes})

    def values(self) -> dict:
        """Every resolved input by its flat name (absent ones left out)."""
        return self.spec.flatten(self.scene)

    def __getattr__(self, name):
        spec = type(self).spec
        if name.startswith("_") or spec is None or name not in spec.by_dest():
            raise AttributeError(name)
        return self.values().get(name)

    def __repr__(self):
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.given.items())})"

    def __eq__(self, other):
        return type(other) is type(self) and other.scene == self.scene

    def run(self, **options):
        raise NotImplementedError
