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


__all__ = ["object_wrench"]
