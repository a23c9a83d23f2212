r"""A move-cube trial as a sequence of stages: pushes on the floor, turns (level 4), a grasp.

:func:`execute_trial` plans and runs one stage at a time, each planned on the
cube's pose where the previous stage left it (closed loop over stages, open
loop within one):

1. **Pushes** (:mod:`multifinger.rrc.push`), at most :data:`MAX_PUSHES`,
   while the cube's centre is more than :data:`PUSH_TOLERANCE` from the push
   target and the episode has room for the push (and, at levels 2–4, for the
   shortest grasp stage after it). The push target is the goal's position on
   the floor at level 1 (a push delivers the cube there), and at levels 2–4
   the point nearest the goal within the robot's :data:`GRASP_RADIUS` of the
   arena's centre, where the three fingers overlap; a level-3 goal beyond the grasp's reach
   but low enough that the cube on the floor under it meets the task's 2 cm
   (:func:`floor_goal`) is pushed to as at level 1. Where no finger can push the cube closer
   to its push target (on the arena's rim each finger reaches one side only),
   :data:`MAX_DETOURS` push per trial may aim at the arena's centre instead (a detour: from
   there every finger reaches), and the next push aims at the target again;
   not when the cube lies within the task's 2 cm of it already.
2. **The turn on the floor** (level 4, :func:`~multifinger.rrc.turn.turn_on_floor`):
   regrasp stages that tip the cube until the goal's face is up and yaw it
   until the rest is a small in-air turn, while the episode has room for
   them and the shortest grasp stage after them.
3. **The grasp stage** (levels 2–4; at level 1 and for a level-3 floor goal
   only if the pushes left the cube more than the task's 2 cm from the goal):
   :func:`~multifinger.rrc.plan.plan_trial` on the cube's pose after the
   pushes, with the time that is left.

Every stage is a scenario document (the format of scenario files, every
number at 7 significant digits) whose cube starts where the previous stage's
cube ended (rounded the same way) and whose hand starts and ends raised
(:func:`~multifinger.rrc.push.raised_configuration`). A push stage ends with
the hand raised and the cube at rest on the floor, so a stage boundary carries
no velocity and no contact: the next stage's contacts start unloaded. What is
not carried over is the hand's tracking error at the boundary (the next stage
starts exactly on the raised configuration; the error is recorded,
``hand_jump_rad``) and the ground contacts' friction anchors (the cube is at
rest, so they carry only its static load). The stages are the plan as data:
:func:`replay` runs them again from a trial's JSON and gives the same run.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from multifinger.exceptions import SpecError
from multifinger.rrc.plan import TrialPlan, final_pose, min_episode, plan_trial
from multifinger.rrc.robot import DEFAULT_ROBOT, check_robot
from multifinger.rrc.task import CUBE_EDGE, SUCCESS_POSITION, Goal, Pose

log = logging.getLogger(__name__)

#: Most pushes per trial.
MAX_PUSHES = 4
#: Pushes per trial that may aim at the arena's centre instead of the push target.
MAX_DETOURS = 1
#: A cube this close to its push target is not pushed again [m].
PUSH_TOLERANCE = 0.01
#: Radius around the arena's centre where the grasp stage starts [m], per robot.
#: The Edu: the synthesis finds three-finger grasps at 30 mm in 11 of 12 directions.
#: The Pro: a grasp that lifts the cube 5 cm (benchmarks/bench_rrc_grasp_reach.py)
#: at 90 mm in 12 of 12 directions for the cube at yaw 0 and 45 deg (at 120 mm in 11
#: and 12, at the rim, 138.7 mm, in 10 of 12 at yaw 0).
GRASP_RADIUS: dict[str, float] = {"pro": 0.09, "edu": 0.03}
#: Level-3 goals farther than this from the centre are beyond a three-fingered grasp
#: [m], per robot. The Edu: the synthesis found grasps at 60 mm in 6 of 12
#: directions, at 90 mm in 1. The Pro: at 120 mm in 11 and 12 of 12 (as above).
FLOOR_GOAL_RADIUS: dict[str, float] = {"pro": 0.12, "edu": 0.06}
#: Highest level-3 goal above the cube's resting height that the pushes deliver on the
#: floor [m]: a cube within PUSH_TOLERANCE under it is within the task's 2 cm (17.3 mm).
FLOOR_GOAL_HEIGHT = math.sqrt(SUCCESS_POSITION**2 - PUSH_TOLERANCE**2)
#: Slowest cube at the end of a push stage [m/s] (faster is logged).
REST_SPEED = 1e-3
#: Largest tilt of a pushed cube off the face it rests on [rad] (5 deg); beyond it the
#: push has tipped the cube (a link landed on it) and the trial stops.
MAX_TILT = math.radians(5.0)


def tilt(pose: Pose) -> float:
    """Angle between the vertical and the cube's axis nearest to it [rad] (0: on a face)."""
    up = np.abs(pose.rotation.as_matrix()[2, :])  # the cube's axes' vertical components
    return math.acos(min(1.0, float(up.max())))


