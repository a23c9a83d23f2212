r"""``multifinger grasp``: synthesize the grasps of a hand on an object; write a scenario.

``multifinger.cli`` adds this subcommand with :func:`add_parser`. Examples::

    multifinger grasp --hand three --friction 0.6 --top 5 --out results/grasp \
        --object "sphere radius=0.025 mass=0.05 position=0,0.17,-0.035"
    multifinger grasp --hand trifinger --ground --friction 0.6 \
        --object "box size=0.065,0.065,0.065 mass=0.094 position=0,0,0.0325"
    multifinger grasp --hand allegro --rpy 0,0,-1.5708 --friction 0.6 --view \
        --object "sphere radius=0.025 mass=0.1 position=0.1,0,0.02"

It prints the ranked grasps (ε, σmin, friction margin, torque), then writes
into ``--out``: ``grasp.toml`` (a scenario that reproduces the best grasp:
``multifinger simulate DIR/grasp.toml``), ``grasps.json`` (every grasp
printed, with contacts, normals, q and q_pregrasp) and with ``--view``
``view.html`` (the hand at the grasp, the object, in one offline page). Bad
input is one line on stderr, exit code 2, nothing written.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
from pathlib import Path
from typing import Any

from multifinger.cli_types import count, non_negative_float, positive_float
from multifinger.exceptions import SpecError

log = logging.getLogger(__name__)

HELP = "synthesize fingertip grasps of a hand on an object; write a scenario that holds it"

#: The written scenario's support hand-over without ``--ground`` [s] (docs/synthesis.md).
DEFAULT_HANDOVER = 0.3

#: The keys of ``--object`` and how many numbers each takes (1: a scalar).
OBJECT_KEYS = {"radius": 1, "length": 1, "mass": 1, "size": 3, "position": 3, "quaternion": 4}


def object_argument(text: str) -> dict[str, Any]:
    """Parse ``"SHAPE key=value ..."`` (``sphere radius=0.03 mass=0.05 position=0,0.17,-0.035``)."""
    parts = text.split()
    if not parts or "=" in parts[0]:
        raise argparse.ArgumentTypeError(
            f"{text!r}: --object needs a shape first: 'sphere|box|cylinder key=value ...'"
        )
    out: dict[str, Any] = {"shape": parts[0]}
    for token in parts[1:]:
        key, eq, value = token.partition("=")
        if not eq or key not in OBJECT_KEYS:
            raise argparse.ArgumentTypeError(
                f"{token!r} in --object: expected key=value with key one of "
                f"{', '.join(OBJECT_KEYS)}"
            )
        try:
            numbers = [float(x) for x in value.split(",") if x != ""]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{token!r} in --object: {key} must be numbers (comma-separated)"
            ) from None
        n = OBJECT_KEYS[key]
        if len(numbers) != n or not all(math.isfinite(x) for x in numbers):
            raise argparse.ArgumentTypeError(
                f"{token!r} in --object: {key} takes {n} finite number{'s' if n > 1 else ''}"
            )
        out[key] = numbers[0] if n == 1 else tuple(numbers)
    if "mass" not in out:
        raise argparse.ArgumentTypeError(f"{text!r}: --object needs mass=KG")
    return out


def _numbers(n: int, what: str):  # type: ignore[no-untyped-def]
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(x) for x in text.split(",") if x.strip() != "")
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: {what} must be numbers") from None
        if len(values) != n or not all(math.isfinite(x) for x in values):
            raise argparse.ArgumentTypeError(f"{text!r}: {what} needs {n} comma-separated numbers")
        return values

    return parse


def _names(text: str) -> list[str]:
    names = [x.strip() for x in text.split(",") if x.strip()]
    if len(names) < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: --fingers needs at least 2 fingertip frames")
    return names


def _contacts(text: str) -> list[Any]:
    """``--contacts``: ``;``-separated items, each a box face (``+x``) or ``x,y,z`` [m]."""
    out: list[Any] = []
    for item in (x.strip() for x in text.split(";")):
        if "," in item:
            out.append(list(_numbers(3, "a --contacts point")(item)))
        elif item:
            out.append(item)  # a face name, checked against the object by the synthesis
    if not out:
        raise argparse.ArgumentTypeError(f"{text!r}: --contacts needs one contact per finger")
    return out


def add_parser(subparsers: Any) -> None:
    """Add the ``grasp`` subcommand (``set_defaults(handler=run_cli)``) to ``subparsers``."""
    p = subparsers.add_parser(
        "grasp",
        help=HELP,
        description=(
            "Find fingertip grasps of HAND on an object: contacts reachable within the joint "
            "limits (pink IK), no link collisions (coal), forces that hold the weight inside "
            "the friction cones, torques within the effort limits; ranked by the "
            "Ferrari-Canny epsilon. Writes a scenario that reproduces the best one."
        ),
    )
    p.add_argument(
        "--hand",
        required=True,
        metavar="HAND",
        help=(
            "a preset (paper, three, five), a named hand (allegro, trifinger, trifingerpro) "
            "or a hand TOML"
        ),
    )
    p.add_argument(
        "--object",
        required=True,
        type=object_argument,
        metavar="'SHAPE k=v ...'",
        help="the object: 'sphere radius=R mass=M position=X,Y,Z', 'box size=A,B,C ...', "
        "'cylinder radius=R length=L ...' (quaternion=X,Y,Z,W optional), hand base frame, SI",
    )
    p.add_argument(
        "--friction", required=True, type=non_negative_float, metavar="MU",
        help="friction coefficient the forces may use (the controller's estimate)",
    )  # fmt: skip
    p.add_argument(
        "--plant-friction", type=non_negative_float, metavar="MU",
        help="the written scenario's true friction (default: --friction)",
    )  # fmt: skip
    p.add_argument("--min-force", type=non_negative_float, default=0.5, metavar="N",
                   help="smallest normal force per contact [N] (0.5)")  # fmt: skip
    p.add_argument("--max-force", type=positive_float, default=5.0, metavar="N",
                   help="largest normal force per contact [N] (5)")  # fmt: skip
    p.add_argument("--fingers", type=_names, metavar="T1,T2,...",
                   help="fingertip frames that must touch (default: any that reach)")  # fmt: skip
    p.add_argument(
        "--contacts", type=_contacts, metavar="C1;C2;...",
        help="pin the contacts, one per finger in the order of --fingers (default: every "
        "finger): an object-frame point x,y,z [m] on the surface or a box face +x, -x, +y, "
        "-y, +z, -z (the point on it chosen by the search), separated by ';'",
    )  # fmt: skip
    p.add_argument(
        "--wrench", type=_numbers(6, "--wrench"), action="append", default=[],
        metavar="FX,FY,FZ,TX,TY,TZ",
        help="an external wrench on the object to resist besides gravity [N, N m about its "
        "centre] (repeatable)",
    )  # fmt: skip
    p.add_argument(
        "--ground", action="store_true",
        help="the object rests on a floor (perpendicular to gravity, under the object): the "
        "scenario then starts at the pre-grasp and closes onto the grasp",
    )  # fmt: skip
    p.add_argument("--rpy", type=_numbers(3, "--rpy"), metavar="R,P,Y",
                   help="hand orientation roll,pitch,yaw [rad] (default: the hand's)")  # fmt: skip
    p.add_argument("--top", type=count(1, 10), default=5, metavar="K",
                   help="grasps to print (1-10, default 5)")  # fmt: skip
    p.add_argument("--seed", type=count(0), default=0, metavar="S", help="search seed (0)")
    p.add_argument("--samples", type=count(1, 200), default=12, metavar="N",
                   help="IK seeds per finger and round (12)")  # fmt: skip
    p.add_argument("--clearance", type=positive_float, default=0.015, metavar="M",
                   help="pre-grasp stand-off [m] (0.015)")  # fmt: skip
    p.add_argument("--duration", type=positive_float, default=3.0, metavar="S",
                   help="the written scenario's duration [s] (3)")  # fmt: skip
    p.add_argument(
        "--lift", type=non_negative_float, default=0.0, metavar="M",
        help="the written scenario lifts the object this far [m] once grasped (0: holds it)",
    )  # fmt: skip
    p.add_argument(
        "--handover", type=non_negative_float, default=None, metavar="S",
        help="without --ground, a support hands the object's weight to the grasp over S s in "
        f"the written scenario ({DEFAULT_HANDOVER:g}; 0: the object is free from t = 0)",
    )  # fmt: skip
    p.add_argument(
        "--follow-open", action="store_true",
        help="with --lift, every open finger must follow the object (default: one that cannot "
        "may hold still, clear of it; the scenario parks it)",
    )  # fmt: skip
    p.add_argument("--name", default="synthesized-grasp", metavar="NAME",
                   help="the written scenario's name")  # fmt: skip
    p.add_argument("--out", default="results/grasp", metavar="DIR", help="output folder")
    p.add_argument("--view", action="store_true", help="also write view.html (Meshcat, offline)")
    p.set_defaults(handler=run_cli)


def _ground_under(hand: Any, obj: Any, position: Any, rotation: Any) -> Any:
    """A floor perpendicular to gravity that touches the object's lowest point."""
    import numpy as np

    from multifinger.objects import Ground

    g = np.asarray(hand.gravity_vector, dtype=float)
    if not np.linalg.norm(g) > 0.0:
        raise SpecError("--ground", True, "needs gravity (the floor is perpendicular to it)")
    up = -g / np.linalg.norm(g)
    depth, points = obj.plane_contact(position, rotation, position, up)  # depth below the centre
    lowest = points[int(np.argmax(depth))]
    return Ground(tuple(lowest.tolist()), tuple(up.tolist()), 0.5, 1000.0, 5.0)


