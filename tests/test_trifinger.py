"""The TriFinger platform: three finger_edu fingers composed into one URDF.

Independent truths: the single ``finger_edu.urdf`` loaded on its own by
Pinocchio, MuJoCo on the written URDF, the published placement and limits,
the finger's STL mesh (tip radius) and Solo's lower-leg inertia (izz).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from multifinger.cli import main
from multifinger.exceptions import ModelError, SpecError, URDFInertialError
from multifinger.model import (
    TRIFINGER_TIP_FRAMES,
    TRIFINGER_UPRIGHT,
    HandModel,
    example_robot_data_file,
    trifinger,
    trifinger_urdf_string,
)
from multifinger.model.trifinger import (
    FINGER_BASE_HEIGHT,
    FINGER_BASE_OFFSET,
    FINGER_EDU_URDF,
    JOINT_LIMITS,
    LOWER_LINK_IZZ,
    TIP_RADIUS,
    TORQUE_LIMIT,
    mesh_package_dirs,
    trifinger_initial_position,
    trifinger_joint_names,
)
from multifinger.model.urdf_check import check_urdf_inertials
from multifinger.urdf import urdf_differences

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "robots" / "trifinger" / "trifinger.urdf"
#: Agreement with MuJoCo (relative, Frobenius/2-norm; measured ~1e-15, asked 1e-8).
MUJOCO_REL = 1e-10


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1e-300))


def rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def hand() -> HandModel:
    return trifinger()


def finger_edu_text(izz: float | None) -> str:
    """finger_edu.urdf as shipped, or with its lower link's izz replaced."""
    root = etree.parse(str(example_robot_data_file(FINGER_EDU_URDF))).getroot()
    if izz is not None:
        root.find("link[@name='finger_lower_link']/inertial/inertia").set("izz", repr(izz))
    return etree.tostring(root, encoding="unicode")


def single_finger(izz: float | None) -> tuple[pin.Model, pin.Data]:
    model = pin.buildModelFromXML(finger_edu_text(izz))
    model.gravity.linear = np.array([0.0, 0.0, -9.81])  # the vertical, in the finger's frame too
    return model, model.createData()


def random_q(rng: np.random.Generator, n: int = 1) -> np.ndarray:
    lo, hi = np.array(JOINT_LIMITS).T
    return rng.uniform(np.tile(lo, 3), np.tile(hi, 3), size=(n, 9))


# ---------------------------------------------------------------- composition
def test_names_order_and_gravity(hand: HandModel) -> None:
    assert hand.tip_frames == ("finger0_tip", "finger120_tip", "finger240_tip")
    assert hand.joint_names == trifinger_joint_names()
    assert hand.joint_names[:3] == [
        "finger0_base_to_upper_joint",
        "finger0_upper_to_middle_joint",
        "finger0_middle_to_lower_joint",
    ]
    assert hand.finger_slices == (slice(0, 3), slice(3, 6), slice(6, 9))
    assert np.allclose(hand.gravity_vector, [0.0, 0.0, -9.81], rtol=0, atol=1e-14)
    assert hand.orientation == TRIFINGER_UPRIGHT


@pytest.mark.parametrize("izz", [LOWER_LINK_IZZ, None], ids=["same_izz", "as_shipped"])
def test_each_finger_block_is_the_single_finger(hand: HandModel, rng, izz) -> None:
    """M, C v + G and G of each finger equal finger_edu.urdf's, loaded on its own.

    With the same lower-link izz the blocks agree to rounding; against the file
    as shipped (izz = 0) M differs by at most the added izz, and G not at all.
    """
    model, data = single_finger(izz)
    for q in random_q(rng, 20):
        v = rng.uniform(-3.0, 3.0, 9)
        m, h, g = hand.mass_matrix(q), hand.nonlinear_effects(q, v), hand.gravity_torques(q)
        for s in hand.finger_slices:
            m1 = pin.crba(model, data, q[s])
            m1 = np.triu(m1) + np.triu(m1, 1).T
            g1 = pin.computeGeneralizedGravity(model, data, q[s])
            assert rel_err(g[s], g1) <= 1e-12
            if izz is None:
                assert np.abs(m[s, s] - m1).max() <= LOWER_LINK_IZZ * (1 + 1e-9)
                continue
            assert rel_err(m[s, s], m1) <= 1e-12
            assert rel_err(h[s], pin.nonLinearEffects(model, data, q[s], v[s])) <= 1e-12
        off = m.copy()
        for s in hand.finger_slices:
            off[s, s] = 0.0
        assert np.all(off == 0.0)  # the fingers do not couple


