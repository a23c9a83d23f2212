"""Cost of one simulated closed-loop step, as ratios against baselines of the same run.

For the 2-, 3- and 5-finger presets, each fingertip is driven to a target near
an object point with the paper's controller (computed torque + impedance) and
the paper's linear-spring contact, and we time (µs per 1 ms control step):

* ``multifinger``: our :class:`~multifinger.simulation.Simulator` (whole run,
  reference precomputation included);
* ``bare pinocchio``: the Pinocchio calls one step needs, back to back in a
  Python loop with no numpy work (kinematics + frame Jacobians, RNEA, ABA);
* ``mujoco``: MuJoCo stepping the same URDF (``mj_step1``/``mj_step2``) with
  the same control law and contact written in Python — the loop a user would
  otherwise write;
* ``c++``: a C++ loop over the same Pinocchio calls, compiled here when a C++
  compiler and the Eigen headers are available (``pip install cmeel-eigen``).

Machines are shared and noisy: each figure is the best of several repeats, and
only the ratios, measured in the same run, are meaningful.

Run:
    python benchmarks/bench_step.py [--steps N] [--repeats R] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from multifinger import HandModel, preset
from multifinger.contact import LinearSpring
from multifinger.control import PAPER_IMPEDANCE_GAINS, HandController
from multifinger.simulation import Simulator
from multifinger.trajectory import Step
from multifinger.urdf import urdf_string

sys.path.insert(0, str(Path(__file__).parent))
from cpp_loop import cpp_step_us

HANDS = {"paper": 2, "three": 3, "five": 5}
DT = 1e-3
STIFFNESS = 1.0  # [N/m], the paper scenarios' k_object


def setup(name: str):
    """Hand, goal configuration and object points of one benchmark case."""
    hand = HandModel.from_spec(preset(name))
    goal = np.tile(np.radians([25.0, 30.0, 10.0]), hand.n_fingers)
    anchors = hand.fingertip_positions(goal) + 0.002  # object points 2 mm off
    return hand, goal, anchors


def best_of(repeats: int, fn) -> float:
    """Smallest wall time of ``repeats`` calls [s]."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def ours_us(name: str, steps: int, repeats: int) -> float:
    hand, goal, anchors = setup(name)
    contact = LinearSpring(STIFFNESS, anchors)
    ctrl = HandController(hand, impedance_gains=PAPER_IMPEDANCE_GAINS, contact_stiffness=STIFFNESS)
    sim = Simulator(hand, ctrl, Step(tuple(np.zeros(hand.nq)), tuple(goal)), contact, dt=DT)
    duration = (steps - 1) * DT
    return best_of(repeats, lambda: sim.run(duration)) / steps * 1e6


def bare_us(name: str, steps: int, repeats: int) -> float:
    hand, goal, _ = setup(name)
    m, d = hand.model, hand.data
    q, v, tau = goal.copy(), np.full(hand.nv, 0.1), np.zeros(hand.nv)
    fids = hand.tip_frame_ids
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def loop() -> None:
        for _ in range(steps):
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
            for f in fids:
                pin.getFrameJacobian(m, d, f, rf)
            pin.rnea(m, d, q, v, tau)
            pin.aba(m, d, q, v, tau)

    return best_of(repeats, loop) / steps * 1e6


def mujoco_us(name: str, steps: int, repeats: int, tmp: Path) -> float | None:
    try:
        import mujoco
    except ImportError:
        return None
    hand, goal, anchors = setup(name)
    path = tmp / f"{name}.urdf"
    path.write_text(urdf_string(hand.spec))
    m = mujoco.MjSpec.from_file(str(path)).compile()
    m.opt.timestep = DT
    m.opt.gravity[:] = hand.gravity_vector
    d = mujoco.MjData(m)
    nf, nv = hand.n_fingers, m.nv
    bodies = [m.body(f"f{i + 1}_distal").id for i in range(nf)]
    offsets = [np.array([f.phalanges[2].length, 0.0, 0.0]) for f in hand.spec.fingers]
    g = PAPER_IMPEDANCE_GAINS
    kp, kv = 100.0, 20.0
    cf = 1.0 - g.kp * g.kf1 - g.kv * g.kf2
    x_d = hand.fingertip_positions(goal)
    jacp = np.zeros((3, nv))
    jac = np.zeros((3 * nf, nv))
    pos = np.zeros((nf, 3))
    ma = np.zeros(nv)

    def loop() -> None:
        mujoco.mj_resetData(m, d)
        for _ in range(steps):
            mujoco.mj_step1(m, d)
            for i, b in enumerate(bodies):
                pos[i] = d.xpos[b] + d.xmat[b].reshape(3, 3) @ offsets[i]
                mujoco.mj_jac(m, d, jacp, None, pos[i], b)
                jac[3 * i : 3 * i + 3] = jacp
            tipv = (jac @ d.qvel).reshape(nf, 3)
            force = STIFFNESS * (pos - anchors)
            a = kp * (goal - d.qpos) - kv * d.qvel
            mujoco.mj_mulM(m, d, ma, a)
            w = g.kp * (x_d - pos) - g.kv * tipv + cf * force
            tau = ma + d.qfrc_bias + jac.T @ w.reshape(-1)
            d.qfrc_applied[:] = tau - jac.T @ force.reshape(-1)
            mujoco.mj_step2(m, d)

    return best_of(repeats, loop) / steps * 1e6


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    tmp = Path("results/benchmarks")
    tmp.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, nf in HANDS.items():
        hand = setup(name)[0]
        row = {
            "hand": name,
            "fingers": nf,
            "dof": hand.nq,
            "multifinger_us": ours_us(name, args.steps, args.repeats),
            "bare_pinocchio_us": bare_us(name, args.steps, args.repeats),
            "mujoco_us": mujoco_us(name, args.steps, args.repeats, tmp),
            "cpp_us": cpp_step_us(hand, args.steps, tmp),
        }
        rows.append(row)
    print(
        f"µs per simulated 1 ms step (best of {args.repeats}, {args.steps} steps); "
        f"{platform.processor() or platform.machine()}"
    )
    head = (
        f"{'hand':<6} {'dof':>3} {'ours':>7} {'bare pin':>8} {'mujoco':>7} {'c++':>6}   "
        f"{'ours/bare':>9} {'ours/mujoco':>11} {'ours/c++':>8}"
    )
    print(head)
    print("-" * len(head))

    def ratio(a: float, b: float | None) -> str:
        return f"{a / b:.2f}x" if b else "n/a"

    def num(x: float | None) -> str:
        return f"{x:.2f}" if x is not None else "n/a"

    for r in rows:
        print(
            f"{r['hand']:<6} {r['dof']:>3} {r['multifinger_us']:>7.2f} "
            f"{r['bare_pinocchio_us']:>8.2f} {num(r['mujoco_us']):>7} {num(r['cpp_us']):>6}   "
            f"{ratio(r['multifinger_us'], r['bare_pinocchio_us']):>9} "
            f"{ratio(r['multifinger_us'], r['mujoco_us']):>11} "
            f"{ratio(r['multifinger_us'], r['cpp_us']):>8}"
        )
    print("goals: ours/mujoco <= 1.3x, ours/c++ <= 5x")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