def run_cli(args: argparse.Namespace) -> int:
    """Run ``multifinger grasp``; return the exit code (errors raise MultifingerError)."""
    import numpy as np

    from multifinger.io_utils import OutputGroup, check_file_name, check_output_dir
    from multifinger.model import Orientation, resolve_hand
    from multifinger.scenarios.grasp_sections import ObjectSpec
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.synthesis import synthesize_ranked
    from multifinger.synthesis.scenario_file import absolute_hand, grasp_scenario, scenario_text

    out = check_output_dir(args.out, "--out")
    check_file_name(args.name, "--name")
    orientation = Orientation(*args.rpy) if args.rpy is not None else None
    hand = resolve_hand(args.hand, orientation=orientation, field="--hand")
    try:
        spec = ObjectSpec(**args.object)
    except SpecError as e:
        raise e.within("--object") from None
    body = spec.body()
    state = spec.initial_state()
    ground = (
        _ground_under(hand, body, np.array(state.position), state.rotation) if args.ground else None
    )
    if args.fingers is not None:
        unknown = [f for f in args.fingers if f not in hand.tip_frames]
        if unknown:
            raise SpecError(
                "--fingers", ",".join(args.fingers),
                f"{unknown[0]!r} is not a fingertip frame of {args.hand} "
                f"({', '.join(hand.tip_frames)})",
            )  # fmt: skip
    handover = args.handover
    if handover is None:
        handover = 0.0 if args.ground else DEFAULT_HANDOVER
    elif args.ground and handover > 0.0:
        raise SpecError("--handover", handover, "must be 0 with --ground: the object rests on it")
    elif handover >= 1.0:
        raise SpecError("--handover", handover, "must be in [0, 1) s (the hold before the lift)")
    if args.max_force < args.min_force:
        raise SpecError(
            "--max-force", args.max_force, f"must be >= --min-force = {args.min_force:g} N"
        )
    grasps = synthesize_ranked(
        hand,
        body,
        position=state.position,
        quaternion=state.quaternion,
        friction=args.friction,
        min_normal_force=args.min_force,
        max_normal_force=args.max_force,
        fingers=args.fingers,
        contacts=args.contacts,
        wrenches=np.array(args.wrench) if args.wrench else None,
        seed=args.seed,
        top=args.top,
        samples=args.samples,
        clearance=args.clearance,
        ground=ground,
        displacements=(
            [args.lift * -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)]
            if args.lift > 0.0
            else None
        ),
        hold_open=not args.follow_open,
    )
    best = grasps[0]
    tip_radius = None
    if not np.any(hand.tip_radii > 0.0):  # a URDF hand: its radius came from its collision spheres
        tip_radius = float(best.tip_radii[0])
    doc = grasp_scenario(
        best,
        hand=absolute_hand(args.hand),
        obj=spec,
        min_normal_force=args.min_force,
        max_normal_force=args.max_force,
        orientation=hand.orientation,
        ground=ground,
        plant_friction=args.plant_friction,
        tip_radius=tip_radius,
        duration=args.duration,
        lift=args.lift,
        gravity_vector=hand.gravity_vector,
        name=args.name,
        links=hand.urdf_text is None,  # a URDF hand's link capsules bound its meshes
        handover=handover,
    )
    scenario_from_dict(
        doc, base_dir=out
    )  # the file reads back (it is checked before it is written)
    print(f"{len(grasps)} grasp(s) of {args.hand} on the {spec.shape} in {best.elapsed_s:.2f} s "
          f"(ranked by epsilon, then friction margin, then sigma_min):")  # fmt: skip
    for g in grasps:
        print("  " + g.summary())
        if g.runner_up:
            print(f"      {g.runner_up}")
    print(f"  rejected on the way: {best.rejected}")
    toml_path, json_path = out / "grasp.toml", out / "grasps.json"
    html = None
    if args.view:
        html = _view_page(doc, out, best)
    with OutputGroup("--out", create_dirs=True) as group:  # all the files appear, or none
        group.write_text(toml_path, scenario_text(doc))
        group.write_text(json_path, json.dumps([g.as_dict() for g in grasps], indent=1) + "\n")
        if html is not None:
            group.write_text(out / "view.html", html)
    extra = " + grasps.json" + (" + view.html" if html is not None else "")
    print(f"wrote {toml_path} ({extra.strip(' +')}); run it with: multifinger simulate {toml_path}")
    return 0


def _view_page(doc: dict[str, Any], out: Path, grasp: Any) -> str:
    """One offline Meshcat page: the hand at the grasp, the object, its ground."""
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.viz.viewer import HandViewer

    sc = scenario_from_dict(doc, base_dir=out)
    viewer = HandViewer(sc.plant(), orientation=sc.orientation, title=sc.name)
    viewer.add_scenario(sc)
    viewer.show(grasp.q)
    return viewer.to_html()


__all__ = ["add_parser", "object_argument", "run_cli"]
