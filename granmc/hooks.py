"""Process-wide hooks that the command line sets without importing numba.

:data:`compile_callback`, when set, is called with the name of a function
each time numba starts an (outermost) compilation
(:func:`granmc._numba.set_compile_callback` sets it too).  Base layer.
"""
from __future__ import annotations

from typing import Callable

compile_callback: Callable[[str], None] | None = None
#: the line the command line prints on stderr when kernels compile
COMPILE_NOTICE = "granmc: compiling kernels, first run only"
