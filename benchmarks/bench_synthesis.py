"""Grasp synthesis: wall time per object and how often a grasp is found, per hand.

For each hand, ``--objects`` objects (sphere, box, cylinder in turn) with sizes
and masses drawn around the hand's built-in scenario object (sizes x0.8-1.2,
10-200 g, positions jittered by up to 5 mm, one seeded stream) are given to
``multifinger.synthesis.synthesize``; the table prints the median (p50) and
p90 wall time per object and the counts of grasps found and refused (with
the requirement named). The target of issue 18 is p50 <= 0.5 s for the presets.

    python benchmarks/bench_synthesis.py            # 10 objects per hand
    python benchmarks/bench_synthesis.py --objects 30 --hands three five
    python benchmarks/bench_synthesis.py --hold --check-refusals   # + simulate, + recheck

``--hold`` simulates every grasp found with the scenario ``multifinger grasp``
writes (multifinger.synthesis.scenario_file): 1 s of hold, then a ``--lift``
(1 cm) lift over 1 s, 1 s more of hold (TriFinger: closing from the
pre-grasp over 1 s first); the lift is given to the synthesis as a
displacement the tips must follow; plant friction 0.8
against the controller's 0.6; a run counts as held when the object ends
within 3 cm of its target (ObjectDropped). ``--mujoco`` (with ``--hold``)
runs the same scenario in MuJoCo too (multifinger.crosscheck: the same
driver stages and controller, MuJoCo's contacts and integrator) and counts
how often the two engines' verdicts (hold / slip / drop, docs/crosscheck.md)
agree, printing each disagreement. ``--check-refusals`` searches
again for every refused object with 4x the seeds and three other seeds: a
refusal is confirmed when none of them finds a grasp either.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter

import numpy as np

from multifinger.exceptions import GraspNotFoundError, SimulationDivergedError
from multifinger.model import Orientation, resolve_hand
from multifinger.objects import Box, Cylinder, Ground, Sphere
from multifinger.synthesis import synthesize

#: hand -> (orientation, object centre [m], nominal size [m], ground or None)
HANDS = {
    "three": (None, (0.0, 0.17, -0.035), 0.025, None),
    "five": (None, (0.0, 0.16, -0.04), 0.025, None),
    "paper": (None, (0.0, 0.17, -0.025), 0.017, None),
    "allegro": (Orientation(yaw=-math.pi / 2), (0.1, 0.0, 0.02), 0.025, None),
    "trifinger": (None, (0.0, 0.0, None), 0.0325, Ground((0, 0, 0), (0, 0, 1), 0.5, 1000.0, 5.0)),
}


def objects(hand: str, n: int, rng: np.random.Generator) -> list[tuple[object, np.ndarray]]:
    """``n`` objects around the hand's scenario object: (body, position)."""
    _, centre, size, ground = HANDS[hand]
    out = []
    for i in range(n):
        s = size * rng.uniform(0.8, 1.2)
        mass = float(rng.uniform(0.01, 0.2))
        shape = ("sphere", "box", "cylinder")[i % 3]
        if hand == "trifinger":
            shape = "box"  # the RRC cube, any yaw (a box turned about z)
        if shape == "sphere":
            body = Sphere(mass=mass, radius=s)
            half_height = s
        elif shape == "box":
            body = Box(mass=mass, size=(2 * s, 2 * s * rng.uniform(0.8, 1.2), 2 * s))
            half_height = s
        else:
            body = Cylinder(mass=mass, radius=s * 0.8, length=2 * s * rng.uniform(0.9, 1.3))
            half_height = s * 0.8
        p = np.array([c if c is not None else 0.0 for c in centre], dtype=float)
        # jitter in x and y only: the paper hand's two fingers move in the plane z = -b/2 and
        # two hard contacts cannot resist the torque of a weight off the line between them
        p[:2] += rng.uniform(-0.005, 0.005, 2)
        if ground is not None:
            p[2] = half_height  # resting on the floor
        out.append((body, p))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10, help="objects per hand (10)")
    parser.add_argument("--hands", nargs="+", default=list(HANDS), choices=list(HANDS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hold", action="store_true", help="simulate each grasp: hold, lift")
    parser.add_argument("--lift", type=float, default=0.01, help="lift with --hold [m] (0.01)")
    parser.add_argument("--check-refusals", action="store_true", help="search refusals again")
    parser.add_argument(
        "--mujoco", action="store_true", help="with --hold: MuJoCo runs them too (verdicts)"
    )
    args = parser.parse_args()
    print(
        f"{'hand':10} {'found':>5} {'refused':>7} {'p50 [s]':>8} {'p90 [s]':>8}"
        + (f" {'held':>5}" if args.hold else "")
        + (f" {'confirmed':>9}" if args.check_refusals else "")
        + (f" {'agree':>5}" if args.mujoco else "")
        + "  refusals"
    )
    for name in args.hands:
        orientation, _, _, ground = HANDS[name]
        hand = resolve_hand(name, orientation=orientation)
        rng = np.random.default_rng(args.seed)
        times, found, refused, held, confirmed, agree = [], 0, Counter(), 0, 0, 0
        # a first call pays the imports and the geometry loading once
        body, p = objects(name, 1, np.random.default_rng(99))[0]
        try:
            synthesize(hand, body, position=p, friction=0.6, ground=ground)
        except GraspNotFoundError:
            pass
        for body, p in objects(name, args.objects, rng):
            t0 = time.perf_counter()
            lift = args.lift * -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
            follow = [lift] if args.hold else None  # the grasp must be able to lift it
            try:
                grasp = synthesize(
                    hand, body, position=p, friction=0.6, ground=ground, displacements=follow
                )
                found += 1
            except GraspNotFoundError as e:
                times.append(time.perf_counter() - t0)
                refused[e.requirement] += 1
                if args.check_refusals:
                    confirmed += all(
                        _refused(hand, body, p, ground, seed, follow) for seed in (1, 2, 3)
                    )
                continue
            times.append(time.perf_counter() - t0)
            if args.hold:
                ok, same = _holds(name, hand, body, p, ground, grasp, args.lift, args.mujoco)
                held, agree = held + ok, agree + same
        t = np.array(times)
        print(
            f"{name:10} {found:5d} {sum(refused.values()):7d} {np.percentile(t, 50):8.3f} "
            f"{np.percentile(t, 90):8.3f}"
            + (f" {held:5d}" if args.hold else "")
            + (f" {confirmed:9d}" if args.check_refusals else "")
            + (f" {agree:5d}" if args.mujoco else "")
            + f"  {dict(refused) or ''}"
        )


def _refused(hand, body, p, ground, seed: int, follow) -> bool:
    try:
        synthesize(
            hand, body, position=p, friction=0.6, ground=ground, seed=seed, samples=48,
            displacements=follow,
        )  # fmt: skip
    except GraspNotFoundError:
        return True
    return False


def _holds(
    name, hand, body, p, ground, grasp, lift: float = 0.01, mujoco: bool = False
) -> tuple[bool, bool]:
    """Simulate the scenario `multifinger grasp` would write: hold, then lift.

    Returns:
        (held, the engines agree): with ``mujoco``, whether MuJoCo's verdict
        is ours (else False).
    """
    from multifinger.scenarios.grasp_sections import ObjectSpec
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.synthesis.scenario_file import grasp_scenario

    fields = {"shape": body.kind, "mass": body.mass, "position": tuple(p)}
    for key in ("radius", "size", "length"):
        if hasattr(body, key):
            fields[key] = getattr(body, key)
    radius = float(grasp.tip_radii[0]) if not np.any(hand.tip_radii > 0) else None
    doc = grasp_scenario(
        grasp, hand=name, obj=ObjectSpec(**fields), min_normal_force=0.5, max_normal_force=5.0,
        orientation=hand.orientation, ground=ground, plant_friction=0.8, tip_radius=radius,
        duration=3.0, lift=lift, gravity_vector=hand.gravity_vector,
        links=hand.urdf_text is None,
    )  # fmt: skip
    sc = scenario_from_dict(doc)
    try:
        result = sc.run(stop_on_drop=True)
    except SimulationDivergedError as e:  # counted as not held
        print(f"  {name} {body.kind}: the simulation diverged: {e}")
        return False, False
    held = not sc.summary(result)["object"]["dropped"]
    if not mujoco:
        return held, False
    from multifinger.crosscheck import MujocoGrasp, our_grasp_run

    ours = our_grasp_run(sc).outcome().verdict
    theirs = MujocoGrasp(sc).run().outcome().verdict
    if ours != theirs:
        print(f"  {name} {body.kind} {body.mass * 1e3:.0f} g: ours {ours}, MuJoCo {theirs}")
    return held, ours == theirs


if __name__ == "__main__":
    main()
