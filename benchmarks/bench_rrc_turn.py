"""Success rate of the level-4 turn primitives on random cubes (issue 19): tips and floor yaws.

Draws ``--samples`` cubes resting on a random face at a random heading,
their centres uniform within :data:`~multifinger.rrc.execute.GRASP_RADIUS`
of the arena's centre (where the pushes leave a level-4 cube), from
``numpy.random.default_rng(--seed)``. For each it plans and simulates

* a **tip** bringing a random side face up
  (:func:`multifinger.rrc.turn.plan_tip`): a success ends with that face
  within 5 deg of the vertical, on a face (tilt <= 5 deg) and at rest;
* a **floor yaw** by a random angle in [30, 150] deg either way
  (:func:`~multifinger.rrc.turn.plan_regrasp`, as far as the grasp turns):
  a success ends turned by the planned yaw within 3 deg about the vertical,
  with the same face up and at rest.

Prints one line per sample and a summary: how often a stage could be planned
(a tip needs a grasp with a finger on none of the faces that land on the
floor and a 90 deg range), and how often a planned stage succeeded.

Run:
    python benchmarks/bench_rrc_turn.py [--samples N] [--seed S] [--workers W]
"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from multifinger.rrc.task import BASE_ORIENTATIONS, CUBE_EDGE, Pose


def _cube(rng: np.random.Generator) -> Pose:
    from multifinger.rrc.execute import GRASP_RADIUS

    r, phi = GRASP_RADIUS * math.sqrt(rng.random()), rng.uniform(0.0, 2.0 * math.pi)
    face = Rotation.from_quat(BASE_ORIENTATIONS[int(rng.integers(6))])
    yaw = Rotation.from_euler("z", rng.uniform(0.0, 2.0 * math.pi))
    return Pose(
        (r * math.cos(phi), r * math.sin(phi), CUBE_EDGE / 2), tuple((yaw * face).as_quat())
    )


def _one(args: tuple[int, int]) -> dict[str, Any]:
    from multifinger.rrc import turn
    from multifinger.rrc.execute import MAX_TILT, REST_SPEED, run_stage, tilt
    from multifinger.rrc.plan import final_pose

    seed, i = args
    rng = np.random.default_rng([seed, i])
    pose = _cube(rng)
    sides = [k for k in range(6) if abs(pose.rotation.apply(turn.BODY_AXES[k])[2]) < 0.5]
    face = sides[int(rng.integers(4))]
    tip = turn.tip_rotation(pose, face)
    goal = Pose((0.0, 0.0, 0.07), tuple((tip * pose.rotation).as_quat()))
    out: dict[str, Any] = {"sample": i}
    rg = turn.plan_tip(pose, goal, hand="trifinger", seed=0, time_scale=1.0)
    out["tip_planned"] = rg is not None
    if rg is not None:
        _, res = run_stage(rg.document)
        end = final_pose(res)
        up = float(end.rotation.apply(turn.BODY_AXES[face])[2])
        out["tip_face_error_deg"] = math.degrees(math.acos(min(1.0, up)))
        out["tip_ok"] = bool(
            out["tip_face_error_deg"] <= 5.0
            and tilt(end) <= MAX_TILT
            and float(np.linalg.norm(res.objects.velocity[-1])) <= REST_SPEED
        )
    angle = math.radians(rng.uniform(30.0, 150.0))
    sign = 1.0 if rng.random() < 0.5 else -1.0
    rg = turn.plan_regrasp(pose, "yaw", np.array([0.0, 0.0, sign]), angle, hand="trifinger")
    out["yaw_planned"] = rg is not None
    if rg is not None:
        _, res = run_stage(rg.document)
        end = final_pose(res)
        turned = end.rotation * pose.rotation.inv()
        err = math.degrees(float((rg.rotation.inv() * turned).magnitude()))
        out["yaw_deg"] = math.degrees(sign * rg.angle)
        out["yaw_error_deg"] = err
        out["yaw_ok"] = bool(
            err <= 3.0
            and turn.up_axis(end) == turn.up_axis(pose)
            and float(np.linalg.norm(res.objects.velocity[-1])) <= REST_SPEED
        )
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the samples and print the rates."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--samples", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1)
    a = p.parse_args(argv)
    jobs = [(a.seed, i) for i in range(a.samples)]
    if a.workers > 1:
        with ProcessPoolExecutor(a.workers) as pool:
            rows = list(pool.map(_one, jobs))
    else:
        rows = [_one(j) for j in jobs]
    for r in rows:
        print(r)
    n = len(rows)
    for kind in ("tip", "yaw"):
        planned = [r for r in rows if r[f"{kind}_planned"]]
        ok = sum(1 for r in planned if r[f"{kind}_ok"])
        print(f"{kind}: planned {len(planned)}/{n}, succeeded {ok}/{len(planned)} of those")
    yaws = [abs(r["yaw_deg"]) for r in rows if r["yaw_planned"]]
    if yaws:
        print(f"yaw per stage: median {np.median(yaws):.0f} deg, ", end="")
        print(f"range {min(yaws):.0f}-{max(yaws):.0f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
