"""Closed-loop simulation: Pinocchio forward dynamics, contact, control at a fixed rate."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable

import numpy as np

from multifinger import validation as v
from multifinger.contact.contact_model import ContactModel
from multifinger.control.controller import Controller
from multifinger.exceptions import (
    ArgumentError,
    SimulationStateError,
    SpecError,
)
from multifinger.model.hand_model import HandModel
from multifinger.resource_limits import MAX_SUBSTEPS, check_log_memory, log_bytes
from multifinger.simulation.driver import ClosedLoop
from multifinger.simulation.noise import ForceNoise
from multifinger.simulation.object_world import ObjectWorld
from multifinger.simulation.plant_limits import PlantLimits
from multifinger.simulation.plants.base import Plant
from multifinger.simulation.plants.pinocchio import PinocchioPlant
from multifinger.simulation.result import ARRAY_FIELDS, ObjectSeries, SimulationResult
from multifinger.simulation.sensors import SensorFaults
from multifinger.simulation.state import SimState
from multifinger.simulation.stop_condition import StopCondition
from multifinger.trajectory import JointTrajectory

log = logging.getLogger(__name__)

#: Default control period [s] (the paper's controllers run at 1 kHz).
DEFAULT_DT = 1e-3
#: Joint speed above which a run counts as diverged [rad/s].
DEFAULT_VELOCITY_LIMIT = 1e3
#: Most samples one run may hold (about 2 GB of log for a 5-finger hand).
MAX_STEPS = 10_000_000


class Simulator:
    r"""Fixed-step closed-loop simulation of a hand, a controller and a contact.

    Every control period ``dt`` the simulator

    1. computes the plant's fingertip positions, velocities and Jacobian
       (one kinematics pass);
    2. evaluates the contact force :math:`F` (the fingertips' force on the
       object) and the measured force :math:`F + n` (optional noise);
    3. asks the controller for :math:`\tau` (sharing the plant's kinematics
       when the controller's model *is* the plant);
    4. integrates the plant :math:`M\ddot q + h + G = \tau - J^T F` with
       Pinocchio's ABA over ``substeps`` semi-implicit Euler steps
       (:math:`v \leftarrow v + \ddot q\,h`, :math:`q \leftarrow q + v\,h`),
       :math:`\tau` held (zero-order hold) and :math:`F` re-evaluated at each
       substep.

    Semi-implicit Euler is first-order accurate (halving ``dt`` halves the
    error; measured against the closed-form closed loop in
    ``tests/test_simulation.py``). With a configuration-dependent mass matrix
    it is not exactly symplectic: in free motion without gravity the energy
    drifts by about 0.1 % per second at dt = 1 ms, also first order
    (``docs/simulation.md``).

    Args:
        plant: The true hand.
        controller: The controller (its ``model`` may differ from ``plant``).
        reference: Joint reference :math:`q_d(t)`.
        contact: Contact model against a fixed object, or None.
        dt: Control period [s].
        substeps: Plant integration steps per control period.
        noise: Noise on the measured contact force, or None.
        velocity_limit: Joint speed that counts as divergence [rad/s].
        world: A free object (with ground and gravity) the fingertips touch
            (:class:`~multifinger.simulation.object_world.ObjectWorld`), or
            None; exclusive with ``contact``. It is integrated with the hand
            every plant step, under the fingertips' forces.
        sensors: Force-sensor faults and encoder noise
            (:class:`~multifinger.simulation.sensors.SensorFaults`), or None.
        limits: Torque saturation and joint-limit springs
            (:class:`~multifinger.simulation.plant_limits.PlantLimits`), or None
            for ideal motors and unlimited joints. Scenarios always pass the
            hand's own.
        physics: The plant to step instead of Pinocchio's
            (:class:`~multifinger.simulation.plants.base.Plant`, e.g.
            :class:`~multifinger.crosscheck.mujoco_plant.MujocoPlant`): the
            same driver, stages and logs over another engine. None (default):
            :class:`~multifinger.simulation.plants.pinocchio.PinocchioPlant`
            of ``plant`` with ``contact`` or ``world``.

    Attributes:
        physics: The plant the loop steps.
    """

    def __init__(
        self,
        plant: HandModel,
        controller: Controller,
        reference: JointTrajectory,
        contact: ContactModel | None = None,
        *,
        dt: float = DEFAULT_DT,
        substeps: int = 1,
        noise: ForceNoise | None = None,
        velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
        world: ObjectWorld | None = None,
        limits: PlantLimits | None = None,
        sensors: SensorFaults | None = None,
        physics: Plant | None = None,
    ) -> None:
        self.plant = plant
        self.world = world
        self.limits = limits
        self.sensors = sensors
        if sensors is not None and sensors.encoder_noise and controller.model is plant:
            raise SpecError(
                "sensors",
                "encoder noise",
                "needs a controller with its own copy of the model (its kinematics run on the "
                "noisy angles): build it on copy.deepcopy(plant); scenarios do",
            )
        if limits is not None and limits.effort.shape != (plant.nq,):
            raise SpecError("limits", limits.effort.shape, f"must have {plant.nq} joints")
        self.controller = controller
        self.reference = reference
        self.contact = contact
        self.dt = v.in_range(dt, "dt", 1e-6, 0.1, "s")
        self.substeps = v.integer(
            substeps,
            "substeps",
            1,
            maximum=MAX_SUBSTEPS,
            valid=f"must be an integer in [1, {MAX_SUBSTEPS}] (plant steps per control period)",
        )
        self.noise = noise
        self.velocity_limit = v.positive(velocity_limit, "velocity_limit", "rad/s")
        if reference.n_joints != plant.nq:
            raise SpecError(
                "reference", f"<{reference.n_joints} joints>", f"must have {plant.nq} joints"
            )
        if controller.model.nq != plant.nq or controller.model.n_fingers != plant.n_fingers:
            raise SpecError("controller", "<model>", "must model the plant's joints and tips")
        if physics is None:
            physics = PinocchioPlant(plant, contact, world)
        elif contact is not None or world is not None:
            raise SpecError(
                "physics",
                type(physics).__name__,
                "a given plant brings its own contacts: pass no contact or world",
            )
        elif physics.hand is not plant:  # the controller may read the plant's own buffers
            raise SpecError(
                "physics", type(physics).__name__, "must step this simulator's plant (one model)"
            )
        physics.check(self.dt, self.substeps)
        self.physics = physics

    # ------------------------------------------------------------------ state
    @property
    def engine_log(self) -> np.ndarray | None:
        """Engine-specific columns the last record logged beside the object (K, c), or None.

        For MuJoCo's plant, its own penetration of each fingertip (K, N) [m].
        """
        loop = getattr(self, "_closed_loop", None)
        return None if loop is None else loop.extra_log

    @property
    def state(self) -> SimState:
        """A copy of the current state (after :meth:`reset`).

        Raises:
            SimulationStateError: Before the first :meth:`reset`.
        """
        return self._loop().state()

    def reset(
        self,
        q0: np.ndarray | SimState | None = None,
        v0: np.ndarray | None = None,
    ) -> SimState:
        """Put the closed loop at its start, or at a saved state.

        Args:
            q0: Initial joint positions (default the reference at t = 0), or a
                :class:`SimState` to continue from (then ``v0`` must be None).
            v0: Initial joint velocities (default zero).

        Returns:
            The state the loop now holds.
        """
        self._closed_loop = ClosedLoop(self, q0, v0)
        return self._closed_loop.state()

    def step(self, n: int = 1) -> SimState:
        """Advance ``n`` control periods from the current state.

        Args:
            n: Number of steps, >= 1.

        Returns:
            The new state.

        Raises:
            SimulationDivergedError: If the state becomes non-finite or too fast.
        """
        loop = self._loop()
        loop.advance(_count(n, "n"))
        return loop.state()

    def record(
        self,
        n: int,
        *,
        progress: Callable[[int, int], None] | None = None,
        stop_when: StopCondition | None = None,
        log_every: int = 1,
    ) -> SimulationResult:
        """Advance ``n`` steps from the current state and return them as a result.

        Sample j of the result is the state before step j (and what the
        controller computed from it): a record of ``n`` steps holds ``n``
        samples, and consecutive records join without repeating a sample.

        Args:
            n: Number of steps, >= 1 (= samples with ``log_every`` 1).
            progress: Called as ``progress(step, n)`` about every 1000 steps.
            stop_when: End the record early once this condition is met (see
                :mod:`multifinger.simulation.stop_condition`): it then holds
                the K < ``n`` samples simulated, the loop has advanced K steps,
                and ``metadata["stopped_early"]`` says why and when.
            log_every: Keep every k-th sample only (steps 0, k, 2k, ... of
                the record): ``ceil(n / k)`` samples, for runs whose full log
                would not fit in memory. The simulation itself is the same
                (same steps, same state); metrics read from the result see
                only the samples kept (``metadata["log_every"]``).

        Raises:
            MemoryLimitError: If the samples kept would not fit in the memory
                available (checked before anything runs).
        """
        loop = self._loop()
        n = _count(n, "n")
        every = self._log_every(log_every, n)
        self._check_stop(stop_when)
        if -(-n // every) > MAX_STEPS:
            raise SpecError(
                "duration",
                n * self.dt,
                f"must be <= {MAX_STEPS * every * self.dt:g} s at dt = {self.dt:g} s and "
                f"log_every = {every} ({MAX_STEPS:.0e} samples at most; each holds the whole "
                "state)",
            )
        self.check_memory(n, every)
        if every == 1:
            return loop.record(n, progress, stop_when)
        return self._strided_record(loop, n, every, progress, stop_when)

    def log_bytes(self, steps: int, log_every: int = 1) -> int:
        """Bytes the logs of a record of ``steps`` steps take (every ``log_every``-th kept)."""
        obj = self.physics.object_row
        width = len(obj) if obj is not None else 0
        samples = -(-int(steps) // int(log_every))
        return log_bytes(samples, self.plant.nq, self.plant.n_fingers, world_width=width)

    def check_memory(self, steps: int, log_every: int = 1) -> None:
        """Refuse a record whose logs would not fit in memory (before anything runs).

        Raises:
            MemoryLimitError: With the GB needed and available, and the advice.
        """
        samples = -(-int(steps) // int(log_every))
        check_log_memory(self.log_bytes(steps, log_every), samples, steps)

    @staticmethod
    def _log_every(log_every: object, steps: int) -> int:
        every = v.integer(log_every, "log_every", 1)
        if every > 1 and every >= steps:
            raise SpecError(
                "log_every",
                every,
                f"must be < the {steps} steps of the run, to keep at least two samples",
            )
        return every

    def _strided_record(
        self,
        loop: ClosedLoop,
        n: int,
        every: int,
        progress: Callable[[int, int], None] | None,
        stop_when: StopCondition | None,
    ) -> SimulationResult:
        """:meth:`record` keeping every ``every``-th sample, simulated in bounded chunks."""
        chunk = every * max(1, _STRIDE_CHUNK // every)  # whole strides: the pattern continues
        pieces: list[SimulationResult] = []
        k0, done, simulated = loop.k, 0, 0
        while done < n:
            m = min(chunk, n - done)
            shown = None
            if progress is not None:
                shown = lambda j, _m, base=done: progress(base + j, n)  # noqa: E731
            piece = loop.record(m, shown, stop_when)
            simulated += piece.n_samples
            pieces.append(_every_kth(piece, every))
            done += m
            if piece.stopped_early is not None:
                break
        result = _joined(pieces, every)
        result.metadata["duration"] = (simulated - 1) * self.dt
        stopped = result.metadata.get("stopped_early")
        if stopped is not None:
            stopped["requested_duration"] = (k0 + n - 1) * self.dt
        return result

    def _check_stop(self, stop_when: object) -> None:
        if stop_when is None:
            return
        if not isinstance(stop_when, StopCondition):
            raise ArgumentError(
                "stop_when",
                stop_when,
                "must be None or a StopCondition (e.g. multifinger.simulation.ObjectDropped)",
            )
        if stop_when.needs_object and self.physics.object_row is None:
            raise ArgumentError(
                "stop_when",
                type(stop_when).__name__,
                "needs a free object in the simulation (world=ObjectWorld(...))",
            )

    def run(
        self,
        duration: float,
        q0: np.ndarray | None = None,
        v0: np.ndarray | None = None,
        *,
        progress: Callable[[int, int], None] | None = None,
        stop_when: StopCondition | None = None,
        log_every: int = 1,
    ) -> SimulationResult:
        """Simulate from ``(q0, v0)`` for ``duration`` seconds: :meth:`reset` then :meth:`record`.

        Args:
            duration: Simulated time [s]; ``round(duration/dt) + 1`` samples.
            q0: Initial joint positions (default the reference at t = 0).
            v0: Initial joint velocities (default zero).
            progress: Called as ``progress(step, n_steps)`` about every 1000 steps.
            stop_when: End the run early once this condition is met, e.g.
                :class:`~multifinger.simulation.ObjectDropped` (default None:
                run the whole duration). A stopped run holds only the samples
                simulated; ``metadata["stopped_early"]`` gives the reason, the
                time the condition was first met, the last sample's time and
                the requested duration, and ``metadata["duration"]`` the
                simulated one.
            log_every: Keep every k-th sample only (see :meth:`record`).

        Returns:
            The recorded time series.

        Raises:
            SimulationDivergedError: If the state becomes non-finite or faster
                than ``velocity_limit``; names the first bad step.
            MemoryLimitError: If the logs would not fit in the memory
                available (checked before the run starts).
        """
        steps = self.start_run(duration, q0, v0, stop_when, log_every)
        result = self.record(steps, progress=progress, stop_when=stop_when, log_every=log_every)
        return self.finish_run(result, duration)

    def start_run(
        self,
        duration: float,
        q0: np.ndarray | None,
        v0: np.ndarray | None,
        stop_when: StopCondition | None,
        log_every: int = 1,
    ) -> int:
        """:meth:`run`'s checks and :meth:`reset`; the steps to record."""
        duration = v.in_range(duration, "duration", 0.0, 1e5, "s")
        steps = round(duration / self.dt) + 1
        every = self._log_every(log_every, steps)
        if -(-steps // every) > MAX_STEPS:
            raise SpecError(
                "duration",
                duration,
                f"must be <= {MAX_STEPS * every * self.dt:g} s at dt = {self.dt:g} s and "
                f"log_every = {every} ({MAX_STEPS:.0e} samples at most; each holds the whole "
                "state)",
            )
        self._check_stop(stop_when)
        self.check_memory(steps, every)
        self.reset(q0, v0)
        return steps

    @staticmethod
    def finish_run(result: SimulationResult, duration: float) -> SimulationResult:
        """:meth:`run`'s last words on its record: the duration as asked."""
        duration = float(duration)
        stopped = result.metadata.get("stopped_early")
        if stopped is None:
            result.metadata["duration"] = duration
        else:
            stopped["requested_duration"] = duration  # as asked, not rounded to the steps
        return result

    def __getstate__(self) -> dict[str, object]:
        """Pickle the configuration and the current state, not the bound kernels."""
        d = dict(self.__dict__)
        loop = d.pop("_closed_loop", None)
        d["_saved_state"] = loop.state() if loop is not None else None
        return d

    def __setstate__(self, d: dict[str, object]) -> None:
        saved = d.pop("_saved_state", None)
        self.__dict__.update(d)
        if isinstance(saved, SimState):
            self.reset(saved)

    def _loop(self) -> ClosedLoop:
        loop = getattr(self, "_closed_loop", None)
        if loop is None:
            raise SimulationStateError("the simulator has no state yet: call reset() first")
        return loop


#: Steps simulated (fully logged) at once by a strided record: bounded memory.
_STRIDE_CHUNK = 1 << 16


def _every_kth(result: SimulationResult, every: int) -> SimulationResult:
    """The samples 0, k, 2k, ... of ``result`` (copies: the full chunk can be freed)."""
    kept = slice(None, None, every)
    arrays = {name: np.ascontiguousarray(getattr(result, name)[kept]) for name in ARRAY_FIELDS}
    objects = None
    if result.objects is not None:
        objects = ObjectSeries(
            **{
                f.name: np.ascontiguousarray(getattr(result.objects, f.name)[kept])
                for f in dataclasses.fields(ObjectSeries)
            }
        )
    command = result.tau_command
    return dataclasses.replace(
        result,
        **arrays,
        objects=objects,
        tau_command=None if command is None else np.ascontiguousarray(command[kept]),
    )


def _joined(pieces: list[SimulationResult], every: int) -> SimulationResult:
    """Consecutive strided pieces of one record as one result."""
    last = pieces[-1]
    arrays = {name: np.concatenate([getattr(p, name) for p in pieces]) for name in ARRAY_FIELDS}
    objects = None
    if last.objects is not None:
        objects = ObjectSeries.concatenate([p.objects for p in pieces if p.objects is not None])
    command = None
    if last.tau_command is not None:
        command = np.concatenate([p.tau_command for p in pieces])  # type: ignore[misc]
    metadata = dict(last.metadata)
    metadata["log_every"] = every
    return dataclasses.replace(
        last, **arrays, objects=objects, tau_command=command, metadata=metadata
    )


def contact_stiffness(contact: ContactModel | None, world: ObjectWorld | None) -> float:
    """:math:`k_e` [N/m] of eq. (74)'s check: the fixed contact's, else the free object's law's.

    0 without any contact. The one rule the scenarios' controllers and the
    tuning's admissibility screen both use.
    """
    if contact is not None:
        return float(contact.stiffness_scale)
    if world is not None:
        return float(world.law.stiffness)
    return 0.0


def simulate(
    plant: HandModel,
    controller: Controller,
    reference: JointTrajectory,
    duration: float,
    contact: ContactModel | None = None,
    **options: object,
) -> SimulationResult:
    """One-call form of :class:`Simulator`: build it and run it from the reference start.

    Args:
        plant: The true hand.
        controller: The controller.
        reference: Joint reference.
        duration: Simulated time [s].
        contact: Contact model or None.
        **options: ``dt``, ``substeps``, ``noise``, ``velocity_limit`` of
            :class:`Simulator`, and ``q0``, ``v0`` of :meth:`Simulator.run`.
    """
    run_keys = {"q0", "v0", "progress"}
    run_opts = {k: options.pop(k) for k in list(options) if k in run_keys}
    sim = Simulator(plant, controller, reference, contact, **options)  # type: ignore[arg-type]
    return sim.run(duration, **run_opts)  # type: ignore[arg-type]


def _count(n: object, name: str) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ArgumentError(name, n, "must be an integer >= 1 (steps)")
    return int(n)
