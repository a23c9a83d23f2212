"""Hand specification: validation, presets, TOML round trip and file-level errors."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from multifinger.exceptions import MultifingerError, SpecError, SpecFileError
from multifinger.spec import (
    PRESETS,
    FingerSpec,
    HandSpec,
    Inertia,
    JointLimits,
    PalmSpec,
    Phalanx,
    dumps_spec,
    load_spec,
    loads_spec,
    paper_hand,
    preset,
    save_spec,
)
from multifinger.spec.toml_io import spec_to_dict

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"paper": "two_finger_paper", "three": "three_finger", "five": "five_finger"}
PAPER_TOML = ROOT / "robots" / "two_finger_paper" / "two_finger_paper.toml"


# --------------------------------------------------------------------------- helpers
def inertia() -> Inertia:
    return Inertia(ixx=1e-7, iyy=1e-6, izz=1e-6)


def phalanx(**kw) -> Phalanx:
    args = {"length": 0.05, "mass": 0.03, "com": 0.025, "inertia": inertia()}
    args.update(kw)
    return Phalanx(**args)


def finger(**kw) -> FingerSpec:
    args = {
        "base_position": (0.0, 0.1, 0.0),
        "base_rpy": (0.0, 0.0, 0.0),
        "phalanges": (phalanx(), phalanx(), phalanx()),
    }
    args.update(kw)
    return FingerSpec(**args)


def palm(**kw) -> PalmSpec:
    args = {"length": 0.07, "height": 0.1, "width": 0.05}
    args.update(kw)
    return PalmSpec(**args)


def esc(s: str) -> str:
    return re.escape(s)


# --------------------------------------------------------------------------- Python API
class TestValidationAPI:
    def test_valid_objects_build(self):
        hand = HandSpec(name="h", palm=palm(), fingers=(finger(),))
        assert hand.n_fingers == 1
        assert hand.n_joints == 3
        assert hand.joint_names() == ["f1_mcp", "f1_pip", "f1_dip"]
        assert hand.tip_frames() == ["f1_tip"]
        # ints and numpy scalars are accepted and stored as Python floats
        p = phalanx(length=1, mass=np.float64(0.5), com=np.float32(0.25))
        assert type(p.length) is float and p.length == 1.0
        assert type(p.mass) is float and type(p.com) is float
        f = finger(base_position=np.array([0.1, 0.2, 0.3]), base_rpy=[0, 0, 1])
        assert f.base_position == (0.1, 0.2, 0.3)
        assert all(type(x) is float for x in f.base_position + f.base_rpy)
        # lists of phalanges / fingers are stored as tuples
        assert isinstance(finger(phalanges=[phalanx()] * 3).phalanges, tuple)
        assert isinstance(HandSpec("h", palm(), [finger()]).fingers, tuple)

    @pytest.mark.parametrize("value", [0, 0.0, -0.05, -1e-12])
    def test_phalanx_length_must_be_positive(self, value):
        with pytest.raises(SpecError, match=r"^length = .* is invalid: must be > 0 \[m\]$") as e:
            phalanx(length=value, com=0.0)
        assert e.value.field == "length"
        assert e.value.value == value

    @pytest.mark.parametrize("field", ["length", "height", "width", "mass"])
    @pytest.mark.parametrize("value", [0.0, -0.01])
    def test_palm_fields_must_be_positive(self, field, value):
        with pytest.raises(SpecError, match=rf"^{field} = .* is invalid: must be > 0 \["):
            palm(**{field: value})

    @pytest.mark.parametrize("value", [0, 0.0, -0.01])
    def test_phalanx_mass_must_be_positive(self, value):
        with pytest.raises(SpecError, match=r"^mass = .* is invalid: must be > 0 \[kg\]$"):
            phalanx(mass=value)

    def test_phalanx_radius_must_be_positive(self):
        with pytest.raises(SpecError, match=r"^radius = .* must be > 0 \[m\]$"):
            phalanx(radius=0.0)

    def test_tip_radius_must_be_positive(self):
        with pytest.raises(SpecError, match=r"^tip_radius = .* must be > 0 \[m\]$"):
            finger(tip_radius=0.0)

    @pytest.mark.parametrize("com", [-1e-6, 0.050001, 0.1])
    def test_com_outside_length(self, com):
        with pytest.raises(
            SpecError, match=esc("com = ") + r".*" + esc("must be in [0, 0.05] [m]")
        ):
            phalanx(length=0.05, com=com)

    @pytest.mark.parametrize("com", [0.0, 0.05])
    def test_com_at_the_ends_is_valid(self, com):
        assert phalanx(length=0.05, com=com).com == com

    @pytest.mark.parametrize(
        "products",
        [
            {"ixy": 2e-6},  # ixx * iyy = 1e-12 < ixy^2 = 4e-12
            {"ixz": -1.5e-6},
            {"iyz": 5e-6},
            {"ixy": 1e-6, "ixz": 1e-6, "iyz": 1e-6},
        ],
    )
    def test_inertia_must_be_positive_definite(self, products):
        with pytest.raises(SpecError, match=r"^ixy/ixz/iyz = .*positive definite") as e:
            Inertia(ixx=1e-6, iyy=1e-6, izz=1e-6, **products)
        assert e.value.field == "ixy/ixz/iyz"

    def test_small_products_of_inertia_are_accepted(self):
        i = Inertia(ixx=2e-6, iyy=2e-6, izz=2e-6, ixy=1e-7, ixz=-1e-7, iyz=5e-8)
        np.testing.assert_array_equal(i.matrix(), i.matrix().T)
        assert i.matrix()[0, 1] == 1e-7 and i.matrix()[2, 0] == -1e-7

    @pytest.mark.parametrize(
        "moments", [(1, 1, 3), (3, 1, 1), (1, 3, 1), (1, 1, 2.01), (0.1, 5, 1)]
    )
    def test_triangle_inequality(self, moments):
        ixx, iyy, izz = (m * 1e-6 for m in moments)
        with pytest.raises(SpecError, match=r"^ixx/iyy/izz = .*triangle inequality") as e:
            Inertia(ixx=ixx, iyy=iyy, izz=izz)
        assert e.value.field == "ixx/iyy/izz"

    def test_triangle_inequality_with_products(self):
        # A tensor with principal moments (1, 1, 3) seen in a rotated frame: its
        # diagonal (1.5, 1.5, 2) satisfies the inequality, its eigenvalues do not.
        c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
        rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ np.array(
            [[1, 0, 0], [0, c, -s], [0, s, c]]
        )
        t = rot @ np.diag([1.0, 1.0, 3.0]) @ rot.T * 1e-6
        d = np.diag(t)
        assert d[0] + d[1] >= d[2] and d[0] + d[2] >= d[1]  # the diagonal alone looks fine
        with pytest.raises(SpecError, match="triangle inequality"):
            Inertia(ixx=t[0, 0], iyy=t[1, 1], izz=t[2, 2], ixy=t[0, 1], ixz=t[0, 2], iyz=t[1, 2])

    def test_triangle_equality_is_a_valid_flat_plate(self):
        Inertia(ixx=1e-6, iyy=1e-6, izz=2e-6)  # thin plate: Ixx + Iyy = Izz

    @pytest.mark.parametrize("name", ["ixx", "iyy", "izz"])
    def test_principal_moments_must_be_positive(self, name):
        kw = {"ixx": 1e-6, "iyy": 1e-6, "izz": 1e-6, name: 0.0}
        with pytest.raises(SpecError, match=rf"^{name} = 0\.0 is invalid: must be > 0 \[kg m\^2\]"):
            Inertia(**kw)

    @pytest.mark.parametrize("lower, upper", [(1.0, 1.0), (1.0, 0.5), (0.0, -0.1)])
    def test_joint_upper_must_exceed_lower(self, lower, upper):
        with pytest.raises(SpecError, match=rf"^upper = .* must be > lower = {lower:g} \[rad\]"):
            JointLimits(lower=lower, upper=upper)

    @pytest.mark.parametrize("kw", [{"lower": -7.0}, {"upper": 7.0}])
    def test_joint_angles_within_two_pi(self, kw):
        with pytest.raises(SpecError, match=esc("must be in [-6.28319, 6.28319] [rad]")):
            JointLimits(**kw)

    @pytest.mark.parametrize("kw", [{"effort": 0.0}, {"velocity": -1.0}])
    def test_joint_effort_velocity_positive(self, kw):
        (name,) = kw
        with pytest.raises(SpecError, match=rf"^{name} = .* must be > 0"):
            JointLimits(**kw)

    @pytest.mark.parametrize("fingers", [(), []])
    def test_zero_fingers(self, fingers):
        with pytest.raises(SpecError, match=r"^fingers = .*at least 1 finger"):
            HandSpec(name="h", palm=palm(), fingers=fingers)

    def test_fingers_must_be_finger_specs(self):
        with pytest.raises(SpecError, match=esc("fingers[1]") + ".*must be a FingerSpec"):
            HandSpec(name="h", palm=palm(), fingers=(finger(), "f2"))
        with pytest.raises(SpecError, match=r"^palm = .*must be a PalmSpec"):
            HandSpec(name="h", palm={"length": 1}, fingers=(finger(),))

    @pytest.mark.parametrize("n", [0, 1, 2, 4, 5])
    def test_finger_needs_exactly_three_phalanges(self, n):
        with pytest.raises(
            SpecError, match=rf"^phalanges = '<{n} phalanges>' .*exactly 3 phalanges"
        ):
            finger(phalanges=(phalanx(),) * n)

    def test_phalanges_must_be_phalanx_objects(self):
        with pytest.raises(SpecError, match=esc("phalanges[2]") + ".*must be a Phalanx"):
            finger(phalanges=(phalanx(), phalanx(), {"length": 0.05}))
        with pytest.raises(SpecError, match=r"^inertia = .*must be an Inertia"):
            phalanx(inertia=(1e-6, 1e-6, 1e-6))
        with pytest.raises(SpecError, match=r"^joint = .*must be a JointLimits"):
            phalanx(joint=(-1.0, 1.0))

    @pytest.mark.parametrize("bad", [True, False, "0.05", None, [0.05], b"1", 1 + 0j])
    def test_non_numbers_rejected(self, bad):
        with pytest.raises(SpecError, match=r"^length = .* is invalid: must be a number \[m\]$"):
            phalanx(length=bad)
        with pytest.raises(SpecError, match=r"^mass = .* must be a number \[kg\]$"):
            phalanx(mass=bad)
        with pytest.raises(SpecError, match=r"^ixy = .* must be a number \[kg m\^2\]$"):
            Inertia(ixx=1e-6, iyy=1e-6, izz=1e-6, ixy=bad)

    def test_numpy_bool_rejected(self):
        with pytest.raises(SpecError, match="must be a number"):
            palm(length=np.bool_(True))

    @pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, np.float64("nan")])
    def test_nan_and_inf_rejected(self, bad):
        with pytest.raises(SpecError, match=r"^length = .* must be a finite number \[m\]$"):
            phalanx(length=bad)
        with pytest.raises(SpecError, match=r"^com = .* must be a finite number \[m\]$"):
            phalanx(com=bad)
        with pytest.raises(SpecError, match=r"^tip_radius = .* must be a finite number"):
            finger(tip_radius=bad)
        with pytest.raises(SpecError, match=esc("base_position[1] = ") + ".*finite number"):
            finger(base_position=(0.0, bad, 0.0))

    def test_integer_too_large_for_float(self):
        with pytest.raises(SpecError, match=r"^length = .* must be a finite number \[m\]$"):
            palm(length=10**400)

    @pytest.mark.parametrize("bad", [(0.0, 0.1), (0.0, 0.1, 0.0, 0.0), (), "abc", 0.1, None])
    def test_base_position_wrong_length(self, bad):
        with pytest.raises(
            SpecError, match=r"^base_position = .*must be a list of 3 numbers \[m\]$"
        ):
            finger(base_position=bad)

    def test_base_rpy_wrong_length(self):
        with pytest.raises(SpecError, match=r"^base_rpy = .*must be a list of 3 numbers \[rad\]$"):
            finger(base_rpy=(0.0, 0.0))

    def test_base_position_element_type(self):
        with pytest.raises(SpecError, match=esc("base_position[2] = 'x'") + ".*must be a number"):
            finger(base_position=(0.0, 0.1, "x"))

    @pytest.mark.parametrize("bad", ["", "my hand", "a-b", "hand.1", 3, None])
    def test_hand_name(self, bad):
        with pytest.raises(SpecError, match=r"^name = .*letters, digits and underscores"):
            HandSpec(name=bad, palm=palm(), fingers=(finger(),))

    def test_errors_are_value_errors_and_multifinger_errors(self):
        with pytest.raises(ValueError):
            phalanx(length=-1.0)
        with pytest.raises(MultifingerError):
            phalanx(length=-1.0)

    def test_specs_are_frozen(self):
        p = phalanx()
        with pytest.raises(AttributeError):
            p.length = -1.0  # type: ignore[misc]


# --------------------------------------------------------------------------- Inertia.cylinder
@pytest.mark.parametrize(
    "mass, length, radius",
    [
        (0.034, 0.05, 0.005),
        (0.012, 0.02, 0.005),
        (1.0, 1.0, 0.1),
        (0.0096, 0.016, 0.005),
        (0.01, 0.01, 0.02),  # a thick disc: still a valid rigid body
    ],
)
def test_cylinder_inertia(mass, length, radius):
    i = Inertia.cylinder(mass, length, radius)
    # Solid cylinder about its centre (any mechanics handbook).
    assert i.izz == pytest.approx(mass * (3 * radius**2 + length**2) / 12.0, rel=1e-14)
    assert i.iyy == i.izz
    assert i.ixx == pytest.approx(0.5 * mass * radius * radius, rel=1e-14)
    assert (i.ixy, i.ixz, i.iyz) == (0.0, 0.0, 0.0)
    a, b, c = sorted([i.ixx, i.iyy, i.izz])
    assert a > 0 and a + b >= c
    for x, y, z in [(i.ixx, i.iyy, i.izz), (i.iyy, i.izz, i.ixx), (i.izz, i.ixx, i.iyy)]:
        assert x + y >= z


# --------------------------------------------------------------------------- presets
def test_paper_preset_is_table_1():
    hand = preset("paper")
    assert hand == paper_hand()
    assert hand.name == "two_finger_paper"
    assert hand.n_fingers == 2
    assert (hand.palm.length, hand.palm.height, hand.palm.width) == pytest.approx(
        (0.07, 0.1, 0.05), rel=1e-15
    )
    L0, h, b = 0.07, 0.1, 0.05
    table = [  # L [m], m [kg], Izz [kg m^2]
        (0.05, 0.034, 7.083e-6),
        (0.03, 0.015, 1.125e-6),
        (0.02, 0.012, 4e-7),
    ]
    expected_mcp = [(L0 / 2, h, -b / 2), (-L0 / 2, h, -b / 2)]
    for f, mcp in zip(hand.fingers, expected_mcp):
        assert f.base_position == pytest.approx(mcp, rel=1e-15, abs=0)
        assert len(f.phalanges) == 3
        for p, (length, mass, izz) in zip(f.phalanges, table):
            assert p.length == pytest.approx(length, rel=1e-15)
            assert p.com == pytest.approx(length / 2, rel=1e-15)
            assert p.mass == pytest.approx(mass, rel=1e-15)
            assert p.inertia.izz == pytest.approx(izz, rel=1e-15)
            # Table 1 is the slender-rod value to its rounding
            assert p.inertia.izz == pytest.approx(mass * length**2 / 12, rel=1e-3)
            i = p.inertia
            a, b2, c = sorted([i.ixx, i.iyy, i.izz])
            assert a + b2 >= c
        np.testing.assert_array_equal(f.lengths, [0.05, 0.03, 0.02])
    # finger 1 stretched along +x, finger 2 mirrored along -x; both flex to +y
    r1, r2 = hand.fingers[0].base_rotation(), hand.fingers[1].base_rotation()
    np.testing.assert_allclose(r1, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(r2 @ [1, 0, 0], [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(r2 @ [0, 1, 0], [0, 1, 0], atol=1e-12)


def test_three_and_five_presets():
    three, five = preset("three"), preset("five")
    assert (three.name, three.n_fingers) == ("three_finger", 3)
    assert (five.name, five.n_fingers) == ("five_finger", 5)
    assert five.n_joints == 15
    # tripod: MCPs on a 35 mm circle around (0, h, -b/2)
    for f in three.fingers:
        x, y, z = f.base_position
        assert y == pytest.approx(three.palm.height)
        assert math.hypot(x, z + three.palm.width / 2) == pytest.approx(0.035)
    for f in five.fingers:
        for p in f.phalanges:
            assert p.com == pytest.approx(p.length / 2)
            assert p.mass == pytest.approx(0.6 * p.length)


def test_unknown_preset():
    with pytest.raises(
        SpecError, match=r"^preset = 'six' is invalid: must be one of paper, three, five$"
    ):
        preset("six")
    assert sorted(PRESETS) == ["five", "paper", "three"]


# --------------------------------------------------------------------------- TOML round trip
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_preset_round_trip(name):
    spec = preset(name)
    text = dumps_spec(spec)
    assert loads_spec(text) == spec
    assert dumps_spec(loads_spec(text)) == text


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_committed_toml_matches_preset(name):
    path = ROOT / "robots" / ROBOTS[name] / f"{ROBOTS[name]}.toml"
    committed = path.read_text(encoding="utf-8")
    # parsed and compared to 1e-12: the committed file was written on some processor
    assert _close(spec_to_dict(load_spec(path)), spec_to_dict(preset(name)))
    # writing is exact in one process: text -> spec -> text gives the same text
    assert dumps_spec(loads_spec(committed)) == committed
    assert dumps_spec(loads_spec(dumps_spec(preset(name)))) == dumps_spec(preset(name))


def _close(a, b, rel=1e-12):
    """Nested dicts/lists equal, floats within ``rel`` (the rule for committed files)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_close(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(_close, a, b))
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=rel, abs_tol=1e-15)
    return a == b


