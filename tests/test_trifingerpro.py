"""The TriFingerPro: robot_properties_fingers' trifingerpro.urdf as a hand.

Independent truths: robot_properties_fingers' own forward kinematics
(``Kinematics`` on the file as shipped), the file's joint origins composed by
hand in numpy, its joint limits read with lxml, the tip mesh's vertices, the
potential energy's finite differences and the Edu's reach.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from multifinger.cli import main
from multifinger.exceptions import ModelError, SpecError
from multifinger.model import TRIFINGER_UPRIGHT, HandModel, resolve_hand, trifinger
from multifinger.model.trifinger import (
    PRO_HOLDER_HEIGHT,
    TORQUE_LIMIT,
    TRIFINGERPRO_TIP_FRAMES,
    VELOCITY_LIMIT,
    pro_mesh_package_dirs,
    trifingerpro,
    trifingerpro_joint_names,
    trifingerpro_tip_radius,
    trifingerpro_urdf_path,
    trifingerpro_urdf_string,
)
from multifinger.rrc.task import MAX_CENTRE_RADIUS, MIN_HEIGHT
from multifinger.urdf import urdf_differences

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "robots" / "trifingerpro" / "trifingerpro.urdf"


@pytest.fixture(scope="module")
def hand() -> HandModel:
    return trifingerpro()


@pytest.fixture(scope="module")
def shipped() -> etree._Element:
    """The URDF as robot_properties_fingers ships it."""
    return etree.parse(str(trifingerpro_urdf_path())).getroot()


def random_q(hand: HandModel, rng: np.random.Generator, n: int) -> np.ndarray:
    m = hand.model
    return rng.uniform(m.lowerPositionLimit, m.upperPositionLimit, size=(n, m.nq))


def _xyz(joint: etree._Element) -> np.ndarray:
    origin = joint.find("origin")
    return np.array([float(x) for x in origin.get("xyz", "0 0 0").split()])


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    return pin.exp3(np.asarray(axis, dtype=float) * angle)


def tips_by_hand(root: etree._Element, q: np.ndarray) -> np.ndarray:
    """Fingertip positions composed from the file's joint origins and axes in numpy."""
    joints = {j.get("name"): j for j in root.iter("joint")}
    holder = _xyz(joints["base_to_upper_holder_joint"])
    out = []
    for k, angle in enumerate((0, 120, 240)):
        rpy = [
            float(x) for x in joints[f"holder_to_finger_{angle}"].find("origin").get("rpy").split()
        ]
        assert rpy[:2] == [0.0, 0.0]
        rotation, position = _rot([0, 0, 1], rpy[2]), holder.copy()
        for i, name in enumerate(
            (
                "finger_base_to_upper_joint",
                "finger_upper_to_middle_joint",
                "finger_middle_to_lower_joint",
            )
        ):
            j = joints[f"{name}_{angle}"]
            position = position + rotation @ _xyz(j)
            axis = [float(x) for x in j.find("axis").get("xyz").split()]
            rotation = rotation @ _rot(axis, q[3 * k + i])
        position = position + rotation @ _xyz(joints[f"finger_lower_to_tip_joint_{angle}"])
        out.append(position)
    return np.array(out)


# ---------------------------------------------------------------- kinematics
def test_names_order_frames_and_gravity(hand: HandModel) -> None:
    assert hand.model.name == "trifingerpro"
    assert (
        hand.tip_frames
        == TRIFINGERPRO_TIP_FRAMES
        == (
            "finger_tip_link_0",
            "finger_tip_link_120",
            "finger_tip_link_240",
        )
    )
    assert hand.joint_names == trifingerpro_joint_names()
    assert hand.joint_names[3] == "finger_base_to_upper_joint_120"
    assert hand.finger_slices == (slice(0, 3), slice(3, 6), slice(6, 9))
    assert np.allclose(hand.gravity_vector, [0.0, 0.0, -9.81], rtol=0, atol=1e-14)
    assert hand.orientation == TRIFINGER_UPRIGHT
    assert resolve_hand("trifingerpro").model.name == "trifingerpro"


