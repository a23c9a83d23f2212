"""Pose goals: the SE(3) minimum-jerk profile and a grasp that tracks an orientation waypoint."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conftest import symmetric_tripod
from multifinger.cli import main
from multifinger.control.grasp_controller import rolling_levers
from multifinger.control.object_trajectory import ObjectTrajectory, ObjectWaypoint
from multifinger.exceptions import SpecError
from multifinger.scenarios import scenario

DATA = Path(__file__).resolve().parents[1] / "src" / "multifinger" / "scenarios" / "data"

START = Rotation.from_euler("xyz", [0.3, -0.2, 1.0])


def turning() -> ObjectTrajectory:
    """Three moves: position + rpy turn, a hold (no orientation), a quaternion turn of 150 deg."""
    return ObjectTrajectory(
        [0.0, 0.0, 0.0],
        START.as_matrix(),
        [
            ObjectWaypoint(2.0, (0.0, 0.0, 0.1), 1.0, rpy=(0.5, 0.4, -2.0)),
            ObjectWaypoint(3.0, (0.0, 0.05, 0.1), 0.5),
            ObjectWaypoint(
                4.5,
                (0.0, 0.0, 0.0),
                1.0,
                orientation=tuple(Rotation.from_rotvec([0, 0, 2.6]).as_quat()),
            ),
        ],
    )


def relative_rotvec(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """log(a b^T) for stacks of rotations (K, 3, 3), world axes."""
    return Rotation.from_matrix(a @ np.transpose(b, (0, 2, 1))).as_rotvec()


def test_angular_velocity_and_acceleration_are_the_derivatives_of_the_rotations() -> None:
    traj = turning()
    t = np.linspace(0.0, 5.0, 2001)
    h = 1e-5  # [s]
    rot, omega, alpha = traj.sample_orientation(t)
    ahead, omega_ahead, _ = traj.sample_orientation(t + h)
    behind, omega_behind, _ = traj.sample_orientation(t - h)
    # omega (world axes): R(t + h) R(t - h)^T = exp(2 h [omega]) + O(h^3)
    fd_omega = relative_rotvec(ahead, behind) / (2 * h)
    assert np.abs(omega).max() > 1.0  # the test checks motion, not zeros
    np.testing.assert_allclose(fd_omega, omega, atol=1e-6)
    # (the jerk jumps at each move's ends: there the difference is O(h) off)
    np.testing.assert_allclose((omega_ahead - omega_behind) / (2 * h), alpha, atol=1e-3)
    # the rotations are proper (orthonormal, det 1)
    np.testing.assert_allclose(
        rot @ np.transpose(rot, (0, 2, 1)), np.broadcast_to(np.eye(3), rot.shape), atol=1e-12
    )


def test_position_velocity_and_acceleration_are_derivatives() -> None:
    traj = turning()
    t = np.linspace(0.0, 5.0, 2001)
    h = 1e-5
    _, vel, acc = traj.sample(t)
    np.testing.assert_allclose(
        (traj.sample(t + h)[0] - traj.sample(t - h)[0]) / (2 * h), vel, atol=1e-7
    )
    np.testing.assert_allclose(
        (traj.sample(t + h)[1] - traj.sample(t - h)[1]) / (2 * h), acc, atol=1e-4
    )


def test_slerp_endpoints_hold_and_rest_at_every_waypoint() -> None:
    traj = turning()
    goals = [
        Rotation.from_euler("xyz", [0.5, 0.4, -2.0]).as_matrix(),
        Rotation.from_euler("xyz", [0.5, 0.4, -2.0]).as_matrix(),  # held
        Rotation.from_rotvec([0, 0, 2.6]).as_matrix(),
    ]
    starts = [START.as_matrix(), goals[0], goals[1]]
    for w, start, goal in zip(traj.waypoints, starts, goals, strict=True):
        at = np.array([w.time - w.duration, w.time])
        rot, omega, alpha = traj.sample_orientation(at)
        np.testing.assert_allclose(rot[0], start, atol=1e-12)
        np.testing.assert_allclose(rot[1], goal, atol=1e-12)
        assert np.abs(omega).max() == 0.0 and np.abs(alpha).max() == 0.0
        # just inside the move (s = 1e-4): velocity O(s^2), acceleration O(s)
        inside = traj.sample_orientation(np.array([w.time - w.duration + 1e-4, w.time - 1e-4]))
        assert np.abs(inside[1]).max() < 1e-5 and np.abs(inside[2]).max() < 0.05
    # before the first move: the start exactly; after the last: its goal
    rot, _, _ = traj.sample_orientation(np.array([0.0, 0.5, 9.0]))
    np.testing.assert_array_equal(rot[0], START.as_matrix())
    np.testing.assert_allclose(rot[2], goals[2], atol=1e-12)
    np.testing.assert_allclose(traj.final_rotation(), goals[2], atol=1e-12)


def test_each_move_turns_about_one_constant_axis_the_shortest_way() -> None:
    traj = turning()
    w = traj.waypoints[2]
    t = np.linspace(w.time - w.duration, w.time, 201)[1:-1]
    rot, omega, alpha = traj.sample_orientation(t)
    start = Rotation.from_euler("xyz", [0.5, 0.4, -2.0]).as_matrix()
    turned = relative_rotvec(rot, np.broadcast_to(start, rot.shape))
    total = Rotation.from_matrix(
        Rotation.from_rotvec([0, 0, 2.6]).as_matrix() @ start.T
    ).as_rotvec()
    axis = total / np.linalg.norm(total)
    assert np.linalg.norm(total) <= math.pi
    for vec in (turned, omega, alpha[np.abs(alpha).max(axis=1) > 1e-9]):
        along = vec @ axis
        np.testing.assert_allclose(vec, along[:, None] * axis, atol=1e-9)
    # the angle turned is theta * sigma(s): monotone, half way at the middle
    angle = turned @ axis
    assert np.all(np.diff(angle) > 0)
    mid = traj.sample_orientation(np.array([w.time - w.duration / 2]))
    half = relative_rotvec(mid[0], start[None]) @ axis
    assert half[0] == pytest.approx(np.linalg.norm(total) / 2, abs=1e-12)
    # peak speed of minimum jerk: 15/8 theta / d, at the middle
    assert mid[1][0] @ axis == pytest.approx(15 / 8 * np.linalg.norm(total) / w.duration, rel=1e-12)


def test_a_quarter_turn_by_hand() -> None:
    """90 deg about z over 1 s: at s = 0.25, sigma = 0.103515625 and sigma' = 1.0546875."""
    traj = ObjectTrajectory(
        [0, 0, 0], np.eye(3), [ObjectWaypoint(1.0, (0, 0, 0), 1.0, rpy=(0, 0, math.pi / 2))]
    )
    rot, omega, alpha = traj.sample_orientation(np.array([0.25]))
    yaw = math.pi / 2 * 0.103515625
    np.testing.assert_allclose(rot[0], Rotation.from_euler("z", yaw).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(omega[0], [0, 0, math.pi / 2 * 1.0546875], atol=1e-15)
    np.testing.assert_allclose(
        alpha[0], [0, 0, math.pi / 2 * 5.625], atol=1e-14
    )  # 60s-180s^2+120s^3


def test_rpy_and_quaternion_give_the_same_goal() -> None:
    rpy = (0.2, -0.7, 2.1)
    q = Rotation.from_euler("xyz", rpy).as_quat()
    a = ObjectWaypoint(1.0, (0, 0, 0), rpy=rpy).rotation
    b = ObjectWaypoint(1.0, (0, 0, 0), orientation=tuple(-q)).rotation  # -q is the same rotation
    np.testing.assert_allclose(a, b, atol=1e-12)
    # the URDF convention R = Rz(yaw) Ry(pitch) Rx(roll)
    r, p, y = rpy
    np.testing.assert_allclose(
        a,
        Rotation.from_rotvec([0, 0, y]).as_matrix()
        @ Rotation.from_rotvec([0, p, 0]).as_matrix()
        @ Rotation.from_rotvec([r, 0, 0]).as_matrix(),
        atol=1e-12,
    )


def test_without_orientations_the_start_is_held_exactly() -> None:
    traj = ObjectTrajectory([0, 0, 0], START.as_matrix(), [ObjectWaypoint(1.0, (0, 0, 0.1))])
    assert not traj.rotates
    t = np.linspace(0, 2, 11)
    rot, omega, alpha = traj.sample_orientation(t)
    np.testing.assert_array_equal(rot, np.broadcast_to(START.as_matrix(), rot.shape))
    assert not omega.any() and not alpha.any()
    np.testing.assert_array_equal(traj.rotations(t)[3], traj.rotation)


@pytest.mark.parametrize(
    ("kwargs", "field", "message"),
    [
        ({"orientation": (0, 0, 0, 1), "rpy": (0, 0, 0)}, "rpy", "not both"),
        ({"orientation": (0, 0, 0, 2)}, "orientation", "unit quaternion"),
        ({"orientation": (0, 0, 1)}, "orientation", "4 numbers"),
        ({"rpy": (0, float("nan"), 0)}, r"rpy\[1\]", ""),
    ],
)
def test_bad_orientations_name_the_field(kwargs, field, message) -> None:
    with pytest.raises(SpecError, match=rf"^{field} = .*{message}"):
        ObjectWaypoint(1.0, (0, 0, 0), **kwargs)


def test_a_scenario_file_error_names_the_waypoint_field() -> None:
    bad = [{"time": 0.5, "position": [0.0, 0.17, -0.035], "orientation": [0, 0, 0.5, 0.5]}]
    with pytest.raises(SpecError, match=r"grasp\.waypoints\[0\]\.orientation = .*norm is 0\.707"):
        scenario("tripod-hold", {"grasp.waypoints": bad})


def test_the_cli_refuses_a_waypoint_with_two_orientations_in_one_line(tmp_path, capsys) -> None:
    text = (DATA / "trifinger-yaw.toml").read_text()
    bad = text.replace(
        "rpy = [0.0, 0.0, 0.4363323129985824]", "rpy = [0, 0, 0.4]\norientation = [0, 0, 0, 1]"
    )
    assert bad != text
    path = tmp_path / "two.toml"
    path.write_text(bad)
    out = tmp_path / "out"
    code = main(["simulate", str(path), "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == "" and not out.exists()
    (line,) = captured.err.splitlines()
    assert f"{path}:" in line and "grasp.waypoints[0].rpy" in line and "not both" in line


def test_a_held_sphere_turns_with_an_orientation_waypoint() -> None:
    """tripod-hold turns its sphere 15 deg about the hand's z axis in 0.35 s and tracks it.

    With the symmetric hand-computed grasp (conftest.TRIPOD_SYMMETRIC_Q0), for
    which the numbers below were measured; the grasp tripod-hold synthesizes
    ends 0.30 deg off with kr = 1000 (1.15 deg with kr = 100).

    The ``three`` hand's fingertips are soft under the joint PD (0-2 N/m), so the
    object's orientation is held mostly by the allocated forces: the default
    kr = 100 leaves 0.77 deg, kr = 1000 (kw = 60, about critical) 0.14 deg.
    """
    goal = Rotation.from_rotvec([0.0, 0.0, math.radians(15.0)])
    waypoint = {
        "time": 0.45,
        "position": [0.0, 0.17, -0.035],
        "duration": 0.35,
        "orientation": goal.as_quat().tolist(),
    }
    sc = symmetric_tripod(
        {
            "duration": 0.55,
            "disturbance": [],
            "grasp.waypoints": [waypoint],
            "grasp.kr": 1000.0,
            "grasp.kw": 60.0,
        },
    )
    result = sc.run()
    summary = sc.summary(result)
    final = Rotation.from_quat(result.objects.quaternion[-1])
    # it turned (from the identity) and ended on the goal
    assert final.magnitude() == pytest.approx(math.radians(15.0), abs=math.radians(0.2))
    assert (goal * final.inv()).magnitude() < math.radians(0.3)
    assert summary["object"]["final_orientation_error_deg"] < 0.3
    assert summary["object"]["max_orientation_error_deg"] < 0.5  # along the way, vs R_d(t)
    assert summary["object"]["max_position_error_mm"] < 1.0
    assert summary["object"]["verdict"] == "held"
    assert result.metadata["allocation"]["failures"] == 0


def test_turned_is_the_integral_of_the_angular_velocity_in_the_start_axes() -> None:
    traj = turning()
    t = np.linspace(0.0, 5.0, 20001)
    rot, omega, _ = traj.sample_orientation(t)
    relative = rot @ traj.rotation.T
    body_rate = np.einsum("kji,kj->ki", relative, omega)  # Delta R^T omega
    # trapezoidal integral against the closed form
    integral = np.concatenate(
        [np.zeros((1, 3)), np.cumsum((body_rate[1:] + body_rate[:-1]) / 2 * np.diff(t)[:, None], 0)]
    )
    np.testing.assert_allclose(traj.turned(t), integral, atol=1e-6)


def test_rolling_levers_are_consistent_with_their_rates_and_roll_without_slipping() -> None:
    traj = turning()
    t = np.linspace(1.0, 4.6, 721)
    h = 1e-5
    rng = np.random.default_rng(0)
    offsets = rng.normal(size=(1, 3, 3)) * 0.03
    normals = rng.normal(size=(1, 3, 3))
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    radii = np.array([0.0, 0.005, 0.0095])

    def levers(times: np.ndarray):
        rot, omega, alpha = traj.sample_orientation(times)
        relative = rot @ traj.rotation.T
        k = len(times)
        return rolling_levers(
            relative,
            traj.turned(times),
            omega,
            alpha,
            np.broadcast_to(offsets, (k, 3, 3)),
            np.broadcast_to(normals, (k, 3, 3)),
            radii,
        ), (relative, omega)

    (lever, rate, curve), (relative, omega) = levers(t)
    (ahead, rate_ahead, _), _ = levers(t + h)
    (behind, rate_behind, _), _ = levers(t - h)
    assert np.abs(rate).max() > 0.05
    np.testing.assert_allclose((ahead - behind) / (2 * h), rate, atol=1e-7)
    np.testing.assert_allclose((rate_ahead - rate_behind) / (2 * h), curve, atol=1e-4)
    # r = 0: the rigid motion; r > 0: the centre moves with the object's material contact
    # point c - r n (no slip), the lever staying r off the rotated contact normal
    np.testing.assert_allclose(lever[:, 0], np.einsum("kij,j->ki", relative, offsets[0, 0]))
    n = np.einsum("kij,nj->kni", relative, normals[0])
    contact = lever - radii[None, :, None] * n
    np.testing.assert_allclose(rate, np.cross(omega[:, None, :], contact), atol=1e-12)


@pytest.mark.slow  # 4 s of TriFinger simulated: about 1 s of CPU (warm numba cache)
def test_trifinger_lifts_and_turns_the_cube_to_its_pose_goal() -> None:
    """trifinger-yaw: 5 cm up and 25 deg about the vertical, within the torque limit."""
    sc = scenario("trifinger-yaw")
    result = sc.run()
    summary = sc.summary(result)
    final = Rotation.from_quat(result.objects.quaternion[-1])
    goal = Rotation.from_euler("z", 25.0, degrees=True)
    assert final.as_euler("xyz", degrees=True)[2] == pytest.approx(25.0, abs=1.0)
    assert math.degrees((goal * final.inv()).magnitude()) < 1.0
    assert summary["object"]["final_orientation_error_deg"] < 1.0
    assert summary["object"]["max_orientation_error_deg"] < 1.5  # against R_d(t) all along
    assert summary["object"]["final_position_error_mm"] < 2.0  # the RRC success radius is 20
    assert summary["object"]["verdict"] == "held"
    assert summary["torque"]["max_abs_Nm"] <= 0.396
    assert result.metadata["allocation"]["failures"] == 0


def test_a_turning_grasp_run_in_chunks_equals_the_whole_run() -> None:
    """The rolled fingertip references and their IK chain continue across blocks, bit for bit."""
    turn = Rotation.from_rotvec([0.0, 0.0, 0.2]).as_quat().tolist()
    sc = scenario(
        "tripod-hold",
        {
            "duration": 0.2,
            "disturbance": [],
            "grasp.waypoints": [
                {
                    "time": 0.3,
                    "position": [0.0, 0.172, -0.035],
                    "duration": 0.28,
                    "orientation": turn,
                }
            ],
        },
    )
    sim, q0 = sc.build()
    whole = sim.run(sc.duration, q0)
    sim.reset(q0)
    sizes = [1, 36, 100]
    parts = [sim.record(k) for k in sizes] + [sim.record(len(whole.t) - sum(sizes))]
    for name in ("q", "tau", "q_ref", "tip_ref"):
        joined = np.concatenate([getattr(p, name) for p in parts])
        assert np.array_equal(joined, getattr(whole, name)), name
    joined = np.concatenate([p.objects.quaternion for p in parts])
    assert np.array_equal(joined, whole.objects.quaternion)
    assert Rotation.from_quat(whole.objects.quaternion[-1]).magnitude() > 0.05  # it turned
