"""The ``granmc`` command line.

Exit status
-----------
0  success
2  bad input (one line on stderr naming the parameter and its allowed range)
3  a solver found no acceptable solution (``ConvergenceError``)
4  ``--strict`` and the result carries at least one warning (the output is
   printed first)
5  steady states were found and none is linearly stable (each is listed on
   stderr with its stability; ``--branch N`` returns state N)
70 an unexpected exception: a bug in granmc (one line on stderr saying so)
74 the output could not be written (e.g. a full disk; one line on stderr)
130 interrupted
A closed output pipe (``granmc ... | head``) ends the command quietly with 0.

Every command's flags are generated from its problem's input specification
(:mod:`granmc.cli.args`); ``--help`` and usage errors import neither numpy,
numba, scipy nor matplotlib.
"""
from __future__ import annotations

import argparse
import os
import sys

from .._version import __version__
from ..errors import ConvergenceError, InputError
from .common import (EXIT_BUG, EXIT_INTERRUPTED, EXIT_IO, EXIT_NO_STABLE, EXIT_NOT_CONVERGED, EXIT_OK,
                     EXIT_STRICT, EXIT_USAGE, Parser, UsageError, emit_json)

__all__ = ["main", "console_main", "build_parser", "EXIT_OK", "EXIT_USAGE", "EXIT_NOT_CONVERGED",
           "EXIT_STRICT", "EXIT_NO_STABLE", "EXIT_BUG", "EXIT_IO", "EXIT_INTERRUPTED"]



def build_parser() -> argparse.ArgumentParser:
    from . import coefficients, compile, couette, estimate, listing, plot, run, sweep
    p = Parser(prog="granmc", description="Kinetic theory of rapid granular flow (Jenkins & Savage 1983).")
    p.add_argument("--version", action="version", version=f"granmc {__version__}")
    sub = p.add_subparsers(dest="command", parser_class=Parser)
    estimate.register(sub)
    couette.register(sub)
    coefficients.register(sub)
    sweep.register(sub)
    plot.register(sub)
    run.register(sub)
    listing.register(sub)
    compile.register(sub)
    return p


def _quiet_pipe() -> int:
    # stdout's reader is gone: point stdout at devnull so the interpreter's
    # final flush does not raise again, and exit as Unix filters do.
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return EXIT_OK


def _compile_notice_on() -> None:
    """One stderr line the first time numba compiles in this process (the
    library itself never prints; granmc._numba.set_compile_callback)."""
    from .. import hooks
    said = []

    def notice(name):
        if not said:
            said.append(name)
            print(hooks.COMPILE_NOTICE, file=sys.stderr, flush=True)
    hooks.compile_callback = notice


def _not_converged(exc, args) -> int:
    # the library's keyword said as this interface says it
    how = "branch = N in the scene" if getattr(args, "command", "") == "run" else "--branch N"
    if getattr(args, "json", False):       # the one not-converged JSON of every command
        d = {"converged": False, "reason": exc.reason, "error": exc.in_terms_of(how), "warnings": []}
        if exc.reason == "no_stable_state":
            d["branches"] = exc.details.get("branches", [])
        sc = getattr(args, "scene_dict", None)
        if sc is not None:
            from ..scenes import get_kind
            cmd = get_kind(sc["kind"]).command_line(sc)
            import shlex
            d.update(scene=sc, command="granmc " + shlex.join(cmd) if cmd else None)
        emit_json(d)
    cmd = getattr(args, "command", "")
    if exc.reason == "no_stable_state":      # states converged: they are listed, not lost
        print(f"granmc: {cmd}: {exc.in_terms_of(how)}", file=sys.stderr)
        for b in exc.details.get("branches", []):
            sym = f", {b['symmetry']}" if b.get("symmetry") else ""
            print(f"granmc:   [{b['index']}] S/N {b['S_over_N']:.6g}  nu {b['nu_min']:.4g}..{b['nu_max']:.4g}"
                  f"{sym}  unstable (max Re {b['leading_eigenvalue_real']:.3g}, {b['leading_mode']})",
                  file=sys.stderr)
        return EXIT_NO_STABLE
    # a state past packing converged, and is no flow: it is refused, not unconverged
    label = "refused" if exc.reason == "packing" else "not converged"
    print(f"granmc: {cmd}: {label}: {exc.in_terms_of(how)}", file=sys.stderr)
    return EXIT_NOT_CONVERGED


