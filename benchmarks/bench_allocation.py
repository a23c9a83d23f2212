"""Cost of one contact-force allocation in a 1 kHz loop, per QP backend, with ratios to a baseline.

A 0.3 kg object is held by 2, 3 or 5 fingertips while gravity turns slowly
(0.5 rad/s about a tilted axis, as for a hand that reorients) and the contact
points wobble by ±0.1 mm at 1.5 Hz: a sequence of slowly varying feasible
problems, 1 ms apart. Friction 0.8 with 8-facet inscribed pyramids, normal
forces in [1, 30] N. For each backend of :class:`multifinger.grasp.QPAllocator`
(one persistent allocator per run, as a controller would hold it) and for
:class:`multifinger.grasp.PinvAllocator`, we time every call and report the
median and 99th percentile [µs], the failures (InfeasibleGraspError, or an
answer that :meth:`check` rejects) over all steps, and the median as a ratio
to the baseline of the same run: ``np.linalg.lstsq`` on the grasp matrix
(built with ``grasp_matrix``) for the same step.

Machines are shared and noisy: only the ratios measured in the same run are
meaningful. The garbage collector is paused during the timed loops.

Run (about 1.5 minutes; --quick about 10 s):
    python benchmarks/bench_allocation.py [--steps N] [--quick] [--json OUT]
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from multifinger.exceptions import InfeasibleGraspError
from multifinger.grasp import PinvAllocator, QPAllocator, grasp_matrix, installed_solvers

MASS = 0.3  # [kg]
G = 9.81  # [m/s^2]
MU = 0.8
FACETS = 8
F_MIN, F_MAX = 1.0, 30.0  # [N]
RADIUS = 0.04  # [m]


def grasp(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Contact points on a sphere of radius RADIUS and their inward normals."""
    if n == 2:
        u = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    else:
        ang = 2 * np.pi * np.arange(n) / n
        z = 0.3 * np.cos(2 * ang) if n > 3 else np.zeros(n)
        u = np.c_[np.cos(ang) * np.sqrt(1 - z**2), np.sin(ang) * np.sqrt(1 - z**2), z]
    return RADIUS * u, -u


def sequence(n: int, steps: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(points, normals, wrench) of each 1 ms step."""
    p0, normals = grasp(n)
    axis = np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2])
    out = []
    for step in range(steps):
        t = step * 1e-3
        angle = 0.5 * t
        down = np.array([0.0, 0.0, -1.0])  # gravity rotated about `axis` (Rodrigues)
        down = (
            down * math.cos(angle)
            + np.cross(axis, down) * math.sin(angle)
            + axis * (axis @ down) * (1 - math.cos(angle))
        )
        wobble = 1e-4 * np.sin(2 * np.pi * 1.5 * t + np.arange(n))[:, None] * (-normals)
        points = p0 + wobble
        wrench = np.r_[-MASS * G * down, 0.0, 0.0, 0.0]  # support the weight at the centre
        if n > 2:
            wrench[3:] = 0.01 * math.sin(2 * np.pi * 0.2 * t) * axis  # and a small torque
        out.append((points, normals, wrench))
    return out


def run(solve, check, problems) -> dict:
    """Time each call [µs]; count failures."""
    times = np.empty(len(problems))
    failures = 0
    clock = time.perf_counter_ns
    gc.disable()
    try:
        for i, (p, n, w) in enumerate(problems):
            t0 = clock()
            try:
                f = solve(p, n, w)
            except InfeasibleGraspError:
                f = None
            times[i] = (clock() - t0) * 1e-3
            if f is None or (check is not None and not check(p, n, f, w).ok):
                failures += 1
    finally:
        gc.enable()
    return {"p50_us": float(np.median(times)), "p99_us": float(np.percentile(times, 99)),
            "failures": failures}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10_000, help="1 ms steps per run")
    parser.add_argument("--quick", action="store_true", help="1000 steps, for a smoke test")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers here")
    args = parser.parse_args(argv)
    steps = 1000 if args.quick else args.steps
    solvers = installed_solvers()
    rows = []
    for n in (2, 3, 5):
        problems = sequence(n, steps)

        def lstsq(p, _n, w):
            return np.linalg.lstsq(grasp_matrix(p), w, rcond=None)[0]

        base = run(lstsq, None, problems)
        row = {"contacts": n, "lstsq": base}
        for name in solvers:
            alloc = QPAllocator(n, friction=MU, facets=FACETS, min_normal_force=F_MIN,
                                max_normal_force=F_MAX, solver=name)  # fmt: skip
            row[name] = run(alloc.solve, alloc.check, problems)
        pinv = PinvAllocator(n, friction=MU, facets=FACETS, min_normal_force=F_MIN,
                             max_normal_force=F_MAX)  # fmt: skip
        row["pinv"] = run(pinv.solve, pinv.check, problems)
        rows.append(row)
    names = [*solvers, "pinv"]
    print(
        f"µs per allocation (median / p99), failures over {steps} slowly varying 1 ms steps; "
        f"x = median / median of lstsq(G, w) in the same run; "
        f"{platform.processor() or platform.machine()}"
    )
    head = f"{'backend':<10}" + "".join(f"{str(r['contacts']) + ' contacts':>30}" for r in rows)
    print(head)
    print("-" * len(head))
    for name in ["lstsq", *names]:
        cells = []
        for r in rows:
            c = r[name]
            ratio = c["p50_us"] / r["lstsq"]["p50_us"]
            cells.append(
                f"{c['p50_us']:7.1f} / {c['p99_us']:7.1f} {ratio:5.1f}x {c['failures']:4d}"
            )
        print(f"{name:<10}" + "".join(f"{cell:>30}" for cell in cells))
    print("(pinv does not enforce friction: its failures are answers outside the cone or bounds)")
    print("goals: p50 <= 50 µs at 3 contacts, <= 100 µs at 5; p99 <= 500 µs; 0 failures")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
