"""Uniform draws from a numpy ``BitGenerator`` inside compiled kernels.

A kernel takes a generator as :func:`draw_source`'s pair of addresses (the bit generator's
``next_double`` and its state, from its ctypes interface, which numpy documents for numba) and
draws with :func:`next_double`: the float64 that ``Generator.random()`` would return next, from
the same state, which the draw advances. So a kernel draws exactly what a Python loop of
``rng.random()`` would, and leaves the generator where that loop would. (Passing the
``Generator`` itself to numba costs ~15 µs a call to box; two int arguments cost ~0.1 µs.)

:func:`rewind` takes back ``k`` such draws: :meth:`PCG64.advance` by ``-k`` (exact: the state
is a 128-bit LCG) with the buffered 32-bit half-draw, which ``advance`` clears, put back; any
other bit generator is restored from the state saved before the draws (:func:`saved_state`).

With ``NUMBA_DISABLE_JIT=1`` :func:`next_double` calls the same C function through ctypes.
"""

from __future__ import annotations

import ctypes
from typing import Any, cast

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload

__all__ = ["draw_source", "next_double", "rewind", "saved_state"]

_NEXT_DOUBLE = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_void_p)
#: bit generators whose ``advance(-k)`` takes back exactly ``k`` ``next_double`` draws
_REWINDABLE = (np.random.PCG64, np.random.PCG64DXSM)


def draw_source(bits: np.random.BitGenerator) -> tuple[int, int]:
    """``(address of next_double, address of the state)`` of ``bits`` for :func:`next_double`
    (valid while ``bits`` lives)."""
    c = bits.ctypes
    fn = ctypes.cast(c.next_double, ctypes.c_void_p).value
    assert fn is not None
    return fn, int(c.state_address)


def next_double(fn: int, state: int) -> float:
    """The next float64 uniform in [0, 1) of the bit generator ``draw_source`` gave ``(fn,
    state)`` for (Python, for ``NUMBA_DISABLE_JIT``; compiled code calls the C function
    directly)."""
    return float(_NEXT_DOUBLE(fn)(state))


@intrinsic
def _call_next_double(typingctx: Any, fn: Any, state: Any) -> Any:
    sig = types.float64(types.intp, types.intp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        void_p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.DoubleType(), [void_p])
        callee = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(callee, [builder.inttoptr(args[1], void_p)])

    return sig, codegen


@overload(next_double)
def _next_double_compiled(fn: Any, state: Any) -> Any:
    def impl(fn: Any, state: Any) -> Any:  # (numba wants the typing function's signature)
        return _call_next_double(fn, state)  # type: ignore[call-arg]  # (typed by numba)

    return impl


def saved_state(bits: np.random.BitGenerator) -> dict[str, Any] | None:
    """What :func:`rewind` needs saved before the draws: None for a PCG64 (it rewinds by
    ``advance``), else the state dict."""
    return None if type(bits) in _REWINDABLE else dict(bits.state)


def rewind(bits: np.random.BitGenerator, k: int, saved: dict[str, Any] | None) -> None:
    """Take back the last ``k`` :func:`next_double` draws of ``bits`` (``saved``: what
    :func:`saved_state` returned before them)."""
    if saved is not None:
        bits.state = saved
        return
    if k == 0:
        return
    pcg = cast(np.random.PCG64, bits)
    now = pcg.state  # (next_double leaves the 32-bit buffer alone; advance clears it)
    pcg.advance(-k)
    if now["has_uint32"]:
        back: dict[str, Any] = dict(pcg.state)
        back["has_uint32"], back["uinteger"] = now["has_uint32"], now["uinteger"]
        pcg.state = back  # type: ignore[assignment]
