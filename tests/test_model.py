"""HandModel (Pinocchio) against independent truths.

* the paper's corrected closed form (Appendix A, eqs 2, 3, 7, 8) for the paper hand;
* MuJoCo, a second rigid-body engine, loading the same URDF, for every preset;
* finite differences, and the structural identities of Lagrangian mechanics.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from multifinger import reference as ref
from multifinger.exceptions import FrameNotFoundError, ModelError, ShapeError, SpecError
from multifinger.model import HandModel, Orientation
from multifinger.spec import preset
from multifinger.urdf import urdf_string

REL = 1e-10


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1e-300))


def finger_plane_gravity(model: HandModel, finger: int) -> tuple[float, float]:
    """Gravity in finger ``finger``'s own axes (x along the finger, y flexion)."""
    r = model.spec.fingers[finger].base_rotation()
    g = r.T @ model.gravity_vector
    return (float(g[0]), float(g[1]))


# ---------------------------------------------------------------- paper hand vs closed form
ORIENTATIONS = [
    Orientation(),
    Orientation(roll=0.3, pitch=-0.7, yaw=1.1),
    Orientation(roll=-2.0, pitch=0.4, yaw=-0.2),
]


@pytest.mark.parametrize("orientation", ORIENTATIONS, ids=["upright", "tilted", "rolled"])
def test_paper_hand_matches_corrected_appendix_a(orientation: Orientation, rng) -> None:
    hand = HandModel.from_spec(preset("paper"), orientation=orientation)
    for _ in range(20):
        q, v, a = random_state(hand, rng)
        m = hand.mass_matrix(q)
        h = hand.coriolis_vector(q, v)
        g = hand.gravity_torques(q)
        for i, s in enumerate(hand.finger_slices):
            qi, vi = q[s], v[s]
            assert rel_err(m[s, s], ref.mass_matrix(ref.PAPER_FINGER, qi)) <= REL
            assert rel_err(h[s], ref.coriolis_vector(ref.PAPER_FINGER, qi, vi)) <= REL
            gref = ref.gravity_vector(ref.PAPER_FINGER, qi, finger_plane_gravity(hand, i))
            assert rel_err(g[s], gref) <= REL
        # The fingers do not couple: M is block diagonal (eq. 29).
        assert np.abs(m[:3, 3:]).max() == 0.0
        tau = hand.inverse_dynamics(q, v, a)
        for i, s in enumerate(hand.finger_slices):
            expected = ref.inverse_dynamics(
                ref.PAPER_FINGER, q[s], v[s], a[s], finger_plane_gravity(hand, i)
            )
            assert rel_err(tau[s], expected) <= REL


def test_upright_gravity_is_the_papers_eqs_25_to_27(paper_model: HandModel, rng) -> None:
    """G = -Q with Q of eqs (25)-(27) (the lost minus in (26) restored)."""
    m1, m2, m3 = 0.034, 0.015, 0.012
    l1, l2 = 0.05, 0.03
    d1, d2, d3 = 0.025, 0.015, 0.01
    g = 9.81
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, 6)
        for s in paper_model.finger_slices:
            t1, t2, t3 = q[s]
            c1, c12, c123 = math.cos(t1), math.cos(t1 + t2), math.cos(t1 + t2 + t3)
            q1 = -m1 * g * d1 * c1 - m2 * g * l1 * c1 - m2 * g * d2 * c12 - m3 * g * l1 * c1
            q1 += -m3 * g * l2 * c12 - m3 * g * d3 * c123
            q2 = -m2 * g * d2 * c12 - m3 * g * l2 * c12 - m3 * g * d3 * c123
            q3 = -m3 * g * d3 * c123
            assert rel_err(paper_model.gravity_torques(q)[s], -np.array([q1, q2, q3])) <= REL


def test_fingertip_kinematics_match_eqs_2_3_7_8(paper_model: HandModel, rng) -> None:
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, 6)
        tips = paper_model.fingertip_positions(q)
        jac = paper_model.fingertip_jacobians(q)
        for i, s in enumerate(paper_model.finger_slices):
            t = ref.fingertip_transform(q[s], i + 1)
            assert np.allclose(tips[i], t[:3, 3], rtol=0, atol=1e-14)
            rot = paper_model.data.oMf[paper_model.tip_frame_ids[i]].rotation
            assert np.allclose(rot, t[:3, :3], atol=1e-14)
            assert np.allclose(jac[i][:, s], ref.fingertip_jacobian(q[s], i + 1), atol=1e-14)
            other = np.delete(np.arange(6), np.arange(6)[s])
            assert np.all(jac[i][:, other] == 0.0)


