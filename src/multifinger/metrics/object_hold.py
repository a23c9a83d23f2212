r"""Metrics of a held object: pose error, drop, slip, friction margin, allocation.

Definitions (also in ``docs/grasping.md``), over the K samples of a run with
a free object, :math:`p_d(t), R_d(t)` the object's target:

* ``object.max_position_error_mm``: :math:`\max_k \lVert p_k - p_d(t_k)\rVert`.
* ``object.max_orientation_error_deg``: :math:`\max_k \angle(R_d R_k^T)`.
* ``object.final_orientation_error_deg``: :math:`\angle(R_d R_K^T)` at the last sample.
* ``object.dropped``: the object was at some sample farther than
  ``drop_distance`` (default 3 cm) from its target, or no fingertip touches
  it at the end.
* ``object.drop_time_s``: when it dropped: the first sample beyond
  ``drop_distance``, else the last sample at which a fingertip touched it
  (:math:`t_0` if none ever did); None if it was held (:func:`drop_time`).
* ``object.verdict``: ``"held"``, ``"dropped"``, ``"thrown"`` or
  ``"not grasped"``. ``"thrown"`` is a drop in which the object went farther
  than ``throw_distance`` (default 1 m, :data:`THROW_DISTANCE`) from its
  target in a direction gravity does not explain: the displacement less its
  downward (along-gravity) part is longer than 1 m (a push flung it away; a
  released object only falls). A run without a grasp (no ``[grasp]``:
  nothing tried to hold the object, e.g. a box resting on a slope) has no
  drop verdict: ``dropped`` and ``drop_time_s`` are None, the verdict is
  ``"not grasped"``, and ``displacement_mm`` says how far it moved.
* ``object.displacement_mm``: distance of the final centre of mass from the
  initial one.
* ``contacts.max_slip_mm``: for each fingertip, the length of its path over
  the object's surface while touching, :math:`\sum_k \lVert v_{t,k}\rVert\,dt`
  (relative tangential velocity); the largest over the fingertips.
* ``contacts.min_friction_margin``: the smallest normalised margin of a
  touching fingertip's force to the plant's true cone,
  :math:`(\mu f_n - \lVert f_t\rVert)/(\sqrt{1+\mu^2}\lVert f\rVert)
  = \sin(\arctan\mu - \theta)` (0 on the cone, < 0 outside; 1 is not
  reached); None when no fingertip ever touched.

A run stopped early (``result.stopped_early``, e.g. by
:class:`~multifinger.simulation.ObjectDropped`) is scored over the samples
it simulated: its ``dropped`` verdict is that of the full run (the 3 cm
criterion cannot be undone later), but its maxima are those up to the stop
(a dropped object's ``max_position_error_mm`` is then its error shortly after
the drop, not the distance it fell by the end of the requested duration).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from multifinger.control.object_trajectory import ObjectTrajectory
from multifinger.grasp import friction_margin
from multifinger.objects.body_state import quaternions_to_rotations
from multifinger.simulation.result import SimulationResult
from multifinger.simulation.stop_condition import DROP_DISTANCE, target_distance

#: Distance from the target [m] beyond which a dropped object, moved by more
#: than gravity explains, is reported ``"thrown"`` (see the module docstring).
THROW_DISTANCE = 1.0


def thrown(
    displacement: np.ndarray, gravity: np.ndarray | None, throw_distance: float = THROW_DISTANCE
) -> bool:
    """Whether an object moved by ``displacement`` (K, 3) [m] was thrown, not let fall.

    The downward part of each displacement (along ``gravity`` (3,) [m/s^2])
    is what a fall explains; the rest (sideways, or upward) longer than
    ``throw_distance`` [m] at some sample is a throw. Without gravity (None
    or zero) any displacement beyond ``throw_distance`` is.
    """
    d = np.asarray(displacement, dtype=float).reshape(-1, 3)
    g = np.zeros(3) if gravity is None else np.asarray(gravity, dtype=float)
    norm = float(np.linalg.norm(g))
    if norm > 0.0:
        down = g / norm
        fall = np.maximum(d @ down, 0.0)
        d = d - fall[:, None] * down
    return bool((np.linalg.norm(d, axis=1) > throw_distance).any())


def drop_time(
    t: np.ndarray,
    distance: np.ndarray,
    touching: np.ndarray,
    drop_distance: float = DROP_DISTANCE,
) -> float | None:
    """When a run dropped its object [s], or None if it held it (``object.dropped``).

    Args:
        t: Sample times (K,) [s].
        distance: The object's distance from its target (K,) [m]
            (:func:`~multifinger.simulation.stop_condition.target_distance`).
        touching: Whether each fingertip touches it (K, N).
        drop_distance: See the module docstring [m].
    """
    far = distance > drop_distance
    if far.any():
        return float(t[int(far.argmax())])
    touched = touching.any(axis=1)
    if touched[-1]:
        return None
    if not touched.any():
        return float(t[0])
    return float(t[len(touched) - 1 - int(touched[::-1].argmax())])


def object_summary(
    result: SimulationResult,
    target: ObjectTrajectory,
    friction: float,
    *,
    drop_distance: float = DROP_DISTANCE,
    grasped: bool = True,
    gravity: np.ndarray | None = None,
    throw_distance: float = THROW_DISTANCE,
) -> dict[str, Any]:
    """The ``object`` and ``contacts`` entries of a run's summary.

    Args:
        result: A run with a free object (``result.objects``).
        target: The object's target motion.
        friction: The plant's true fingertip friction coefficient μ.
        drop_distance: See the module docstring [m].
        grasped: A grasp controller tried to hold the object (a scenario's
            ``[grasp]``); False: no drop verdict (``dropped`` is None).
        gravity: Gravity in the hand base frame (3,) [m/s^2], for the
            ``"thrown"`` verdict; None: no gravity.
        throw_distance: See the module docstring [m].

    Returns:
        ``{"object": {...}, "contacts": {...}}`` with the keys defined above.

    Raises:
        ValueError: If the run has no free object.
    """
    o = result.objects
    if o is None:
        raise ValueError("the run has no free object")
    distance = target_distance(target, result.t, o.position)  # as ObjectDropped decides
    rotations = quaternions_to_rotations(o.quaternion)
    wanted = target.rotations(result.t) if target.rotates else target.rotation  # a pose goal
    relative = wanted @ np.transpose(rotations, (0, 2, 1))
    cos = np.clip((np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    touching = o.contact_depth > 0.0
    dt = float(result.t[1] - result.t[0]) if result.n_samples > 1 else 0.0
    slip = (np.linalg.norm(o.slip_velocity, axis=2) * touching * dt).sum(axis=0)
    # Every touching (sample, fingertip) pair in one call: the same rows, element by
    # element, as one call per sample, without 1 000 small calls per simulated second.
    margin = None  # no fingertip ever touched
    if touching.any():
        margins = friction_margin(
            -o.contact_normals[touching], result.contact_force[touching], friction, normalized=True
        )
        margin = float(np.min(margins))
    t_drop = drop_time(result.t, distance, touching, drop_distance) if grasped else None
    if not grasped:
        verdict = "not grasped"
    elif t_drop is None:
        verdict = "held"
    else:
        away = o.position - target.sample(result.t)[0]
        verdict = "thrown" if thrown(away, gravity, throw_distance) else "dropped"
    return {
        "object": {
            "dropped": (t_drop is not None) if grasped else None,
            "verdict": verdict,
            "drop_time_s": t_drop,
            "displacement_mm": float(np.linalg.norm(o.position[-1] - o.position[0]) * 1e3),
            "max_position_error_mm": float(distance.max() * 1e3),
            "final_position_error_mm": float(distance[-1] * 1e3),
            "max_orientation_error_deg": float(np.degrees(np.arccos(cos)).max()),
            "final_orientation_error_deg": float(np.degrees(np.arccos(cos[-1]))),
            "final_position_m": o.position[-1].tolist(),
        },
        "contacts": {
            "max_slip_mm": float(slip.max() * 1e3),
            "min_friction_margin": margin,
            "sliding_fraction": float(o.contact_sliding[touching].mean())
            if touching.any()
            else 0.0,
        },
    }


__all__ = ["DROP_DISTANCE", "THROW_DISTANCE", "drop_time", "object_summary", "thrown"]