def test_fingertips_match_robot_properties_fingers_kinematics(hand: HandModel, rng) -> None:
    """robot_properties_fingers' own forward kinematics on the file as shipped."""
    from robot_properties_fingers import Kinematics

    theirs = Kinematics(trifingerpro_urdf_path(), TRIFINGERPRO_TIP_FRAMES)
    for q in [np.array([0.0, 0.9, -1.7] * 3), *random_q(hand, rng, 10)]:
        assert np.allclose(
            hand.fingertip_positions(q), theirs.forward_kinematics(q), rtol=0, atol=1e-12
        )


def test_fingertips_match_the_joint_origins_composed_by_hand(hand, shipped, rng) -> None:
    for q in [np.zeros(9), np.array([0.0, 0.9, -1.7] * 3), *random_q(hand, rng, 10)]:
        assert np.allclose(hand.fingertip_positions(q), tips_by_hand(shipped, q), atol=1e-12)


def test_platform_frame_and_initial_pose(hand: HandModel) -> None:
    """The base at the floor's centre (as trifinger_simulation loads it): the holder 0.29 m up,
    the initial pose's tips 120 deg apart at one height, 79 mm above the floor."""
    pin.framesForwardKinematics(hand.model, hand.data, np.zeros(9))
    holder = hand.data.oMf[hand.model.getFrameId("upper_holder_link")]
    assert np.allclose(holder.translation, [0.0, 0.0, PRO_HOLDER_HEIGHT], atol=0)
    tips = hand.fingertip_positions(np.array([0.0, 0.9, -1.7] * 3))
    for k, angle in enumerate((0, 120, 240)):
        turn = _rot([0, 0, 1], -math.radians(angle))
        assert np.allclose(tips[k], turn @ tips[0], atol=1e-14)
    assert np.allclose(tips[:, 2], 0.0790693, atol=1e-6)
    # the straight finger (q = 0) reaches 0.32 m down from the holder: 30 mm below the floor
    assert hand.fingertip_positions(np.zeros(9))[0][2] == pytest.approx(0.29 - 0.32, abs=1e-12)


# ---------------------------------------------------------------- dynamics
def test_mass_matrix_is_symmetric_positive_definite(hand: HandModel, rng) -> None:
    for q in random_q(hand, rng, 20):
        m = hand.mass_matrix(q)
        assert np.array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 1e-6
        for s in hand.finger_slices:  # the fingers do not couple
            rest = np.delete(m[s], range(s.start, s.stop), axis=1)
            assert np.all(rest == 0.0)


def test_gravity_torque_is_the_potential_energys_gradient(hand: HandModel, rng) -> None:
    """G(q) = dV/dq, V = -m g . c(q) from the centre of mass, by central differences."""
    model = hand.model
    data = model.createData()
    mass = sum(i.mass for i in model.inertias)
    assert mass == pytest.approx(3 * (0.26689 + 0.27163 + 0.05569 + 0.0092))
    g = np.array([0.0, 0.0, -9.81])

    def energy(q: np.ndarray) -> float:
        return float(-mass * g @ pin.centerOfMass(model, data, q))

    h = 1e-6
    for q in random_q(hand, rng, 10):
        grad = [(energy(q + h * e) - energy(q - h * e)) / (2 * h) for e in np.eye(9)]
        assert np.allclose(hand.gravity_torques(q), grad, rtol=0, atol=1e-7)


