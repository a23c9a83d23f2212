"""Joint references from fingertip goals, and fingertip references from joint ones.

:func:`joint_goal_for_tips` turns fingertip targets (the paper's Test 2 moves a
fingertip from a start point to a target) into a joint configuration by the
closed-form planar inverse kinematics of :meth:`HandModel.inverse_kinematics`;
:func:`tip_step` and :func:`tip_point_to_point` wrap it into joint
trajectories. :func:`fingertip_reference` maps a joint trajectory back to the
fingertip positions and velocities an impedance controller tracks.

A planar three-link finger reaching a point has one redundant degree of
freedom, the absolute distal angle φ = θ1 + θ2 + θ3. When ``phi`` is None the
rule is: **phi=None keeps the distal joint at its start angle** — φ is chosen
so that the solution's θ3 equals the finger's θ3 in ``q_start``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import (
    ModelError,
    ShapeError,
    SpecError,
    UnreachableTargetError,
)
from multifinger.model.hand_model import HandModel
from multifinger.reference.kinematics import reachable_phi_intervals
from multifinger.trajectory.joint_trajectory import JointTrajectory, check_times
from multifinger.trajectory.point_to_point import PointToPoint
from multifinger.trajectory.step import Step

Elbow = Literal["down", "up"]

_PLANE_TOL = 1e-9  # [m] allowed distance of a target from its finger's plane
_SCAN_STEP = math.radians(0.05)  # [rad] grid step of the θ3(φ) root scan
_BISECTION_STEPS = 200  # stops earlier, once the bracket stops shrinking
_THETA3_TOL = 1e-9  # [rad] accepted residual of θ3(φ) = θ3_start
_SAME_SOLUTION_TOL = 1e-7  # [rad] two roots closer than this are one solution


# ---------------------------------------------------------------- argument checks
def _require_spec(model: HandModel) -> None:
    if not isinstance(model, HandModel):
        raise SpecError("model", type(model).__name__, "must be a HandModel")
    if model.spec is None:
        raise ModelError(
            "fingertip targets need a hand built from a HandSpec (planar fingers, "
            "closed-form IK); for a URDF hand use a numerical IK such as pink or mink"
        )


def _q_start(model: HandModel, q_start: Any) -> np.ndarray:
    q = np.asarray(q_start, dtype=float)
    if q.shape != (model.nq,):
        raise ShapeError("q_start", q.shape, (model.nq,))
    if not np.all(np.isfinite(q)):
        raise SpecError("q_start", q.tolist(), "must be finite [rad] (no NaN or inf)")
    return q


def _finger_index(model: HandModel, key: Any, field: str) -> int:
    if isinstance(key, bool) or not isinstance(key, (int, np.integer)):
        raise SpecError(
            field, key, f"finger keys must be 0-based ints in [0, {model.n_fingers - 1}]"
        )
    if not 0 <= key < model.n_fingers:
        raise SpecError(field, key, f"finger index must be in [0, {model.n_fingers - 1}] (0-based)")
    return int(key)


def _targets(model: HandModel, targets: Any) -> dict[int, np.ndarray]:
    if not isinstance(targets, Mapping):
        raise SpecError(
            "targets",
            targets,
            "must be a mapping {finger index (0-based): tip position (x, y, z) [m]}",
        )
    out: dict[int, np.ndarray] = {}
    for key, value in targets.items():
        i = _finger_index(model, key, "targets")
        p = np.asarray(value, dtype=float)
        if p.shape != (3,):
            raise ShapeError(f"targets[{i}]", p.shape, (3,))
        if not np.all(np.isfinite(p)):
            raise SpecError(f"targets[{i}]", p.tolist(), "must be finite [m] (no NaN or inf)")
        out[i] = p
    return out


def _phis(model: HandModel, phi: Any, fingers: list[int]) -> dict[int, float | None]:
    if phi is None:
        return dict.fromkeys(fingers)
    if isinstance(phi, Mapping):
        out: dict[int, float | None] = dict.fromkeys(fingers)
        for key, value in phi.items():
            i = _finger_index(model, key, "phi")
            if i not in out:
                raise SpecError(
                    "phi", key, f"has no target; phi keys must be among the targets {fingers}"
                )
            out[i] = None if value is None else v.number(value, f"phi[{i}]", "rad")
        return out
    value = v.number(phi, "phi", "rad")
    return dict.fromkeys(fingers, value)


def _elbow(elbow: Any) -> Elbow:
    if not isinstance(elbow, str) or elbow not in ("down", "up"):
        raise SpecError("elbow", elbow, "one of 'down' (θ2 >= 0, normal flexion) or 'up' (θ2 <= 0)")
    return elbow  # type: ignore[return-value]


# ---------------------------------------------------------------- θ3-keeping φ
def _theta3(x: float, y: float, lengths: np.ndarray, phi: np.ndarray, elbow: Elbow) -> np.ndarray:
    """θ3(φ) of the planar IK solution, vectorised (same formulas as ``solve_planar_3r``)."""
    L1, L2, L3 = lengths
    wx = x - L3 * np.cos(phi)
    wy = y - L3 * np.sin(phi)
    c2 = np.clip((wx * wx + wy * wy - L1 * L1 - L2 * L2) / (2.0 * L1 * L2), -1.0, 1.0)
    t2 = np.arccos(c2)
    if elbow == "up":
        t2 = -t2
    t1 = np.arctan2(wy, wx) - np.arctan2(L2 * np.sin(t2), L1 + L2 * np.cos(t2))
    t1 = np.pi - np.mod(np.pi - t1, 2.0 * np.pi)
    return phi - t1 - t2


def _wrap(a: np.ndarray | float) -> np.ndarray:
    """Angle(s) wrapped to [−π, π)."""
    return np.mod(np.asarray(a) + np.pi, 2.0 * np.pi) - np.pi


def _phi_roots(
    x: float, y: float, lengths: np.ndarray, theta3: float, elbow: Elbow
) -> tuple[list[float], list[tuple[float, float]]]:
    """All φ (mod 2π) whose IK solution has θ3 ≡ ``theta3`` (mod 2π), and the φ intervals."""
    intervals = reachable_phi_intervals(
        x, y, (float(lengths[0]), float(lengths[1]), float(lengths[2]))
    )

    def g(phi: np.ndarray | float) -> np.ndarray:
        return _wrap(_theta3(x, y, lengths, np.asarray(phi, dtype=float), elbow) - theta3)

    roots: list[float] = []
    for lo, hi in intervals:
        n = max(2, math.ceil((hi - lo) / _SCAN_STEP) + 1)
        grid = np.linspace(lo, hi, n)
        r = g(grid)
        roots.extend(float(p) for p in grid[np.abs(r) <= _THETA3_TOL])
        # A sign change with a small jump is a root; a jump near 2π is a wrap.
        change = (np.sign(r[:-1]) * np.sign(r[1:]) < 0) & (np.abs(r[1:] - r[:-1]) < np.pi)
        for k in np.flatnonzero(change):
            a, b = float(grid[k]), float(grid[k + 1])
            ga = float(r[k])
            for _ in range(_BISECTION_STEPS):
                mid = 0.5 * (a + b)
                if mid in (a, b):
                    break
                gm = float(g(mid))
                if gm == 0.0:
                    a = b = mid
                    break
                if (gm < 0.0) == (ga < 0.0):
                    a, ga = mid, gm
                else:
                    b = mid
            best = min((a, b), key=lambda p: abs(float(g(p))))
            if abs(float(g(best))) <= _THETA3_TOL:
                roots.append(best)
    return roots, intervals


def _keep_theta3_solution(
    model: HandModel, finger: int, target: np.ndarray, q_finger: np.ndarray, elbow: Elbow
) -> np.ndarray:
    """The finger's joint angles reaching ``target`` with θ3 = ``q_finger[2]``."""
    spec = model.spec
    assert spec is not None
    f = spec.fingers[finger]
    local = f.base_rotation().T @ (target - np.asarray(f.base_position))
    if abs(local[2]) > _PLANE_TOL:
        raise UnreachableTargetError(
            tuple(target.tolist()),
            f"it lies {local[2] * 1e3:.3g} mm off the plane of finger index {finger} "
            "(its fingertip moves in that plane only)",
        )
    x, y = float(local[0]), float(local[1])
    lengths = f.lengths
    theta3 = float(q_finger[2])
    roots, intervals = _phi_roots(x, y, lengths, theta3, elbow)
    if not intervals:
        r = math.hypot(x, y)
        raise UnreachableTargetError(
            tuple(target.tolist()),
            f"finger index {finger}: the target is {r:.6g} m from the MCP joint in the "
            f"finger plane (local ({x:.6g}, {y:.6g}) m); no distal angle φ reaches it "
            f"(the finger reaches at most L1 + L2 + L3 = {float(lengths.sum()):.6g} m)",
        )
    solutions: list[np.ndarray] = []
    for phi in roots:
        # Shift φ by whole turns so that θ3 equals the start angle, not just mod 2π.
        turns = round(
            float(_theta3(x, y, lengths, np.asarray(phi), elbow) - theta3) / (2 * math.pi)
        )
        try:
            q = model.inverse_kinematics(finger, target, phi - 2.0 * math.pi * turns, elbow)
        except UnreachableTargetError:  # a root on the reach boundary, lost to rounding
            continue
        if abs(q[2] - theta3) <= _THETA3_TOL and not any(
            np.max(np.abs(q - s)) <= _SAME_SOLUTION_TOL for s in solutions
        ):
            solutions.append(q)
    if not solutions:
        ranges = " ∪ ".join(
            f"[{math.degrees(lo):.2f}°, {math.degrees(hi):.2f}°]" for lo, hi in intervals
        )
        raise UnreachableTargetError(
            tuple(target.tolist()),
            f"finger index {finger} with elbow {elbow!r}: no distal angle φ keeps the distal "
            f"joint at its start angle θ3 = {math.degrees(theta3):.4g}° (phi=None rule); the "
            f"target is reachable for φ ∈ {ranges}: pass phi explicitly or change q_start's θ3",
        )
    # Several solutions (typically two): take the one nearest the start configuration.
    return min(solutions, key=lambda q: (float(np.sum((q - q_finger) ** 2)), float(q.sum())))


