"""Cost of the free-object physics, as ratios against a baseline of the same run.

Times (µs per call, best of several repeats):

* ``pin.aba`` on the object's free-flyer model (baseline: one Pinocchio call);
* ``a + b`` on two (3,) arrays (baseline: one small numpy operation; a
  Python step costs about this times the number of numpy calls it makes);
* ``FreeBody.step``: one body in free flight (momentum update, exp-map
  midpoint rotation);
* ``CoulombContact.forces`` on 8 points (4 sticking, 4 open);
* ``ObjectScene.step``: one box resting on the ground (8 corners, gravity,
  stick-slip friction), the 1 kHz loop's physics; target < 20 µs;
* ``ObjectScene.step`` with a sliding box, and with three objects;
* ``RigidObject.sphere_contact`` of 3 fingertips against a box;
* issue 17's box case: a 100 g, 5 cm box resting on a 20° incline (μ = 0.5,
  eight corner contacts, 1000 N/m and 5 N s/m per corner), one
  ``ObjectScene.step`` per 1 ms, beside ``mj_step`` on the same box and plane
  (elliptic cone, impratio 10, dt = 1 ms) when MuJoCo is installed. Goal:
  ours <= 3x MuJoCo's step.

Machines are shared and noisy: every case is timed once per round, over
``--repeats`` rounds, and the best round kept; only the ratios measured in one
run mean anything.

Run:
    python benchmarks/bench_objects.py [--calls N] [--repeats R] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from multifinger.contact import CoulombContact
from multifinger.objects import BodyState, Box, Cylinder, FreeBody, Ground, ObjectScene, Sphere

DT = 1e-3
CUBE = Box(0.094, (0.065, 0.065, 0.065))  # the TriFinger cube


def mean_us(fn, calls: int) -> float:
    """Mean wall time of ``calls`` calls of ``fn`` [µs]."""
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls * 1e6


def cases(calls: int):
    """(name, callable) of every timed case, set up and warmed up."""
    model = CUBE.pinocchio_model(np.array([0.0, 0.0, -9.81]))
    data = model.createData()
    q = pin.randomConfiguration(model, -np.ones(7), np.ones(7))
    v, tau = np.full(6, 0.3), np.zeros(6)
    yield "pin.aba (baseline)", lambda: pin.aba(model, data, q, v, tau)
    a, b = np.ones(3), np.ones(3)
    yield "numpy a + b on (3,) (one small op)", lambda: a + b

    body = FreeBody(CUBE, BodyState(angular_velocity=(3.0, 0.2, 5.0)), (0.0, 0.0, 0.0))
    yield "FreeBody.step", lambda: body.step(DT)

    law = CoulombContact(1000.0, 5.0, 0.5)
    depth = np.array([1e-4, -0.06] * 4)
    normal = np.tile([0.0, 0.0, 1.0], (8, 1))
    rel = np.full((8, 3), 1e-6)
    slip = np.zeros((8, 3))
    yield "CoulombContact.forces, 8 points", lambda: law.forces(depth, normal, rel, slip, DT)

    ground = Ground((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.5, 1000.0, 5.0)
    rest = ObjectScene([CUBE], ground, (0.0, 0.0, -9.81))
    rest.reset([BodyState((0.0, 0.0, 0.0324))])
    for _ in range(500):
        rest.step(DT)
    yield "ObjectScene.step, box resting", lambda: rest.step(DT)

    tilt = math.radians(35.0)
    slope = Ground((0.0, 0.0, 0.0), (0.0, -math.sin(tilt), math.cos(tilt)), 0.3, 1000.0, 5.0)
    slide = ObjectScene([CUBE], slope, (0.0, 0.0, -9.81))
    rotation = pin.exp3(np.array([tilt, 0.0, 0.0]))
    slide.reset([BodyState.from_pose(rotation @ np.array([0.0, 0.0, 0.0324]), rotation)])
    yield "ObjectScene.step, box sliding", lambda: slide.step(DT)

    three = ObjectScene(
        [CUBE, Sphere(0.05, 0.03), Cylinder(0.1, 0.03, 0.08)], ground, (0.0, 0.0, -9.81)
    )
    three.reset(
        [
            BodyState((0.0, 0.0, 0.0324)),
            BodyState((0.2, 0.0, 0.0299)),
            BodyState((-0.2, 0.0, 0.0399)),
        ]
    )
    yield "ObjectScene.step, box + sphere + cylinder", lambda: three.step(DT)

    yield from incline_box()

    tips = np.array([[0.04, 0.0, 0.01], [-0.03, 0.02, 0.0], [0.0, -0.04, 0.04]])
    position, eye = np.zeros(3), np.eye(3)
    yield "Box.sphere_contact, 3 tips", lambda: CUBE.sphere_contact(position, eye, tips, 0.01)


INCLINE = math.radians(20.0)
BOX100 = Box(0.1, (0.05, 0.05, 0.05))


def incline_box():
    """The 100 g box resting on a 20° incline: our scene's step and MuJoCo's, settled 0.5 s."""
    normal = (0.0, -math.sin(INCLINE), math.cos(INCLINE))
    slope = Ground((0.0, 0.0, 0.0), normal, 0.5, 1000.0, 5.0)
    scene = ObjectScene([BOX100], slope, (0.0, 0.0, -9.81))
    rotation = pin.exp3(np.array([INCLINE, 0.0, 0.0]))
    scene.reset([BodyState.from_pose(rotation @ np.array([0.0, 0.0, 0.0249]), rotation)])
    for _ in range(500):
        scene.step(DT)
    yield "ObjectScene.step, 100 g box on a 20° incline", lambda: scene.step(DT)
    try:
        import mujoco
    except ImportError:
        return
    half = 0.025
    xml = f"""<mujoco><option timestep="{DT}" cone="elliptic" impratio="10"/>
      <worldbody><geom type="plane" size="1 1 0.1" euler="{math.degrees(INCLINE)} 0 0"
        friction="0.5 0.005 0.0001"/>
      <body pos="0 {-math.sin(INCLINE) * half:.6f} {math.cos(INCLINE) * half:.6f}"
        euler="{math.degrees(INCLINE)} 0 0"><freejoint/>
        <geom type="box" size="{half} {half} {half}" mass="0.1" friction="0.5 0.005 0.0001"/>
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    for _ in range(500):
        mujoco.mj_step(model, data)
    yield "mj_step, the same box on the same incline", lambda: mujoco.mj_step(model, data)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    timed = list(cases(args.calls))
    best = [math.inf] * len(timed)
    for _ in range(args.repeats):  # rounds over every case: load changes hit them all alike
        for i, (_, fn) in enumerate(timed):
            best[i] = min(best[i], mean_us(fn, args.calls))
    aba, op = best[0], best[1]
    rows = [
        {"case": name, "us": us, "x_aba": us / aba, "x_numpy_op": us / op}
        for (name, _), us in zip(timed, best)
    ]
    print(f"{'case':45s} {'µs/call':>9s} {'× aba':>7s} {'× op':>7s}")
    for row in rows:
        print(f"{row['case']:45s} {row['us']:9.2f} {row['x_aba']:7.1f} {row['x_numpy_op']:7.1f}")
    names = [row["case"] for row in rows]
    if "mj_step, the same box on the same incline" in names:
        ours = rows[names.index("ObjectScene.step, 100 g box on a 20° incline")]["us"]
        theirs = rows[names.index("mj_step, the same box on the same incline")]["us"]
        verdict = "met" if ours / theirs <= 3.0 else "not met"
        print(f"box on the incline: ours / mj_step = {ours / theirs:.2f}x (goal <= 3x: {verdict})")
    if args.json is not None:
        info = {"python": platform.python_version(), "pinocchio": pin.__version__}
        args.json.write_text(json.dumps({"machine": info, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
