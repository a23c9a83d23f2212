"""The ``multifinger rrc`` subcommand: the RRC 2020 move-cube benchmark (``docs/manipulation.md``).

Usage::

    multifinger rrc --level {1,2,3,4} --trials N [--robot {pro,edu}] [--seed S]
        [--episode SECONDS] [--workers W | --scheduler tcp://HOST:PORT]
        [--checkpoint DIR [--resume]] [--chunk-size C] [--quiet] --out DIR

Writes ``DIR/rrc-levelL.json`` (config, summary with the Wilson interval of
the success rate and the median cost, one entry per trial), ``DIR/rrc-levelL.png``
and ``DIR/rrc-levelL-execution.json`` (runner and timings). Every input and
output path is checked before the first trial runs; errors are one line
(exit code 2; an interruption: 130).
"""

from __future__ import annotations

import argparse
import logging
from typing import Any

from multifinger.cli_types import count
from multifinger.exceptions import SpecError
from multifinger.io_utils import check_output_file, locks_folders
from multifinger.resource_limits import MAX_TRIALS
from multifinger.robustness.cli import add_runner_options, check_runner_folders, run_interruptibly

HELP = "run the Real Robot Challenge 2020 move-cube benchmark (levels 1-4) on a TriFinger"

log = logging.getLogger(__name__)


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def add_parser(subparsers: Any) -> None:
    """Add the ``rrc`` parser to ``subparsers`` (``handler``: :func:`run_cli`)."""
    from multifinger.rrc.plan import DEFAULT_EPISODE, LEVEL4_DEFAULT_EPISODE, MAX_EPISODE
    from multifinger.rrc.robot import DEFAULT_ROBOT

    p = subparsers.add_parser("rrc", help=HELP, description=HELP)
    p.add_argument("--level", type=int, required=True, metavar="{1,2,3,4}", help="difficulty level")
    p.add_argument(
        "--trials",
        type=count(1, MAX_TRIALS, "each trial is a simulation"),
        required=True,
        metavar="N",
        help="number of trials",
    )
    p.add_argument(
        "--robot",
        default=DEFAULT_ROBOT,
        metavar="{pro,edu}",
        help=(
            f"the robot (default {DEFAULT_ROBOT}): pro, the TriFingerPro, the task's own robot; "
            "edu, three FingerEdu fingers with the Pro's joint limits (the earlier runs)"
        ),
    )
    p.add_argument("--seed", type=count(0), default=0, metavar="S", help="campaign seed (0)")
    p.add_argument(
        "--episode",
        type=_number,
        default=None,
        metavar="SECONDS",
        help=(
            f"simulated time per trial [s] (default {DEFAULT_EPISODE:g}, at level 4 "
            f"{LEVEL4_DEFAULT_EPISODE:g}; at most {MAX_EPISODE:g})"
        ),
    )
    add_runner_options(p, "trials", " (default: about 8 tasks per worker)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.set_defaults(handler=run_cli)


@locks_folders("--out", "--checkpoint")
def run_cli(args: argparse.Namespace) -> int:
    """Run ``multifinger rrc``; return the exit code (errors raise MultifingerError)."""
    from multifinger.rrc.benchmark import RRCCampaign, output_names, summarize, write_outputs
    from multifinger.rrc.task import check_level

    try:
        level = check_level(args.level)
    except SpecError as e:
        raise SpecError("--level", e.value, e.valid) from None
    campaign = RRCCampaign(level, args.trials, args.seed, args.episode, args.robot)
    out = check_runner_folders(args)
    for name in output_names(level):
        check_output_file(out / name, "--out", create_dirs=True)
    result = run_interruptibly(
        campaign,
        args,
        "trials",
        on_chunk=lambda done, total: log.info("rrc level %d: %d/%d trials", level, done, total),
    )
    paths = write_outputs(campaign, result, out)
    s = summarize(result.entries)
    lo, hi = s["success_ci95"]
    failures = ", ".join(f"{n} {k}" for k, n in s["failures"].items()) or "none"
    print(
        f"rrc level {level} ({campaign.robot}): {s['successes']}/{s['trials']} trials succeeded "
        f"({s['success_rate']:.1%}, 95 % CI {lo:.1%} - {hi:.1%}), median cost "
        f"{s['median_cost']:.4g}; failures: {failures}; {result.wall_s:.1f} s; wrote {paths[0]} "
        f"(+ {len(paths) - 1} files)"
    )
    return 0


__all__ = ["add_parser", "run_cli"]
