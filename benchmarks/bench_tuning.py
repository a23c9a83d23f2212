"""Wall and core time of the paper's GA run, against the bare Pinocchio calls, in one run.

Runs ``multifinger.tuning.tune("paper-test2")`` (population 30, 80 generations:
2400 closed-loop simulations of Test 2) with ``--workers`` processes and
reports its wall time, evaluations per second and the core time per
simulated step, beside the cost of the bare ``rnea`` + ``aba`` call pair on
the same hand, timed from Python in the same run.

Core time is counted two ways, both honest about cores:

* ``wall x cores``: the GA's wall time times the cores it occupies
  (``max(workers, 1)``), over all simulated steps. On an idle machine this is
  the number that matters; on a shared one other processes inflate it.
* ``cpu``: the CPU time this process and its worker processes actually used
  over the GA (``getrusage``, self + children), over all simulated steps.
  Robust to other load on the machine.

Issue 11's goals: GA wall <= 12 s on 2 cores and a core time per simulated
step <= 1.3x the bare pair.

Run:
    python benchmarks/bench_tuning.py [--workers 2] [--generations 80] [--population 30]
"""

from __future__ import annotations

import argparse
import json
import resource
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


def _cpu_s() -> float:
    """CPU time [s] of this process and its reaped children (user + system)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--generations", type=int, default=80)
    parser.add_argument("--population", type=int, default=30)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    pair = bare_pair_us()
    with tempfile.TemporaryDirectory() as tmp:
        cpu0 = _cpu_s()
        t0 = time.perf_counter()
        result = tune(
            "paper-test2",
            generations=args.generations,
            population=args.population,
            workers=args.workers,
            checkpoint=Path(tmp) / "checkpoint",
        )
        total = time.perf_counter() - t0
        cpu = _cpu_s() - cpu0  # the pool is shut down (and its workers reaped) by now
    pair = min(pair, bare_pair_us())  # best of before and after: the machine's fair price
    steps = result.sim_steps_total
    cores = max(args.workers, 1)
    effective = result.wall_s / steps * 1e6
    core_wall = effective * cores
    core_cpu = cpu / steps * 1e6
    row = {
        "generations": result.generations,
        "population": result.population,
        "workers": args.workers,
        "evaluations": result.evaluations,
        "sim_steps_total": result.sim_steps_total,
        "ga_wall_s": result.wall_s,
        "total_wall_s": total,
        "evaluations_per_s": result.evaluations / result.wall_s,
        "wall_us_per_step": effective,
        "core_us_per_step_wall_x_cores": core_wall,
        "core_us_per_step_cpu": core_cpu,
        "cpu_s": cpu,
        "bare_rnea_aba_pair_us": pair,
        "ratio_wall_x_cores_to_pair": core_wall / pair,
        "ratio_cpu_to_pair": core_cpu / pair,
        "best_fitness": result.best_fitness,
    }
    print(
        f"GA {result.generations} x {result.population} on paper-test2, {args.workers} workers: "
        f"{result.wall_s:.1f} s ({total:.1f} s with setup and reference runs), "
        f"{row['evaluations_per_s']:.0f} evaluations/s"
    )
    print(
        f"core time per simulated step: {core_wall:.2f} us (wall x {cores} cores), "
        f"{core_cpu:.2f} us (cpu {cpu:.1f} s) vs the bare rnea+aba pair {pair:.2f} us: "
        f"{core_wall / pair:.2f}x / {core_cpu / pair:.2f}x  (goals: wall <= 12 s, ratio <= 1.3)"
    )
    if args.json:
        args.json.write_text(json.dumps(row, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
