"""P grasp runs in lockstep: one driver loop per step, every compiled kernel called once.

A campaign's runs of one grasp scenario (say 20 ``tripod-hold`` trials of
other frictions and masses) are each a :class:`~multifinger.simulation.Simulator`
of its own (its plant, world, controller, allocator and buffers, built as for
a single run). :class:`LockstepBatch` steps them together: one Python loop
over the steps; per step, the parts that are Python (Pinocchio's calls, the
hand's law in numpy, the allocation's failure path, the logs' bookkeeping)
run by run, and each compiled kernel (the contacts, the object level
``grasp_command``, the allocation ``qp_solve_every``, the joint limits, the
coupled step, the object's advance, the logs' copies) once, as a compiled
loop over the runs' own buffers
(:mod:`~multifinger.simulation.plants.batch_pinocchio`). numba's dispatch
(~0.1-0.2 µs per array argument, ~140 arrays per step of a grasp) and the
driver's loop are paid once per step for all runs.

Each run makes the same calls on the same buffers in the same order as
:class:`~multifinger.simulation.driver.ClosedLoop.advance`, so its logs, its
:class:`~multifinger.simulation.SimulationResult` and its scenario summary
are those of the run simulated alone, bit for bit
(tests/test_lockstep.py). A run leaves the batch at its early stop (checked
every :data:`~multifinger.simulation.driver.CHECK_EVERY` steps, as alone),
when it diverges and when one of its Python parts raises (the error is its
result).

Batched: a grasp (:class:`~multifinger.control.grasp_controller.GraspController`
without contact phases) of a free object on Pinocchio's plant, the compiled
Coulomb law, the coupled step, exact sensing (no noise, no sensor faults, the
controller's model the plant's hand), every sample logged. Anything else
raises :class:`~multifinger.exceptions.NotBatchableError` with the reason;
:func:`run_scenarios` then runs that scenario alone.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from multifinger.control.grasp_controller import (
    NOTHING_ALLOCATED,
    RUN_KERNEL,
    GraspController,
    GraspSteps,
)
from multifinger.control.kernels import grasp_command
from multifinger.exceptions import NotBatchableError
from multifinger.grasp.kernels import qp_solve_every
from multifinger.jit import jit
from multifinger.model.reuse import separate_models
from multifinger.simulation.driver import CHECK_EVERY
from multifinger.simulation.plants.batch_pinocchio import (
    BatchPinocchioPlant,
    typed_list,
)
from multifinger.simulation.plants.batch_pinocchio import refusal as plant_refusal
from multifinger.simulation.result import SimulationResult
from multifinger.simulation.simulator import Simulator
from multifinger.simulation.stages.limits import limit_torques
from multifinger.simulation.stop_condition import StopCondition

if TYPE_CHECKING:
    from multifinger.scenarios import Scenario

log = logging.getLogger(__name__)


# ------------------------------------------------------------------ the P-run loops
@jit
def grasp_command_all(i, released, args, go, outcome, touching):  # pragma: no cover
    """:func:`~multifinger.control.kernels.grasp_command` of every run ``p`` with ``go[p]``.

    ``args[p]`` is the run's :attr:`GraspSteps.head` + :attr:`GraspSteps.tail`;
    ``released[p]`` its grasp's; the answers go to ``outcome[p]``, ``touching[p]``.
    """
    for p in range(len(args)):
        if go[p]:
            a = args[p]
            o, t = grasp_command(
                i, a[0], a[1], released[p], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9],
                a[10], a[11], a[12], a[13], a[14], a[15], a[16], a[17],
            )  # fmt: skip
            outcome[p] = o
            touching[p] = t


@jit
def qp_solve_every_all(args, go, outcome, exitflag):  # pragma: no cover - compiled
    """:func:`~multifinger.grasp.kernels.qp_solve_every` of every entry ``k`` with ``go[k]``."""
    for k in range(len(args)):
        if go[k]:
            o, f = qp_solve_every(*args[k])
            outcome[k] = o
            exitflag[k] = f


@jit
def log_rows_all(j, args, go):  # pragma: no cover - compiled
    """Each run's sample ``j``: its row, object row and measured force into its logs."""
    for p in range(len(args)):
        if go[p]:
            rows, row, objects, object_row, measured, force = args[p]
            rows[j, :] = row
            objects[j, :] = object_row
            measured[j, :, :] = force


@jit
def limit_torques_all(j, args, go):  # pragma: no cover - compiled
    """Each run's command logged, saturated and its joint stops added (the limit stage)."""
    for p in range(len(args)):
        if go[p]:
            tau, q, v, effort, lower, upper, k, d, applied, total, tau_log, applied_log = args[p]
            tau_log[j, :] = tau
            limit_torques(tau, q, v, effort, lower, upper, k, d, applied, total)
            applied_log[j, :] = applied


