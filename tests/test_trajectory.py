"""Joint trajectories and fingertip goals against independent truths.

* central finite differences of ``sample`` for every analytic derivative;
* the quintic's boundary conditions, monotonicity and peak speed 15/8 Δ/T;
* the explicit sine formula, evaluated with ``math`` one joint at a time;
* forward kinematics (Pinocchio) for every inverse-kinematics goal, and a
  closed-form two-link solve for the "keep θ3" rule.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from multifinger.exceptions import (
    ModelError,
    MultifingerError,
    ShapeError,
    SpecError,
    UnreachableTargetError,
)
from multifinger.model import HandModel
from multifinger.spec import preset
from multifinger.trajectory import (
    JointTrajectory,
    PointToPoint,
    Sine,
    Step,
    fingertip_reference,
    joint_goal_for_tips,
    tip_point_to_point,
    tip_step,
)
from multifinger.urdf import urdf_string

TEST2_START = (0.135, 0.1, -0.025)  # Section 4.2, finger 1 stretched [m]
TEST2_TARGET = (0.115, 0.1537, -0.025)  # Section 4.2 [m]
H = 1e-5  # finite-difference step [s]


@pytest.fixture(scope="module")
def three_model() -> HandModel:
    return HandModel.from_spec(preset("three"))


def central_difference(traj: JointTrajectory, t: np.ndarray, which: int) -> np.ndarray:
    """d/dt of output ``which`` of ``sample`` by a central difference."""
    plus = traj.sample(t + H)[which]
    minus = traj.sample(t - H)[which]
    return (plus - minus) / (2 * H)


TRAJECTORIES = {
    "paper_sine": Sine.uniform(6, 0.2, math.pi),
    "sine": Sine((0.1, -0.3, 0.5), 2.5, offset=(0.2, 0.0, -1.0), phase=0.7),
    "step": Step((0.0, 0.1), (math.radians(20), -0.4), time=0.5),
    "point_to_point": PointToPoint(
        (0.0, 1.0, -0.5), (0.8, 0.2, -0.5), start_time=0.3, duration=1.7
    ),
}


# ---------------------------------------------------------------- shared behaviour
@pytest.mark.parametrize("name", TRAJECTORIES)
def test_derivatives_match_finite_differences(name: str, rng) -> None:
    traj = TRAJECTORIES[name]
    t = rng.uniform(-1.0, 3.0, 200)
    if isinstance(traj, Step):
        t = t[np.abs(t - traj.time) > 10 * H]  # the jump itself has no derivative
    _, qd, qdd = traj.sample(t)
    scale_v = max(1.0, float(np.abs(qd).max()))
    scale_a = max(1.0, float(np.abs(qdd).max()))
    np.testing.assert_allclose(central_difference(traj, t, 0), qd, atol=1e-7 * scale_v)
    np.testing.assert_allclose(central_difference(traj, t, 1), qdd, atol=1e-6 * scale_a)


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_shapes_and_at_equals_sample_row(name: str) -> None:
    traj = TRAJECTORIES[name]
    n = traj.n_joints
    t = np.linspace(-0.5, 2.5, 13)
    out = traj.sample(t)
    for a in out:
        assert a.shape == (t.size, n)
    for k in (0, 4, 7, 12):
        for row, single in zip(out, traj.at(float(t[k]))):
            assert single.shape == (n,)
            np.testing.assert_array_equal(single, row[k])
    for a in traj.sample(np.array([])):
        assert a.shape == (0, n)


def test_base_class_is_abstract() -> None:
    with pytest.raises(TypeError):
        JointTrajectory()  # type: ignore[abstract]


@pytest.mark.parametrize("name", TRAJECTORIES)
def test_trajectories_are_frozen(name: str) -> None:
    traj = TRAJECTORIES[name]
    field = next(iter(traj.__dataclass_fields__))
    with pytest.raises(AttributeError):
        setattr(traj, field, None)


# ---------------------------------------------------------------- Sine
def test_sine_equals_the_formula() -> None:
    a, w, c, p = (0.1, -0.3, 0.5), 2.5, (0.2, 0.0, -1.0), 0.7
    traj = Sine(a, w, offset=c, phase=p)
    t = np.linspace(-2.0, 5.0, 57)
    q, qd, qdd = traj.sample(t)
    for k, tk in enumerate(t):
        for j in range(3):
            assert q[k, j] == pytest.approx(c[j] + a[j] * math.sin(w * tk + p), abs=1e-15)
            assert qd[k, j] == pytest.approx(a[j] * w * math.cos(w * tk + p), abs=1e-14)
            assert qdd[k, j] == pytest.approx(-a[j] * w * w * math.sin(w * tk + p), abs=1e-14)


def test_paper_sine_is_0p2_sin_pi_t() -> None:
    traj = Sine.uniform(6, 0.2, math.pi)
    assert traj.n_joints == 6
    assert traj.offset == (0.0,) * 6
    assert traj.phase == 0.0
    q, qd, _ = traj.sample(np.array([0.0, 0.5, 1.0, 1.5]))
    np.testing.assert_allclose(q[:, 0], [0.0, 0.2, 0.0, -0.2], atol=1e-15)
    np.testing.assert_allclose(qd[0], 0.2 * math.pi)
    assert np.all(q == q[:, :1])  # the same on all joints


def test_sine_offset_none_means_zeros() -> None:
    assert Sine((0.1, 0.2), 1.0).offset == (0.0, 0.0)
    assert Sine(np.array([0.1, 0.2]), 1.0).amplitude == (0.1, 0.2)


# ---------------------------------------------------------------- Step
def test_step_switches_at_time() -> None:
    q0, q1, ts = (0.0, 0.1), (math.radians(20), -0.4), 0.5
    traj = Step(q0, q1, ts)
    t = np.array([-1.0, np.nextafter(ts, -np.inf), ts, np.nextafter(ts, np.inf), 3.0])
    q, qd, qdd = traj.sample(t)
    np.testing.assert_array_equal(q, [q0, q0, q1, q1, q1])
    assert not qd.any() and not qdd.any()
    np.testing.assert_array_equal(Step(q0, q1).at(0.0)[0], q1)  # default time 0


# ---------------------------------------------------------------- PointToPoint
def test_quintic_boundary_conditions() -> None:
    q0, q1, t0, T = np.array([0.0, 1.0, -0.5]), np.array([0.8, 0.2, -0.5]), 0.3, 1.7
    traj = PointToPoint(tuple(q0), tuple(q1), start_time=t0, duration=T)
    assert traj.end_time == pytest.approx(t0 + T)
    for t, expected in ((t0, q0), (t0 + T, q1)):
        q, qd, qdd = traj.at(t)
        np.testing.assert_allclose(q, expected, atol=1e-15)
        np.testing.assert_allclose(qd, 0.0, atol=1e-15)
        np.testing.assert_allclose(qdd, 0.0, atol=1e-15)
    # Holding before and after.
    q, qd, qdd = traj.sample(np.array([-5.0, t0 - 1e-9, t0 + T + 1e-9, 50.0]))
    np.testing.assert_array_equal(q, [q0, q0, q1, q1])
    assert not qd.any() and not qdd.any()
    # Half way: the quintic is symmetric.
    np.testing.assert_allclose(traj.at(t0 + T / 2)[0], (q0 + q1) / 2, atol=1e-15)


@pytest.mark.parametrize(("delta", "duration"), [(0.35, 1.0), (-1.2, 0.25), (3.0, 7.0)])
def test_quintic_scalar_is_monotone_with_peak_speed_15_over_8(
    delta: float, duration: float
) -> None:
    traj = PointToPoint((0.4,), (0.4 + delta,), duration=duration)
    t = np.linspace(-0.1 * duration, 1.1 * duration, 20001)
    q, qd, _ = traj.sample(t)
    steps = np.diff(q[:, 0]) * math.copysign(1.0, delta)
    assert np.all(steps >= 0.0)
    assert np.all(qd[:, 0] * math.copysign(1.0, delta) >= 0.0)
    peak = 15.0 / 8.0 * abs(delta) / duration
    assert np.abs(qd).max() == pytest.approx(peak, rel=1e-12)
    assert abs(traj.at(duration / 2)[1][0]) == pytest.approx(peak, rel=1e-14)


def test_point_to_point_times_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        PointToPoint((0.0,), (1.0,), 0.0, 1.0)  # type: ignore[misc]


# ---------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Sine((0.1, 0.2), 1.0, offset=(0.0,)), r"offset .* must have 2 entries"),
        (lambda: Sine((), 1.0), r"amplitude .* at least one"),
        (lambda: Sine((0.1,), 0.0), r"angular_frequency = 0.0 .* must be > 0"),
        (lambda: Sine((0.1,), -math.pi), r"angular_frequency .* must be > 0"),
        (lambda: Sine((0.1, math.nan), 1.0), r"amplitude\[1\] = nan .* finite"),
        (lambda: Sine((0.1,), 1.0, phase=math.inf), r"phase = inf .* finite"),
        (lambda: Sine("ab", 1.0), r"amplitude = 'ab' .* list of numbers"),
        (lambda: Sine.uniform(0, 0.2, 1.0), r"n = 0 .* positive integer"),
        (lambda: Sine.uniform(2.5, 0.2, 1.0), r"n = 2.5 .* positive integer"),
        (lambda: Step((0.0, 0.0), (1.0,)), r"final = \(1.0,\) .* must have 2 entries"),
        (lambda: Step((0.0,), (1.0,), time=math.nan), r"time = nan .* finite"),
        (lambda: PointToPoint((0.0,), (1.0, 2.0), duration=1.0), r"final .* 1 entries"),
        (lambda: PointToPoint((0.0,), (1.0,), duration=-1.0), r"duration = -1.0 .* > 0"),
        (lambda: PointToPoint((0.0,), (1.0,), duration=0.0), r"duration = 0.0 .* > 0"),
        (lambda: PointToPoint((0.0,), (1.0,), duration=1.0, start_time=-math.inf), "start_time"),
        (lambda: PointToPoint((0.0,), (np.inf,), duration=1.0), r"final\[0\] = inf"),
    ],
)
def test_bad_parameters_raise_spec_errors(make, match: str) -> None:
    with pytest.raises(SpecError, match=match):
        make()


@pytest.mark.parametrize("name", TRAJECTORIES)
@pytest.mark.parametrize(
    ("t", "match"),
    [
        (np.array([0.0, np.nan]), r"t = \[nan\] .* finite"),
        (np.array([np.inf]), r"t = \[inf\] .* finite"),
        (np.zeros((2, 2)), r"shape \(2, 2\).* 1-D"),
        (0.5, r"shape \(\).*use at\(\)"),
        ("0.5", r"1-D array of times"),
        (["a"], r"1-D array of times"),
    ],
)
def test_bad_times_raise(name: str, t, match: str) -> None:
    with pytest.raises(SpecError, match=match):
        TRAJECTORIES[name].sample(t)


def test_bad_time_for_at_raises() -> None:
    with pytest.raises(SpecError, match=r"t = nan .* finite"):
        TRAJECTORIES["sine"].at(math.nan)


def test_errors_are_package_errors() -> None:
    with pytest.raises(MultifingerError):
        PointToPoint((0.0,), (1.0,), duration=-2.0)


# ---------------------------------------------------------------- joint goals from tips
def two_link_keep_theta3(
    model: HandModel, finger: int, target, theta3: float, q_start: np.ndarray | None = None
) -> np.ndarray:
    """Independent truth: with θ3 fixed, L2 and L3 form one rigid link.

    The rigid link from the PIP joint to the tip has length |L2 + L3 e^{iθ3}|
    and makes the angle β = arg(L2 + L3 e^{iθ3}) with phalanx 2. A two-link
    solve gives θ2' = ±acos(...) and θ2 = θ2' − β; of the candidates with
    θ2 >= 0 (elbow down) the one nearest ``q_start`` (default: the first) is
    returned.
    """
    f = model.spec.fingers[finger]
    x, y, _ = f.base_rotation().T @ (np.asarray(target) - np.asarray(f.base_position))
    L1, L2, L3 = f.lengths
    link = complex(L2, 0.0) + L3 * complex(math.cos(theta3), math.sin(theta3))
    L23, beta = abs(link), math.atan2(link.imag, link.real)
    c = (x * x + y * y - L1 * L1 - L23 * L23) / (2 * L1 * L23)
    candidates = []
    for t2p in (math.acos(c), -math.acos(c)):
        t1 = math.atan2(y, x) - math.atan2(L23 * math.sin(t2p), L1 + L23 * math.cos(t2p))
        t1 = math.remainder(t1, 2 * math.pi)
        if t2p - beta >= 0.0:
            candidates.append(np.array([t1, t2p - beta, theta3]))
    if q_start is None:
        return candidates[0]
    return min(candidates, key=lambda q: float(np.sum((q - q_start) ** 2)))


def test_paper_test2_keeps_theta3_zero(paper_model: HandModel) -> None:
    q_start = np.zeros(6)
    np.testing.assert_allclose(paper_model.fingertip_positions(q_start)[0], TEST2_START, atol=1e-15)
    q = joint_goal_for_tips(paper_model, {0: TEST2_TARGET}, q_start)
    np.testing.assert_allclose(np.degrees(q[:3]), [18.35, 31.05, 0.0], atol=0.01)
    assert abs(q[2]) < 1e-12
    np.testing.assert_allclose(
        q[:3], two_link_keep_theta3(paper_model, 0, TEST2_TARGET, 0.0), atol=1e-12
    )
    np.testing.assert_allclose(paper_model.fingertip_positions(q)[0], TEST2_TARGET, atol=1e-12)
    np.testing.assert_array_equal(q[3:], q_start[3:])  # finger 2 not listed: unchanged


def test_keep_theta3_rule_against_the_two_link_solve(paper_model: HandModel, rng) -> None:
    for _ in range(25):
        q_true = np.concatenate(
            [
                [rng.uniform(-0.6, 0.9), rng.uniform(0.2, 1.4), rng.uniform(-0.8, 1.2)]
                for _ in range(2)
            ]
        )
        tips = paper_model.fingertip_positions(q_true)
        q_start = q_true + rng.uniform(-0.5, 0.5, 6)
        q_start[[2, 5]] = q_true[[2, 5]]  # same distal angles as the truth
        q = joint_goal_for_tips(paper_model, {0: tips[0], 1: tips[1]}, q_start)
        np.testing.assert_allclose(paper_model.fingertip_positions(q), tips, atol=1e-12)
        np.testing.assert_allclose(q[[2, 5]], q_start[[2, 5]], atol=1e-10)
        for i, s in enumerate(paper_model.finger_slices):
            expected = two_link_keep_theta3(paper_model, i, tips[i], q_start[s][2], q_start[s])
            np.testing.assert_allclose(q[s], expected, atol=1e-9)


def test_keep_theta3_on_the_three_finger_hand(three_model: HandModel, rng) -> None:
    for _ in range(10):
        q_true = rng.uniform(-0.4, 1.0, 9)
        q_true[1::3] = rng.uniform(0.1, 1.2, 3)  # elbow down
        tips = three_model.fingertip_positions(q_true)
        q_start = rng.uniform(-0.3, 0.3, 9)
        q_start[2::3] = q_true[2::3]
        q = joint_goal_for_tips(three_model, {0: tips[0], 2: tips[2]}, q_start)
        got = three_model.fingertip_positions(q)
        np.testing.assert_allclose(got[[0, 2]], tips[[0, 2]], atol=1e-12)
        np.testing.assert_allclose(q[2::3], q_start[2::3], atol=1e-10)
        np.testing.assert_array_equal(q[3:6], q_start[3:6])  # finger 1 not listed
        np.testing.assert_allclose(got[1], three_model.fingertip_positions(q_start)[1], atol=1e-15)


def test_keep_theta3_elbow_up(three_model: HandModel, rng) -> None:
    for _ in range(10):
        q_true = rng.uniform(-0.4, 1.0, 9)
        q_true[1::3] = rng.uniform(-1.2, -0.1, 3)
        tips = three_model.fingertip_positions(q_true)
        q_start = q_true.copy()
        q_start[0::3] += 0.2
        q = joint_goal_for_tips(three_model, dict(enumerate(tips)), q_start, elbow="up")
        np.testing.assert_allclose(three_model.fingertip_positions(q), tips, atol=1e-12)
        assert np.all(q[1::3] <= 0.0)
        np.testing.assert_allclose(q[2::3], q_start[2::3], atol=1e-10)


def test_explicit_phi_scalar_and_mapping(paper_model: HandModel, three_model: HandModel) -> None:
    q_start = np.zeros(6)
    targets = {0: TEST2_TARGET, 1: (-0.115, 0.1537, -0.025)}
    q = joint_goal_for_tips(paper_model, targets, q_start, phi=0.8)
    np.testing.assert_allclose([q[:3].sum(), q[3:].sum()], 0.8, atol=1e-14)
    np.testing.assert_allclose(
        paper_model.fingertip_positions(q), list(targets.values()), atol=1e-12
    )
    # A mapping: finger 0 gets phi, finger 1 (absent) keeps θ3 = 0.
    q = joint_goal_for_tips(paper_model, targets, q_start, phi={0: 1.0})
    assert q[:3].sum() == pytest.approx(1.0, abs=1e-14)
    assert abs(q[5]) < 1e-12
    test2 = joint_goal_for_tips(paper_model, {0: TEST2_TARGET}, q_start)[:3]
    np.testing.assert_allclose(q[3:], test2, atol=1e-12)  # mirrored target, same angles
    # On the tripod, through a finger-base rotation.
    tips = three_model.fingertip_positions(np.tile([0.3, 0.6, 0.4], 3))
    q = joint_goal_for_tips(three_model, {1: tips[1]}, np.zeros(9), phi={1: 1.3})
    np.testing.assert_allclose(q[3:6], [0.3, 0.6, 0.4], atol=1e-12)


def test_empty_targets_return_the_start(paper_model: HandModel) -> None:
    q_start = np.arange(6) * 0.1
    q = joint_goal_for_tips(paper_model, {}, q_start)
    np.testing.assert_array_equal(q, q_start)
    assert q is not q_start


def test_unreachable_targets_raise(paper_model: HandModel) -> None:
    q0 = np.zeros(6)
    with pytest.raises(UnreachableTargetError, match=r"finger index 0.*no distal angle φ reaches"):
        joint_goal_for_tips(paper_model, {0: (0.5, 0.1, -0.025)}, q0)
    with pytest.raises(UnreachableTargetError, match=r"off the plane of finger"):
        joint_goal_for_tips(paper_model, {1: (-0.115, 0.1537, 0.0)}, q0)
    with pytest.raises(
        UnreachableTargetError, match=r"finger index 0 with φ = 2.5 rad.*reachable for φ"
    ):
        joint_goal_for_tips(paper_model, {0: TEST2_TARGET}, q0, phi=2.5)
    # Reachable, but only nearly stretched: no φ keeps a strongly bent distal joint.
    nearly_stretched = paper_model.fingertip_positions(np.array([0.0, 0.02, 0.02, 0, 0, 0]))[0]
    q_bent = np.array([0.0, 0.0, 1.5, 0.0, 0.0, 0.0])
    with pytest.raises(
        UnreachableTargetError,
        match=r"keeps the distal joint at its start angle θ3 = 85.94°.*pass phi",
    ):
        joint_goal_for_tips(paper_model, {0: nearly_stretched}, q_bent)
    # ... which explicit φ fixes.
    q = joint_goal_for_tips(paper_model, {0: nearly_stretched}, q_bent, phi=0.04)
    np.testing.assert_allclose(paper_model.fingertip_positions(q)[0], nearly_stretched, atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"targets": {2: TEST2_TARGET}}, SpecError, r"targets = 2 .* \[0, 1\]"),
        ({"targets": {-1: TEST2_TARGET}}, SpecError, r"targets = -1 .* \[0, 1\]"),
        ({"targets": {"0": TEST2_TARGET}}, SpecError, r"targets = '0' .* 0-based ints"),
        ({"targets": [TEST2_TARGET]}, SpecError, r"targets = .* must be a mapping"),
        (
            {"targets": {0: (0.1, 0.2)}},
            ShapeError,
            r"targets\[0\] has shape \(2,\), expected \(3,\)",
        ),
        ({"targets": {0: (0.1, np.nan, 0.0)}}, SpecError, r"targets\[0\] .* finite"),
        ({"q_start": np.zeros(5)}, ShapeError, r"q_start has shape \(5,\), expected \(6,\)"),
        ({"q_start": np.full(6, np.inf)}, SpecError, r"q_start .* finite"),
        ({"phi": math.nan}, SpecError, r"phi = nan .* finite"),
        ({"phi": {1: 0.3}}, SpecError, r"phi = 1 .* no target"),
        ({"elbow": "sideways"}, SpecError, r"elbow = 'sideways' .* 'down'"),
    ],
)
def test_bad_goal_inputs_raise(paper_model: HandModel, kwargs, error, match: str) -> None:
    args = {"targets": {0: TEST2_TARGET}, "q_start": np.zeros(6), **kwargs}
    with pytest.raises(error, match=match):
        joint_goal_for_tips(paper_model, **args)


def test_goal_needs_a_spec() -> None:
    spec = preset("paper")
    bare = HandModel(pin.buildModelFromXML(urdf_string(spec)), spec.tip_frames())
    with pytest.raises(ModelError, match=r"HandSpec"):
        joint_goal_for_tips(bare, {0: TEST2_TARGET}, np.zeros(6))


# ---------------------------------------------------------------- tip_step, tip_point_to_point
def test_tip_step(paper_model: HandModel) -> None:
    traj = tip_step(paper_model, {0: TEST2_TARGET}, np.zeros(6), time=0.2)
    assert isinstance(traj, Step)
    assert traj.time == 0.2
    np.testing.assert_array_equal(traj.initial, np.zeros(6))
    x, _ = fingertip_reference(paper_model, traj, np.array([0.1, 0.2]))
    np.testing.assert_allclose(x[0, 0], TEST2_START, atol=1e-15)
    np.testing.assert_allclose(x[1, 0], TEST2_TARGET, atol=1e-12)


def test_tip_point_to_point(paper_model: HandModel) -> None:
    q_start = np.array([0.0, 0.0, 0.0, 0.2, 0.3, 0.1])
    traj = tip_point_to_point(paper_model, {0: TEST2_TARGET}, q_start, 1.5, start_time=0.5)
    assert isinstance(traj, PointToPoint)
    assert (traj.start_time, traj.duration) == (0.5, 1.5)
    x, xd = fingertip_reference(paper_model, traj, np.array([0.0, 0.5, 1.25, 2.0, 3.0]))
    np.testing.assert_allclose(x[:2, 0], [TEST2_START] * 2, atol=1e-15)
    np.testing.assert_allclose(x[3:, 0], [TEST2_TARGET] * 2, atol=1e-12)
    np.testing.assert_allclose(xd[[0, 1, 3, 4]], 0.0, atol=1e-15)
    assert np.linalg.norm(xd[2, 0]) > 0.01
    np.testing.assert_allclose(
        x[:, 1], np.broadcast_to(x[0, 1], (5, 3)), atol=1e-15
    )  # finger 2 still
    with pytest.raises(SpecError, match=r"duration = -1.0 .* > 0"):
        tip_point_to_point(paper_model, {0: TEST2_TARGET}, q_start, -1.0)


# ---------------------------------------------------------------- fingertip_reference
@pytest.mark.parametrize("hand", ["paper", "three"])
def test_fingertip_reference_matches_fk_and_finite_differences(
    hand: str, paper_model, three_model
) -> None:
    model = paper_model if hand == "paper" else three_model
    n = model.nq
    traj = Sine(
        tuple(np.linspace(0.1, 0.4, n)), 2.0, offset=tuple(np.linspace(-0.2, 0.5, n)), phase=0.3
    )
    t = np.linspace(0.0, 2.0, 9)
    x, xd = fingertip_reference(model, traj, t)
    assert x.shape == xd.shape == (t.size, model.n_fingers, 3)
    q, qd, _ = traj.sample(t)
    for k in range(t.size):
        np.testing.assert_allclose(x[k], model.fingertip_positions(q[k]), atol=1e-15)
        np.testing.assert_allclose(xd[k], model.fingertip_velocities(q[k], qd[k]), atol=1e-14)
    h = 1e-6
    fd = (
        fingertip_reference(model, traj, t + h)[0] - fingertip_reference(model, traj, t - h)[0]
    ) / (2 * h)
    np.testing.assert_allclose(xd, fd, atol=1e-9)


def test_fingertip_reference_rejects_mismatch(paper_model: HandModel) -> None:
    with pytest.raises(SpecError, match=r"trajectory.n_joints = 3 .* nq = 6"):
        fingertip_reference(paper_model, Sine.uniform(3, 0.2, 1.0), np.array([0.0]))
    with pytest.raises(SpecError, match=r"must be a JointTrajectory"):
        fingertip_reference(paper_model, np.zeros(6), np.array([0.0]))  # type: ignore[arg-type]
    with pytest.raises(SpecError, match=r"t = \[nan\]"):
        fingertip_reference(paper_model, Sine.uniform(6, 0.2, 1.0), np.array([np.nan]))
