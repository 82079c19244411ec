"""The project's one numba configuration, shared by the compiled kernels of every layer.

``njit`` compiles with

* ``cache=True``: the machine code is stored in ``__pycache__`` beside the source, so only the
  first process after an install (or an edit) pays the compile time; every later process, such
  as the workers of a ``SubprocVecEnv``, loads it;
* ``error_model="numpy"``: a division by zero gives inf/NaN as numpy does, instead of raising;
* no ``fastmath`` and no ``parallel``: IEEE arithmetic in source order, so a kernel's result is
  the same bit for bit in every process (the environments' determinism rests on it).

``NUMBA_DISABLE_JIT=1`` runs the kernels as plain Python (slow; for debugging). Importing this
module checks what the determinism across machines rests on (:mod:`trajext_gym._platform`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

from trajext_gym._platform import check_platform

__all__ = ["njit"]

F = TypeVar("F", bound=Callable[..., Any])


def njit(fn: F) -> F:
    """Compile ``fn`` with the project's numba settings (see the module docstring)."""
    # a Dispatcher is called like ``fn``: callers keep ``fn``'s signature
    return cast(F, numba.njit(cache=True, nogil=True, error_model="numpy")(fn))


check_platform()
