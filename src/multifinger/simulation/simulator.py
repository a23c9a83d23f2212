"""Closed-loop simulation: Pinocchio forward dynamics, contact, control at a fixed rate."""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv as _dposv

from multifinger import validation as v
from multifinger.contact.contact_model import ContactModel
from multifinger.control.controller import ControlIO, Controller, ControlPlan
from multifinger.exceptions import (
    ArgumentError,
    ShapeError,
    SimulationDivergedError,
    SimulationStateError,
    SpecError,
)
from multifinger.model.hand_model import HandModel
from multifinger.resource_limits import MAX_SUBSTEPS, check_log_memory, log_bytes
from multifinger.simulation.noise import ForceNoise
from multifinger.simulation.object_world import ObjectWorld
from multifinger.simulation.plant_limits import PlantLimits
from multifinger.simulation.random_stream import RandomStream
from multifinger.simulation.result import ARRAY_FIELDS, ObjectSeries, SimulationResult
from multifinger.simulation.sensors import ForceSensorPipeline, SensorFaults
from multifinger.simulation.stages.limits import LimitStage
from multifinger.simulation.state import SimState
from multifinger.simulation.stop_condition import StopCondition
from multifinger.trajectory import JointTrajectory, fingertip_reference

log = logging.getLogger(__name__)

#: Default control period [s] (the paper's controllers run at 1 kHz).
DEFAULT_DT = 1e-3
#: Joint speed above which a run counts as diverged [rad/s].
DEFAULT_VELOCITY_LIMIT = 1e3
#: Most samples one run may hold (about 2 GB of log for a 5-finger hand).
MAX_STEPS = 10_000_000
#: How often the state is checked for divergence [steps].
CHECK_EVERY = 64
#: Steps of reference planned at once when stepping without a log.
PLAN_BLOCK = 1000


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
        if world is not None and contact is not None:
            raise SpecError(
                "contact",
                type(contact).__name__,
                "a fixed-object contact cannot join a free object",
            )
        if world is not None and world.n_fingers != plant.n_fingers:
            raise SpecError(
                "world", f"<{world.n_fingers} fingertips>", f"must have {plant.n_fingers}"
            )
        if world is not None:
            world.check_stiffness(self.dt, substeps)
        if contact is not None and contact.n_fingers != plant.n_fingers:
            raise SpecError(
                "contact",
                f"<{contact.n_fingers} fingertips>",
                f"must have one entry per fingertip ({plant.n_fingers})",
            )

    # ------------------------------------------------------------------ state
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
        self._closed_loop = _ClosedLoop(self, q0, v0)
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
        width = len(self.world.row) if self.world is not None else 0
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
        loop: _ClosedLoop,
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
        if stop_when.needs_object and self.world is None:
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
        result = self.record(steps, progress=progress, stop_when=stop_when, log_every=log_every)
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

    def _loop(self) -> _ClosedLoop:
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


def healthy(q: np.ndarray, v: np.ndarray, limit: float) -> np.ndarray:
    """The divergence rule: a state is healthy if finite and every joint speed < ``limit``.

    Args:
        q: Joint positions (..., n).
        v: Joint velocities (..., n).
        limit: Joint speed that counts as divergence [rad/s].

    Returns:
        Boolean array over the leading axes.
    """
    return (
        np.isfinite(q).all(axis=-1) & np.isfinite(v).all(axis=-1) & (np.abs(v) < limit).all(axis=-1)
    )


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


