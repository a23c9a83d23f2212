"""Finger links against the free object (simulation/link_contacts.py, objects/link_kernels.py).

Truths: coal's capsule distances (the geometry); a phalanx pressed on a box
face stops where the commanded torque, through the Jacobian Pinocchio gives
of its contact point, balances k times the depth coal measures; the hand's
and the object's momentum equations rebuilt from one step's force; the
object's momentum over a push equals the logged link impulses; a
frictionless bounce does not gain energy; a box laid on the straight fingers
rests on their links (their forces carry m g) and falls through them with the
links off; a run in chunks or pickled equals the whole run.
"""

from __future__ import annotations

import pickle

import coal
import numpy as np
import pinocchio as pin
import pytest

from multifinger.contact import CoulombContact
from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel
from multifinger.objects import (
    BodyState,
    Box,
    Capsule,
    Cylinder,
    Ground,
    ObjectScene,
    Sphere,
    kernels,
)
from multifinger.objects.link_kernels import capsule_contacts
from multifinger.scenarios.toml_io import scenario_from_dict
from multifinger.simulation.link_contacts import LinkCapsule, LinkContacts, _capsule_of
from multifinger.simulation.object_world import ObjectWorld
from multifinger.simulation.plants import PinocchioPlant
from multifinger.synthesis.search import collision_for

K, D_N = 1000.0, 1.0  # [N/m], [N s/m]: the fingertip law, the links' too


@pytest.fixture(scope="module")
def hand():
    """The tripod preset without gravity (the box is held by the finger and a wall)."""
    return HandModel.from_spec("three", gravity=0.0)


def _coal_shape(obj):
    if obj.kind == "box":
        return coal.Box(*obj.size)
    if obj.kind == "sphere":
        return coal.Sphere(obj.radius)
    if obj.kind == "cylinder":
        return coal.Cylinder(obj.radius, obj.length)
    return coal.Capsule(obj.radius, obj.length)


def _coal_distance(shape_a, pose_a, shape_b, pose_b) -> float:
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    request.gjk_tolerance = 1e-10  # (coal's default 1e-6 is half a micrometre off here)
    return coal.distance(shape_a, pose_a, shape_b, pose_b, request, result)


@pytest.mark.parametrize(
    "obj",
    [
        Box(0.1, (0.06, 0.04, 0.03)),
        Sphere(0.1, 0.025),
        Cylinder(0.1, 0.02, 0.05),
        Capsule(0.1, 0.015, 0.04),
    ],
    ids=lambda o: o.kind,
)
def test_capsule_depths_are_coals_capsule_distances(obj):
    """The segment search against coal's exact capsule–shape distance, apart and penetrating.

    Where the segment itself enters the shape, coal's depth (EPA) is the
    distance that separates the whole capsule, ours the deepest point's.
    """
    rng = np.random.default_rng(7)
    rotation = pin.exp3(rng.normal(size=3))
    position = np.array([0.01, -0.02, 0.03])
    m = 200
    starts = position + rng.uniform(-0.05, 0.05, (m, 3))
    ends = starts + rng.normal(size=(m, 3)) * 0.02
    radius = rng.uniform(0.002, 0.008, m)
    depth, out = np.zeros(m), np.zeros((3, m, 3))
    shape = kernels.shape_parameters(obj)
    capsule_contacts(shape, position, rotation, starts, ends, radius, depth, *out)
    target, pose = _coal_shape(obj), coal.Transform3s(rotation, position)
    checked = shallow = 0
    for i in range(m):
        axis = ends[i] - starts[i]
        length = float(np.linalg.norm(axis))
        frame = pin.SE3(_z_to(axis / length), 0.5 * (starts[i] + ends[i]))
        truth = -_coal_distance(
            coal.Capsule(radius[i], length),
            coal.Transform3s(frame.rotation, frame.translation),
            target,
            pose,
        )
        if truth < -0.01:  # far apart: coal's and ours agree, nothing to learn
            continue
        checked += 1
        if depth[i] <= radius[i]:  # the segment outside the shape: r - distance, exactly
            assert depth[i] == pytest.approx(truth, abs=1e-7), (i, depth[i], truth)
            shallow += depth[i] > 0.0
        else:  # inside: our depth is the deepest segment point's, at most the escape distance
            assert depth[i] <= truth + 1e-6, (i, depth[i], truth)  # (EPA: to 1e-6)
    assert checked > 40 and shallow > 5  # penetrating ones among them


