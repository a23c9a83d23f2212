"""``multifinger view``: the hand in the browser, offline (one HTML file) or live.

``multifinger.cli`` adds this subcommand with :func:`add_parser`;
``python -m multifinger.viz.cli view ...`` runs it on its own (same exit
codes: 0 success, 2 bad input with one line on stderr).

Examples::

    multifinger view paper                              # paper-view.html, the hand at rest
    multifinger view paper --result run.npz --html out.html   # play a run back
    multifinger view three --scenario tripod-grasp      # simulate, then play it back
    multifinger view allegro                            # the Allegro hand (example-robot-data)
    multifinger view hand.urdf --tips a_tip,b_tip       # any URDF hand
    multifinger view paper --live                       # serve on localhost, stream Test 2
    multifinger view three --scenario tripod-hold --cones   # a free sphere, friction cones
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from multifinger.cli_types import bounded_float, non_negative_float, positive_float
from multifinger.exceptions import MultifingerError
from multifinger.io_utils import atomic_write_text, check_output_file
from multifinger.lifecycle import interrupt_handled, interrupts_deferred
from multifinger.resource_limits import MAX_FPS

log = logging.getLogger(__name__)

HELP = "see a hand in the browser: offline HTML page or live view, result playback"


def _floats(n: int | None, what: str):  # type: ignore[no-untyped-def]
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(x) for x in text.replace(" ", "").split(",") if x != "")
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r}: {what} must be comma-separated numbers"
            ) from None
        if n is not None and len(values) != n:
            raise argparse.ArgumentTypeError(f"{text!r}: {what} needs {n} comma-separated numbers")
        if not values or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{text!r}: {what} must be finite numbers")
        return values

    return parse


def _names(text: str) -> list[str]:
    if text.strip() == "allegro":  # shortcut: the Allegro hand's four fingertip frames
        from multifinger.model.allegro import ALLEGRO_TIP_FRAMES

        return list(ALLEGRO_TIP_FRAMES)
    names = [x.strip() for x in text.split(",") if x.strip()]
    if not names:
        raise argparse.ArgumentTypeError("--tips needs comma-separated frame names")
    return names


def _require_meshcat() -> None:
    import importlib.util

    if importlib.util.find_spec("meshcat") is None:
        raise ImportError(
            "multifinger view needs meshcat: pip install meshcat (a dependency of multifinger)"
        )


def add_parser(subparsers: Any) -> None:
    """Add the ``view`` subcommand (``set_defaults(handler=run_cli)``) to ``subparsers``.

    Raises:
        ImportError: If meshcat is not installed (the caller may then offer
            the install hint instead of the subcommand).
    """
    _require_meshcat()
    p = subparsers.add_parser(
        "view",
        help=HELP,
        description=(
            "Draw a hand with Meshcat: the hand, the object (fixed, or free at its recorded "
            "pose), fingertip targets, contact points, force arrows, optional friction cones and "
            "the ground; play a run back with time controls. Writes ONE standalone HTML "
            "file (opens offline, no server), or serves it live on localhost."
        ),
    )
    p.add_argument(
        "spec",
        metavar="SPEC_OR_URDF",
        nargs="?",
        help="a preset (paper, three, five), 'allegro', a hand TOML or a .urdf file "
        "(default: the hand of --result or --scenario)",
    )
    p.add_argument(
        "--tips",
        type=_names,
        metavar="T1,T2,...",
        help="fingertip frames of a URDF ('allegro': the Allegro hand's four)",
    )
    p.add_argument(
        "--package-dir",
        action="append",
        default=[],
        metavar="DIR",
        help="folder for package:// meshes of a URDF (repeatable)",
    )
    p.add_argument("--result", metavar="RUN.npz", help="a saved run to play back")
    p.add_argument(
        "--scenario",
        metavar="SCENARIO",
        help="built-in scenario or TOML: its object; without --result it is simulated and played",
    )
    p.add_argument(
        "--duration", type=positive_float, metavar="S", help="override the scenario's time [s]"
    )
    p.add_argument(
        "--sphere",
        type=_floats(4, "--sphere"),
        metavar="CX,CY,CZ,R",
        help="draw a sphere object: centre and radius [m], hand base frame",
    )
    p.add_argument(
        "--q", type=_floats(None, "--q"), metavar="Q1,Q2,...", help="joint angles to show [rad]"
    )
    p.add_argument(
        "--rpy",
        type=_floats(3, "--rpy"),
        metavar="R,P,Y",
        help="hand orientation roll,pitch,yaw [rad]: which way is up (default: the hand's)",
    )
    p.add_argument(
        "--html", metavar="OUT.html", help="write the page here (default NAME-view.html)"
    )
    p.add_argument(
        "--screenshot", metavar="OUT.png", help="also save a headless-Chromium screenshot of it"
    )
    p.add_argument(
        "--at", type=non_negative_float, metavar="T", help="still frame at T s (no autoplay)"
    )
    p.add_argument(
        "--fps",
        type=bounded_float(MAX_FPS, "frames per second; screens show at most 240"),
        default=30.0,
        metavar="N",
        help=f"frames per second, <= {MAX_FPS:g} (30)",
    )
    p.add_argument(
        "--speed",
        type=positive_float,
        default=1.0,
        metavar="X",
        help="playback speed: simulated seconds per second (1 = real time)",
    )
    p.add_argument(
        "--force-scale", type=positive_float, metavar="N_PER_CM", help="force per cm of arrow [N]"
    )
    p.add_argument(
        "--live",
        action="store_true",
        help="serve on localhost (Meshcat's server) and stream the run at --speed; "
        "for the paper hand without --result/--scenario: Test 2",
    )
    p.add_argument(
        "--max-seconds",
        type=positive_float,
        metavar="S",
        help="live: stop after S s of wall time (default: replay until Ctrl-C)",
    )
    p.add_argument(
        "--cones",
        action="store_true",
        help="draw friction cones at the free object's touching contacts: mu of the "
        "scenario's [grasp].friction (the controller's belief), else [contact].friction",
    )
    p.add_argument("--open", action="store_true", help="open the page in the default browser")
    p.add_argument(
        "--empty",
        action="store_true",
        help="write the same page with nothing drawn (camera, grid, background only): "
        "the reference of a screenshot comparison",
    )
    p.set_defaults(handler=run_cli)


# ---------------------------------------------------------------------- the command
def _check_playable(result: Any, path: str) -> None:
    """Refuse a result the viewer cannot draw: no samples, or non-finite series."""
    from multifinger.viz._errors import ViewerError

    if result.n_samples < 1:
        raise ViewerError(f"--result {path}: the run has no samples")
    for name in ("t", "q", "tip_positions", "contact_force"):
        series = getattr(result, name)
        if not np.all(np.isfinite(series)):
            k = int(np.argwhere(~np.isfinite(series.reshape(len(series), -1)))[0, 0])
            raise ViewerError(
                f"--result {path}: {name} is not finite (NaN or inf) from sample {k} on; "
                "the run diverged or the file is damaged"
            )
    objects = result.objects
    if objects is not None:
        for name in ("position", "quaternion", "contact_points"):
            series = getattr(objects, name)
            if not np.all(np.isfinite(series)):
                k = int(np.argwhere(~np.isfinite(series.reshape(len(series), -1)))[0, 0])
                raise ViewerError(
                    f"--result {path}: the object's {name} is not finite (NaN or inf) from "
                    f"sample {k} on; the run diverged or the file is damaged"
                )


def _free_description(meta: Any) -> bool:
    return isinstance(meta, dict) and "shape" in meta


def _load_inputs(args: argparse.Namespace) -> dict[str, Any]:
    from multifinger.model import Orientation
    from multifinger.scenarios import scenario
    from multifinger.simulation import SimulationResult
    from multifinger.viz._errors import ViewerError

    result = SimulationResult.load_npz(args.result) if args.result else None
    if result is not None:
        _check_playable(result, args.result)
    meta = result.metadata if result is not None else {}
    sc = None
    if args.scenario:
        sc = scenario(args.scenario)
    elif (
        result is not None
        and meta.get("scenario")
        and ("object" not in meta or _free_description(meta["object"]))
    ):  # the scenario gives the object (and a free object's ground and friction)
        try:
            sc = scenario(str(meta["scenario"]))
        except MultifingerError as e:  # a run of a scenario file that moved: no object then
            log.info("no scenario %r for the object: %s", meta["scenario"], e)
    if sc is not None and args.duration is not None:
        sc = dataclasses.replace(sc, duration=args.duration)
    hand_name = args.spec or meta.get("hand") or (sc.hand if sc is not None else None)
    if hand_name is None:
        raise ViewerError("no hand: give SPEC_OR_URDF (a preset, allegro, a TOML or a URDF)")
    orientation = None
    if args.rpy is not None:
        orientation = Orientation(*args.rpy)
    elif sc is not None:
        orientation = sc.orientation
    elif isinstance(meta.get("orientation"), dict):
        orientation = Orientation(**{k: float(v) for k, v in meta["orientation"].items()})
    return {
        "result": result,
        "meta": meta,
        "scenario": sc,
        "hand": str(hand_name),
        "orientation": orientation,
    }


def _build_viewer(args: argparse.Namespace, inputs: dict[str, Any], live: bool):  # type: ignore[no-untyped-def]
    from multifinger.viz.viewer import HandViewer, ViewObject

    sc, meta, hand_name = inputs["scenario"], inputs["meta"], inputs["hand"]
    hand: Any = hand_name
    if sc is not None and hand_name == sc.hand and args.rpy is None:
        hand = sc.plant()  # resolves the scenario's relative hand paths and orientation
    orientation = inputs["orientation"]  # None: the hand's default (Allegro: palm up)
    title = sc.name if sc is not None else str(meta.get("scenario") or Path(hand_name).stem)
    viewer = HandViewer(
        hand,
        tips=args.tips,
        package_dirs=args.package_dir,
        orientation=orientation,
        live=live,
        title=title,
    )
    obj = None
    if args.sphere is not None:
        obj = ViewObject.sphere(args.sphere[:3], args.sphere[3])
    elif isinstance(meta.get("object"), dict):
        obj = _object_of_result(meta["object"], args.result)
    if sc is not None:
        viewer.add_scenario(sc, cones=args.cones, object_view=obj)
    else:
        if args.cones:
            from multifinger.viz._errors import ViewerError

            raise ViewerError(
                "--cones needs the friction coefficient: give the run's --scenario NAME "
                "(its [grasp].friction, else [contact].friction)"
            )
        if obj is not None:
            viewer.add_object(obj)
    return viewer


def _object_of_result(description: dict[str, Any], source: str | None) -> Any:
    """The object a result's ``metadata["object"]`` describes, or a one-line damaged-file error."""
    from multifinger.exceptions import DamagedFileError
    from multifinger.viz.viewer import ViewObject

    try:
        return ViewObject.from_any(description)
    except MultifingerError:
        raise
    except (ValueError, TypeError, KeyError, IndexError) as e:  # a hand-edited description
        raise DamagedFileError(
            "result",
            str(source),
            f"metadata object = {description!r} cannot be drawn ({type(e).__name__}: {e})",
        ) from None


