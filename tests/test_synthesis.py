"""Grasp synthesis (multifinger.synthesis) against independent truths.

Each synthesis runs once per module (fixtures): the tripod preset on the
tripod-hold sphere, TriFinger on the RRC cube resting on the floor. The
checks use Pinocchio's forward kinematics, closed-form sphere and box
geometry, finite differences and the functions of multifinger.grasp, never
the synthesis code's own intermediate values.
"""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

from multifinger.exceptions import ArgumentError, GraspNotFoundError, SpecError
from multifinger.grasp import (
    check_forces,
    ferrari_canny,
    friction_margin,
    min_singular_value,
)
from multifinger.model import resolve_hand
from multifinger.objects import Box, Ground, Sphere
from multifinger.synthesis import RANK_KEY, synthesize, synthesize_ranked

MU = 0.6
SPHERE_CENTER = np.array([0.0, 0.17, -0.035])  # tripod-hold's sphere
SPHERE = Sphere(mass=0.05, radius=0.025)
#: tripod-hold's hand-computed q0 (scenarios/data/tripod-hold.toml)
TRIPOD_HOLD_Q0 = np.array([0.981470, 1.050565, 1.031018] * 3)
CUBE = Box(mass=0.094, size=(0.065, 0.065, 0.065))
CUBE_CENTER = np.array([0.0, 0.0, 0.0325])
FLOOR = Ground((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.5, 1000.0, 5.0)


@pytest.fixture(scope="module")
def three():
    return resolve_hand("three")


@pytest.fixture(scope="module")
def tripod(three):
    return synthesize_ranked(three, SPHERE, position=SPHERE_CENTER, friction=MU, top=3, seed=0)


@pytest.fixture(scope="module")
def trifinger():
    return resolve_hand("trifinger")


@pytest.fixture(scope="module")
def cube_grasp(trifinger):
    return synthesize(trifinger, CUBE, position=CUBE_CENTER, friction=MU, ground=FLOOR)


def _tip_centers(hand, q):
    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, q)
    return np.array([data.oMf[f].translation.copy() for f in hand.tip_frame_ids])


def test_joints_within_limits(three, tripod, trifinger, cube_grasp):
    for hand, grasp in [(three, g) for g in tripod] + [(trifinger, cube_grasp)]:
        lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
        for q in (grasp.q, grasp.q_pregrasp):
            assert np.all(q >= lo) and np.all(q <= hi), (q, lo, hi)


def test_fingertips_sit_on_the_sphere(three, tripod):
    """Pinocchio FK: each tip centre is R + r - depth from the sphere's centre (1e-4 m)."""
    grasp = tripod[0]
    centers = _tip_centers(three, grasp.q)[list(grasp.fingers)]
    distance = np.linalg.norm(centers - SPHERE_CENTER, axis=1)
    expected = SPHERE.radius + grasp.tip_radii - grasp.depth
    np.testing.assert_allclose(distance, expected, atol=1e-4)
    # the contact point is on the sphere, on the line from its centre to the tip
    np.testing.assert_allclose(
        np.linalg.norm(grasp.points - SPHERE_CENTER, axis=1), 0.025, atol=1e-9
    )
    # the pre-grasp tips stand off the surface by the reported clearance
    pre = _tip_centers(three, grasp.q_pregrasp)[list(grasp.fingers)]
    standoff = np.linalg.norm(pre - SPHERE_CENTER, axis=1) - SPHERE.radius - grasp.tip_radii
    assert standoff.min() == pytest.approx(grasp.clearance, abs=1e-9)
    assert grasp.clearance >= 0.0075


def test_fingertips_sit_on_the_cube(trifinger, cube_grasp):
    """The tip's signed distance to the box, in closed form, is r - depth."""
    centers = _tip_centers(trifinger, cube_grasp.q)[list(cube_grasp.fingers)]
    local = np.abs(centers - CUBE_CENTER) - 0.0325
    outside = np.linalg.norm(np.maximum(local, 0.0), axis=1) + np.minimum(local.max(axis=1), 0.0)
    np.testing.assert_allclose(outside, cube_grasp.tip_radii - cube_grasp.depth, atol=1e-4)
    # no contact on the bottom face (it rests on the floor) and nothing below the floor
    assert np.all(cube_grasp.points[:, 2] > 1e-6)