def test_paper_start_pose_is_the_tests_start_point(paper_model: HandModel) -> None:
    tips = paper_model.fingertip_positions(np.zeros(6))
    assert np.allclose(tips * 1e3, [[135.0, 100.0, -25.0], [-135.0, 100.0, -25.0]], atol=1e-12)


def test_printed_mass_matrix_misprint_makes_m_indefinite(paper_model: HandModel) -> None:
    """Errata: the printed m12, m21, m33 give an indefinite M; Pinocchio's is PD."""
    q0 = np.zeros(3)
    printed = ref.printed_mass_matrix(ref.PAPER_FINGER, q0)
    assert np.linalg.eigvalsh(printed).min() < 0.0
    pin_m = paper_model.mass_matrix(np.zeros(6))[:3, :3]
    assert np.linalg.eigvalsh(pin_m).min() > 0.0
    # ...and only those entries are wrong: the rest agree with Pinocchio.
    wrong = np.zeros((3, 3), dtype=bool)
    wrong[0, 1] = wrong[1, 0] = wrong[2, 2] = True
    assert np.allclose(printed[~wrong], pin_m[~wrong], rtol=1e-12, atol=0)
    assert not np.allclose(printed[wrong], pin_m[wrong], rtol=1e-3, atol=0)


# ---------------------------------------------------------------- gravity and orientation
def test_orientation_is_eq_1() -> None:
    a, b, c = 0.4, -1.1, 2.3  # roll, pitch, yaw

    def rx(t):
        return np.array([[1, 0, 0], [0, math.cos(t), -math.sin(t)], [0, math.sin(t), math.cos(t)]])

    def ry(t):
        return np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])

    def rz(t):
        return np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])

    r = Orientation(roll=a, pitch=b, yaw=c).rotation()
    assert np.allclose(r, rz(c) @ ry(b) @ rx(a), atol=1e-15)
    # gravity in the hand frame is the earth's -y seen from the hand
    g = Orientation(roll=a, pitch=b, yaw=c).gravity_in_hand(9.81)
    assert np.allclose(r @ g, [0.0, -9.81, 0.0], atol=1e-14)


def test_gravity_parallel_to_joint_axes_gives_no_torque(rng) -> None:
    """Rolled by 90 deg, gravity is along the joint axes (Pinocchio's default -z)."""
    hand = HandModel.from_spec(preset("paper"), orientation=Orientation(roll=math.pi / 2))
    assert np.allclose(hand.gravity_vector, [0.0, 0.0, 9.81], atol=1e-14)
    for _ in range(5):
        assert np.abs(hand.gravity_torques(rng.uniform(-1, 1, 6))).max() < 1e-15
    upright = HandModel.from_spec(preset("paper"))
    assert upright.gravity_torques(np.zeros(6))[0] > 0.02  # lifting the stretched finger


def test_set_gravity_changes_g_linearly(paper_model: HandModel, rng) -> None:
    hand = HandModel.from_spec(preset("paper"))
    q = rng.uniform(-1, 1, 6)
    g1 = hand.gravity_torques(q)
    hand.set_gravity(Orientation(), 2 * 9.81)
    assert np.allclose(hand.gravity_torques(q), 2 * g1, rtol=1e-13)
    hand.set_gravity(Orientation(), 0.0)
    assert np.all(hand.gravity_torques(q) == 0.0)


# ---------------------------------------------------------------- every hand: structure
def test_mass_matrix_symmetric_positive_definite(any_model: HandModel, rng) -> None:
    for _ in range(10):
        q, _, _ = random_state(any_model, rng)
        m = any_model.mass_matrix(q)
        assert np.array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0.0


def test_rnea_equals_m_a_plus_h(any_model: HandModel, rng) -> None:
    for _ in range(10):
        q, v, a = random_state(any_model, rng)
        tau = any_model.inverse_dynamics(q, v, a)
        c = any_model.coriolis_matrix(q, v)
        expected = any_model.mass_matrix(q) @ a + c @ v + any_model.gravity_torques(q)
        assert rel_err(tau, expected) <= 1e-10
        assert rel_err(c @ v, any_model.coriolis_vector(q, v)) <= 1e-10
        # ABA inverts RNEA
        assert rel_err(any_model.forward_dynamics(q, v, tau), a) <= 1e-9


