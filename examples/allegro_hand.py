"""A real hand holds a real ball: the Allegro hand, palm down, against gravity and a push.

The hand comes from example-robot-data (the installed package; no network)
through ``multifinger.model.allegro_hand()``, with its four fingertip frames
``link_3.0_tip`` (index), ``link_7.0_tip`` (middle), ``link_11.0_tip`` (ring)
and ``link_15.0_tip`` (thumb), held palm down (yaw = -90 deg: the palm normal,
+x of the hand, points down, so gravity is +x in the hand frame). The built-in
scenario ``allegro-hold`` puts a free 100 g ball (radius 25 mm) among the four
12 mm fingertip spheres, 0.5 mm deep each, and holds it with the object-level
controller and QP force allocation for 3 s, with a 0.5 N push at 1.5 s. The
ball is a free body: if the fingers let go it falls.

Grasp. The scenario synthesizes its grasp when it is loaded (docs/synthesis.md);
until issue 18 its ``q0`` was the one the search below finds (``--search``
prints it): for a few candidate spheres (centre in front
of the palm, radius 25-35 mm) and a few flexed seeds, each finger is moved by
damped least squares, inside its joint limits, until its fingertip sphere
sits 0.5 mm inside the object sphere; the candidate whose four inward contact
normals best cancel (|sum n_k| / 4 smallest; fingertips apart, joints off
their limits) wins.

Printed and written (``allegro_hold.json``): whether the ball was held, its
largest and final position error, the smallest friction margin, allocation
failures, the largest joint torque; plus the run (``.npz``) and a Meshcat page
of it (``.html``, opens offline).

Run:
    python examples/allegro_hand.py [--out DIR] [--duration S] [--search]
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from multifinger.model import HandModel, allegro_hand
from multifinger.scenarios import scenario
from multifinger.viz import HandViewer

TIP_RADIUS = 0.012  # [m] the Allegro fingertip sphere (its tip frame is the sphere centre)
PRESS = 0.0005  # [m] how far each fingertip starts inside the ball

# Candidate objects (centre in front of the palm, in the hand base frame) and seeds.
CENTERS_X = (0.07, 0.085, 0.10)
CENTERS_Z = (0.02, 0.04, 0.06)
RADII = (0.025, 0.03, 0.035)
FINGER_SEEDS = ((0.0, 0.7, 0.7, 0.7), (0.0, 1.0, 0.6, 0.6), (0.0, 0.4, 1.0, 1.0))
THUMB_SEEDS = ((1.2, 0.3, 0.4, 0.6), (1.35, 0.6, 0.3, 0.3), (0.9, 0.9, 0.5, 0.5))


def _onto_sphere(hand: HandModel, q: np.ndarray, k: int, c: np.ndarray, d: float) -> float:
    """Move finger k (in place, within its limits) until its tip is at distance d from c."""
    lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
    sl = hand.finger_slices[k]
    for _ in range(60):
        x = hand.fingertip_positions(q)[k]
        off = x - c
        dist = float(np.linalg.norm(off))
        residual = dist - d
        if abs(residual) < 1e-7:
            break
        grad = (off / dist) @ hand.fingertip_jacobians(q)[k][:, sl]  # d dist / d q_finger
        q[sl] = np.clip(q[sl] - grad * residual / (grad @ grad + 1e-6), lo[sl], hi[sl])
    return abs(float(np.linalg.norm(hand.fingertip_positions(q)[k] - c)) - d)


def search_grasp(hand: HandModel) -> dict:
    """The best grasp among the candidates: q_grasp, object centre and radius, balance."""
    lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
    best: dict | None = None
    for cx, cz, radius in itertools.product(CENTERS_X, CENTERS_Z, RADII):
        center = np.array([cx, 0.0, cz])
        reach = radius + TIP_RADIUS - PRESS  # tip-centre distance from the object centre
        for fseed, tseed in itertools.product(FINGER_SEEDS, THUMB_SEEDS):
            q = np.zeros(hand.nq)
            for k in range(3):
                q[hand.finger_slices[k]] = fseed
            q[hand.finger_slices[3]] = tseed
            q = np.clip(q, lo, hi)
            residual = max(_onto_sphere(hand, q, k, center, reach) for k in range(4))
            tips = hand.fingertip_positions(q)
            normals = (center - tips) / np.linalg.norm(center - tips, axis=1)[:, None]
            balance = float(np.linalg.norm(normals.sum(axis=0)) / 4)
            apart = min(
                np.linalg.norm(tips[i] - tips[j]) for i in range(4) for j in range(i + 1, 4)
            )
            margin = float(np.min(np.minimum(q - lo, hi - q)))
            score = (
                balance
                + (0.0 if residual < 1e-5 else 10.0)  # every tip reached the sphere
                + (0.0 if apart > 2 * TIP_RADIUS else 5.0)  # tip spheres do not overlap
                + (0.0 if margin > 0.05 else 1.0)  # joints off their limits
            )
            if best is None or score < best["score"]:
                best = {
                    "score": score,
                    "balance": balance,
                    "q_grasp": q.copy(),
                    "center": center,
                    "radius": radius,
                    "limit_margin_rad": margin,
                }
    assert best is not None
    return best


def run(out: Path, duration: float) -> dict:
    """Simulate ``allegro-hold``; write JSON, npz and HTML; return the summary."""
    wall0 = time.perf_counter()
    sc = scenario("allegro-hold", {"duration": duration})
    t0 = time.perf_counter()
    result = sc.run()
    sim_wall = time.perf_counter() - t0
    summary = {
        **sc.summary(result),  # summary.json's keys (scenario, duration_s, torque, object, ...)
        "hand": "allegro_right_hand (example-robot-data)",
        "tip_frames": list(result.tip_frames),
        "orientation_rpy_rad": [sc.orientation.roll, sc.orientation.pitch, sc.orientation.yaw],
        "simulation_wall_s": sim_wall,
    }
    out.mkdir(parents=True, exist_ok=True)
    result.save_npz(out / "allegro_hold.npz")
    # Camera from the thumb side: the ball and all four tips in view.
    viewer = HandViewer(
        sc.plant(), title="Allegro hand, palm down: holding a ball", view_direction=(1.0, -0.5, 0.7)
    )
    viewer.add_scenario(sc)
    viewer.play(result)
    viewer.save_html(out / "allegro_hold.html")
    summary["wall_s"] = time.perf_counter() - wall0
    (out / "allegro_hold.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/allegro_hand", help="output folder")
    parser.add_argument(
        "--duration", type=float, default=3.0, help="simulated time [s] (default 3)"
    )
    parser.add_argument("--search", action="store_true", help="print the grasp search's q0")
    args = parser.parse_args()
    if not args.duration > 0:
        parser.error("--duration must be positive")
    if args.search:
        g = search_grasp(allegro_hand())
        print(
            f"centre {g['center'].tolist()} m, radius {g['radius']} m, "
            f"q0 = [{', '.join(f'{x:.6f}' for x in g['q_grasp'])}]"
        )
        return 0
    s = run(Path(args.out), args.duration)
    o, c, a, tq = s["object"], s["contacts"], s["allocation"], s["torque"]
    print(
        f"Allegro palm down: ball {'DROPPED' if o['dropped'] else 'held'}, max error "
        f"{o['max_position_error_mm']:.2f} mm (final {o['final_position_error_mm']:.2f} mm), "
        f"min friction margin {c['min_friction_margin']:.3f}, {a['failures']} failed "
        f"allocations, peak torque {tq['max_abs_Nm']:.3f} N m; {s['duration_s']:g} s simulated "
        f"in {s['simulation_wall_s']:.2f} s; wrote {args.out}/allegro_hold.json, .npz, .html"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
