"""Grasp analysis against independent truths.

* contact frames: orthonormal, right-handed, normal as third column, smooth;
* the grasp matrix against sums of forces and cross products written here;
* friction margins against the cone written with angles;
* rank 5 for two contacts (and any collinear set), with the line named;
* Ferrari–Canny ε against linear programs that shoot rays from the origin to
  the boundary of the wrench hull (no convex hull involved), 0 without force
  closure; force closure decided by LP agrees with ε > 0;
* every invalid argument raises ArgumentError naming it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from multifinger.exceptions import ArgumentError
from multifinger.grasp import (
    analyze_grasp,
    contact_frames,
    ferrari_canny,
    friction_margin,
    grasp_matrix,
    min_singular_value,
    pyramid_edges,
    pyramid_facets,
)
from multifinger.grasp.quality import primitive_wrenches


def sphere_grasp(n: int, radius: float = 0.04, tilt: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """N contacts spread around a sphere at the origin, normals pointing to its centre."""
    ang = 2.0 * np.pi * np.arange(n) / n
    z = np.sin(tilt * np.cos(3.0 * ang + 0.4))  # not all in one plane
    u = np.c_[np.cos(ang) * np.sqrt(1 - z**2), np.sin(ang) * np.sqrt(1 - z**2), z]
    return radius * u, -u


# ---------------------------------------------------------------- contact frames
def test_contact_frames_are_rotations_with_the_normal_last(rng: np.random.Generator) -> None:
    normals = rng.normal(size=(200, 3)) * rng.uniform(0.1, 10.0, (200, 1))
    normals[:4] = [[0, 0, 1], [0, 0, -1], [1, 0, 0], [0, 0, -3]]
    frames = contact_frames(normals)
    unit = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    assert np.allclose(frames.transpose(0, 2, 1) @ frames, np.eye(3), atol=1e-14)
    assert np.allclose(np.linalg.det(frames), 1.0, atol=1e-14)
    assert np.allclose(frames[:, :, 2], unit, atol=1e-15)
    assert np.array_equal(contact_frames(normals), frames)  # deterministic
    assert np.array_equal(frames[0], np.eye(3))  # n = e_z: the hand frame itself


def test_contact_frames_are_smooth_away_from_the_pole(rng: np.random.Generator) -> None:
    # a normal moving 1e-4 rad per step (a 1 kHz loop) along a random great circle
    for _ in range(20):
        a, b = np.linalg.qr(rng.normal(size=(3, 2)))[0].T
        t = np.arange(0, 2 * np.pi, 1e-4)
        path = np.cos(t)[:, None] * a + np.sin(t)[:, None] * b
        keep = path[:, 2] > -0.9  # stay away from n = -e_z
        frames = contact_frames(path)
        jump = np.linalg.norm(np.diff(frames, axis=0), axis=(1, 2))[keep[1:] & keep[:-1]]
        # the frame moves at most ~ |dn| / (1 + z) per step: bounded by 1e-4 * 20
        assert jump.max() < 2e-3


def test_contact_frames_near_the_pole_do_not_lose_digits() -> None:
    frames = contact_frames([[1e-9, 0, -1], [0, 1e-9, -1], [0, 0, -1], [1e-6, 2e-6, -1]])
    assert np.allclose(frames.transpose(0, 2, 1) @ frames, np.eye(3), atol=1e-12)
    # the pole's frame is the limit along the y axis
    assert np.allclose(frames[2], frames[1], atol=1e-8)


def test_contact_frames_next_to_the_pole_stay_finite_in_every_implementation() -> None:
    """x^2 + y^2 ~ 1e-310 (hypothesis found (0, 1.95e-156, -0.125)): a = (1-z)/s overflowed."""
    from multifinger.grasp.grasp_matrix import grasp_matrix_in_frames
    from multifinger.grasp.kernels import frames_matrix

    normals = [[0.0, 1.9466681869887686e-156, -0.125], [3e-160, -2e-155, -1.0], [0, 0, -1.0]]
    frames = contact_frames(normals)
    assert np.isfinite(frames).all()
    assert np.allclose(frames.transpose(0, 2, 1) @ frames, np.eye(3), atol=1e-14)
    assert np.array_equal(frames[0, :, :2], frames[2, :, :2])  # the pole's tangents
    points = np.zeros((3, 3))
    expect, _ = grasp_matrix_in_frames(points.tolist(), normals, [0.0, 0.0, 0.0], False)
    out = np.empty((6, 9))
    frames_matrix(points, np.array(normals), np.zeros(3), False, 1e-12, out)
    assert np.isfinite(expect).all() and np.array_equal(out, expect)
    for i in range(3):  # the first three rows: the frames (t1, t2, n)
        assert np.array_equal(out[:3, 3 * i : 3 * i + 3], frames[i])


# ---------------------------------------------------------------- grasp matrix
def test_grasp_matrix_is_force_sum_and_torque(rng: np.random.Generator) -> None:
    for n in (1, 2, 3, 5):
        p = rng.normal(size=(n, 3))
        f = rng.normal(size=(n, 3))
        c = rng.normal(size=3)
        w = grasp_matrix(p, c) @ f.ravel()
        assert np.allclose(w[:3], f.sum(axis=0), atol=1e-14)
        torque = sum(np.cross(p[i] - c, f[i]) for i in range(n))
        assert np.allclose(w[3:], torque, atol=1e-13)
        assert np.array_equal(grasp_matrix(p), grasp_matrix(p, np.zeros(3)))


def test_rank_five_for_two_contacts_names_the_line() -> None:
    p = np.array([[-0.03, 0.01, 0.02], [0.05, 0.01, 0.02]])
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    a = analyze_grasp(p, n, 0.8)
    assert a.rank == 5
    assert not a.force_closure and a.epsilon == 0.0
    assert a.sigma_min < 1e-12
    assert len(a.unresistable) == 1
    assert a.unresistable[0].startswith("torque about the line through contacts 0 and 1")
    assert "direction (1, 0, 0)" in a.unresistable[0] or "direction (-1, " in a.unresistable[0]
    # the null direction: orthogonal to every column of G, i.e. a torque about that line
    u = a.null_directions
    assert u.shape == (1, 6)
    assert np.abs(u @ grasp_matrix(p)).max() < 1e-12
    # a pure torque about the x axis through the contacts, taken about the origin:
    # moment m about the line through p0 along x is (f, tau) = (0, m e_x) and
    # u . (0, e_x) != 0, while a force along x is producible
    assert abs(u[0, 3]) > 0.5 and abs(u[0, 0]) < 1e-12


def test_three_collinear_contacts_have_rank_five_and_one_point_rank_three() -> None:
    p = np.array([[0.0, 0.0, 0.0], [0.01, 0.02, 0.0], [0.03, 0.06, 0.0]])
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    a = analyze_grasp(p, n, 0.5)
    assert a.rank == 5
    assert "contacts 0, 1 and 2" in a.unresistable[0]
    single = analyze_grasp(p[:1], n[:1], 0.5)
    assert single.rank == 3 and single.null_directions.shape == (3, 6)
    assert single.unresistable[0].startswith("any torque about the point of contact 0")


# ---------------------------------------------------------------- friction margin
def test_friction_margin_against_angles(rng: np.random.Generator) -> None:
    n = rng.normal(size=(50, 3))
    f = rng.normal(size=(50, 3)) * 3.0
    mu = rng.uniform(0.0, 1.5, 50)
    unit = n / np.linalg.norm(n, axis=1, keepdims=True)
    fn = (f * unit).sum(axis=1)
    ft = np.linalg.norm(f - fn[:, None] * unit, axis=1)
    assert np.allclose(friction_margin(n, f, mu), mu * fn - ft, atol=1e-13)
    theta = np.arccos(np.clip(fn / np.linalg.norm(f, axis=1), -1, 1))
    expected = np.sin(np.arctan(mu) - theta)
    assert np.allclose(friction_margin(n, f, mu, normalized=True), expected, atol=1e-12)
    assert friction_margin([[0, 0, 1]], [[0, 0, 0]], 0.5, normalized=True)[0] == 0.0


# ---------------------------------------------------------------- pyramid
@pytest.mark.parametrize("k", [3, 4, 8, 13])
def test_inscribed_pyramid_edges_lie_on_the_cone_and_facets(k: int) -> None:
    mu = 0.7
    edges, facets = pyramid_edges(mu, k), pyramid_facets(mu, k)
    assert np.allclose(np.linalg.norm(edges[:, :2], axis=1), mu * edges[:, 2])  # on the cone
    rows = facets @ edges.T  # (facet, edge)
    assert rows.max() < 1e-14  # every edge inside every facet
    for j in range(k):  # facet j passes through edges j and j+1
        assert abs(rows[j, j]) < 1e-14 and abs(rows[j, (j + 1) % k]) < 1e-14


# ---------------------------------------------------------------- Ferrari-Canny
def ray_distance(wrenches: np.ndarray, u: np.ndarray) -> float:
    """Largest t with t u in conv(wrenches), by linear programming."""
    m = wrenches.shape[0]
    c = np.zeros(m + 1)
    c[-1] = -1.0
    a_eq = np.vstack([np.hstack([wrenches.T, -u[:, None]]), np.r_[np.ones(m), 0.0]])
    b_eq = np.r_[np.zeros(6), 1.0]
    res = linprog(c, A_eq=a_eq, b_eq=b_eq, bounds=[(0, None)] * (m + 1), method="highs")
    assert res.status == 0
    return float(res.x[-1])


@pytest.mark.parametrize("n", [3, 4])
def test_ferrari_canny_is_the_smallest_ray_distance(n: int, rng: np.random.Generator) -> None:
    p, nr = sphere_grasp(n)
    mu, k = 0.6, 6
    eps = ferrari_canny(p, nr, mu, facets=k)
    assert eps > 0.0
    w = primitive_wrenches(p, nr, np.full(n, mu), k, np.zeros(3), 0.04)
    # the ball of radius eps is inside the hull: every ray reaches at least eps
    dirs = rng.normal(size=(200, 6))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dists = np.array([ray_distance(w, d) for d in dirs])
    assert dists.min() >= eps * (1 - 1e-9)
    # and it is reached: along the normal of the nearest hull facet (only the direction
    # comes from a hull; the distance along it is the LP's)
    from scipy.spatial import ConvexHull

    eq = ConvexHull(w).equations
    nearest = eq[np.argmin(-eq[:, -1]), :6]
    assert ray_distance(w, nearest) == pytest.approx(eps, rel=1e-7)


def test_ferrari_canny_scaling_and_zero_without_closure() -> None:
    p, n = sphere_grasp(3)
    # the default torque length makes eps independent of the grasp's size
    assert ferrari_canny(10 * p, n, 0.5) == pytest.approx(ferrari_canny(p, n, 0.5), rel=1e-9)
    assert ferrari_canny(p, n, 0.0) == 0.0  # frictionless, 3 contacts
    assert ferrari_canny(p[:2], n[:2], 1.0) == 0.0  # rank 5
    same_side = np.tile([0.0, 0.0, 1.0], (3, 1))
    assert ferrari_canny(p, same_side, 0.5) == 0.0  # all pushing up: cannot pull down


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(2, 5),
    mu=st.floats(0.0, 1.2),
    seed=st.integers(0, 2**31),
)
def test_force_closure_by_lp_agrees_with_epsilon(n: int, mu: float, seed: int) -> None:
    r = np.random.default_rng(seed)
    p = r.normal(size=(n, 3)) * 0.03
    nr = -p + r.normal(size=(n, 3)) * 0.01
    a = analyze_grasp(p, nr, mu, facets=6)
    assert a.force_closure == (a.epsilon > 1e-9)
    assert a.force_closure == (not a.unresistable)
    assert a.rank == (5 if n == 2 else 6)


def test_min_singular_value_of_two_opposed_contacts_is_zero_three_positive() -> None:
    p, _ = sphere_grasp(3)
    assert min_singular_value(p[:2]) < 1e-12
    # raw G of three contacts in a plane at radius r: sigma_6 = r * sqrt(3/2) for torques
    flat = 0.04 * np.array([[math.cos(a), math.sin(a), 0.0] for a in 2 * np.pi * np.arange(3) / 3])
    s = np.linalg.svd(grasp_matrix(flat), compute_uv=False)[5]
    assert s == pytest.approx(0.04 * math.sqrt(1.5), rel=1e-12)
    assert min_singular_value(flat, length=1.0) == pytest.approx(s, rel=1e-12)
    assert min_singular_value(flat) == pytest.approx(s / 0.04, rel=1e-12)


# ---------------------------------------------------------------- invalid arguments
P2 = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]
N2 = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: analyze_grasp(P2, [[1, 0, 0], [0, 0, 0]], 0.5), r"normals\[1\] = \[0\.0, 0\.0"),
        (lambda: analyze_grasp(P2, N2, -0.1), r"friction = .*mu >= 0"),
        (lambda: analyze_grasp(P2, N2, 0.5, facets=2), r"facets = 2 is invalid: an integer >= 3"),
        (lambda: analyze_grasp(P2, N2, [0.5, 0.5, 0.5]), r"friction = .*2 coefficients"),
        (lambda: analyze_grasp([[0, 0]], N2, 0.5), r"points = .*\(N, 3\) array"),
        (lambda: analyze_grasp(P2, [[np.nan, 0, 0], [1, 0, 0]], 0.5), r"normals = .*NaN"),
        (lambda: grasp_matrix(P2, center=[0, 0]), r"center = .*3-vector"),
        (lambda: ferrari_canny(P2, N2, 0.5, length=0.0), r"length = 0\.0 is invalid"),
        (lambda: contact_frames(np.zeros((1, 3))), r"normals\[0\] = .*nonzero"),
    ],
)
def test_invalid_arguments_name_the_argument(call, match: str) -> None:
    with pytest.raises(ArgumentError, match=match):
        call()
