"""The ``multifinger robustness`` subcommand (added to :mod:`multifinger.cli` by ``add_parser``).

Usage::

    multifinger robustness SCENARIO --trials N [--vary KEY=LOW:HIGH ...] [--grid]
        [--duration S] [--seed S] [--workers W | --scheduler tcp://HOST:PORT]
        [--checkpoint DIR [--resume]] [--compare KEY=A,B,... ...] [--chunk-size C]
        [--no-early-stop]
        --out DIR

Writes ``DIR/campaign.json``, ``DIR/campaign.csv`` and the success figures
(see ``docs/robustness.md``). Every input is checked, and every output path,
before the first trial runs; errors are one line (exit code 2; an interruption: 130).
"""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path
from typing import Any

from multifinger.cli_types import count, positive_float
from multifinger.exceptions import CampaignError, RunInterrupted
from multifinger.io_utils import check_output_dir, check_output_file, locks_folders
from multifinger.lifecycle import sigterm_as_interrupt
from multifinger.resource_limits import MAX_TRIALS

HELP = "run a robustness campaign: many varied runs of a grasp scenario, success rates"

log = logging.getLogger(__name__)


def add_parser(subparsers: Any) -> None:
    """Add the ``robustness`` parser to ``subparsers`` (``handler``: :func:`run_cli`)."""
    p = subparsers.add_parser("robustness", help=HELP, description=HELP)
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or TOML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--trials",
        type=count(1, MAX_TRIALS, "each trial is a simulation"),
        required=True,
        metavar="N",
        help="trials (uniform draws), or points per key with --grid",
    )
    p.add_argument(
        "--vary",
        action="append",
        default=[],
        metavar="KEY=LOW:HIGH",
        help="vary a scenario field (dotted path, e.g. contact.friction=0.2:0.9; repeatable)",
    )
    p.add_argument(
        "--grid", action="store_true", help="a full grid of N points per key (N^keys trials)"
    )
    p.add_argument(
        "--compare",
        action="append",
        default=[],
        metavar="KEY=A,B,...",
        help="run the same trials under each value (e.g. allocation=qp,pinv); repeatable: "
        "each combination; a section takes TOML inline tables, impedance={kf1 = 0, ...},{...}",
    )
    p.add_argument(
        "--duration", type=positive_float, metavar="S", help="simulated time per run [s]"
    )
    p.add_argument("--seed", type=count(0), default=0, metavar="S", help="campaign seed (0)")
    add_runner_options(p, "runs", " (default: about 8 tasks per worker, <= 20)")
    p.add_argument(
        "--no-reseed",
        action="store_true",
        help="keep the scenario's own seed fields (noise.seed ...) instead of one per trial",
    )
    p.add_argument(
        "--no-early-stop",
        action="store_true",
        help="run every trial for the whole duration (default: a run ends once its object is "
        "dropped; the verdict is the same, the metrics then cover the samples up to the stop)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=run_cli)


def check_runner_folders(args: argparse.Namespace) -> Path:
    """Check ``--out`` and ``--checkpoint`` (``--resume`` needs one); return the out folder."""
    out = Path(args.out)
    check_output_dir(out, "--out")
    if args.checkpoint:
        check_output_dir(args.checkpoint, "--checkpoint")
    elif args.resume:
        raise CampaignError("--resume needs --checkpoint DIR (the folder of the checkpoint)")
    return out


def run_interruptibly(
    campaign: Any, args: argparse.Namespace, what: str, on_chunk: Any = None
) -> Any:
    """:func:`~multifinger.robustness.campaign.run_campaign` with the runner options of ``args``.

    Ctrl-C or SIGTERM becomes one :class:`RunInterrupted` line saying whether
    and how the campaign can be resumed (``what``: ``"runs"``, ``"trials"``).
    """
    from multifinger.robustness.campaign import CHECKPOINT_NAME, run_campaign

    try:
        with sigterm_as_interrupt():  # kill PID behaves like Ctrl-C
            return run_campaign(
                campaign,
                workers=args.workers,
                scheduler=args.scheduler,
                chunk_size=args.chunk_size,
                checkpoint=args.checkpoint,
                resume=args.resume,
                progress=not args.quiet,
                on_chunk=on_chunk,
            )
    except KeyboardInterrupt:
        if not args.checkpoint:
            hint = " (pass --checkpoint DIR to be able to resume)"
        elif (Path(args.checkpoint) / CHECKPOINT_NAME).exists():
            hint = f"; resume with --checkpoint {args.checkpoint} --resume"
        else:
            hint = f" before the first {what} completed; nothing was written"
        raise RunInterrupted(f"interrupted{hint}") from None


def add_runner_options(p: argparse.ArgumentParser, what: str, chunk_default: str) -> None:
    """The campaign runner's options: where it runs, its chunks, its checkpoint.

    Args:
        p: The subcommand's parser.
        what: What a campaign is made of, in the help texts (``"runs"``, ``"trials"``).
        chunk_default: The ``--chunk-size`` help's note on its default.
    """
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=count(1),
        default=os.cpu_count() or 1,
        metavar="W",
        help="local worker processes (default: one per core; 1 runs in this process)",
    )
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on a Dask cluster, e.g. tcp://10.0.0.5:8786"
    )
    p.add_argument(
        "--chunk-size",
        type=count(1),
        metavar="C",
        help=f"{what} per task and per checkpoint{chunk_default}",
    )
    p.add_argument(
        "--checkpoint",
        metavar="DIR",
        help=f"checkpoint folder, rewritten after every completed chunk of {what}",
    )
    p.add_argument("--resume", action="store_true", help="continue the campaign in --checkpoint")