def test_fingertips_at_the_initial_pose(hand: HandModel) -> None:
    """Tips 120 deg apart about the vertical, where the published placement puts them."""
    q0 = trifinger_initial_position()
    assert q0.tolist() == [0.0, 0.9, -1.7] * 3
    tips = hand.fingertip_positions(q0)
    # Finger 0 is the single finger moved by the published offset (its own
    # base_link puts the finger base at the same height 0.283 m).
    model, data = single_finger(None)
    pin.framesForwardKinematics(model, data, q0[:3])
    alone = data.oMf[model.getFrameId("finger_tip_link")].translation
    shift = np.array([FINGER_BASE_OFFSET, 0.0, 0.0])
    assert np.allclose(tips[0], alone + shift, rtol=0, atol=1e-14)
    for k, angle in enumerate((0, 120, 240)):
        assert np.allclose(tips[k], rz(-math.radians(angle)) @ tips[0], rtol=0, atol=1e-14)
    # Same height, same distance from the axis; the numbers quoted in docs/hands.md.
    assert np.allclose(tips[:, 2], 0.07207, atol=1e-5)
    assert np.allclose(np.hypot(tips[:, 0], tips[:, 1]), 0.08171, atol=1e-5)
    centre = tips.mean(axis=0)
    assert np.allclose(centre[:2], 0.0, atol=1e-15)


def test_finger_bases_are_the_published_placement(hand: HandModel) -> None:
    pin.framesForwardKinematics(hand.model, hand.data, np.zeros(9))
    assert FINGER_BASE_HEIGHT == pytest.approx(0.363 - 0.08)
    assert FINGER_BASE_OFFSET == pytest.approx(-(0.0195 + 0.006 + 0.02))
    for angle in (0, 120, 240):
        pose = hand.data.oMf[hand.model.getFrameId(f"finger{angle}_base_link")]
        turn = rz(-math.radians(angle))
        assert np.allclose(pose.rotation, turn, atol=1e-15)
        assert np.allclose(pose.translation, turn @ [-0.0455, 0.0, 0.283], atol=1e-15)


# ---------------------------------------------------------------- limits
def test_joint_and_effort_limits(hand: HandModel) -> None:
    lo, hi = np.array(JOINT_LIMITS).T
    assert JOINT_LIMITS == ((-0.33, 1.0), (0.0, 1.57), (-2.7, 0.0))
    assert np.array_equal(hand.model.lowerPositionLimit, np.tile(lo, 3))
    assert np.array_equal(hand.model.upperPositionLimit, np.tile(hi, 3))
    assert np.all(hand.model.effortLimit == TORQUE_LIMIT) and TORQUE_LIMIT == 0.396
    assert np.all(hand.model.velocityLimit == 10.0)
    q0 = trifinger_initial_position()
    assert np.all((np.tile(lo, 3) <= q0) & (q0 <= np.tile(hi, 3)))


