"""One set of compile options for the project's few numba kernels.

The batched simulator's inner loop (P lockstep runs of a hand, the GA's
workload) is written as small compiled loops around Pinocchio's batched
calls: as numpy expressions it was some twenty array operations per control
period whose fixed cost (~0.5 µs each) outweighed the dynamics.

Options: compiled code is cached on disk (worker processes load it instead
of compiling again), no fast-math (every run's floating-point operations are
the same whatever batch it is in, so results are bitwise reproducible), the
GIL released, numpy's error model (a diverging run yields inf/NaN, which the
simulator's health check flags, instead of raising inside a kernel).
"""

from __future__ import annotations

from numba import njit

#: Keyword arguments of :func:`numba.njit` for every kernel.
JIT_OPTIONS = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}

#: The decorator with :data:`JIT_OPTIONS`.
jit = njit(**JIT_OPTIONS)

#: The same for small helpers called inside other kernels: inlined where they
#: are called (a compiled call passing arrays costs ~0.15 µs, more than their work).
#: Only for small ones: numba inlines at its own IR level, so every caller
#: type-infers and lowers its own copy of the body. The contact geometry and the
#: coupled step's parts are plain :data:`jit` (compiled once, LLVM still inlines
#: what pays): the grasp kernels' first compile went from 48 to 33 s of CPU with
#: the same run times.
jit_inline = njit(inline="always", **JIT_OPTIONS)

__all__ = ["JIT_OPTIONS", "jit", "jit_inline"]
