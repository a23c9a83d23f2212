"""The multifinger command line: hand models, simulations, the paper's experiments.

Subcommands are dispatched from :data:`COMMANDS`; :func:`main` returns the exit
code (0 success, 2 bad input, 130 interrupted) so it can be tested without a
subprocess. Any :class:`~multifinger.exceptions.MultifingerError` becomes one
line on stderr.

This module imports only the standard library and light modules of ours at
its top: :func:`main` takes Ctrl-C and SIGTERM first, then imports the rest
(Pinocchio, pymoo, numba take a second or more), so an interruption at any
moment is one line and exit code 130.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from multifinger.cli_types import count, positive_float
from multifinger.exceptions import (
    INTERRUPT_EXIT_CODE,
    MultifingerError,
    RunInterrupted,
    SpecError,
)
from multifinger.io_utils import locks_folders, output_file
from multifinger.lifecycle import (
    check_interrupted,
    exit_at_once,
    interrupted,
    sigterm_as_interrupt,
)

if TYPE_CHECKING:
    from multifinger.model import HandModel
    from multifinger.spec import HandSpec

log = logging.getLogger(__name__)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def resolve_spec(name_or_path: str) -> HandSpec:
    """Return a preset by name, or the spec in a TOML file (``urdf`` needs a spec).

    A hand *model* of any known name (a named URDF hand too) comes from
    :func:`multifinger.model.resolve_hand`.

    Raises:
        SpecError: If ``name_or_path`` is neither a preset nor an existing path
            or ``.toml`` file name.
        SpecFileError: If the file cannot be read or parsed.
    """
    from multifinger.spec import PRESETS, load_spec, preset

    if name_or_path in PRESETS:
        return preset(name_or_path)
    p = Path(name_or_path)
    if p.suffix.lower() == ".toml" or p.exists():
        return load_spec(p)
    raise SpecError(
        "SPEC",
        name_or_path,
        f"must be a preset ({', '.join(PRESETS)}) or a TOML specification file",
    )


def _cmd_urdf(args: argparse.Namespace) -> int:
    from multifinger.io_utils import atomic_write_text, check_output_file
    from multifinger.urdf import urdf_string

    to_file = args.output is not None and args.output != "-"
    if to_file:
        check_output_file(args.output, "--output")
    if args.spec == "trifinger":
        from multifinger.model.trifinger import trifinger_urdf_string

        text = trifinger_urdf_string()
    elif args.spec == "trifingerpro":
        from multifinger.model.trifinger import trifingerpro_urdf_string

        text = trifingerpro_urdf_string()
    else:
        text = urdf_string(resolve_spec(args.spec))
    if to_file:
        atomic_write_text(args.output, text, "--output")
        log.info("wrote %s", args.output)
    else:
        sys.stdout.write(text)
    return 0


def _cmd_info(args: argparse.Namespace) -> int:
    from multifinger.model import resolve_hand

    print(model_summary(resolve_hand(args.spec, field="SPEC")))
    return 0


def model_summary(hand: HandModel) -> str:
    """A human-readable summary of a hand model at q = 0."""
    import numpy as np

    q = hand.neutral()
    lines = [
        f"hand: {hand.model.name}   fingers: {hand.n_fingers}   joints: {hand.nq}",
        f"gravity in hand frame [m/s^2]: {np.array2string(hand.gravity_vector, precision=4)}",
        "joints: " + ", ".join(hand.joint_names),
        "fingertips at q = 0 [mm]:",
    ]
    for name, p in zip(hand.tip_frames, hand.fingertip_positions(q)):
        lines.append(f"  {name}: ({p[0] * 1e3:8.2f}, {p[1] * 1e3:8.2f}, {p[2] * 1e3:8.2f})")
    m = hand.mass_matrix(q)
    lines.append("diag M(0) [g mm^2]: " + " ".join(f"{x * 1e9:.1f}" for x in np.diag(m)))
    lines.append("G(0) [N mm]: " + " ".join(f"{x * 1e3:.4f}" for x in hand.gravity_torques(q)))
    return "\n".join(lines)


@locks_folders("--out")
def _cmd_paper(args: argparse.Namespace) -> int:
    from multifinger.io_utils import check_output_dir, staged_dir
    from multifinger.paper import reproduce, results_table

    check_output_dir(args.out, "--out")
    with staged_dir(args.out, "--out") as staging:  # all the files, or none
        results = reproduce(
            staging, duration_scale=args.duration_scale, figures=not args.no_figures
        )
    print(results_table(results))
    print(
        f"simulated {results['simulated_s']:.1f} s in {results['wall_s']:.2f} s; "
        f"wrote {Path(args.out) / 'results.json'}"
    )
    if args.view:
        try:
            from multifinger.viz.live import stream_scenario
        except ModuleNotFoundError as e:
            print(
                f"multifinger paper: error: --view needs meshcat ({e}): "
                "pip install meshcat (a dependency of multifinger)",
                file=sys.stderr,
            )
            return 2
        stats = stream_scenario(
            "paper-test2",
            speed=1.0,
            open_browser=True,
            on_ready=lambda url: print(f"live view of Test 2: {url}", flush=True),
        )
        print(f"streamed Test 2: {stats.frames} frames, {stats.sim_time:.2f} s simulated")
    return 0


@locks_folders("--out")
def _cmd_simulate(args: argparse.Namespace) -> int:
    import json

    from multifinger.io_utils import OutputGroup, check_output_dir, check_output_file
    from multifinger.scenarios import scenario

    out = check_output_dir(args.out, "--out")
    overrides: dict[str, object] = {}
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.allow_out_of_limits:
        overrides["allow_out_of_limits"] = True
    if args.log_every is not None:
        overrides["log_every"] = args.log_every
    sc = scenario(args.scenario, overrides)
    names = [output_file(out, f"{sc.name}.{ext}") for ext in ("npz", "csv")]
    names.append(out / "summary.json")
    figures = [out / "object_error.png", out / "contact_forces.png"] if sc.object else []
    for name in names + figures:
        check_output_file(name, "--out", create_dirs=True)
    result = sc.run()
    npz = names[0]
    summary = sc.summary(result)
    with OutputGroup(
        "--out", create_dirs=True
    ) as group:  # the three files appear together, or none
        result.save_npz(group.path(names[0]))
        result.save_csv(group.path(names[1]))
        group.write_text(names[2], json.dumps(summary, indent=2) + "\n")
        if figures:
            from multifinger.reports import (
                contact_force_figure,
                object_error_figure,
                scenario_windows,
            )

            windows = scenario_windows(sc)  # the pushes and lifts, shaded
            object_error_figure(result, sc.object_target(), group.path(figures[0]), windows)
            friction = float(getattr(sc.contact, "friction", 0.0))
            contact_force_figure(result, friction, group.path(figures[1]), windows)
    held = ""
    if "object" in summary:
        o = summary["object"]
        if o["dropped"] is None:  # no [grasp]: nothing tried to hold it
            held = f", object not grasped (moved {o['displacement_mm']:.3g} mm)"
        else:
            verdict = o["verdict"].upper() if o["dropped"] else "held"
            held = f", object {verdict} (max error {o['max_position_error_mm']:.3g} mm)"
    print(
        f"{sc.name}: {result.n_samples} samples, max |e| = "
        f"{summary['max_abs_joint_error_rad']:.3g} rad{held}; wrote {npz} (+ .csv, summary.json)"
    )
    return 0


#: Subcommand name -> (handler, one-line help).
COMMANDS: dict[str, tuple[Callable[[argparse.Namespace], int], str]] = {
    "urdf": (
        _cmd_urdf,
        "write the URDF of a preset, trifinger, trifingerpro or a TOML hand specification",
    ),
    "info": (_cmd_info, "print a summary of a hand model (masses, tips, M, G at q = 0)"),
    "simulate": (_cmd_simulate, "simulate a scenario (built-in name or TOML file)"),
    "paper": (_cmd_paper, "reproduce the paper's Tests 1-3: table, figures, results.json"),
}


def get_argument_parser() -> argparse.ArgumentParser:
    """The command-line parser (one subparser per entry of :data:`COMMANDS`)."""
    from multifinger.spec import PRESETS

    parser = _Parser(prog="multifinger", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    spec_help = f"a preset ({', '.join(PRESETS)}) or a TOML specification file"
    hand_help = (
        f"a preset ({', '.join(PRESETS)}), a named hand (allegro, trifinger, trifingerpro) "
        "or a TOML file"
    )
    p = sub.add_parser("urdf", help=COMMANDS["urdf"][1])
    p.add_argument("spec", metavar="SPEC", help=spec_help)
    p.add_argument("-o", "--output", metavar="OUT.urdf", help="output file (default stdout)")
    p = sub.add_parser("info", help=COMMANDS["info"][1])
    p.add_argument("spec", metavar="SPEC", help=hand_help)
    p = sub.add_parser("simulate", help=COMMANDS["simulate"][1])
    p.add_argument("scenario", metavar="SCENARIO", help="built-in scenario name or TOML file")
    p.add_argument("--out", default="results/simulate", metavar="DIR", help="output folder")
    p.add_argument(
        "--duration", type=positive_float, metavar="S", help="override the simulated time [s]"
    )
    p.add_argument(
        "--log-every",
        type=count(1),
        metavar="K",
        help="keep every K-th step in the outputs (default the scenario's log_every, 1): "
        "for runs whose full log would not fit in memory",
    )
    p.add_argument(
        "--allow-out-of-limits",
        action="store_true",
        help="let q0 or the reference leave the joint limits (refused otherwise)",
    )
    p = sub.add_parser("paper", help=COMMANDS["paper"][1])
    p.add_argument(
        "--out",
        default="results/two_finger_paper",
        metavar="DIR",
        help="output folder (default results/two_finger_paper)",
    )
    p.add_argument(
        "--duration-scale",
        type=positive_float,
        default=1.0,
        metavar="X",
        help="scale every run's duration (e.g. 0.25 for a quick look)",
    )
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--view",
        action="store_true",
        help="also stream Test 2 live to a Meshcat viewer on localhost",
    )
    for module, command, extra in PLUGGED_COMMANDS:
        _add_plugged(sub, module, command, extra)
    return parser


#: Subcommands that live with their feature: (module with add_parser/run_cli, command,
#: the package to install if its import fails, or None to let the error through).
#: meshcat is a core dependency: it is missing only from a broken or partial install.
PLUGGED_COMMANDS = (
    ("multifinger.tuning.cli", "tune", None),
    ("multifinger.robustness.cli", "robustness", None),
    ("multifinger.viz.cli", "view", "meshcat"),
    ("multifinger.synthesis.cli", "grasp", None),
    ("multifinger.rrc.cli", "rrc", None),
)


def _add_plugged(
    sub: argparse._SubParsersAction, module: str, command: str, extra: str | None
) -> None:
    """Let ``module`` add its subcommand (naming the package to install if one is missing)."""
    import importlib

    try:
        importlib.import_module(module).add_parser(sub)
    except ImportError as e:  # ModuleNotFoundError, or a feature's own "needs X"
        if extra is None or (getattr(e, "name", None) or "").startswith("multifinger"):
            raise
        hint = f"pip install {extra}"
        p = sub.add_parser(command, help=f"(needs: {hint})")
        p.add_argument("arguments", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
        p.set_defaults(handler=None, missing=f"{e}; install it with {hint}")


#: Where the one-line report of an unforeseen error points to.
REPORT_URL = "https://github.com/multifinger/multifinger/issues"


def _interrupted_line(command: str, detail: str = "interrupted") -> int:
    """Print the one line of an interruption; return its exit code (130)."""
    prefix = f"multifinger {command}" if command else "multifinger"
    print(f"{prefix}: {detail}", file=sys.stderr, flush=True)
    return INTERRUPT_EXIT_CODE


def run_command(command: str, handler: Callable[[], int]) -> int:
    """Run a subcommand's handler; turn every exception into one line and an exit code.

    Ctrl-C and SIGTERM interrupt alike. Exit codes: the handler's (0 on
    success); 2 for an error of the input or environment
    (:class:`MultifingerError`, a file-system error, MemoryError); 130
    (:data:`~multifinger.exceptions.INTERRUPT_EXIT_CODE`) for an
    interruption, with or without a resume hint
    (:class:`~multifinger.exceptions.RunInterrupted`); 1 for an unforeseen
    error (a bug: the line asks to report it, ``-v`` shows the traceback).

    The handler and the line reporting its outcome run in one
    :func:`~multifinger.lifecycle.sigterm_as_interrupt` block: a second
    signal while the first one is being handled is ignored, and an
    interruption arriving while a line is printed is still one line (130),
    never a ``KeyboardInterrupt`` escaping to the interpreter.
    """
    try:
        with sigterm_as_interrupt():
            check_interrupted()  # arrived before (while importing), maybe swallowed there
            return _outcome(command, handler)
    except KeyboardInterrupt:  # arrived while the outcome was being reported
        return _interrupted_line(command)


def _outcome(command: str, handler: Callable[[], int]) -> int:
    """Run ``handler``; print the line of its exception, if any; return the exit code."""
    prefix = f"multifinger {command}: error:"
    try:
        return handler()
    except RunInterrupted as e:
        return _interrupted_line(command, " ".join(str(e).split()))
    except MultifingerError as e:
        message = " ".join(str(e).split())
        print(f"{prefix} {message}", file=sys.stderr)
        return 2
    except OSError as e:  # e.g. an input file that vanished while being read
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"{prefix} {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{prefix} out of memory: try a smaller hand, run or population", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return _interrupted_line(command)
    except Exception as e:
        if interrupted():  # the consequence of an interruption a library swallowed
            log.info("error after an interruption", exc_info=True)
            return _interrupted_line(command)
        log.info("unforeseen error", exc_info=True)
        text = " ".join(str(e).split())[:300]
        print(
            f"multifinger {command}: internal error: {type(e).__name__}: {text} -- this is a "
            f"bug; please report it at {REPORT_URL} (rerun with -v for the traceback)",
            file=sys.stderr,
        )
        return 1


def _command_name(argv: Sequence[str]) -> str:
    """The subcommand named in ``argv`` (for the line of an interruption while parsing)."""
    known = {*COMMANDS, *(command for _, command, _ in PLUGGED_COMMANDS)}
    return next((a for a in argv if a in known), "").strip()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code.

    Ctrl-C or SIGTERM at any moment, from the first line of this function
    (before the imports of Pinocchio, pymoo and numba, the parser, the run,
    the pool start), prints one line ``multifinger COMMAND: interrupted``
    and returns 130 with no output written; a second one prints nothing
    more. Called as the program (``argv`` None), the signals are ignored
    from the last line on, until the process exits.
    """
    args_list = list(sys.argv[1:] if argv is None else argv)
    name = _command_name(args_list)
    program = argv is None  # this process is the command line, not a caller's test
    if program:  # until the command runs there is nothing to undo: end at once
        exit_at_once(f"multifinger {name}: interrupted" if name else "multifinger: interrupted")
    try:
        with sigterm_as_interrupt(restore=not program):
            try:
                args = get_argument_parser().parse_args(args_list)
                logging.basicConfig(
                    level=logging.INFO if args.verbose else logging.WARNING,
                    format="%(levelname)s %(name)s: %(message)s",
                )
                exit_at_once(None)  # from here on, an interruption is cleaned up
                check_interrupted()  # a library may have swallowed it while importing
            except KeyboardInterrupt:
                return _interrupted_line(name)
            except Exception:
                if interrupted():  # the consequence of an interruption a library swallowed
                    return _interrupted_line(name)
                raise
            if args.command in COMMANDS:
                return run_command(args.command, lambda: COMMANDS[args.command][0](args))
            if getattr(args, "handler", None) is None:
                print(f"multifinger {args.command}: error: {args.missing}", file=sys.stderr)
                return 2
            return run_command(args.command, lambda: args.handler(args))
    except KeyboardInterrupt:  # between the blocks' lines: still one line
        return _interrupted_line(name)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
