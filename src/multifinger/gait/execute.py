r"""Run a gait plan in closed loop: one simulator segment per phase, the state carried over.

Each phase becomes a scenario document (the scenario file format,
docs/scenarios.md) whose cube starts at the phase's planned ``pose`` and
whose joints start from the planned ``q``; the simulator is then put at the
**state the previous segment ended in** (joints, the cube's pose, twist,
exact rotation and momentum, the contacts' friction anchors), with the
segment's clock at zero. The grasp controller of a segment is new (its
target is the planned pose, so it corrects the drift of the segments
before), which is where a phase's contact set comes in:

* ``turn``: a pose waypoint from ``yaw_start`` to ``yaw_end`` (min-jerk,
  slerp) over ``duration``, then ``settle``; every finger in the grasp.
* ``release``: one ``[[grasp.phases]]`` release of the finger at t = 0 over
  ``ramp`` (the contact schedule checks the allocation of the others before
  it starts and refuses while it is infeasible: docs/manipulation.md); the
  segment runs until the schedule reports it done, at most ``timeout``.
* ``reposition`` and ``join`` run as one segment: the moving finger's joint
  reference goes through the knots (``joint_waypoints``), the others hold
  ``q``; a ``[[grasp.phases]]`` join of the finger, from the start of the
  last knot's move (the approach), so it starts outside the grasp and joins
  once it touches; the segment runs until the join is done, at most
  ``timeout`` after the last knot.

A phase whose exit condition is not met by its timeout ends the run
(``failure``). Every sample's allocated forces are kept (the grasp
controller's answer, :attr:`GaitRun.forces`) so a test can check the
hand-over: the released finger's force is zero before its contact breaks,
and the others' support never falls below the weight.

The run is a function of the plan and the plant's ``mass`` and
``friction``: :func:`run_plan` on a plan read back from its file gives the
same arrays (tested).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from multifinger import validation as v
from multifinger.control.grasp_controller import GraspController
from multifinger.exceptions import GaitPlanningError
from multifinger.gait.plan import GaitPhase, GaitPlan
from multifinger.scenarios.toml_io import scenario_from_dict
from multifinger.simulation.state import SimState

log = logging.getLogger(__name__)

#: "Dropped": the cube's centre this far below its start height [m] ...
DROP_HEIGHT = 0.02
#: ... or this far from its planned position [m], or the grasp let go.
DROP_DISTANCE = 0.03
#: A gait succeeds when the cube's final yaw is this close to the target [rad] ...
YAW_TOLERANCE = 0.1
#: ... and its axis tilted at most this much [rad].
TILT_TOLERANCE = 0.1
#: Steps run between checks of a phase's exit condition.
CHECK_EVERY = 10


class _Recorded:
    """A grasp controller whose every step's allocated forces are copied into a buffer."""

    def __init__(self, inner: GraspController, dt: float, forces: np.ndarray) -> None:
        self._inner, self._dt, self._buffer = inner, dt, forces

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def bind(self, plan: Any, io: Any) -> Any:
        kernel = self._inner.bind(plan, io)
        k0 = round(float(plan.t[0]) / self._dt)
        buffer, forces = self._buffer, self._inner.forces

        def recorded(i: int, out: np.ndarray) -> np.ndarray:
            tau = kernel(i, out)
            if k0 + i < len(buffer):
                buffer[k0 + i] = forces
            return tau

        return recorded


