"""Describe your own hand in Python, save it as TOML and URDF, and load it.

A four-finger hand: the paper's finger, copied around a square palm. Shows the
spec dataclasses, the TOML round trip, the URDF generator and the Pinocchio
model (fingertips, Jacobians, inverse kinematics).

Run:
    python examples/custom_hand.py [--out DIR]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from multifinger import HandModel, load_spec, save_spec, write_urdf
from multifinger.spec import HandSpec, PalmSpec, preset
from multifinger.spec.presets import radial_finger


def build_hand() -> HandSpec:
    palm = PalmSpec(length=0.08, height=0.1, width=0.08)  # [m]
    phalanges = preset("paper").fingers[0].phalanges  # Table 1 of the paper
    fingers = []
    for k in range(4):
        psi = k * math.pi / 2  # heading of the stretched finger [rad]
        base = (0.04 * math.cos(psi), palm.height, -palm.width / 2 + 0.04 * math.sin(psi))
        fingers.append(radial_finger(psi, base, phalanges))
    return HandSpec(name="four_finger", palm=palm, fingers=tuple(fingers))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/custom_hand"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    spec = build_hand()
    save_spec(spec, args.out / "four_finger.toml")
    assert load_spec(args.out / "four_finger.toml") == spec  # exact round trip
    write_urdf(spec, args.out / "four_finger.urdf")

    hand = HandModel.from_urdf(args.out / "four_finger.urdf", spec.tip_frames())
    q = np.tile(np.radians([30.0, 40.0, 20.0]), 4)
    tips = hand.fingertip_positions(q)
    print(f"{spec.name}: {hand.n_fingers} fingers, {hand.nq} joints, files in {args.out}")
    for name, p in zip(hand.tip_frames, tips):
        print(f"  {name} at q = (30, 40, 20) deg: {np.round(p * 1e3, 2)} mm")
    # Inverse kinematics needs the spec (planar fingers): bring finger 1 back.
    spec_hand = HandModel.from_spec(spec)
    q1 = spec_hand.inverse_kinematics(0, tips[0], phi=math.radians(90.0))
    print(f"  IK of f1_tip with phi = 90 deg: {np.round(np.degrees(q1), 3)} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