def test_close_tells_a_changed_number():
    d = spec_to_dict(preset("three"))
    assert _close(d, spec_to_dict(preset("three")))
    d["fingers"][1]["base_position"][0] *= 1 + 1e-9
    assert not _close(d, spec_to_dict(preset("three")))


def test_save_and_load(tmp_path):
    spec = preset("three")
    out = tmp_path / "hand.toml"
    save_spec(spec, out)
    assert out.read_text(encoding="utf-8") == dumps_spec(spec)
    assert load_spec(out) == spec
    assert load_spec(str(out)) == spec


def test_round_trip_preserves_nondefault_values():
    p = Phalanx(
        length=0.1 / 3,
        mass=1e-3 * math.pi,
        com=0.0,
        inertia=Inertia(ixx=3e-7, iyy=2.5e-7, izz=1.5e-7, ixy=1e-9, ixz=-2e-9, iyz=1.0 / 3e9),
        radius=0.004,
        joint=JointLimits(lower=-0.1, upper=2.0, effort=0.25, velocity=7.5),
    )
    hand = HandSpec(
        name="Odd_Hand_2",
        palm=PalmSpec(length=0.1, height=0.2, width=0.3, mass=0.7),
        fingers=(FingerSpec((1e-17, -0.0, 123.456), (0.1, -0.2, math.pi), (p, p, p), 0.003),),
    )
    text = dumps_spec(hand)
    back = loads_spec(text)
    assert back == hand
    assert back.fingers[0].phalanges[0].inertia.iyz == 1.0 / 3e9
    assert back.fingers[0].phalanges[0].joint.upper == 2.0
    assert dumps_spec(back) == text
    # a changed value really changes the file
    assert dumps_spec(replace(hand, name="other")) != text