def floor_goal(level: int, goal: Goal, robot: str = DEFAULT_ROBOT) -> bool:
    """True if the pushes alone should deliver the cube to ``goal`` (on the floor).

    Level 1; and at level 3 a goal out of the grasp's reach
    (the robot's :data:`FLOOR_GOAL_RADIUS` from the centre) but low enough
    (:data:`FLOOR_GOAL_HEIGHT`) that the cube resting on the floor under it,
    within :data:`PUSH_TOLERANCE`, is within the task's 2 cm.
    """
    if level == 1:
        return True
    x, y, z = goal.pose.position
    return (
        level == 3
        and math.hypot(x, y) > FLOOR_GOAL_RADIUS[check_robot(robot)]
        and z - CUBE_EDGE / 2 <= FLOOR_GOAL_HEIGHT
    )


def push_target(level: int, pose: Pose, goal: Goal, robot: str = DEFAULT_ROBOT) -> np.ndarray:
    """Where the pushes should bring the cube's centre (x, y) [m]."""
    g = np.array(goal.pose.position[:2], dtype=float)
    if floor_goal(level, goal, robot):
        return g
    r, reach = float(np.linalg.norm(g)), GRASP_RADIUS[check_robot(robot)]
    return g if r <= reach else g * (reach / r)


def push_document(pose: Pose, push: Any, robot: str = DEFAULT_ROBOT) -> dict[str, Any]:
    """The scenario document of a push stage (hand raised at start and end, no grasp)."""
    from multifinger.rrc.benchmark import rounded
    from multifinger.rrc.plan import _scenario_document
    from multifinger.rrc.push import PUSH_GAINS, raised_configuration

    doc = _scenario_document(pose, push.duration, robot)
    doc.pop("grasp")
    doc["description"] = "a TriFinger move-cube push stage (multifinger rrc)"
    doc.update(
        q0=[float(x) for x in raised_configuration(robot)],
        reference={
            "type": "joint_waypoints",
            "times": list(push.times),
            "knots": [list(k) for k in push.knots],
        },
        joint_gains=dict(PUSH_GAINS),
    )
    return rounded(doc)


def _pose_dict(pose: Pose) -> dict[str, list[float]]:
    return {"position": list(pose.position), "quaternion": list(pose.quaternion)}


def _rounded_pose(pose: Pose) -> Pose:
    from multifinger.rrc.benchmark import rounded

    return Pose(tuple(rounded(list(pose.position))), tuple(rounded(list(pose.quaternion))))


#: The plants a stage can run on (:func:`run_scenario`).
ENGINES = ("multifinger", "mujoco")


def run_scenario(sc: Any, engine: str = "multifinger") -> Any:
    """Run a stage's scenario on ``engine``: its :class:`~multifinger.simulation.SimulationResult`.

    Args:
        sc: The stage's scenario.
        engine: ``"multifinger"`` (our simulator, ``sc.run()``) or ``"mujoco"``
            (MuJoCo as the plant of the same driver, controller and stages:
            :class:`~multifinger.crosscheck.MujocoGrasp`, the same number of samples).

    Raises:
        SpecError: If ``engine`` is neither.
    """
    if engine == "multifinger":
        return sc.run()
    if engine == "mujoco":
        from multifinger.crosscheck import MujocoGrasp

        grasp = MujocoGrasp(sc)
        sim = grasp.simulator()
        sim.reset(grasp.q0)
        return sim.record(round(sc.duration / sc.dt) + 1)
    raise SpecError("engine", engine, f"must be one of {', '.join(ENGINES)}")


