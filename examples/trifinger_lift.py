"""TriFinger lifts the Real Robot Challenge cube: 5 cm up, held 2 s, then three goal positions.

The TriFinger platform (``multifinger.model.trifinger()``: three finger_edu
fingers of example-robot-data at 0, 120 and 240 degrees, every joint limited
to 0.396 N m) runs the built-in scenario ``trifinger-lift``: the fingers close
from the pre-grasp of the grasp the scenario synthesizes (docs/synthesis.md)
onto three faces of the 65 mm, 94 g cube resting on the floor; the
object-level controller with QP force allocation lifts it to the RRC 2020
level-2 goal (0, 0, 0.0825) m, holds it for 2 s and follows three goal
positions. The same run is made with the pseudo-inverse
allocator for comparison.

Printed: the lift height, the final position error (the Real Robot Challenge's
success notion: the distance of the cube's centre to the active goal; RRC
2021's cost normalises it, see docs/grasping.md), and the peak joint torque
against the limit. Written to ``--out``: ``trifinger_lift.json``, the run
(``.npz``) and a Meshcat page (``.html``).

Run:
    python examples/trifinger_lift.py [--out DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

from multifinger.scenarios import scenario
from multifinger.viz import HandViewer

TORQUE_LIMIT = 0.396  # [N m], the platform's software limit


def run(out: Path, duration: float | None) -> dict:
    """Simulate trifinger-lift with QP and pinv allocation; write files; return the summary."""
    base = scenario("trifinger-lift", {"duration": duration} if duration else None)
    report = {}
    for method in ("qp", "pinv"):
        sc = dataclasses.replace(base, grasp=dataclasses.replace(base.grasp, allocation=method))
        result = sc.run()
        o = result.objects
        target = sc.object_target().sample(result.t)[0]
        summary = sc.summary(result)
        report[method] = {
            "lift_height_m": float(o.position[:, 2].max() - o.position[0, 2]),
            "final_position_error_mm": float(np.linalg.norm(o.position[-1] - target[-1]) * 1e3),
            "peak_torque_Nm": summary["torque"]["max_abs_Nm"],
            "torque_limit_Nm": TORQUE_LIMIT,
            **summary,
        }
        if method == "qp":
            out.mkdir(parents=True, exist_ok=True)
            result.save_npz(out / "trifinger_lift.npz")
            viewer = HandViewer(sc.plant(), title="TriFinger lifts the cube")
            viewer.add_scenario(sc)
            viewer.play(result)
            viewer.save_html(out / "trifinger_lift.html")
    (out / "trifinger_lift.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/trifinger_lift", help="output folder")
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    args = parser.parse_args()
    if args.duration is not None and not args.duration > 0:
        parser.error("--duration must be positive")
    report = run(Path(args.out), args.duration)
    for method, r in report.items():
        print(
            f"{method:>4}: lifted {r['lift_height_m'] * 1e3:.1f} mm, final position error "
            f"{r['final_position_error_mm']:.2f} mm, peak torque {r['peak_torque_Nm']:.3f} N m "
            f"(limit {TORQUE_LIMIT} N m), dropped={r['object']['dropped']}"
        )
    print(f"wrote {args.out}/trifinger_lift.json, .npz, .html")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
