"""The one closed loop: plan → sense → control → stages → ``plant.step`` × substeps → log and check.

Every plant (:mod:`multifinger.simulation.plants`: Pinocchio's hand with or
without a free object, MuJoCo's) runs through this driver, so what happens
around the physics is written once:

1. **plan**: the reference and the controller's plan, block by block
   (:data:`PLAN_BLOCK` steps ahead, or exactly the steps of a record);
2. **sense**: :meth:`Plant.kinematics` refreshes the plant's row, then the
   sensing stage (:class:`~multifinger.simulation.stages.sensing.SenseStage`)
   gives the controller its measurements (encoder noise, force noise and
   faults) unless it reads the plant's row directly;
3. **control**: the controller's bound kernel computes the torque command;
4. **stages**: torque saturation and joint-stop springs
   (:class:`~multifinger.simulation.stages.limits.LimitStage`);
5. **physics**: ``plant.step(τ)`` once per substep, τ held;
6. **log and check**: the sample is logged; every :data:`CHECK_EVERY` steps
   the states are checked for divergence and the stop condition.

The loop's state is the joints', the plant's (its object and memory) and
every stateful part's (controller, sensors, noise), so
:meth:`ClosedLoop.state` and a restore continue a run exactly.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from multifinger.control.controller import ControlIO, ControlPlan
from multifinger.exceptions import (
    ArgumentError,
    ShapeError,
    SimulationDivergedError,
    SimulationStateError,
    SpecError,
)
from multifinger.simulation.object_world import CONTACT_WIDTH, OBJECT_WIDTH
from multifinger.simulation.result import ObjectSeries, SimulationResult
from multifinger.simulation.stages.limits import LimitStage
from multifinger.simulation.stages.sensing import SenseStage
from multifinger.simulation.state import SimState
from multifinger.simulation.stop_condition import StopCondition
from multifinger.trajectory import fingertip_reference

if TYPE_CHECKING:
    from multifinger.simulation.simulator import Simulator

log = logging.getLogger(__name__)

#: :meth:`ClosedLoop.advance`'s logs: rows, commanded torques, measured forces,
#: object rows, applied torques (the last three None where there are none).
Logs = tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]

#: How often the state is checked for divergence [steps].
CHECK_EVERY = 64
#: Steps of reference planned at once when stepping without a log.
PLAN_BLOCK = 1000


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


class _PlantPart:
    """The plant's exact state (its free object's integrator) as a part of ``SimState.parts``."""

    def __init__(self, plant: Any) -> None:
        self.plant = plant

    def state(self, used: int) -> dict[str, object]:
        return self.plant.state()[2]

    def restore(self, state: dict[str, object]) -> None:
        self.plant.restore(state)


class ClosedLoop:
    """The buffers and bound kernels of one :meth:`~multifinger.simulation.Simulator.reset`.

    The plant's row ``[q; v; X; Xdot; F]`` (2 n + 9 N) is refreshed in place
    by the plant; the controller reads it directly when it models the plant
    and measures exactly, otherwise its own buffers filled by the sensing
    stage.

    Args:
        sim: The simulator (configuration: plant, controller, reference,
            rates, stages).
        q0: Initial joint positions (None: the reference at t = 0) or a
            :class:`SimState` to continue from.
        v0: Initial joint velocities (None: zero).
    """

    def __init__(self, sim: Simulator, q0: np.ndarray | SimState | None, v0: np.ndarray | None):
        hand, ctrl, physics = sim.plant, sim.controller, sim.physics
        n, nf = hand.nq, hand.n_fingers
        self.sim, self.n, self.nf = sim, n, nf
        saved = q0 if isinstance(q0, SimState) else None
        if saved is not None:
            if v0 is not None:
                raise ArgumentError("v0", v0, "must be None when q0 is a SimState")
            k0, q, vel = (
                int(saved.step),
                np.array(saved.q, dtype=float),
                np.array(saved.v, dtype=float),
            )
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
        physics.reset(q, vel, sim.dt / sim.substeps, saved)
        self.physics = physics
        self.row = row = physics.row
        self.x, self.q, self.v = row[: 2 * n], row[:n], row[n : 2 * n]
        self.tip = row[2 * n :].reshape(3, nf, 3)
        self.force = row[2 * n + 6 * nf :]
        # What the controller sees: the plant's own row when it models the plant
        # and measures the force exactly; otherwise a row of its own.
        faults = sim.sensors if sim.sensors is not None and sim.sensors.active else None
        self.shared = ctrl.model is hand and sim.noise is None and faults is None
        grasp = physics.grasp
        if self.shared:
            self.io = ControlIO(row, self.q, self.v, self.tip, hand.tip_jacobian_transpose, grasp)
            self.sense: SenseStage | None = None
        else:
            self.io = ControlIO.allocate(ctrl.model, grasp)
            own = ctrl.model if ctrl.model is not hand else None
            self.sense = SenseStage(row, self.io, own, nf, faults, sim.noise)
        self.block_start, self.block_len = k0, 0
        self.stopped: tuple[int, int] | None = None  # the last advance's early stop
        self.kernel: Callable[[int, np.ndarray], np.ndarray] | None = None
        self.plan: ControlPlan | None = None
        #: Engine-specific columns of the object row beyond the standard layout
        #: (e.g. MuJoCo's own penetration), as logged by the last record.
        self.extra_log: np.ndarray | None = None
        parts = saved.parts if saved is not None else {}
        if parts:
            self._restore_parts(parts)

    # ------------------------------------------------------------------ state
    def _stateful(self) -> dict[str, Any]:
        """The stateful parts besides the joints, by their name in ``SimState.parts``."""
        found: dict[str, Any] = {"controller": self.sim.controller}
        if self.physics.object_row is not None or self.physics.name != "pinocchio":
            found["object" if self.physics.name == "pinocchio" else "plant"] = _PlantPart(
                self.physics
            )
        if self.sense is not None:
            found.update(self.sense.parts())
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
        """A copy of the whole state: joints, the plant's object and every part's memory."""
        objects, memory, _ = self.physics.state()
        parts = self._parts()
        t = self.k * self.sim.dt
        if objects is None:
            return SimState(self.k, t, self.q.copy(), self.v.copy(), parts=parts)
        if memory is None:
            memory = np.zeros((0, 3))
        return SimState(self.k, t, self.q.copy(), self.v.copy(), objects, memory, parts)

    # ------------------------------------------------------------------- plan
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
        if self.sense is not None:
            self.sense.plan(m)
        self.block_start, self.block_len = k0, m

    # ------------------------------------------------------------------- loop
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
            The logs ``(rows, tau, measured, objects, applied)``: (m + 1, 2 n + 9 N)
            rows (the last holds only the final joint state), (m, n) commanded
            torques, the measured forces (m, N, 3) when they differ from the
            true ones, the free object's rows (m, width) when there is one, and
            the applied (saturated) torques (m, n) with limits (m replaced by
            K after a stop).
        """
        sim, physics = self.sim, self.physics
        n, dt = self.n, sim.dt
        row, x, force = self.row, self.x, self.force
        kinematics, plant_step = physics.kinematics, physics.step
        object_row = physics.object_row
        has_object = object_row is not None
        applied_force = physics.applied_force
        force_cols = slice(2 * n + 6 * self.nf, 2 * n + 9 * self.nf)
        force3 = force.reshape(self.nf, 3)
        sense = self.sense
        substeps = sim.substeps
        rows = np.zeros((m + 1, len(row)))
        force_log = rows[:, force_cols]  # a view: a step writes one of its rows
        tau_log = np.empty((m, n))
        limits = sim.limits
        has_limits = limits is not None
        applied_log = np.empty((m, n)) if has_limits else None
        if has_limits:
            limit_stage = LimitStage(limits, self.q, self.v)  # type: ignore[arg-type]
        # what the controller measured; with a free object the log's force is the
        # one applied over each step, so the measured one is kept apart
        meas_log = None if sense is None and not has_object else np.empty((m, self.nf, 3))
        object_log = np.empty((m, len(object_row))) if has_object else None  # type: ignore[arg-type]
        check_from = 0
        k0 = self.k
        self.stopped = None
        if exact_plan:
            self._plan(k0, m)
        elif self.block_len == 0 or k0 - self.block_start >= self.block_len:
            self._plan(k0, max(m, PLAN_BLOCK))
        kernel, block_len = self.kernel, self.block_len
        offset = k0 - self.block_start  # plan index of step j: j + offset
        with np.errstate(all="ignore"):  # divergence is detected and reported below
            for j in range(m):
                i = j + offset
                if i >= block_len:
                    self._plan(k0 + j, max(m - j, PLAN_BLOCK))
                    kernel, block_len = self.kernel, self.block_len
                    offset, i = -j, 0
                kinematics()
                rows[j] = row
                if has_object:
                    object_log[j] = object_row  # type: ignore[index]
                if sense is not None:
                    sense(i, meas_log[j])  # type: ignore[index]
                elif has_object:
                    meas_log[j] = force3  # type: ignore[index]
                tau = kernel(i, tau_log[j])  # type: ignore[misc]
                if has_limits:  # the motors give what they can; the joints stop at their ends
                    tau = limit_stage(tau, applied_log[j])  # type: ignore[index]
                plant_step(tau)
                for _ in range(substeps - 1):
                    plant_step(tau)
                if applied_force:
                    force_log[j] = force  # the force applied over the step
                if j - check_from >= CHECK_EVERY or j == m - 1:
                    rows[j + 1, : 2 * n] = x  # the new state, checked with its block
                    self._check(rows, check_from, j + 2, k0)
                    if stop_when is not None:
                        hit = stop_when.first(
                            (k0 + np.arange(check_from, j + 1)) * dt,
                            None if object_log is None else object_log[check_from : j + 1],
                        )
                        if hit is not None:  # the outcome is known: end after this block
                            self.stopped = (check_from + hit, j + 1)
                            break
                    check_from = j + 1
                    if progress is not None and j % 1000 < CHECK_EVERY:
                        progress(j, m)
        if self.stopped is None:
            self.k = k0 + m
            return rows, tau_log, meas_log, object_log, applied_log
        done = self.stopped[1]  # steps taken = samples logged
        self.k = k0 + done
        return (
            rows[: done + 1],
            tau_log[:done],
            None if meas_log is None else meas_log[:done],
            None if object_log is None else object_log[:done],
            None if applied_log is None else applied_log[:done],
        )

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
            engine = getattr(self.physics, "failure", None)
            if engine:
                reason += f" ({engine})"
        raise SimulationDivergedError(step, step * self.sim.dt, reason)

    def record(
        self,
        m: int,
        progress: Callable[[int, int], None] | None,
        stop_when: StopCondition | None = None,
    ) -> SimulationResult:
        """Advance ``m`` steps and return them as a :class:`SimulationResult`."""
        k0 = self.k
        logs = self.advance(m, progress, exact_plan=True, stop_when=stop_when)
        return self.result(k0, m, logs, stop_when)

    def result(
        self,
        k0: int,
        m: int,
        logs: Logs,
        stop_when: StopCondition | None,
    ) -> SimulationResult:
        """The :class:`SimulationResult` of :meth:`advance`'s ``logs`` of ``m`` steps from ``k0``.

        Read with :attr:`stopped` as the advance left it (a lockstep batch
        sets it the same way).
        """
        sim, hand = self.sim, self.sim.plant
        n, nf, dt = self.n, self.nf, sim.dt
        rows, tau_log, meas_log, object_log, applied_log = logs
        plan = sim.controller.tracked(self.plan)  # type: ignore[arg-type]
        metadata: dict[str, object] = {"dt": dt, "substeps": sim.substeps}
        if self.physics.name != "pinocchio":
            metadata["engine"] = self.physics.name
        if self.stopped is not None:  # only the samples simulated, none padded
            first, m = self.stopped
            metadata["stopped_early"] = {
                **stop_when.describe(),  # type: ignore[union-attr]
                "detected_time": (k0 + first) * dt,
                "time": (k0 + m - 1) * dt,
                "requested_duration": (k0 + len(self.plan.t) - 1) * dt,  # type: ignore[union-attr]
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
        objects = None
        self.extra_log = None
        if object_log is not None:
            objects = ObjectSeries.from_world_log(object_log, nf)
            width = OBJECT_WIDTH + CONTACT_WIDTH * nf
            if object_log.shape[1] > width:
                self.extra_log = object_log[:, width:].copy()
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
            joint_names=hand.joint_names,
            tip_frames=list(hand.tip_frames),
            metadata=metadata,
            objects=objects,
        )


__all__ = ["CHECK_EVERY", "PLAN_BLOCK", "ClosedLoop", "healthy"]
