"""The computed-torque joint loop, eq. (34)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from multifinger.control.gains import JointPDGains
from multifinger.control.stability import check_joint_gains
from multifinger.model.hand_model import HandModel


class ComputedTorque:
    r"""Computed torque with a PD per joint, eq. (34).

    .. math::
        \tau = M(q)\,(\ddot q_d + K_v \dot e + K_p e) + D(q,\dot q)\dot q + G(q)
               + J^T F_{tip}, \qquad e = q_d - q,

    evaluated as one RNEA call, :math:`\mathrm{RNEA}(q, \dot q, \ddot q_d +
    K_v\dot e + K_p e)`, plus the contact feed-forward :math:`J^T F` of the
    measured force. With an exact model the error obeys
    :math:`\ddot e + k_v\dot e + k_p e = 0` (eq. 35).

    Args:
        model: The controller's model of the hand (may differ from the plant).
        gains: Joint PD gains.
        compensate_contact: Add :math:`J^T F` (eq. 34's :math:`F_{tips}`).
    """

    def __init__(
        self, model: HandModel, gains: JointPDGains, *, compensate_contact: bool = True
    ) -> None:
        check_joint_gains(gains)
        self.model = model
        self.gains = gains
        self.compensate_contact = compensate_contact

    def command_acceleration(
        self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray, a_d: np.ndarray
    ) -> np.ndarray:
        r""":math:`\ddot q_d + K_v(\dot q_d - \dot q) + K_p(q_d - q)` [rad/s^2]."""
        return a_d + self.gains.kv * (v_d - v) + self.gains.kp * (q_d - q)

    def torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
        jacobian: np.ndarray | None = None,
        force: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint torques of eq. (34) [N m].

        Args:
            q: Measured joint positions (n,) [rad].
            v: Measured joint velocities (n,) [rad/s].
            q_d: Desired positions (n,) [rad].
            v_d: Desired velocities (n,) [rad/s].
            a_d: Desired accelerations (n,) [rad/s^2].
            jacobian: Stacked fingertip Jacobian (3 N, n), with ``force``.
            force: Measured fingertip forces on the object (N, 3) [N].
        """
        m = self.model
        a = self.command_acceleration(q, v, q_d, v_d, a_d)
        tau = pin.rnea(m.model, m.data, q, v, a).copy()
        if self.compensate_contact and jacobian is not None and force is not None:
            tau += jacobian.T @ np.asarray(force).reshape(-1)
        return tau
