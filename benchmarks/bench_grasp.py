"""Cost of one simulated grasp step (free object, frictional contacts, force allocation).

For the built-in grasp scenarios ``pinch-hold`` (2 fingers, a box),
``tripod-hold`` (3 fingers, a 50 g sphere held against gravity, a 0.3 N push
at 1 s, a 2 cm lift from 2 to 3 s) and ``five-finger-hold`` (5 fingers, a
box), at dt = 1 ms with the plant substeps each scenario chooses (1 for
tripod-hold, 2 for the others), we time, in µs per 1 ms control step and in
the same run:

* ``ours+alloc``: our :class:`~multifinger.simulation.Simulator` with the
  scenario's :class:`~multifinger.control.GraspController` (object PD, QP
  force allocation, the hand controller), the whole run (reference and IK
  precomputation in ``bind`` included);
* ``ours plain``: the same scene with the plain hand controller
  (``dataclasses.replace(sc, grasp=None)``; nothing holds the object, so it
  falls out of the hand and the later steps have no touching contact);
* ``mujoco``: MuJoCo as the plant with the same Python controller
  (:class:`~multifinger.crosscheck.MujocoGrasp`, the loop of
  ``docs/crosscheck.md``: 4 MuJoCo steps of 0.25 ms per control step);
* ``bare pin``: the Pinocchio calls our step makes, back to back in a Python
  loop: per substep ``computeJointJacobians``, ``updateFramePlacements``, one
  ``getFrameJacobian`` per tip and ``aba``, plus one ``rnea`` per control step.

Each figure is the best of ``--repeats`` runs; machines are shared and noisy,
so only the ratios measured in the same run mean anything. Goal: the 3-finger
grasp step (``tripod-hold``) with allocation <= 1.5x the MuJoCo loop.

``--profile`` also runs our grasp step once under cProfile and prints where
the time goes (allocation, the world's compiled kernels, kinematics, aba, IK
in bind, ...).

``mj_step`` is MuJoCo's physics alone: the time inside ``mujoco.mj_step``
while the ``mujoco`` loop runs (issue 17's reference: our grasp step with
allocation <= 3x it for tripod-hold, <= 4x for pinch-hold and
five-finger-hold).

Run:
    python benchmarks/bench_grasp.py [--quick] [--steps N] [--repeats R] [--profile]
        [--json OUT]
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import platform
import pstats
import time
from pathlib import Path

import pinocchio as pin

from multifinger.scenarios import scenario

GOAL = 1.5  # ours+alloc / mujoco
#: Issue 17's goals: ours+alloc / the time inside mj_step on the same grasp.
PHYSICS_GOALS = {"tripod-hold": 3.0, "pinch-hold": 4.0, "five-finger-hold": 4.0}


def ours_loop(sc, steps: int):
    sim, q0 = sc.build()
    duration = (steps - 1) * sc.dt
    return lambda: sim.run(duration, q0)


def mujoco_loop(sc, steps: int):
    try:
        from multifinger.crosscheck import MujocoGrasp

        grasp = MujocoGrasp(sc)
    except Exception as e:  # MuJoCo missing or refusing the scene
        print(f"mujoco: n/a ({e})")
        return None
    duration = (steps - 1) * sc.dt
    return lambda: grasp.run(duration)


def mujoco_physics(sc, steps: int, repeats: int) -> float | None:
    """Time inside ``mj_step`` per control step [µs] while the cross-check runs (best of R).

    :class:`~multifinger.crosscheck.MujocoGrasp` looks ``mujoco.mj_step`` up
    when a run starts, so the run is timed with it replaced by a wrapper
    that sums ``perf_counter_ns`` around each call: MuJoCo's physics alone
    (4 steps of 0.25 ms per control step with the hand, the object and the
    contacts), without the Python controller both engines share.
    """
    try:
        from multifinger.crosscheck import MujocoGrasp

        grasp = MujocoGrasp(sc)
    except Exception:  # MuJoCo missing or refusing the scene
        return None
    mujoco = grasp.mujoco
    inner, clock = mujoco.mj_step, time.perf_counter_ns
    spent = [0]

    def timed(*args):
        t0 = clock()
        inner(*args)
        spent[0] += clock() - t0

    best = float("inf")
    mujoco.mj_step = timed
    try:
        for _ in range(repeats):
            spent[0] = 0
            grasp.run((steps - 1) * sc.dt)
            best = min(best, spent[0] / 1e3 / steps)
    finally:
        mujoco.mj_step = inner
    return best


def bare_loop(sc, steps: int):
    sim, q0 = sc.build()
    hand = sim.plant
    m, d = hand.model, hand.data
    q, v, tau = q0.copy(), q0 * 0.0 + 0.1, q0 * 0.0
    fids, substeps = hand.tip_frame_ids, sim.substeps
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def loop() -> None:
        for _ in range(steps):
            pin.rnea(m, d, q, v, tau)
            for _ in range(substeps):
                pin.computeJointJacobians(m, d, q)
                pin.updateFramePlacements(m, d)
                for f in fids:
                    pin.getFrameJacobian(m, d, f, rf)
                pin.aba(m, d, q, v, tau)

    return loop


def interleaved(loops: dict[str, object], repeats: int, steps: int) -> dict[str, float | None]:
    """Best wall time per step [µs] of each loop, the loops taking turns in every repeat.

    Taking turns puts every column under the same load when the machine is shared.
    """
    best: dict[str, float | None] = {
        k: (None if f is None else float("inf")) for k, f in loops.items()
    }
    for _ in range(repeats):
        for name, fn in loops.items():
            if fn is None:
                continue
            t0 = time.perf_counter()
            fn()  # type: ignore[operator]
            best[name] = min(best[name], time.perf_counter() - t0)  # type: ignore[type-var]
    return {k: (None if b is None else b / steps * 1e6) for k, b in best.items()}


#: Profile categories: (label, file suffix, function name); the cumulative
#: time of each. They nest as indented.
CATEGORIES = (
    ("world contact kernel (per substep)", "simulation/object_world.py", "kernel@contact"),
    ("  compiled tip_contacts", "objects/kernels.py", "tip_contacts"),
    ("world advance kernel (per substep)", "simulation/object_world.py", "kernel@advance"),
    ("  compiled world_advance", "objects/kernels.py", "world_advance"),
    ("grasp controller kernel (per step)", "control/grasp_controller.py", "kernel"),
    ("  allocation (QPAllocator.solve)", "grasp/qp_allocator.py", "solve"),
    ("    of which the daqp solve", "grasp/_qp_backends.py", "solve"),
    ("  np.cross in the object PD", "numpy/_core/numeric.py", "cross"),
    ("  hand controller kernel", "control/hand_controller.py", "kernel"),
    ("    rnea (pin.rnea)", "bench_grasp.py", "_profiled_rnea"),
    ("hand kinematics (kinematics_kernel)", "model/hand_model.py", "kernel"),
    ("aba (pin.aba)", "bench_grasp.py", "_profiled_aba"),
    ("IK in bind (GraspController.follow)", "control/grasp_controller.py", "follow"),
)


_ABA, _RNEA = pin.aba, pin.rnea


def _profiled_aba(*args):
    return _ABA(*args)


def _profiled_rnea(*args):
    return _RNEA(*args)


def profile(sc, steps: int) -> list[dict[str, object]]:
    """Our grasp run under cProfile: seconds and share per category.

    Pinocchio's functions are Boost.Python objects, which cProfile does not
    time on their own: ``pin.aba`` and ``pin.rnea`` are wrapped in Python
    functions for the profiled run (the simulator and the controller look
    them up when they bind).
    """
    pin.aba, pin.rnea = _profiled_aba, _profiled_rnea
    try:
        return _profile(sc, steps)
    finally:
        pin.aba, pin.rnea = _ABA, _RNEA


def _profile(sc, steps: int) -> list[dict[str, object]]:
    sim, q0 = sc.build()
    duration = (steps - 1) * sc.dt
    t0 = time.perf_counter()
    sim.run(duration, q0)
    plain = time.perf_counter() - t0
    prof = cProfile.Profile()
    prof.enable()
    sim.run(duration, q0)
    prof.disable()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = sum(tt for (_, _, tt, _, _) in stats.values())
    # the two kernels of object_world.py: tell them apart by line number
    world_lines = sorted(
        line
        for (file, line, name) in stats
        if file.endswith("simulation/object_world.py") and name == "kernel"
    )
    rows = []
    for label, suffix, name in CATEGORIES:
        func, _, which = name.partition("@")
        seconds = 0.0
        for (file, line, fname), (_, _, _, ct, _) in stats.items():
            if fname != func or not file.endswith(suffix):
                continue
            if which and line != (world_lines[0] if which == "contact" else world_lines[-1]):
                continue
            seconds += ct
        rows.append({"part": label, "seconds": seconds, "share": seconds / total})
    rows.append({"part": "total under cProfile", "seconds": total, "share": 1.0})
    rows.append({"part": "total without cProfile", "seconds": plain, "share": plain / total})
    return rows


def per_call_us(fn, n: int = 2000) -> float:
    """Median-of-5 wall time of one call of ``fn`` [µs]."""
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - t0) / n * 1e6)
    return sorted(runs)[2]


def breakdown(sc) -> list[dict[str, object]]:
    """µs per control step of each part of our grasp step, timed alone at a held state.

    The parts are called with the buffers of a run stopped at t = 0.5 s (the
    sphere held); per control step the world kernels, the kinematics and ABA
    run ``substeps`` times, the controller once, and the IK of ``bind`` runs
    once per step in which the object's target moves (2000 of the 4001).
    """
    import numpy as np

    sim, q0 = sc.build()
    sim.reset(q0)
    sim.record(500)
    world, ctrl, plant = sim.world, sim.controller, sim.plant
    io, sub, h = world.io, sim.substeps, sc.dt / sim.substeps
    tips = np.zeros((3, plant.n_fingers, 3))
    kin = plant.kinematics_kernel(tips)
    q, v = sim.state.q, sim.state.v
    kin(q, v)
    force = np.zeros((plant.n_fingers, 3))
    contact = world.contact_kernel(tips[0], tips[1], force, h)
    advance = world.advance_kernel(h, force)
    contact()
    slip = world.slip.copy()
    rel = tips[1] - io.velocity
    obj, law, radius = world.object, world.law, world.tip_radius
    alloc = ctrl.allocator
    active = io.depth > 0.0
    wrench = np.concatenate([-world.object.mass * world.scene.gravity, np.zeros(3)])  # hold it
    omega, spin = np.array([0.01, 0.02, 0.03]), np.array([1e-7, 2e-7, 3e-7])
    m, d = plant.model, plant.data
    tau = np.zeros(plant.nq)
    # the IK of bind: the GraspController's follow over the lift (2 s to 3 s)
    from multifinger.control.controller import ControlPlan
    from multifinger.trajectory import fingertip_reference

    t = np.arange(4001) * sc.dt
    q_d, v_d, a_d = sim.reference.sample(t)
    x_d, xd_d = fingertip_reference(plant, sim.reference, t)
    plan = ControlPlan(t, q_d, v_d, a_d, x_d, xd_d)
    p_d, pv_d, pa_d = ctrl.target.sample(t)
    moving = int((np.abs(p_d - ctrl.target.position).max(axis=1) > 0).sum())
    t0 = time.perf_counter()
    ctrl.follow(plan, p_d, pv_d, pa_d)
    follow_us = (time.perf_counter() - t0) * 1e6
    # timed first: the advance timed below moves the object away from the fingertips
    alloc_us = per_call_us(
        lambda: alloc.solve(
            io.contact_points, -io.contact_normals, wrench, center=io.position, active=active
        )
    )
    parts = [
        ("world contact kernel", per_call_us(contact), sub),
        (
            "  numpy sphere_contact (not in the step)",
            per_call_us(lambda: obj.sphere_contact(io.position, io.rotation, tips[0], radius)),
            sub,
        ),
        (
            "  numpy law .forces (not in the step)",
            per_call_us(lambda: law.forces(io.depth, io.contact_normals, rel, slip, h)),
            sub,
        ),
        ("world advance kernel (compiled scene step)", per_call_us(advance), sub),
        ("hand kinematics (kinematics_kernel)", per_call_us(lambda: kin(q, v)), sub),
        ("aba", per_call_us(lambda: pin.aba(m, d, q, v, tau)), sub),
        ("allocation (QPAllocator.solve)", alloc_us, 1),
        ("np.cross(omega, spin) in the object PD", per_call_us(lambda: np.cross(omega, spin)), 1),
        ("rnea (hand controller)", per_call_us(lambda: pin.rnea(m, d, q, v, tau)), 1),
        ("IK in bind (follow), per moving step", follow_us / moving, moving / len(t)),
    ]
    return [
        {"part": name, "us_per_call": us, "calls_per_step": n, "us_per_step": us * n}
        for name, us, n in parts
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=None, help="control steps (default 4001)")
    parser.add_argument("--repeats", type=int, default=None, help="best of R (default 3)")
    parser.add_argument("--quick", action="store_true", help="1000 steps, best of 2")
    parser.add_argument("--profile", action="store_true", help="also profile our grasp step")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    parser.add_argument(
        "--scenarios",
        default="pinch-hold,tripod-hold,five-finger-hold",
        help="comma-separated built-in grasp scenarios",
    )
    args = parser.parse_args(argv)
    steps = args.steps or (1000 if args.quick else 4001)  # 4001: the whole 4 s scenario
    repeats = args.repeats or (2 if args.quick else 3)
    names = args.scenarios.split(",")
    rows = []
    for name in names:
        sc = scenario(name)
        plain = dataclasses.replace(sc, grasp=None)
        times = interleaved(
            {
                "ours_alloc_us": ours_loop(sc, steps),
                "ours_plain_us": ours_loop(plain, steps),
                "mujoco_us": mujoco_loop(sc, steps),
                "bare_pinocchio_us": bare_loop(sc, steps),
            },
            repeats,
            steps,
        )
        rows.append(
            {
                "scenario": sc.name,
                "fingers": sc.build()[0].plant.n_fingers,
                "steps": steps,
                "repeats": repeats,
                "substeps": sc.build()[0].substeps,
                **times,
                "mujoco_physics_us": mujoco_physics(sc, steps, repeats),
            }
        )
    print(
        f"µs per simulated 1 ms step (best of {repeats}, {steps} steps); "
        f"{platform.processor() or platform.machine()}"
    )
    head = (
        f"{'scenario':<17} {'ours+alloc':>10} {'ours plain':>10} {'mujoco':>8} {'mj_step':>8}"
        f" {'bare pin':>8}   {'alloc/mujoco':>12} {'alloc/mj_step':>13} {'alloc/bare':>10}"
        f" {'plain/bare':>10}"
    )
    print(head)
    print("-" * len(head))

    def ratio(a: float, b: float | None) -> str:
        return f"{a / b:.2f}x" if b else "n/a"

    for row in rows:
        mj, phys = row["mujoco_us"], row["mujoco_physics_us"]
        print(
            f"{row['scenario']:<17} {row['ours_alloc_us']:>10.1f} {row['ours_plain_us']:>10.1f} "
            f"{(f'{mj:.1f}' if mj else 'n/a'):>8} {(f'{phys:.1f}' if phys else 'n/a'):>8} "
            f"{row['bare_pinocchio_us']:>8.1f}   "
            f"{ratio(row['ours_alloc_us'], mj):>12} "
            f"{ratio(row['ours_alloc_us'], phys):>13} "
            f"{ratio(row['ours_alloc_us'], row['bare_pinocchio_us']):>10} "
            f"{ratio(row['ours_plain_us'], row['bare_pinocchio_us']):>10}"
        )
    tripod = next((r for r in rows if r["scenario"] == "tripod-hold"), None)
    if tripod is not None:
        mj = tripod["mujoco_us"]
        verdict = "met" if mj and tripod["ours_alloc_us"] / mj <= GOAL else "not met"
        print(f"goal: tripod-hold ours+alloc <= {GOAL}x the MuJoCo loop: {verdict}")
    for row in rows:  # issue 17: against MuJoCo's physics alone
        limit = PHYSICS_GOALS.get(row["scenario"])
        phys = row["mujoco_physics_us"]
        if limit is not None and phys:
            met = "met" if row["ours_alloc_us"] / phys <= limit else "not met"
            print(f"goal: {row['scenario']} ours+alloc <= {limit:g}x mj_step alone: {met}")
    sc = scenario("tripod-hold")
    out: dict[str, object] = {"rows": rows}
    if args.profile:
        rows = profile(sc, steps)
        print(f"\nwhere our grasp step goes (cProfile, {steps} steps; share of the profiled total)")
        for r in rows:
            print(f"{r['part']:<40} {r['seconds']:>8.3f} s {100 * r['share']:>6.1f} %")
        out["profile"] = rows
    if args.profile:
        rows = breakdown(sc)
        print("\nthe same parts timed alone (no profiler), per 1 ms control step")
        for r in rows:
            print(
                f"{r['part']:<48} {r['us_per_call']:>8.2f} µs x {r['calls_per_step']:<5.3g}"
                f" = {r['us_per_step']:>7.1f} µs"
            )
        out["breakdown"] = rows
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
