"""Physical plausibility of a scenario's start: an object may not start inside the hand.

Refused (with a :class:`~multifinger.exceptions.SpecError` naming the field):

* an object intersecting the palm box (generated hands) by more than
  :data:`PALM_TOLERANCE`;
* a fingertip sphere pressing into the object by more than
  :data:`TIP_TOLERANCE` at ``q0`` (a grasp may start in light contact).

The ground is checked by :class:`~multifinger.objects.ObjectScene` (its
``start_tolerance``).
"""

from __future__ import annotations

import numpy as np

from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel
from multifinger.objects import BodyState, Box, RigidObject

#: How far an object may overlap the palm at the start [m].
PALM_TOLERANCE = 1e-3
#: How far a fingertip may press into the object at the start [m].
TIP_TOLERANCE = 3e-3


def check_fixed_sphere(hand: HandModel, center: np.ndarray, radius: float) -> None:
    """Refuse a fixed spherical object (``spring_damper``) that overlaps the palm.

    Raises:
        SpecError: Field ``center`` with the overlap found.
    """
    if hand.spec is None or radius <= 0:
        return
    palm = hand.spec.palm
    box = Box(mass=1.0, size=tuple(palm.size))
    c = np.asarray(center, dtype=float)
    overlap = float(box.sphere_contact(palm.center, np.eye(3), c[None], radius)[0][0])
    if overlap > PALM_TOLERANCE:
        inside = "entirely " if overlap >= 2 * radius else ""
        raise SpecError(
            "center",
            c.tolist(),
            f"the sphere (radius {radius * 1e3:.3g} mm) is {inside}inside the palm by "
            f"{overlap * 1e3:.3g} mm (at most {PALM_TOLERANCE * 1e3:g} mm allowed): move it off "
            "the palm",
        )


def palm_overlap(
    hand: HandModel, body: RigidObject, position: np.ndarray, rotation: np.ndarray
) -> float:
    """How deep an object at a pose overlaps a generated hand's palm box [m] (<= 0: clear).

    The object's ground points (its vertices, or a capsule's segment ends with
    its radius) and its centre against the palm box, and the palm's corners
    against the object. A hand without a spec (a URDF hand) has no palm box: 0.

    Args:
        hand: The hand.
        body: The object.
        position: Its centre of mass (3,) [m], hand base frame.
        rotation: Body to hand base (3, 3).
    """
    if hand.spec is None:
        return 0.0
    position = np.asarray(position, dtype=float)
    palm = hand.spec.palm
    box = Box(mass=1.0, size=tuple(palm.size))
    center, eye = palm.center, np.eye(3)
    if body.kind == "sphere":
        return float(box.sphere_contact(center, eye, position[None], body.radius)[0][0])
    points = np.vstack([body.ground_points() @ rotation.T + position, position])
    offset = body._plane_offset  # a capsule's ground points are its segment's ends
    overlap = float(box.sphere_contact(center, eye, points, offset)[0].max())
    corners = center + 0.5 * palm.size * np.array(
        [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    )
    return max(overlap, float(body.sphere_contact(position, rotation, corners, 0.0)[0].max()))


def check_object_start(
    hand: HandModel,
    body: RigidObject,
    state: BodyState,
    q0: np.ndarray,
    tip_radius: np.ndarray,
) -> None:
    """Refuse an object that starts inside the palm or deep under a fingertip.

    Args:
        hand: The plant.
        body: The object.
        state: Its initial state.
        q0: The hand's initial joint angles [rad].
        tip_radius: Fingertip sphere radii (N,) [m].

    Raises:
        SpecError: Field ``position`` with the overlap found.
    """
    position, rotation = np.asarray(state.position), state.rotation
    if hand.spec is not None:
        overlap = palm_overlap(hand, body, position, rotation)
        if overlap > PALM_TOLERANCE:
            raise SpecError(
                "position",
                list(state.position),
                f"the {body.kind} starts {overlap * 1e3:.3g} mm inside the palm (at most "
                f"{PALM_TOLERANCE * 1e3:g} mm allowed): move it off the palm",
            )
    tips = hand.fingertip_positions(np.asarray(q0, dtype=float))
    depth = body.sphere_contact(position, rotation, tips, tip_radius)[0]
    worst = int(np.argmax(depth))
    if depth[worst] > TIP_TOLERANCE:
        raise SpecError(
            "position",
            list(state.position),
            f"fingertip {hand.tip_frames[worst]} starts {depth[worst] * 1e3:.3g} mm inside the "
            f"{body.kind} at q0 (at most {TIP_TOLERANCE * 1e3:g} mm allowed)",
        )


__all__ = [
    "PALM_TOLERANCE",
    "TIP_TOLERANCE",
    "check_fixed_sphere",
    "check_object_start",
    "palm_overlap",
]
