r"""How far a grasp can turn its object without regrasping: a quasi-static sweep.

From a held pose (the object at :math:`p, R`, the fingertip sphere centres
at :math:`c_0`, the joints at :math:`q_0`) the object is turned about a
fixed world axis in steps of :math:`\Delta\theta`, each way, with the
fingertips rolling over it as the grasp controller moves them
(:func:`~multifinger.control.grasp_controller.rolling_levers`). At each
angle the sweep checks, in this order, and stops at the first failure
(before the first step, **actuation**: the contacts must be able to exert
a pure moment about the axis, :math:`G f = [0; a]` for some forces; a
two-finger pinch about its contact line cannot, so its range there is zero
however freely the object would turn):

1. **reach**: the fingertip centres' IK (from the previous angle's
   solution) reaches its targets within ``reach_tolerance``;
2. **contact**: each fingertip still touches the surface it started on:
   the object's normal where it rolled to is within :data:`NORMAL_TOLERANCE`
   of the turned start normal (it has not rolled over an edge);
3. **joint limits**: every joint within ``[lower, upper]``;
4. **friction**: the allocator finds contact forces that hold the object
   against gravity, :math:`G f = [-m g; 0]`, inside its friction pyramids
   and normal-force bounds (the QP's own constraints);
5. **torque**: :math:`|G(q) + J^T f| \le` the effort limit per joint (the
   static torque: gravity of the fingers plus the contact forces).

The result is the angle reached each way (the last angle that passed) and
what stopped it. It is quasi-static (no dynamics, no slip of the plant's
contacts): an upper bound on what the closed loop achieves, and the range
the planner may use before it has to regrasp.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from multifinger import validation as v
from multifinger.control.grasp_controller import rolling_levers
from multifinger.exceptions import InfeasibleGraspError, SpecError
from multifinger.grasp import ForceAllocator, friction_margin, grasp_matrix
from multifinger.model.hand_model import HandModel
from multifinger.objects import RigidObject
from multifinger.trajectory import solve_fingertips

#: Largest angle between the object's normal at a rolled contact and the turned start
#: normal [rad]: the rolling model holds for a flat surface, approximately for a curved
#: one (a tip of radius r on a sphere of radius R turns its normal by r/R per radian).
NORMAL_TOLERANCE = 0.1

#: Why a sweep stopped: the checks of the module docstring, or the sweep's end.
STOP_REASONS = (
    "actuation",
    "reach",
    "contact",
    "joint limit",
    "friction",
    "torque",
    "end of sweep",
)


@dataclass(frozen=True)
class SweepLimit:
    """Where a one-way sweep stopped.

    Attributes:
        angle: The last angle that passed every check [rad] (signed).
        reason: One of :data:`STOP_REASONS` for the next step.
        detail: What failed there (the joint, the torque, the backend's message).
        min_margin: The smallest normalised friction margin over the angles
            that passed (see :func:`~multifinger.grasp.friction_margin`).
        max_torque: The largest static joint torque over them [N m].
    """

    angle: float
    reason: str
    detail: str
    min_margin: float
    max_torque: float


@dataclass(frozen=True)
class RotationRange:
    """The rotation range of a grasp about one axis.

    Attributes:
        axis: The unit axis, world (hand base) frame.
        negative: Where the sweep towards negative angles stopped.
        positive: Where the sweep towards positive angles stopped.
    """

    axis: tuple[float, float, float]
    negative: SweepLimit
    positive: SweepLimit

    @property
    def span(self) -> float:
        """Total angle reachable without regrasping [rad]."""
        return self.positive.angle - self.negative.angle


def rotation_range(
    model: HandModel,
    allocator: ForceAllocator,
    *,
    q: Sequence[float] | np.ndarray,
    position: Sequence[float] | np.ndarray,
    rotation: np.ndarray,
    shape: RigidObject,
    tip_radii: Sequence[float] | np.ndarray,
    mass: float,
    axis: Sequence[float],
    lower: np.ndarray,
    upper: np.ndarray,
    effort: np.ndarray,
    step: float = math.radians(1.0),
    max_angle: float = math.pi,
    reach_tolerance: float = 1e-4,
) -> RotationRange:
    """Sweep a held object about ``axis`` both ways (see the module docstring).

    Args:
        model: The hand (its gravity sets the load).
        allocator: The grasp's force allocator (its μ and normal-force bounds).
        q: Joint angles holding the object at its pose (nq,) [rad]; their
            fingertip centres are the grasp.
        position: The object's centre [m].
        rotation: Its orientation (3, 3), body to hand base.
        shape: The object's shape (contact points and normals).
        tip_radii: Fingertip sphere radii (N,) [m].
        mass: The object's mass [kg].
        axis: The rotation axis (3,), world frame (normalised).
        lower: Lower joint limits (nq,) [rad].
        upper: Upper joint limits (nq,) [rad].
        effort: Torque limits (nq,) [N m].
        step: Angle step [rad], > 0.
        max_angle: Largest angle swept each way [rad].
        reach_tolerance: Largest fingertip miss accepted by the IK [m].

    Raises:
        SpecError: A zero axis or a non-positive step, naming the argument.
    """
    a = np.asarray(v.vector(axis, "axis", 3), dtype=float)
    if not np.linalg.norm(a) > 0:
        raise SpecError("axis", tuple(axis), "must be a non-zero 3-vector")
    a = a / np.linalg.norm(a)
    v.positive(step, "step", "rad")
    v.positive(max_angle, "max_angle", "rad")
    q0 = np.array(q, dtype=float)
    p = np.array(v.vector(position, "position", 3, "m"))
    r0 = np.asarray(rotation, dtype=float)
    radii = np.asarray(tip_radii, dtype=float)
    centres = model.fingertip_positions(q0)
    _, _, normals = shape.sphere_contact(p, r0, centres, radii)
    offsets = (centres - p)[None]
    load = np.concatenate([-mass * model.gravity_vector, np.zeros(3)])
    # can the contacts exert a pure moment about the axis (any forces, cones aside)?
    g = grasp_matrix(centres - radii[:, None] * normals, p)
    pure = np.concatenate([np.zeros(3), a])
    forces, *_ = np.linalg.lstsq(g, pure, rcond=None)
    if float(np.abs(g @ forces - pure).max()) > 1e-6:
        detail = "the contacts cannot exert a moment about the axis (their line is parallel)"
        stop = SweepLimit(0.0, "actuation", detail, math.inf, 0.0)
        return RotationRange(tuple(a.tolist()), stop, stop)
    sweeps = [
        _sweep(
            model, allocator, shape, q0, p, r0, a, sign, offsets, normals[None], radii, load,
            lower, upper, effort, step, max_angle, reach_tolerance,
        )
        for sign in (-1.0, 1.0)
    ]  # fmt: skip
    return RotationRange(tuple(a.tolist()), sweeps[0], sweeps[1])


def _sweep(
    model: HandModel,
    allocator: ForceAllocator,
    shape: RigidObject,
    q0: np.ndarray,
    p: np.ndarray,
    r0: np.ndarray,
    axis: np.ndarray,
    sign: float,
    offsets: np.ndarray,
    normals: np.ndarray,
    radii: np.ndarray,
    load: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    effort: np.ndarray,
    step: float,
    max_angle: float,
    reach_tolerance: float,
) -> SweepLimit:
    """One way of :func:`rotation_range`."""
    q, reached = q0.copy(), 0.0
    margin, peak = math.inf, 0.0
    zero = np.zeros((1, 3))
    for k in range(1, math.floor(max_angle / step + 1e-9) + 1):
        angle = sign * k * step
        turn = (angle * axis)[None]
        relative = Rotation.from_rotvec(turn[0]).as_matrix()[None]
        lever, _, _ = rolling_levers(relative, turn, zero, zero, offsets, normals, radii)
        targets = p + lever[0]
        q_next = solve_fingertips(model, q, targets, tolerance=1e-12, iterations=30, strict=False)
        miss = float(np.abs(model.fingertip_positions(q_next) - targets).max())
        if miss > reach_tolerance:
            return SweepLimit(reached, "reach", f"the fingertips miss by {miss * 1e3:.3g} mm",
                              margin, peak)  # fmt: skip
        n = np.einsum("ij,nj->ni", relative[0], normals[0])
        _, _, surface = shape.sphere_contact(p, relative[0] @ r0, targets, radii)
        tilt = np.arccos(np.clip(np.einsum("ij,ij->i", surface, n), -1.0, 1.0))
        off = np.flatnonzero(tilt > NORMAL_TOLERANCE)
        if off.size:
            f = int(off[0])
            detail = (f"fingertip {f}: the surface normal turned {tilt[f]:.3g} rad from the "
                      "rolled one (an edge, or a curved surface)")  # fmt: skip
            return SweepLimit(reached, "contact", detail, margin, peak)
        out = np.flatnonzero((q_next < lower - 1e-12) | (q_next > upper + 1e-12))
        if out.size:
            j = int(out[0])
            detail = (f"{model.joint_names[j]} = {q_next[j]:.4g} rad outside "
                      f"[{lower[j]:.4g}, {upper[j]:.4g}]")  # fmt: skip
            return SweepLimit(reached, "joint limit", detail, margin, peak)
        points = targets - radii[:, None] * n
        try:
            forces = allocator.solve(points, -n, load, center=p, diagnose=False)
        except InfeasibleGraspError as e:
            return SweepLimit(reached, "friction", str(e), margin, peak)
        jac = model.fingertip_jacobians(q_next).reshape(3 * model.n_fingers, model.nv)
        tau = model.gravity_torques(q_next) + jac.T @ forces.reshape(-1)
        over = np.flatnonzero(np.abs(tau) > effort)
        if over.size:
            j = int(over[0])
            detail = f"{model.joint_names[j]}: |{tau[j]:.4g}| N m > {effort[j]:.4g} N m"
            return SweepLimit(reached, "torque", detail, margin, peak)
        mu = allocator.friction if hasattr(allocator, "friction") else 0.0
        margin = min(margin, float(np.min(friction_margin(-n, forces, mu, normalized=True))))
        peak = max(peak, float(np.abs(tau).max()))
        q, reached = q_next, angle
    return SweepLimit(reached, "end of sweep", f"{max_angle:g} rad swept", margin, peak)


__all__ = ["NORMAL_TOLERANCE", "STOP_REASONS", "RotationRange", "SweepLimit", "rotation_range"]
