"""Tests of the numpy reference model against independent truths.

Every closed-form quantity is checked against a second formulation written here
from first principles (kinetic and potential energy, finite differences, the
law of cosines), never against itself. See docs/errata.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import multifinger.reference as ref
from multifinger.exceptions import (
    MultifingerError,
    ShapeError,
    SpecError,
    UnreachableTargetError,
)
from multifinger.reference import (
    PAPER_FINGER,
    PAPER_PALM_HEIGHT,
    PAPER_PALM_LENGTH,
    PAPER_PALM_WIDTH,
    STANDARD_GRAVITY,
    PlanarFingerParams,
    coriolis_matrix,
    coriolis_vector,
    fingertip_jacobian,
    fingertip_transform,
    gravity_vector,
    inverse_dynamics,
    inverse_kinematics,
    mass_matrix,
    paper_ik_printed,
    printed_mass_matrix,
    reachable_phi_intervals,
    solve_planar_3r,
)

# A finger with d_i != L_i/2 and I_i != m_i L_i^2/12, so that no coincidence of the
# paper's slender-rod parameters can hide a wrong term.
OTHER_FINGER = PlanarFingerParams(
    lengths=(0.045, 0.032, 0.018),
    com_distances=(0.020, 0.013, 0.011),
    masses=(0.030, 0.017, 0.009),
    inertias=(5.1e-6, 1.6e-6, 2.9e-7),
)
FINGERS = [pytest.param(PAPER_FINGER, id="paper"), pytest.param(OTHER_FINGER, id="other")]
N_SAMPLES = 12
FD_STEP = 1e-6
TEST2_TARGET = (0.115, 0.1537, -0.025)  # Section 4.2 [m]


def random_q(rng: np.random.Generator, elbow: str = "down") -> np.ndarray:
    """A random, non-singular configuration on the given IK branch [rad]."""
    q2 = rng.uniform(0.1, 2.6)
    q2 = q2 if elbow == "down" else -q2
    return np.array([rng.uniform(-1.2, 1.5), q2, rng.uniform(-1.0, 1.5)])


def com_positions(params: PlanarFingerParams, q: np.ndarray) -> np.ndarray:
    """(x̄_i, ȳ_i) of the three phalanges w.r.t. the MCP joint, Section 2.4 [m]."""
    (L1, L2, _), (d1, d2, d3) = params.lengths, params.com_distances
    t1, t12, t123 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    return np.array(
        [
            [d1 * np.cos(t1), d1 * np.sin(t1)],
            [L1 * np.cos(t1) + d2 * np.cos(t12), L1 * np.sin(t1) + d2 * np.sin(t12)],
            [
                L1 * np.cos(t1) + L2 * np.cos(t12) + d3 * np.cos(t123),
                L1 * np.sin(t1) + L2 * np.sin(t12) + d3 * np.sin(t123),
            ],
        ]
    )


def central_diff(f, q: np.ndarray, step: float = FD_STEP) -> np.ndarray:
    """Stack of ∂f/∂q_i by central differences, shape (3, *f.shape)."""
    out = []
    for i in range(3):
        e = np.zeros(3)
        e[i] = step
        out.append((np.asarray(f(q + e)) - np.asarray(f(q - e))) / (2 * step))
    return np.stack(out)


def assert_close(actual, desired, rtol: float) -> None:
    """assert_allclose with an absolute floor relative to the largest entry."""
    desired = np.asarray(desired)
    atol = rtol * max(np.abs(desired).max(), 1e-300)
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=atol)


# ---------------------------------------------------------------------------- parameters


def test_public_names_sorted_and_exported() -> None:
    # isort-style order (ruff RUF022): CONSTANTS, then Classes, then functions.
    def key(name: str) -> tuple[int, str]:
        return (0 if name.isupper() else 1 if name[0].isupper() else 2, name)

    assert list(ref.__all__) == sorted(ref.__all__, key=key)
    assert len(set(ref.__all__)) == len(ref.__all__)
    for name in ref.__all__:
        assert hasattr(ref, name)


def test_paper_finger_is_table_1_in_si() -> None:
    assert PAPER_FINGER.lengths == (0.050, 0.030, 0.020)
    assert PAPER_FINGER.com_distances == (0.025, 0.015, 0.010)
    assert PAPER_FINGER.masses == (0.034, 0.015, 0.012)
    # g·mm² = 1e-3 kg · 1e-6 m² = 1e-9 kg·m²; Table values, not m L²/12.
    np.testing.assert_allclose(PAPER_FINGER.inertias, np.array([7083, 1125, 400]) * 1e-9)
    assert (PAPER_PALM_LENGTH, PAPER_PALM_WIDTH, PAPER_PALM_HEIGHT) == (0.070, 0.050, 0.100)
    assert STANDARD_GRAVITY == 9.81
    # Errata: Table 1 is consistent with slender rods (d = L/2, I ≈ m L²/12).
    L, m = np.array(PAPER_FINGER.lengths), np.array(PAPER_FINGER.masses)
    np.testing.assert_allclose(PAPER_FINGER.com_distances, L / 2)
    np.testing.assert_allclose(PAPER_FINGER.inertias, m * L**2 / 12, rtol=1e-4)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("lengths", (0.05, -0.03, 0.02), r"lengths\[1\] = -0\.03 is invalid: a positive"),
        ("masses", (0.034, 0.0, 0.012), r"masses\[1\] = 0\.0 is invalid"),
        ("inertias", (1e-6, float("nan"), 1e-7), r"inertias\[1\] = nan is invalid"),
        ("com_distances", (0.025, 0.015, float("inf")), r"com_distances\[2\] = inf"),
        ("lengths", (0.05, 0.03), r"lengths = \(0\.05, 0\.03\) is invalid: a sequence of 3"),
        ("masses", "abc", r"masses = 'abc' is invalid"),
        ("lengths", (0.05, "x", 0.02), r"lengths\[1\] = 'x' is invalid"),
    ],
)
def test_params_validation(field: str, value, match: str) -> None:
    kwargs = {
        "lengths": PAPER_FINGER.lengths,
        "com_distances": PAPER_FINGER.com_distances,
        "masses": PAPER_FINGER.masses,
        "inertias": PAPER_FINGER.inertias,
    }
    kwargs[field] = value
    with pytest.raises(SpecError, match=match):
        PlanarFingerParams(**kwargs)


def test_params_accept_lists_and_store_tuples() -> None:
    p = PlanarFingerParams([0.05, 0.03, 0.02], [0.025, 0.015, 0.01], [1, 2, 3], [1e-6] * 3)
    assert p.lengths == (0.05, 0.03, 0.02)
    assert isinstance(p.masses, tuple) and all(isinstance(v, float) for v in p.masses)


# ---------------------------------------------------------------------------- dynamics


@pytest.mark.parametrize("params", FINGERS)
def test_mass_matrix_equals_kinetic_energy_form(params: PlanarFingerParams) -> None:
    """M = Σ m_i J_ciᵀ J_ci + I_i j_wiᵀ j_wi with finite-difference COM Jacobians."""
    rng = np.random.default_rng(1)
    jw = np.array([[1.0, 0, 0], [1, 1, 0], [1, 1, 1]])
    for _ in range(N_SAMPLES):
        q = rng.uniform(-np.pi, np.pi, 3)
        jc = central_diff(lambda x: com_positions(params, x), q)  # (q_j, link, xy)
        expected = sum(
            params.masses[i] * jc[:, i, :] @ jc[:, i, :].T
            + params.inertias[i] * np.outer(jw[i], jw[i])
            for i in range(3)
        )
        assert_close(mass_matrix(params, q), expected, rtol=1e-8)


@pytest.mark.parametrize("params", FINGERS)
def test_mass_matrix_symmetric_positive_definite(params: PlanarFingerParams) -> None:
    rng = np.random.default_rng(2)
    for q in [np.zeros(3), *rng.uniform(-np.pi, np.pi, (N_SAMPLES, 3))]:
        M = mass_matrix(params, q)
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_mass_matrix_independent_of_theta1() -> None:
    q = np.array([0.3, 0.7, -0.4])
    shifted = q + np.array([2.0, 0.0, 0.0])
    np.testing.assert_allclose(mass_matrix(PAPER_FINGER, q), mass_matrix(PAPER_FINGER, shifted))


@pytest.mark.parametrize("params", FINGERS)
def test_coriolis_vector_equals_lagrangian(params: PlanarFingerParams) -> None:
    """h = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q, derivatives of M by central differences."""
    rng = np.random.default_rng(3)
    for _ in range(N_SAMPLES):
        q = rng.uniform(-np.pi, np.pi, 3)
        qd = rng.uniform(-3, 3, 3)
        dM = central_diff(lambda x: mass_matrix(params, x), q)  # dM[i] = ∂M/∂q_i
        Mdot = np.einsum("i,ikj->kj", qd, dM)
        expected = Mdot @ qd - 0.5 * np.einsum("j,kjl,l->k", qd, dM, qd)
        assert_close(coriolis_vector(params, q, qd), expected, rtol=1e-7)


@pytest.mark.parametrize("params", FINGERS)
def test_coriolis_matrix_christoffel_properties(params: PlanarFingerParams) -> None:
    rng = np.random.default_rng(4)
    for _ in range(N_SAMPLES):
        q = rng.uniform(-np.pi, np.pi, 3)
        qd = rng.uniform(-3, 3, 3)
        C = coriolis_matrix(params, q, qd)
        assert_close(C @ qd, coriolis_vector(params, q, qd), rtol=1e-12)
        eps = 1e-6
        Mdot = (mass_matrix(params, q + eps * qd) - mass_matrix(params, q - eps * qd)) / (2 * eps)
        N = Mdot - 2 * C
        np.testing.assert_allclose(N, -N.T, atol=1e-8 * np.abs(Mdot).max())
        # C is linear in q̇ and vanishes at rest.
        assert_close(coriolis_matrix(params, q, 2 * qd), 2 * C, rtol=1e-12)
    np.testing.assert_array_equal(coriolis_matrix(params, q, np.zeros(3)), np.zeros((3, 3)))


def paper_q_gravity(params: PlanarFingerParams, q: np.ndarray, g: float) -> np.ndarray:
    """Eqs. (25)-(27) as printed, with the minus restored before m3 g d3 c123 in (26)."""
    (l1, l2, _), (d1, d2, d3), (m1, m2, m3) = params.lengths, params.com_distances, params.masses
    t1, t12, t123 = q[0], q[0] + q[1], q[0] + q[1] + q[2]
    q1 = (
        -m1 * g * d1 * np.cos(t1)
        - m2 * g * l1 * np.cos(t1)
        - m2 * g * d2 * np.cos(t12)
        - m3 * g * l1 * np.cos(t1)
        - m3 * g * l2 * np.cos(t12)
        - m3 * g * d3 * np.cos(t123)
    )
    q2 = -m2 * g * d2 * np.cos(t12) - m3 * g * l2 * np.cos(t12) - m3 * g * d3 * np.cos(t123)
    q3 = -m3 * g * d3 * np.cos(t123)
    return np.array([q1, q2, q3])


@pytest.mark.parametrize("params", FINGERS)
def test_gravity_equals_paper_eqs_25_27_negated(params: PlanarFingerParams) -> None:
    rng = np.random.default_rng(5)
    for q in rng.uniform(-np.pi, np.pi, (N_SAMPLES, 3)):
        expected = -paper_q_gravity(params, q, STANDARD_GRAVITY)
        assert_close(gravity_vector(params, q), expected, rtol=1e-12)
        assert_close(gravity_vector(params, q, (0.0, -STANDARD_GRAVITY)), expected, rtol=1e-12)


@pytest.mark.parametrize("params", FINGERS)
def test_gravity_is_potential_energy_gradient(params: PlanarFingerParams) -> None:
    """G = ∂V/∂q with V = −Σ m_i g·p_i (= Σ m_i g ȳ_i for g = (0, −g))."""
    rng = np.random.default_rng(6)
    masses = np.array(params.masses)
    gravities = [np.array([0.0, -STANDARD_GRAVITY]), *rng.uniform(-10, 10, (4, 2))]
    for g in gravities:
        for q in rng.uniform(-np.pi, np.pi, (4, 3)):

            def potential(x: np.ndarray, g: np.ndarray = g) -> float:
                return -float(masses @ (com_positions(params, x) @ g))

            expected = central_diff(potential, q)
            assert_close(gravity_vector(params, q, g), expected, rtol=1e-7)


def test_gravity_vanishes_for_zero_gravity_and_is_linear() -> None:
    q = np.array([0.4, 0.2, -0.3])
    np.testing.assert_array_equal(gravity_vector(PAPER_FINGER, q, (0, 0)), np.zeros(3))
    ga, gb = np.array([1.0, -2.0]), np.array([-0.5, 3.0])
    assert_close(
        gravity_vector(PAPER_FINGER, q, ga + gb),
        gravity_vector(PAPER_FINGER, q, ga) + gravity_vector(PAPER_FINGER, q, gb),
        rtol=1e-12,
    )


@pytest.mark.parametrize("params", FINGERS)
def test_inverse_dynamics_from_energy(params: PlanarFingerParams) -> None:
    """τ = d/dt ∂L/∂q̇ − ∂L/∂q, evaluated numerically from T and V alone."""
    rng = np.random.default_rng(7)
    g = np.array([0.0, -STANDARD_GRAVITY])
    masses = np.array(params.masses)
    for _ in range(4):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3)
        # d/dt (M q̇) = M q̈ + Ṁ q̇ ; ∂T/∂q = ½ q̇ᵀ ∂M/∂q q̇ ; ∂V/∂q numerically.
        dM = central_diff(lambda x: mass_matrix(params, x), q)
        dV = central_diff(lambda x: -float(masses @ (com_positions(params, x) @ g)), q)
        expected = (
            mass_matrix(params, q) @ qdd
            + np.einsum("i,ikj,j->k", qd, dM, qd)
            - 0.5 * np.einsum("j,kjl,l->k", qd, dM, qd)
            + dV
        )
        assert_close(inverse_dynamics(params, q, qd, qdd), expected, rtol=1e-7)


def test_printed_mass_matrix_is_not_positive_definite() -> None:
    q0 = np.zeros(3)
    printed = printed_mass_matrix(PAPER_FINGER, q0)
    assert np.linalg.eigvalsh(printed).min() < 0
    assert np.linalg.eigvalsh(mass_matrix(PAPER_FINGER, q0)).min() > 0


@pytest.mark.parametrize("params", FINGERS)
def test_printed_mass_matrix_differs_only_by_the_errata_terms(params: PlanarFingerParams) -> None:
    """printed − correct: +m3 L2² in m12, m21 and +m3 L2 d3 cos θ3 in m33, nothing else."""
    rng = np.random.default_rng(8)
    _, L2, _ = params.lengths
    m3, d3 = params.masses[2], params.com_distances[2]
    for q in rng.uniform(-np.pi, np.pi, (N_SAMPLES, 3)):
        diff = printed_mass_matrix(params, q) - mass_matrix(params, q)
        expected = np.zeros((3, 3))
        expected[0, 1] = expected[1, 0] = m3 * L2**2
        expected[2, 2] = m3 * L2 * d3 * np.cos(q[2])
        np.testing.assert_allclose(diff, expected, atol=1e-15)
        # Printed m33 is a copy of m32.
        printed = printed_mass_matrix(params, q)
        assert printed[2, 2] == printed[2, 1]


def test_dynamics_reject_bad_inputs() -> None:
    with pytest.raises(ShapeError, match=r"q has shape \(2,\), expected \(3,\)"):
        mass_matrix(PAPER_FINGER, [0.0, 0.0])
    with pytest.raises(SpecError, match=r"qd = .* is invalid: finite numbers"):
        coriolis_vector(PAPER_FINGER, np.zeros(3), [0.0, np.nan, 0.0])
    with pytest.raises(ShapeError, match=r"gravity has shape \(3,\)"):
        gravity_vector(PAPER_FINGER, np.zeros(3), (0.0, -9.81, 0.0))
    with pytest.raises(SpecError, match="gravity"):
        gravity_vector(PAPER_FINGER, np.zeros(3), (0.0, np.inf))
    with pytest.raises(SpecError, match="qdd"):
        inverse_dynamics(PAPER_FINGER, np.zeros(3), np.zeros(3), ["a", 0, 0])


# ---------------------------------------------------------------------------- kinematics


def test_fingertip_position_at_zero() -> None:
    T1 = fingertip_transform(np.zeros(3), 1)
    T2 = fingertip_transform(np.zeros(3), 2)
    np.testing.assert_allclose(T1[:3, 3], [0.135, 0.1, -0.025], atol=1e-15)
    np.testing.assert_allclose(T2[:3, 3], [-0.135, 0.1, -0.025], atol=1e-15)
    np.testing.assert_array_equal(T1[3], [0, 0, 0, 1])
    np.testing.assert_array_equal(T2[3], [0, 0, 0, 1])


@pytest.mark.parametrize("finger", [1, 2])
def test_fingertip_orientation(finger: int) -> None:
    """Rotation orthonormal, det +1; tip x axis along the distal phalanx."""
    rng = np.random.default_rng(10 + finger)
    L1, L2, L3 = PAPER_FINGER.lengths
    sign = 1.0 if finger == 1 else -1.0
    for q in rng.uniform(-np.pi, np.pi, (N_SAMPLES, 3)):
        T = fingertip_transform(q, finger)
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        t1, t12 = q[0], q[0] + q[1]
        dip = np.array(
            [
                sign * (PAPER_PALM_LENGTH / 2 + L1 * np.cos(t1) + L2 * np.cos(t12)),
                PAPER_PALM_HEIGHT + L1 * np.sin(t1) + L2 * np.sin(t12),
                -PAPER_PALM_WIDTH / 2,
            ]
        )
        np.testing.assert_allclose(R[:, 0], (T[:3, 3] - dip) / L3, atol=1e-12)
        # Joint axes: +z for finger 1, -z for finger 2 (base rotated by π about y).
        np.testing.assert_allclose(R[:, 2], [0, 0, sign], atol=1e-15)


def test_paper_eq3_rotation_block_is_not_finger_2_orientation() -> None:
    """Errata: eq. (3) copies eq. (2)'s rotation, whose x axis is +x at q = 0."""
    R2 = fingertip_transform(np.zeros(3), 2)[:3, :3]
    printed_eq3 = fingertip_transform(np.zeros(3), 1)[:3, :3]
    np.testing.assert_allclose(R2[:, 0], [-1, 0, 0])  # finger 2 points along -x
    assert not np.allclose(R2, printed_eq3)


