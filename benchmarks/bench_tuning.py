"""Wall time of the paper's GA run, against the bare Pinocchio calls, measured in one run.

Runs ``multifinger.tuning.tune("paper-test2")`` (population 30, 80 generations:
2400 closed-loop simulations of Test 2) with ``--workers`` processes and
reports its wall time, evaluations per second and the effective cost per
simulated step (wall time / all simulated steps), beside the cost of the bare
``rnea`` + ``aba`` call pair on the same hand, timed from Python in the same
run. The issue's goal: wall <= 20 s on 2 cores, i.e. an effective step no
dearer than that bare pair.

Run:
    python benchmarks/bench_tuning.py [--workers 2] [--generations 80] [--population 30]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from multifinger import HandModel, preset
from multifinger.tuning import tune


def bare_pair_us(repeats: int = 5, calls: int = 20000) -> float:
    """Best-of µs of one rnea + one aba call on the paper hand, from Python."""
    hand = HandModel.from_spec(preset("paper"))
    m, d = hand.model, hand.data
    q, v, a = np.full(6, 0.3), np.full(6, 0.1), np.zeros(6)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            pin.rnea(m, d, q, v, a)
            pin.aba(m, d, q, v, a)
        best = min(best, (time.perf_counter() - t0) / calls * 1e6)
    return best


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--generations", type=int, default=80)
    parser.add_argument("--population", type=int, default=30)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    pair = bare_pair_us()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = tune(
            "paper-test2",
            generations=args.generations,
            population=args.population,
            workers=args.workers,
            checkpoint=Path(tmp) / "checkpoint",
        )
        total = time.perf_counter() - t0
    effective = result.wall_s / result.sim_steps_total * 1e6
    row = {
        "generations": result.generations,
        "population": result.population,
        "workers": args.workers,
        "evaluations": result.evaluations,
        "sim_steps_total": result.sim_steps_total,
        "ga_wall_s": result.wall_s,
        "total_wall_s": total,
        "evaluations_per_s": result.evaluations / result.wall_s,
        "effective_us_per_step": effective,
        "bare_rnea_aba_pair_us": pair,
        "ratio_to_bare_pair": effective / pair,
        "best_fitness": result.best_fitness,
    }
    print(
        f"GA {result.generations} x {result.population} on paper-test2, {args.workers} workers: "
        f"{result.wall_s:.1f} s ({total:.1f} s with setup and reference runs), "
        f"{row['evaluations_per_s']:.0f} evaluations/s"
    )
    print(
        f"effective {effective:.2f} us per simulated step vs bare rnea+aba pair {pair:.2f} us: "
        f"{effective / pair:.2f}x  (goals: wall <= 20 s, ratio <= 1)"
    )
    if args.json:
        args.json.write_text(json.dumps(row, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