# ---------------------------------------------------------------- limits and tip
def test_joint_limits_are_the_urdfs_and_the_platforms(hand: HandModel, shipped) -> None:
    joints = {
        j.get("name"): j.find("limit") for j in shipped.iter("joint") if j.get("type") == "revolute"
    }
    lo = [float(joints[n].get("lower")) for n in hand.joint_names]
    hi = [float(joints[n].get("upper")) for n in hand.joint_names]
    assert np.array_equal(hand.model.lowerPositionLimit, lo)
    assert np.array_equal(hand.model.upperPositionLimit, hi)
    assert lo[:3] == [-0.33, 0.0, -2.7] and hi[:3] == [1.0, 1.57, 0.0]
    # the file's effort and velocity say 1000: the platform's limits replace them
    assert {joints[n].get("effort") for n in hand.joint_names} == {"1000"}
    assert TORQUE_LIMIT == 0.396 and VELOCITY_LIMIT == 10.0
    assert np.all(hand.model.effortLimit == TORQUE_LIMIT)
    assert np.all(hand.model.velocityLimit == VELOCITY_LIMIT)
    assert np.all(trifingerpro(torque_limit=0.2).model.effortLimit == 0.2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"torque_limit": math.nan}, "torque_limit"),
        ({"tip_radius": -0.01}, "tip_radius"),
    ],
)
def test_bad_arguments_name_the_field(kwargs, match) -> None:
    with pytest.raises(SpecError, match=match):
        trifingerpro(**kwargs)


def test_tip_radius_is_the_tip_meshs_sphere(hand: HandModel) -> None:
    import trimesh

    mesh = trimesh.load(
        str(Path(pro_mesh_package_dirs()[0]) / "robot_properties_fingers/meshes/pro/tip_sim.stl"),
        force="mesh",
    )
    v = np.asarray(mesh.vertices)
    d = np.linalg.norm(v, axis=1)
    # the whole mesh keeps 10 mm from the tip frame, and its lower half lies on that sphere
    assert d.min() == pytest.approx(0.01, abs=1e-6)
    assert np.allclose(d[v[:, 2] <= 0.0], 0.01, atol=1e-6)
    assert trifingerpro_tip_radius() == 0.01
    assert np.all(hand.tip_radii == 0.01)


# ---------------------------------------------------------------- reach
def _reach(hand: HandModel, rng: np.random.Generator, samples: int = 40000) -> np.ndarray:
    """Which of 300 random arena points at the cube's mid-height each finger reaches (3, 300).

    A finger reaches a point when one of ``samples`` uniform configurations
    inside the joint limits puts its fingertip centre within 1 cm of it.
    """
    from scipy.spatial import cKDTree

    m = hand.model
    data = m.createData()
    tips = np.empty((samples, 3, 3))
    for i, q in enumerate(random_q(hand, rng, samples)):
        pin.framesForwardKinematics(m, data, q)
        for k, f in enumerate(hand.tip_frame_ids):
            tips[i, k] = data.oMf[f].translation
    r = MAX_CENTRE_RADIUS * np.sqrt(rng.uniform(size=300))
    a = rng.uniform(0.0, 2 * math.pi, 300)
    points = np.c_[r * np.cos(a), r * np.sin(a), np.full(300, MIN_HEIGHT)]
    return np.array([cKDTree(tips[:, k]).query(points)[0] < 0.01 for k in range(3)])


def test_every_finger_reaches_most_of_the_arena_where_the_edu_does_not() -> None:
    """Measured (seed 0, 40 000 configurations): each Pro finger reaches 84-88 % of the
    arena at the cube's mid-height, all three 60 %; each Edu finger 51-58 %, all three 5 %.
    (With 400 000 configurations: Pro 86-89 % and 64 %, Edu 55-64 % and 11 %.)"""
    pro = _reach(trifingerpro(), np.random.default_rng(0))
    edu = _reach(trifinger(), np.random.default_rng(0))
    assert pro.mean(axis=1).min() >= 0.8 and pro.all(axis=0).mean() >= 0.5
    assert edu.mean(axis=1).max() < 0.7 and edu.all(axis=0).mean() < 0.2


# ---------------------------------------------------------------- collision, files
def test_link_collision_geometry_is_the_urdfs_meshes(hand: HandModel) -> None:
    from multifinger.simulation.link_contacts import LinkContacts
    from multifinger.synthesis.search import collision_for

    collision = collision_for(hand)
    assert collision.source == "URDF" and len(collision.geometry.geometryObjects) == 12
    assert [r.finger for r in collision.roles] == [0] * 4 + [1] * 4 + [2] * 4
    capsules = LinkContacts.of(hand).capsules
    assert [c.link for c in capsules[:4]] == [
        "finger_upper_link_0",
        "finger_middle_link_0",
        "finger_lower_link_0",
        "finger_tip_link_0",
    ]
    # the tip's stem is left of the tip mesh once the tip sphere owns its part
    tip = capsules[3]
    assert tip.radius == pytest.approx(0.01, abs=1e-4)
    assert min(np.linalg.norm(tip.start), np.linalg.norm(tip.end)) >= 0.01 - 1e-9