def test_normals_are_the_surface_normals(tripod, cube_grasp):
    grasp = tripod[0]
    inward = (SPHERE_CENTER - grasp.points) / SPHERE.radius
    np.testing.assert_allclose(grasp.normals, inward, atol=1e-9)
    # a box face normal is an axis: one component +-1 where the point is on that face
    for p, n in zip(cube_grasp.points, cube_grasp.normals):
        face = int(np.argmax(np.abs(n)))
        assert abs(n[face]) == pytest.approx(1.0, abs=1e-9)
        assert -np.sign(n[face]) * (p - CUBE_CENTER)[face] == pytest.approx(0.0325, abs=1e-9)


@pytest.mark.parametrize("case", ["tripod", "cube"])
def test_grasp_resists_gravity(case, three, tripod, trifinger, cube_grasp):
    """The allocated forces carry m g (closed form), inside the cones and bounds."""
    hand, grasp, body, c = (
        (three, tripod[0], SPHERE, SPHERE_CENTER)
        if case == "tripod"
        else (trifinger, cube_grasp, CUBE, CUBE_CENTER)
    )
    f = grasp.quality.forces
    np.testing.assert_allclose(f.sum(axis=0), -body.mass * hand.gravity_vector, atol=1e-6)
    torque = np.cross(grasp.points - c, f).sum(axis=0)
    np.testing.assert_allclose(torque, 0.0, atol=1e-7)
    weight = np.concatenate([-body.mass * hand.gravity_vector, np.zeros(3)])
    check = check_forces(
        grasp.points, grasp.normals, f, weight, friction=MU, min_normal_force=0.5,
        max_normal_force=5.0, center=c,
    )  # fmt: skip
    assert check.ok, check.violations


def test_torques_by_virtual_work(three, tripod):
    """tau - g(q) = J^T f, checked by finite differences of Pinocchio's FK (virtual work)."""
    grasp = tripod[0]
    tau = grasp.quality.torques
    gravity = pin.computeGeneralizedGravity(three.model, three.model.createData(), grasp.q)
    h = 1e-7
    for j in range(three.nq):
        dq = np.zeros(three.nq)
        dq[j] = h
        dp = (_tip_centers(three, grasp.q + dq) - _tip_centers(three, grasp.q - dq)) / (2 * h)
        work = sum(dp[k] @ f for k, f in zip(grasp.fingers, grasp.quality.forces))
        assert tau[j] - gravity[j] == pytest.approx(work, abs=1e-6)
    assert grasp.quality.torque_ratio == pytest.approx(
        np.max(np.abs(tau) / three.model.effortLimit)
    )


def test_quality_figures_match_grasp_quality(tripod, cube_grasp):
    for grasp, c in ((tripod[0], SPHERE_CENTER), (cube_grasp, CUBE_CENTER)):
        q = grasp.quality
        assert q.epsilon == pytest.approx(ferrari_canny(grasp.points, grasp.normals, MU, center=c))
        assert q.sigma_min == pytest.approx(min_singular_value(grasp.points, c))
        margin = friction_margin(grasp.normals, q.forces, MU, normalized=True).min()
        assert q.friction_margin == pytest.approx(margin, abs=1e-12)
        assert q.epsilon > 0.0  # force closure


def test_ranking_follows_the_stated_key(tripod):
    assert "epsilon" in RANK_KEY
    keys = [g.quality.key() for g in tripod]
    assert keys == sorted(keys, reverse=True)
    assert [g.rank for g in tripod] == [0, 1, 2]
    assert "lost on" in tripod[0].runner_up and "epsilon" in tripod[0].runner_up


def test_deterministic_given_the_seed(three, tripod):
    again = synthesize(three, SPHERE, position=SPHERE_CENTER, friction=MU, seed=0)
    np.testing.assert_array_equal(again.q, tripod[0].q)  # same process: bit for bit
    np.testing.assert_array_equal(again.q_pregrasp, tripod[0].q_pregrasp)


