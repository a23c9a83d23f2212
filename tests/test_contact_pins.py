"""Pinned contacts (``[grasp] contacts``, ``synthesize(contacts=...)``) against independent truths.

The paper hand's two fingers pinch pinch-hold's box (40 x 30 x 30 mm at
(0, 0.17, -0.025) m); they move in the plane z = -0.025 m, so the pinned
points lie in it. The checks use Pinocchio's forward kinematics and the
box's closed-form faces (a point of the +x face has body x = +20 mm and
outward normal +x; a rotation maps body to world), never the synthesis' own
intermediate values; the refusals name the field, the value and what is valid.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from multifinger.exceptions import ArgumentError, GraspNotFoundError, SpecError
from multifinger.model import resolve_hand
from multifinger.objects import Box, Sphere
from multifinger.synthesis import synthesize
from multifinger.synthesis.candidates import CONTACT_PIN_REACH

MU = 0.6
BOX = Box(mass=0.03, size=(0.04, 0.03, 0.03))
CENTER = np.array([0.0, 0.17, -0.025])
TIP, DEPTH = 0.005, 5e-4  # the paper hand's tip radius, the contact depth [m]


@pytest.fixture(scope="module")
def paper():
    return resolve_hand("paper")


def _tips(hand, q):
    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, np.asarray(q, dtype=float))
    return np.array([data.oMf[f].translation.copy() for f in hand.tip_frame_ids])


def _rotation(quaternion):
    x, y, z, w = quaternion
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


@pytest.mark.parametrize(
    ("quaternion", "pinned"),
    [
        ((0.0, 0.0, 0.0, 1.0), [[0.02, 0.004, 0.0], [-0.02, -0.005, 0.0]]),
        # turned 180 deg about z: body +x points along world -x, so f1 (at world +x) is
        # pinned on the body's -x face and f2 on its +x face (body y is world -y)
        ((0.0, 0.0, 1.0, 0.0), [[-0.02, 0.004, 0.0], [0.02, -0.005, 0.0]]),
    ],
)
def test_pinned_points_are_where_the_tips_touch(paper, quaternion, pinned):
    grasp = synthesize(
        paper, BOX, position=CENTER, quaternion=quaternion, friction=MU,
        fingers=["f1_tip", "f2_tip"], contacts=pinned,
    )  # fmt: skip
    rot = _rotation(quaternion)
    world = CENTER + np.asarray(pinned) @ rot.T
    body_normals = np.array([[np.sign(p[0]), 0.0, 0.0] for p in pinned])  # the x faces
    outward = body_normals @ rot.T
    tips = _tips(paper, grasp.q)
    # the tip sphere's centre sits on the outward normal through the pinned point
    expected = world + (TIP - DEPTH) * outward
    np.testing.assert_allclose(tips, expected, atol=CONTACT_PIN_REACH)
    np.testing.assert_allclose(grasp.points, world, atol=CONTACT_PIN_REACH)
    np.testing.assert_allclose(grasp.normals, -outward, atol=1e-6)  # inward normals
    assert np.all(grasp.q >= paper.model.lowerPositionLimit)
    assert np.all(grasp.q <= paper.model.upperPositionLimit)


@pytest.mark.parametrize(
    ("quaternion", "faces"),
    [((0.0, 0.0, 0.0, 1.0), ["+x", "-x"]),
     ((0.0, 0.0, 1.0, 0.0), ["-x", "+x"])],  # turned 180 deg about z: body -x is world +x
)  # fmt: skip
def test_pinned_faces_put_each_tip_on_its_face(paper, quaternion, faces):
    grasp = synthesize(
        paper, BOX, position=CENTER, quaternion=quaternion, friction=MU,
        fingers=["f1_tip", "f2_tip"], contacts=faces,
    )  # fmt: skip
    local = (_tips(paper, grasp.q) - CENTER) @ _rotation(quaternion)  # body axes
    half = 0.5 * np.asarray(BOX.size)
    sides = np.array([1.0 if f == "+x" else -1.0 for f in faces])
    np.testing.assert_allclose(local[:, 0], sides * (half[0] + TIP - DEPTH), atol=5e-5)
    assert np.all(np.abs(local[:, 1:]) < half[1:])  # inside the face, not over an edge
    np.testing.assert_allclose(grasp.normals, [[-1, 0, 0], [1, 0, 0]], atol=1e-6)  # world


def test_contacts_follow_the_order_of_fingers(paper):
    """The same pins given finger by finger in another order: the same grasp."""
    kwargs = dict(position=CENTER, friction=MU)
    a = synthesize(paper, BOX, fingers=["f1_tip", "f2_tip"], contacts=["+x", "-x"], **kwargs)
    b = synthesize(paper, BOX, fingers=["f2_tip", "f1_tip"], contacts=["-x", "+x"], **kwargs)
    np.testing.assert_allclose(a.q, b.q, atol=1e-9)
    # and swapped (f1 on -x, f2 on +x): the fingers would cross; no tip reaches its pin
    with pytest.raises(GraspNotFoundError, match="pinned contact"):
        synthesize(paper, BOX, fingers=["f1_tip", "f2_tip"], contacts=["-x", "+x"], **kwargs)


@pytest.mark.parametrize(
    ("obj", "contacts", "message"),
    [
        (BOX, ["+x"], "one contact per finger used: 2"),
        (BOX, ["+x", "+x"], "conflicting: contacts 0 and 1 pin two fingers to one face"),
        (BOX, [[0.02, 0, 0], [0.02, 0, 0]], "conflicting: contacts 0 and 1 pin two fingers"),
        (BOX, ["+x", "+w"], "a face of the box: \\+x, -x, \\+y, -y, \\+z, -z"),
        (BOX, ["+x", [0.025, 0.0, 0.0]], "within 1 mm; it is \\+5 mm off it"),
        (BOX, ["+x", [0.0, 0.0]], "an object-frame point"),
        (BOX, "+x", "a list"),
        (Sphere(mass=0.03, radius=0.02), ["+x", "-x"], "a sphere has no named faces"),
    ],
)
def test_bad_pins_name_the_field(paper, obj, contacts, message):
    with pytest.raises(ArgumentError, match=message) as info:
        synthesize(paper, obj, position=CENTER, friction=MU, contacts=contacts)
    assert info.value.name == "contacts"


PINCH = """
name = "pinch-pinned"
hand = "paper"
duration = 0.3
[object]
shape = "box"
size = [0.04, 0.03, 0.03]
mass = 0.03
position = [0.0, 0.17, -0.025]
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


