"""Compiled inner pieces of the force allocation: its glue around the QP solve.

The allocation's own arithmetic is small (N ≤ 10 contacts): as numpy or
plain-Python code its fixed costs (argument handling, temporary arrays) were
most of a solve (about 50 µs of 70 at three contacts, the DAQP solve itself
13 µs). These kernels do the same arithmetic in the same order, so the grasp
matrix is bit for bit the plain-Python one (tests/test_grasp_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np

from multifinger.grasp._daqp_direct import (
    A_WORD,
    EXITFLAG_INT,
    LOWER_WORD,
    SENSE_WORD,
    UPDATE_A_BOUNDS_SENSE,
    UPPER_WORD,
    call_solve,
    call_update,
)
from multifinger.grasp.contact_frame import POLE_S
from multifinger.jit import jit


@jit
def frames_matrix(points, normals, center, torsion, min_length, out):  # pragma: no cover
    """``G @ blockdiag(R_i)`` into ``out`` (6, w N), w = 3 (4 with ``torsion``).

    The arithmetic of :func:`~multifinger.grasp.grasp_matrix.grasp_matrix_in_frames`.

    Args:
        points: Contact points (N, 3) [m].
        normals: Normals (N, 3), any nonzero length.
        center: Torque reference point (3,) [m].
        torsion: Add each contact's moment column ``(0, n_i)``.
        min_length: The shortest normal accepted.
        out: Output (6, w N).

    Returns:
        ``(total, bad)``: the sum of every input value (NaN/inf shows there)
        and the index of the first normal shorter than ``min_length`` (-1: none).
    """
    cx, cy, cz = center[0], center[1], center[2]
    total = cx + cy + cz
    width = 4 if torsion else 3
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        x, y, z = normals[i, 0], normals[i, 1], normals[i, 2]
        length = math.sqrt(x * x + y * y + z * z)
        total += px + py + pz + length
        if not length >= min_length:
            if length < min_length:
                return total, i
            continue  # NaN: the caller reports it from the total
        x, y, z = x / length, y / length, z / length
        s = x * x + y * y
        if z >= 0.0 or s >= POLE_S:
            a = 1.0 / (1.0 + z) if z >= 0.0 else (1.0 - z) / s
            axy = -a * x * y
            ux, uy, uz = 1.0 - a * x * x, axy, -x
            vx, vy, vz = axy, 1.0 - a * y * y, -y
        else:  # n = -e_z (or within POLE_S of it): the limit along +-y (see contact_frame)
            ux, uy, uz, vx, vy, vz = 1.0, 0.0, 0.0, 0.0, -1.0, 0.0
        rx, ry, rz = px - cx, py - cy, pz - cz
        c = width * i
        out[0, c], out[1, c], out[2, c] = ux, uy, uz
        out[3, c], out[4, c], out[5, c] = ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux
        out[0, c + 1], out[1, c + 1], out[2, c + 1] = vx, vy, vz
        out[3, c + 1] = ry * vz - rz * vy
        out[4, c + 1] = rz * vx - rx * vz
        out[5, c + 1] = rx * vy - ry * vx
        out[0, c + 2], out[1, c + 2], out[2, c + 2] = x, y, z
        out[3, c + 2] = ry * z - rz * y
        out[4, c + 2] = rz * x - rx * z
        out[5, c + 2] = rx * y - ry * x
        if torsion:
            out[0, c + 3], out[1, c + 3], out[2, c + 3] = 0.0, 0.0, 0.0
            out[3, c + 3], out[4, c + 3], out[5, c + 3] = x, y, z
    return total, -1


@jit
def line_direction(points):  # pragma: no cover - compiled
    """``(kind, dx, dy, dz)``: 0 not collinear, 1 all on a line along d, 2 one point.

    The rule of ``qp_allocator._line`` (relative tolerance 1e-9).
    """
    x0, y0, z0 = points[0, 0], points[0, 1], points[0, 2]
    n = points.shape[0]
    if n == 1:
        return 2, 0.0, 0.0, 0.0
    fx, fy, fz, scale = 0.0, 0.0, 0.0, -1.0
    for j in range(1, n):
        dx, dy, dz = points[j, 0] - x0, points[j, 1] - y0, points[j, 2] - z0
        d2 = dx * dx + dy * dy + dz * dz
        if d2 > scale:
            fx, fy, fz, scale = dx, dy, dz, d2
    if scale == 0.0:
        return 2, 0.0, 0.0, 0.0
    for j in range(1, n):
        dx, dy, dz = points[j, 0] - x0, points[j, 1] - y0, points[j, 2] - z0
        cx, cy, cz = fy * dz - fz * dy, fz * dx - fx * dz, fx * dy - fy * dx
        if cx * cx + cy * cy + cz * cz > 1e-18 * scale * scale:
            return 0, 0.0, 0.0, 0.0
    length = math.sqrt(scale)
    return 1, fx / length, fy / length, fz / length


@jit
def line_null_row(points, center, dx, dy, dz, w):  # pragma: no cover - compiled
    r"""For contacts on a line: (the row of E to drop, :math:`|u \cdot w|`).

    For a line through ``points[0]`` along the unit ``d``, :math:`u = ((p_0 - c)
    \times d, d)/|\cdot|` satisfies :math:`u^T G = 0`; the row where :math:`|u|` is
    largest (the first of equals, as ``np.argmax``) is a combination of the
    others. The rule of ``qp_allocator.QPAllocator._reduce``.
    """
    rx, ry, rz = points[0, 0] - center[0], points[0, 1] - center[1], points[0, 2] - center[2]
    u0, u1, u2 = ry * dz - rz * dy, rz * dx - rx * dz, rx * dy - ry * dx
    norm = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2 + dx * dx + dy * dy + dz * dz)
    u = (u0 / norm, u1 / norm, u2 / norm, dx / norm, dy / norm, dz / norm)
    off, drop, big = 0.0, 0, -1.0
    for i in range(6):
        off += u[i] * w[i]
        if abs(u[i]) > big:
            drop, big = i, abs(u[i])
    return drop, abs(off)


@jit
def answer_ok(x, e, w, rows, bounds, tol):  # pragma: no cover - compiled
    """Whether ``x`` meets ``e x = w`` and ``rows x <= bounds`` within ``tol`` (NaN fails)."""
    if x.shape[0] != e.shape[1]:
        return False
    worst = -np.inf
    for r in range(rows.shape[0]):
        s = -bounds[r]
        for c in range(x.shape[0]):
            s += rows[r, c] * x[c]
        if not s <= worst:
            worst = s if s == s else np.inf
    scale = 0.0
    for r in range(w.shape[0]):
        scale = max(scale, abs(w[r]))
    residual = 0.0
    for r in range(e.shape[0]):
        s = -w[r]
        for c in range(x.shape[0]):
            s += e[r, c] * x[c]
        if not abs(s) <= residual:
            residual = abs(s) if s == s else np.inf
    return worst <= tol and residual <= tol * (1.0 + scale)


@jit
def working_set(sense, lam, active, lower, out):  # pragma: no cover - compiled
    """DAQP's constraint flags for a warm start: ``sense | ACTIVE [λ≠0] | LOWER [λ<0]``."""
    for r in range(sense.shape[0]):
        f = sense[r]
        if lam[r] != 0.0:
            f |= active
        if lam[r] < 0.0:
            f |= lower
        out[r] = f


