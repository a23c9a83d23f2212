r"""DAQP's own update and solve called from compiled code on a ``daqp.Model``'s workspace (private).

Each ``Model.update`` + ``Model.solve`` from Python cost about 13 µs per
allocation against DAQP's own ~1.2 µs (argument conversion, a dict and two
array copies per call). The Cython ``Model`` (daqp 0.11) holds a pointer to
its C workspace and its ``DAQPProblem`` struct, whose pointers are those of
the arrays last passed to ``update`` (the allocator's own buffers, which it
overwrites in place). With both addresses a kernel can call the same two C
functions the wrapper calls, ``daqp_update_ldp(mask, work, qp)`` and
``daqp_solve(result, work)``, with the same arguments: the same answers bit
for bit, without leaving compiled code.

The object layout is daqp's, not a public API, so it is used only for the
version it was checked on (:data:`CHECKED_VERSION`) and only after
:func:`handle` has checked, on the model itself, that the struct holds the
problem's sizes and the buffers' addresses; the kernels check the addresses
again at every call (a Python ``update`` with other arrays moves them). Any
mismatch returns None or a status, and the allocator calls the wrapper.

The C functions are reached through their addresses, passed as arguments
(:func:`call_update`, :func:`call_solve`): a kernel that referred to a ctypes
function would have the address compiled in and could not be cached on disk.
"""

from __future__ import annotations

import ctypes
from importlib.metadata import PackageNotFoundError, version

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

#: The daqp version whose ``Model`` layout was checked (tests/test_grasp_kernels.py).
CHECKED_VERSION = "0.11.0"

#: ``daqp_update_ldp``'s mask for a new A, new bounds and new constraint flags
#: (what ``Model.update(A=, bupper=, blower=, sense=)`` passes).
UPDATE_A_BOUNDS_SENSE = 2 | 8 | 16

#: Offsets in the ``Model`` object [bytes]: the workspace pointer after the
#: object header, then the ``DAQPProblem`` struct (n, m, ms as C ints, then the
#: H, f, A, bupper, blower, sense, break_points pointers, nh, is_avi).
_WORK_OFFSET, _PROBLEM_OFFSET = 16, 24
#: ``DAQPProblem`` as 10 int64 words: the A, bupper, blower and sense pointers' words.
PROBLEM_WORDS, A_WORD, UPPER_WORD, LOWER_WORD, SENSE_WORD = 10, 4, 5, 6, 7
#: ``DAQPResult`` as int64 words (x, lam pointers, then fval, soft_slack,
#: exitflag and iter as C ints, nodes, solve_time, setup_time): 8 words, the
#: exit flag at int32 index 8.
RESULT_WORDS, EXITFLAG_INT = 8, 8


def _functions() -> tuple[int, int] | None:
    """The addresses of ``daqp_update_ldp`` and ``daqp_solve``, or None (another daqp)."""
    try:
        if version("daqp") != CHECKED_VERSION:
            return None
        import daqp

        lib = ctypes.CDLL(daqp.__file__)
        update, solve = lib.daqp_update_ldp, lib.daqp_solve
    except (PackageNotFoundError, ImportError, OSError, AttributeError):
        return None
    update_at = ctypes.cast(update, ctypes.c_void_p).value
    solve_at = ctypes.cast(solve, ctypes.c_void_p).value
    if not update_at or not solve_at:
        return None
    return int(update_at), int(solve_at)


_FUNCTIONS = _functions()


def handle(
    model: object, a: np.ndarray, upper: np.ndarray, lower: np.ndarray, flags: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """What a kernel needs to update and solve ``model`` in place, or None.

    Args:
        model: A ``daqp.Model`` set up, last updated from Python with ``a``,
            ``upper``, ``lower`` and ``flags`` (their addresses are checked).
        a: Its constraint matrix (C order, float).
        upper: Its upper bounds.
        lower: Its lower bounds.
        flags: Its constraint flags (C int).

    Returns:
        ``(problem, calls)``: a uint64 view (:data:`PROBLEM_WORDS`,) of the
        model's ``DAQPProblem`` struct, and ``(workspace, problem
        address, daqp_update_ldp, daqp_solve)`` as uint64; None if this daqp is not the
        checked one or the struct does not hold this problem.
    """
    if _FUNCTIONS is None or type(model).__name__ != "Model" or type(model).__module__ != "daqp":
        return None
    base = id(model)
    problem = np.ctypeslib.as_array(
        (ctypes.c_uint64 * PROBLEM_WORDS).from_address(base + _PROBLEM_OFFSET)
    )
    sizes = problem.view(np.int32)
    n, m, ms = a.shape[1], upper.size, upper.size - a.shape[0]
    if (
        (int(sizes[0]), int(sizes[1]), int(sizes[2])) != (n, m, ms)
        or int(problem[A_WORD]) != a.ctypes.data
        or int(problem[UPPER_WORD]) != upper.ctypes.data
        or int(problem[LOWER_WORD]) != lower.ctypes.data
        or int(problem[SENSE_WORD]) != flags.ctypes.data
    ):
        return None
    work = ctypes.c_void_p.from_address(base + _WORK_OFFSET).value
    if not work:
        return None
    calls = np.array([work, base + _PROBLEM_OFFSET, *_FUNCTIONS], dtype=np.uint64)
    return problem, calls


@intrinsic
def call_update(typingctx, function, mask, work, problem):  # pragma: no cover - compiled
    """``daqp_update_ldp(mask, work, problem)`` at the address ``function`` (64-bit integers)."""
    sig = types.int32(function, mask, work, problem)

    def codegen(context, builder, signature, args):
        fn, mk, wk, qp = args
        byte_ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.IntType(32), [ir.IntType(32), byte_ptr, byte_ptr])
        target = builder.inttoptr(fn, fnty.as_pointer())
        return builder.call(
            target,
            [
                builder.trunc(mk, ir.IntType(32)),
                builder.inttoptr(wk, byte_ptr),
                builder.inttoptr(qp, byte_ptr),
            ],
        )

    return sig, codegen


@intrinsic
def call_solve(typingctx, function, result, work):  # pragma: no cover - compiled
    """``daqp_solve(result, work)`` at the address ``function`` (64-bit integers)."""
    sig = types.none(function, result, work)

    def codegen(context, builder, signature, args):
        fn, res, wk = args
        byte_ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [byte_ptr, byte_ptr])
        target = builder.inttoptr(fn, fnty.as_pointer())
        builder.call(target, [builder.inttoptr(res, byte_ptr), builder.inttoptr(wk, byte_ptr)])
        return context.get_dummy_value()

    return sig, codegen
