"""Torque saturation and joint-stop springs: the motors and end stops of a real hand.

The law is written once, as two compiled scalar helpers (:func:`saturated`,
:func:`with_stop`): :class:`LimitStage` applies them to one run's joints for
the closed-loop driver (every plant), and the lockstep
:class:`~multifinger.simulation.BatchSimulator` inlines the same helpers in
its P-run kernels, so a batched run equals a single one.
"""

from __future__ import annotations

import numpy as np

from multifinger.jit import jit, jit_inline
from multifinger.simulation.plant_limits import PlantLimits


@jit_inline
def saturated(t: float, effort: float) -> float:  # pragma: no cover - compiled
    """``t`` clipped to ``[-effort, effort]`` (NaN stays NaN, as with np.maximum/np.minimum)."""
    if t < -effort:
        return -effort
    if t > effort:
        return effort
    return t


@jit_inline
def with_stop(
    t: float, q: float, v: float, lower: float, upper: float, k: float, d: float
) -> float:  # pragma: no cover - compiled
    """Torque ``t`` plus a joint's stop spring ``-k o - d v``, ``o`` its signed penetration.

    ``t`` is returned unchanged inside the limits.
    """
    above, below = q - upper, q - lower
    o = (above if not above <= 0.0 else 0.0) + (below if not below >= 0.0 else 0.0)
    if o != 0.0:
        t = (t - k * o) - d * v
    return t


@jit
def limit_torques(
    tau: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    effort: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
    applied: np.ndarray,
    total: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """One run's motor torques (``applied``) and what the joints feel (``total``), (n,) each."""
    for i in range(len(tau)):
        t = saturated(tau[i], effort[i])
        applied[i] = t
        total[i] = with_stop(t, q[i], v[i], lower[i], upper[i], stiffness[i], damping[i])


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
        self._law = tuple(
            np.ascontiguousarray(a, dtype=float)
            for a in (limits.effort, limits.lower, limits.upper, limits.stiffness, limits.damping)
        )
        self._total = np.empty_like(q)

    def __call__(self, tau: np.ndarray, applied: np.ndarray) -> np.ndarray:
        """The torque the plant receives for the command ``tau``.

        Args:
            tau: The controller's torques (n,) [N m].
            applied: Receives the motors' (saturated) torques (n,) [N m].

        Returns:
            The torques with the joint-stop springs added (the stage's buffer,
            overwritten at the next call).
        """
        limit_torques(tau, self._q, self._v, *self._law, applied, self._total)
        return self._total


__all__ = ["LimitStage", "limit_torques", "saturated", "with_stop"]