@pytest.mark.parametrize("finger", [1, 2])
def test_fingertip_jacobian_matches_finite_differences(finger: int) -> None:
    rng = np.random.default_rng(20 + finger)
    for params in (PAPER_FINGER, OTHER_FINGER):

        def position(x: np.ndarray, params: PlanarFingerParams = params) -> np.ndarray:
            return fingertip_transform(x, finger, params)[:3, 3]

        for q in rng.uniform(-np.pi, np.pi, (N_SAMPLES, 3)):
            fd = central_diff(position, q).T
            J = fingertip_jacobian(q, finger, params)
            np.testing.assert_allclose(J, fd, atol=1e-9)
            np.testing.assert_array_equal(J[2], np.zeros(3))


def test_fingertip_jacobian_rank_one_when_stretched() -> None:
    for finger in (1, 2):
        J = fingertip_jacobian(np.zeros(3), finger)
        assert np.linalg.matrix_rank(J) == 1
        # A force along x gives no joint torque at q = 0.
        np.testing.assert_allclose(J.T @ [1.0, 0.0, 0.0], 0.0, atol=1e-18)


def test_kinematics_reject_bad_inputs() -> None:
    with pytest.raises(SpecError, match=r"finger = 3 is invalid: 1 .* or 2"):
        fingertip_transform(np.zeros(3), 3)
    with pytest.raises(SpecError, match="finger"):
        fingertip_jacobian(np.zeros(3), 0)
    with pytest.raises(ShapeError, match="q has shape"):
        fingertip_transform(np.zeros(4), 1)
    with pytest.raises(SpecError, match=r"q = .* finite"):
        fingertip_jacobian([0, np.nan, 0], 1)
    with pytest.raises(SpecError, match="palm_length"):
        fingertip_transform(np.zeros(3), 1, palm_length=np.nan)


