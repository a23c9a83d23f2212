r"""Compiled arithmetic of the grasp controller's step: the object-level PD wrench.

The desired wrench on the object (docs/grasping.md),

.. math::
    f = f_{ff} - m k_p p - m k_v v, \qquad
    \tau = I_w\big(\alpha_d + k_r \log(R_d R^T) + k_w(\omega_d - \omega)\big)
           + \omega \times I_w \omega - \tau_{known},
    \quad I_w = R I_b R^T,

is a dozen 3-vector and 3 x 3 operations; as numpy calls their fixed costs
were most of the controller's own time per step. The rotation error
:math:`\log(R_d R^T)` stays Pinocchio's (``pin.log3``), computed by the caller.
"""

from __future__ import annotations

import numpy as np

from multifinger.jit import jit


@jit
def object_wrench(
    feed, pos, vel, rot, omega, inertia, kp_m, kv_m, kr, kw, rot_error, alpha_d, omega_d,
    known_torque, out,
):  # fmt: skip  # pragma: no cover - compiled
    r"""The desired object wrench into ``out`` (6,): force [N], torque [N m].

    Args:
        feed: :math:`m(a_d + k_p p_d + k_v v_d) - m g - f_{known}` (3,) [N].
        pos: Object position (3,) [m].
        vel: Its velocity (3,) [m/s].
        rot: Its rotation, body to hand base (3, 3).
        omega: Its angular velocity (3,) [rad/s].
        inertia: Body-axes inertia (3, 3) [kg m^2].
        kp_m: :math:`m k_p` [N/m].
        kv_m: :math:`m k_v` [N s/m].
        kr: Orientation gain [1/s^2].
        kw: Angular-velocity gain [1/s].
        rot_error: :math:`\log(R_d R^T)` (3,) [rad].
        alpha_d: Desired angular acceleration (3,) [rad/s^2] (zeros: hold).
        omega_d: Desired angular velocity (3,) [rad/s] (zeros: hold).
        known_torque: Known external torque (3,) [N m].
        out: Output (6,).
    """
    for a in range(3):
        out[a] = feed[a] - kp_m * pos[a] - kv_m * vel[a]
    ri = np.empty((3, 3))  # R I
    iw = np.empty((3, 3))  # I_w = R I R^T
    for r in range(3):
        for k in range(3):
            ri[r, k] = (
                rot[r, 0] * inertia[0, k] + rot[r, 1] * inertia[1, k] + rot[r, 2] * inertia[2, k]
            )
    for r in range(3):
        for c in range(3):
            iw[r, c] = ri[r, 0] * rot[c, 0] + ri[r, 1] * rot[c, 1] + ri[r, 2] * rot[c, 2]
    spin = np.empty(3)
    law = np.empty(3)
    for r in range(3):
        spin[r] = iw[r, 0] * omega[0] + iw[r, 1] * omega[1] + iw[r, 2] * omega[2]
        law[r] = alpha_d[r] + kr * rot_error[r] + kw * (omega_d[r] - omega[r])
    for r in range(3):
        out[3 + r] = iw[r, 0] * law[0] + iw[r, 1] * law[1] + iw[r, 2] * law[2]
    out[3] += omega[1] * spin[2] - omega[2] * spin[1] - known_torque[0]
    out[4] += omega[2] * spin[0] - omega[0] * spin[2] - known_torque[1]
    out[5] += omega[0] * spin[1] - omega[1] * spin[0] - known_torque[2]


@jit
def drop_line_torque(points, depth, pos, wrench):  # pragma: no cover - compiled
    r"""Remove from ``wrench`` the torque two point contacts cannot give: about their line.

    With the two touching contacts ``a``, ``b`` (``depth > 0``) and the unit
    axis ``u = (b - a) / |b - a|``, :math:`G f` only gives torques with
    :math:`u \cdot T = u \cdot ((a - p) \times F)`; the difference along ``u``
    is removed from the torque rows.

    Returns:
        The torque removed along the axis [N m].
    """
    i = -1
    j = -1
    for k in range(depth.shape[0]):
        if depth[k] > 0.0:
            if i < 0:
                i = k
            else:
                j = k
    a, b = points[i], points[j]
    d0, d1, d2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    length = max(np.sqrt(d0 * d0 + d1 * d1 + d2 * d2), 1e-12)
    u0, u1, u2 = d0 / length, d1 / length, d2 / length
    r0, r1, r2 = a[0] - pos[0], a[1] - pos[1], a[2] - pos[2]
    f0, f1, f2 = wrench[0], wrench[1], wrench[2]
    c0, c1, c2 = r1 * f2 - r2 * f1, r2 * f0 - r0 * f2, r0 * f1 - r1 * f0
    along = u0 * (wrench[3] - c0) + u1 * (wrench[4] - c1) + u2 * (wrench[5] - c2)
    wrench[3] -= along * u0
    wrench[4] -= along * u1
    wrench[5] -= along * u2
    return along