def _z_to(direction):
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, direction)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return np.eye(3)
    return pin.exp3(axis / s * np.arctan2(s, float(z @ direction)))


def test_a_generated_hands_capsules_are_its_phalanges_cut_at_knuckles_and_tip(hand):
    links = LinkContacts.of(hand)
    assert links.names[:3] == ("f1_proximal", "f1_intermediate", "f1_distal")
    spec = hand.spec.fingers[0]
    radius = spec.phalanges[0].radius
    lengths = [p.length for p in spec.phalanges]
    got = [c.length for c in links.capsules[:3]]
    # the intermediate starts one radius past the knuckle; the distal also stops
    # one tip radius short of the tip centre
    expected = [lengths[0], lengths[1] - radius, lengths[2] - radius - spec.tip_radius]
    assert got == pytest.approx(expected, abs=1e-12)
    assert all(c.radius == radius for c in links.capsules)


def test_bounding_capsules_contain_the_urdf_shapes():
    """A box's and a mesh hull's capsule hold every corner / vertex (conservative)."""
    from multifinger.model.resolve import resolve_hand

    checked = 0
    for name in ("allegro", "trifinger"):
        h = resolve_hand(name)
        for g in collision_for(h).geometry.geometryObjects:
            if not isinstance(g.geometry, (coal.Box, coal.ConvexBase)):
                continue
            a, b, radius, shape = _capsule_of(g.geometry, g.placement)  # before any cut
            checked += 1
            if shape == "box":
                half = np.asarray(g.geometry.halfSide)
                corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
                points = np.array([g.placement.act(p) for p in corners * half])
            else:
                points = np.array([g.placement.act(p) for p in np.asarray(g.geometry.points())])
            u = b - a
            t = np.clip((points - a) @ u / max(u @ u, 1e-30), 0.0, 1.0)
            gap = np.linalg.norm(points - (a + t[:, None] * u), axis=1)
            assert gap.max() <= radius + 1e-9, (name, g.name, gap.max(), radius)
            assert gap.max() >= radius - 1e-9  # and touches it: the radius is not padded
    assert checked > 20


# ---------------------------------------------------------------- a phalanx on a box face
Q0 = np.array([0.0, 0.3, -1.2])  # finger 1: the intermediate phalanx tilted up, the distal away


def _pressed(hand, *, links: bool, seconds: float = 2.0, h: float = 1e-3):
    """Finger 1's intermediate phalanx swept into a box's face held against a wall.

    The MCP gets 0.02 N m; PIP and DIP are held near their start by soft PD
    torques; the 1 kg box's far face rests on a wall (a ground plane facing
    -y), so it cannot be pushed away. No fingertip reaches the box.
    """
    q0 = np.zeros(hand.nq)
    q0[:3] = Q0
    contacts = LinkContacts.of(hand)
    _, ends = contacts.segments(hand, q0)
    face = ends[1, 1] + 0.005 + 0.002  # 2 mm above the intermediate's capsule
    size = (0.03, 0.02, 0.03)
    box = Box(1.0, size)
    wall = Ground((0.0, face + size[1], 0.0), (0.0, -1.0, 0.0), 0.5, 2000.0, 2.0)
    scene = ObjectScene([box], wall, hand.gravity_vector)
    law = CoulombContact(stiffness=K, damping=D_N, friction=0.8)
    start = BodyState(position=(float(ends[1, 0]), face + 0.5 * size[1], -0.035))
    world = ObjectWorld(scene, law, hand.tip_radii, start, links=contacts if links else None)
    plant = PinocchioPlant(hand, world=world)
    plant.reset(q0, np.zeros(hand.nq), h)
    ff, kp = np.zeros(hand.nq), np.full(hand.nq, 0.05)
    ff[0], kp[0] = 0.02, 0.0
    damp = np.full(hand.nq, 2e-5)
    damp[0] = 1e-4

    def command() -> np.ndarray:
        return ff - kp * (plant.q - q0) - damp * plant.v

    for _ in range(round(seconds / h)):
        plant.kinematics()
        plant.step(command())
    plant.kinematics()
    return plant, world, command(), box


