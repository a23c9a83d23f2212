"""Joint references for joint-space controllers, and their fingertip images.

* :class:`Sine` — ``offset + A sin(ω t + phase)`` (the paper's 0.2 sin(πt));
* :class:`Step` — a jump at a given time (the paper's 20° step);
* :class:`PointToPoint` — a minimum-jerk move between two configurations;
* :class:`JointWaypoints` — minimum-jerk moves through a list of configurations;
* :func:`joint_goal_for_tips`, :func:`tip_step`, :func:`tip_point_to_point` —
  the same from fingertip targets (closed-form IK);
* :func:`solve_fingertips` — numerical IK of all fingertips (any hand);
* :func:`fingertip_reference` — fingertip positions and velocities along a
  joint trajectory.
"""

from multifinger.trajectory.joint_trajectory import JointTrajectory
from multifinger.trajectory.numeric_ik import solve_fingertips
from multifinger.trajectory.point_to_point import JointWaypoints, PointToPoint
from multifinger.trajectory.sine import Sine
from multifinger.trajectory.step import Step
from multifinger.trajectory.task_space import (
    fingertip_reference,
    joint_goal_for_tips,
    tip_point_to_point,
    tip_step,
)

__all__ = [
    "JointTrajectory",
    "JointWaypoints",
    "PointToPoint",
    "Sine",
    "Step",
    "fingertip_reference",
    "joint_goal_for_tips",
    "solve_fingertips",
    "tip_point_to_point",
    "tip_step",
]