def test_mdot_minus_2c_is_skew_symmetric(any_model: HandModel, rng) -> None:
    eps = 1e-6
    for _ in range(5):
        q, v, _ = random_state(any_model, rng)
        mdot = (any_model.mass_matrix(q + eps * v) - any_model.mass_matrix(q - eps * v)) / (2 * eps)
        n = mdot - 2 * any_model.coriolis_matrix(q, v)
        assert np.abs(n + n.T).max() <= 1e-7 * np.abs(mdot).max() + 1e-15


def test_fingertip_jacobians_match_finite_differences(any_model: HandModel, rng) -> None:
    eps = 1e-6
    for _ in range(5):
        q, v, _ = random_state(any_model, rng)
        jac = any_model.fingertip_jacobians(q)
        fd = np.empty_like(jac)
        for k in range(any_model.nv):
            dq = np.zeros(any_model.nv)
            dq[k] = eps
            diff = any_model.fingertip_positions(q + dq) - any_model.fingertip_positions(q - dq)
            fd[:, :, k] = diff / (2 * eps)
        assert np.abs(jac - fd).max() <= 1e-8
        vel = any_model.fingertip_velocities(q, v)
        assert np.allclose(vel, jac @ v, atol=1e-13)
        stacked = any_model.fingertip_jacobian(q)
        assert np.array_equal(stacked[3:6], jac[1])


def test_kinetic_energy_is_half_vmv(any_model: HandModel, rng) -> None:
    q, v, _ = random_state(any_model, rng)
    assert math.isclose(
        any_model.kinetic_energy(q, v), 0.5 * v @ any_model.mass_matrix(q) @ v, rel_tol=1e-12
    )


def test_finger_slices_cover_q_finger_major(preset_model: HandModel) -> None:
    n = preset_model.n_fingers
    assert preset_model.finger_slices == tuple(slice(3 * i, 3 * i + 3) for i in range(n))
    expected = [f"f{i}_{j}" for i in range(1, n + 1) for j in ("mcp", "pip", "dip")]
    assert preset_model.joint_names == expected


# ---------------------------------------------------------------- second engine: MuJoCo
def test_every_preset_matches_mujoco(preset_model: HandModel, rng, tmp_path) -> None:
    """MuJoCo loads the same URDF unchanged and computes the same M and C v + G."""
    mujoco = pytest.importorskip("mujoco")
    path = tmp_path / "hand.urdf"
    path.write_text(urdf_string(preset_model.spec))
    m = mujoco.MjSpec.from_file(str(path)).compile()
    d = mujoco.MjData(m)
    m.opt.gravity[:] = preset_model.gravity_vector
    names = [m.joint(j).name for j in range(m.njnt)]
    assert names == preset_model.joint_names
    for _ in range(5):
        q, v, _ = random_state(preset_model, rng)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        try:
            mujoco.mj_fullM(m, d, full)  # MuJoCo >= 4
        except TypeError:
            mujoco.mj_fullM(m, full, d.qM)  # MuJoCo 3
        assert rel_err(full, preset_model.mass_matrix(q)) <= 1e-10
        assert rel_err(d.qfrc_bias, preset_model.nonlinear_effects(q, v)) <= 1e-10
        tips = preset_model.fingertip_positions(q)
        for i, frame in enumerate(preset_model.tip_frames):
            del frame  # the massless tip link is fused into the distal body by MuJoCo
            distal = m.body(f"f{i + 1}_distal").id
            length = preset_model.spec.fingers[i].phalanges[2].length
            tip = d.xpos[distal] + d.xmat[distal].reshape(3, 3) @ [length, 0.0, 0.0]
            assert np.allclose(tip, tips[i], atol=1e-14)


# ---------------------------------------------------------------- inverse kinematics
@pytest.mark.parametrize("elbow", ["down", "up"])
def test_ik_of_fk_is_identity_on_every_finger(preset_model: HandModel, elbow, rng) -> None:
    for _ in range(10):
        q = rng.uniform(-1.2, 1.2, preset_model.nq)
        for s in preset_model.finger_slices:
            qi = q[s].copy()
            qi[1] = abs(qi[1]) if elbow == "down" else -abs(qi[1])
            q[s] = qi
        tips = preset_model.fingertip_positions(q)
        for i, s in enumerate(preset_model.finger_slices):
            sol = preset_model.inverse_kinematics(i, tips[i], phi=float(q[s].sum()), elbow=elbow)
            assert np.allclose(sol, q[s], atol=1e-9)