def test_a_scenario_pinned_on_faces_holds_the_box(paper):
    """At rest the two tips carry the weight m g (friction along the faces) and the box stays."""
    from multifinger.scenarios import loads_scenario

    sc = loads_scenario(PINCH + 'contacts = ["+x", "-x"]\n')
    local = _tips(paper, sc.q0) - CENTER
    np.testing.assert_allclose(np.abs(local[:, 0]), 0.02 + TIP - DEPTH, atol=5e-5)
    result = sc.run()
    carried = result.contact_force[-1].sum(axis=0)
    weight = -0.03 * paper.gravity_vector
    np.testing.assert_allclose(carried, weight, atol=0.02 * np.linalg.norm(weight))
    assert np.linalg.norm(result.objects.position[-1] - CENTER) < 1e-3


@pytest.mark.parametrize(
    ("before", "pin", "message"),
    [
        ("", 'contacts = "+x"', "grasp.contacts = '\\+x' is invalid: must be a list"),
        ("", 'contacts = ["+x"]', "grasp.contacts .* one contact per finger used: 2"),
        ("", 'fingers = ["f1_tip"]\ncontacts = ["+x"]', "grasp.fingers"),
        ("q0 = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\n", 'contacts = ["+x", "-x"]',
         "pins a synthesized grasp"),
    ],
)  # fmt: skip
def test_scenario_pins_are_checked(before, pin, message):
    from multifinger.scenarios import loads_scenario

    with pytest.raises(SpecError, match=message):
        loads_scenario(before + PINCH + pin + "\n")


def test_cli_refuses_a_bad_pin_in_one_line_and_writes_nothing(tmp_path, capsys):
    from multifinger.cli import main

    path = tmp_path / "bad.toml"
    path.write_text(PINCH + 'contacts = ["+x", [0.03, 0.0, 0.0]]\n')
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "grasp.contacts" in err and "1 mm" in err, err
    assert not out.exists()


BOX_ARG = "box size=0.04,0.03,0.03 mass=0.03 position=0,0.17,-0.025"


def test_the_grasp_cli_pins_contacts(paper, tmp_path, capsys):
    """`multifinger grasp --contacts "+x;-x"` writes a scenario whose tips sit on those faces."""
    import tomllib

    from multifinger.cli import main

    out = tmp_path / "out"
    argv = ["grasp", "--hand", "paper", "--object", BOX_ARG, "--friction", "0.6"]
    assert main([*argv, "--contacts", "+x;-x", "--top", "1", "--out", str(out)]) == 0
    doc = tomllib.loads((out / "grasp.toml").read_text())
    local = _tips(paper, doc["q0"]) - CENTER
    np.testing.assert_allclose(local[:, 0], [0.02 + TIP - DEPTH, -(0.02 + TIP - DEPTH)], atol=5e-5)
    capsys.readouterr()
    bad = tmp_path / "bad"
    assert main([*argv, "--contacts", "+x;0.03,0,0", "--out", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "contacts" in err and "+10 mm off" in err, err
    assert not bad.exists()