#: :func:`grasp_command`'s outcomes: the wrench is to be allocated (and, for the
#: second, its torque about two contacts' line was dropped), too few contacts
#: touch (or the grasp let go before), the object just left its target.
ALLOCATE, ALLOCATE_DROPPED, TOO_FEW, LEFT = 0, 1, 2, 3


@jit
def grasp_command(
    i, depth, min_contacts, released, pos, vel, rot, omega, p_d, release_sq, feed, inertia, gains,
    rot_error, alpha_d, omega_d, known_torque, soft, points, wrench,
):  # fmt: skip  # pragma: no cover - compiled
    r"""One step of the grasp controller's object level up to the allocation, in one call.

    The rules of :class:`~multifinger.control.grasp_controller.GraspController`
    in their order: fewer than ``min_contacts`` touching (``depth > 0``) or a
    grasp ``released`` earlier allocates nothing; an object farther than
    :math:`\sqrt{release\_sq}` from its target ``p_d[i]`` is let go; else the
    wrench (:func:`object_wrench` with row ``i`` of the references) and, for
    exactly two point contacts, :func:`drop_line_torque`.

    Args:
        i: The step's row in the references.
        depth: Penetration per fingertip (N,) [m].
        min_contacts: Contacts needed to allocate.
        released: Whether the grasp let go at an earlier step.
        pos: Object position (3,) [m].
        vel: Its velocity (3,) [m/s].
        rot: Its rotation (3, 3).
        omega: Its angular velocity (3,) [rad/s].
        p_d: Desired positions (K, 3) [m].
        release_sq: Squared release distance [m^2].
        feed: :func:`object_wrench`'s feed-forward force per step (K, 3) [N].
        inertia: Body-axes inertia (3, 3) [kg m^2].
        gains: :math:`(m k_p, m k_v, k_r, k_w)` (4,).
        rot_error: :math:`\log(R_d R^T)` of this step (3,) [rad].
        alpha_d: Desired angular accelerations (K, 3) [rad/s^2].
        omega_d: Desired angular velocities (K, 3) [rad/s].
        known_torque: Known external torque per step (K, 3) [N m].
        soft: Soft-finger contacts (no torque is dropped).
        points: Contact points (N, 3) [m].
        wrench: Output (6,) [N, N m], written when the outcome is an allocation.

    Returns:
        ``(outcome, touching)``: one of :data:`ALLOCATE`,
        :data:`ALLOCATE_DROPPED`, :data:`TOO_FEW`, :data:`LEFT`, and the
        number of touching contacts.
    """
    touching = 0
    for k in range(depth.shape[0]):
        if depth[k] > 0.0:
            touching += 1
    if touching < min_contacts or released:
        return TOO_FEW, touching
    o0, o1, o2 = pos[0] - p_d[i, 0], pos[1] - p_d[i, 1], pos[2] - p_d[i, 2]
    if o0 * o0 + o1 * o1 + o2 * o2 > release_sq:
        return LEFT, touching
    object_wrench(
        feed[i], pos, vel, rot, omega, inertia, gains[0], gains[1], gains[2], gains[3], rot_error,
        alpha_d[i], omega_d[i], known_torque[i], wrench,
    )  # fmt: skip
    if touching == 2 and not soft:  # two point contacts: no moment about their line
        if abs(drop_line_torque(points, depth, pos, wrench)) > 1e-9:  # [N m]
            return ALLOCATE_DROPPED, touching
    return ALLOCATE, touching


__all__ = [
    "ALLOCATE",
    "ALLOCATE_DROPPED",
    "LEFT",
    "TOO_FEW",
    "drop_line_torque",
    "grasp_command",
    "object_wrench",
]