def test_defaults_apply_when_optional_keys_are_omitted():
    text = """
name = "minimal"
[palm]
length = 0.07
height = 0.1
width = 0.05
[[fingers]]
base_position = [0.0, 0.1, 0.0]
base_rpy = [0.0, 0.0, 0.0]
[[fingers.phalanges]]
length = 0.05
mass = 0.03
com = 0.025
inertia = { ixx = 1e-7, iyy = 1e-6, izz = 1e-6 }
[[fingers.phalanges]]
length = 0.03
mass = 0.02
com = 0.015
inertia = { ixx = 1e-7, iyy = 1e-6, izz = 1e-6 }
[[fingers.phalanges]]
length = 2
mass = 1
com = 1
inertia = { ixx = 1e-7, iyy = 1e-6, izz = 1e-6 }
"""
    hand = loads_spec(text)
    f = hand.fingers[0]
    assert f.tip_radius == 0.005
    assert hand.palm.mass == 0.1
    assert f.phalanges[0].joint == JointLimits()
    assert f.phalanges[0].radius == 0.005
    assert f.phalanges[2].length == 2.0 and type(f.phalanges[2].length) is float
    assert loads_spec(dumps_spec(hand)) == hand


# --------------------------------------------------------------------------- property test
finite = {"allow_nan": False, "allow_infinity": False}