def _intermediate_penetration(hand, q, world, box) -> float:
    """coal's penetration of finger 1's intermediate capsule into the box [m]."""
    g = next(
        g for g in collision_for(hand).geometry.geometryObjects if g.name == "f1_intermediate_0"
    )
    data = hand.model.createData()
    pin.forwardKinematics(hand.model, data, q)
    pose = data.oMi[g.parentJoint] * g.placement
    shape = coal.Capsule(g.geometry.radius, 2.0 * g.geometry.halfLength)
    rotation = world.row[3:12].reshape(3, 3).copy()
    return -_coal_distance(
        shape,
        coal.Transform3s(pose.rotation, pose.translation),
        coal.Box(*box.size),
        coal.Transform3s(rotation, world.row[:3].copy()),
    )


def test_a_phalanx_pressed_on_a_face_stops_at_the_depth_the_stiffness_predicts(hand):
    """At rest: tau = J_cᵀ F (Pinocchio's Jacobian at the contact point), F.n = k depth (coal)."""
    plant, world, tau, box = _pressed(hand, links=True)
    link = world.link
    assert np.abs(plant.v).max() < 0.01  # at rest
    assert link.near.tolist() == [0, 1, 0, 0, 0, 0, 0, 0, 0]  # the intermediate only
    assert not np.any(world.depth > 0)  # no fingertip touches
    force, point = link.force[1], link.points[1]
    # the Jacobian of the intermediate's material point at the contact point
    data = hand.model.createData()
    pin.computeJointJacobians(hand.model, data, plant.q)
    joint = hand.model.getJointId("f1_pip")
    jac = pin.getJointJacobian(hand.model, data, joint, pin.LOCAL_WORLD_ALIGNED)
    jac_c = jac[:3] - pin.skew(point - data.oMi[joint].translation) @ jac[3:]
    # the hand's statics: tau - J_c^T F = 0 (F: the link's force on the box)
    assert jac_c.T @ force == pytest.approx(tau, abs=2e-3 * np.abs(tau).max())
    # the normal force is k times the penetration coal measures
    normal = -link.normals[1]  # into the box
    depth = _intermediate_penetration(hand, plant.q, world, box)
    assert 1e-4 < depth < 1e-3
    assert force @ normal == pytest.approx(K * depth, rel=2e-3)
    assert link.depth[1] == pytest.approx(depth, abs=2e-9)  # the search's flat tolerance
    # the friction stays inside the cone (sticking)
    tangential = np.linalg.norm(force - (force @ normal) * normal)
    assert tangential < 0.8 * (force @ normal) and link.sliding[1] == 0.0


def test_without_link_contacts_the_finger_passes_through(hand):
    """The same torques with contact.links off: the phalanx sinks centimetres into the box."""
    plant, world, _, box = _pressed(hand, links=False, seconds=0.5)
    assert _intermediate_penetration(hand, plant.q, world, box) > 5e-3
    assert world.link.force.shape == (0, 3)


def test_one_step_gives_the_hand_and_the_object_equal_and_opposite_forces(hand):
    """M Δv = h(τ - b - J_cᵀF'), m Δv_o = h F', I Δω = h (c - p) × F' with one F'."""
    plant, world, tau, _ = _pressed(hand, links=True, seconds=0.05)
    model, h = hand.model, 1e-3
    link = world.link
    assert link.near[1] == 1.0
    q, v = plant.q.copy(), plant.v.copy()
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.nonLinearEffects(model, data, q, v).copy()
    jac_c = link.jacobian[1].copy()
    point = link.points[1].copy()
    p0, w0 = world.row[:3].copy(), world.row[15:18].copy()
    v0 = world.row[12:15].copy()
    momentum0 = world.scene.angular_momenta[0].copy()
    ground0 = world.scene  # the wall also pushes the box: take its force from the report
    plant.step(tau)
    force = link.force[1].copy()  # applied over the step
    assert np.allclose(mass @ (plant.v - v), h * (tau - bias - jac_c.T @ force), atol=1e-12)
    wall = ground0.step_buffers()[-1]  # the wall's contacts over the step: force columns 4:7
    wall_force = wall[:, 4:7].sum(axis=0)
    wall_torque = np.cross(wall[:, 1:4] - p0, wall[:, 4:7]).sum(axis=0)
    m = world.object.mass
    assert m * (world.row[12:15] - v0) == pytest.approx(h * (force + wall_force), abs=1e-12)
    change = world.scene.angular_momenta[0] - momentum0
    torque = np.cross(point - p0, force) + wall_torque
    assert change == pytest.approx(h * torque, abs=1e-14)
    assert np.linalg.norm(np.cross(point - p0, force)) > 1e-4  # a real moment
    del w0