# ---------------------------------------------------------------------------- inverse kinematics


@pytest.mark.parametrize("finger", [1, 2])
@pytest.mark.parametrize("elbow", ["down", "up"])
def test_ik_inverts_fk(finger: int, elbow: str) -> None:
    rng = np.random.default_rng(30 + finger + (elbow == "up"))
    for params in (PAPER_FINGER, OTHER_FINGER):
        for _ in range(N_SAMPLES):
            q = random_q(rng, elbow)
            tip = fingertip_transform(q, finger, params)[:3, 3]
            got = inverse_kinematics(tip, finger, float(q.sum()), elbow, params)
            np.testing.assert_allclose(got, q, atol=1e-9)


@pytest.mark.parametrize("finger", [1, 2])
def test_fk_of_ik_reproduces_target(finger: int) -> None:
    """For a φ other than the one that generated the target, FK(IK) is still the target."""
    rng = np.random.default_rng(40 + finger)
    for _ in range(N_SAMPLES):
        tip = fingertip_transform(random_q(rng), finger)[:3, 3]
        x = tip[0] - PAPER_PALM_LENGTH / 2 if finger == 1 else -(tip[0] + PAPER_PALM_LENGTH / 2)
        intervals = reachable_phi_intervals(x, tip[1] - PAPER_PALM_HEIGHT, PAPER_FINGER.lengths)
        lo, hi = intervals[0]
        for phi in (lo, rng.uniform(lo, hi), hi):
            for elbow in ("down", "up"):
                q = inverse_kinematics(tip, finger, phi, elbow)
                assert np.all(np.isfinite(q))
                assert q.sum() == pytest.approx(phi, abs=1e-12)
                assert (q[1] >= 0) if elbow == "down" else (q[1] <= 0)
                np.testing.assert_allclose(fingertip_transform(q, finger)[:3, 3], tip, atol=1e-9)


