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

__all__ = ["Problem", "raise_input_error", "progress_callback", "attach_spec"]

_PY_TYPES = {"float": "float | None", "int": "int | None", "bool": "bool | None",
             "str": "str | None"}


def attach_spec(cls, spec: Spec) -> None:
    """Set ``cls.spec`` and give ``cls`` one read-only property per input (its
    flat name), annotated with the input's type and documented with its help.
    Assigning ``cls.spec = spec`` does the same (the class's metaclass)."""
    type.__setattr__(cls, "spec", spec)
    ann = dict(getattr(cls, "__annotations__", {}))
    for dest, inp in spec.by_dest().items():
        if dest in cls.__dict__ or not dest.isidentifier():
            continue

        def get(self, _name=dest):
            return self.values().get(_name)
        get.__doc__ = inp.help
        setattr(cls, dest, property(get, doc=inp.help))
        ann[dest] = _PY_TYPES.get(getattr(inp, "type", None), "object")
    cls.__annotations__ = ann


def progress_callback(progress, default: bool, bar):
    """The ``progress(done, total)`` callable (or None) of a :meth:`Problem.run`
    argument: ``bar()`` builds the kind's terminal bar (None off a terminal)."""
    if progress is None:
        progress = default
    if progress is True:
        return bar()
    return progress if callable(progress) else None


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


class _WithSpec(type):
    """Generates a problem class's input attributes whenever its spec is set."""

    def __setattr__(cls, name, value):
        if name == "spec" and value is not None:
            attach_spec(cls, value)
        else:
            super().__setattr__(name, value)


class Problem(metaclass=_WithSpec):
    """One resolved problem of a kind (subclasses set :attr:`spec`).

    Parameters
    ----------
    scene : dict
        The resolved, validated scene dict (:meth:`granmc.spec.Spec.resolve`).
    given : dict, optional
        The inputs as the user gave them (flat names), for :meth:`replace`.

    Every input is a typed attribute by its flat name (``problem.nu``,
    ``problem.rtol``; None when not set), generated from the spec whenever a
    subclass sets it (in its body, or later: ``Kind.spec = SPEC``).
    """

    spec: Spec = None

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        if cls.__dict__.get("spec") is not None:
            attach_spec(cls, cls.__dict__["spec"])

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

    def __repr__(self):
        return f"{type(self).__name__}({', '.join(f'{k}={v!r}' for k, v in self.given.items())})"

    def __eq__(self, other):
        return type(other) is type(self) and other.scene == self.scene

    def run(self, *, seed: int | None = None, progress=None):
        """Solve the problem; a :class:`granmc.results.Run` (``to_dict()``,
        ``text()``, ``warnings``), the same for every kind.

        Parameters
        ----------
        seed : int, optional
            Overrides the problem's own seed (a sweep point's); ignored by a
            kind without randomness.
        progress : None, bool or callable
            None: the kind's default (a bar on a terminal's stderr for the
            long runs, the DEM; none for the estimator); True: a bar on a
            terminal's stderr; False: none; a callable: called as
            ``progress(done, total)`` (:func:`progress_callback`).  A kind
            without a long loop (a Newton solve) ignores it.
        """
        raise NotImplementedError