def _free_box(hand, law, velocity, h):
    """A free 30 g box (no wall) near finger 1's intermediate phalanx, moving at it."""
    q0 = np.zeros(hand.nq)
    q0[:3] = Q0
    contacts = LinkContacts.of(hand)
    _, ends = contacts.segments(hand, q0)
    size = (0.03, 0.02, 0.03)
    box = Box(0.03, size)
    scene = ObjectScene([box], None, hand.gravity_vector)
    centre = (float(ends[1, 0]) + 0.006, ends[1, 1] + 0.005 + 0.001 + 0.5 * size[1], -0.035)
    world = ObjectWorld(
        scene, law, hand.tip_radii, BodyState(position=centre, velocity=velocity), links=contacts
    )
    plant = PinocchioPlant(hand, world=world)
    plant.reset(q0, np.zeros(hand.nq), h)
    return plant, world


def test_a_push_moves_the_object_by_the_link_impulses(hand):
    """The finger pushes a free box off-centre: Δ(m v) = Σ h F', ΔL = Σ h (c - p) × F'."""
    h = 1e-3
    plant, world = _free_box(hand, CoulombContact(K, D_N, 0.8), (0.0, 0.0, 0.0), h)
    tau = np.zeros(hand.nq)
    tau[0] = 0.01
    m = world.object.mass
    impulse, angular = np.zeros(3), np.zeros(3)
    v0, l0 = world.row[12:15].copy(), world.scene.angular_momenta[0].copy()
    touched = 0
    for _ in range(300):
        plant.kinematics()
        p = world.row[:3].copy()
        points = world.link.points.copy()
        plant.step(tau - 1e-4 * plant.v)
        force = world.link.force
        impulse += h * force.sum(axis=0)
        angular += h * np.cross(points - p, force).sum(axis=0)
        touched += int(world.link.near.any())
    assert touched > 5 and not np.any(world.depth > 0)  # the links pushed, no fingertip
    assert m * (world.row[12:15] - v0) == pytest.approx(impulse, abs=1e-12)
    assert world.scene.angular_momenta[0] - l0 == pytest.approx(angular, abs=1e-14)
    assert impulse[1] > 1e-4 and np.linalg.norm(angular) > 1e-7  # pushed up, and turned