def test_written_urdf_resolves_its_meshes_and_the_committed_file_is_fresh(
    tmp_path, hand: HandModel
) -> None:
    path = tmp_path / "trifingerpro.urdf"
    assert main(["urdf", "trifingerpro", "-o", str(path)]) == 0
    assert path.read_text(encoding="utf-8") == trifingerpro_urdf_string()
    again = HandModel.from_urdf(path, TRIFINGERPRO_TIP_FRAMES, implausible_inertia="error")
    assert again.joint_names == hand.joint_names
    geometry = pin.buildGeomFromUrdf(
        hand.model, str(path), pin.GeometryType.VISUAL, package_dirs=pro_mesh_package_dirs()
    )
    meshes = [o.meshPath for o in geometry.geometryObjects if o.meshPath.endswith(".stl")]
    # the holder; per finger upper, middle, lower link, tip and two motors
    assert len(meshes) == 1 + 3 * 6 and all(Path(m).is_file() for m in meshes)
    assert (
        urdf_differences(trifingerpro_urdf_string(), COMMITTED.read_text(encoding="utf-8")) == []
    ), (
        "robots/trifingerpro/trifingerpro.urdf is stale: regenerate it with "
        "multifinger urdf trifingerpro -o robots/trifingerpro/trifingerpro.urdf"
    )
    assert (COMMITTED.parent / "README.md").is_file()


def test_missing_robot_properties_fingers_is_one_clear_error(monkeypatch) -> None:
    import builtins
    import importlib

    tf = importlib.import_module("multifinger.model.trifinger")
    real = builtins.__import__

    def no_rpf(name, *args, **kwargs):
        if name == "robot_properties_fingers":
            raise ImportError(name)
        return real(name, *args, **kwargs)

    tf._finger_pro.cache_clear()
    tf.trifingerpro_tip_radius.cache_clear()
    monkeypatch.setattr(builtins, "__import__", no_rpf)
    try:
        with pytest.raises(ModelError, match="pip install robot-properties-fingers"):
            trifingerpro()
    finally:
        monkeypatch.undo()
        tf._finger_pro.cache_clear()
        tf.trifingerpro_tip_radius.cache_clear()


def test_mujoco_agrees_on_m_and_bias(tmp_path, hand: HandModel, rng) -> None:
    """M and C v + G of MuJoCo on the written URDF (meshes off) equal Pinocchio's."""
    mujoco = pytest.importorskip("mujoco")
    path = tmp_path / "trifingerpro.urdf"
    path.write_text(trifingerpro_urdf_string(), encoding="utf-8")
    spec = mujoco.MjSpec.from_file(str(path))
    for geom in list(spec.geoms):
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH:
            spec.delete(geom)
    for mesh in list(spec.meshes):
        spec.delete(mesh)
    m = spec.compile()
    d = mujoco.MjData(m)
    m.opt.gravity[:] = hand.gravity_vector
    assert [m.joint(j).name for j in range(m.njnt)] == hand.joint_names
    for q in random_q(hand, rng, 10):
        v = rng.uniform(-3.0, 3.0, 9)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        full = np.zeros((m.nv, m.nv))
        try:
            mujoco.mj_fullM(m, d, full)  # MuJoCo >= 4
        except TypeError:
            mujoco.mj_fullM(m, full, d.qM)  # MuJoCo 3
        # the written file's 12 digits against the model's full precision
        assert np.allclose(full, hand.mass_matrix(q), rtol=1e-8, atol=1e-12)
        assert np.allclose(d.qfrc_bias, hand.nonlinear_effects(q, v), rtol=1e-8, atol=1e-10)
