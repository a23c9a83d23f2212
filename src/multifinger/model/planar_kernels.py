r"""Compiled kinematics of hands of planar fingers, over a batch of P configurations.

A generated hand's finger is a chain of three revolutes about its plane's
normal, each link along the previous one's x axis (see
:class:`~multifinger.simulation.batch.PlanarFingers`). Its kinematics have a
closed form: with absolute link angles :math:`\varphi_i = \sum_{j \le i} q_j`
the in-plane Jacobian column of joint j is
:math:`\sum_{i \ge j} L_i(-\sin\varphi_i, \cos\varphi_i)` and the tip is
:math:`\sum_i L_i(\cos\varphi_i, \sin\varphi_i)`; the plane's axes map both
to the hand frame. ``tests/test_batch.py`` checks them against Pinocchio's
frames and Jacobians.

The Jacobian of such a hand is block diagonal (one 3 x 3 block per finger),
so :math:`J^T f` is a product per block, :func:`add_jt`.

Each kernel loops over the P configurations one at a time with the same
operations for each (see :mod:`multifinger.jit`).
"""

from __future__ import annotations

import math

import numpy as np

from multifinger.jit import jit


@jit
def planar_tips(
    q: np.ndarray,
    vel: np.ndarray,
    lengths: np.ndarray,
    origins: np.ndarray,
    x_axes: np.ndarray,
    y_axes: np.ndarray,
    tips: np.ndarray,
    jac: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """Fingertip positions, velocities and Jacobian blocks of P configurations.

    Args:
        q: Joint positions (P, 3 N) [rad], finger-major.
        vel: Joint velocities (P, 3 N) [rad/s].
        lengths: Joint-to-joint and joint-to-tip lengths per finger (N, 3) [m].
        origins: MCP joint positions (N, 3) [m].
        x_axes: Finger plane x axes in the hand frame (N, 3).
        y_axes: Finger plane y axes in the hand frame (N, 3).
        tips: Output (P, 3, N, 3): positions [m] into ``tips[:, 0]``,
            velocities [m/s] into ``tips[:, 1]`` (``tips[:, 2]`` is untouched).
        jac: Output Jacobian blocks (P, N, 3, 3) (rows: hand axes; columns:
            the finger's joints).
    """
    n_runs, n_fingers = q.shape[0], lengths.shape[0]
    sx = np.empty(3)
    sy = np.empty(3)
    for p in range(n_runs):
        for f in range(n_fingers):
            j0 = 3 * f
            phi = 0.0
            for i in range(3):
                phi += q[p, j0 + i]
                sx[i] = -lengths[f, i] * math.sin(phi)
                sy[i] = lengths[f, i] * math.cos(phi)
            jx2, jy2 = sx[2], sy[2]  # column j: the sum over links i >= j
            jx1, jy1 = sx[1] + jx2, sy[1] + jy2
            jx0, jy0 = sx[0] + jx1, sy[0] + jy1
            px, py = jy0, -jx0  # the tip: the first column turned by -90 degrees
            vx = jx0 * vel[p, j0] + jx1 * vel[p, j0 + 1] + jx2 * vel[p, j0 + 2]
            vy = jy0 * vel[p, j0] + jy1 * vel[p, j0 + 1] + jy2 * vel[p, j0 + 2]
            for a in range(3):
                ex, ey = x_axes[f, a], y_axes[f, a]
                jac[p, f, a, 0] = ex * jx0 + ey * jy0
                jac[p, f, a, 1] = ex * jx1 + ey * jy1
                jac[p, f, a, 2] = ex * jx2 + ey * jy2
                tips[p, 0, f, a] = origins[f, a] + (ex * px + ey * py)
                tips[p, 1, f, a] = ex * vx + ey * vy


@jit
def add_jt(
    base: np.ndarray, sign: float, forces: np.ndarray, jac: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``out = base + sign * J^T f`` for P configurations of a block-diagonal Jacobian.

    Args:
        base: Joint-space values (P, 3 N) [N m].
        sign: +1 or -1.
        forces: One 3-vector per fingertip (P, N, 3) [N].
        jac: Jacobian blocks (P, N, 3, 3).
        out: Output (P, 3 N) [N m]; may be ``base``.
    """
    n_runs, n_fingers = forces.shape[0], forces.shape[1]
    for p in range(n_runs):
        for f in range(n_fingers):
            for j in range(3):
                s = 0.0
                for a in range(3):
                    s += jac[p, f, a, j] * forces[p, f, a]
                out[p, 3 * f + j] = base[p, 3 * f + j] + sign * s


__all__ = ["add_jt", "planar_tips"]