@st.composite
def inertias(draw):
    a = draw(st.floats(1e-9, 1e-3, **finite))
    b = draw(st.floats(1e-9, 1e-3, **finite))
    c = draw(st.floats(max(abs(a - b) * (1 + 1e-12), 1e-10), a + b, **finite))
    ixx, iyy, izz = draw(st.permutations([a, b, c]))
    return Inertia(ixx=ixx, iyy=iyy, izz=izz)


@st.composite
def phalanges(draw):
    length = draw(st.floats(1e-3, 1.0, **finite))  # the physical range starts at 1 mm
    com = draw(st.floats(0.0, length, **finite))
    lower = draw(st.floats(-2 * math.pi, 2 * math.pi - 1e-3, **finite))
    upper = draw(st.floats(lower, 2 * math.pi, **finite).filter(lambda u: u > lower))
    return Phalanx(
        length=length,
        mass=draw(st.floats(1e-5, 10.0, **finite)),
        com=com,
        inertia=draw(inertias()),
        radius=draw(st.floats(1e-4, 0.05, **finite)),
        joint=JointLimits(
            lower=lower,
            upper=upper,
            effort=draw(st.floats(1e-3, 1e3, **finite)),
            velocity=draw(st.floats(1e-3, 1e3, **finite)),
        ),
    )