def run_stage(document: dict[str, Any], engine: str = "multifinger") -> tuple[Any, Any]:
    """Build and run one stage's scenario on ``engine`` (:func:`run_scenario`).

    Returns:
        ``(scenario, result)``.
    """
    from multifinger.scenarios.toml_io import scenario_from_dict

    sc = scenario_from_dict(document)
    return sc, run_scenario(sc, engine)


@dataclass
class Execution:
    """A trial's stages as run.

    Attributes:
        stages: One JSON-ready record per stage (``kind``, ``start_s``,
            ``duration_s``, ``scenario``, ``push``, ``cube_start``, ``cube_end``,
            ``max_torque_Nm``, ``max_torque_command_Nm``, ``saturated_fraction``,
            ``hand_jump_rad``, ``end_speed_m_s``).
        final: The cube's pose at the end.
        plan: The grasp stage's plan (None: no grasp stage was run or found).
        pushes: Push stages run.
        note: Why the trial stops short (pushes; the grasp stage's own note is
            ``plan.note``).
        simulated: Simulated time over all stages [s].
        tipped: A push left the cube more than :data:`MAX_TILT` off a face.
        tips: Tip-over stages run (level 4, :mod:`multifinger.rrc.turn`).
        yaws: Floor-yaw stages run (level 4).
    """

    stages: list[dict[str, Any]] = field(default_factory=list)
    final: Pose | None = None
    plan: TrialPlan | None = None
    pushes: int = 0
    note: str = ""
    simulated: float = 0.0
    tipped: bool = False
    tips: int = 0
    yaws: int = 0

    def torque(self) -> dict[str, float | None]:
        """Largest applied and commanded torque, and the saturated fraction over the stages."""
        if not self.stages:
            return {"max_abs_Nm": None, "max_command_Nm": None, "saturated_fraction": None}
        total = sum(s["duration_s"] for s in self.stages)
        return {
            "max_abs_Nm": max(s["max_torque_Nm"] for s in self.stages),
            "max_command_Nm": max(s["max_torque_command_Nm"] for s in self.stages),
            "saturated_fraction": sum(
                s["saturated_fraction"] * s["duration_s"] for s in self.stages
            )
            / total,
        }


def _record(
    kind: str, start: float, document: dict[str, Any], sc: Any, result: Any, before: Pose
) -> dict[str, Any]:
    torque = sc.summary(result)["torque"]
    after = final_pose(result)
    o = result.objects
    return {
        "kind": kind,
        "start_s": start,
        "duration_s": float(result.t[-1]),
        "scenario": document,
        "push": None,
        "cube_start": _pose_dict(before),
        "cube_end": _pose_dict(after),
        "max_torque_Nm": float(torque["max_abs_Nm"]),
        "max_torque_command_Nm": float(torque["max_command_Nm"]),
        "saturated_fraction": float(torque["saturated_fraction"]),
        "hand_jump_rad": float(np.abs(result.q[-1] - result.q_ref[-1]).max()),
        "end_speed_m_s": float(np.linalg.norm(o.velocity[-1])),
    }


