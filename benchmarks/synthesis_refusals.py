"""Why a hand's grasp synthesis refuses: the requirement per object, synthesis only (no run).

The objects are bench_synthesis.py's (same stream, seed 0), each synthesized
as there (mu 0.6, normal forces 0.5-5 N, its lift as a displacement);
prints one line per object (the requirement that refused it, or ``ok``) and
the counts. ``--untrimmed`` keeps a URDF's collision boxes as written (the
geometry before ``trim_boxes_to_visuals``), to measure what the trim changed:

    python benchmarks/synthesis_refusals.py --hand allegro --objects 60
    python benchmarks/synthesis_refusals.py --hand allegro --objects 60 --untrimmed
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _bench():
    spec = importlib.util.spec_from_file_location("bench_synthesis", HERE / "bench_synthesis.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_synthesis"] = module
    spec.loader.exec_module(module)
    return module


def main(argv: list[str] | None = None) -> int:
    bench = _bench()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hand", default="allegro", choices=list(bench.HANDS))
    parser.add_argument("--objects", type=int, default=60)
    parser.add_argument("--untrimmed", action="store_true", help="URDF boxes as written")
    parser.add_argument("--load-margin", type=float, default=0.0)
    parser.add_argument("--retries", type=int, default=0)
    args = parser.parse_args(argv)
    from multifinger.exceptions import GraspNotFoundError
    from multifinger.model import resolve_hand
    from multifinger.synthesis import collision, synthesize

    if args.untrimmed:
        collision.trim_boxes_to_visuals = lambda geometry, visual: []
    case = bench.HANDS[args.hand]
    hand = resolve_hand(case.hand, orientation=case.orientation)
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    counts, times = Counter(), []
    for i, obj in enumerate(bench.draw_objects(args.hand, args.objects, 0, hand)):
        t0 = time.perf_counter()
        try:
            grasp = synthesize(
                hand, bench.body_of(obj), position=obj["position"], quaternion=obj["quaternion"],
                friction=bench.MU_BELIEF, min_normal_force=bench.F_MIN,
                max_normal_force=bench.F_MAX, ground=case.ground,
                displacements=[obj["lift"] * up], load_margin=args.load_margin,
                retries=args.retries,
            )  # fmt: skip
            verdict = {"result": "ok", "fingers": list(grasp.tip_frames)}
        except GraspNotFoundError as e:
            verdict = {"result": e.requirement, "detail": e.detail[:120]}
        times.append(time.perf_counter() - t0)
        counts[verdict["result"]] += 1
        print(json.dumps({"index": i, "shape": obj["shape"], **verdict}), flush=True)
    print(json.dumps({"counts": dict(counts), "p50_s": round(float(np.median(times)), 3)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