def test_limit_overrides() -> None:
    weak = trifinger(torque_limit=0.2)
    assert np.all(weak.model.effortLimit == 0.2)
    wide = trifinger(joint_limits="urdf")
    shipped = pin.buildModelFromXML(finger_edu_text(None))
    assert np.array_equal(wide.model.lowerPositionLimit, np.tile(shipped.lowerPositionLimit, 3))
    assert np.allclose(wide.model.upperPositionLimit[:3], [math.pi / 2, math.pi / 2, math.pi])
    # the platform's software limits lie inside the URDF's
    assert np.all(wide.model.lowerPositionLimit <= trifinger().model.lowerPositionLimit)
    assert np.all(wide.model.upperPositionLimit >= trifinger().model.upperPositionLimit)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"torque_limit": 0.0}, r"torque_limit = 0.0 .*> 0 \[N m\]"),
        ({"torque_limit": math.nan}, "torque_limit = nan"),
        ({"joint_limits": "soft"}, "joint_limits = 'soft' .*'platform' or 'urdf'"),
        ({"tip_radius": -0.001}, r"tip_radius = -0.001 .*\[0, 0.1\] \[m\]"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, match) -> None:
    with pytest.raises(SpecError, match=match):
        trifinger(**kwargs)


# ---------------------------------------------------------------- izz and tip radius
def test_lower_link_izz_is_solos_and_mujoco_needs_it() -> None:
    """finger_edu's lower link is Solo's lower leg rounded to 5 decimals (izz -> 0)."""
    solo = etree.parse(str(example_robot_data_file("solo_description/robots/solo.urdf")))
    leg = solo.getroot().find("link[@name='FL_LOWER_LEG']/inertial/inertia")
    assert float(leg.get("izz")) == LOWER_LINK_IZZ
    assert round(float(leg.get("ixx")), 5) == 0.00012 and round(float(leg.get("iyy")), 5) == 0.00012
    composed = etree.fromstring(trifinger_urdf_string().encode())
    for angle in (0, 120, 240):
        inertia = composed.find(f"link[@name='finger{angle}_lower_link']/inertial/inertia")
        assert float(inertia.get("izz")) == LOWER_LINK_IZZ
        assert float(inertia.get("ixx")) == 0.00012  # the rest as shipped
    with pytest.raises(URDFInertialError, match=r"finger_lower_link.*positive definite"):
        check_urdf_inertials(example_robot_data_file(FINGER_EDU_URDF))
    assert check_urdf_inertials(COMMITTED, implausible_inertia="error") == []
    mujoco = pytest.importorskip("mujoco")
    with pytest.raises(ValueError, match="positive eigenvalues"):
        mujoco_model(mujoco, example_robot_data_file(FINGER_EDU_URDF))


def test_tip_radius_is_the_meshs_tip_sphere(hand: HandModel) -> None:
    """The vertices of lower_link.stl below the tip centre lie 9.4-9.5 mm from it."""
    trimesh = pytest.importorskip("trimesh")
    assert np.array_equal(hand.tip_radii, [TIP_RADIUS] * 3) and TIP_RADIUS == 0.0095
    stl = example_robot_data_file("finger_edu_description/meshes/lower_link.stl")
    vertices = trimesh.load(str(stl)).vertices
    centre = np.array([0.0, -0.008, -0.16])  # finger_lower_to_tip_joint's origin
    below = vertices[vertices[:, 2] < centre[2]]
    distance = np.linalg.norm(below - centre, axis=1)
    assert len(below) > 50
    assert distance.max() == pytest.approx(TIP_RADIUS, abs=1e-6)
    assert distance.min() > TIP_RADIUS - 0.2e-3
    assert np.array_equal(trifinger(tip_radius=0.01).tip_radii, [0.01] * 3)


# ---------------------------------------------------------------- the written URDF
def mujoco_model(mujoco, path: Path):  # type: ignore[no-untyped-def]
    """MuJoCo's model of a URDF with mesh loading turned off (mesh geoms dropped)."""
    spec = mujoco.MjSpec.from_file(str(path))
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    return spec.compile()


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("trifinger") / "trifinger.urdf"
    assert main(["urdf", "trifinger", "-o", str(path)]) == 0
    return path