def execute_trial(
    level: int,
    initial: Pose,
    goal: Goal,
    episode: float,
    seed: int = 0,
    *,
    engine: str = "multifinger",
    robot: str = DEFAULT_ROBOT,
) -> Execution:
    """Plan and run one trial stage by stage (see the module docstring).

    Args:
        level: 1–4.
        initial: The cube's initial pose.
        goal: The goal.
        episode: Simulated time of the trial [s] (:func:`~multifinger.rrc.plan.check_episode`).
        seed: Seed of the grasp synthesis.
        engine: The plant every stage runs on (:func:`run_scenario`): each
            stage is planned on the cube where this engine's previous stage
            left it (``"mujoco"``: the closed loop over stages on MuJoCo).
        robot: ``"pro"`` (the TriFingerPro) or ``"edu"`` (:mod:`multifinger.rrc.robot`).

    Returns:
        The stages as run, the final pose and the grasp stage's plan.
    """
    from multifinger.rrc.push import plan_push

    robot = check_robot(robot)
    ex = Execution(final=initial)
    pose, t = initial, 0.0
    last = initial  # the cube's pose at the end of the last stage run, unrounded
    on_floor = floor_goal(level, goal, robot)
    reserve = 0.0 if on_floor else min_episode(level)
    target = push_target(level, initial, goal, robot)
    detours = 0
    for _ in range(MAX_PUSHES):
        gap = float(np.linalg.norm(np.array(pose.position[:2]) - target))
        if gap <= PUSH_TOLERANCE:
            break
        aim = target
        push = plan_push(pose, target, robot=robot)
        if (
            push is None
            and detours < MAX_DETOURS
            and float(np.linalg.norm(target)) > GRASP_RADIUS[robot]
            and gap > SUCCESS_POSITION  # a cube already within the task's 2 cm stays
        ):
            # a detour by the centre, where every finger reaches: the next push starts there
            aim = np.zeros(2)
            push = plan_push(pose, aim, robot=robot)
            detours += push is not None
        if push is None:
            ex.note = f"no finger can push the cube {gap * 1e3:.0f} mm to its push target"
            break
        if t + push.duration + reserve > episode:
            ex.note = f"no time left for a push of {gap * 1e3:.0f} mm"
            break
        document = push_document(pose, push, robot)
        sc, result = run_stage(document, engine)
        record = _record("push", t, document, sc, result, pose)
        record["push"] = {**push.as_dict(), "target": [float(x) for x in aim]}
        if record["end_speed_m_s"] > REST_SPEED:
            log.info("push %d ends with the cube at %.2g m/s", ex.pushes, record["end_speed_m_s"])
        ex.stages.append(record)
        ex.pushes += 1
        t += record["duration_s"]
        last = final_pose(result)
        pose = _rounded_pose(last)
        if tilt(last) > MAX_TILT:
            ex.tipped = True
            ex.note = f"push {ex.pushes} left the cube tilted {math.degrees(tilt(last)):.0f} deg"
            ex.final, ex.simulated = last, t
            return ex
    else:
        gap = float(np.linalg.norm(np.array(pose.position[:2]) - target))
        if gap > PUSH_TOLERANCE:
            ex.note = f"{MAX_PUSHES} pushes leave the cube {gap * 1e3:.0f} mm from its push target"
    if level == 4 and not ex.tipped:  # the turn on the floor: tips and yaws by regrasps
        from multifinger.rrc.plan import _scenario_document
        from multifinger.rrc.turn import turn_on_floor

        turns = turn_on_floor(
            pose,
            goal.pose,
            t,
            episode,
            min_episode(level),
            hand=_scenario_document(pose, episode, robot)["hand"],
            seed=seed,
            engine=engine,
        )
        ex.stages += turns.stages
        ex.tips, ex.yaws = turns.tips, turns.yaws
        if turns.stages:
            t, last = turns.time, turns.final
            pose = _rounded_pose(last)
        if turns.note:
            ex.note = f"{ex.note}; {turns.note}" if ex.note else turns.note
    ex.final = last
    off = float(np.linalg.norm(np.array(last.position) - np.array(goal.pose.position)))
    if on_floor and off <= SUCCESS_POSITION:
        ex.simulated = t
        return ex
    if episode - t < min_episode(level):
        ex.note = ex.note or "no time left for the grasp"
        ex.simulated = t
        return ex
    plan = plan_trial(level, pose, goal, episode, seed=seed, duration=episode - t, robot=robot)
    ex.plan = plan
    if plan.scenario is not None:
        assert plan.document is not None
        result = run_scenario(plan.scenario, engine)
        ex.stages.append(_record("grasp", t, plan.document, plan.scenario, result, pose))
        t += float(result.t[-1])
        ex.final = final_pose(result)
    ex.simulated = t
    return ex


def replay(stages: list[dict[str, Any]]) -> Pose:
    """Run a trial's stages again from their documents (a trial's ``stages``): the final pose.

    Each stage's scenario is built from its document alone; the cube of each
    stage starts where the document says (the previous stage's end, rounded).
    """
    pose = None
    for record in stages:
        _, result = run_stage(record["scenario"])
        pose = final_pose(result)
    if pose is None:
        raise ValueError("a replay needs at least one stage")
    return pose


__all__ = [
    "ENGINES",
    "GRASP_RADIUS",
    "MAX_DETOURS",
    "MAX_PUSHES",
    "MAX_TILT",
    "PUSH_TOLERANCE",
    "Execution",
    "execute_trial",
    "floor_goal",
    "push_document",
    "push_target",
    "replay",
    "run_scenario",
    "run_stage",
    "tilt",
]
