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

from multifinger.jit import jit, jit_inline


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


@jit_inline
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


@jit_inline
def torque_bound(
    vel: np.ndarray,
    acc: np.ndarray,
    p: int,
    f: int,
    lengths: np.ndarray,
    masses: np.ndarray,
    com_radii: np.ndarray,
    izz: np.ndarray,
    armature: np.ndarray,
    gravity: float,
    out: np.ndarray,
) -> None:  # pragma: no cover - compiled
    r"""An upper bound on :math:`|ID(q, \dot q, \ddot q)|` of finger ``f``'s joints, any q [N m].

    For a planar chain the torque of joint i is that of its outboard links
    k >= i: :math:`\tau_i = \sum_{k \ge i} [(c_k - o_i) \times m_k (\ddot c_k - g)]_z
    + I_{zz,k} \alpha_k + a_i \ddot q_i`, with :math:`\alpha_k, \omega_k` the
    links' absolute angular acceleration and speed (sums of the joints'), so
    with the triangle inequality (only in-plane components enter a torque
    about the plane's normal) :math:`|c_k - o_i| \le \sum_{i \le m < k} L_m + r_k`
    and :math:`|\ddot c_k| \le \sum_{m < k} (|\alpha_m| + \omega_m^2) L_m
    + (|\alpha_k| + \omega_k^2) r_k`
    (:math:`r_k` the in-plane distance of link k's centre of mass from its
    axis, :math:`a_i` the armature). ``tests/test_batch.py`` checks it
    against Pinocchio's RNEA.

    Args:
        vel: Joint velocities (P, 3 N) [rad/s].
        acc: Joint accelerations (P, 3 N) [rad/s^2].
        p: The run.
        f: The finger.
        lengths: Joint-to-joint lengths (N, 3) [m] (the third, joint to tip, is unused).
        masses: Link masses (N, 3) [kg].
        com_radii: In-plane distances of the links' centres of mass from their axes (N, 3) [m].
        izz: Link inertias about the axis through the centre of mass (N, 3) [kg m^2].
        armature: Rotor inertias of the joints (N, 3) [kg m^2].
        gravity: Norm of gravity's component in the finger's plane [m/s^2].
        out: Output (3,) [N m].
    """
    j0 = 3 * f
    # links k = 0, 1, 2: absolute speed and acceleration, then |alpha_k| and
    # the bound on |c_k''| (scalars: no allocation in this per-finger call)
    w0 = vel[p, j0]
    w1 = w0 + vel[p, j0 + 1]
    w2 = w1 + vel[p, j0 + 2]
    s0 = abs(acc[p, j0])
    s1 = abs(acc[p, j0] + acc[p, j0 + 1])
    s2 = abs(acc[p, j0] + acc[p, j0 + 1] + acc[p, j0 + 2])
    l0, l1 = lengths[f, 0], lengths[f, 1]
    r0, r1, r2 = com_radii[f, 0], com_radii[f, 1], com_radii[f, 2]
    e0, e1, e2 = s0 + w0 * w0, s1 + w1 * w1, s2 + w2 * w2
    c0 = e0 * r0 + gravity
    c1 = e0 * l0 + e1 * r1 + gravity
    c2 = e0 * l0 + e1 * l1 + e2 * r2 + gravity
    m0, m1, m2 = masses[f, 0], masses[f, 1], masses[f, 2]
    t0 = m0 * r0 * c0 + m1 * (l0 + r1) * c1 + m2 * (l0 + l1 + r2) * c2
    t1 = m1 * r1 * c1 + m2 * (l1 + r2) * c2
    t2 = m2 * r2 * c2
    i0, i1, i2 = izz[f, 0] * s0, izz[f, 1] * s1, izz[f, 2] * s2
    out[0] = t0 + i0 + i1 + i2 + armature[f, 0] * abs(acc[p, j0])
    out[1] = t1 + i1 + i2 + armature[f, 1] * abs(acc[p, j0 + 1])
    out[2] = t2 + i2 + armature[f, 2] * abs(acc[p, j0 + 2])


__all__ = ["add_jt", "planar_tips", "torque_bound"]