# ---------------------------------------------------------------- public API
def joint_goal_for_tips(
    model: HandModel,
    targets: Mapping[int, Any],
    q_start: np.ndarray,
    phi: Mapping[int, float] | float | None = None,
    elbow: Elbow = "down",
) -> np.ndarray:
    """Joint configuration that puts the listed fingertips on their targets.

    Each listed finger is solved by the closed-form planar IK
    (:meth:`HandModel.inverse_kinematics`); fingers not listed keep their
    ``q_start`` angles. The redundant distal angle φ = θ1 + θ2 + θ3 is either
    given or, when ``phi`` is None (for all fingers, or for a finger missing
    from a ``phi`` mapping), chosen by the rule **phi=None keeps the distal
    joint at its start angle**: θ3 of the solution equals that finger's θ3 in
    ``q_start``. That 1-D equation θ3(φ) = φ − θ1(φ) − θ2(φ) = θ3_start is
    solved by scanning φ over the reachable intervals on a 0.05° grid and
    refining each sign change by bisection; if several φ solve it, the
    solution nearest ``q_start`` (Euclidean, in joint space) is returned.
    Joint limits are not enforced. For the paper's Test 2 (finger 1 to
    (0.115, 0.1537, −0.025) m from θ3 = 0) this gives θ = (18.35°, 31.05°, 0°).

    Args:
        model: A hand built from a :class:`~multifinger.spec.HandSpec`.
        targets: 0-based finger index -> fingertip target in the hand base
            frame [m]; each must lie in its finger's plane.
        q_start: Current joint configuration, shape (nq,) [rad].
        phi: Distal angle φ [rad] in the finger's own frame: one value for all
            listed fingers, a mapping finger index -> φ, or None (see above).
        elbow: ``"down"`` (θ2 >= 0, normal flexion) or ``"up"`` (θ2 <= 0).

    Returns:
        The goal configuration, shape (nq,) [rad].

    Raises:
        ModelError: If the model was not built from a spec.
        ShapeError: If ``q_start`` or a target has the wrong shape.
        SpecError: If a finger index, ``phi`` or ``elbow`` is invalid or a value
            is not finite.
        UnreachableTargetError: If a target is off its finger's plane, out of
            reach (for the given φ), or no φ keeps θ3 at its start angle; the
            message names the finger and the reachable φ range.
    """
    _require_spec(model)
    q0 = _q_start(model, q_start)
    goals = _targets(model, targets)
    phis = _phis(model, phi, sorted(goals))
    branch = _elbow(elbow)
    q = q0.copy()
    for i, target in sorted(goals.items()):
        s = model.finger_slices[i]
        if phis[i] is None:
            q[s] = _keep_theta3_solution(model, i, target, q0[s], branch)
            continue
        try:
            q[s] = model.inverse_kinematics(i, target, phis[i], branch)
        except UnreachableTargetError as exc:
            raise UnreachableTargetError(
                exc.target, f"finger index {i} with φ = {phis[i]!r} rad: {exc.reason}"
            ) from exc
    return q