coords = st.floats(-1.0, 1.0, **finite)
angles = st.floats(-math.pi, math.pi, **finite)


@st.composite
def fingers(draw):
    return FingerSpec(
        base_position=draw(st.tuples(coords, coords, coords)),
        base_rpy=draw(st.tuples(angles, angles, angles)),
        phalanges=draw(st.tuples(phalanges(), phalanges(), phalanges())),
        tip_radius=draw(st.floats(1e-4, 0.05, **finite)),
    )


@st.composite
def hands(draw):
    pos = st.floats(1e-3, 1.0, **finite)
    return HandSpec(
        name=draw(st.from_regex(r"[A-Za-z0-9_]{1,12}", fullmatch=True)),
        palm=PalmSpec(draw(pos), draw(pos), draw(pos), draw(st.floats(1e-3, 10.0, **finite))),
        fingers=tuple(draw(st.lists(fingers(), min_size=1, max_size=6))),
    )


@settings(max_examples=30, deadline=None)
@given(hands())
def test_random_specs_round_trip_exactly(hand):
    text = dumps_spec(hand)
    back = loads_spec(text)
    assert back == hand
    assert dumps_spec(back) == text


# --------------------------------------------------------------------------- file-level errors
def line_of(text: str, *steps: str, start: int = 0) -> int:
    """1-based line of the last of ``steps``, each a regex searched from the previous hit.

    ``"N*pattern"`` means the N-th match (1-based) of ``pattern``.
    """
    lines = text.split("\n")
    i = start - 1
    for step in steps:
        m = re.fullmatch(r"(\d+)\*(.*)", step)
        count, pattern = (int(m.group(1)), m.group(2)) if m else (1, step)
        for _ in range(count):
            i += 1
            while not re.search(pattern, lines[i]):
                i += 1
    return i + 1


def set_line(text: str, lineno: int, new: str) -> str:
    lines = text.split("\n")
    lines[lineno - 1] = new
    return "\n".join(lines)