def _unrecognized(parser, args, extra) -> str:
    """``unrecognized arguments: ...`` with the nearest flag of the subcommand."""
    import difflib
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    cmd = sub.choices.get(getattr(args, "command", None)) if sub else None
    flags = [s for a in (cmd or parser)._actions for s in a.option_strings]
    hints = []
    for b in extra:
        if b.startswith("-"):
            near = difflib.get_close_matches(b.split("=")[0], flags, n=1, cutoff=0.6)
            if near:
                hints.append(f"did you mean {near[0]}?")
    return "unrecognized arguments: " + " ".join(extra) + (f" ({'; '.join(hints)})" if hints else "")


#: Commands after which :func:`console_main` skips the interpreter's teardown:
#: they write only to stdout, stderr and files closed before :func:`main`
#: returns, and start no process, cluster or LAMMPS instance.  ``run`` and
#: ``sweep`` (Dask, LAMMPS) exit normally.
FAST_EXIT_COMMANDS = frozenset({"estimate", "couette", "coefficients", "list", "plot"})
_LAST: dict = {}


def console_main() -> None:
    """The ``granmc`` script and ``python -m granmc``: :func:`main`, then exit.

    After numba has run, the interpreter's teardown (LLVM and module
    finalisation) takes 0.2-0.3 s, a quarter of a cached estimate's process
    (docs/performance.md, "Start-up").  For :data:`FAST_EXIT_COMMANDS` it is
    skipped: stdout and stderr are flushed, the ``atexit`` handlers run, then
    ``os._exit`` with main's status.  ``GRANMC_FAST_EXIT=0`` exits normally.
    """
    code = main()
    if _LAST.get("command") in FAST_EXIT_COMMANDS and os.environ.get("GRANMC_FAST_EXIT") != "0":
        _fast_exit(code)
    sys.exit(code)


def _fast_exit(code: int) -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BrokenPipeError:           # a closed pipe ends a command quietly (main)
            pass
        except (OSError, ValueError):     # e.g. a full disk
            code = code or EXIT_IO
    import atexit
    atexit._run_exitfuncs()
    os._exit(int(code))


def main(argv=None) -> int:
    parser = build_parser()
    args = None
    _LAST.clear()
    try:
        args, extra = parser.parse_known_args(argv)
        _LAST["command"] = getattr(args, "command", None)
        if extra:
            raise UsageError(_unrecognized(parser, args, extra))
        if not getattr(args, "func", None):
            parser.print_help()
            return EXIT_USAGE
        _compile_notice_on()
        rc = int(args.func(args) or 0)
        sys.stdout.flush()
        return rc
    except BrokenPipeError:
        return _quiet_pipe()
    except (UsageError, InputError) as exc:
        print(f"granmc: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ConvergenceError as exc:
        return _not_converged(exc, args)
    except KeyboardInterrupt:
        print("granmc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        if exc.errno not in _WRITE_ERRNOS:
            return _bug(exc)
        print(f"granmc: error: cannot write the output: {exc}", file=sys.stderr)
        return EXIT_IO
    except Exception as exc:  # noqa: BLE001 -- anything else is a bug, never "bad input"
        return _bug(exc)


def _bug(exc: BaseException) -> int:
    print(f"granmc: internal error (a bug in granmc, please report it): "
          f"{type(exc).__name__}: {exc}", file=sys.stderr)
    return EXIT_BUG


def _write_errnos() -> frozenset:
    import errno
    return frozenset(getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EFBIG", "EIO", "EROFS")
                     if hasattr(errno, n))


#: errnos of a failed write that are the machine's, not granmc's
_WRITE_ERRNOS = _write_errnos()