def tip_step(
    model: HandModel,
    targets: Mapping[int, Any],
    q_start: np.ndarray,
    phi: Mapping[int, float] | float | None = None,
    elbow: Elbow = "down",
    time: float = 0.0,
) -> Step:
    """A joint step from ``q_start`` to the configuration reaching ``targets``.

    Args:
        model: A hand built from a spec.
        targets: 0-based finger index -> fingertip target [m].
        q_start: Configuration before the step, shape (nq,) [rad].
        phi: Distal angles, see :func:`joint_goal_for_tips`.
        elbow: IK branch, see :func:`joint_goal_for_tips`.
        time: Instant of the step [s].

    Raises:
        See :func:`joint_goal_for_tips` and :class:`Step`.
    """
    goal = joint_goal_for_tips(model, targets, q_start, phi, elbow)
    return Step(tuple(np.asarray(q_start, dtype=float)), tuple(goal), time)


def tip_point_to_point(
    model: HandModel,
    targets: Mapping[int, Any],
    q_start: np.ndarray,
    duration: float,
    phi: Mapping[int, float] | float | None = None,
    elbow: Elbow = "down",
    start_time: float = 0.0,
) -> PointToPoint:
    """A minimum-jerk joint move from ``q_start`` to the configuration reaching ``targets``.

    The interpolation is in joint space: the fingertips start and end on the
    given points, but their path in between is not a straight line.

    Args:
        model: A hand built from a spec.
        targets: 0-based finger index -> fingertip target [m].
        q_start: Configuration at the start, shape (nq,) [rad].
        duration: Move duration, > 0 [s].
        phi: Distal angles, see :func:`joint_goal_for_tips`.
        elbow: IK branch, see :func:`joint_goal_for_tips`.
        start_time: When the move starts [s].

    Raises:
        See :func:`joint_goal_for_tips` and :class:`PointToPoint`.
    """
    goal = joint_goal_for_tips(model, targets, q_start, phi, elbow)
    return PointToPoint(
        tuple(np.asarray(q_start, dtype=float)),
        tuple(goal),
        start_time=start_time,
        duration=duration,
    )


