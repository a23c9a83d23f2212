"""The ``multifinger tune`` subcommand (wired into :mod:`multifinger.cli` by :func:`add_parser`).

Usage::

    multifinger tune --scenario paper-test2 [--generations 80] [--population 30]
        [--seed S] [--workers N] [--scheduler ADDRESS] [--checkpoint DIR]
        [--resume] [--duration S] [--gains kf1,kf2,kp,kv] [--bound NAME=LOW:HIGH]
        [--fitness eq75|contact-safety|grasp] [--weight NAME=VALUE]
        [--robustness-set faults|object|sensors] --out DIR

Gains are the impedance gains' short names or dotted scenario fields
(``grasp.kp``); what is not given comes from the scenario's ``[tuning]``
section, else the defaults (the four impedance gains, eq. 75, no faults).
Writes ``DIR/tuning.json`` and ``DIR/convergence.png``; the checkpoint goes
to ``--checkpoint`` (default ``DIR/checkpoint``). Errors are
:class:`~multifinger.exceptions.MultifingerError` subclasses, which the main
command line prints as one line (exit code 2; an interruption: 130).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from multifinger.cli_types import count, positive_float
from multifinger.exceptions import SpecError
from multifinger.io_utils import check_output_dir, check_output_file, locks_folders
from multifinger.lifecycle import sigterm_as_interrupt
from multifinger.resource_limits import MAX_POPULATION
from multifinger.tuning.faults import ROBUSTNESS_SETS
from multifinger.tuning.fitness import FITNESS_FUNCTIONS
from multifinger.tuning.ga import (
    CHECKPOINT_NAME,
    PAPER_GENERATIONS,
    PAPER_POPULATION,
    TuningInterrupted,
    tune,
)

HELP = "tune a scenario's gains with a genetic algorithm (the paper's Section 3.3)"


def add_parser(subparsers: Any) -> None:
    """Add the ``tune`` parser to ``subparsers`` (``handler`` default: :func:`run_cli`)."""
    p = subparsers.add_parser("tune", help=HELP, description=HELP)
    p.add_argument(
        "--scenario",
        default="paper-test2",
        metavar="SCENARIO",
        help="built-in scenario name or TOML file (default paper-test2)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--generations",
        type=count(1),
        default=PAPER_GENERATIONS,
        metavar="G",
        help=f"generations, the initial population being the first (default {PAPER_GENERATIONS})",
    )
    p.add_argument(
        "--population",
        type=count(2, MAX_POPULATION, "each individual is simulated every generation"),
        default=PAPER_POPULATION,
        metavar="P",
        help=f"population size, <= {MAX_POPULATION} (default {PAPER_POPULATION})",
    )
    p.add_argument("--seed", type=count(0), default=0, metavar="S", help="random seed (default 0)")
    p.add_argument(
        "--duration",
        type=positive_float,
        metavar="S",
        help="simulated time per evaluation [s] (default the scenario's)",
    )
    p.add_argument(
        "--workers",
        type=count(1),
        default=os.cpu_count() or 1,
        metavar="N",
        help="local worker processes (default: one per core; 1 evaluates in this process); "
        "with --scheduler, chunks per generation",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="evaluate on a Dask cluster, e.g. tcp://10.0.0.5:8786",
    )
    p.add_argument(
        "--checkpoint",
        metavar="DIR",
        help="checkpoint folder, written after every generation (default OUT/checkpoint)",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue from the checkpoint's last generation"
    )
    p.add_argument(
        "--gains",
        metavar="NAMES",
        help="comma-separated gains to tune: kf1,kf2,kp,kv (the impedance gains) or dotted "
        "scenario fields such as grasp.kp (default the scenario's [tuning.gains], else "
        "kf1,kf2,kp,kv)",
    )
    p.add_argument(
        "--bound",
        action="append",
        default=[],
        metavar="NAME=LOW:HIGH",
        help="bounds of a tuned gain (repeatable; default the declared ones, 0:50 for the "
        "impedance gains)",
    )
    p.add_argument(
        "--fitness",
        metavar="NAME",
        help=f"fitness function: {', '.join(FITNESS_FUNCTIONS.names())} (default the "
        "scenario's [tuning] fitness, else eq75)",
    )
    p.add_argument(
        "--weight",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a weight of the fitness (repeatable; see docs/tuning.md)",
    )
    p.add_argument(
        "--robustness-set",
        metavar="NAME",
        help=f"average the fitness over a set of faults: {', '.join(ROBUSTNESS_SETS.names())}",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=run_cli)


def parse_bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    """``["kf1=0:50", ...]`` -> ``{"kf1": (0.0, 50.0)}``.

    Raises:
        SpecError: Naming ``--bound`` for text not of the form NAME=LOW:HIGH.
    """
    out: dict[str, tuple[float, float]] = {}
    for item in items:
        name, sep, rng = item.partition("=")
        low, sep2, high = rng.partition(":")
        try:
            if not (sep and sep2 and name.strip()):
                raise ValueError
            out[name.strip()] = (float(low), float(high))
        except ValueError:
            raise SpecError("--bound", item, "must be NAME=LOW:HIGH, e.g. kf1=0:50") from None
    return out


def parse_weights(items: list[str]) -> dict[str, float] | None:
    """``["slip=2", ...]`` -> ``{"slip": 2.0}`` (None for no item).

    Raises:
        SpecError: Naming ``--weight`` for text not of the form NAME=VALUE.
    """
    if not items:
        return None
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            if not (sep and name.strip()):
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise SpecError("--weight", item, "must be NAME=VALUE, e.g. settling=2") from None
    return out


@locks_folders("--out", "--checkpoint")
def run_cli(args: argparse.Namespace) -> int:
    """Run ``multifinger tune``; return the exit code (errors raise MultifingerError)."""
    out = Path(args.out)
    checkpoint = Path(args.checkpoint) if args.checkpoint else out / "checkpoint"
    # Found now, not after the whole GA ran.
    check_output_dir(out, "--out")
    for name in ("tuning.json", "convergence.png"):
        check_output_file(out / name, "--out", create_dirs=True)
    check_output_dir(checkpoint, "--checkpoint")
    names = None
    if args.gains is not None:
        names = [n.strip() for n in args.gains.split(",") if n.strip()]
    # Everything up to the last line is in the block: an interruption before
    # the outputs are complete (also after the last generation, while they are
    # written: both files or neither) is the same one line and exit code 130;
    # the checkpoint holds every finished generation, so --resume completes it
    # (none finished: no checkpoint is left, and the line says so).
    try:
        with sigterm_as_interrupt():  # kill PID behaves like Ctrl-C
            result = tune(
                args.scenario,
                gains=names,
                bounds=parse_bounds(args.bound),
                fitness=args.fitness,
                weights=parse_weights(args.weight),
                robustness=args.robustness_set,
                generations=args.generations,
                population=args.population,
                seed=args.seed,
                duration=args.duration,
                workers=args.workers,
                scheduler=args.scheduler,
                checkpoint=checkpoint,
                resume=args.resume,
                progress=not args.quiet,
            )
            json_path, png_path = result.write(out)
            gains = ", ".join(f"{k} = {v:.6g}" for k, v in result.best_gains.items())
            ref = result.reference_fitness.get("scenario", {}).get("fitness")
            name = result.fitness.get("name", "eq75")
            ref_text = f"; scenario's gains: {ref:.6g}" if ref is not None else ""
            print(
                f"{result.scenario}: best fitness {result.best_fitness:.6g} ({name}{ref_text}) at "
                f"{gains}; {result.evaluations} evaluations, {result.sim_steps_total} steps in "
                f"{result.wall_s:.1f} s; wrote {json_path} and {png_path.name}"
            )
    except KeyboardInterrupt:
        if (checkpoint / CHECKPOINT_NAME).exists():
            raise TuningInterrupted("interrupted; resume with --resume") from None
        raise TuningInterrupted(
            "interrupted before the first generation completed; nothing was written"
        ) from None
    return 0


__all__ = ["add_parser", "parse_bounds", "parse_weights", "run_cli"]
