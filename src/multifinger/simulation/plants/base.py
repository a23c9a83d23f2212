"""What the closed-loop driver needs of a plant: the :class:`Plant` protocol.

A plant is the physics of one hand (and what it touches) written once: the
driver (:mod:`multifinger.simulation.driver`) runs the same control period
over any of them,

    plan → plant.kinematics() → sense → control → stages → plant.step(τ) × substeps
    → log and check,

so torque saturation, joint stops, sensors and their faults, the controller's
plan and the divergence and stop checks are written once, in the driver and
its stages, and every plant gets them.

Buffers, not return values: a plant owns a row ``[q; v; X; Ẋ; F]``
(2 n + 9 N floats: the joints, then the fingertips' positions, velocities and
their forces on the object, each (N, 3)) that :meth:`Plant.kinematics` refreshes
in place, and, with a free object, an object row in the layout of
:class:`~multifinger.simulation.object_world.ObjectWorld` (pose, twist and each
fingertip's contact) and the :class:`~multifinger.simulation.object_world.GraspIO`
views a grasp controller reads. The driver binds views of these once per reset,
so a step costs no allocation and no attribute lookups.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from multifinger.model.hand_model import HandModel
from multifinger.simulation.object_world import GraspIO
from multifinger.simulation.state import SimState


@runtime_checkable
class Plant(Protocol):
    """The physics a closed-loop driver steps.

    Attributes:
        hand: The true hand (its joint and fingertip layout).
        row: ``[q; v; X; Ẋ; F]`` (2 n + 9 N,), refreshed by :meth:`kinematics`;
            its first 2 n floats are the joint state the plant integrates.
        object_row: The free object's row (pose, twist, contacts), or None
            without a free object.
        grasp: What a grasp controller measures of the object (views), or None.
        applied_force: True if after :meth:`step` the row's force block holds
            the force applied over the step (a linearly implicit contact),
            which the driver then logs instead of the one sensed before it.
        name: The engine's name (``"pinocchio"``, ``"mujoco"``), for results.
        failure: Why the plant's state became unusable (e.g. MuJoCo reset it),
            or None; the driver adds it to its divergence report.
    """

    hand: HandModel
    row: np.ndarray
    object_row: np.ndarray | None
    grasp: GraspIO | None
    applied_force: bool
    name: str
    failure: str | None

    def reset(self, q: np.ndarray, v: np.ndarray, h: float, state: SimState | None = None) -> None:
        """Put the plant at ``(q, v)`` (with ``state``, its object and memory); steps of ``h`` [s].

        The plant binds its step kernels for that step size here.
        """

    def state(self) -> tuple[np.ndarray | None, np.ndarray | None, dict[str, Any] | None]:
        """The object's (1, 13) state row, the contact memory and the exact part, or Nones."""

    def restore(self, part: dict[str, Any]) -> None:
        """Continue from the exact part :meth:`state` returned (after :meth:`reset`)."""

    def kinematics(self) -> None:
        """Refresh the row (fingertips, contact forces) and the object's views at the state."""

    def step(self, tau: np.ndarray) -> None:
        """Advance the plant by one step (the ``h`` of :meth:`reset`) under joint torques ``tau``.

        Afterwards the row's joint state is the new state (the rest of the row
        is refreshed by the next :meth:`kinematics`).
        """

    def check(self, dt: float, substeps: int) -> None:
        """Refuse a step the plant cannot take stably (e.g. a contact too stiff)."""


__all__ = ["Plant"]