def test_ik_at_test2_start_is_zero() -> None:
    for elbow in ("down", "up"):
        q = inverse_kinematics((0.135, 0.1, -0.025), 1, 0.0, elbow)
        np.testing.assert_allclose(q, 0.0, atol=1e-7)
        q = inverse_kinematics((-0.135, 0.1, -0.025), 2, 0.0, elbow)
        np.testing.assert_allclose(q, 0.0, atol=1e-7)


def test_ik_never_nan_on_the_outer_boundary() -> None:
    """Fully stretched targets (cos θ2 = 1 up to rounding) are solved, not NaN."""
    L = sum(PAPER_FINGER.lengths)
    for a in np.linspace(-3.0, 3.0, 61):
        q = solve_planar_3r(L * np.cos(a), L * np.sin(a), PAPER_FINGER.lengths, a)
        assert np.all(np.isfinite(q))
        np.testing.assert_allclose(q, [a, 0.0, 0.0], atol=1e-6)


def test_test2_target_with_theta3_zero() -> None:
    """θ3 = 0: an independent two-link solve with links L1 and L2 + L3 gives φ."""
    L1, L2, L3 = PAPER_FINGER.lengths
    x, y = TEST2_TARGET[0] - PAPER_PALM_LENGTH / 2, TEST2_TARGET[1] - PAPER_PALM_HEIGHT
    r2 = x * x + y * y
    t2 = math.acos((r2 - L1**2 - (L2 + L3) ** 2) / (2 * L1 * (L2 + L3)))
    t1 = math.atan2(y, x) - math.atan2((L2 + L3) * math.sin(t2), L1 + (L2 + L3) * math.cos(t2))
    q = inverse_kinematics(TEST2_TARGET, 1, t1 + t2)
    np.testing.assert_allclose(np.degrees(q), [18.35, 31.05, 0.0], atol=0.01)
    np.testing.assert_allclose(fingertip_transform(q, 1)[:3, 3], TEST2_TARGET, atol=1e-12)


