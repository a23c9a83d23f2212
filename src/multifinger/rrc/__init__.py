"""The Real Robot Challenge move-cube benchmark: the task's definitions (see :mod:`.task`)."""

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
    "Score",
    "check_goal_pose",
    "cost",
    "evaluate",
    "make_rng",
    "sample_goal",
    "sample_initial_pose",
]
