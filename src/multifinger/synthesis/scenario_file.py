"""A scenario that reproduces a synthesized grasp, in today's scenario format.

The scenario holds the object with the object-level controller and QP
allocation (``docs/scenarios.md``), from joint angles found by synthesis:

* without a ground the object floats where it was given, so the hand starts
  **at the grasp** (``q0 = q``: every used fingertip ``depth`` into the
  object, as the built-in ``tripod-hold``) and holds it (a step reference to
  ``q`` itself);
* with a ground the object rests on it, so the hand starts **at the
  pre-grasp** and closes onto the grasp with a minimum-jerk
  ``point_to_point`` reference over ``approach_time`` (as ``trifinger-lift``).

The controller's friction, facets and normal-force bounds are the ones the
grasp was synthesized with; the plant's friction (``contact.friction``) is
``plant_friction`` (default: the same).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import tomli_w

from multifinger.exceptions import SpecError
from multifinger.model.orientation import Orientation
from multifinger.objects import Ground
from multifinger.scenarios.grasp_sections import ObjectSpec
from multifinger.synthesis.grasp import Grasp


def _floats(values: Any, digits: int = 9) -> list[float]:
    return [round(float(x), digits) + 0.0 for x in values]  # + 0.0: no -0.0 in files


def grasp_scenario(
    grasp: Grasp,
    *,
    hand: str,
    obj: ObjectSpec,
    min_normal_force: float,
    max_normal_force: float,
    facets: int = 8,
    orientation: Orientation | None = None,
    ground: Ground | None = None,
    plant_friction: float | None = None,
    tip_radius: float | None = None,
    duration: float = 3.0,
    approach_time: float = 1.0,
    lift: float = 0.0,
    gravity_vector: Any = None,
    name: str = "synthesized-grasp",
    description: str = "",
    links: bool = True,
    handover: float = 0.0,
) -> dict[str, Any]:
    """The scenario document (a dict that :func:`multifinger.scenarios.scenario_from_dict` reads).

    Args:
        grasp: The synthesized grasp.
        hand: The scenario's ``hand``: a preset, a named hand or a hand TOML
            path (written as given: make a file path absolute first).
        obj: The object (shape, mass, pose).
        min_normal_force: Smallest normal force of the controller [N].
        max_normal_force: Largest normal force [N].
        facets: Pyramid facets of the allocator.
        orientation: Hand orientation (None: upright).
        ground: The ground the object rests on, or None.
        plant_friction: The plant's μ (default: the grasp's).
        tip_radius: ``contact.tip_radius`` [m] (None: the hand's own tips).
        links: ``contact.links``: whether the fingers' links touch the object
            in the plant. Pass False for a URDF hand: its links are bounding
            capsules of its meshes (docs/simulation.md), which may touch an
            object the meshes clear, as the built-in TriFinger scenarios say.
        duration: Simulated time [s].
        approach_time: With a ground, the time from the pre-grasp to the grasp [s].
        lift: Lift the object this far against gravity [m] (0: hold it where
            it is): one ``[[grasp.waypoints]]`` reached 1 s after the grasp is
            closed (with a ground: after ``approach_time`` + 1 s), moving 1 s;
            the scenario's duration is extended to 1 s after it if shorter.
        gravity_vector: The hand's gravity vector (which way ``lift`` is up).
        name: Scenario name.
        description: Free text.
        handover: Without a ground, the time over which a support hands the
            object's weight to the grasp [s] (0: none, the object is free
            from t = 0): a known ``[[disturbance]]`` carrying m g against
            gravity at t = 0 that fades linearly to zero (``fade``), so the
            fingers build their forces while the support lets go, as they
            would lifting the object off a table or a fixture
            (docs/synthesis.md, "The hand-over").

    Raises:
        SpecError: If ``handover`` is negative, not finite, not shorter than
            the hold before the lift (1 s), or given with a ground or without
            ``gravity_vector``.
    """
    with_ground = ground is not None
    if not (math.isfinite(handover) and 0.0 <= handover < 1.0):
        raise SpecError("handover", handover, "must be in [0, 1) s (the hold before the lift)")
    if with_ground and handover > 0.0:
        raise SpecError("handover", handover, "must be 0 with a ground: the object rests on it")
    if handover > 0.0 and gravity_vector is None:
        raise SpecError("gravity_vector", None, "is needed with a handover (m g is carried)")
    q0 = grasp.q_pregrasp if with_ground else grasp.q
    reference: dict[str, Any] = (
        {"type": "point_to_point", "final": _floats(grasp.q), "duration": float(approach_time)}
        if with_ground
        else {"type": "step", "final": _floats(grasp.q)}
    )
    obj_table: dict[str, Any] = {"shape": obj.shape, "mass": float(obj.mass)}
    for key in ("radius", "length"):
        if getattr(obj, key) is not None:
            obj_table[key] = float(getattr(obj, key))
    if obj.size is not None:
        obj_table["size"] = _floats(obj.size)
    obj_table["position"] = _floats(obj.position)
    if tuple(obj.quaternion) != (0.0, 0.0, 0.0, 1.0):
        obj_table["quaternion"] = _floats(obj.quaternion)
    contact: dict[str, Any] = {
        "model": "coulomb",
        "stiffness": 1000.0,
        "damping": 1.0,
        "friction": float(grasp.friction if plant_friction is None else plant_friction),
    }
    if tip_radius is not None:
        contact["tip_radius"] = float(tip_radius)
    if not links:
        contact["links"] = False
    grasp_table: dict[str, Any] = {
        "allocation": "qp",
        "friction": float(grasp.friction),
        "facets": int(facets),
        "min_normal_force": float(min_normal_force),
        "max_normal_force": float(max_normal_force) if math.isfinite(max_normal_force) else "inf",
        "min_contacts": grasp.n_contacts,
    }
    if grasp.parked:  # open fingers that hold still while the object moves
        grasp_table["parked"] = list(grasp.parked)
    if lift > 0.0:
        import numpy as np

        gravity = np.asarray(gravity_vector if gravity_vector is not None else (0, -1, 0), float)
        up = -gravity / np.linalg.norm(gravity)
        reached = (approach_time if with_ground else 0.0) + 2.0
        grasp_table["waypoints"] = [
            {
                "time": reached,
                "position": _floats(np.asarray(obj.position) + lift * up),
                "duration": 1.0,
            }
        ]
        duration = max(duration, reached + 1.0)
    doc: dict[str, Any] = {
        "name": name,
        "description": description
        or (
            f"synthesized grasp ({', '.join(grasp.tip_frames)}): epsilon "
            f"{grasp.quality.epsilon:.4g}, sigma_min {grasp.quality.sigma_min:.4g}"
        ),
        "hand": hand,
        "duration": float(duration),
        "q0": _floats(q0),
    }
    if orientation is not None and orientation != Orientation():
        doc["orientation"] = {
            "roll": float(orientation.roll),
            "pitch": float(orientation.pitch),
            "yaw": float(orientation.yaw),
        }
    doc["reference"] = reference
    doc["object"] = obj_table
    if ground is not None:
        doc["ground"] = {
            "point": _floats(ground.point),
            "normal": _floats(ground.normal),
            "friction": float(ground.friction),
            "stiffness": float(ground.stiffness),
            "damping": float(ground.damping),
        }
    doc["contact"] = contact
    doc["grasp"] = grasp_table
    if handover > 0.0:
        import numpy as np

        support = -float(obj.mass) * np.asarray(gravity_vector, dtype=float)  # m g, upwards
        doc["disturbance"] = [
            {
                "start": 0.0,
                "duration": float(handover),
                "force": _floats(support),
                "known": True,
                "fade": True,
            }
        ]
    return doc


def scenario_text(doc: dict[str, Any]) -> str:
    """The TOML text of a scenario document, with a header saying where it came from."""
    header = (
        "# Written by `multifinger grasp` (grasp synthesis, docs/synthesis.md): the joint\n"
        "# angles below were synthesized, not hand-computed. Run it with\n"
        "#   multifinger simulate THIS_FILE.toml\n"
    )
    return header + tomli_w.dumps(doc)


def absolute_hand(hand: str, base_dir: str | Path = ".") -> str:
    """``hand`` itself if it is a name, else the absolute path of the hand file."""
    from multifinger.model.resolve import hand_names

    if hand in hand_names():
        return hand
    return str((Path(base_dir) / hand).resolve())


__all__ = ["absolute_hand", "grasp_scenario", "scenario_text"]
