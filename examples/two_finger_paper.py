"""The paper's two-finger hand: build it, check it against the paper, summarise it.

Builds the hand of the paper's Section 2 (Table 1) from the ``paper`` preset,
loads it in Pinocchio and compares its dynamics with the corrected closed form
of Appendix A at a few random states. (Issue #3 turns this script into the full
reproduction of the paper's Tests 1-3.)

Run:
    python examples/two_finger_paper.py [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

from multifinger import HandModel, preset
from multifinger import reference as ref
from multifinger.cli import model_summary


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of the random states")
    parser.add_argument("--states", type=int, default=5, help="number of random states")
    args = parser.parse_args(argv)

    hand = HandModel.from_spec(preset("paper"))
    print(model_summary(hand))
    rng = np.random.default_rng(args.seed)
    worst = 0.0
    for _ in range(args.states):
        q = rng.uniform(-1.0, 1.0, 6)
        v = rng.uniform(-2.0, 2.0, 6)
        m, h, g = hand.mass_matrix(q), hand.coriolis_vector(q, v), hand.gravity_torques(q)
        for s in hand.finger_slices:
            for ours, closed in (
                (m[s, s], ref.mass_matrix(ref.PAPER_FINGER, q[s])),
                (h[s], ref.coriolis_vector(ref.PAPER_FINGER, q[s], v[s])),
                (g[s], ref.gravity_vector(ref.PAPER_FINGER, q[s])),
            ):
                worst = max(worst, np.linalg.norm(ours - closed) / np.linalg.norm(closed))
    print(
        f"Pinocchio vs corrected Appendix A (M, D q̇, G) over {args.states} random states: "
        f"largest relative difference {worst:.2e}"
    )
    printed = np.linalg.eigvalsh(ref.printed_mass_matrix(ref.PAPER_FINGER, np.zeros(3))).min()
    print(
        f"smallest eigenvalue of the paper's printed M at θ = 0: {printed:.3e} kg m^2 "
        "(negative: the misprint makes M indefinite, see docs/errata.md)"
    )
    return 0 if worst < 1e-10 else 1


if __name__ == "__main__":
    raise SystemExit(main())