def test_test2_minimum_norm_solution_matches_errata() -> None:
    ((lo, hi),) = reachable_phi_intervals(0.08, 0.0537, PAPER_FINGER.lengths)
    qs = [inverse_kinematics(TEST2_TARGET, 1, phi) for phi in np.linspace(lo, hi, 20001)]
    best = min(qs, key=lambda q: float(q @ q))
    np.testing.assert_allclose(np.degrees(best), [19.02, 24.69, 12.77], atol=0.01)


def closed_form_phi_interval(x: float, y: float, lengths) -> tuple[float, float]:
    """Law of cosines: |p − L3 u(φ)|² = |p|² + L3² − 2 L3 |p| cos(φ − ψ) in the annulus.

    Only valid when the result is a single arc not crossing ±π.
    """
    L1, L2, L3 = lengths
    p, psi = math.hypot(x, y), math.atan2(y, x)
    cos_max = (p * p + L3 * L3 - (L1 + L2) ** 2) / (2 * L3 * p)  # outer radius bound
    cos_min_inner = (p * p + L3 * L3 - (L1 - L2) ** 2) / (2 * L3 * p)
    assert cos_min_inner >= 1.0  # inner radius never active for these points
    half = math.acos(max(-1.0, min(1.0, cos_max)))
    return psi - half, psi + half