def run_cli(args: argparse.Namespace) -> int:
    """Run ``multifinger view``; return the exit code (errors raise MultifingerError)."""
    try:
        _require_meshcat()
    except ImportError as e:
        from multifinger.viz._errors import ViewerError

        raise ViewerError(str(e)) from None
    from multifinger.viz.viewer import ForceScale

    inputs = _load_inputs(args)
    result, sc = inputs["result"], inputs["scenario"]
    force_scale = ForceScale(args.force_scale) if args.force_scale else None
    if args.live:
        return _run_live(args, inputs, force_scale)
    viewer = _build_viewer(args, inputs, live=False)
    if result is None and sc is not None:
        plant = sc.plant()
        if plant.nq != viewer.hand.nq:  # say so before simulating, not after
            from multifinger.viz._errors import ViewerError

            raise ViewerError(
                f"scenario {sc.name!r} runs a hand with {plant.nq} joints but hand "
                f"{viewer.hand.model.name!r} has {viewer.hand.nq}: view the scenario's hand "
                f"({sc.hand!r})"
            )
    _check_outputs(args)  # before simulating, not after
    if result is None and sc is not None:
        t0 = time.perf_counter()
        result = sc.run()
        print(f"simulated {sc.name}: {result.t[-1]:g} s in {time.perf_counter() - t0:.2f} s")
    if result is not None:
        viewer.play(result, fps=args.fps, speed=args.speed, force_scale=force_scale, at=args.at)
    elif args.q is not None:
        viewer.show(args.q)
    out = Path(args.html) if args.html else Path(f"{Path(inputs['hand']).stem}-view.html")
    atomic_write_text(out, viewer.to_html(content=not args.empty), "--html")
    what = (
        "empty stage"
        if args.empty
        else f"{viewer.n_frames} frames"
        if result is not None
        else "still"
    )
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {what}; standalone: opens offline)")
    if args.screenshot:
        from multifinger.viz.browser import screenshot

        png = screenshot(out, args.screenshot)
        print(f"wrote {png}")
    if args.open:
        import webbrowser

        webbrowser.open(out.resolve().as_uri(), new=2)
    return 0