def test_as_good_as_the_hand_computed_tripod_hold(three, tripod):
    """Regression: tripod-hold's hand-made q0 (tips on the equator) vs the synthesized grasp."""
    tips = _tip_centers(three, TRIPOD_HOLD_Q0)
    inward = SPHERE_CENTER - tips
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    points = SPHERE_CENTER - SPHERE.radius * inward
    eps = ferrari_canny(points, inward, MU, center=SPHERE_CENTER)
    sigma = min_singular_value(points, SPHERE_CENTER)
    assert tripod[0].quality.epsilon >= 0.95 * eps
    assert tripod[0].quality.sigma_min >= 0.95 * sigma


def test_unreachable_object_raises_the_typed_error(three):
    with pytest.raises(GraspNotFoundError, match="unreachable within the joint limits") as info:
        synthesize(three, SPHERE, position=[0.0, 0.6, -0.035], friction=MU, samples=4)
    assert info.value.requirement == "reach"
    assert info.value.counts["reach"] > 0


def test_an_object_inside_the_palm_is_refused(three):
    """A box reaching 7 mm into the palm box (closed form: its lowest face) is bad input."""
    palm = three.spec.palm
    top = palm.center[1] + 0.5 * palm.size[1]  # the palm's face towards the fingers [m]
    box = Box(mass=0.05, size=(0.04, 0.04, 0.04))
    with pytest.raises(ArgumentError, match=r"position.*7 mm inside it \(at most 1 mm\)"):
        synthesize(three, box, position=[0.0, top + 0.02 - 0.007, -0.035], friction=MU)


def test_a_motion_the_fingers_cannot_follow_is_refused(three):
    """A 30 cm lift is beyond the tripod's reach: refused as reach, naming the motion."""
    with pytest.raises(GraspNotFoundError, match="along the motion") as info:
        synthesize(
            three, SPHERE, position=SPHERE_CENTER, friction=MU, displacements=[[0.0, 0.3, 0.0]]
        )
    assert info.value.requirement == "reach"


def test_a_load_margin_leaves_friction_and_force_unused(three):
    """With load_margin m the weight's forces fit the cone of mu (1 - m) and stay below
    (1 - m) max_normal_force (checked on the true cone, not the synthesis' pyramid); a
    margin beyond 0.5 is refused naming the field."""
    heavy = Sphere(mass=0.2, radius=0.025)
    grasp = synthesize(three, heavy, position=SPHERE_CENTER, friction=MU, load_margin=0.2,
                       max_normal_force=2.0)  # fmt: skip
    weight = np.concatenate([-heavy.mass * three.gravity_vector, np.zeros(3)])
    check = check_forces(
        grasp.points, grasp.normals, grasp.quality.forces, weight, friction=0.8 * MU,
        min_normal_force=0.5, max_normal_force=0.8 * 2.0, center=SPHERE_CENTER,
    )  # fmt: skip
    assert check.ok, check.violations
    assert grasp.friction == MU
    with pytest.raises(ArgumentError, match="load_margin"):
        synthesize(three, SPHERE, position=SPHERE_CENTER, friction=MU, load_margin=0.7)


def test_retries_search_again_with_the_next_seeds():
    """A 107 g box under the palm-down Allegro hand (benchmarks/bench_synthesis.py's
    object 1, lifted 1.9 cm against gravity, +x in the hand's frame): seed 0 finds no
    grasp whose forces keep a 10 % load margin, seed 1 does;
    with ``retries=1`` the search returns seed 1's grasp, the same joint angles."""
    import math

    from multifinger.model import Orientation

    hand = resolve_hand("allegro", orientation=Orientation(yaw=-math.pi / 2))
    box = Box(mass=0.10731507680853812, size=(0.04139707365119302, 0.040737975400322105,
                                               0.04139707365119302))  # fmt: skip
    pose = dict(
        position=[0.11099856883761323, -0.002637312239314312, 0.012398877429871056],
        quaternion=[0.10955635493366907, 0.7172878119889546, 0.635747425259328,
                    -0.2632884561500579],
        friction=MU, displacements=[[-0.018557644567197384, 0.0, 0.0]], load_margin=0.1,
    )  # fmt: skip
    with pytest.raises(GraspNotFoundError) as first:
        synthesize(hand, box, seed=0, **pose)
    second = synthesize(hand, box, seed=1, **pose)
    retried = synthesize(hand, box, seed=0, retries=1, **pose)
    np.testing.assert_array_equal(retried.q, second.q)
    with pytest.raises(GraspNotFoundError, match="1 more search") as both:
        synthesize(hand, box, seed=0, retries=1, **{**pose, "max_normal_force": 0.6})
    assert first.value.requirement in ("quality", "reach", "collision")
    assert both.value.requirement
    with pytest.raises(ArgumentError, match="retries"):
        synthesize(hand, box, seed=0, retries=-1, **pose)