def test_test2_reachable_phi_interval() -> None:
    intervals = reachable_phi_intervals(0.08, 0.0537, PAPER_FINGER.lengths)
    assert len(intervals) == 1
    lo, hi = intervals[0]
    assert math.degrees(lo) == pytest.approx(2.3, abs=0.1)
    assert math.degrees(hi) == pytest.approx(65.4, abs=0.1)
    exact = closed_form_phi_interval(0.08, 0.0537, PAPER_FINGER.lengths)
    np.testing.assert_allclose((lo, hi), exact, atol=1e-9)


def test_reachable_phi_intervals_match_closed_form() -> None:
    rng = np.random.default_rng(50)
    L1, L2, L3 = PAPER_FINGER.lengths
    for _ in range(N_SAMPLES):
        # Tip beyond L1 + L2 (so some φ fail) and within the full reach, right half plane.
        p = rng.uniform(L1 + L2 + 0.001, L1 + L2 + L3 - 1e-4)
        a = rng.uniform(-1.0, 1.0)
        x, y = p * np.cos(a), p * np.sin(a)
        ((lo, hi),) = reachable_phi_intervals(x, y, PAPER_FINGER.lengths)
        exact = closed_form_phi_interval(x, y, PAPER_FINGER.lengths)
        np.testing.assert_allclose((lo, hi), exact, atol=1e-9)
        # With |L1 − L2| + L3 < |p| < L1 + L2 − L3 every φ works.
        p = rng.uniform(abs(L1 - L2) + L3 + 0.001, L1 + L2 - L3 - 0.001)
        assert reachable_phi_intervals(p * np.cos(a), p * np.sin(a), PAPER_FINGER.lengths) == [
            (-math.pi, math.pi)
        ]


