"""A real hand: the Allegro right hand closes all four fingertips on a sphere.

The hand comes from example-robot-data (the installed package; no network)
through ``multifinger.model.allegro_hand()``, with its four fingertip frames
``link_3.0_tip`` (index), ``link_7.0_tip`` (middle), ``link_11.0_tip`` (ring)
and ``link_15.0_tip`` (thumb). It runs with the same controllers and the same
``Simulator`` as the generated hands: the paper's computed torque (k_p = 100,
k_v = 20, T = 0.1 s) plus its impedance loop with the GA gains
(``PAPER_IMPEDANCE_GAINS``), against a unilateral spring-damper sphere.

The URDF needs no handling: it has no mimic joints and its inertias load in
Pinocchio as they are (``allegro_hand()`` uses the file unchanged). The zero
pose puts the thumb's first joint (lower limit 0.263 rad) out of its range, so
the open hand is the zero pose clipped to the joint limits.

Grasp. Our inverse kinematics is closed-form and planar, so the grasp
configuration ``q_grasp`` is searched: for a few candidate spheres (centre in
front of the palm, radius 25-35 mm) and a few flexed seeds, each finger is
moved by damped least squares, inside its joint limits, until its fingertip
sphere (r = 12 mm) sits 2 mm inside the object sphere; the candidate whose
four inward contact normals best cancel (|sum n_k| / 4 smallest; fingertips
apart, joints off their limits) wins. The object is then centred among the
tips at ``q_grasp`` with that radius, so each tip presses 2 mm at the target.
The reference is a joint ``Step`` from the open hand to ``q_grasp`` at 0.2 s.

Gravity: the Allegro base frame has the fingers along +z and the palm facing
+x. We hold the hand palm up (``ALLEGRO_PALM_UP``: yaw = 90°, so the palm
normal +x points up and gravity is along -x of the hand), the ball resting in
the cupped fingers. The object sphere is fixed in space (the contact model
holds it), so gravity acts on the fingers only.

Reported (``allegro_grasp.json``): ``max_final_tip_error_mm``, the largest
distance at the end between a fingertip and its target, the target being the
tip position at ``q_grasp`` (2 mm inside the object: the impedance loop yields
to the contact force, so the tips stop near the surface and the error is close
to the 2 mm press); ``final_surface_distance_mm``, each tip sphere's signed
distance to the object surface (negative: pressing); the final contact forces;
plus the run (``.npz``) and a Meshcat page of it (``.html``, opens offline).

Run:
    python examples/allegro_hand.py [--out DIR] [--duration S]
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

from multifinger.contact import SpringDamper
from multifinger.control import PAPER_IMPEDANCE_GAINS, PAPER_JOINT_GAINS, HandController
from multifinger.model import HandModel, allegro_hand
from multifinger.simulation import Simulator
from multifinger.trajectory import Step
from multifinger.viz import ALLEGRO_PALM_UP, HandViewer, ViewObject

TIP_RADIUS = 0.012  # [m] the Allegro fingertip sphere (its tip frame is the sphere centre)
PRESS = 0.002  # [m] how far each fingertip target is inside the object
STIFFNESS = 200.0  # [N/m] object contact stiffness (as the tripod-grasp scenario)
DAMPING = 0.5  # [N s/m], Hunt-Crossley with exponent 1: damping fades with the press
STEP_TIME = 0.2  # [s]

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
    """Search the grasp, simulate it, write JSON, npz and HTML; return the summary."""
    wall0 = time.perf_counter()
    hand = allegro_hand(orientation=ALLEGRO_PALM_UP)
    lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
    q_open = np.clip(hand.neutral(), lo, hi)  # the zero pose violates joint_12.0's lower limit
    grasp = search_grasp(hand)
    q_grasp, center, radius = grasp["q_grasp"], grasp["center"], grasp["radius"]
    targets = hand.fingertip_positions(q_grasp)

    contact = SpringDamper(
        stiffness=STIFFNESS,
        damping=DAMPING,
        center=tuple(center),
        radius=radius,
        tip_radius=TIP_RADIUS,
        n_fingers=hand.n_fingers,
        law="hunt_crossley",
        exponent=1.0,
    )
    controller = HandController(
        hand, PAPER_JOINT_GAINS, PAPER_IMPEDANCE_GAINS, contact_stiffness=contact.stiffness_scale
    )
    reference = Step(tuple(q_open), tuple(q_grasp), time=STEP_TIME)
    sim = Simulator(hand, controller, reference, contact)
    t0 = time.perf_counter()
    result = sim.run(duration, q_open)
    sim_wall = time.perf_counter() - t0

    view_object = ViewObject.sphere(center, radius)
    result.metadata.update(
        scenario="allegro-grasp",
        hand="allegro",
        orientation={"roll": 0.0, "pitch": 0.0, "yaw": ALLEGRO_PALM_UP.yaw},
        object=view_object.as_dict(),
        impedance=PAPER_IMPEDANCE_GAINS.as_dict(),
        joint_gains={"kp": PAPER_JOINT_GAINS.kp, "kv": PAPER_JOINT_GAINS.kv},
    )

    final = result.tip_positions[-1]
    tip_error = np.linalg.norm(final - targets, axis=1)
    surface = np.linalg.norm(final - center, axis=1) - (radius + TIP_RADIUS)
    force = np.linalg.norm(result.contact_force[-1], axis=1)
    names = list(hand.tip_frames)
    summary = {
        "hand": "allegro_right_hand (example-robot-data)",
        "tip_frames": names,
        "orientation_rpy_rad": [0.0, 0.0, ALLEGRO_PALM_UP.yaw],
        "gravity_in_hand_m_s2": hand.gravity_vector.tolist(),
        "duration_s": duration,
        "dt_s": sim.dt,
        "step_time_s": STEP_TIME,
        "target_definition": "fingertip position at q_grasp (2 mm inside the object)",
        "max_final_tip_error_mm": float(tip_error.max() * 1e3),
        "final_tip_error_mm": dict(zip(names, (tip_error * 1e3).tolist())),
        "final_surface_distance_mm": dict(zip(names, (surface * 1e3).tolist())),
        "final_contact_force_N": dict(zip(names, force.tolist())),
        "max_contact_force_N": float(np.linalg.norm(result.contact_force, axis=2).max()),
        "final_abs_joint_error_rad": float(np.abs(result.joint_error[-1]).max()),
        "q_open_rad": q_open.tolist(),
        "q_grasp_rad": q_grasp.tolist(),
        "object": {"center_m": center.tolist(), "radius_m": radius, "press_m": PRESS},
        "contact": {"stiffness_N_m": STIFFNESS, "damping_N_s_m": DAMPING, "law": "hunt_crossley"},
        "grasp_balance": grasp["balance"],
        "grasp_limit_margin_rad": grasp["limit_margin_rad"],
        "joint_gains": {"kp": PAPER_JOINT_GAINS.kp, "kv": PAPER_JOINT_GAINS.kv},
        "impedance_gains": PAPER_IMPEDANCE_GAINS.as_dict(),
        "simulation_wall_s": sim_wall,
    }
    out.mkdir(parents=True, exist_ok=True)
    result.save_npz(out / "allegro_grasp.npz")
    # Camera from the thumb side, above the palm: the ball and all four tips in view.
    viewer = HandViewer(
        hand, title="Allegro hand: four-fingertip grasp", view_direction=(1.0, -0.5, 0.7)
    )
    viewer.add_object(view_object)
    viewer.play(result)
    viewer.save_html(out / "allegro_grasp.html")
    summary["wall_s"] = time.perf_counter() - wall0
    (out / "allegro_grasp.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/allegro_hand", help="output folder")
    parser.add_argument(
        "--duration", type=float, default=4.0, help="simulated time [s] (default 4)"
    )
    args = parser.parse_args()
    if not args.duration > 0:
        parser.error("--duration must be positive")
    s = run(Path(args.out), args.duration)
    print(
        f"Allegro grasp: sphere r = {s['object']['radius_m'] * 1e3:.0f} mm, "
        f"max final tip error {s['max_final_tip_error_mm']:.2f} mm, "
        f"forces {', '.join(f'{f * 1e3:.1f}' for f in s['final_contact_force_N'].values())} mN; "
        f"{s['duration_s']:g} s simulated in {s['simulation_wall_s']:.2f} s; "
        f"wrote {args.out}/allegro_grasp.json, .npz, .html"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
