"""Grasp verdicts of our simulator cross-checked against MuJoCo, with the same controller.

The cases and their numbers are in docs/crosscheck.md.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import symmetric_pinch
from multifinger.crosscheck import (
    MujocoContact,
    MujocoGrasp,
    Verdict,
    VerdictThresholds,
    cross_check,
    judge,
    our_grasp_run,
)
from multifinger.crosscheck.mujoco_grasp import POINT_TIP_RADIUS
from multifinger.exceptions import SpecError
from multifinger.scenarios import scenario

mujoco = pytest.importorskip("mujoco")

GRAVITY = np.array([0.0, -9.81, 0.0])


@pytest.fixture(scope="module")
def tripod():
    return scenario("tripod-hold")


def heavier(sc, factor: float):
    return dataclasses.replace(
        sc, object=dataclasses.replace(sc.object, mass=factor * sc.object.mass)
    )


def with_friction(sc, mu: float):
    return dataclasses.replace(sc, contact=dataclasses.replace(sc.contact, friction=mu))


# ---------------------------------------------------------------- the verdict rule
def _judge(offsets, depth=None, **kw):
    k = len(offsets)
    t = np.arange(k) * 1e-3
    target = np.tile([0.0, 0.165, -0.035], (k, 1))
    depth = np.full((k, 3), 1e-4) if depth is None else depth
    return judge(t, target + np.asarray(offsets), target, depth, np.ones((k, 3)), GRAVITY, **kw)


def test_verdict_thresholds_and_order():
    down = np.array([0.0, -1.0, 0.0])
    ramp = np.linspace(0.0, 1.0, 100)[:, None]
    assert _judge(ramp * 0.0049 * down).verdict is Verdict.HOLD
    assert _judge(ramp * 0.0051 * down).verdict is Verdict.SLIP
    assert _judge(ramp * 0.02 * np.array([1.0, 0.0, 0.0])).verdict is Verdict.SLIP  # sideways
    assert _judge(ramp * 0.031 * down).verdict is Verdict.DROP
    assert _judge(ramp * 0.05 * -down).verdict is Verdict.SLIP  # thrown up, not dropped
    out = _judge(ramp * 0.031 * down, diverged_at=0.099)
    assert out.verdict is Verdict.DROP and out.diverged_at == 0.099  # dropped first
    assert _judge(ramp * 0.001 * down, diverged_at=0.099).verdict is Verdict.DIVERGED
    # contact lost for 19 ms is a bounce, for 20 ms a drop
    for gap, verdict in ((19, Verdict.HOLD), (20, Verdict.DROP)):
        depth = np.full((100, 3), 1e-4)
        depth[40 : 40 + gap] = -1e-4
        out = _judge(np.zeros((100, 3)), depth)
        assert out.verdict is verdict and out.longest_no_contact == pytest.approx(gap * 1e-3)
    # an approach (no contact yet, a bounce as the fingers close) is not a loss; never
    # touching is, and so is a 20 ms loss once the grasp is made
    depth = np.full((100, 3), 1e-4)
    depth[:30], depth[60:90] = -1e-3, -1e-3  # a 30 ms touch, then 30 ms off, then held
    longer = np.full((300, 3), 1e-4)
    longer[:90] = depth[:90]
    out = _judge(np.zeros((300, 3)), longer)
    assert out.verdict is Verdict.HOLD and out.longest_no_contact == 0.0
    longer[250:280] = -1e-3  # 30 ms off after 160 ms held: lost
    assert _judge(np.zeros((300, 3)), longer).verdict is Verdict.DROP
    out = _judge(np.zeros((100, 3)), np.full((100, 3), -1e-3))
    assert out.verdict is Verdict.DROP and out.longest_no_contact == pytest.approx(0.1)
    with pytest.raises(SpecError, match="hold_tolerance"):
        VerdictThresholds(hold_tolerance=0.0)


# ---------------------------------------------------------------- the MuJoCo scene
@pytest.mark.parametrize("tips", ["point", "sphere"])
def test_mujoco_scene_matches_our_plant(tripod, tips):
    grasp = MujocoGrasp(tripod, contact=MujocoContact(tips=tips))
    m, d = grasp.model, grasp.data
    grasp.reset()
    plant = grasp.plant
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.impratio >= 10
    assert np.allclose(m.opt.gravity, plant.gravity_vector)
    assert m.opt.timestep == pytest.approx(tripod.dt / 4)  # MujocoContact.substeps
    # fingertip spheres centred on our fingertip points, radius per the mode
    assert np.allclose(
        d.geom_xpos[grasp.tip_geoms], plant.fingertip_positions(grasp.q0), atol=1e-12
    )
    radius = 0.005 if tips == "sphere" else POINT_TIP_RADIUS
    assert np.allclose(m.geom_size[grasp.tip_geoms, 0], radius)
    grown = tripod.object.radius + (0.0 if tips == "sphere" else 0.005 - POINT_TIP_RADIUS)
    assert m.geom_size[grasp.object_geom, 0] == pytest.approx(grown)
    # the object: same mass and inertia at its initial pose; friction = plant mu
    body = grasp.object_body
    assert m.body_mass[body] == pytest.approx(tripod.object.mass)
    assert np.allclose(m.body_inertia[body], 0.4 * 0.05 * 0.025**2)
    assert np.allclose(d.xpos[body], tripod.object.position)
    assert np.allclose(m.geom_friction[[*grasp.tip_geoms, grasp.object_geom], 0], 0.8)
    # only the three fingertip-object pairs touch (the URDF's own geoms are off)
    pairs = sorted(tuple(sorted(d.contact[i].geom)) for i in range(d.ncon))
    assert pairs == sorted(
        (min(g, grasp.object_geom), max(g, grasp.object_geom)) for g in grasp.tip_geoms
    )
    # the same contact distance as our sphere-sphere geometry at the start
    ours = tripod.object.body().sphere_contact(
        np.array(tripod.object.position),
        np.eye(3),
        plant.fingertip_positions(grasp.q0),
        0.005,
    )[0]
    assert ours.min() > 1e-4  # the grasp starts pressing
    assert np.allclose([-d.contact[i].dist for i in range(d.ncon)], ours, atol=1e-9)


@pytest.mark.parametrize("name", ["allegro-hold", "trifinger-lift", "tripod-hold"])
def test_mujoco_hand_has_pinocchios_joint_space_dynamics(name):
    """MuJoCo's hand has our plant's joint-space dynamics: Pinocchio's mass matrix and
    gravity torques at q0 (joints by name: a permutation would show), no joint damping or
    dry friction (our plant has none; the Allegro URDF's 3-10 N m s/rad and 5-12 N m, which
    MuJoCo's URDF import reads, locked its fingers), and so, from rest under a torque,
    Pinocchio's acceleration."""
    import pinocchio as pin

    grasp = MujocoGrasp(scenario(name))
    m, d, plant = grasp.model, grasp.data, grasp.plant
    pm, pd = plant.model, plant.model.createData()
    if name == "allegro-hold":  # what the URDF says, and MuJoCo would read
        assert pm.damping.max() == 10.0 and pm.friction.max() == 12.0
    dof = grasp.physics.dof_index
    assert np.all(m.dof_damping[dof] == 0.0) and np.all(m.dof_frictionloss[dof] == 0.0)
    assert np.array_equal(m.dof_armature[dof], pm.armature)
    grasp.reset()
    a = grasp.physics.object_qpos
    d.qpos[a : a + 3] = [5.0, 5.0, 5.0]  # the object far away: the hand alone
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    q = d.qpos[grasp.physics.qpos_index].copy()
    # the fingertip geoms sit on our fingertip points; gravity is the hand's (palm down)
    assert np.allclose(d.geom_xpos[grasp.tip_geoms], plant.fingertip_positions(q), atol=1e-12)
    assert np.allclose(m.opt.gravity, plant.gravity_vector)
    dense = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, dense)
    mass = pin.crba(pm, pd, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    # MuJoCo's own balanceinertia made the Allegro's distal links isotropic: 4-26 % off
    assert np.allclose(dense[np.ix_(dof, dof)], mass, rtol=1e-9, atol=1e-15)
    gravity = pin.computeGeneralizedGravity(pm, pd, q)
    assert np.allclose(d.qfrc_bias[dof], gravity, rtol=1e-9, atol=1e-12)
    # a torque on the first finger's second joint from rest: one MuJoCo step moves the hand
    # as Pinocchio's forward dynamics says (the Allegro's joints stuck)
    tau = np.zeros(plant.nq)
    tau[1] = 0.25  # [N m], what the Allegro grasps command; its URDF friction is 5 N m
    d.qfrc_applied[dof] = tau
    mujoco.mj_step(m, d)
    expected = pin.aba(pm, pd, q, np.zeros(plant.nq), tau) * m.opt.timestep
    assert np.abs(expected).max() > 1e-3  # it moves
    assert np.allclose(d.qvel[dof], expected, rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------- (a) as written
@pytest.mark.slow
def test_tripod_hold_holds_in_both_engines(tripod):
    cc = cross_check(tripod)  # 4 s: the hold, the 0.3 N push at 1 s, the 2 cm lift
    ours, theirs = cc.outcomes
    assert ours.verdict is Verdict.HOLD and theirs.verdict is Verdict.HOLD, cc.summary()
    assert ours.max_error < 1e-3 and theirs.max_error < 1e-3
    for run in (cc.ours, cc.mujoco):
        # the measured tip forces are the forces on the object: at rest they carry its weight
        window = (run.t > 0.5) & (run.t < 0.95)
        total = run.force[window].sum(axis=1).mean(axis=0)
        assert np.allclose(total, -tripod.object.mass * GRAVITY, atol=2e-3), run.engine
        # both squeeze with the allocated ~0.5 N per fingertip
        assert np.allclose(run.normal_force[window].mean(axis=0), 0.5, atol=0.01), run.engine
        assert run.target[-1] == pytest.approx([0.0, 0.19, -0.035])  # the lift was tracked
    # MuJoCo's contact is about as compliant as ours (docs/crosscheck.md): 0.23 vs 0.25 mm
    k = 900
    assert cc.mujoco.engine_depth[k] == pytest.approx(cc.ours.depth[k], rel=0.2)


# ---------------------------------------------------------------- (b) friction too low
def test_friction_far_below_the_belief_drops_in_both_engines(tripod):
    cc = cross_check(with_friction(tripod, 0.05), duration=0.5)  # controller believes 0.6
    ours, theirs = cc.outcomes
    # 3 x 0.05 x 0.5 N of friction against 0.49 N of weight: it falls out of the hand
    assert ours.verdict is Verdict.DROP and theirs.verdict is Verdict.DROP, cc.summary()
    assert ours.longest_no_contact > 0.2 and theirs.longest_no_contact > 0.2


def test_too_little_friction_drops_in_both_and_neither_blows_up(tripod):
    """mu = 0.25 < the 0.33 the 0.5 N squeeze needs (0.49 N / (3 x 0.5 N)): both drop.

    Before the hand's step was implicit our contact blew up once the sphere
    slid; it no longer does.
    """
    cc = cross_check(with_friction(tripod, 0.25), duration=0.3)
    ours, theirs = cc.outcomes
    assert ours.verdict is Verdict.DROP and theirs.verdict is Verdict.DROP, cc.summary()
    assert cc.ours.diverged_at is None and cc.mujoco.diverged_at is None
    assert ours.max_descent > 0.03 and theirs.max_descent > 0.03


# ---------------------------------------------------------------- (c) heavier than believed
def test_three_times_heavier_drops_in_both_engines(tripod):
    cc = cross_check(heavier(tripod, 3.0), tripod, duration=1.0)
    ours, theirs = cc.outcomes
    assert ours.verdict is Verdict.DROP and theirs.verdict is Verdict.DROP, cc.summary()
    # the controller's own model of the missing weight: it sags 2 m g / (m k_p) = 49 mm
    # before the feedback pays for it; both fall past 3 cm within 0.3 s
    assert ours.max_descent > 0.03 and theirs.max_descent > 0.03


def test_twenty_percent_heavier_sags_alike_at_the_tolerance(tripod):
    """The verdict sits at the 5 mm edge (it may differ); the sag both engines share."""
    cc = cross_check(heavier(tripod, 1.2), tripod, duration=0.95)
    k = 900
    sag_ours, sag_mujoco = cc.ours.error[k], cc.mujoco.error[k]
    predicted = 0.2 * 9.81 / 400.0  # 0.2 m g / (m k_p): the object PD alone [m]
    assert abs(sag_ours - sag_mujoco) < 0.5e-3
    for sag in (sag_ours, sag_mujoco):  # the fingers' joint loops carry part of it
        assert 0.7 * predicted < sag < predicted


# ---------------------------------------------------------------- where they differ
def test_rolling_sphere_tips_fold_the_distal_joints_onto_their_stops(tripod):
    """MuJoCo's rigid tip spheres roll: the distal joints fold until their stops hold them.

    Both plants have the scenario's joint stops (LimitStage); without them (before)
    the joints folded past their limits and the sphere slipped 8.4 mm in 1 s.
    """
    ours = our_grasp_run(tripod, duration=0.5)
    grasp = MujocoGrasp(tripod, contact=MujocoContact(tips="sphere"))
    theirs = grasp.run(0.5)
    assert ours.outcome().verdict is Verdict.HOLD
    dip = [s.stop - 1 for s in grasp.plant.finger_slices]
    early = theirs.t <= 0.1
    fold = np.abs(theirs.q[early][:, dip] - theirs.q[0, dip]).max()
    assert fold > 0.3, fold  # ours stays within 0.02 rad
    assert np.abs(ours.q[:, dip] - ours.q[0, dip]).max() < 0.05
    upper = grasp.limits.upper[dip]
    assert np.all(theirs.q[:, dip].max(axis=0) < upper + 0.02)  # the stop holds the fold
    assert np.all(theirs.q[-1, dip] > upper - 0.02)  # and the joint rests on it
    # rolling still costs accuracy: ten times our error, at the 5 mm slip edge
    assert theirs.outcome().max_error > 10 * ours.outcome().max_error
    assert theirs.outcome().max_error > 0.004


def test_urdf_hands_on_a_table_run_in_mujoco_too():
    """TriFinger lifting the RRC cube from the floor: MuJoCo's model is built from the hand's
    own URDF (without meshes) with a ground plane under the object; both engines hold it."""
    sc = scenario("trifinger-lift", {"duration": 3.2})  # the lift ends at 3 s
    grasp = MujocoGrasp(sc)
    names = [grasp.model.geom(i).name for i in range(grasp.model.ngeom)]
    assert "multifinger_ground" in names and "multifinger_object_on_ground" in names
    theirs, ours = grasp.run(), our_grasp_run(sc)
    assert abs(theirs.position[0, 2] - 0.0325) < 1e-3  # the cube starts on the floor
    for run in (theirs, ours):
        assert run.outcome().verdict is Verdict.HOLD, run.outcome().summary()
    assert theirs.position[-1, 2] > theirs.position[0, 2] + 0.02  # it was lifted off the floor


def test_soft_fingers_are_torsional_friction_in_mujoco_too():
    """The 150 g sphere pinched and twisted by 1.8 mN m: MuJoCo's condim-4 contacts with the
    patch's mu_t = (3 pi / 16) mu a hold its turn small, its point contacts let it spin."""
    import pinocchio as pin

    from multifinger.objects.body_state import quaternion_to_rotation
    from multifinger.objects.disturbance import Disturbance
    from multifinger.scenarios.scenario import ObjectSpec

    base = symmetric_pinch()  # as tests/test_soft_finger.py: the mirror-symmetric pinch
    sphere = ObjectSpec(shape="sphere", radius=0.02, mass=0.15, position=base.object.position)
    twist = Disturbance(start=0.1, duration=0.25, force=(0, 0, 0), torque=(0.0018, 0, 0))
    spins = {}
    for soft in (False, True):
        sc = dataclasses.replace(
            base,
            duration=0.35,
            object=sphere,
            contact=dataclasses.replace(base.contact, patch_radius=0.003 if soft else 0.0),
            grasp=dataclasses.replace(
                base.grasp, contact_type="soft" if soft else "point", waypoints=()
            ),
            disturbance=(twist,),
        )
        grasp = MujocoGrasp(sc)
        tip = grasp.tip_geoms[0]
        assert grasp.model.geom_condim[tip] == (4 if soft else 3)
        if soft:
            mu = sc.contact.friction
            assert grasp.model.geom_friction[tip, 1] == pytest.approx(3 * np.pi / 16 * mu * 0.003)
        run = grasp.run()
        start = quaternion_to_rotation(run.quaternion[0])
        spins[soft] = max(
            abs(pin.log3(quaternion_to_rotation(x) @ start.T)[0]) for x in run.quaternion
        )
    assert spins[False] > 3 * spins[True], spins


# ---------------------------------------------------------------- capsule and mesh objects
def test_capsule_and_mesh_objects_map_to_mujoco_geoms(tripod, tmp_path):
    """A capsule is MuJoCo's capsule; a mesh its convex mesh, placed as our hull.

    With sphere tips (nothing grown) MuJoCo's sphere-mesh distances at the
    start are ours, the nearest points of the hull.
    """
    import trimesh

    from multifinger.scenarios import load_scenario

    capsule = dataclasses.replace(
        tripod,
        object=dataclasses.replace(tripod.object, shape="capsule", radius=0.02, length=0.01),
    )
    grasp = MujocoGrasp(capsule, contact=MujocoContact(tips="sphere"))
    m = grasp.model
    assert m.geom_type[grasp.object_geom] == mujoco.mjtGeom.mjGEOM_CAPSULE
    assert np.allclose(m.geom_size[grasp.object_geom, :2], [0.02, 0.005])
    trimesh.creation.icosphere(subdivisions=2, radius=0.025).export(tmp_path / "ball.stl")
    text = scenario_text("tripod-hold").replace(
        'shape = "sphere"\nradius = 0.025', 'shape = "mesh"\nfile = "ball.stl"\n#'
    )
    (tmp_path / "ball.toml").write_text(text)
    sc = load_scenario(tmp_path / "ball.toml")
    grasp = MujocoGrasp(sc, contact=MujocoContact(tips="sphere"))
    grasp.reset()
    m, d, g = grasp.model, grasp.data, grasp.object_geom
    assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
    mesh = m.geom_dataid[g]
    start = m.mesh_vertadr[mesh]
    vertices = m.mesh_vert[start : start + m.mesh_vertnum[mesh]]
    placed = vertices @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
    ours = sc.object.body().hull_vertices + np.array(sc.object.position)
    gaps = np.linalg.norm(placed[:, None] - ours[None], axis=2).min(axis=1)
    assert len(placed) == len(ours) and gaps.max() < 1e-9
    depth = sc.object.body().sphere_contact(
        np.array(sc.object.position), np.eye(3), grasp.plant.fingertip_positions(grasp.q0), 0.005
    )[0]
    assert d.ncon == 3 and depth.min() > 1e-4
    assert np.allclose(sorted(-d.contact[i].dist for i in range(3)), sorted(depth), atol=1e-9)


def scenario_text(name: str) -> str:
    from importlib import resources

    return (resources.files("multifinger.scenarios") / "data" / f"{name}.toml").read_text()