def test_bad_arguments_name_the_field(three):
    with pytest.raises(ArgumentError, match="friction"):
        synthesize(three, SPHERE, position=SPHERE_CENTER, friction=-1.0)
    with pytest.raises(ArgumentError, match="fingers"):
        synthesize(three, SPHERE, position=SPHERE_CENTER, friction=MU, fingers=["nope", "f1_tip"])
    with pytest.raises(ArgumentError, match="position"):
        synthesize(three, SPHERE, friction=MU)


def test_reexported_from_grasp():
    import multifinger.grasp as grasp
    import multifinger.synthesis as synthesis

    assert grasp.synthesize is synthesis.synthesize
    assert grasp.Grasp is synthesis.Grasp
    for name in synthesis.__all__:
        assert getattr(synthesis, name) is not None


# ---------------------------------------------------------------------- the CLI
SPHERE_ARG = "sphere radius=0.025 mass=0.05 position=0,0.17,-0.035"


def test_cli_scenario_holds_the_object(tmp_path, capsys):
    """`multifinger grasp` writes a scenario that runs and holds: at rest the tips carry m g."""
    from multifinger.cli import main
    from multifinger.scenarios import scenario

    out = tmp_path / "out"
    argv = ["grasp", "--hand", "three", "--object", SPHERE_ARG, "--friction", "0.6"]
    assert main([*argv, "--top", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "#1: fingers f1_tip, f2_tip, f3_tip" in printed and "#2:" in printed
    assert sorted(p.name for p in out.iterdir()) == ["grasp.toml", "grasps.json"]
    sc = scenario(out / "grasp.toml", {"duration": 0.5})
    # a support hands the weight over in 0.3 s (the default; docs/synthesis.md)
    (support,) = sc.disturbance
    assert (support.start, support.duration, support.known, support.fade) == (0, 0.3, True, True)
    np.testing.assert_allclose(support.force, [0.0, 0.05 * 9.81, 0.0], rtol=1e-12)
    result = sc.run()
    carried = result.contact_force[-1].sum(axis=0)  # the tips' forces on the object
    np.testing.assert_allclose(carried, [0.0, 0.05 * 9.81, 0.0], atol=0.02 * 0.05 * 9.81)
    moved = np.linalg.norm(result.objects.position[-1] - SPHERE_CENTER)
    assert moved < 1e-3
    # --handover 0: the object is free from t = 0, no support written
    assert main([*argv, "--top", "1", "--handover", "0", "--out", str(tmp_path / "free")]) == 0
    assert scenario(tmp_path / "free" / "grasp.toml").disturbance == ()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--object", "sphere radius=abc mass=0.05"], "radius must be numbers"),
        (["--object", "sphere radius=0.025 mass=0.05 position=0,0.6,-0.035"], "(reach)"),
        (["--object", "cone radius=0.02 mass=0.05"], "shape"),
        (["--object", SPHERE_ARG, "--fingers", "f1_tip,f9_tip"], "f9_tip"),
        (["--object", SPHERE_ARG, "--handover", "1.5"], "--handover = 1.5 is invalid: must be in"),
        (["--object", SPHERE_ARG, "--ground", "--handover", "0.2"], "must be 0 with --ground"),
        (["--object", SPHERE_ARG, "--handover", "-1"], "--handover"),
    ],
)
def test_cli_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys, extra, message):
    from multifinger.cli import main

    out = tmp_path / "out"
    argv = ["grasp", "--hand", "three", "--friction", "0.6", "--samples", "3", "--out", str(out)]
    try:
        code = main([*argv, *extra])
    except SystemExit as e:  # argparse's usage errors
        code = e.code
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and message in err, err
    assert not out.exists()


# ---------------------------------------------------------------------- scenarios
TRIPOD_DOC = """
name = "tripod-synthesized"
hand = "three"
duration = 0.3
[object]
shape = "sphere"
radius = 0.025
mass = 0.05
position = [0.0, 0.17, -0.035]
[contact]
model = "coulomb"
stiffness = 1000.0
damping = 1.0
friction = 0.8
[grasp]
friction = 0.6
min_normal_force = 0.5
max_normal_force = 5.0
"""