@jit
def frame_forces(e, x, idx, out):  # pragma: no cover - compiled
    """Each active contact's force ``R_j x_j`` (rows 0-2 of E hold ``R_j``) into ``out[idx[j]]``."""
    for j in range(idx.shape[0]):
        i = idx[j]
        for k in range(3):
            c = 3 * j
            out[i, k] = e[k, c] * x[c] + e[k, c + 1] * x[c + 1] + e[k, c + 2] * x[c + 2]


@jit
def qp_rows(points, outward, center, wrench, min_length, inward, e, a, upper, lower):
    """Every contact's QP rows for DAQP, in place: ``E`` into ``e`` and ``a[:6]``, ``w`` as bounds.

    The arithmetic of :meth:`~multifinger.grasp.qp_allocator.QPAllocator.solve`
    with every contact active (point contacts): the inward normals
    ``-outward``, :func:`frames_matrix`, and the equality rows of DAQP's
    problem (``a[:6] = E``, ``upper[nv:nv + 6] = lower[nv:nv + 6] = w``, nv =
    3 N). Nothing of DAQP's problem is written unless every check passes.

    Args:
        points: Contact points (N, 3) [m].
        outward: Outward normals (N, 3) (object to fingertip), any nonzero length.
        center: Torque reference point (3,) [m].
        wrench: The wrench (6,) [N, N m].
        min_length: The shortest normal accepted.
        inward: Scratch (N, 3): ``-outward``.
        e: Output ``G blockdiag(R_i)`` (6, 3 N).
        a: DAQP's constraint matrix (6 + rows, 3 N): rows 0-5 written.
        upper: DAQP's upper bounds: entries nv .. nv + 5 written.
        lower: DAQP's lower bounds: the same entries.

    Returns:
        0: written; 1: a normal too short or a value not finite; 2: the
        points are collinear (the rows need the allocator's reduction). The
        caller takes the allocator's checked path for 1 and 2.
    """
    n = points.shape[0]
    for i in range(n):
        for k in range(3):
            inward[i, k] = -outward[i, k]
    total, bad = frames_matrix(points, inward, center, False, min_length, e)
    for r in range(6):
        total += wrench[r]
    if bad >= 0 or not math.isfinite(total):
        return 1
    kind, _, _, _ = line_direction(points)
    if kind != 0:
        return 2
    nv = 3 * n
    for r in range(6):
        for c in range(nv):
            a[r, c] = e[r, c]
        upper[nv + r] = wrench[r]
        lower[nv + r] = wrench[r]
    return 0