def test_a_frictionless_bounce_does_not_gain_energy(hand):
    """A box thrown at a free finger (μ = 0, no damping) bounces off with no more energy."""
    h = 1e-4
    law = CoulombContact(K, 0.0, 0.0, tangential_damping=0.0)
    plant, world = _free_box(hand, law, (0.0, -0.1, 0.0), h)
    model = hand.model
    data = model.createData()

    def energy() -> float:
        mass = pin.crba(model, data, plant.q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        return 0.5 * plant.v @ mass @ plant.v + float(world.scene.kinetic_energy()[0])

    before = energy()
    touched = False
    zero = np.zeros(hand.nq)
    for _ in range(1500):
        plant.kinematics()
        touched |= bool(world.link.near.any())
        plant.step(zero)
    plant.kinematics()
    assert touched and not world.link.near.any()  # it hit and it left
    assert world.row[13] > -0.09  # the box gave the finger some of its momentum
    after = energy()
    assert after <= before * (1.0 + 1e-9)
    assert after > 0.5 * before  # an elastic bounce, resolved by the step


# ---------------------------------------------------------------- a box on the straight fingers
RESTING = {
    "name": "box-on-fingers",
    "hand": "three",
    "duration": 0.5,
    "q0": [0.0] * 9,
    "reference": {"type": "step", "final": [0.0] * 9},
    "object": {
        "shape": "box",
        "size": [0.1, 0.02, 0.14],
        "mass": 0.02,
        "position": [0.03, 0.1151, -0.035],
    },
    "contact": {"model": "coulomb", "stiffness": 1000.0, "damping": 1.0, "friction": 0.8},
}


def _resting(links: bool = True):
    data = {**RESTING, "contact": {**RESTING["contact"], "links": links}}
    sc = scenario_from_dict(data)
    sim, q0 = sc.build()
    return sc, sim, q0


def test_a_box_laid_on_the_fingers_rests_on_their_links():
    """At rest the links' forces carry m g; with the links off the box falls through."""
    _, sim, q0 = _resting()
    sim.reset(q0)
    sim.step(400)
    world = sim.world
    weight = world.object.mass * 9.81
    assert world.link.near.sum() >= 3 and not np.any(world.depth > 0)
    assert world.link.force.sum(axis=0)[1] == pytest.approx(weight, rel=1e-3)
    assert abs(world.row[13]) < 1e-3  # at rest
    _, fall, q0 = _resting(links=False)
    run = fall.run(0.3, q0)
    assert run.objects.position[-1, 1] < RESTING["object"]["position"][1] - 0.02


def test_a_link_contact_run_in_chunks_or_pickled_equals_the_whole_run():
    """The links' springs are in the state: a cut run continues bit for bit."""
    from multifinger.simulation.simulator import _joined

    _, sim, q0 = _resting()
    whole = sim.run(0.3, q0)
    n = len(whole.t)
    _, sim, q0 = _resting()
    sim.reset(q0)
    first = sim.record(120)
    saved = sim.state
    assert np.abs(saved.parts["object"]["link_slip"]).max() > 0.0  # the links are sticking
    _, other, _ = _resting()
    other.reset(saved)
    rest = other.record(n - 120)
    again = pickle.loads(pickle.dumps(sim)).record(n - 120)
    for part in (rest, again):
        joined = _joined([first, part], 1)
        for name in ("q", "v", "tau", "contact_force"):
            assert np.array_equal(getattr(joined, name), getattr(whole, name)), name
        assert np.array_equal(joined.objects.position, whole.objects.position)


# ---------------------------------------------------------------- bad input
def test_bad_link_input_names_the_field_the_value_and_the_range(hand):
    with pytest.raises(SpecError, match=r"links = 'f1_nail'.*f1_distal.*f1_intermediate"):
        LinkContacts.of(hand, ["f1_nail"])
    with pytest.raises(SpecError, match=r"radius = -0\.001.*\(0, 0\.1\] \[m\]"):
        LinkCapsule("f1_distal", (0, 0, 0), (0.01, 0, 0), -0.001)
    with pytest.raises(SpecError, match=r"links\[0\]\.link = 'palm'.*f1_distal"):
        LinkContacts(hand, [LinkCapsule("palm", (0, 0, 0), (0.01, 0, 0), 0.005)])
    with pytest.raises(SpecError, match=r"contact\.links = 'yes'.*true, false or a list"):
        scenario_from_dict({**RESTING, "contact": {**RESTING["contact"], "links": "yes"}})
    bad = {**RESTING, "contact": {**RESTING["contact"], "links": ["f1_nail"]}}
    with pytest.raises(SpecError, match=r"contact\.links = 'f1_nail'"):
        scenario_from_dict(bad).build()
    deep = {**RESTING, "object": {**RESTING["object"], "position": [0.03, 0.11, -0.035]}}
    with pytest.raises(SpecError, match=r"contact\.links.*starts 5 mm inside"):
        scenario_from_dict(deep).build()


def test_mujoco_collides_the_same_link_capsules():
    """MuJoCo's cross-check under the same switch: the box rests on the links, or falls."""
    pytest.importorskip("mujoco")
    from multifinger.crosscheck import MujocoGrasp

    ends = {}
    for links in (True, False):
        sc, ours, q0 = _resting(links)
        grasp = MujocoGrasp(sc)
        ends[links] = grasp.simulator().run(0.3, grasp.q0).objects.position[-1, 1]
        if links:
            assert ends[links] == pytest.approx(ours.run(0.3, q0).objects.position[-1, 1], abs=1e-3)
    assert ends[False] < RESTING["object"]["position"][1] - 0.02
