"""A tripod grasps a sphere with the paper's controllers (computed torque + impedance).

Loads the built-in scenario ``tripod-grasp`` (``multifinger simulate
tripod-grasp`` runs the same): the three-finger preset moves its fingertips
onto a 25 mm sphere with minimum-jerk references from the closed-form IK, the
same controllers and simulator as the paper's two-finger hand, and a
unilateral Hunt-Crossley contact. Prints each fingertip's final gap to the
object surface and its contact force, and writes the run.

Run:
    python examples/three_finger_grasp.py [--out DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from multifinger.scenarios import scenario


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/three_finger_grasp"))
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    args = parser.parse_args(argv)

    sc = scenario("tripod-grasp")
    if args.duration is not None:
        sc = dataclasses.replace(sc, duration=args.duration)
    result = sc.run()
    args.out.mkdir(parents=True, exist_ok=True)
    result.save_npz(args.out / "tripod-grasp.npz")

    center = np.array(sc.contact.center)  # type: ignore[union-attr]
    tip_radius = sc.plant().spec.fingers[0].tip_radius  # type: ignore[union-attr]
    surface = sc.contact.radius + tip_radius  # [m]  # type: ignore[union-attr]
    print(f"{sc.name}: {sc.description} ({sc.duration:g} s simulated)")
    for k, tip in enumerate(result.tip_frames):
        gap = np.linalg.norm(result.tip_positions[-1, k] - center) - surface
        force = np.linalg.norm(result.contact_force[-1, k])
        print(
            f"  {tip}: gap to the object surface {gap * 1e3:+.3f} mm, contact force "
            f"{force * 1e3:.3f} mN"
        )
    print(f"wrote {args.out / 'tripod-grasp.npz'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