def test_ik_rejects_off_plane_and_out_of_reach_targets(paper_model: HandModel) -> None:
    from multifinger.exceptions import UnreachableTargetError

    with pytest.raises(UnreachableTargetError, match="off the plane of finger 1"):
        paper_model.inverse_kinematics(0, [0.115, 0.1537, 0.0], phi=0.5)
    with pytest.raises(UnreachableTargetError, match=r"\(0\.115, 0\.1537, -0\.025\).*reachable"):
        paper_model.inverse_kinematics(0, [0.115, 0.1537, -0.025], phi=math.radians(90))
    q = paper_model.inverse_kinematics(0, [0.115, 0.1537, -0.025], phi=math.radians(49.4))
    assert np.allclose(
        paper_model.fingertip_positions(np.r_[q, 0, 0, 0])[0], [0.115, 0.1537, -0.025], atol=1e-12
    )


# ---------------------------------------------------------------- errors
def test_bad_arguments_raise_package_errors(paper_model: HandModel) -> None:
    with pytest.raises(ShapeError, match=r"q has shape \(5,\), expected \(6,\)"):
        paper_model.mass_matrix(np.zeros(5))
    with pytest.raises(SpecError, match=r"v = .* must be finite"):
        paper_model.coriolis_vector(np.zeros(6), np.full(6, np.nan))
    with pytest.raises(FrameNotFoundError, match=r"'f3_tip' not found.*f1_tip"):
        HandModel(paper_model.model, ["f1_tip", "f3_tip"])
    with pytest.raises(ModelError, match="moves both"):
        HandModel(paper_model.model, ["f1_tip", "f1_distal"])
    free = pin.buildModelFromXML(urdf_string(preset("paper")), pin.JointModelFreeFlyer())
    with pytest.raises(ModelError, match="nq = 13 != nv = 12"):
        HandModel(free, ["f1_tip", "f2_tip"])
    with pytest.raises(ModelError, match="no such URDF"):
        HandModel.from_urdf("/nonexistent/hand.urdf", ["tip"])
    with pytest.raises(SpecError, match="finger = 2 is invalid"):
        paper_model.inverse_kinematics(2, [0, 0, 0], 0.0)


# ---------------------------------------------------------------- a user's URDF: Allegro
def test_allegro_hand_from_example_robot_data(rng) -> None:
    from multifinger.model import ALLEGRO_TIP_FRAMES, allegro_hand

    hand = allegro_hand()
    assert (hand.nq, hand.n_fingers) == (16, 4)
    assert hand.tip_frames == ALLEGRO_TIP_FRAMES
    sizes = sorted(s.stop - s.start for s in hand.finger_slices)
    assert sizes == [4, 4, 4, 4]
    covered = sorted(k for s in hand.finger_slices for k in range(s.start, s.stop))
    assert covered == list(range(16))
    q, _, _ = random_state(hand, rng)
    jac = hand.fingertip_jacobians(q)
    for i, s in enumerate(hand.finger_slices):
        mask = np.ones(16, dtype=bool)
        mask[s] = False
        assert np.all(jac[i][:, mask] == 0.0)
        assert np.abs(jac[i][:, s]).max() > 1e-3
    with pytest.raises(FrameNotFoundError, match=r"link_3\.0_tip"):
        HandModel.from_urdf(_allegro_path(), ["no_such_tip"])


def _allegro_path():
    from multifinger.model import example_robot_data_file

    return example_robot_data_file("allegro_hand_description/urdf/allegro_right_hand.urdf")


# ---------------------------------------------------------------- fingertip radii
def test_tip_radii_default_to_the_spec_or_zero(tmp_path) -> None:
    spec = preset("five")
    hand = HandModel.from_spec(spec)
    assert np.array_equal(hand.tip_radii, [f.tip_radius for f in spec.fingers])
    assert hand.tip_radii.shape == (5,) and hand.tip_radii.min() > 0.0
    path = tmp_path / "paper.urdf"
    path.write_text(urdf_string(preset("paper")))
    tips = preset("paper").tip_frames()
    assert np.array_equal(HandModel.from_urdf(path, tips).tip_radii, [0.0, 0.0])  # point tips
    given = HandModel.from_urdf(path, tips, tip_radii=[0.004, 0.006])
    assert np.array_equal(given.tip_radii, [0.004, 0.006])


@pytest.mark.parametrize(
    "radii", [[0.01], [0.01, -0.001], [0.01, math.nan], [0.01, 0.5], ["big", 0.01]]
)
def test_bad_tip_radii_are_refused(paper_model: HandModel, radii) -> None:
    with pytest.raises(
        ModelError, match=r"tip_radii = .* must be 2 finite radii in \[0, 0.1\] \[m\].*f1_tip"
    ):
        HandModel(paper_model.model, paper_model.tip_frames, tip_radii=radii)
