"""The allocation's compiled glue (grasp/kernels.py) against its plain-Python definitions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from multifinger.exceptions import InfeasibleGraspError
from multifinger.grasp import QPAllocator
from multifinger.grasp._validation import MIN_NORMAL_LENGTH
from multifinger.grasp.grasp_matrix import grasp_matrix_in_frames
from multifinger.grasp.kernels import frames_matrix, line_direction, line_null_row

coords = st.floats(-0.2, 0.2, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(coords, coords, coords), min_size=1, max_size=6),
    st.data(),
    st.booleans(),
)
def test_frames_matrix_is_the_plain_python_one_bit_for_bit(points, data, torsion):
    n = len(points)
    normals = data.draw(
        st.lists(st.tuples(coords, coords, coords), min_size=n, max_size=n).filter(
            lambda ns: all(np.linalg.norm(v) > 1e-3 for v in ns)
        )
    )
    normals[0] = (0.0, 0.0, -1.0) if data.draw(st.booleans()) else normals[0]  # the -z branch
    center = (0.01, -0.02, 0.03)
    expect, total = grasp_matrix_in_frames(
        [list(p) for p in points], [list(v) for v in normals], center, torsion
    )
    out = np.empty((6, (4 if torsion else 3) * n))
    got_total, bad = frames_matrix(
        np.array(points), np.array(normals), np.array(center), torsion, MIN_NORMAL_LENGTH, out
    )
    assert bad == -1
    assert np.array_equal(out, expect) and got_total == total


def test_frames_matrix_names_a_zero_normal_and_sums_nan():
    out = np.empty((6, 6))
    _, bad = frames_matrix(
        np.zeros((2, 3)), np.array([[0, 0, 1.0], [0, 0, 0]]), np.zeros(3), False, 1e-12, out
    )
    assert bad == 1
    total, bad = frames_matrix(
        np.array([[np.nan, 0, 0], [0, 0, 0]]), np.ones((2, 3)), np.zeros(3), False, 1e-12, out
    )
    assert bad == -1 and not np.isfinite(total)


def _line_reference(points):
    """The plain-Python rule the kernel compiles (qp_allocator._line before it)."""
    pts = points.tolist()
    x0, y0, z0 = pts[0]
    ds = [(x - x0, y - y0, z - z0) for x, y, z in pts[1:]]
    if not ds:
        return 2, None
    f = max(ds, key=lambda d: d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
    scale = f[0] ** 2 + f[1] ** 2 + f[2] ** 2
    if scale == 0.0:
        return 2, None
    for d in ds:
        c = np.cross(f, d)
        if c @ c > 1e-18 * scale * scale:
            return 0, None
    return 1, np.array(f) / np.sqrt(scale)


@pytest.mark.parametrize(
    "points",
    [
        [[0, 0, 0]],
        [[0.1, 0, 0], [0.1, 0, 0]],
        [[0, 0, 0], [0.05, 0, 0], [0.02, 0, 0]],  # on a line
        [[0, 0, 0], [0.05, 0, 0], [0.02, 1e-6, 0]],  # 1 µm off it
        [[0, 0, 0], [0, 0.1, 0], [0, 0, 0.1]],
    ],
)
def test_line_direction_is_the_plain_rule(points):
    points = np.array(points, dtype=float)
    kind, *d = line_direction(points)
    expect, direction = _line_reference(points)
    assert kind == expect
    if direction is not None:
        assert np.allclose(d, direction, atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(st.tuples(coords, coords, coords), st.tuples(coords, coords, coords), st.data())
def test_the_dropped_row_of_a_line_is_the_null_directions_largest(p0, d, data):
    """u = ((p0 - c) x d, d) is orthogonal to the grasp matrix of contacts on the line."""
    d = np.array(d)
    if np.linalg.norm(d) < 1e-3:
        d = np.array([0.0, 0.0, 1.0])
    d /= np.linalg.norm(d)
    center = np.array(data.draw(st.tuples(coords, coords, coords)))
    w = np.array(data.draw(st.lists(coords, min_size=6, max_size=6)))
    points = np.array([p0, np.array(p0) + 0.03 * d])
    u = np.concatenate([np.cross(points[0] - center, d), d])
    u /= np.linalg.norm(u)
    drop, off = line_null_row(points, center, *d, w)
    assert abs(abs(u[drop]) - np.abs(u).max()) <= 1e-15  # the largest (argmax up to a tie)
    assert off == pytest.approx(abs(u @ w), rel=1e-12, abs=1e-15)
    for p in points:  # every unit force at a contact on the line: no component along u
        for f in np.eye(3):
            assert abs(u @ np.concatenate([f, np.cross(p - center, f)])) < 1e-14


def test_an_allocation_through_the_kernels_is_the_minimum_norm_answer():
    """Three contacts on a sphere carrying its weight: symmetric normals, forces sum to m g."""
    angles = np.deg2rad([90.0, 210.0, 330.0])
    normals = np.stack([np.cos(angles), np.zeros(3), np.sin(angles)], axis=1)
    points = 0.025 * normals
    wrench = np.array([0.0, 0.49, 0.0, 0.0, 0.0, 0.0])
    forces = QPAllocator(3, friction=0.6, min_normal_force=0.5).solve(points, -normals, wrench)
    assert np.allclose(forces.sum(axis=0), wrench[:3], atol=1e-9)
    assert np.allclose(np.cross(points, forces).sum(axis=0), 0.0, atol=1e-9)
    pressing = -np.einsum("ij,ij->i", forces, normals)
    assert np.allclose(pressing, 0.5, atol=1e-9)  # the min normal force binds on each
    assert np.allclose(forces[:, 1], 0.49 / 3, atol=1e-9)  # friction shares the weight


def _ring(n, radius, rng):
    """Contact points on a circle about a random centre and their outward normals."""
    angles = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False) + rng.uniform(0, 0.3, n)
    outward = np.stack([np.cos(angles), np.sin(angles), rng.uniform(-0.3, 0.3, n)], axis=1)
    center = rng.uniform(-0.01, 0.01, 3)
    return center + radius * outward, outward, center


@pytest.mark.parametrize("n", [3, 5])
def test_solve_every_is_solve_bit_for_bit_along_a_run(n):
    """The compiled path (qp_rows, DAQP in place, qp_answer) against ``solve``, step by step.

    Two allocators take the same slowly varying problems, so their warm starts
    stay the same; some wrenches are out of reach (the same undiagnosed error,
    the forces untouched), one step has collinear contacts (the checked path).
    """
    rng = np.random.default_rng(n)
    plain = QPAllocator(n, friction=0.5, min_normal_force=0.2, max_normal_force=5.0)
    fast = QPAllocator(n, friction=0.5, min_normal_force=0.2, max_normal_force=5.0)
    points, outward, center = _ring(n, 0.03, rng)
    out = np.full((n, 3), 7.0)
    solved = failed = 0
    for k in range(300):
        points = points + rng.normal(0.0, 2e-4, points.shape)
        wrench = np.concatenate([rng.normal(0.0, 1.0, 3), rng.normal(0.0, 0.01, 3)])
        if k % 50 == 49:
            wrench[2] = 40.0  # more than the normal forces allow
        if k == 120:  # collinear contacts: the checked path reduces the rows
            line = np.outer(np.linspace(-0.02, 0.02, n), [1.0, 0.0, 0.0])
            args = (line, np.tile([0.0, 1.0, 0.0], (n, 1)), np.zeros(6), np.zeros(3))
        else:
            args = (points, outward, wrench, center.copy())
        try:
            expect = plain.solve(args[0], -args[1], args[2], center=args[3], diagnose=False)
        except InfeasibleGraspError:
            before = out.copy()
            with pytest.raises(InfeasibleGraspError, match="found no admissible forces"):
                fast.solve_every(*args, out, diagnose=False)
            assert np.array_equal(out, before)
            failed += 1
            continue
        fast.solve_every(*args, out, diagnose=False)
        assert np.array_equal(out, expect), k
        solved += 1
    assert solved > 250 and failed >= 5
    assert fast.state() == plain.state()  # the same warm starts


def test_solve_every_reaches_daqps_c_solve_and_survives_a_restored_warm_start():
    """The kernel calls DAQP's C solve on the model's workspace (daqp 0.11); after a
    restored warm start (new flag arrays) it goes through the wrapper once, then again
    through the kernel, and every answer stays ``solve``'s."""
    from importlib.metadata import version

    from multifinger.grasp._daqp_direct import CHECKED_VERSION

    rng = np.random.default_rng(7)
    plain = QPAllocator(3, friction=0.6, min_normal_force=0.1, max_normal_force=8.0)
    fast = QPAllocator(3, friction=0.6, min_normal_force=0.1, max_normal_force=8.0)
    points, outward, center = _ring(3, 0.04, rng)
    out = np.zeros((3, 3))
    for k in range(40):
        if k == 20:  # both continue from the same saved warm start
            saved = plain.state()
            plain.restore({})
            fast.restore({})
            plain.restore(saved)
            fast.restore(saved)
        wrench = np.concatenate([rng.normal(0.0, 0.5, 3), rng.normal(0.0, 0.005, 3)])
        expect = plain.solve(points, -outward, wrench, center=center)
        fast.solve_every(points, outward, wrench, center, out)
        assert np.array_equal(out, expect), k
    if version("daqp") == CHECKED_VERSION:
        assert fast._backend.direct(fast._all, 6) is not None


def test_a_pickled_allocator_binds_its_compiled_solve_again():
    """The kernel's arguments hold this process's solver addresses: not pickled."""
    import pickle

    rng = np.random.default_rng(3)
    alloc = QPAllocator(3, friction=0.5, min_normal_force=0.1)
    points, outward, center = _ring(3, 0.03, rng)
    wrench = np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
    out, again = np.zeros((3, 3)), np.zeros((3, 3))
    for _ in range(3):
        alloc.solve_every(points, outward, wrench, center, out)
    copy = pickle.loads(pickle.dumps(alloc))
    assert copy._every_bound is None
    for _ in range(3):
        copy.solve_every(points, outward, wrench, center, again)
    fresh = QPAllocator(3, friction=0.5, min_normal_force=0.1)  # cold, as the copy's solver
    for _ in range(3):
        expect = fresh.solve(points, -outward, wrench, center=center)
    assert np.array_equal(again, expect)
