r"""A move-cube trial's recorded stages run again with MuJoCo as the plant (issue 19, part 5).

A trial's ``stages`` (:mod:`multifinger.rrc.execute`) are scenario documents:
the pushes and the grasp stage, each planned on the cube's pose where our
simulator's previous stage left it. :func:`mujoco_replay` runs the same
documents (the same plans, the same controller, the same driver stages:
torque limits, joint stops) with MuJoCo as the plant
(:class:`~multifinger.crosscheck.MujocoGrasp`), and **carries MuJoCo's cube
from stage to stage**: each stage's cube starts where MuJoCo's previous stage
left it (rounded to 7 digits as our stages are), not where the document
says. The plans are not redone: a stage planned for our cube meets MuJoCo's
cube wherever MuJoCo put it, so the differences of the engines add up over a
trial as they would on a robot running our plan open loop between stages.

:func:`compare_trial` judges both final poses by the task's rule
(:meth:`~multifinger.rrc.task.Goal.evaluate`) and gives the per-stage
displacements of both engines; ``benchmarks/bench_rrc_mujoco.py`` runs it
on a sample of a campaign's trials (``docs/manipulation.md``, "MuJoCo's
verdicts").
"""

from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from multifinger.rrc.task import Goal, Pose

log = logging.getLogger(__name__)


@dataclass
class MujocoStage:
    """One stage as MuJoCo ran it.

    Attributes:
        kind: ``"push"`` or ``"grasp"``.
        start: The cube's pose at the stage's start (MuJoCo's, carried over).
        end: The cube's pose at the stage's end.
        end_speed: The cube's speed at the end [m/s].
        diverged_at: When MuJoCo reset its state [s], or None.
    """

    kind: str
    start: Pose
    end: Pose
    end_speed: float
    diverged_at: float | None = None


@dataclass
class MujocoReplay:
    """A trial's stages in MuJoCo.

    Attributes:
        stages: One :class:`MujocoStage` per recorded stage.
    """

    stages: list[MujocoStage] = field(default_factory=list)

    @property
    def final(self) -> Pose:
        """The cube's pose at the end of the last stage."""
        return self.stages[-1].end


def _rounded_pose(pose: Pose) -> Pose:
    from multifinger.rrc.benchmark import rounded

    return Pose(tuple(rounded(list(pose.position))), tuple(rounded(list(pose.quaternion))))


def run_mujoco_stage(
    document: dict[str, Any], start: Pose | None = None, contact: Any = None
) -> MujocoStage:
    """Run one stage's scenario document with MuJoCo as the plant.

    Args:
        document: A stage's ``scenario`` (a trial's ``stages[k]["scenario"]``).
        start: The cube's pose at the start (replaces the document's), or None
            (the document's).
        contact: MuJoCo's contact settings
            (:class:`~multifinger.crosscheck.MujocoContact`; default its defaults).

    Returns:
        The stage as MuJoCo ran it.

    Raises:
        ModelError: If MuJoCo is missing.
    """
    from multifinger.crosscheck import MujocoGrasp
    from multifinger.scenarios.toml_io import scenario_from_dict

    doc = copy.deepcopy(document)
    if start is not None:
        start = _rounded_pose(start)
        doc["object"]["position"] = list(start.position)
        doc["object"]["quaternion"] = list(start.quaternion)
    sc = scenario_from_dict(doc)
    run = MujocoGrasp(sc, contact=contact).run()
    begin = Pose(
        tuple(float(x) for x in run.position[0]), tuple(float(x) for x in run.quaternion[0])
    )
    end = Pose(
        tuple(float(x) for x in run.position[-1]), tuple(float(x) for x in run.quaternion[-1])
    )
    kind = "grasp" if "grasp" in doc else "push"
    return MujocoStage(kind, begin, end, float(np.linalg.norm(run.velocity[-1])), run.diverged_at)


def mujoco_replay(
    stages: list[dict[str, Any]], *, carry: bool = True, contact: Any = None
) -> MujocoReplay:
    """Run a trial's recorded stages with MuJoCo as the plant.

    Args:
        stages: A trial's ``stages`` (each with its ``scenario`` document).
        carry: Start each stage's cube where MuJoCo's previous stage left it
            (rounded to 7 digits); False: where the document says (each stage
            alone, from our simulator's pose).
        contact: MuJoCo's contact settings (:class:`~multifinger.crosscheck.MujocoContact`).

    Returns:
        The stages as MuJoCo ran them.

    Raises:
        ValueError: If there is no stage.
    """
    if not stages:
        raise ValueError("a replay needs at least one stage")
    out = MujocoReplay()
    pose: Pose | None = None
    for record in stages:
        stage = run_mujoco_stage(record["scenario"], pose if carry else None, contact)
        if stage.diverged_at is not None:
            log.warning("MuJoCo diverged at %.3f s of a %s stage", stage.diverged_at, stage.kind)
        out.stages.append(stage)
        pose = stage.end
    return out


def _displacement(start: Any, end: Any) -> list[float]:
    return [float(b - a) for a, b in zip(start, end)]


