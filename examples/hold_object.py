"""Hold a sphere with three fingers and compare force allocation: QP against pseudo-inverse.

The tripod preset holds a 50 g sphere against gravity (built-in scenario
``tripod-hold``): the object-level controller turns the object's pose error
into a desired wrench, a force allocator turns the wrench into fingertip
forces, and the fingers apply them through the compliant frictional contact.
The same run is made with the QP allocator (forces inside the friction
pyramid, smallest squeeze) and with the classical pseudo-inverse plus a
constant squeeze; the script prints one line per method and writes the
figures and a JSON summary.

Run:
    python examples/hold_object.py [--out DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from multifinger.reports import (
    allocation_comparison_figure,
    contact_force_figure,
    object_error_figure,
    scenario_windows,
)
from multifinger.scenarios import scenario


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/hold_object", help="output folder")
    parser.add_argument("--duration", type=float, default=None, help="simulated time [s]")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    base = scenario("tripod-hold")
    if args.duration is not None:
        base = dataclasses.replace(base, duration=args.duration)
    friction = base.contact.friction
    results, summaries = {}, {}
    for method in ("qp", "pinv"):
        sc = dataclasses.replace(base, grasp=dataclasses.replace(base.grasp, allocation=method))
        result = sc.run()
        results[method], summaries[method] = result, sc.summary(result)
        o, c, a = (summaries[method][k] for k in ("object", "contacts", "allocation"))
        print(
            f"{method:>4}: dropped={o['dropped']}, max error {o['max_position_error_mm']:.3f} mm, "
            f"min friction margin {c['min_friction_margin']:.3f}, failures {a['failures']}, "
            f"solve p50 {a['solve_us_p50']:.1f} us"
        )
    target = base.object_target()
    windows = scenario_windows(base)  # the push and the lift, shaded in every figure
    object_error_figure(results["qp"], target, out / "object_error.png", windows)
    contact_force_figure(results["qp"], friction, out / "contact_forces.png", windows)
    allocation_comparison_figure(
        results, target, friction, out / "allocation_comparison.png", windows
    )
    (out / "hold_object.json").write_text(json.dumps(summaries, indent=2) + "\n")
    print(f"wrote {out}/hold_object.json and three figures")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