def test_written_urdf_loads_unchanged_in_pinocchio(written: Path, hand: HandModel, rng) -> None:
    assert written.read_text(encoding="utf-8") == trifinger_urdf_string()
    again = HandModel.from_urdf(
        written, TRIFINGER_TIP_FRAMES, orientation=TRIFINGER_UPRIGHT, implausible_inertia="error"
    )
    assert again.joint_names == hand.joint_names
    for q in random_q(rng, 3):
        assert np.array_equal(again.mass_matrix(q), hand.mass_matrix(q))
    # the meshes resolve: 7 visuals per finger (4 base parts, upper, middle, lower)
    geometry = pin.buildGeomFromUrdf(
        hand.model, str(written), pin.GeometryType.VISUAL, package_dirs=mesh_package_dirs()
    )
    assert geometry.ngeoms == 21
    assert all(Path(o.meshPath).is_file() for o in geometry.geometryObjects)


def test_mujoco_agrees_on_m_and_bias(written: Path, hand: HandModel, rng) -> None:
    """M and C v + G of MuJoCo on the written URDF (meshes off) equal Pinocchio's."""
    mujoco = pytest.importorskip("mujoco")
    m = mujoco_model(mujoco, written)
    d = mujoco.MjData(m)
    m.opt.gravity[:] = hand.gravity_vector
    assert [m.joint(j).name for j in range(m.njnt)] == hand.joint_names
    worst_m = worst_h = 0.0
    for q in random_q(rng, 20):
        v = rng.uniform(-3.0, 3.0, 9)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        try:
            mujoco.mj_fullM(m, d, full)  # MuJoCo >= 4
        except TypeError:
            mujoco.mj_fullM(m, full, d.qM)  # MuJoCo 3
        worst_m = max(worst_m, rel_err(full, hand.mass_matrix(q)))
        worst_h = max(worst_h, rel_err(d.qfrc_bias, hand.nonlinear_effects(q, v)))
        tips = hand.fingertip_positions(q)
        for k, angle in enumerate((0, 120, 240)):
            body = m.body(f"finger{angle}_lower_link").id
            tip = d.xpos[body] + d.xmat[body].reshape(3, 3) @ [0.0, -0.008, -0.16]
            assert np.allclose(tip, tips[k], rtol=0, atol=1e-12)
    assert worst_m <= MUJOCO_REL and worst_h <= MUJOCO_REL, (worst_m, worst_h)


def test_committed_robot_folder_is_fresh() -> None:
    # as documents, numbers to 1e-9 (not bytes: the last digit is the processor's)
    assert urdf_differences(trifinger_urdf_string(), COMMITTED.read_text(encoding="utf-8")) == [], (
        "robots/trifinger/trifinger.urdf is stale: regenerate it with "
        "multifinger urdf trifinger -o robots/trifinger/trifinger.urdf"
    )
    assert "package://example-robot-data/robots/finger_edu_description/meshes/" in (
        COMMITTED.read_text(encoding="utf-8")
    )
    assert (COMMITTED.parent / "README.md").is_file()


def test_info_trifinger(capsys) -> None:
    assert main(["info", "trifinger"]) == 0
    out = capsys.readouterr().out
    assert "hand: trifinger   fingers: 3   joints: 9" in out
    assert "finger240_tip: (" in out


def test_missing_example_robot_data_is_one_clear_error(monkeypatch) -> None:
    import importlib

    # the module, not the function multifinger.model re-exports under its name
    tf = importlib.import_module("multifinger.model.trifinger")

    def missing(relative: str) -> Path:
        raise ModelError("example-robot-data is not installed: pip install example-robot-data")

    tf._finger_edu.cache_clear()
    monkeypatch.setattr(tf, "example_robot_data_file", missing)
    try:
        with pytest.raises(ModelError, match="example-robot-data is not installed"):
            trifinger()
    finally:
        tf._finger_edu.cache_clear()