def compare_trial(
    trial: dict[str, Any], level: int, *, carry: bool = True, contact: Any = None
) -> dict[str, Any]:
    """One trial of a campaign's JSON, judged by the task's rule in both engines.

    Args:
        trial: An entry of ``rrc-levelL.json``'s ``trials`` (with ``stages``).
        level: The campaign's level.
        carry: As :func:`mujoco_replay`'s.
        contact: MuJoCo's contact settings.

    Returns:
        ``trial`` (its index), ``ours`` and ``mujoco`` (each ``success``, ``position_error`` [m],
        ``rotation_error`` [rad], ``final_position``, ``final_quaternion``),
        ``agree``, ``final_distance`` (between the engines' final positions
        [m]), and per stage ``kind``, ``ours_displacement`` and
        ``mujoco_displacement`` (of the cube's centre over the stage [m]),
        MuJoCo's cube at the stage's start and end (``mujoco_start``,
        ``mujoco_end``: ``Pose.as_dict()``) and its ``tilt_deg`` at the end. A trial without stages
        (nothing was run) agrees trivially and says so (``stages`` empty).
    """
    from multifinger.rrc.execute import tilt

    goal = Goal(level, Pose(tuple(trial["goal_position"]), tuple(trial["goal_quaternion"])))
    ours_pose = Pose(tuple(trial["final_position"]), tuple(trial["final_quaternion"]))
    ours = goal.evaluate(ours_pose)
    stages = trial.get("stages") or []
    if stages:
        rep = mujoco_replay(stages, carry=carry, contact=contact)
        theirs_pose = rep.final
        rows = [
            {
                "kind": s.kind,
                "ours_displacement": _displacement(
                    r["cube_start"]["position"], r["cube_end"]["position"]
                ),
                "mujoco_displacement": _displacement(s.start.position, s.end.position),
                "mujoco_start": s.start.as_dict(),
                "mujoco_end": s.end.as_dict(),
                "tilt_deg": math.degrees(tilt(s.end)),
                "diverged_at": s.diverged_at,
            }
            for r, s in zip(stages, rep.stages)
        ]
    else:
        theirs_pose, rows = ours_pose, []
    theirs = goal.evaluate(theirs_pose)

    return {
        "trial": trial.get("trial"),
        "ours": _side(ours_pose, ours),
        "mujoco": _side(theirs_pose, theirs),
        "agree": bool(ours.success) == bool(theirs.success),
        "final_distance": float(
            np.linalg.norm(np.array(ours_pose.position) - np.array(theirs_pose.position))
        ),
        "stages": rows,
    }


def replan_trial(
    trial: dict[str, Any],
    level: int,
    episode: float,
    seed: int | None = None,
    robot: str = "pro",
) -> dict[str, Any]:
    """One trial planned and run again with MuJoCo as the plant of every stage.

    The closed loop over stages on MuJoCo: :func:`~multifinger.rrc.execute.execute_trial`
    with ``engine="mujoco"``, each stage planned on the cube where MuJoCo's
    previous stage left it (the same planner, controller and seed as the
    campaign's trial).

    Args:
        trial: An entry of ``rrc-levelL.json``'s ``trials``.
        level: The campaign's level.
        episode: The campaign's episode [s] (its ``config``).
        seed: The campaign's seed: the initial pose and goal are drawn again
            exactly (:func:`~multifinger.rrc.benchmark.draw_trial`), as our
            trial ran; None: the entry's, rounded to 7 digits (a rim push can
            turn on less: level 1's trial 21 took another 4th push in MuJoCo).
        robot: The campaign's robot (its ``config``; :mod:`multifinger.rrc.robot`).

    Returns:
        As :func:`compare_trial` (``stages``: MuJoCo's stages, each with its
        kind, its displacement and ours, None where our k-th stage is
        missing or of another kind), plus each
        engine's number of ``pushes`` and ``failure`` notes.
    """
    from multifinger.rrc.execute import execute_trial

    if seed is None:
        initial = Pose(tuple(trial["initial_position"]), tuple(trial["initial_quaternion"]))
        goal = Goal(level, Pose(tuple(trial["goal_position"]), tuple(trial["goal_quaternion"])))
    else:
        from multifinger.rrc.benchmark import draw_trial

        initial, goal = draw_trial(seed, level, int(trial["trial"]))
    ours_pose = Pose(tuple(trial["final_position"]), tuple(trial["final_quaternion"]))
    ex = execute_trial(level, initial, goal, episode, seed=0, engine="mujoco", robot=robot)
    theirs_pose = ex.final if ex.final is not None else initial
    ours, theirs = goal.evaluate(ours_pose), goal.evaluate(theirs_pose)
    stages = trial.get("stages") or []
    rows = [
        {
            "kind": b["kind"],
            "ours_displacement": None
            if a is None or a["kind"] != b["kind"]
            else _displacement(a["cube_start"]["position"], a["cube_end"]["position"]),
            "mujoco_displacement": _displacement(
                b["cube_start"]["position"], b["cube_end"]["position"]
            ),
        }
        for a, b in zip(stages + [None] * len(ex.stages), ex.stages)
    ]

    note = ex.note or (ex.plan.note if ex.plan is not None else "")
    return {
        "trial": trial.get("trial"),
        "ours": {
            **_side(ours_pose, ours),
            "pushes": trial.get("pushes"),
            "failure": trial.get("failure"),
        },
        "mujoco": {**_side(theirs_pose, theirs), "pushes": ex.pushes, "failure": note},
        "agree": bool(ours.success) == bool(theirs.success),
        "final_distance": float(
            np.linalg.norm(np.array(ours_pose.position) - np.array(theirs_pose.position))
        ),
        "stages": rows,
    }


__all__ = [
    "MujocoReplay",
    "MujocoStage",
    "compare_trial",
    "mujoco_replay",
    "replan_trial",
    "run_mujoco_stage",
]


def _side(pose: Pose, score: Any) -> dict[str, Any]:
    """One engine's verdict and final pose, as the comparison records them."""
    return {
        "success": bool(score.success),
        "position_error": float(score.position_error),
        "rotation_error": float(score.rotation_error),
        "final_position": list(pose.position),
        "final_quaternion": list(pose.quaternion),
    }