def value_edit(
    steps: tuple[str, ...], new: str, at_table: bool = False
) -> Callable[[str], tuple[str, int]]:
    """Replace the line found by ``steps`` with ``new``.

    The error is expected on that line, or with ``at_table`` on the table
    header found by ``steps[:-1]`` (for errors about a whole table, such as
    an inertia tensor that is not positive definite).
    """

    def edit(text: str) -> tuple[str, int]:
        n = line_of(text, *steps)
        return set_line(text, n, new), line_of(text, *steps[:-1]) if at_table else n

    return edit


def delete_phalanx(finger_index: int, phalanx_index: int) -> Callable[[str], tuple[str, int]]:
    def edit(text: str) -> tuple[str, int]:
        start = line_of(text, f"{finger_index + 1}*^\\[\\[fingers\\]\\]$")
        first = line_of(text, f"{phalanx_index + 1}*^\\[\\[fingers\\.phalanges\\]\\]$", start=start)
        lines = text.split("\n")
        end = first  # exclusive 0-based end: the next [[...]] header or EOF
        while end < len(lines) and not lines[end].startswith("[["):
            end += 1
        del lines[first - 1 : end]
        return "\n".join(lines), start

    return edit


def duplicate_phalanx(finger_index: int) -> Callable[[str], tuple[str, int]]:
    def edit(text: str) -> tuple[str, int]:
        start = line_of(text, f"{finger_index + 1}*^\\[\\[fingers\\]\\]$")
        first = line_of(text, r"^\[\[fingers\.phalanges\]\]$", start=start)
        lines = text.split("\n")
        end = first
        while end < len(lines) and not lines[end].startswith("[["):
            end += 1
        block = lines[first - 1 : end]
        lines[first - 1 : first - 1] = block
        return "\n".join(lines), start

    return edit


def bad_base_position(text: str) -> tuple[str, int]:
    """Replace finger 2's multi-line base_position array by a 2-element one."""
    n = line_of(text, F2, "^base_position = ")
    close = line_of(text, r"^\]$", start=n)
    lines = text.split("\n")
    lines[n - 1 : close] = ["base_position = [-0.035, 0.1]"]
    return "\n".join(lines), n


def zero_fingers(text: str) -> tuple[str, int]:
    head = text[: text.index("[[fingers]]")]
    head = head.replace('name = "two_finger_paper"\n', 'name = "two_finger_paper"\nfingers = []\n')
    return head, line_of(head, r"^fingers = \[\]$")


def no_fingers(text: str) -> tuple[str, None]:
    return text[: text.index("[[fingers]]")], None


def insert_after(steps: tuple[str, ...], new: str) -> Callable[[str], tuple[str, int]]:
    def edit(text: str) -> tuple[str, int]:
        n = line_of(text, *steps)
        lines = text.split("\n")
        lines.insert(n, new)
        return "\n".join(lines), n + 1

    return edit


def remove_line(steps: tuple[str, ...], header: str) -> Callable[[str], tuple[str, int]]:
    """Delete the line found by ``steps``; the error is expected at the table header above it."""

    def edit(text: str) -> tuple[str, int]:
        n = line_of(text, *steps)
        lines = text.split("\n")
        h = n - 1
        while not re.search(header, lines[h - 1]):
            h -= 1
        del lines[n - 1]
        return "\n".join(lines), h

    return edit


F1 = r"^\[\[fingers\]\]$"
F2 = "2*" + F1
PH = r"^\[\[fingers\.phalanges\]\]$"
INERTIA = r"^\[fingers\.phalanges\.inertia\]$"
JOINT = r"^\[fingers\.phalanges\.joint\]$"