@locks_folders("--out", "--checkpoint")
def run_cli(args: argparse.Namespace) -> int:
    """Run ``multifinger robustness``; return the exit code (errors raise MultifingerError)."""
    from multifinger.robustness.campaign import prepare
    from multifinger.robustness.report import (
        comparison_rows,
        format_table,
        output_names,
        summarize,
        write_outputs,
    )
    from multifinger.scenarios import scenario

    out = check_runner_folders(args)
    overrides = {"duration": args.duration} if args.duration is not None else None
    base = scenario(args.scenario, overrides)
    campaign = prepare(
        base,
        args.trials,
        args.vary,
        grid=args.grid,
        seed=args.seed,
        compare=args.compare,
        reseed=not args.no_reseed,
        early_stop=not args.no_early_stop,
    )
    for name in output_names(campaign):
        check_output_file(out / name, "--out", create_dirs=True)
    _check_memory(campaign.scenario, min(args.workers, campaign.n_cases))
    result = run_interruptibly(campaign, args, "runs")
    paths = write_outputs(result, out)
    s = summarize(result.entries)
    lo, hi = s["success_ci95"]
    if campaign.compare:
        print(format_table(comparison_rows(result), campaign.compare_keys))
    print(
        f"{campaign.scenario.name}: {s['successes']}/{s['cases']} runs held the object "
        f"({s['success_rate']:.1%}, 95 % CI {lo:.1%} - {hi:.1%}; {s['dropped']} dropped, "
        f"{s['error']} refused, {s['diverged']} diverged) in {result.wall_s:.1f} s; "
        f"wrote {paths[0]} (+ {len(paths) - 1} files)"
    )
    return 0


def _check_memory(base: Any, at_once: int) -> None:
    """Refuse a campaign whose runs' logs, ``at_once`` at a time, would not fit in memory.

    Each trial is one :meth:`~multifinger.scenarios.Scenario.run` of the
    base scenario's duration (a varied field does not change its size); a
    refused trial would otherwise be counted as refused, one after the
    other, after the campaign started.

    Raises:
        MemoryLimitError: With the GB needed and available.
    """
    from multifinger.resource_limits import check_log_memory

    sim, _ = base.build()
    steps = round(base.duration / sim.dt) + 1
    every = base.log_every
    check_log_memory(
        sim.log_bytes(steps, every) * at_once,
        -(-steps // every) * at_once,
        steps,
        what=f"{at_once} runs at once" if at_once > 1 else "each run",
        advice="shorten the runs (--duration), run fewer at once (--workers), or keep every "
        "k-th step (log_every = K in the scenario)",
    )


__all__ = ["add_parser", "run_cli"]