def _solve_spd(lhs: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``lhs^-1 rhs`` for a symmetric positive definite ``lhs`` given by its upper triangle.

    LAPACK's Cholesky ``dposv`` reads only the upper triangle, so the lower
    one may hold anything (Pinocchio's ``crba`` fills only the upper). About
    1 µs for a 9x9 system against 4.5 µs for ``np.linalg.solve`` (its
    argument handling). A matrix that is not positive definite (never for
    the implicit hand step, whose matrix is :math:`M` plus positive
    semi-definite contact terms; a non-finite state) is symmetrised from its
    upper triangle and goes to ``np.linalg.solve``, whose LU may still solve
    it or raises as before.
    """
    _, x, info = _dposv(lhs, rhs)
    if info == 0:
        return x
    return np.linalg.solve(np.triu(lhs) + np.triu(lhs, 1).T, rhs)


class _WorldPart:
    """The free object's exact integrator state as a part of ``SimState.parts``."""

    def __init__(self, world: ObjectWorld) -> None:
        self.world = world

    def state(self, used: int) -> dict[str, object]:
        return self.world.exact_state()

    def restore(self, state: dict[str, object]) -> None:
        self.world.restore_exact(state)


def _count(n: object, name: str) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ArgumentError(name, n, "must be an integer >= 1 (steps)")
    return int(n)


class _ClosedLoop:
    """The buffers and bound kernels of a :class:`Simulator` from one :meth:`~Simulator.reset`.

    The step works in a single row buffer ``[q; v; X; Xdot; F]`` (2 n + 9 N):
    the plant's kinematics, the contact and (when the controller models the
    plant and measures without noise) the controller read and write fixed
    views of it; the joint state is integrated in place.
    """

    def __init__(self, sim: Simulator, q0: np.ndarray | SimState | None, v0: np.ndarray | None):
        plant, ctrl = sim.plant, sim.controller
        n, nf = plant.nq, plant.n_fingers
        self.sim, self.n, self.nf = sim, n, nf
        if isinstance(q0, SimState):
            if v0 is not None:
                raise ArgumentError("v0", v0, "must be None when q0 is a SimState")
            k0, q, vel = int(q0.step), np.array(q0.q, dtype=float), np.array(q0.v, dtype=float)
        else:
            k0 = 0
            q_start = sim.reference.sample(np.zeros(1))[0][0]
            q = np.array(q_start if q0 is None else q0, dtype=float)
            vel = np.zeros(n) if v0 is None else np.array(v0, dtype=float)
        for name, arr in (("q0", q), ("v0", vel)):
            if arr.shape != (n,):
                raise ShapeError(name, arr.shape, (n,))
            if not np.all(np.isfinite(arr)):
                raise SpecError(name, arr.tolist(), "must be finite")
        self.k = k0
        ctrl.reset()  # nothing an earlier run left (a warm-started solver, counts) carries over
        parts = q0.parts if isinstance(q0, SimState) else {}
        width = 2 * n + 9 * nf
        self.row = row = np.zeros(width)
        row[:n], row[n : 2 * n] = q, vel
        self.x, self.q, self.v = row[: 2 * n], row[:n], row[n : 2 * n]
        self.tip = tip = row[2 * n :].reshape(3, nf, 3)
        self.force = row[2 * n + 6 * nf :]
        self.tau = np.zeros(n)
        self.kinematics = plant.kinematics_kernel(tip)
        contact, world = sim.contact, sim.world
        h = sim.dt / sim.substeps
        # The interaction: F (the fingertips' forces on the object) from the
        # fixed contact or the free object, and, with a free object, its step.
        self.contact_forces: Callable[[], None] | None = None
        self.world_step: Callable[[], None] | None = None
        if contact is not None:
            self.contact_forces = contact.forces_kernel(tip[0], tip[1], tip[2])
        if world is not None:
            if isinstance(q0, SimState):
                world.reset(q0.objects, q0.contact_memory, q0.step * sim.dt)
            else:
                world.reset()
            self.contact_forces = world.contact_kernel(tip[0], tip[1], tip[2], h)
            self.world_step = world.advance_kernel(h, tip[2])
            self.implicit_step = self._implicit_hand_step(world, h)
        # What the controller sees: the plant's own row when it models the plant
        # and measures the force exactly; otherwise a row of its own.
        faults = sim.sensors if sim.sensors is not None and sim.sensors.active else None
        self.sensor = ForceSensorPipeline(faults, nf, n) if faults is not None else None
        self.shared = ctrl.model is plant and sim.noise is None and self.sensor is None
        grasp = world.io if world is not None else None
        if self.shared:
            self.io = ControlIO(row, self.q, self.v, tip, plant.tip_jacobian_transpose, grasp)
            self.ctrl_kinematics = None
        else:
            self.io = ControlIO.allocate(ctrl.model, grasp)
            own = ctrl.model is not plant
            self.ctrl_kinematics = ctrl.model.kinematics_kernel(self.io.tips) if own else None
        noise = sim.noise
        self.noise_stream = (
            RandomStream(noise.seed, lambda rng, m: noise.draw(rng, m, nf))
            if noise is not None
            else None
        )
        # Semi-implicit Euler on the stacked state: x' = A x + B a, i.e.
        # v' = v + h a, q' = q + h v' = q + h v + h^2 a.
        eye = np.eye(n)
        self.step_a = np.block([[eye, h * eye], [np.zeros((n, n)), eye]])
        self.step_b = np.vstack([h * h * eye, h * eye])
        self.block_start, self.block_len = k0, 0
        self.stopped: tuple[int, int] | None = None  # the last advance's early stop
        self.kernel: Callable[[int, np.ndarray], np.ndarray] | None = None
        self.noise_block: np.ndarray | None = None
        if parts:
            self._restore_parts(parts)

    def _stateful(self) -> dict[str, Any]:
        """The stateful parts besides the joints, by their name in ``SimState.parts``."""
        found: dict[str, Any] = {"controller": self.sim.controller}
        if self.sim.world is not None:
            found["object"] = _WorldPart(self.sim.world)
        if self.sensor is not None:
            found["sensors"] = self.sensor
        if self.noise_stream is not None:
            found["noise"] = self.noise_stream
        return found

    def _parts(self) -> dict[str, Any]:
        """Each part's memory as of the current step (``used`` steps into the planned block)."""
        used = min(max(self.k - self.block_start, 0), self.block_len)
        return {name: part.state(used) for name, part in self._stateful().items()}

    def _restore_parts(self, parts: dict[str, Any]) -> None:
        for name, part in self._stateful().items():
            if name not in parts:  # a state without it (made by hand): this part starts fresh
                continue
            try:
                part.restore(parts[name])
            except (KeyError, IndexError, TypeError, ValueError) as e:
                raise SimulationStateError(
                    f"state.parts[{name!r}] does not fit this simulator ({type(e).__name__}: "
                    f"{e}): restore a state of a simulator built the same way"
                ) from None

    def state(self) -> SimState:
        world, parts = self.sim.world, self._parts()
        if world is None:
            return SimState(self.k, self.k * self.sim.dt, self.q.copy(), self.v.copy(), parts=parts)
        return SimState(
            self.k,
            self.k * self.sim.dt,
            self.q.copy(),
            self.v.copy(),
            world.state_row(),
            world.memory(),
            parts,
        )

    def _plan(self, k0: int, m: int) -> None:
        """Bind the controller to the reference of steps ``k0 .. k0 + m - 1``.

        A block planned before the last one was used up (a record after steps
        planned ahead) first puts every part back at step ``k0``: the random
        streams draw on from there and the controller continues from its
        memory of that step, so the run is the same however it is cut.
        """
        if self.block_len and k0 - self.block_start < self.block_len:
            self._restore_parts(self._parts())
        elif self.block_len:  # used up: only the controller's memory moves to the block's end
            ctrl_part = self.sim.controller
            ctrl_part.restore(ctrl_part.state(self.block_len))
        sim, ctrl = self.sim, self.sim.controller
        t = (k0 + np.arange(m)) * sim.dt
        q_d, v_d, a_d = sim.reference.sample(t)
        x_d, xdot_d = fingertip_reference(ctrl.model, sim.reference, t)
        plan = ControlPlan(t, q_d, v_d, a_d, x_d, xdot_d)
        self.kernel = ctrl.bind(plan, self.io)
        self.plan = plan
        if self.noise_stream is not None:
            self.noise_block = self.noise_stream.plan(m)
        if self.sensor is not None:
            self.sensor.plan(m)
        self.block_start, self.block_len = k0, m

    def advance(
        self,
        m: int,
        progress: Callable[[int, int], None] | None = None,
        *,
        exact_plan: bool = False,
        stop_when: StopCondition | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """Take ``m`` steps, logging each sample.

        Args:
            m: Number of steps.
            progress: Called as ``progress(j, m)`` about every 1000 steps.
            exact_plan: Plan the reference for exactly these steps (a record
                logs it); otherwise plan ahead in blocks of ``PLAN_BLOCK``.
            stop_when: Checked with the divergence check (every
                ``CHECK_EVERY`` steps) on the samples logged since the last
                one; when met, the loop ends after that block, the logs are
                cut to the K steps taken and :attr:`stopped` holds
                ``(first sample meeting it, K)``.

        Returns:
            The logs ``(rows, tau, measured, world, applied)``: (m + 1, 2 n + 9 N)
            rows (the last holds only the final joint state), (m, n) commanded
            torques, the measured forces (m, N, 3) when they differ from the
            true ones, the free object's rows (m, width) when there is one, and
            the applied (saturated) torques (m, n) with limits (m replaced by
            K after a stop).
        """
        sim = self.sim
        plant = sim.plant
        n, dt = self.n, sim.dt
        row, x, q, vel, tip, force = self.row, self.x, self.q, self.v, self.tip, self.force
        kinematics, contact_forces, world_step = (
            self.kinematics,
            self.contact_forces,
            self.world_step,
        )
        has_contact, has_world = contact_forces is not None, world_step is not None
        world_row = sim.world.row if sim.world is not None else None
        implicit_step = getattr(self, "implicit_step", None)
        force_cols = slice(2 * n + 6 * self.nf, 2 * n + 9 * self.nf)
        force3 = force.reshape(self.nf, 3)
        shared, ctrl_kinematics = self.shared, self.ctrl_kinematics
        ctrl_row, ctrl_x, ctrl_force = self.io.row, self.io.row[: 2 * n], self.io.tips[2]
        ctrl_q, ctrl_v, ctrl_force3 = self.io.q, self.io.v, self.io.tips[2]
        sensor = self.sensor
        encoder = sensor is not None and sensor.faults.encoder_noise
        model, data, aba, add = plant.model, plant.data, pin.aba, np.add
        jac_t = plant.tip_jacobian_transpose
        step_a, step_b = self.step_a, self.step_b
        substeps, h = sim.substeps, dt / sim.substeps
        rows = np.zeros((m + 1, len(row)))
        tau_log = np.empty((m, n))
        limits = sim.limits
        has_limits = limits is not None
        applied_log = np.empty((m, n)) if has_limits else None
        if has_limits:
            limit_stage = LimitStage(limits, q, vel)  # type: ignore[arg-type]
        # what the controller measured; with a free object the log's force is the
        # one applied over each step, so the measured one is kept apart
        meas_log = None if shared and not has_world else np.empty((m, self.nf, 3))
        world_log = np.empty((m, len(world_row))) if world_row is not None else None
        check_from = 0
        k0 = self.k
        self.stopped = None
        if exact_plan:
            self._plan(k0, m)
        elif self.block_len == 0 or k0 - self.block_start >= self.block_len:
            self._plan(k0, max(m, PLAN_BLOCK))
        kernel, noise, block_len = self.kernel, self.noise_block, self.block_len
        offset = k0 - self.block_start  # plan index of step j: j + offset
        with np.errstate(all="ignore"):  # divergence is detected and reported below
            for j in range(m):
                i = j + offset
                if i >= block_len:
                    self._plan(k0 + j, max(m - j, PLAN_BLOCK))
                    kernel, noise, block_len = self.kernel, self.noise_block, self.block_len
                    offset, i = -j, 0
                kinematics(q, vel)
                if has_contact:
                    contact_forces()
                rows[j] = row
                if has_world:
                    world_log[j] = world_row  # type: ignore[index]
                if not shared:
                    if ctrl_kinematics is not None:  # its own model's fingertips
                        ctrl_x[:] = x
                        if encoder:  # noisy encoders: the controller's q, v are off
                            ctrl_q += sensor.encoder_q[i]  # type: ignore[union-attr,index]
                            ctrl_v += sensor.encoder_v[i]  # type: ignore[union-attr,index]
                        ctrl_kinematics(ctrl_q, ctrl_v)
                        ctrl_force[:] = tip[2]
                    else:  # the plant's, with a noisy force
                        ctrl_row[:] = row
                    if sensor is not None:
                        sensor.measure(i, force3, None if noise is None else noise[i], ctrl_force3)
                    elif noise is not None:
                        ctrl_force += noise[i]
                    meas_log[j] = ctrl_force  # type: ignore[index]
                elif has_world:
                    meas_log[j] = force3  # type: ignore[index]
                tau = kernel(i, tau_log[j])
                if has_limits:  # the motors give what they can; the joints stop at their ends
                    tau = limit_stage(tau, applied_log[j])  # type: ignore[index]
                if has_world:
                    for s in range(substeps):
                        if s > 0:
                            kinematics(q, vel)
                            contact_forces()  # type: ignore[misc]
                        implicit_step(tau)
                        world_step()  # type: ignore[misc]
                    rows[j, force_cols] = force  # the force applied over the step
                elif substeps == 1:
                    plant_tau = tau - jac_t @ force if has_contact else tau
                    add(step_a @ x, step_b @ aba(model, data, q, vel, plant_tau), out=x)
                else:
                    for s in range(substeps):
                        if s > 0 and has_contact:
                            kinematics(q, vel)
                            contact_forces()
                        plant_tau = tau - jac_t @ force if has_contact else tau
                        acc = aba(model, data, q, vel, plant_tau)
                        vel += acc * h
                        q += vel * h
                if j - check_from >= CHECK_EVERY or j == m - 1:
                    rows[j + 1, : 2 * n] = x  # the new state, checked with its block
                    self._check(rows, check_from, j + 2, k0)
                    if stop_when is not None:
                        hit = stop_when.first(
                            (k0 + np.arange(check_from, j + 1)) * dt,
                            None if world_log is None else world_log[check_from : j + 1],
                        )
                        if hit is not None:  # the outcome is known: end after this block
                            self.stopped = (check_from + hit, j + 1)
                            break
                    check_from = j + 1
                    if progress is not None and j % 1000 < CHECK_EVERY:
                        progress(j, m)
        if self.stopped is None:
            self.k = k0 + m
            return rows, tau_log, meas_log, world_log, applied_log
        done = self.stopped[1]  # steps taken = samples logged
        self.k = k0 + done
        return (
            rows[: done + 1],
            tau_log[:done],
            None if meas_log is None else meas_log[:done],
            None if world_log is None else world_log[:done],
            None if applied_log is None else applied_log[:done],
        )

    def _implicit_hand_step(self, world: ObjectWorld, h: float) -> Callable[[np.ndarray], None]:
        r"""``f(tau)``: one linearly implicit Euler step of the hand against its contacts.

        With :math:`F(x, \dot x)` the fingertips' forces on the object,
        :math:`K = \partial F/\partial x`, :math:`D = \partial F/\partial \dot x`
        (per fingertip, from the contact law) and :math:`x' - x = hJv'`,

        .. math::
            (M + h^2 J^T K J + h J^T D J)\,\Delta v
              = h\,(\tau - h(q, v) - J^T F_0 - h J^T K J v),

        then :math:`v \leftarrow v + \Delta v`, :math:`q \leftarrow q + h v`. The
        force applied over the step, :math:`F_0 + K hJv' + D J\Delta v`, is
        written back into the force buffer (the object receives it too, so the
        two bodies exchange equal and opposite forces). Stiff fingertip
        contacts are then stable at any step; the object's side stays explicit.
        """
        plant = self.sim.plant
        model, data = plant.model, plant.data
        nf, n = self.nf, self.n
        q, vel, force = self.q, self.v, self.force.reshape(nf, 3)
        jac_t = plant.tip_jacobian_transpose  # (n, 3N), refreshed by the kinematics
        stiffness, damping = world.tip_stiffness, world.tip_damping
        crba, nle = pin.crba, pin.nonLinearEffects
        h2 = h * h

        def step(tau: np.ndarray) -> None:
            jac = jac_t.T.reshape(nf, 3, n)
            mass = crba(model, data, q)  # upper triangle only: all _solve_spd reads
            kj = stiffness @ jac  # (N, 3, n)
            dj = damping @ jac
            jt = jac.transpose(0, 2, 1)  # (N, n, 3)
            lhs = mass + (jt @ (h2 * kj + h * dj)).sum(axis=0)
            rhs = tau - nle(model, data, q, vel) - jac_t @ force.reshape(-1)
            rhs -= h * (jt @ (kj @ vel)[..., None]).sum(axis=0)[:, 0]
            dv = h * _solve_spd(lhs, rhs)
            np.add(vel, dv, out=vel)
            np.add(q, h * vel, out=q)
            np.add(force, (h * kj @ vel + dj @ dv).reshape(nf, 3), out=force)

        return step

    def _check(self, rows: np.ndarray, start: int, stop: int, k0: int) -> None:
        """Raise if any state in rows [start, stop) is non-finite or too fast."""
        n = self.n
        block = rows[start:stop, : 2 * n]
        ok = healthy(block[:, :n], block[:, n:], self.sim.velocity_limit)
        if ok.all():
            return
        j = start + int(np.argmin(ok))  # the bad state may be the one after the last sample
        self.k = k0 + j
        self._raise(k0 + j, bool(np.isfinite(rows[j, : 2 * n]).all()))

    def _raise(self, step: int, finite: bool) -> None:
        if finite:
            reason = f"a joint speed exceeds {self.sim.velocity_limit:g} rad/s"
        else:
            reason = "the joint state is not finite"
        raise SimulationDivergedError(step, step * self.sim.dt, reason)

    def record(
        self,
        m: int,
        progress: Callable[[int, int], None] | None,
        stop_when: StopCondition | None = None,
    ) -> SimulationResult:
        sim, plant = self.sim, self.sim.plant
        n, nf, dt = self.n, self.nf, sim.dt
        k0 = self.k
        rows, tau_log, meas_log, world_log, applied_log = self.advance(
            m, progress, exact_plan=True, stop_when=stop_when
        )
        plan = sim.controller.tracked(self.plan)  # planned for exactly these m steps
        metadata: dict[str, object] = {"dt": dt, "substeps": sim.substeps}
        if self.stopped is not None:  # only the samples simulated, none padded
            first, m = self.stopped
            metadata["stopped_early"] = {
                **stop_when.describe(),  # type: ignore[union-attr]
                "detected_time": (k0 + first) * dt,
                "time": (k0 + m - 1) * dt,
                "requested_duration": (k0 + len(self.plan.t) - 1) * dt,
            }
            log.info(
                "stopped early (%s) at %.3f s of %.3f s",
                metadata["stopped_early"]["reason"],  # type: ignore[index]
                (k0 + m - 1) * dt,
                metadata["stopped_early"]["requested_duration"],  # type: ignore[index]
            )
        metadata["duration"] = (m - 1) * dt
        q_log, v_log = rows[:m, :n], rows[:m, n : 2 * n]
        tip_log = rows[:m, 2 * n :].reshape(m, 3, nf, 3)
        f_log = tip_log[:, 2]
        return SimulationResult(
            t=(k0 + np.arange(m)) * dt,
            q=q_log,
            v=v_log,
            tau=tau_log if applied_log is None else applied_log,
            tau_command=None if applied_log is None else tau_log,
            q_ref=plan.q_d[:m],
            v_ref=plan.v_d[:m],
            tip_positions=tip_log[:, 0],
            tip_velocities=tip_log[:, 1],
            tip_ref=plan.x_d[:m],
            tip_vel_ref=plan.xdot_d[:m],
            contact_force=f_log,
            measured_force=f_log if meas_log is None else meas_log,
            joint_names=plant.joint_names,
            tip_frames=list(plant.tip_frames),
            metadata=metadata,
            objects=None if world_log is None else ObjectSeries.from_world_log(world_log, nf),
        )
