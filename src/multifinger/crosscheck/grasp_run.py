"""The record of one grasp run in a form every engine fills the same way."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from multifinger.control.object_trajectory import ObjectTrajectory
from multifinger.crosscheck.verdict import GraspOutcome, VerdictThresholds, judge
from multifinger.exceptions import SimulationDivergedError, SpecError
from multifinger.simulation.result import SimulationResult
from multifinger.simulation.simulator import Simulator

#: Steps recorded at a time by :func:`record_grasp_run` (a divergence redoes one chunk).
CHUNK = 500


@dataclass
class GraspRun:
    """Object and contact time series of one run (K control samples, N fingertips).

    Everything is in the hand base frame, SI units; row k is the state at
    ``t[k]``.

    Attributes:
        engine: Which physics produced it (``"multifinger"``, ``"mujoco"``).
        t: Sample times (K,) [s].
        position: Object centre of mass (K, 3) [m].
        quaternion: Object orientation (K, 4), x y z w.
        velocity: Velocity of the centre of mass (K, 3) [m/s].
        target: The grasp controller's target position (K, 3) [m].
        depth: Fingertip penetration from the object geometry (K, N) [m].
        contact_normals: Outward surface normal at each contact (K, N, 3).
        force: Force of each fingertip on the object (K, N, 3) [N].
        q: Joint positions (K, n) [rad].
        tau: Commanded joint torques (K, n) [N m].
        gravity: Gravity (3,) [m/s^2].
        engine_depth: The engine's own penetration of each fingertip (K, N)
            [m], where it differs from ``depth`` (MuJoCo's soft contacts), or
            None.
        diverged_at: When the engine diverged [s] (the record stops at the
            last good sample before), or None.
    """

    engine: str
    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    target: np.ndarray
    depth: np.ndarray
    contact_normals: np.ndarray
    force: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    gravity: np.ndarray
    engine_depth: np.ndarray | None = None
    diverged_at: float | None = None

    @property
    def error(self) -> np.ndarray:
        """Distance of the object from its target (K,) [m]."""
        return np.linalg.norm(self.position - self.target, axis=1)

    @property
    def normal_force(self) -> np.ndarray:
        """Each fingertip's force pressing into the object along its normal (K, N) [N]."""
        return -np.einsum("kij,kij->ki", self.force, self.contact_normals)

    @property
    def tangential_force(self) -> np.ndarray:
        """Magnitude of each fingertip's friction force on the object (K, N) [N]."""
        normal = np.einsum("kij,kij->ki", self.force, self.contact_normals)
        tangential = self.force - normal[..., None] * self.contact_normals
        return np.linalg.norm(tangential, axis=2)

    def outcome(self, thresholds: VerdictThresholds | None = None) -> GraspOutcome:
        """The verdict of the run (:func:`~multifinger.crosscheck.verdict.judge`)."""
        return judge(
            self.t,
            self.position,
            self.target,
            self.depth,
            self.normal_force,
            self.gravity,
            thresholds,
            diverged_at=self.diverged_at,
        )

    @classmethod
    def concatenate(cls, parts: list[GraspRun]) -> GraspRun:
        """Consecutive runs of one engine joined (the last part's ``diverged_at``)."""
        first = parts[0]
        joined = {
            f.name: np.concatenate([getattr(p, f.name) for p in parts])
            for f in fields(cls)
            if isinstance(getattr(first, f.name), np.ndarray) and f.name != "gravity"
        }
        return cls(
            engine=first.engine,
            gravity=first.gravity,
            diverged_at=parts[-1].diverged_at,
            **joined,
        )

    @classmethod
    def from_result(
        cls, result: SimulationResult, target: ObjectTrajectory, gravity: np.ndarray
    ) -> GraspRun:
        """Our simulator's record of a run with a free object.

        Args:
            result: A :class:`~multifinger.simulation.SimulationResult` with
                :attr:`~multifinger.simulation.SimulationResult.objects`.
            target: The object's target (the grasp controller's).
            gravity: Gravity (3,) [m/s^2].

        Raises:
            SpecError: If the result has no free object.
        """
        objects = result.objects
        if objects is None:
            raise SpecError("result.objects", None, "the run must have a free object ([object])")
        return cls(
            engine=str(result.metadata.get("engine", "multifinger")),
            t=result.t,
            position=objects.position,
            quaternion=objects.quaternion,
            velocity=objects.velocity,
            target=target.sample(result.t)[0],
            depth=objects.contact_depth,
            contact_normals=objects.contact_normals,
            force=result.contact_force,
            q=result.q,
            tau=result.tau,
            gravity=np.asarray(gravity, dtype=float),
        )


def record_grasp_run(
    sim: Simulator,
    q0: np.ndarray,
    duration: float,
    target: ObjectTrajectory,
    gravity: np.ndarray,
) -> GraspRun:
    """Run ``sim`` (any plant) from ``q0`` for ``duration`` and keep the grasp's record.

    The run is recorded in chunks of :data:`CHUNK` steps; if the plant
    diverges (a :class:`~multifinger.exceptions.SimulationDivergedError`: a
    non-finite or too fast state, or MuJoCo resetting its state), the chunk is
    redone from its saved start up to the last sample whose next state is
    still good, and ``diverged_at`` says when.

    Args:
        sim: The closed loop (our plant, or e.g. MuJoCo's as ``physics``).
        q0: Initial joint positions [rad] (at rest).
        duration: Simulated time [s]; ``round(duration / dt) + 1`` samples.
        target: The object's target (the grasp controller's).
        gravity: Gravity (3,) [m/s^2].

    Raises:
        SimulationDivergedError: If it diverges at its first step.
    """
    steps = round(duration / sim.dt) + 1
    sim.reset(q0)
    parts: list[GraspRun] = []
    done, diverged_at = 0, None

    def piece(n: int) -> GraspRun:
        run = GraspRun.from_result(sim.record(n), target, gravity)
        run.engine_depth = sim.engine_log
        return run

    while done < steps:
        n = min(CHUNK, steps - done)
        saved = sim.state
        try:
            parts.append(piece(n))
        except SimulationDivergedError as e:
            # Redo the chunk up to the last sample whose next state is still good.
            sim.reset(saved)
            good = e.step - saved.step - 1
            if good > 0:
                parts.append(piece(good))
            if not parts:  # nothing to judge
                raise
            diverged_at = e.time
            break
        done += n
    run = GraspRun.concatenate(parts)
    run.diverged_at = diverged_at
    return run


__all__ = ["CHUNK", "GraspRun", "record_grasp_run"]
