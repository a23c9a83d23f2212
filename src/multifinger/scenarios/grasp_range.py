"""The rotation range of a scenario's grasp (:func:`~multifinger.control.rotation_range`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from multifinger import validation as v
from multifinger.control.grasp_controller import GraspController
from multifinger.control.rotation_range import RotationRange, rotation_range
from multifinger.exceptions import SpecError
from multifinger.scenarios.scenario import Scenario
from multifinger.trajectory import solve_fingertips


def grasp_rotation_range(
    sc: Scenario,
    axis: Sequence[float],
    *,
    at: float,
    step: float = math.radians(1.0),
    max_angle: float = math.pi,
) -> RotationRange:
    """How far the grasp of ``sc`` can turn its object about ``axis`` at time ``at``.

    The grasp is the planned one: the hand reference at ``at`` with its
    fingertips moved with the object's target (as the grasp controller
    moves them), the object at its target pose then; the limits are the
    plant's (joint travel, effort; none without a limit stage) and the
    allocator's (μ, normal forces).

    Args:
        sc: A scenario with ``[object]`` and ``[grasp]``.
        axis: Rotation axis, hand base frame.
        at: When [s], e.g. after a lift.
        step: Angle step [rad].
        max_angle: Largest angle swept each way [rad].

    Raises:
        SpecError: A scenario without a grasp, or ``at`` outside the run.
    """
    if sc.grasp is None or sc.object is None:
        raise SpecError("grasp", None, "the scenario has no [object] and [grasp] to sweep")
    v.in_range(at, "at", 0.0, sc.duration, "s")
    sim, _ = sc.build()
    controller = sim.controller
    assert isinstance(controller, GraspController)
    model = controller.model
    t = np.array([at])
    q_plan = sim.reference.sample(t)[0][0]
    target = sc.object_target()
    p_d = target.sample(t)[0][0]
    r_d = target.rotations(t)[0]
    tips = model.fingertip_positions(q_plan) + (p_d - target.position)
    q = solve_fingertips(model, q_plan, tips, tolerance=1e-12, iterations=50, strict=False)
    limits = sim.limits
    n = model.nv
    lower = limits.lower if limits is not None else np.full(n, -np.inf)
    upper = limits.upper if limits is not None else np.full(n, np.inf)
    effort = limits.effort if limits is not None else np.full(n, np.inf)
    return rotation_range(
        model,
        controller.allocator,
        q=q,
        position=p_d,
        rotation=np.asarray(r_d),
        shape=sc.object.body(),
        tip_radii=controller.tip_radii,
        mass=controller.mass,
        axis=axis,
        lower=lower,
        upper=upper,
        effort=effort,
        step=step,
        max_angle=max_angle,
    )


__all__ = ["grasp_rotation_range"]