def fingertip_reference(
    model: HandModel, trajectory: JointTrajectory, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Fingertip positions and velocities along a joint trajectory.

    ``X_D = FK(q_d)`` and ``Ẋ_D = J(q_d) q̇_d``, in the hand base frame; the
    reference an impedance controller tracks.

    Args:
        model: Any hand model.
        trajectory: A joint trajectory with ``n_joints == model.nq``.
        t: 1-D array of K finite times [s].

    Returns:
        ``(X_D, Xd_D)``: positions [m] and velocities [m/s], each of shape
        (K, n_fingers, 3).

    Raises:
        SpecError: If the trajectory does not match the model or ``t`` is invalid.
    """
    if not isinstance(trajectory, JointTrajectory):
        raise SpecError("trajectory", type(trajectory).__name__, "must be a JointTrajectory")
    if trajectory.n_joints != model.nq:
        raise SpecError(
            "trajectory.n_joints",
            trajectory.n_joints,
            f"must equal the model's nq = {model.nq}",
        )
    q, qd, _ = trajectory.sample(check_times(t))
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        raise SpecError("trajectory", "<non-finite samples>", "must be finite at every time")
    k = q.shape[0]
    out = np.empty((k, 2, model.n_fingers, 3))
    if k == 0:
        return out[:, 0], out[:, 1]
    # Pinocchio evaluates one configuration at a time; a held reference (steps,
    # the hold before and after a move) repeats rows: evaluate each distinct
    # run once and forward-fill.
    new = np.ones(k, dtype=bool)
    new[1:] = np.any(q[1:] != q[:-1], axis=1) | np.any(qd[1:] != qd[:-1], axis=1)
    rows = np.flatnonzero(new)
    buffer = np.empty((2, model.n_fingers, 3))
    kinematics = model.kinematics_kernel(buffer)
    for j in rows:
        kinematics(np.ascontiguousarray(q[j]), np.ascontiguousarray(qd[j]))
        out[j] = buffer
    source = rows[np.cumsum(new) - 1]
    out[:] = out[source]
    return out[:, 0], out[:, 1]


__all__ = [
    "fingertip_reference",
    "joint_goal_for_tips",
    "tip_point_to_point",
    "tip_step",
]