def test_reachable_phi_intervals_edge_cases() -> None:
    lengths = PAPER_FINGER.lengths
    assert reachable_phi_intervals(0.2, 0.0, lengths) == []  # beyond L1 + L2 + L3
    assert reachable_phi_intervals(0.05, 0.0, lengths) == [(-math.pi, math.pi)]  # any φ
    # Behind the MCP joint: the arc is centred on φ = π and is split at ±π.
    (a_lo, a_hi), (b_lo, b_hi) = reachable_phi_intervals(-0.09, 0.0, lengths)
    assert a_lo == -math.pi and b_hi == math.pi
    half = math.acos((0.09**2 + 0.02**2 - 0.08**2) / (2 * 0.02 * 0.09))
    np.testing.assert_allclose([a_hi, b_lo], [-math.pi + half, math.pi - half], atol=1e-9)
    # Inside the inner radius for every φ? Impossible here; a hole appears near the joint.
    intervals = reachable_phi_intervals(0.015, 0.0, lengths)
    assert len(intervals) == 2  # φ ≈ 0 puts the wrist too close to the MCP joint
    assert intervals[0][1] < 0 < intervals[1][0]


def test_unreachable_phi_message_gives_interval() -> None:
    with pytest.raises(UnreachableTargetError, match=r"φ ∈ \[2\.30°, 65\.44°\]") as info:
        inverse_kinematics(TEST2_TARGET, 1, math.radians(90.0))
    err = info.value
    assert err.target == TEST2_TARGET
    assert "r = 0.0868" in err.reason
    assert "[0.02, 0.08] m" in err.reason
    with pytest.raises(UnreachableTargetError, match="no φ"):
        solve_planar_3r(0.2, 0.0, PAPER_FINGER.lengths, 0.0)
    with pytest.raises(UnreachableTargetError, match=r"planar.*z = -0\.02"):
        inverse_kinematics((0.115, 0.1537, -0.020), 1, 0.5)