@jit
def log_torques_all(j, args, go):  # pragma: no cover - compiled
    """Each run's command logged (runs without limits)."""
    for p in range(len(args)):
        if go[p]:
            tau, tau_log = args[p]
            tau_log[j, :] = tau


@jit
def log_forces_all(j, args, go):  # pragma: no cover - compiled
    """Each run's force applied over step ``j`` into its rows' force columns from ``start``."""
    for p in range(len(args)):
        if go[p]:
            rows, force, start = args[p]
            for c in range(force.shape[0]):
                rows[j, start + c] = force[c]


# ------------------------------------------------------------------ one run's side
class _Lane:
    """One run of the batch: its loop, logs, buffers and outcome."""

    def __init__(self, sim: Simulator, m: int, stop_when: StopCondition | None) -> None:
        loop = sim._loop()
        self.sim, self.loop, self.stop_when, self.m = sim, loop, stop_when, m
        self.k0 = k0 = loop.k
        physics = loop.physics
        n, nf = loop.n, loop.nf
        self.n, self.x, self.row = n, loop.x, loop.row
        self.object_row = physics.object_row
        loop.stopped = None
        loop._plan(k0, m)  # as a record: exactly these steps
        steps = getattr(loop.kernel, "lockstep", None)
        if not isinstance(steps, GraspSteps):  # a subclass with a kernel of its own
            raise NotBatchableError(
                f"{type(sim.controller).__name__}'s kernel has no lockstep form (GraspSteps)"
            )
        self.steps: GraspSteps = steps
        self.rows = np.zeros((m + 1, len(loop.row)))
        self.tau_log = np.empty((m, n))
        self.applied_log = np.empty((m, n)) if sim.limits is not None else None
        self.meas_log = np.empty((m, nf, 3))
        self.object_log = np.empty((m, len(self.object_row)))  # type: ignore[arg-type]
        self.tau = np.zeros(n)  # the controller's command (copied into tau_log[j])
        self.applied, self.total = np.zeros(n), np.zeros(n)
        self.force = loop.force
        self.force3 = loop.force.reshape(nf, 3)  # a view, as the driver's
        self.force_start = 2 * n + 6 * nf
        self.qp_fixed: tuple | None = None  # the allocator's kernel arguments in the batch
        self.result: SimulationResult | None = None
        self.error: BaseException | None = None


def refusal(sim: Simulator) -> str | None:
    """Why ``sim`` (reset for its run) cannot join a :class:`LockstepBatch`, or None."""
    loop = getattr(sim, "_closed_loop", None)
    if loop is None:
        return "the simulator was not reset"
    reason = plant_refusal(sim.physics)
    if reason is not None:
        return reason
    if loop.sense is not None:
        return (
            "the controller does not read the plant exactly (noise, sensor faults or a "
            "mismatched model go through the sensing stage, run by run)"
        )
    ctrl = sim.controller
    if getattr(ctrl, "phases", None) is not None:
        return "contact phases switch the contact set (the grasp's switching kernel)"
    if not isinstance(ctrl, GraspController):
        return f"the controller is {type(ctrl).__name__}, not a grasp controller"
    return None


