"""In-air finger gaiting (issue 19): turn a held cube 90 deg about the vertical, 100 trials.

The hand is benchmarks/hands/gait_four.toml (four horizontal planar fingers,
palm up; docs/manipulation.md, "In-air finger gaiting"). The cube: 50 mm,
50 g nominal, held at (0, 0.06, -0.1) m. One plan is made for the nominal
cube (:func:`multifinger.gait.plan_gait`: steps of at most 30 deg, every
allocation check with 1.2 x the nominal mass, the controller's mu 0.6) and
written to ``OUT/gait-plan.json``; every trial replays that file on a plant
whose cube mass is the nominal x U(0.8, 1.2) and whose fingertip friction mu
is U(0.6, 1.0), drawn from ``numpy.random.default_rng([seed, trial])``. The
controller keeps believing the nominal mass and mu = 0.6.

Success: the run ends with every phase done, the cube's yaw within
``--tolerance`` (0.1 rad) of 90 deg and its vertical axis tilted less than
0.1 rad, and the cube never dropped: its centre never more than 2 cm below
its start height nor 3 cm from its planned position, and the grasp never let
go. The summary gives the success rate with its 95 % Wilson interval, the
failures by reason, and the wall and CPU times.

    nice -n 5 python benchmarks/bench_gait.py --trials 100 --workers 2 --out results/bench_gait
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from multifinger.gait import load_plan, plan_from_dict, plan_gait, save_plan
from multifinger.gait.execute import YAW_TOLERANCE, run_plan
from multifinger.robustness.report import wilson_interval

ROOT = Path(__file__).resolve().parent.parent
HAND = ROOT / "benchmarks" / "hands" / "gait_four.toml"
#: The cube: centre [m], edge [m], nominal mass [kg]; the first IK's start [rad].
CENTER = (0.0, 0.06, -0.1)
EDGE = 0.05
MASS = 0.05
Q_START = [0.75, -1.82, 1.07] * 4
#: The trials' ranges: mass factor, plant mu.
MASS_RANGE = (0.8, 1.2)
MU_RANGE = (0.6, 1.0)


def draw(seed: int, trial: int) -> tuple[float, float]:
    """The trial's (mass [kg], mu): one seeded stream per trial."""
    rng = np.random.default_rng([seed, trial])
    return MASS * float(rng.uniform(*MASS_RANGE)), float(rng.uniform(*MU_RANGE))


def trial(args: tuple[dict[str, Any], int, int, float]) -> dict[str, Any]:
    """Run one trial (in a worker): the plan's data, seed, trial index, tolerance [rad]."""
    plan_data, seed, index, tolerance = args
    plan = plan_from_dict(plan_data)
    mass, mu = draw(seed, index)
    run = run_plan(plan, mass=mass, friction=mu)
    out = run.summary(plan.target_yaw)
    out["success"] = run.success(plan.target_yaw, tolerance)
    if out["failure"]:
        reason = out["failure"].split(": ", 1)[-1].split(" (")[0]
    elif run.dropped:
        reason = "dropped"
    elif abs(run.yaw - plan.target_yaw) > tolerance:
        reason = "yaw off"
    elif not out["success"]:
        reason = "tilted"
    else:
        reason = ""
    out.update(
        trial=index, mass_kg=mass, friction=mu, reason=reason, wall_s=run.wall_s, cpu_s=run.cpu_s
    )
    max_fn = float(np.abs(run.forces).max()) if run.forces.size else 0.0
    out["max_force_N"] = max_fn
    return out


def get_argument_parser() -> argparse.ArgumentParser:
    """The benchmark's options."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--target-deg", type=float, default=90.0)
    parser.add_argument("--tolerance", type=float, default=YAW_TOLERANCE, help="[rad]")
    parser.add_argument("--plan", type=Path, default=None, help="replay this plan file")
    parser.add_argument("--out", type=Path, default=Path("results/bench_gait"))
    return parser


def main(argv: list[str] | None = None) -> int:
    """Plan once, run the trials, write OUT/gait-plan.json and OUT/gait.json, print the table."""
    args = get_argument_parser().parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    if args.plan is None:
        plan = plan_gait(
            str(HAND),
            position=CENTER,
            edge=EDGE,
            mass=MASS,
            target_yaw=math.radians(args.target_deg),
            q_start=Q_START,
        )
        plan_path = save_plan(plan, args.out / "gait-plan.json")
    else:
        plan_path = args.plan
    plan = load_plan(plan_path)
    plan_wall = time.perf_counter() - wall0
    jobs = [(plan.as_dict(), args.seed, i, args.tolerance) for i in range(args.trials)]
    rows: list[dict[str, Any]] = []
    lines = (args.out / "gait-trials.jsonl").open("w")
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            for row in pool.map(trial, jobs):
                rows.append(row)
                lines.write(json.dumps(row, sort_keys=True) + "\n")
                lines.flush()
    else:
        for job in jobs:
            row = trial(job)
            rows.append(row)
            lines.write(json.dumps(row, sort_keys=True) + "\n")
            lines.flush()
    lines.close()
    wall = time.perf_counter() - wall0
    n = len(rows)
    ok = sum(r["success"] for r in rows)
    low, high = wilson_interval(ok, n)
    reasons = Counter(r["reason"] for r in rows if r["reason"])
    errors = np.array([abs(r["yaw_error_rad"]) for r in rows])
    summary = {
        "hand": str(HAND.relative_to(ROOT)),
        "plan": str(plan_path),
        "phases": len(plan.phases),
        "turns": [round(math.degrees(t["step"]), 3) for t in plan.planner.get("turns", [])],
        "plan_duration_s": plan.duration,
        "trials": n,
        "seed": args.seed,
        "successes": ok,
        "success_rate": ok / n,
        "success_ci95": [low, high],
        "failures": dict(reasons),
        "yaw_error_rad_median": float(np.median(errors)),
        "yaw_error_rad_max": float(errors.max()),
        "drop_mm_max": 1e3 * max(r["drop_m"] for r in rows),
        "max_distance_mm_max": 1e3 * max(r["max_distance_m"] for r in rows),
        "tilt_rad_max": max(r["tilt_rad"] for r in rows),
        "aborted_ramps_total": sum(r["aborted"] for r in rows),
        "refused_steps_total": sum(r["refused_steps"] for r in rows),
        "trial_wall_s_median": float(np.median([r["wall_s"] for r in rows])),
        "cpu_s_total": float(sum(r["cpu_s"] for r in rows)) + (time.process_time() - cpu0),
        "wall_s_total": wall,
        "plan_wall_s": plan_wall,
        "workers": args.workers,
        "load_average": os.getloadavg(),
    }
    (args.out / "gait.json").write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    print(
        f"| {n} | {ok} | {100 * ok / n:.0f} % ({100 * low:.1f}-{100 * high:.1f} %) | "
        f"{summary['yaw_error_rad_median']:.4f} / {summary['yaw_error_rad_max']:.4f} rad | "
        f"{summary['drop_mm_max']:.1f} mm | "
        f"{', '.join(f'{c} {k}' for k, c in reasons.most_common()) or 'none'} | "
        f"{wall:.0f} s wall, {summary['cpu_s_total']:.0f} s CPU |"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
