"""Tune Test 2's impedance gains with the GA from Python (a short run of Section 3.3).

Shows the tuning API: :func:`multifinger.tuning.tune` on the built-in
scenario ``paper-test2`` with the fitness of eq. (75) (defined in
``docs/tuning.md``), its result written as ``tuning.json`` and
``convergence.png``, and the best gains beside the paper's (1.8089, 1, 1, 1)
and the all-ones gains, each scored the same way.

The defaults (3 generations x 8 individuals x 1 s, every gain in [0, 1]) take
a few seconds. The paper's box [0, 50] mostly diverges at dt = 1 ms, so a run
this small finds little there: pass ``--box 50`` with more generations. The
paper's full run (80 generations x 30, [0, 50]) is the command line
``multifinger tune --scenario paper-test2 --out DIR``.

Run:
    python examples/tune_paper_gains.py [--out DIR] [--generations G]
        [--population P] [--duration S] [--box HIGH] [--workers N] [--seed S]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from multifinger.control import IMPEDANCE_GAIN_NAMES
from multifinger.tuning import tune


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/tune_paper_gains"))
    parser.add_argument("--generations", type=int, default=3)
    parser.add_argument("--population", type=int, default=8)
    parser.add_argument("--duration", type=float, default=1.0, help="simulated time [s]")
    parser.add_argument("--box", type=float, default=1.0, help="upper bound of every gain")
    parser.add_argument("--workers", type=int, default=1, help="local processes")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    result = tune(
        "paper-test2",
        bounds={name: (0.0, args.box) for name in IMPEDANCE_GAIN_NAMES},
        generations=args.generations,
        population=args.population,
        duration=args.duration,
        workers=args.workers,
        seed=args.seed,
        checkpoint=None,  # a folder here makes the run resumable (resume=True)
    )
    json_path, png_path = result.write(args.out)

    print(
        f"{result.scenario}, {result.duration:g} s per run: {result.generations} generations x "
        f"{result.population}, {result.evaluations} evaluations in {result.wall_s:.1f} s"
    )
    rows = [("GA best", result.best_gains, result.best_fitness)]
    for name, ref in result.reference_fitness.items():
        if name != "scenario":  # Test 2's own gains are the paper's
            rows.append((name, ref["gains"], ref["fitness"]))
    print(f"{'gains':<10}" + "".join(f"{n:>10}" for n in IMPEDANCE_GAIN_NAMES) + f"{'fitness':>11}")
    for label, gains, fitness in rows:
        values = "".join(f"{gains[n]:>10.4g}" for n in IMPEDANCE_GAIN_NAMES)
        print(f"{label:<10}{values}{fitness:>11.4f}")
    print(f"wrote {json_path} and {png_path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
