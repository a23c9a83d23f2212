r"""The move-cube benchmark: N trials of one level, run and scored as the RRC 2020 task.

:class:`RRCCampaign` is a campaign of the robustness machinery
(:func:`multifinger.robustness.campaign.run_campaign`: this process, a
process pool or a Dask cluster; a JSON checkpoint after every chunk;
``--resume``). Trial ``i`` of level ``L`` and seed ``S`` draws its initial pose
and goal from ``numpy.random.default_rng([S, L, i])``
(:func:`~multifinger.rrc.task.sample_initial_pose`, then
:func:`~multifinger.rrc.task.sample_goal`), is planned by
:func:`~multifinger.rrc.plan.plan_trial` and simulated; its entry gives the
poses, the task's cost at the end of the episode and the success verdict.
Every number of an entry is rounded to :data:`DIGITS` significant digits when
it is made, so the checkpoint, a resumed run and the output file hold the same
text; the entries depend only on (robot, level, seed, trial, episode), not on
the runner.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from multifinger.exceptions import MultifingerError, SimulationDivergedError, SpecError
from multifinger.rrc.plan import check_episode, default_episode
from multifinger.rrc.robot import DEFAULT_ROBOT, check_robot, hand_name
from multifinger.rrc.task import (
    SUCCESS_POSITION,
    SUCCESS_ROTATION,
    TORQUE_LIMIT,
    Goal,
    Pose,
    check_level,
    sample_goal,
    sample_initial_pose,
)

log = logging.getLogger(__name__)

#: Significant digits of every number in an entry.
DIGITS = 7
#: Format tag of the output document.
FORMAT = "multifinger-rrc/1"
#: Why a trial failed (``failure`` of an entry; None for a success).
FAILURES = (
    "push fell short",  # a floor goal: the pushes end > 2 cm from it, and no grasp moves it
    "push tipped the cube",  # a push left the cube off its face (a link landed on it)
    "no grasp",  # no grasp of the cube where it lies, even for the lift
    "goal out of reach",  # no grasp follows the whole move; the cube ends short
    "rotation beyond the grasp",  # level 4: the turn needs a regrasp
    "position missed",  # planned to the goal, ended > 2 cm off
    "rotation missed",  # level 4: planned within 0.4 rad, ended beyond
    "hand left its reference",  # a stage ended with the hand off its reference (HAND_JUMP)
    "diverged",
    "error",
)

#: The largest tracking error of the hand at the end of a stage that another stage
#: follows [rad]. The next stage starts on its own start configuration, so a larger
#: error would be a jump of the hand between stages, not physics: such a trial is
#: not a success (``failure`` "hand left its reference"; ``max_hand_jump_rad``).
#: Measured at level 4 (200 trials): the joint loop's error after a stage's settle
#: is at most 6 mrad; a finger whose reference ran away ends 1.5-3.8 rad off.
HAND_JUMP = 0.05

#: Type of each field of an entry (checked when a checkpoint is resumed).
ENTRY_TYPES: dict[str, tuple[type, ...]] = {
    "status": (str,),
    "success": (bool,),
    "failure": (str, type(None)),
    "cost": (int, float),
    "position_error": (int, float),
    "rotation_error": (int, float),
    "initial_position": (list,),
    "initial_quaternion": (list,),
    "goal_position": (list,),
    "goal_quaternion": (list,),
    "final_position": (list,),
    "final_quaternion": (list,),
    "fingers": (list,),
    "pushes": (int,),
    "stages": (list,),
    "push_note": (str,),
    "path_fraction": (int, float),
    "rotation_needed": (int, float),
    "rotation_planned": (int, float),
    "rotation_reachable": (int, float, type(None)),
    "rotation_limit": (str,),
    "note": (str,),
    "error": (str, type(None)),
    "max_torque_Nm": (int, float, type(None)),
    "max_torque_command_Nm": (int, float, type(None)),
    "saturated_fraction": (int, float, type(None)),
    "simulated_s": (int, float),
    "max_hand_jump_rad": (int, float),
    "wall_s": (int, float),
    "cpu_s": (int, float),
}
#: Entry fields that depend on where and how a trial ran (left out of the results file).
TIMING_FIELDS = ("wall_s", "cpu_s")


def rounded(x: Any, digits: int = DIGITS) -> Any:
    """``x`` with every float rounded to ``digits`` significant digits (never ``-0``)."""
    if isinstance(x, bool) or x is None or isinstance(x, (str, int)):
        return x
    if isinstance(x, float):
        if not math.isfinite(x):
            return x
        y = float(f"{x:.{digits}g}")
        return 0.0 if y == 0.0 else y
    if isinstance(x, dict):
        return {k: rounded(val, digits) for k, val in x.items()}
    if isinstance(x, (list, tuple)):
        return [rounded(val, digits) for val in x]
    if isinstance(x, (np.floating, np.integer)):
        return rounded(x.item(), digits)
    return x


def trial_rng(seed: int, level: int, trial: int) -> np.random.Generator:
    """The generator of one trial: ``default_rng([seed, level, trial])``."""
    return np.random.default_rng([seed, level, trial])


def draw_trial(seed: int, level: int, trial: int) -> tuple[Pose, Goal]:
    """The initial pose and the goal of one trial."""
    rng = trial_rng(seed, level, trial)
    initial = sample_initial_pose(rng)
    return initial, sample_goal(level, rng)


@dataclass(frozen=True)
class RRCCampaign:
    """``trials`` move-cube trials of one level (the campaign protocol of ``run_campaign``).

    Args:
        level: 1–4.
        trials: Number of trials, >= 1.
        seed: Campaign seed, >= 0.
        episode: Simulated time per trial [s]
            (:func:`~multifinger.rrc.plan.check_episode`); None: the level's
            default (:func:`~multifinger.rrc.plan.default_episode`: 15 s, 30 s at
            level 4).
        robot: ``"pro"`` (the TriFingerPro, the task's robot) or ``"edu"``
            (:mod:`multifinger.rrc.robot`).

    Raises:
        SpecError: Naming ``level``, ``--trials``, ``--seed``, ``--episode`` or ``--robot``.
    """

    level: int
    trials: int
    seed: int = 0
    episode: float | None = None
    robot: str = DEFAULT_ROBOT

    def __post_init__(self) -> None:
        from multifinger.resource_limits import MAX_TRIALS

        object.__setattr__(self, "level", check_level(self.level))
        t = self.trials
        if isinstance(t, bool) or not isinstance(t, int) or not 1 <= t <= MAX_TRIALS:
            raise SpecError("--trials", t, f"must be an integer in [1, {MAX_TRIALS}]")
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise SpecError("--seed", s, "must be an integer >= 0")
        episode = default_episode(self.level) if self.episode is None else self.episode
        object.__setattr__(self, "episode", check_episode(episode, self.level))
        object.__setattr__(self, "robot", check_robot(self.robot, "--robot"))

    @property
    def n_cases(self) -> int:
        """Number of trials."""
        return self.trials

    @property
    def label(self) -> str:
        """The progress bar's name."""
        return f"rrc level {self.level} ({self.robot})"

    def config(self) -> dict[str, Any]:
        """What identifies the results (checkpoint and output)."""
        from multifinger.rrc import execute, plan, push, turn

        planning = {
            "nominal_s": dict(plan.NOMINAL),
            "min_speed_factor": plan.MIN_SPEED_FACTOR,
            "carry_clearance_m": plan.CARRY_CLEARANCE,
            "level4_carry_height_m": plan.LEVEL4_CARRY_HEIGHT,
            "rotation_margin": plan.ROTATION_MARGIN,
            "level4_grasps": plan.LEVEL4_GRASPS[self.robot],
            "path_fractions": list(plan.PATH_FRACTIONS),
            "transit_s": dict(plan.TRANSIT),
            "max_pushes": execute.MAX_PUSHES,
            "max_detours": execute.MAX_DETOURS,
            "floor_goal_radius_m": execute.FLOOR_GOAL_RADIUS[self.robot],
            "floor_goal_height_m": execute.FLOOR_GOAL_HEIGHT,
            "push_tolerance_m": execute.PUSH_TOLERANCE,
            "grasp_radius_m": execute.GRASP_RADIUS[self.robot],
            "max_tilt_rad": execute.MAX_TILT,
            "turn": {
                "yaw_lift_m": turn.YAW_LIFT,
                "tip_clearance_m": turn.TIP_CLEARANCE,
                "turn_margin": turn.TURN_MARGIN,
                "min_yaw_step_rad": turn.MIN_YAW_STEP,
                "yaw_tolerance_rad": turn.YAW_TOLERANCE,
                "retreat_m": turn.RETREAT,
                "max_regrasps": turn.MAX_REGRASPS,
                "min_time_scale": turn.MIN_TIME_SCALE,
                "pre_yaws_rad": list(turn.PRE_YAWS),
                "timing_s": dict(turn.REGRASP_TIMING),
            },
            "push": {
                "cone_rad": push.PUSH_CONE,
                "height_m": push.PUSH_HEIGHT,
                "lead_m": push.PUSH_LEAD,
                "stroke_step_m": push.STROKE_STEP,
                "min_progress_m": push.MIN_PROGRESS,
                "link_clearance_m": push.LINK_CLEARANCE,
                "distal_overlap_m": push.DISTAL_OVERLAP,
                "gains": dict(push.PUSH_GAINS),
                "timing_s": dict(push.TIMING),
            },
        }
        return {
            "benchmark": "rrc-move-cube",
            "level": self.level,
            "trials": self.trials,
            "seed": self.seed,
            "episode_s": self.episode,
            "robot": self.robot,
            "hand": hand_name(self.robot),
            "torque_limit_Nm": TORQUE_LIMIT,
            "success": {
                "position_m": SUCCESS_POSITION,
                "rotation_rad": SUCCESS_ROTATION,
                "hand_jump_rad": HAND_JUMP,
            },
            "planning": planning,
            "planning_sha256": hashlib.sha256(
                json.dumps(planning, sort_keys=True).encode()
            ).hexdigest(),
        }

    def run_case(self, case: int) -> dict[str, Any]:
        """Plan, run and score trial ``case`` (:func:`run_rrc_trial`)."""
        return run_rrc_trial(self, case)

    def check_entry(self, c: int, entry: dict[str, Any]) -> str | None:
        """Why a checkpointed entry is damaged, or None."""
        from multifinger.robustness.campaign import check_entry_fields

        initial, goal = draw_trial(self.seed, self.level, c)
        wanted = {
            "case": c,
            "trial": c,
            "level": self.level,
            "initial_position": rounded(list(initial.position)),
            "goal_position": rounded(list(goal.pose.position)),
        }
        reason = check_entry_fields(c, entry, wanted, ENTRY_TYPES)
        if reason:
            return reason
        if entry["status"] not in ("ok", "no grasp", "error", "diverged"):
            return f"entry {c}: status = {entry['status']!r} is not ok, no grasp, error or diverged"
        if entry["failure"] is not None and entry["failure"] not in FAILURES:
            return f"entry {c}: failure = {entry['failure']!r} is not one of {list(FAILURES)}"
        return None


def _failure(
    campaign: RRCCampaign, plan: Any, goal: Goal, actual: Pose, tipped: bool = False
) -> str | None:
    score = goal.evaluate(actual)
    if score.success:
        return None
    if tipped:
        return "push tipped the cube"
    if plan is None:
        return "push fell short"
    if plan.scenario is None:
        return "no grasp"
    if plan.path_fraction < 1.0:
        return "goal out of reach"
    if campaign.level == 4 and plan.rotation_needed - plan.rotation_planned > SUCCESS_ROTATION:
        return "rotation beyond the grasp"
    if score.position_error > SUCCESS_POSITION:
        return "position missed"
    return "rotation missed"


def run_rrc_trial(campaign: RRCCampaign, case: int) -> dict[str, Any]:
    """One trial's entry (see the module docstring); refusals and divergence are recorded."""
    from multifinger.robustness.campaign import _quiet_library_warnings
    from multifinger.rrc.execute import execute_trial

    initial, goal = draw_trial(campaign.seed, campaign.level, case)
    entry: dict[str, Any] = {
        "case": case,
        "trial": case,
        "level": campaign.level,
        "initial_position": list(initial.position),
        "initial_quaternion": list(initial.quaternion),
        "goal_position": list(goal.pose.position),
        "goal_quaternion": list(goal.pose.quaternion),
        "status": "ok",
        "error": None,
        "fingers": [],
        "pushes": 0,
        "stages": [],
        "push_note": "",
        "path_fraction": 0.0,
        "rotation_needed": 0.0,
        "rotation_planned": 0.0,
        "rotation_reachable": None,
        "rotation_limit": "",
        "note": "",
        "max_torque_Nm": None,
        "max_torque_command_Nm": None,
        "saturated_fraction": None,
        "simulated_s": 0.0,
    }
    start, cpu = time.perf_counter(), time.thread_time()
    actual = initial  # where the cube stays when nothing moves it
    plan = None
    ex = None
    try:
        with _quiet_library_warnings():
            ex = execute_trial(
                campaign.level, initial, goal, campaign.episode, seed=0, robot=campaign.robot
            )
            plan = ex.plan
            actual = ex.final if ex.final is not None else initial
            torque = ex.torque()
            entry.update(
                pushes=ex.pushes,
                stages=ex.stages,
                push_note=ex.note,
                max_torque_Nm=torque["max_abs_Nm"],
                max_torque_command_Nm=torque["max_command_Nm"],
                saturated_fraction=torque["saturated_fraction"],
                simulated_s=ex.simulated,
            )
            if plan is not None:
                entry.update(
                    fingers=list(plan.fingers),
                    path_fraction=plan.path_fraction,
                    rotation_needed=plan.rotation_needed,
                    rotation_planned=plan.rotation_planned,
                    rotation_reachable=plan.rotation_reachable,
                    rotation_limit=plan.rotation_limit,
                    note=plan.note,
                )
                if plan.scenario is None:
                    entry["status"] = "no grasp"
    except SimulationDivergedError as e:
        entry.update(status="diverged", error=" ".join(str(e).split()))
    except MultifingerError as e:
        entry.update(status="error", error=" ".join(str(e).split()))
    except (ValueError, ArithmeticError) as e:  # numpy's LinAlgError is a ValueError
        log.info("rrc trial %d: %s", case, e, exc_info=True)
        entry.update(status="error", error=f"{type(e).__name__}: {' '.join(str(e).split())}")
    score = goal.evaluate(actual)
    jump = max((float(st["hand_jump_rad"]) for st in ex.stages[:-1]), default=0.0) if (
        ex is not None) else 0.0  # fmt: skip
    entry.update(
        final_position=list(actual.position),
        final_quaternion=list(actual.quaternion),
        cost=score.cost,
        position_error=score.position_error,
        rotation_error=score.rotation_error,
        max_hand_jump_rad=jump,
        # the task's verdict on where the cube ends, even if nothing moved it (a goal
        # drawn within 2 cm of the start); a refused or diverged run never succeeds,
        # nor one whose hand had to jump between stages
        success=bool(score.success and entry["status"] in ("ok", "no grasp") and jump <= HAND_JUMP),
    )
    if entry["status"] in ("diverged", "error"):
        entry["failure"] = entry["status"]
    elif ex is not None and score.success and jump > HAND_JUMP:
        entry["failure"] = "hand left its reference"
    elif ex is not None:
        entry["failure"] = (
            None if entry["success"] else _failure(campaign, plan, goal, actual, ex.tipped)
        )
    entry["wall_s"] = time.perf_counter() - start
    entry["cpu_s"] = time.thread_time() - cpu
    return rounded(entry)


def summarize(entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Success rate with its Wilson interval, cost statistics and failure counts."""
    from multifinger.robustness.report import wilson_interval

    n = len(entries)
    successes = sum(1 for e in entries if e["success"])
    lo, hi = wilson_interval(successes, n)
    costs = np.array([e["cost"] for e in entries], dtype=float)
    errors = np.array([e["position_error"] for e in entries], dtype=float)
    angles = np.array([e["rotation_error"] for e in entries], dtype=float)
    failures = Counter(e["failure"] for e in entries if e["failure"] is not None)
    planned = [e for e in entries if e["status"] == "ok"]
    torques = [e["max_torque_Nm"] for e in planned if e["max_torque_Nm"] is not None]
    saturated = [e for e in planned if (e["saturated_fraction"] or 0.0) > 0.0]

    def q(values: np.ndarray, p: float) -> float | None:
        return float(np.percentile(values, p)) if len(values) else None

    return rounded(
        {
            "trials": n,
            "successes": successes,
            "success_rate": successes / n if n else None,
            "success_ci95": [lo, hi],
            "median_cost": q(costs, 50),
            "mean_cost": float(costs.mean()) if n else None,
            "cost_quartiles": [q(costs, 25), q(costs, 75)],
            "median_position_error_m": q(errors, 50),
            "median_rotation_error_rad": q(angles, 50),
            "grasped": len(planned),
            "success_rate_grasped": (
                sum(1 for e in planned if e["success"]) / len(planned) if planned else None
            ),
            "failures": {k: failures[k] for k in FAILURES if failures[k]},
            "max_torque_Nm": max(torques) if torques else None,
            "trials_torque_saturated": len(saturated),
        }
    )


def output_names(level: int) -> list[str]:
    """The files a level's campaign writes into ``--out``."""
    return [f"rrc-level{level}.json", f"rrc-level{level}.png", f"rrc-level{level}-execution.json"]


def results_document(campaign: RRCCampaign, entries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """``rrc-levelL.json``: config, summary, trials (no timings: the same on every runner)."""
    trials = [{k: val for k, val in e.items() if k not in TIMING_FIELDS} for e in entries]
    return {
        "format": FORMAT,
        "config": campaign.config(),
        "summary": summarize(entries),
        "trials": trials,
    }


def execution_document(result: Any) -> dict[str, Any]:
    """``rrc-levelL-execution.json``: where and how long the campaign ran."""
    entries = result.entries
    wall = [e["wall_s"] for e in entries]
    cpu = [e["cpu_s"] for e in entries]
    return rounded(
        {
            "runner": result.runner,
            "wall_s": result.wall_s,
            "resumed_trials": result.resumed,
            "trial_wall_s_total": sum(wall),
            "trial_cpu_s_total": sum(cpu),
            "trial_cpu_s_mean": sum(cpu) / len(cpu) if cpu else None,
            "trial_wall_s": {str(e["case"]): e["wall_s"] for e in entries},
        },
        4,
    )


def dumps(doc: Any) -> str:
    """JSON text every run of the same campaign writes byte for byte (sorted keys)."""
    return json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n"


def make_figure(campaign: RRCCampaign, entries: Sequence[dict[str, Any]]) -> Any:
    """Final position errors (and at level 4 rotation errors) against the success thresholds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = summarize(entries)
    errors = np.array([max(e["position_error"], 1e-5) for e in entries]) * 1e3
    ok = np.array([e["success"] for e in entries])
    panels = 2 if campaign.level == 4 else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.2 * panels, 3.6), squeeze=False)
    ax = axes[0, 0]
    bins = np.logspace(-2, np.log10(max(300.0, errors.max() * 1.1)), 30)
    ax.hist(
        [errors[ok], errors[~ok]],
        bins=bins,
        stacked=True,
        label=["success", "failure"],
        color=["tab:green", "tab:red"],
    )
    ax.axvline(SUCCESS_POSITION * 1e3, color="k", ls="--", lw=1, label="2 cm")
    ax.set_xscale("log")
    ax.set_xlabel("final position error [mm]")
    ax.set_ylabel("trials")
    ax.legend(fontsize=8)
    if campaign.level == 4:
        ax2 = axes[0, 1]
        needed = np.degrees([e["rotation_needed"] for e in entries])
        final = np.degrees([e["rotation_error"] for e in entries])
        ax2.scatter(needed[ok], final[ok], s=10, color="tab:green", label="success")
        ax2.scatter(needed[~ok], final[~ok], s=10, color="tab:red", label="failure")
        ax2.axhline(math.degrees(SUCCESS_ROTATION), color="k", ls="--", lw=1, label="0.4 rad")
        ax2.plot([0, 180], [0, 180], color="0.6", lw=0.8, label="not turned")
        ax2.set_xlabel("rotation to the goal at the start [deg]")
        ax2.set_ylabel("final rotation error [deg]")
        ax2.legend(fontsize=8)
    lo, hi = s["success_ci95"]
    fig.suptitle(
        f"RRC move-cube level {campaign.level}: {s['successes']}/{s['trials']} "
        f"({100 * (s['success_rate'] or 0):.0f} %, 95 % CI {100 * lo:.0f}-{100 * hi:.0f} %), "
        f"median cost {s['median_cost']:.3g}",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def write_outputs(campaign: RRCCampaign, result: Any, out: str | Path) -> list[Path]:
    """Write the results, the figure and the execution record into ``out``: all or none.

    Raises:
        OutputPathError: A file cannot be written (nothing is left behind).
    """
    import matplotlib.pyplot as plt

    from multifinger.io_utils import OutputGroup

    out = Path(out)
    names = output_names(campaign.level)
    with OutputGroup("--out", create_dirs=True) as group:
        group.write_text(out / names[0], dumps(results_document(campaign, result.entries)))
        fig = make_figure(campaign, result.entries)
        try:
            fig.savefig(
                group.path(out / names[1]), dpi=110, format="png", metadata={"Software": None}
            )
        finally:
            plt.close(fig)
        group.write_text(out / names[2], dumps(execution_document(result)))
    return [out / name for name in names]


__all__ = [
    "DIGITS",
    "ENTRY_TYPES",
    "FAILURES",
    "FORMAT",
    "RRCCampaign",
    "draw_trial",
    "dumps",
    "execution_document",
    "make_figure",
    "output_names",
    "results_document",
    "rounded",
    "run_rrc_trial",
    "summarize",
    "trial_rng",
    "write_outputs",
]