@jit
def qp_answer(x, e, w, rows, bounds, tol, sense, lam, active, lower, flags, idx, out):
    """DAQP's answer taken: the warm start, the checks and the forces, in one call.

    :func:`working_set` into ``flags``, then :func:`answer_ok`; only if the
    answer passes, :func:`frame_forces` into ``out``.

    Returns:
        Whether the answer passed the checks.
    """
    working_set(sense, lam, active, lower, flags)
    if not answer_ok(x, e, w, rows, bounds, tol):
        return False
    frame_forces(e, x, idx, out)
    return True


#: :func:`qp_solve_every`'s outcomes besides :func:`qp_rows`' 1 and 2 (the
#: checked path): solved, DAQP's problem no longer holds these buffers (a
#: Python ``update`` with other arrays: the wrapper's path), DAQP found no
#: answer, the answer failed the checks.
SOLVED, UNBOUND, NOT_SOLVED, CHECKS_FAILED = 0, 3, 4, 5


@jit
def qp_solve_every(
    points, outward, center, wrench, out, min_length, inward, e, a, upper, lower, sense, flags,
    problem, calls, result, result_ints, x, lam, rows, bounds, tol, idx,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`qp_rows`, DAQP's update and solve, :func:`qp_answer`: one allocation in one call.

    The C calls are those of ``daqp.Model.update(A=a, bupper=upper,
    blower=lower, sense=flags)`` and ``Model.solve()``, on the model's own
    workspace (:mod:`multifinger.grasp._daqp_direct`), so the answer is the
    wrapper's bit for bit.

    Args:
        points: As :func:`qp_rows`.
        outward: As :func:`qp_rows`.
        center: As :func:`qp_rows`.
        wrench: As :func:`qp_rows`.
        out: The forces (N, 3) [N], written only when solved.
        min_length: As :func:`qp_rows`.
        inward: As :func:`qp_rows`.
        e: As :func:`qp_rows`.
        a: As :func:`qp_rows`.
        upper: As :func:`qp_rows`.
        lower: As :func:`qp_rows`.
        sense: The constraints' kinds (C int).
        flags: The working set the solve starts from; the next one on return.
        problem: The model's ``DAQPProblem`` struct as uint64 words.
        calls: ``(workspace, problem address, daqp_update_ldp, daqp_solve)``.
        result: A ``DAQPResult`` buffer (8,) uint64.
        result_ints: Its int32 view.
        x: The answer's buffer (3 N,).
        lam: The multipliers' buffer (rows of the problem,).
        rows: As :func:`answer_ok`.
        bounds: As :func:`answer_ok`.
        tol: As :func:`answer_ok`.
        idx: The contacts (all of them).

    Returns:
        ``(outcome, exitflag)``: :data:`SOLVED`, 1 or 2 (:func:`qp_rows`),
        :data:`UNBOUND`, :data:`NOT_SOLVED` or :data:`CHECKS_FAILED`, and
        DAQP's exit flag (0 if it was not called).
    """
    if (
        problem[A_WORD] != a.ctypes.data
        or problem[UPPER_WORD] != upper.ctypes.data
        or problem[LOWER_WORD] != lower.ctypes.data
        or problem[SENSE_WORD] != flags.ctypes.data
    ):
        return UNBOUND, 0
    status = qp_rows(points, outward, center, wrench, min_length, inward, e, a, upper, lower)
    if status != 0:
        return status, 0
    call_update(calls[2], UPDATE_A_BOUNDS_SENSE, calls[0], calls[1])
    for k in range(result.shape[0]):
        result[k] = 0
    result[0] = x.ctypes.data
    result[1] = lam.ctypes.data
    call_solve(calls[3], result.ctypes.data, calls[0])
    exitflag = result_ints[EXITFLAG_INT]
    if exitflag != 1:
        return NOT_SOLVED, exitflag
    working_set(sense, lam, 1, 2, flags)  # DAQPBackend.ACTIVE, LOWER
    if not answer_ok(x, e, wrench, rows, bounds, tol):
        return CHECKS_FAILED, exitflag
    frame_forces(e, x, idx, out)
    return SOLVED, exitflag


__all__ = [
    "answer_ok",
    "frame_forces",
    "frames_matrix",
    "line_direction",
    "qp_answer",
    "qp_rows",
    "qp_solve_every",
    "working_set",
]
