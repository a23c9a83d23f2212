"""Reference sections of a scenario: which joint trajectory the hand follows."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel
from multifinger.registry import Registry
from multifinger.tomlio import array_builder, dataclass_builder
from multifinger.trajectory import (
    JointTrajectory,
    JointWaypoints,
    PointToPoint,
    Sine,
    Step,
    joint_goal_for_tips,
)

#: ``type`` key of a ``[reference]`` table -> its class (``build(model, q0)``).
REFERENCE_TYPES: Registry[type] = Registry("reference", key="type")


def _per_joint(value: Any, field: str, n: int, unit: str) -> np.ndarray:
    """A number (same for every joint) or a list of ``n`` numbers."""
    if isinstance(value, (list, tuple)):
        return np.array(v.vector(value, field, n, unit))
    return np.full(n, v.number(value, field, unit))


def _scalar_or_list(value: Any, field: str, unit: str) -> float | tuple[float, ...]:
    if isinstance(value, (list, tuple)):
        return tuple(v.number(x, f"{field}[{i}]", unit) for i, x in enumerate(value))
    return v.number(value, field, unit)


@REFERENCE_TYPES.register("sine")
@dataclass(frozen=True)
class SineReference:
    """``offset + amplitude sin(angular_frequency t + phase)`` on every joint.

    Args:
        amplitude: [rad], one number for all joints or one per joint.
        angular_frequency: [rad/s], > 0.
        offset: [rad], number or list.
        phase: [rad].
    """

    amplitude: float | tuple[float, ...]
    angular_frequency: float
    offset: float | tuple[float, ...] = 0.0
    phase: float = 0.0
    type: Literal["sine"] = "sine"

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _scalar_or_list(self.amplitude, "amplitude", "rad"))
        object.__setattr__(
            self,
            "angular_frequency",
            v.positive(self.angular_frequency, "angular_frequency", "rad/s"),
        )
        object.__setattr__(self, "offset", _scalar_or_list(self.offset, "offset", "rad"))
        object.__setattr__(self, "phase", v.number(self.phase, "phase", "rad"))

    def build(self, model: HandModel, q0: np.ndarray) -> JointTrajectory:
        """The joint trajectory for ``model`` (``q0`` unused)."""
        n = model.nq
        return Sine(
            amplitude=tuple(_per_joint(self.amplitude, "amplitude", n, "rad")),
            angular_frequency=self.angular_frequency,
            offset=tuple(_per_joint(self.offset, "offset", n, "rad")),
            phase=self.phase,
        )


@REFERENCE_TYPES.register("step")
@dataclass(frozen=True)
class StepReference:
    """A jump from the start configuration to ``final`` at ``time``.

    Args:
        final: Target joint angles [rad], number or list.
        time: When the step happens [s].
    """

    final: float | tuple[float, ...]
    time: float = 0.0
    type: Literal["step"] = "step"

    def __post_init__(self) -> None:
        object.__setattr__(self, "final", _scalar_or_list(self.final, "final", "rad"))
        object.__setattr__(self, "time", v.non_negative(self.time, "time", "s"))

    def build(self, model: HandModel, q0: np.ndarray) -> JointTrajectory:
        """A :class:`Step` from ``q0``."""
        return Step(tuple(q0), tuple(_per_joint(self.final, "final", model.nq, "rad")), self.time)


@REFERENCE_TYPES.register("point_to_point")
@dataclass(frozen=True)
class PointToPointReference:
    """A minimum-jerk move from the start configuration to ``final``.

    Args:
        final: Target joint angles [rad], number or list.
        duration: Move duration [s], > 0.
        start_time: When the move starts [s].
    """

    final: float | tuple[float, ...]
    duration: float
    start_time: float = 0.0
    type: Literal["point_to_point"] = "point_to_point"

    def __post_init__(self) -> None:
        object.__setattr__(self, "final", _scalar_or_list(self.final, "final", "rad"))
        object.__setattr__(self, "duration", v.positive(self.duration, "duration", "s"))
        object.__setattr__(self, "start_time", v.non_negative(self.start_time, "start_time", "s"))

    def build(self, model: HandModel, q0: np.ndarray) -> JointTrajectory:
        """A :class:`PointToPoint` from ``q0``."""
        final = tuple(_per_joint(self.final, "final", model.nq, "rad"))
        return PointToPoint(tuple(q0), final, duration=self.duration, start_time=self.start_time)


@REFERENCE_TYPES.register("joint_waypoints")
@dataclass(frozen=True)
class JointWaypointsReference:
    """Minimum-jerk moves from the start configuration through ``knots``, at rest at each.

    Args:
        times: Arrival time of each knot [s], strictly increasing, the first > 0.
        knots: Joint angles of each knot [rad], one list per time.
    """

    times: tuple[float, ...]
    knots: tuple[tuple[float, ...], ...]
    type: Literal["joint_waypoints"] = "joint_waypoints"

    def __post_init__(self) -> None:
        if not isinstance(self.times, (list, tuple)) or not self.times:
            raise SpecError("times", self.times, "must be a non-empty list of times [s]")
        object.__setattr__(
            self, "times", tuple(v.number(t, f"times[{i}]", "s") for i, t in enumerate(self.times))
        )
        if not isinstance(self.knots, (list, tuple)) or len(self.knots) != len(self.times):
            raise SpecError(
                "knots", self.knots, f"must be {len(self.times)} lists of joint angles [rad]"
            )
        knots = []
        for i, k in enumerate(self.knots):
            if not isinstance(k, (list, tuple)):
                raise SpecError(f"knots[{i}]", k, "must be a list of joint angles [rad]")
            knots.append(tuple(v.number(x, f"knots[{i}][{j}]", "rad") for j, x in enumerate(k)))
        object.__setattr__(self, "knots", tuple(knots))

    def build(self, model: HandModel, q0: np.ndarray) -> JointTrajectory:
        """A :class:`JointWaypoints` from ``q0``."""
        for i, k in enumerate(self.knots):
            if len(k) != model.nq:
                raise SpecError(f"knots[{i}]", list(k), f"must have {model.nq} joint angles")
        return JointWaypoints(tuple(q0), self.times, self.knots)


@dataclass(frozen=True)
class TipTarget:
    """Where one fingertip should go.

    Args:
        tip: Fingertip frame name, e.g. ``f1_tip``.
        position: Target in the hand base frame [m].
        phi: Absolute distal-phalanx angle at the target [rad]; omitted keeps
            the distal joint at its start angle.
    """

    tip: str
    position: tuple[float, float, float]
    phi: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.tip, str):
            raise SpecError("tip", self.tip, "must be a fingertip frame name such as 'f1_tip'")
        object.__setattr__(self, "position", v.vector(self.position, "position", 3, "m"))
        if self.phi is not None:
            object.__setattr__(self, "phi", v.number(self.phi, "phi", "rad"))


@REFERENCE_TYPES.register("tip")
@dataclass(frozen=True)
class TipReference:
    """Fingertip targets, reached by a joint step or a minimum-jerk move.

    The joint goal comes from the closed-form inverse kinematics (eqs 4-6);
    fingers without a target hold their start angles.

    Args:
        targets: One entry per moving fingertip (two for the same tip are refused).
        motion: ``"step"`` or ``"point_to_point"``.
        duration: Move duration for ``point_to_point`` [s].
        start_time: When the step or move starts [s].
        elbow: ``"down"`` (θ2 >= 0, normal flexion) or ``"up"``.
    """

    targets: tuple[TipTarget, ...]
    motion: Literal["step", "point_to_point"] = "step"
    duration: float = 0.0
    start_time: float = 0.0
    elbow: Literal["down", "up"] = "down"
    type: Literal["tip"] = "tip"

    @staticmethod
    def toml_fields() -> dict[str, Any]:
        """Builders of the nested TOML fields."""
        return {"targets": array_builder(dataclass_builder(TipTarget))}

    def __post_init__(self) -> None:
        if not self.targets:
            raise SpecError("targets", [], "needs at least one fingertip target")
        if self.motion not in ("step", "point_to_point"):
            raise SpecError("motion", self.motion, "must be 'step' or 'point_to_point'")
        if self.elbow not in ("down", "up"):
            raise SpecError("elbow", self.elbow, "must be 'down' or 'up'")
        object.__setattr__(self, "duration", v.non_negative(self.duration, "duration", "s"))
        object.__setattr__(self, "start_time", v.non_negative(self.start_time, "start_time", "s"))
        if self.motion == "point_to_point" and self.duration <= 0.0:
            raise SpecError("duration", self.duration, "must be > 0 [s] for point_to_point")
        first: dict[str, int] = {}
        for i, target in enumerate(self.targets):
            tip = getattr(target, "tip", None)
            if tip in first:
                raise SpecError(
                    f"targets[{i}].tip",
                    tip,
                    f"is already the fingertip of targets[{first[tip]}]: one target per "
                    "fingertip (remove or merge one of them)",
                )
            if isinstance(tip, str):
                first[tip] = i

    def finger_targets(self, model: HandModel) -> dict[int, np.ndarray]:
        """Finger index -> target position, checking the tip names."""
        out: dict[int, np.ndarray] = {}
        for i, target in enumerate(self.targets):
            if target.tip not in model.tip_frames:
                raise SpecError(
                    f"targets[{i}].tip", target.tip, f"must be one of {', '.join(model.tip_frames)}"
                )
            out[model.tip_frames.index(target.tip)] = np.array(target.position)
        return out

    def build(self, model: HandModel, q0: np.ndarray) -> JointTrajectory:
        """The joint trajectory to the IK goal."""
        targets = self.finger_targets(model)
        phis = {model.tip_frames.index(t.tip): t.phi for t in self.targets if t.phi is not None}
        goal = joint_goal_for_tips(model, targets, q0, phis or None, self.elbow)
        if self.motion == "step":
            return Step(tuple(q0), tuple(goal), self.start_time)
        return PointToPoint(
            tuple(q0), tuple(goal), duration=self.duration, start_time=self.start_time
        )


ReferenceSpec = (
    SineReference | StepReference | PointToPointReference | JointWaypointsReference | TipReference
)
