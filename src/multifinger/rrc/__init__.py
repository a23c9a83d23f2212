"""The Real Robot Challenge move-cube benchmark: the task (:mod:`.task`), plans, campaigns."""

from multifinger.rrc.benchmark import RRCCampaign
from multifinger.rrc.plan import TrialPlan, plan_trial
from multifinger.rrc.task import (
    ARENA_RADIUS,
    CUBE_EDGE,
    CUBE_MASS,
    LEVELS,
    MAX_CENTRE_RADIUS,
    Goal,
    Pose,
    Score,
    check_goal_pose,
    cost,
    evaluate,
    make_rng,
    sample_goal,
    sample_initial_pose,
)

__all__ = [
    "ARENA_RADIUS",
    "CUBE_EDGE",
    "CUBE_MASS",
    "LEVELS",
    "MAX_CENTRE_RADIUS",
    "Goal",
    "Pose",
    "RRCCampaign",
    "Score",
    "TrialPlan",
    "check_goal_pose",
    "cost",
    "evaluate",
    "make_rng",
    "plan_trial",
    "sample_goal",
    "sample_initial_pose",
]
