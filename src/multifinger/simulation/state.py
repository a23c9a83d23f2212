"""The explicit state of a closed-loop simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass
class SimState:
    """Everything that evolves in a simulation, at one instant.

    :meth:`~multifinger.simulation.Simulator.step` returns one;
    :meth:`~multifinger.simulation.Simulator.reset` accepts one, so a run can
    be paused, saved and continued. Arrays are copies, not views of the
    simulator's buffers.

    Attributes:
        step: Control steps taken since the start.
        t: Time [s] (``step * dt``).
        q: Joint positions (n,) [rad].
        v: Joint velocities (n,) [rad/s].
        objects: State of each free object as an (n_obj, 13) array, one row
            per object: position (3) [m], quaternion (4, x y z w), linear
            velocity of the centre of mass (3) [m/s] and angular velocity (3)
            [rad/s], all in the hand base frame; (0, 13) without objects.
        contact_memory: Per-contact memory of the contact laws (for example
            the elongation of the friction springs), shaped as the scene's
            contact laws keep it; empty without objects.
        parts: The memory of every other stateful part of the closed loop,
            by part: ``"controller"`` (e.g. the grasp controller's last
            forces, counts and the allocator's warm start), ``"sensors"``
            (held and delayed readings, the random streams' positions),
            ``"noise"`` (the force noise's stream), ``"object"`` (the free
            object integrator's exact rotation, momentum and clock, and the
            soft fingers' twist) or ``"plant"`` (another engine's whole
            state, e.g. MuJoCo's). Plain data (numbers,
            strings, lists, arrays). Restoring a state restores all of it, so
            a run continues exactly as the run it was taken from.
    """

    step: int
    t: float
    q: np.ndarray
    v: np.ndarray
    objects: np.ndarray = field(default_factory=lambda: np.zeros((0, 13)))
    contact_memory: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    parts: dict[str, Any] = field(default_factory=dict)
