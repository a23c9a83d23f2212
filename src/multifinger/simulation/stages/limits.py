"""Torque saturation and joint-stop springs: the motors and end stops of a real hand."""

from __future__ import annotations

import numpy as np

from multifinger.simulation.plant_limits import PlantLimits


class LimitStage:
    r"""The torque a limited hand applies, from the controller's command.

    Each control period: the motors give what they can,
    :math:`\tau_a = \mathrm{clip}(\tau, -\tau_{max}, \tau_{max})` (logged as the
    applied torque), and each joint beyond a limit feels a spring and a damper,
    :math:`\tau_a - k\,\delta - d\,\dot q\,[\delta \ne 0]` with :math:`\delta`
    the signed penetration beyond the nearer limit. Evaluated once per control
    period and held over the plant's substeps, as the torque is.

    Args:
        limits: The joints' effort and travel limits.
        q: The joint positions this stage reads (a buffer refreshed by the
            plant) [rad].
        v: The joint velocities [rad/s].
    """

    def __init__(self, limits: PlantLimits, q: np.ndarray, v: np.ndarray) -> None:
        self.limits = limits
        self._q, self._v = q, v
        self._effort, self._neg_effort = limits.effort, -limits.effort
        self._over, self._under = np.empty_like(q), np.empty_like(q)

    def __call__(self, tau: np.ndarray, applied: np.ndarray) -> np.ndarray:
        """The torque the plant receives for the command ``tau``.

        Args:
            tau: The controller's torques (n,) [N m].
            applied: Receives the motors' (saturated) torques (n,) [N m].

        Returns:
            ``applied``, or a new array with the joint-stop torques added.
        """
        np.minimum(np.maximum(tau, self._neg_effort, out=applied), self._effort, out=applied)
        lim, q, over, under = self.limits, self._q, self._over, self._under
        np.maximum(q - lim.upper, 0.0, out=over)
        np.minimum(q - lim.lower, 0.0, out=under)
        np.add(over, under, out=over)  # penetration beyond either limit, signed
        if not over.any():
            return applied
        return applied - lim.stiffness * over - lim.damping * self._v * (over != 0.0)


__all__ = ["LimitStage"]
