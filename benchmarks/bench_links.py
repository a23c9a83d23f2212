"""Cost of the finger links' contacts with the object (``[contact] links``), per control step.

Two kinds of scene, each run with ``contact.links = false`` and ``true`` in
the same process, taking turns (best of ``--repeats``), at dt = 1 ms:

* the built-in grasp scenarios ``tripod-hold`` (a sphere), ``pinch-hold``
  and ``five-finger-hold`` (boxes) with their grasp controllers: the links
  come near the object (the broad phase passes some of them) but do not
  touch it, so the trajectories are the same bit for bit and the ratio is
  the price of the check alone;
* ``box-on-fingers``: a 20 g box laid on the tripod's straight fingers
  (the scene of ``tests/test_link_contacts.py``), with the links on it
  rests on three to six touching capsules (flat line contacts: the segment
  search and the bisection of the flat set, the links in the implicit step);
  with them off it falls through, so its ratio is against the fingertips-only
  run of the same scene, whose contacts are open.

Only the ratios within one run mean anything (the machines are shared).

Run:
    python benchmarks/bench_links.py [--steps N] [--repeats R] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from bench_grasp import interleaved

from multifinger.scenarios import scenario
from multifinger.scenarios.toml_io import scenario_from_dict

SCENARIOS = ("tripod-hold", "pinch-hold", "five-finger-hold")


def _resting(links: bool):
    from test_link_contacts import RESTING

    return scenario_from_dict({**RESTING, "contact": {**RESTING["contact"], "links": links}})


def loop(sc, steps: int):
    sim, q0 = sc.build()
    duration = (steps - 1) * sc.dt
    return lambda: sim.run(duration, q0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000, help="control steps per run")
    parser.add_argument("--repeats", type=int, default=5, help="best of R")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    rows = []
    cases = [
        (name, lambda links, n=name: scenario(n, {"contact.links": links})) for name in SCENARIOS
    ]
    cases.append(("box-on-fingers", _resting))
    print(f"{'scene':18s} {'links off':>10s} {'links on':>10s} {'ratio':>6s}   (µs per 1 ms step)")
    for name, make in cases:
        loops = {"off": loop(make(False), args.steps), "on": loop(make(True), args.steps)}
        loops["off"](), loops["on"]()  # compile and warm up
        best = interleaved(loops, args.repeats, args.steps)
        ratio = best["on"] / best["off"]  # type: ignore[operator]
        print(f"{name:18s} {best['off']:10.1f} {best['on']:10.1f} {ratio:6.2f}")
        rows.append({"scene": name, "off_us": best["off"], "on_us": best["on"], "ratio": ratio})
    if args.json is not None:
        args.json.write_text(json.dumps({"machine": platform.processor(), "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