def test_paper_ik_printed_fails_on_test2_target() -> None:
    """Eqs. (4)-(5) as printed, applied to the raw tip, give NaN (do-not-use demo)."""
    assert np.all(np.isnan(paper_ik_printed(TEST2_TARGET[:2])))
    # Even relative to the MCP joint, without removing L3 it is still out of range.
    assert np.all(np.isnan(paper_ik_printed((0.08, 0.0537))))
    # Applied to the wrist point with x > 0 the printed formulas are right ...
    q = inverse_kinematics(TEST2_TARGET, 1, 0.6)
    L3 = PAPER_FINGER.lengths[2]
    wrist = np.array([0.08 - L3 * np.cos(0.6), 0.0537 - L3 * np.sin(0.6)])
    np.testing.assert_allclose(paper_ik_printed(wrist), q[:2], atol=1e-12)
    # ... but arctan(y/x) is off by π when the wrist is behind the MCP joint (x < 0).
    q_true = np.array([2.2, 0.8, 0.0])
    L1, L2 = PAPER_FINGER.lengths[:2]
    w = np.array([L1 * np.cos(2.2) + L2 * np.cos(3.0), L1 * np.sin(2.2) + L2 * np.sin(3.0)])
    wrong = paper_ik_printed(w)
    assert wrong[1] == pytest.approx(q_true[1])
    assert wrong[0] == pytest.approx(q_true[0] - math.pi)


def test_ik_rejects_bad_inputs() -> None:
    lengths = PAPER_FINGER.lengths
    with pytest.raises(SpecError, match=r"elbow = 'left' is invalid: one of 'down' .* or 'up'"):
        solve_planar_3r(0.08, 0.05, lengths, 0.5, elbow="left")  # type: ignore[arg-type]
    with pytest.raises(SpecError, match="elbow"):
        inverse_kinematics(TEST2_TARGET, 1, 0.5, elbow="UP")  # type: ignore[arg-type]
    with pytest.raises(SpecError, match="x = nan"):
        solve_planar_3r(float("nan"), 0.05, lengths, 0.5)
    with pytest.raises(SpecError, match="phi = inf"):
        solve_planar_3r(0.08, 0.05, lengths, float("inf"))
    with pytest.raises(SpecError, match=r"lengths\[0\] = -0\.05"):
        solve_planar_3r(0.08, 0.05, (-0.05, 0.03, 0.02), 0.5)
    with pytest.raises(SpecError, match="tip"):
        inverse_kinematics((0.1, np.nan, -0.025), 1, 0.5)
    with pytest.raises(SpecError, match="finger"):
        inverse_kinematics(TEST2_TARGET, 3, 0.5)
    with pytest.raises(SpecError, match="y"):
        reachable_phi_intervals(0.1, float("inf"), lengths)
    # All are catchable as the package's base error and as ValueError.
    with pytest.raises(MultifingerError):
        solve_planar_3r(0.08, 0.05, lengths, 0.5, elbow="sideways")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        solve_planar_3r(0.3, 0.05, lengths, 0.5)