def test_scenario_without_joint_angles_synthesizes_and_holds(three):
    from multifinger.scenarios import loads_scenario

    sc = loads_scenario(TRIPOD_DOC)
    q0 = np.array(sc.q0)
    assert np.all(q0 >= three.model.lowerPositionLimit)
    assert np.all(q0 <= three.model.upperPositionLimit)
    distance = np.linalg.norm(_tip_centers(three, q0) - SPHERE_CENTER, axis=1)
    np.testing.assert_allclose(distance, 0.025 + 0.005 - 5e-4, atol=1e-4)
    result = sc.run()
    carried = result.contact_force[-1].sum(axis=0)
    np.testing.assert_allclose(carried, [0.0, 0.05 * 9.81, 0.0], atol=0.02 * 0.05 * 9.81)
    assert np.linalg.norm(result.objects.position[-1] - SPHERE_CENTER) < 1e-3


PIN = "max_normal_force = 5.0\n"


@pytest.mark.parametrize(
    ("before", "pin", "message"),
    [
        ("q0 = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n", 'fingers = ["f1_tip", "f2_tip"]',
         "pins a synthesized grasp"),
        ("", "clearance = -0.01", "grasp.clearance = -0.01 is invalid"),
        ("", "approach_time = 1.0", "needs a \\[ground\\]"),
    ],
)  # fmt: skip
def test_grasp_pins_are_checked(before, pin, message):
    from multifinger.exceptions import SpecError
    from multifinger.scenarios import loads_scenario

    text = before + TRIPOD_DOC.replace(PIN, PIN + pin + "\n")
    with pytest.raises(SpecError, match=message):
        loads_scenario(text)


def test_urdf_hand_table():
    from multifinger.exceptions import SpecError
    from multifinger.model.allegro import ALLEGRO_TIP_FRAMES
    from multifinger.model.resolve import allegro_urdf
    from multifinger.scenarios import scenario_from_dict

    doc = {
        "name": "urdf-hand",
        "hand": {
            "urdf": str(allegro_urdf()),
            "tips": list(ALLEGRO_TIP_FRAMES),
            "tip_radius": 0.012,
        },
        "duration": 0.1,
        "reference": {"type": "step", "final": 0.3},
    }
    hand = scenario_from_dict(doc).plant()
    assert hand.nq == 16 and hand.tip_frames == ALLEGRO_TIP_FRAMES
    np.testing.assert_array_equal(hand.tip_radii, [0.012] * 4)
    with pytest.raises(SpecError, match=r"hand\.tips"):
        scenario_from_dict({**doc, "hand": {"urdf": str(allegro_urdf())}})