#: id -> (edit, field path, fragment of the valid range)
BAD_FILES: dict[str, tuple[Callable[[str], tuple[str, int | None]], str, str]] = {
    "negative_length": (
        value_edit((F1, "2*" + PH, "^length = "), "length = -0.03"),
        "fingers[0].phalanges[1].length",
        "must be > 0 [m]",
    ),
    "zero_length_finger2": (
        value_edit((F2, PH, "^length = "), "length = 0.0"),
        "fingers[1].phalanges[0].length",
        "must be > 0 [m]",
    ),
    "zero_palm_width": (
        value_edit((r"^\[palm\]$", "^width = "), "width = 0"),
        "palm.width",
        "must be > 0 [m]",
    ),
    "zero_mass": (
        value_edit((F2, "3*" + PH, "^mass = "), "mass = 0.0"),
        "fingers[1].phalanges[2].mass",
        "must be > 0 [kg]",
    ),
    "com_beyond_length": (
        value_edit((F2, "3*" + PH, "^com = "), "com = 0.03"),
        "fingers[1].phalanges[2].com",
        "must be in [0, 0.02] [m]",
    ),
    "negative_com": (
        value_edit((F1, PH, "^com = "), "com = -0.001"),
        "fingers[0].phalanges[0].com",
        "must be in [0, 0.05] [m]",
    ),
    "not_positive_definite": (
        value_edit((F1, PH, INERTIA, "^ixy = "), "ixy = 1e-5", at_table=True),
        "fingers[0].phalanges[0].inertia.ixy/ixz/iyz",
        "must be positive definite",
    ),
    "triangle_inequality": (
        value_edit((F2, "2*" + PH, INERTIA, "^ixx = "), "ixx = 3e-6", at_table=True),
        "fingers[1].phalanges[1].inertia.ixx/iyy/izz",
        "triangle inequality I_a + I_b >= I_c",
    ),
    "negative_moment": (
        value_edit((F1, "3*" + PH, INERTIA, "^izz = "), "izz = -4e-07"),
        "fingers[0].phalanges[2].inertia.izz",
        "must be > 0 [kg m^2]",
    ),
    "upper_below_lower": (
        value_edit((F1, "2*" + PH, JOINT, "^upper = "), "upper = -2.0"),
        "fingers[0].phalanges[1].joint.upper",
        "must be > lower = -1.5708 [rad]",
    ),
    "lower_out_of_range": (
        value_edit((F2, PH, JOINT, "^lower = "), "lower = -7.0"),
        "fingers[1].phalanges[0].joint.lower",
        "must be in [-6.28319, 6.28319] [rad]",
    ),
    "string_for_number": (
        value_edit((F1, PH, "^mass = "), 'mass = "heavy"'),
        "fingers[0].phalanges[0].mass",
        "must be a number [kg]",
    ),
    "bool_for_number": (
        value_edit((F2, "^tip_radius = "), "tip_radius = true"),
        "fingers[1].tip_radius",
        "must be a number [m]",
    ),
    "nan": (
        value_edit((F1, "3*" + PH, "^length = "), "length = nan"),
        "fingers[0].phalanges[2].length",
        "must be a finite number [m]",
    ),
    "inf": (
        value_edit((F1, PH, JOINT, "^effort = "), "effort = inf"),
        "fingers[0].phalanges[0].joint.effort",
        "must be a finite number [N m]",
    ),
    "huge_integer": (
        value_edit((r"^\[palm\]$", "^length = "), "length = 1" + "0" * 400),
        "palm.length",
        "must be a finite number [m]",
    ),
    "base_position_wrong_length": (
        bad_base_position,
        "fingers[1].base_position",
        "must be a list of 3 numbers [m]",
    ),
    "bad_name": (
        value_edit((r"^name = ",), 'name = "two finger"'),
        "name",
        "letters, digits and underscores",
    ),
    "unknown_key_palm": (
        insert_after((r"^\[palm\]$", "^width = "), 'colour = "red"'),
        "palm.colour",
        "unknown key; valid keys: length, height, width, mass",
    ),
    "unknown_key_phalanx": (
        value_edit((F2, "2*" + PH, "^com = "), "centre = 0.015"),
        "fingers[1].phalanges[1].centre",
        "unknown key; valid keys: length, mass, com, inertia, radius, joint",
    ),
    "unknown_key_inertia": (
        value_edit((F1, PH, INERTIA, "^iyz = "), "izy = 0.0"),
        "fingers[0].phalanges[0].inertia.izy",
        "unknown key; valid keys: ixx, iyy, izz, ixy, ixz, iyz",
    ),
    "unknown_key_top": (
        insert_after((r"^name = ",), "version = 2"),
        "version",
        "unknown key; valid keys: name, palm, fingers",
    ),
    "missing_com": (
        remove_line((F1, "2*" + PH, "^com = "), PH),
        "fingers[0].phalanges[1].com",
        "this key is required",
    ),
    "missing_ixx": (
        remove_line((F2, "3*" + PH, INERTIA, "^ixx = "), INERTIA),
        "fingers[1].phalanges[2].inertia.ixx",
        "this key is required",
    ),
    "zero_fingers": (zero_fingers, "fingers", "a hand needs at least 1 finger"),
    "missing_fingers": (no_fingers, "fingers", "this key is required"),
    "two_phalanges": (
        delete_phalanx(0, 2),
        "fingers[0].phalanges",
        "a finger has exactly 3 phalanges",
    ),
    "four_phalanges": (
        duplicate_phalanx(1),
        "fingers[1].phalanges",
        "a finger has exactly 3 phalanges",
    ),
}


def paper_text() -> str:
    return PAPER_TOML.read_text(encoding="utf-8")


def write_bad(tmp_path: Path, case: str) -> tuple[Path, int | None, str, str, str]:
    edit, field, valid = BAD_FILES[case]
    text, line = edit(paper_text())
    path = tmp_path / f"bad_{case}.toml"
    path.write_text(text, encoding="utf-8")
    return path, line, field, valid, text