class LockstepBatch:
    """P reset grasp simulators stepped together, each as :meth:`ClosedLoop.record` would.

    Args:
        sims: The runs' simulators, each reset (``Simulator.start_run`` or
            ``reset``) and not sharing a hand.
        steps: The steps to record, the same for every run.
        stops: Each run's stop condition (None: the whole record).

    Raises:
        NotBatchableError: A run of a kind not batched (the reason names it),
            runs of other lengths or shared hands.
    """

    def __init__(
        self,
        sims: Sequence[Simulator],
        steps: int,
        stops: Sequence[StopCondition | None],
    ) -> None:
        if not sims:
            raise NotBatchableError("an empty batch")
        for p, sim in enumerate(sims):
            reason = refusal(sim)
            if reason is not None:
                raise NotBatchableError(f"run {p}: {reason}")
        limits = {sim.limits is not None for sim in sims}
        if len(limits) > 1:
            raise NotBatchableError("some runs have joint limits and others not")
        self.has_limits = limits.pop()
        self.lanes = [_Lane(sim, steps, stop) for sim, stop in zip(sims, stops, strict=True)]
        self.m = steps
        lanes = self.lanes
        plant_taus = [lane.total if self.has_limits else lane.tau for lane in lanes]
        physics = [lane.sim.physics for lane in lanes]  # each checked by refusal()
        self.plant = BatchPinocchioPlant(physics, plant_taus)  # type: ignore[arg-type]
        self.plant.on_error = self._fail  # type: ignore[method-assign]
        self.substeps = np.array([lane.sim.substeps for lane in lanes])
        self.log_rows = typed_list(
            [
                (lane.rows, lane.row, lane.object_log, lane.object_row, lane.meas_log, lane.force3)
                for lane in lanes
            ],
            "log",
        )
        self.commands = typed_list(
            [(*lane.steps.head, *lane.steps.tail) for lane in lanes], "object level"
        )
        if self.has_limits:
            torques = []
            for lane in lanes:
                lim = lane.sim.limits
                law = tuple(
                    np.ascontiguousarray(a, dtype=float)
                    for a in (lim.effort, lim.lower, lim.upper, lim.stiffness, lim.damping)  # type: ignore[union-attr]
                )
                state = (lane.tau, lane.loop.q, lane.loop.v)
                out = (lane.applied, lane.total, lane.tau_log, lane.applied_log)
                torques.append((*state, *law, *out))
            self.torques = typed_list(torques, "joint limits")
        else:
            self.torques = typed_list([(lane.tau, lane.tau_log) for lane in lanes], "torque log")
        self.forces = typed_list(
            [(lane.rows, lane.force, lane.force_start) for lane in lanes], "force log"
        )
        self.go = np.ones(len(lanes), dtype=np.bool_)
        self._now = self.go  # the mask of the phase running (a substep's)
        self._qp: Any = None  # the allocation's typed List and its runs
        self._qp_lanes: list[int] = []
        self._qp_stale = True

    # ---------------------------------------------------------------- leaving
    def _fail(self, p: int, error: BaseException) -> None:
        """Run ``p`` raised: it leaves the batch with that error as its result."""
        lane = self.lanes[p]
        if lane.error is None and lane.result is None:
            lane.error = error
            log.debug("lockstep run %d leaves: %s", p, error)
        self.go[p] = False
        self._now[p] = False

    def _finish(self, p: int, done: int) -> None:
        """Run ``p`` ends after ``done`` steps (its record's end or its early stop)."""
        lane = self.lanes[p]
        loop = lane.loop
        loop.k = lane.k0 + done
        logs = (lane.rows, lane.tau_log, lane.meas_log, lane.object_log, lane.applied_log)
        if loop.stopped is not None:  # the samples simulated, as ClosedLoop.advance cuts them
            logs = (
                lane.rows[: done + 1],
                lane.tau_log[:done],
                lane.meas_log[:done],
                lane.object_log[:done],
                None if lane.applied_log is None else lane.applied_log[:done],
            )
        try:
            lane.result = loop.result(lane.k0, lane.m, logs, lane.stop_when)
        except Exception as e:  # pragma: no cover - as the run alone would raise
            lane.error = e
        self.go[p] = False

    def _check(self, p: int, j: int, check_from: int) -> None:
        """The driver's check of run ``p`` after step ``j`` (divergence, then its stop)."""
        lane = self.lanes[p]
        loop, n = lane.loop, lane.n
        lane.rows[j + 1, : 2 * n] = lane.x
        try:
            loop._check(lane.rows, check_from, j + 2, lane.k0)
        except Exception as e:  # SimulationDivergedError (loop.k set by the check)
            self._fail(p, e)
            return
        if lane.stop_when is not None:
            dt = lane.sim.dt
            hit = lane.stop_when.first(
                (lane.k0 + np.arange(check_from, j + 1)) * dt, lane.object_log[check_from : j + 1]
            )
            if hit is not None:
                loop.stopped = (check_from + hit, j + 1)
                self._finish(p, j + 1)
                return
        if j == lane.m - 1:
            self._finish(p, lane.m)

    # ---------------------------------------------------------------- the allocation
    def _allocations(self, want: list[int]) -> None:
        """``qp_solve_every`` of the runs in ``want`` (their arguments bound), then ``settle``."""
        lanes = self.lanes
        if self._qp_stale:
            self._qp_lanes = [p for p, lane in enumerate(lanes) if lane.qp_fixed is not None]
            where = {p: k for k, p in enumerate(self._qp_lanes)}
            items = [(*lanes[p].steps.every, *lanes[p].qp_fixed) for p in self._qp_lanes]  # type: ignore[misc]
            self._qp = typed_list(items, "allocation")
            self._qp_where = where
            size = len(self._qp_lanes)
            self._qp_go = np.zeros(size, dtype=np.bool_)
            self._qp_outcome = np.zeros(size, dtype=np.int64)
            self._qp_flag = np.zeros(size, dtype=np.int64)
            self._qp_stale = False
        qp_go, where = self._qp_go, self._qp_where
        for p in want:
            qp_go[where[p]] = True
        t0 = time.perf_counter_ns()
        qp_solve_every_all(self._qp, qp_go, self._qp_outcome, self._qp_flag)
        share = (time.perf_counter_ns() - t0) // len(want)
        qp_go[:] = False
        outcome, flag = self._qp_outcome, self._qp_flag
        for p in want:
            k = where[p]
            try:
                lanes[p].steps.settle(int(outcome[k]), int(flag[k]), share)
            except Exception as e:
                self._fail(p, e)

    # ---------------------------------------------------------------- the loop
    def run(self) -> list[SimulationResult | BaseException]:
        """Step every run to its end; each run's result (or the error that ended it).

        Returns:
            Per run, in order: the :class:`SimulationResult` its
            ``ClosedLoop.record`` would give, or the exception its run raised
            (a :class:`~multifinger.exceptions.SimulationDivergedError` ...).
        """
        lanes, plant, go = self.lanes, self.plant, self.go
        m, count = self.m, len(self.lanes)
        released = np.zeros(count, dtype=np.bool_)
        outcome = np.zeros(count, dtype=np.int64)
        touching = np.zeros(count, dtype=np.int64)
        action = [NOTHING_ALLOCATED] * count
        substeps = self.substeps
        most = int(substeps.max())
        taus = [lane.tau for lane in lanes]
        befores = [lane.steps.before for lane in lanes]
        allocates = [lane.steps.allocate for lane in lanes]
        finishes = [lane.steps.finish for lane in lanes]
        stats = [lane.steps.stats for lane in lanes]
        check_from = 0
        live = list(range(count))
        with np.errstate(all="ignore"):  # divergence is detected and reported by the checks
            for j in range(m):
                i = j  # the plan's row (planned for exactly these steps)
                self._now = go
                plant.kinematics(live, go)
                log_rows_all(j, self.log_rows, go)
                for p in live:
                    if go[p]:
                        try:
                            befores[p](i, taus[p])
                        except Exception as e:
                            self._fail(p, e)
                        released[p] = stats[p].released
                grasp_command_all(i, released, self.commands, go, outcome, touching)
                want: list[int] = []
                for p in live:
                    if go[p]:
                        try:
                            a = allocates[p](int(outcome[p]), int(touching[p]))
                            if a == RUN_KERNEL:
                                lane = lanes[p]
                                fixed = lane.steps.every_arguments()  # type: ignore[misc]
                                if fixed is not lane.qp_fixed:
                                    lane.qp_fixed = fixed
                                    self._qp_stale = True
                                want.append(p)
                        except Exception as e:
                            self._fail(p, e)
                            continue
                        action[p] = a
                if want:
                    self._allocations(want)
                for p in live:
                    if go[p] and action[p] != NOTHING_ALLOCATED:
                        try:
                            finishes[p](taus[p])
                        except Exception as e:
                            self._fail(p, e)
                if self.has_limits:
                    limit_torques_all(j, self.torques, go)
                else:
                    log_torques_all(j, self.torques, go)
                for s in range(most):
                    if s == 0:
                        now = go
                        live_now = live
                    else:  # the runs with more substeps: kinematics again, as alone
                        now = go & (substeps > s)
                        live_now = [int(p) for p in np.flatnonzero(now)]
                        self._now = now
                        plant.kinematics(live_now, now)
                    plant.step(live_now, now)
                self._now = go
                log_forces_all(j, self.forces, go)
                if j - check_from >= CHECK_EVERY or j == m - 1:
                    for p in live:
                        if go[p]:
                            self._check(p, j, check_from)
                    check_from = j + 1
                live = [p for p in live if go[p]]
                if not live:
                    break
        for p, lane in enumerate(lanes):  # pragma: no cover - every run ends above
            if lane.result is None and lane.error is None:
                lane.error = RuntimeError(f"lockstep run {p} did not finish")
        return [lane.error if lane.error is not None else lane.result for lane in lanes]  # type: ignore[misc]