def test_a_synthesized_grasp_starts_within_the_plants_link_tolerance():
    """A 187 g cylinder in the five-finger hand (lifted 1 cm): the distal links may press
    in only as far as the plant's link contacts accept at the start (they refused this
    grasp when synthesis let the distal capsules in 2 mm beyond the contact depth)."""
    from multifinger.objects import Cylinder
    from multifinger.scenarios.grasp_sections import ObjectSpec
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.simulation.link_contacts import START_TOLERANCE
    from multifinger.synthesis.scenario_file import grasp_scenario

    hand = resolve_hand("five")
    body = Cylinder(mass=0.1875, radius=0.023116, length=0.060282)
    position = np.array([0.000715, 0.158219, -0.04])
    lift = 0.01 * -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    grasp = synthesize(hand, body, position=position, friction=0.6, displacements=[lift])
    spec = ObjectSpec(shape="cylinder", mass=body.mass, radius=body.radius,
                      length=body.length, position=tuple(position))  # fmt: skip
    doc = grasp_scenario(grasp, hand="five", obj=spec, min_normal_force=0.5,
                         max_normal_force=5.0, duration=0.2)  # fmt: skip
    sim, q0 = scenario_from_dict(doc).build()  # the plant's start check passes
    world = sim.world
    assert world.links is not None and world.links.n_links == 15
    depth = world.links.penetration(sim.plant, q0, body, position, np.eye(3))
    assert depth.max() <= START_TOLERANCE


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"handover": -0.1}, "handover = -0.1 is invalid: must be in [0, 1) s"),
        ({"handover": 1.0}, "handover = 1.0 is invalid"),
        ({"handover": float("nan")}, "handover = nan is invalid"),
        ({"handover": 0.2, "ground": "floor"}, "must be 0 with a ground"),
        ({"handover": 0.2, "gravity_vector": None}, "gravity_vector = None is invalid"),
    ],
)
def test_grasp_scenario_refuses_a_bad_handover(changes, message):
    from multifinger.objects import Ground
    from multifinger.scenarios.grasp_sections import ObjectSpec
    from multifinger.synthesis.scenario_file import grasp_scenario

    kwargs = {"gravity_vector": (0.0, -9.81, 0.0), **changes}
    if kwargs.get("ground") == "floor":
        kwargs["ground"] = Ground((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 0.5, 1000.0, 5.0)
    spec = ObjectSpec(shape="sphere", mass=0.05, radius=0.025, position=(0.0, 0.17, -0.035))
    with pytest.raises(SpecError, match=re.escape(message)):
        grasp_scenario(None, hand="three", obj=spec, min_normal_force=0.5,  # type: ignore[arg-type]
                       max_normal_force=5.0, **kwargs)  # fmt: skip


@pytest.mark.slow
def test_hold_open_parks_a_finger_that_cannot_follow_and_the_scenario_lifts() -> None:
    """The five-finger hand lifting a 24 g sphere 2.5 cm: f4 cannot follow the lift.

    With every open finger following (the default) the search refuses
    (reach); with ``hold_open`` f4 holds still, clear of the sphere along the
    lift, and the written scenario parks it (``[grasp] parked``). In the
    plant (finger links on; mu 0.8, as bench_synthesis) the sphere is lifted
    and held, f4's joints never move from the grasp, and none of f4's links
    or its tip ever touches it.
    """
    from multifinger.objects import Sphere
    from multifinger.scenarios.grasp_sections import ObjectSpec
    from multifinger.scenarios.toml_io import scenario_from_dict
    from multifinger.synthesis.scenario_file import grasp_scenario

    hand = resolve_hand("five")
    body = Sphere(mass=0.024342, radius=0.023879)
    position = (0.007789, 0.139366, -0.041999)
    up = -hand.gravity_vector / np.linalg.norm(hand.gravity_vector)
    options = dict(position=position, friction=0.6, displacements=[0.025 * up], load_margin=0.1)
    with pytest.raises(GraspNotFoundError) as refused:
        synthesize(hand, body, **options)
    assert refused.value.requirement == "reach"
    grasp = synthesize(hand, body, hold_open=True, **options)
    assert grasp.parked == ("f4_tip",) and "f4_tip" not in grasp.tip_frames
    spec = ObjectSpec(shape="sphere", mass=body.mass, radius=body.radius, position=position)
    doc = grasp_scenario(grasp, hand="five", obj=spec, min_normal_force=0.5, max_normal_force=5.0,
                         lift=0.025, duration=2.3, gravity_vector=hand.gravity_vector,
                         plant_friction=0.8,
                         handover=0.3)  # fmt: skip
    assert doc["grasp"]["parked"] == ["f4_tip"]
    sc = scenario_from_dict(doc)
    result = sc.run()
    summary = sc.summary(result)["object"]
    assert summary["verdict"] == "held"
    rise = (result.objects.position[-1] - result.objects.position[0]) @ up
    assert rise == pytest.approx(0.025, abs=2e-3)
    f4 = hand.finger_slices[3]
    assert np.abs(result.q[:, f4] - grasp.q[f4]).max() < 2e-3  # the joint loop holds it
    assert (result.objects.contact_depth[:, 3] <= 0.0).all()  # its tip never touches
    sim = sc.build()[0]
    links, model = sim.world.links, sim.plant.model
    assert links is not None
    moved_by = [model.joints[model.frames[model.getFrameId(c.link)].parentJoint].idx_v
                for c in links.capsules]  # fmt: skip
    mine = [f4.start <= iv < f4.stop for iv in moved_by]
    assert sum(mine) == 3  # f4's three phalanx capsules
    for q, p in zip(result.q[::25], result.objects.position[::25]):
        depth = links.penetration(sim.plant, q, body, p, np.eye(3))
        assert depth[mine].max() <= 0.0
