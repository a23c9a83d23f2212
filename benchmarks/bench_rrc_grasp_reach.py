"""Where the move-cube grasp stage finds a grasp: the per-robot grasp radii of ``multifinger rrc``.

For each radius and each of 12 directions about the arena's centre, a cube
resting there (yaw ``--yaw``) is planned a lift of 5 cm straight up
(:func:`multifinger.rrc.plan.plan_trial`, level 3: the grasp synthesis with
the platform's limits, collision-free, and whose tips follow the lift). A
direction counts when a grasp follows the whole lift. The counts set
``multifinger.rrc.execute.GRASP_RADIUS`` (where the grasp stage starts) and
``FLOOR_GOAL_RADIUS`` (level-3 goals beyond a grasp) of each robot.

Run:
    python benchmarks/bench_rrc_grasp_reach.py --robot pro --radii 0.03,0.06,0.09,0.12 [--yaw 45]
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from multifinger.rrc.plan import plan_trial
from multifinger.rrc.robot import HANDS
from multifinger.rrc.task import MIN_HEIGHT, Goal, Pose

#: Directions per radius.
DIRECTIONS = 12
#: Height of the lift [m].
LIFT = 0.05


def reach(robot: str, radius: float, yaw: float) -> list[bool]:
    """Whether a grasp lifts the cube at ``radius`` [m], yaw ``yaw`` [rad], in each direction."""
    quat = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    out = []
    for i in range(DIRECTIONS):
        a = 2 * math.pi * i / DIRECTIONS
        x, y = radius * math.cos(a), radius * math.sin(a)
        initial = Pose((x, y, MIN_HEIGHT), quat)
        goal = Goal(3, Pose((x, y, MIN_HEIGHT + LIFT), (0.0, 0.0, 0.0, 1.0)))
        plan = plan_trial(3, initial, goal, 15.0, robot=robot)
        out.append(plan.scenario is not None and plan.path_fraction == 1.0)
    return out


def main(argv: list[str] | None = None) -> int:
    """Print one line per radius; return the exit code."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", choices=sorted(HANDS), default="pro")
    p.add_argument("--radii", default="0.03,0.06,0.09,0.12", help="radii [m], comma-separated")
    p.add_argument("--yaw", type=float, default=0.0, help="the cube's yaw [deg]")
    a = p.parse_args(argv)
    for radius in (float(r) for r in a.radii.split(",")):
        t0 = time.perf_counter()
        ok = reach(a.robot, radius, math.radians(a.yaw))
        marks = "".join("x" if o else "." for o in ok)
        print(
            f"{a.robot} yaw {a.yaw:g} deg, radius {radius * 1e3:.1f} mm: {sum(ok)} of "
            f"{DIRECTIONS} directions {marks} ({time.perf_counter() - t0:.0f} s)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