# ------------------------------------------------------------------ scenarios
@dataclass
class PreparedRun:
    """A scenario's run built for a lockstep batch (``Scenario.run``'s first half).

    Attributes:
        scenario: The scenario.
        plant: Its plant's hand.
        sim: Its simulator, reset at the start.
        steps: Steps to record.
        stop: Its stop condition.
    """

    scenario: Scenario
    plant: Any
    sim: Simulator
    steps: int
    stop: StopCondition | None

    def finished(self, result: SimulationResult) -> SimulationResult:
        """``Scenario.run``'s result from the batch's record (its metadata added)."""
        result = Simulator.finish_run(result, self.scenario.duration)
        return self.scenario.described(result, self.sim, self.plant)


def scenario_refusal(sc: Scenario) -> str | None:
    """Why a scenario is refused before it is built (None: built, then checked)."""
    if sc.noise is not None:
        return "the scenario has noise (the sensing stage, and a measured power needs a run)"
    if sc.log_every != 1:
        return f"log_every = {sc.log_every} (the batch logs every sample)"
    if sc.object is None or sc.grasp is None:
        return "no free object held by a grasp controller"
    return None


def prepare_run(sc: Scenario, stop_on_drop: bool, slot: int) -> PreparedRun:
    """Build a scenario's run as ``Scenario.run`` does, in model slot ``slot``.

    Raises:
        NotBatchableError: A scenario :func:`scenario_refusal` or
            :func:`refusal` refuses.
        MultifingerError: What building the run raises (as ``Scenario.run``).
    """
    reason = scenario_refusal(sc)
    if reason is not None:
        raise NotBatchableError(f"{sc.name}: {reason}")
    stop = sc.run_stop(stop_on_drop)
    with separate_models(slot):
        plant = sc.plant()
        sim, q0 = sc.build(plant)
    steps = sim.start_run(sc.duration, q0, None, stop, sc.log_every)
    reason = refusal(sim)
    if reason is not None:
        raise NotBatchableError(f"{sc.name}: {reason}")
    return PreparedRun(sc, plant, sim, steps, stop)


