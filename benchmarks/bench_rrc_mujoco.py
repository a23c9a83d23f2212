"""MuJoCo's verdicts on a sample of a ``multifinger rrc`` campaign's trials (issue 19, part 5).

Reads ``rrc-levelL.json`` (written by ``multifinger rrc --level L ... --out DIR``),
runs the first ``--sample`` trials' recorded stages again with MuJoCo as the
plant (:func:`multifinger.rrc.mujoco_replay.mujoco_replay`: the same stage
documents, the same controller and driver stages, MuJoCo's cube carried from
stage to stage) and compares the task's success verdicts and the final cube
positions of both engines. Prints one line per trial and a summary; with
``--json`` writes every comparison (:func:`~multifinger.rrc.mujoco_replay.compare_trial`).
The results are deterministic (no timings in the JSON); trials run in
``--workers`` processes.

Run:
    python benchmarks/bench_rrc_mujoco.py DIR/rrc-level1.json [--sample N] [--workers W]
        [--no-carry | --replan] [--json OUT]

``--no-carry`` starts every stage from its document's cube (our simulator's
pose): each stage alone, so the engines' differences do not add up over a
trial and the verdict is the last stage's. ``--replan`` plans every stage
again on MuJoCo's cube (``execute_trial(..., engine="mujoco")``: the closed
loop over stages, on MuJoCo).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from multifinger.rrc.mujoco_replay import compare_trial, replan_trial


def _one(args: tuple[dict[str, Any], int, str, float, int, str]) -> dict[str, Any]:
    trial, level, mode, episode, seed, robot = args
    if mode == "replan":
        return replan_trial(trial, level, episode, seed, robot)
    return compare_trial(trial, level, carry=mode == "carry")


def main(argv: list[str] | None = None) -> int:
    """Run the comparison; return the exit code."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("campaign", help="a campaign's rrc-levelL.json")
    p.add_argument("--sample", type=int, default=30, help="the first N trials (default 30)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument(
        "--no-carry",
        action="store_true",
        help="start each stage's cube where the document says (our pose), not MuJoCo's",
    )
    p.add_argument(
        "--replan",
        action="store_true",
        help="plan every stage again on MuJoCo's cube (execute_trial on MuJoCo)",
    )
    p.add_argument("--json", metavar="OUT", help="write the comparisons here")
    a = p.parse_args(argv)
    with open(a.campaign) as f:
        data = json.load(f)
    level = int(data["config"]["level"])
    episode = float(data["config"]["episode_s"])
    seed = int(data["config"]["seed"])
    robot = str(data["config"].get("robot", "edu"))  # files written before --robot: the Edu
    mode = "replan" if a.replan else "stage" if a.no_carry else "carry"
    trials = data["trials"][: a.sample]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers) as pool:
        rows = list(pool.map(_one, [(t, level, mode, episode, seed, robot) for t in trials]))
    wall = time.perf_counter() - t0
    for r in rows:
        o, m = r["ours"], r["mujoco"]
        moves = " ".join(
            f"{s['kind']}:{np.linalg.norm(s['ours_displacement'][:2]) * 1e3:.1f}/"
            f"{np.linalg.norm(s['mujoco_displacement'][:2]) * 1e3:.1f}mm"
            if s["ours_displacement"] is not None
            else f"{s['kind']}:-/{np.linalg.norm(s['mujoco_displacement'][:2]) * 1e3:.1f}mm"
            for s in r["stages"]
        )
        print(
            f"trial {r['trial']:3d} ours {'ok ' if o['success'] else 'BAD'} "
            f"{o['position_error'] * 1e3:6.1f} mm  mujoco {'ok ' if m['success'] else 'BAD'} "
            f"{m['position_error'] * 1e3:6.1f} mm  apart {r['final_distance'] * 1e3:6.1f} mm"
            f"{'' if r['agree'] else '  DIFFER'}  [{moves}]"
        )
    agree = sum(r["agree"] for r in rows)
    apart = np.array([r["final_distance"] for r in rows]) * 1e3
    print(
        f"level {level}: {len(rows)} trials, verdicts agree on {agree} "
        f"({agree / len(rows):.0%}); ours {sum(r['ours']['success'] for r in rows)} succeed, "
        f"MuJoCo {sum(r['mujoco']['success'] for r in rows)}; final positions apart: median "
        f"{np.median(apart):.1f} mm, max {apart.max():.1f} mm; {wall:.0f} s"
    )
    if a.json:
        with open(a.json, "w") as f:
            json.dump(
                {"level": level, "campaign": a.campaign, "mode": mode, "trials": rows},
                f,
                indent=1,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