def _check_outputs(args: argparse.Namespace) -> None:
    if args.html:
        check_output_file(args.html, "--html")
    if args.screenshot:
        check_output_file(args.screenshot, "--screenshot")


def _run_live(args: argparse.Namespace, inputs: dict[str, Any], force_scale: Any) -> int:
    from multifinger.scenarios import scenario
    from multifinger.viz.live import stream_result, stream_scenario

    _check_outputs(args)
    result, sc = inputs["result"], inputs["scenario"]
    if result is None and sc is None and inputs["hand"] == "paper":
        sc = scenario("paper-test2")
        if args.duration is not None:
            sc = dataclasses.replace(sc, duration=args.duration)
        inputs["scenario"] = sc
    viewer = _build_viewer(args, inputs, live=True)
    deadline = None if args.max_seconds is None else time.monotonic() + args.max_seconds

    def left() -> float | None:
        return None if deadline is None else max(0.0, deadline - time.monotonic())

    try:
        print(f"live view: {viewer.url}  (Ctrl-C to stop)", flush=True)
        if args.open:
            import webbrowser

            webbrowser.open(viewer.url, new=2)
        if force_scale is not None:
            viewer._ensure_arrows(force_scale)
        if result is None and sc is not None:
            stats = stream_scenario(
                sc, speed=args.speed, fps=args.fps, max_seconds=left(), viewer=viewer
            )
            result = stats.result
            print(
                f"streamed {sc.name}: {stats.frames} frames, {stats.sim_time:.2f} s simulated "
                f"in {stats.wall_time:.2f} s",
                flush=True,
            )
        elif result is not None:
            viewer.frame_camera(list(result.q[:: max(1, len(result.q) // 10)]))
        elif args.q is not None:
            viewer.show(args.q)
        while left() is None or left() > 0:  # replay (or hold the still) until the deadline
            if result is not None:
                stream_result(viewer, result, speed=args.speed, fps=args.fps, max_seconds=left())
            time.sleep(min(1.0, left() if left() is not None else 1.0))
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM (a second one is ignored from here on)
        interrupt_handled()  # the normal end of a live view: the --html page is still written
        print("stopped", file=sys.stderr)
    finally:
        try:
            if args.html and result is not None:
                from multifinger.viz.viewer import HandViewer

                offline = HandViewer(
                    viewer.hand,
                    urdf=viewer.urdf,
                    orientation=viewer.orientation,
                    title=viewer.title,
                )
                if viewer.object is not None:
                    offline.add_object(viewer.object)
                if viewer.ground is not None:
                    offline.add_ground(viewer.ground)
                if viewer.cones is not None:
                    offline.add_friction_cones(viewer.cones)
                offline.play(
                    result, fps=args.fps, speed=args.speed, force_scale=force_scale, at=args.at
                )
                atomic_write_text(args.html, offline.to_html(), "--html")
                print(f"wrote {args.html}")
        finally:
            with interrupts_deferred():  # the server is stopped, even by a late SIGTERM
                viewer.close()
    return 0


# ---------------------------------------------------------------------- standalone
class _Parser(argparse.ArgumentParser):
    """Usage errors are one line and exit code 2 (as ``multifinger``'s parser)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def get_argument_parser() -> argparse.ArgumentParser:
    """A ``multifinger``-like parser holding only the ``view`` subcommand."""
    parser = _Parser(prog="multifinger", description=HELP)
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m multifinger.viz.cli view ...``: run the subcommand, return the exit code."""
    try:
        args = get_argument_parser().parse_args(argv)
    except SystemExit as e:  # usage errors (one line, code 2) and --help (code 0)
        return int(e.code or 0)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    from multifinger.cli import run_command

    return run_command(args.command, lambda: args.handler(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
