"""The impedance outer loop, eqs (54)-(56)."""

from __future__ import annotations

import numpy as np

from multifinger.control.gains import ImpedanceGains
from multifinger.control.stability import check_impedance_gains


class Impedance:
    r"""PD impedance control in task space, eqs (54)-(56).

    .. math::
        \Delta X_{stiffness} = K_{F1} F, \quad
        \Delta\dot X_{damping} = K_{F2} F, \\
        \Delta X_D = X_D - X - \Delta X_{stiffness}, \quad
        \Delta\dot X_D = \dot X_D - \dot X - \Delta\dot X_{damping}, \\
        \tau_{imp} = J^T (K'_P \Delta X_D + K'_V \Delta\dot X_D).

    Args:
        gains: The four impedance gains.
        stiffness: Contact stiffness :math:`k_e` [N/m] for eq. (74)'s check.

    Raises:
        UnstableGainsError: If the gains violate eq. (74)'s bounds.
    """

    def __init__(self, gains: ImpedanceGains, stiffness: float) -> None:
        check_impedance_gains(gains, stiffness)
        self.gains = gains
        self.stiffness = stiffness

    def task_force(
        self,
        x: np.ndarray,
        xdot: np.ndarray,
        x_d: np.ndarray,
        xdot_d: np.ndarray,
        force: np.ndarray,
    ) -> np.ndarray:
        r""":math:`K'_P \Delta X_D + K'_V \Delta\dot X_D` per fingertip, (N, 3) [N].

        Args:
            x: Fingertip positions (N, 3) [m].
            xdot: Fingertip velocities (N, 3) [m/s].
            x_d: Desired positions (N, 3) [m].
            xdot_d: Desired velocities (N, 3) [m/s].
            force: Measured fingertip forces on the object (N, 3) [N].
        """
        g = self.gains
        dx = x_d - x - g.kf1 * force
        dxdot = xdot_d - xdot - g.kf2 * force
        return g.kp * dx + g.kv * dxdot

    def torque(
        self,
        jacobian: np.ndarray,
        x: np.ndarray,
        xdot: np.ndarray,
        x_d: np.ndarray,
        xdot_d: np.ndarray,
        force: np.ndarray,
    ) -> np.ndarray:
        r""":math:`\tau_{imp}` of eq. (56) [N m]; ``jacobian`` is (3 N, n)."""
        return jacobian.T @ self.task_force(x, xdot, x_d, xdot_d, force).reshape(-1)