def run_prepared(
    runs: Sequence[PreparedRun], *, described: bool = True
) -> list[SimulationResult | BaseException]:
    """Run prepared runs (of one length) as one :class:`LockstepBatch`.

    Args:
        runs: The prepared runs.
        described: Give ``Scenario.run``'s results (its metadata added);
            False: ``Simulator.run``'s (what tuning scores).

    Returns:
        Per run, the result or the exception its run raised.

    Raises:
        NotBatchableError: Runs that cannot share a batch (other lengths,
            argument types, ...): nothing has been stepped.
    """
    lengths = {run.steps for run in runs}
    if len(lengths) != 1:
        raise NotBatchableError(f"runs of different lengths ({sorted(lengths)} steps)")
    batch = LockstepBatch([r.sim for r in runs], lengths.pop(), [r.stop for r in runs])
    out: list[SimulationResult | BaseException] = []
    for run, got in zip(runs, batch.run(), strict=True):
        if isinstance(got, BaseException):
            out.append(got)
            continue
        try:
            if described:
                out.append(run.finished(got))
            else:
                out.append(Simulator.finish_run(got, run.scenario.duration))
        except Exception as e:  # pragma: no cover - as the run alone would raise
            out.append(e)
    return out


def run_scenarios(
    scenarios: Sequence[Scenario], *, stop_on_drop: bool = False
) -> list[SimulationResult | BaseException]:
    """``Scenario.run(stop_on_drop=...)`` of each scenario, the batchable ones in lockstep.

    The scenarios the batch refuses (:class:`~multifinger.exceptions.NotBatchableError`,
    logged at INFO) run alone, one after the other, after the batch.

    Returns:
        Per scenario, its result or the exception its run raised.
    """
    out: list[SimulationResult | BaseException | None] = [None] * len(scenarios)
    prepared: list[tuple[int, PreparedRun]] = []
    alone: list[int] = []
    for k, sc in enumerate(scenarios):
        try:
            prepared.append((k, prepare_run(sc, stop_on_drop, len(prepared))))
        except NotBatchableError as e:
            log.info("run %d alone: %s", k, e)
            alone.append(k)
        except Exception as e:
            out[k] = e
    if prepared:
        try:
            results = run_prepared([run for _, run in prepared])
        except NotBatchableError as e:
            log.info("runs alone: %s", e)
            alone.extend(k for k, _ in prepared)
        else:
            for (k, _), got in zip(prepared, results, strict=True):
                out[k] = got
    for k in sorted(alone):
        try:
            out[k] = scenarios[k].run(stop_on_drop=stop_on_drop)
        except Exception as e:
            out[k] = e
    return out  # type: ignore[return-value]


__all__ = [
    "LockstepBatch",
    "PreparedRun",
    "grasp_command_all",
    "limit_torques_all",
    "log_forces_all",
    "log_rows_all",
    "log_torques_all",
    "prepare_run",
    "qp_solve_every_all",
    "refusal",
    "run_prepared",
    "run_scenarios",
    "scenario_refusal",
]