@dataclass
class GaitRun:
    """What a gait did.

    Attributes:
        t: Sample times from the start of the gait (K,) [s].
        phase: The plan phase each sample belongs to (K,) (a reposition and
            its join are one segment: their samples carry the reposition's index).
        position: The cube's centre (K, 3) [m].
        quaternion: Its orientation (K, 4), x y z w.
        depth: Each fingertip's contact depth (K, N) [m] (> 0: touching).
        forces: The allocated forces on the cube (K, N, 3) [N].
        events: ``(phase, kind, finger, start [s], end [s], status)`` per phase run.
        yaw: The cube's final yaw about the plan's axis [rad] (unwrapped along the run).
        tilt: Its final tilt (angle of the body's axis from the plan's axis) [rad].
        drop: The largest fall of the centre below its start height [m].
        max_distance: The largest distance from the planned position [m].
        dropped: Whether the cube was dropped (:data:`DROP_HEIGHT`, :data:`DROP_DISTANCE`,
            or the grasp let go).
        refused_steps: Steps at which a release or join was refused (its end
            state infeasible), summed over the phases.
        aborted: Ramps aborted (a step infeasible, a joining finger lost its contact).
        failure: ``""``, or why the gait failed.
        wall_s: Wall time [s].
        cpu_s: Process CPU time [s].
    """

    t: np.ndarray
    phase: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    depth: np.ndarray
    forces: np.ndarray
    events: list[tuple[int, str, int, float, float, str]] = field(default_factory=list)
    yaw: float = 0.0
    tilt: float = 0.0
    drop: float = 0.0
    max_distance: float = 0.0
    dropped: bool = False
    refused_steps: int = 0
    aborted: int = 0
    failure: str = ""
    wall_s: float = 0.0
    cpu_s: float = 0.0

    def success(self, target: float, tolerance: float = YAW_TOLERANCE) -> bool:
        """Turned to ``target`` within ``tolerance`` [rad], never dropped, every phase done."""
        return (
            not self.dropped
            and not self.failure
            and abs(self.yaw - target) <= tolerance
            and self.tilt <= TILT_TOLERANCE
        )

    def summary(self, target: float) -> dict[str, Any]:
        """The verdict and its numbers, as data."""
        return {
            "success": self.success(target),
            "yaw_rad": self.yaw,
            "yaw_error_rad": self.yaw - target,
            "tilt_rad": self.tilt,
            "drop_m": self.drop,
            "max_distance_m": self.max_distance,
            "dropped": self.dropped,
            "refused_steps": self.refused_steps,
            "aborted": self.aborted,
            "failure": self.failure,
            "duration_s": float(self.t[-1]) if len(self.t) else 0.0,
        }


def _document(plan: GaitPlan, ph: GaitPhase, mass: float, friction: float) -> dict[str, Any]:
    """The scenario document of one phase (before its kind's additions)."""
    c, ctrl, cube = plan.contact, plan.controller, plan.cube
    return {
        "name": "gait-phase",
        "hand": plan.hand,
        "duration": 1.0,
        "q0": list(ph.q),
        "reference": {"type": "step", "final": list(ph.q), "time": 0.0},
        "object": {
            "shape": "box",
            "size": [cube["edge"]] * 3,
            "mass": mass,
            "position": list(ph.pose["position"]),
            "quaternion": list(ph.pose["quaternion"]),
        },
        "contact": {
            "model": "coulomb",
            "stiffness": c["stiffness"],
            "damping": c["damping"],
            "friction": friction,
        },
        "grasp": {
            "allocation": "qp",
            "friction": ctrl["friction"],
            "facets": ctrl["facets"],
            "min_normal_force": ctrl["min_normal_force"],
            "max_normal_force": ctrl["max_normal_force"],
            "min_contacts": ctrl["min_contacts"],
            "object_mass": ctrl["mass"],
        },
    }


def _segment(
    plan: GaitPlan, ph: GaitPhase, mass: float, friction: float
) -> tuple[dict, float, float]:
    """(document, the time its exit condition is first checked, the latest end) of a phase."""
    doc = _document(plan, ph, mass, friction)
    if ph.kind == "turn":
        end = Rotation.from_rotvec(np.asarray(plan.axis) * ph.yaw_end) * Rotation.from_rotvec(
            np.asarray(plan.axis) * plan.cube.get("yaw", 0.0)
        )
        doc["grasp"]["waypoints"] = [
            {
                "time": ph.duration,
                "duration": ph.duration,
                "position": list(ph.pose["position"]),
                "orientation": [float(x) for x in end.as_quat()],
            }
        ]
        total = ph.duration + ph.settle
        return doc, total, total
    if ph.kind == "release":
        doc["grasp"]["phases"] = [{"time": 0.0, "release": [ph.finger], "ramp": ph.ramp}]
        return doc, ph.ramp, ph.timeout
    raise AssertionError(ph.kind)  # reposition: see _reposition


