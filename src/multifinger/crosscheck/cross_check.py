"""One scenario, one controller, two engines: our simulator and MuJoCo, judged alike."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from multifinger.control.object_trajectory import ObjectTrajectory
from multifinger.crosscheck.grasp_run import GraspRun, record_grasp_run
from multifinger.crosscheck.mujoco_grasp import MujocoContact, MujocoGrasp, believed_controller
from multifinger.crosscheck.verdict import GraspOutcome, VerdictThresholds
from multifinger.exceptions import SpecError
from multifinger.simulation.simulator import Simulator

if TYPE_CHECKING:
    from multifinger.scenarios.scenario import Scenario


def our_grasp_run(
    scenario: Scenario, belief: Scenario | None = None, duration: float | None = None
) -> GraspRun:
    """Run ``scenario`` in our simulator, the controller built from ``belief`` if given.

    Args:
        scenario: The truth (hand, object, contact law).
        belief: What the controller believes (same hand), or None.
        duration: Simulated time [s] (default the scenario's).

    Returns:
        The run; if the simulator diverges (a
        :class:`~multifinger.exceptions.SimulationDivergedError`), the record
        up to the last good sample, with ``diverged_at`` set.

    Raises:
        SpecError: If the scenario has no free object.
        SimulationDivergedError: If it diverges at its first step.
    """
    if scenario.object is None:
        raise SpecError("object", None, "a grasp run needs an [object]")
    plant = scenario.plant()
    sim, q0 = scenario.build(plant)
    controller, reference = believed_controller(scenario, belief, plant, sim)
    if belief is not None:
        sim = Simulator(  # the same plant stages as the scenario's: limits, sensors
            plant,
            controller,
            reference,
            dt=scenario.dt,
            substeps=sim.substeps,
            world=sim.world,
            limits=sim.limits,
            sensors=sim.sensors,
        )
    target = getattr(controller, "target", None)
    if not isinstance(target, ObjectTrajectory):  # a plain hand controller: hold the start
        initial = sim.world.initial  # type: ignore[union-attr]
        target = ObjectTrajectory(initial.position, initial.rotation)
    duration = scenario.duration if duration is None else duration
    return record_grasp_run(sim, q0, duration, target, plant.gravity_vector)


@dataclass
class CrossCheck:
    """The same grasp in both engines.

    Attributes:
        ours: Our simulator's run.
        mujoco: MuJoCo's run.
        thresholds: The verdict limits both are judged by.
    """

    ours: GraspRun
    mujoco: GraspRun
    thresholds: VerdictThresholds

    @property
    def outcomes(self) -> tuple[GraspOutcome, GraspOutcome]:
        """(ours, MuJoCo's) outcomes."""
        return self.ours.outcome(self.thresholds), self.mujoco.outcome(self.thresholds)

    @property
    def agree(self) -> bool:
        """Whether both engines give the same verdict."""
        ours, theirs = self.outcomes
        return ours.verdict == theirs.verdict

    def summary(self) -> str:
        """Two lines: each engine's verdict and numbers."""
        ours, theirs = self.outcomes
        return f"multifinger {ours.summary()}\nmujoco      {theirs.summary()}"


def cross_check(
    scenario: Scenario,
    belief: Scenario | None = None,
    *,
    duration: float | None = None,
    contact: MujocoContact | None = None,
    thresholds: VerdictThresholds | None = None,
) -> CrossCheck:
    """Run ``scenario`` in our simulator and in MuJoCo with the same controller.

    Args:
        scenario: The truth (a scenario with an ``[object]``).
        belief: What the controller believes (same hand), or None.
        duration: Simulated time [s] (default the scenario's).
        contact: MuJoCo's contact settings.
        thresholds: The verdict limits.
    """
    ours = our_grasp_run(scenario, belief, duration)
    theirs = MujocoGrasp(scenario, belief=belief, contact=contact).run(duration)
    return CrossCheck(ours, theirs, thresholds or VerdictThresholds())


__all__ = ["CrossCheck", "cross_check", "our_grasp_run"]