def test_line_helper_finds_the_edited_lines():
    """Sanity check of the test helpers themselves, independent of the package."""
    text = paper_text()
    lines = text.split("\n")
    n = line_of(text, F2, "3*" + PH, "^mass = ")
    assert lines[n - 1] == "mass = 0.012"
    assert lines[: n - 1].count("[[fingers]]") == 2
    assert lines[: n - 1].count("[[fingers.phalanges]]") == 6
    edited, line = BAD_FILES["negative_length"][0](text)
    assert edited.split("\n")[line - 1] == "length = -0.03"
    assert edited.count("\n") == text.count("\n")
    edited, line = delete_phalanx(0, 2)(text)
    assert edited.count("[[fingers.phalanges]]") == 5
    edited, line = duplicate_phalanx(1)(text)
    assert edited.count("[[fingers.phalanges]]") == 7


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_file_error_names_file_line_field_and_range(tmp_path, case):
    path, line, field, valid, text = write_bad(tmp_path, case)
    with pytest.raises(SpecError) as e:
        load_spec(path)
    msg = str(e.value)
    assert "\n" not in msg
    assert e.value.field == field
    assert e.value.source == str(path)
    assert e.value.line == line
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    assert msg.startswith(where + field + " = ")
    assert valid in msg
    # the same text through loads_spec names the given source
    with pytest.raises(SpecError) as e2:
        loads_spec(text, source="given.toml")
    assert e2.value.line == line
    assert str(e2.value).startswith(where.replace(str(path), "given.toml"))


def test_bad_value_on_a_multiline_array_points_to_its_key(tmp_path):
    text = paper_text()
    n = line_of(text, F2, "^base_position = ")
    # base_position[1] spans the next lines; its error is located to the key line
    text = set_line(text, n + 2, '    "high",')
    path = tmp_path / "elem.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpecError) as e:
        load_spec(path)
    assert e.value.field == "fingers[1].base_position[1]"
    assert e.value.line == n
    assert "must be a number [m]" in str(e.value)


@pytest.mark.parametrize(
    "edit, pattern",
    [
        ((r"^\[palm\]$",), "[palm"),
        ((F1, PH, "^mass = "), "mass = "),
        ((F2, "2*" + PH, "^com = "), "com = 0.015 0.02"),
        ((F1, PH, "^radius = "), "length = 0.05"),  # duplicate key
        ((F1, "^base_rpy = "), "base_rpy = [0.0, 0.0"),
    ],
    ids=["unclosed_header", "missing_value", "two_values", "duplicate_key", "unclosed_array"],
)
def test_toml_syntax_error_has_the_line(tmp_path, edit, pattern):
    text = paper_text()
    n = line_of(text, *edit)
    text = set_line(text, n, pattern)
    path = tmp_path / "syntax.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpecFileError) as e:
        load_spec(path)
    msg = str(e.value)
    assert "\n" not in msg
    assert e.value.source == str(path)
    assert "TOML syntax error" in msg
    assert e.value.line is not None and e.value.line >= n
    assert msg.startswith(f"{path}:{e.value.line}: TOML syntax error: ")
    if pattern != "base_rpy = [0.0, 0.0":  # an unclosed array is noticed a line later
        assert e.value.line == n
    assert "at line" not in msg  # the line is reported once, in front


@pytest.mark.parametrize("content", ["", "   \n\n\t\n"])
def test_empty_file(tmp_path, content):
    path = tmp_path / "empty.toml"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(SpecFileError, match=r"empty") as e:
        load_spec(path)
    assert str(e.value).startswith(f"{path}: ")
    assert e.value.line is None


def test_missing_file(tmp_path):
    path = tmp_path / "nope" / "hand.toml"
    with pytest.raises(SpecFileError) as e:
        load_spec(path)
    assert str(e.value) == f"{path}: no such file"


def test_unreadable_files(tmp_path):
    with pytest.raises(SpecFileError, match=r"cannot read the file"):
        load_spec(tmp_path)  # a directory
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\xff\xfe\x00name = 1")
    with pytest.raises(SpecFileError, match=r"cannot read the file") as e:
        load_spec(binary)
    assert "\n" not in str(e.value)


def test_integer_literal_over_python_digit_limit(tmp_path):
    text = set_line(
        paper_text(), line_of(paper_text(), r"^\[palm\]$", "^length = "), "length = " + "1" * 5000
    )
    with pytest.raises((SpecError, SpecFileError)) as e:
        loads_spec(text, "big.toml")
    assert str(e.value).startswith("big.toml")
    assert "\n" not in str(e.value)


def test_wrong_structure(tmp_path):
    text = paper_text().replace("[palm]", "[palm.extra]\nx = 1\n[palm]", 1)
    with pytest.raises(SpecError, match=esc("palm.extra") + ".*unknown key"):
        loads_spec(text)
    text = paper_text().replace('name = "two_finger_paper"', 'name = "h"\nfingers = 3', 1)
    text = text[: text.index("[[fingers]]")]
    with pytest.raises(SpecError, match=r"fingers = 3 is invalid: must be an array of tables"):
        loads_spec(text)
    text = paper_text()
    text = text[: text.index("[[fingers.phalanges]]")] + "phalanges = [1, 2, 3]\n"
    with pytest.raises(
        SpecError, match=esc("fingers[0].phalanges[0] = 1 is invalid: must be a table")
    ):
        loads_spec(text)