def _reposition(
    plan: GaitPlan, move: GaitPhase, join: GaitPhase, mass: float, friction: float
) -> tuple[dict, float, float]:
    """The one segment of a reposition and the join after it."""
    doc = _document(plan, move, mass, friction)
    times = [float(k["time"]) for k in move.knots]
    doc["reference"] = {
        "type": "joint_waypoints",
        "times": times,
        "knots": [list(k["q"]) for k in move.knots],
    }
    approach = times[-2] if len(times) > 1 else 0.0
    doc["grasp"]["phases"] = [{"time": approach, "join": [join.finger], "ramp": join.ramp}]
    return doc, times[-1] + join.ramp, times[-1] + join.timeout


def run_plan(
    plan: GaitPlan,
    *,
    mass: float | None = None,
    friction: float | None = None,
) -> GaitRun:
    """Simulate ``plan`` phase by phase (see the module docstring).

    Args:
        plan: The plan.
        mass: The cube's true mass [kg] (default the plan's nominal; the
            controller keeps believing the nominal).
        friction: The plant's true μ (default the plan's ``contact.friction``).

    Returns:
        The run; ``failure`` says which phase missed its exit condition, if any.

    Raises:
        GaitPlanningError: A mass or μ out of range (naming it).
        SpecError: A phase the scenario format refuses (naming the field).
    """
    m = v.in_range(
        plan.cube["mass"] if mass is None else mass,
        "mass",
        1e-3,
        10.0,
        "kg",
        error=GaitPlanningError,
    )
    mu = v.in_range(
        plan.contact["friction"] if friction is None else friction,
        "friction",
        0.0,
        10.0,
        "",
        error=GaitPlanningError,
    )
    wall, cpu = time.perf_counter(), time.process_time()
    axis = np.asarray(plan.axis, dtype=float)
    pieces: dict[str, list[np.ndarray]] = {k: [] for k in ("t", "phase", "p", "q", "d", "f")}
    events: list[tuple[int, str, int, float, float, str]] = []
    state: SimState | None = None
    offset, failure = 0.0, ""
    refused = aborted = 0
    start_height = float(np.asarray(plan.cube["position"]) @ axis)
    i = 0
    phases = plan.phases
    while i < len(phases):
        ph = phases[i]
        if ph.kind == "reposition":
            if i + 1 >= len(phases) or phases[i + 1].kind != "join":
                failure = f"phases[{i}]: a reposition must be followed by its join"
                break
            doc, first_check, latest = _reposition(plan, ph, phases[i + 1], m, mu)
            done_kinds = 2
        elif ph.kind == "join":
            failure = f"phases[{i}]: a join without a reposition before it"
            break
        else:
            doc, first_check, latest = _segment(plan, ph, m, mu)
            done_kinds = 1
        doc["duration"] = latest + 0.01
        sc = scenario_from_dict(doc)
        sim, q0 = sc.build()
        dt = sim.dt
        n_max = round(latest / dt) + 1
        forces = np.zeros((n_max, sim.plant.n_fingers, 3))
        inner = sim.controller
        if not isinstance(inner, GraspController):  # every phase document has a [grasp]
            raise GaitPlanningError(f"phases[{i}]", ph.kind, "a phase with a grasp controller")
        sim.controller = _Recorded(inner, dt, forces)  # type: ignore[assignment]
        if state is None:
            sim.reset(q0)
        else:
            parts = {"object": dict(state.parts["object"], clock=0.0, scene_time=0.0)}
            sim.reset(
                SimState(0, 0.0, state.q, state.v, state.objects, state.contact_memory, parts)
            )
        schedule = inner.phases
        results = []
        n_first = max(1, round(first_check / dt))
        results.append(sim.record(n_first))
        steps = n_first
        status = "done"
        while schedule is not None and schedule.stats.completed < len(schedule.phases):
            if steps + CHECK_EVERY > n_max:
                status = "timeout"
                break
            results.append(sim.record(CHECK_EVERY))
            steps += CHECK_EVERY
        k = steps
        t_seg = np.concatenate([r.t for r in results])
        obj = [r.objects for r in results if r.objects is not None]
        pieces["t"].append(offset + t_seg)
        pieces["phase"].append(np.full(len(t_seg), i))
        pieces["p"].append(np.concatenate([o.position for o in obj]))
        pieces["q"].append(np.concatenate([o.quaternion for o in obj]))
        pieces["d"].append(np.concatenate([o.contact_depth for o in obj]))
        pieces["f"].append(forces[:k].copy())
        events.append((i, ph.kind, ph.finger, offset, offset + k * dt, status))
        if ph.kind == "reposition":
            events.append((i + 1, "join", ph.finger, offset, offset + k * dt, status))
        offset += k * dt
        state = sim.state
        if schedule is not None:
            refused += schedule.stats.refused
            aborted += schedule.stats.aborted
        if inner.stats.released:
            failure = f"phases[{i}] ({ph.kind}): the grasp let go (the cube left its target)"
        elif status != "done":
            what = "release" if ph.kind == "release" else "join"
            failure = (
                f"phases[{i + done_kinds - 1}] ({what} of finger {ph.finger}): not done within "
                f"its timeout ({schedule.stats.first_refusal or 'no touch'})"  # type: ignore[union-attr]
            )
        if failure:
            break
        drop_now = start_height - float((pieces["p"][-1] @ axis).min())
        if drop_now > DROP_HEIGHT:
            failure = f"phases[{i}] ({ph.kind}): the cube fell {drop_now * 1e3:.1f} mm"
            break
        i += done_kinds
    run = GaitRun(
        t=np.concatenate(pieces["t"]),
        phase=np.concatenate(pieces["phase"]),
        position=np.concatenate(pieces["p"]),
        quaternion=np.concatenate(pieces["q"]),
        depth=np.concatenate(pieces["d"]),
        forces=np.concatenate(pieces["f"]),
        events=events,
        refused_steps=refused,
        aborted=aborted,
        failure=failure,
    )
    _judge(run, plan)
    run.wall_s = time.perf_counter() - wall
    run.cpu_s = time.process_time() - cpu
    return run


def _judge(run: GaitRun, plan: GaitPlan) -> None:
    """Fill the run's yaw, tilt, drop and verdicts."""
    axis = np.asarray(plan.axis, dtype=float)
    start = np.asarray(plan.cube["position"], dtype=float)
    run.drop = max(0.0, float(start @ axis - (run.position @ axis).min()))
    run.max_distance = float(np.linalg.norm(run.position - start, axis=1).max())
    rots = Rotation.from_quat(run.quaternion)
    # yaw about the axis: the swing-twist twist angle of each sample, unwrapped
    vecs = rots.as_quat()[:, :3] @ axis
    twist = 2.0 * np.arctan2(vecs, rots.as_quat()[:, 3])
    twist = np.unwrap(twist - plan.cube.get("yaw", 0.0))
    run.yaw = float(twist[-1])
    body_axis = rots[-1].apply(axis)
    run.tilt = float(math.acos(min(1.0, max(-1.0, float(body_axis @ axis)))))
    run.dropped = (
        run.drop > DROP_HEIGHT or run.max_distance > DROP_DISTANCE or ("let go" in run.failure)
    )


__all__ = ["DROP_DISTANCE", "DROP_HEIGHT", "YAW_TOLERANCE", "GaitRun", "run_plan"]
