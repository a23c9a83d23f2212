"""Scenarios: the built-in ones, the paper's numbers, TOML round trips and located errors."""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import paper_test2_toml
from multifinger.exceptions import (
    MultifingerError,
    SpecError,
    UnreachableTargetError,
    UnstableGainsError,
)
from multifinger.model import HandModel
from multifinger.scenarios import (
    JointGainsSpec,
    LinearSpringSpec,
    Scenario,
    SineReference,
    StepReference,
    TipReference,
    load_scenario,
    loads_scenario,
    named_scenarios,
    scenario,
    set_path,
)
from multifinger.simulation import mismatched_model
from multifinger.spec import preset

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "src" / "multifinger" / "scenarios" / "data"
THREE_TOML = ROOT / "robots" / "three_finger" / "three_finger.toml"

PAPER_SCENARIOS = (
    "paper-test1-sine",
    "paper-test1-step",
    "paper-test2",
    "paper-test2-no-impedance",
    "paper-test3",
)
#: The paper's Test 2 (Section 4.2), in metres.
TIP1_START = (0.135, 0.100, -0.025)
TIP1_TARGET = (0.115, 0.1537, -0.025)
OBJECT_POINT = (0.118, 0.1527, -0.025)


def line_of(text: str, fragment: str, occurrence: int = 1) -> int:
    """1-based number of the ``occurrence``-th line of ``text`` containing ``fragment``."""
    hits = [i for i, line in enumerate(text.splitlines(), start=1) if fragment in line]
    assert len(hits) >= occurrence, (fragment, occurrence)
    return hits[occurrence - 1]


# --------------------------------------------------------------------------- built-ins
def test_named_scenarios_are_the_data_files():
    assert named_scenarios() == sorted(p.stem for p in DATA.glob("*.toml"))
    assert set(PAPER_SCENARIOS) <= set(named_scenarios())


@pytest.mark.parametrize("name", sorted(p.stem for p in DATA.glob("*.toml")))
def test_every_builtin_scenario_loads_and_runs(name):
    sc = scenario(name)
    assert isinstance(sc, Scenario)
    assert sc.name == name
    assert sc.duration > 0 and sc.description
    # the same file, read by path, gives the same scenario
    by_path = scenario(DATA / f"{name}.toml")
    assert dataclasses.replace(by_path, base_dir=".") == sc
    short = dataclasses.replace(sc, duration=0.02)
    r = short.run()
    assert r.n_samples == round(0.02 / sc.dt) + 1
    assert np.isfinite(r.q).all() and np.isfinite(r.tau).all()
    assert r.metadata["scenario"] == name


# --------------------------------------------------------------------------- paper numbers
def test_paper_joint_gains_are_time_constant_0_1():
    for name in PAPER_SCENARIOS:
        sc = scenario(name)
        assert sc.hand == "paper"
        assert sc.q0 is None  # starts at theta = 0
        assert sc.joint_gains.time_constant == 0.1
        assert sc.joint_gains.damping_ratio == 1.0
        g = sc.joint_gains.gains()
        # omega_n = 1/T = 10 rad/s: kp = omega_n^2, kv = 2 zeta omega_n
        assert g.kp == pytest.approx(100.0, rel=1e-12)
        assert g.kv == pytest.approx(20.0, rel=1e-12)


def test_paper_test1_sine_encodes_0_2_sin_pi_t():
    sc = scenario("paper-test1-sine")
    ref = sc.reference
    assert isinstance(ref, SineReference)
    assert ref.amplitude == 0.2
    assert ref.angular_frequency == pytest.approx(math.pi, abs=1e-15)
    assert ref.offset == 0.0 and ref.phase == 0.0
    r = dataclasses.replace(sc, duration=0.3).run()
    # all six joints, starting at rest at theta = 0
    assert r.q_ref.shape[1] == 6
    np.testing.assert_allclose(r.q_ref, 0.2 * np.sin(np.pi * r.t)[:, None] * np.ones(6), atol=1e-12)
    np.testing.assert_array_equal(r.q[0], np.zeros(6))
    np.testing.assert_array_equal(r.v[0], np.zeros(6))


def test_paper_test1_step_is_20_degrees_on_all_joints():
    sc = scenario("paper-test1-step")
    ref = sc.reference
    assert isinstance(ref, StepReference)
    assert ref.final == pytest.approx(0.349066, abs=5e-7)
    assert ref.final == pytest.approx(math.radians(20.0), rel=1e-15)
    assert ref.time == 0.0
    r = dataclasses.replace(sc, duration=0.05).run()
    np.testing.assert_allclose(r.q_ref[1:], math.radians(20.0), rtol=1e-15)
    np.testing.assert_array_equal(r.q[0], np.zeros(6))


def test_paper_fingertip_1_starts_at_135_100_minus_25_mm():
    tips = HandModel.from_spec(preset("paper")).fingertip_positions(np.zeros(6))
    np.testing.assert_allclose(tips[0], TIP1_START, atol=1e-12)


@pytest.mark.parametrize(
    ("name", "gains"),
    [
        ("paper-test2", (1.8089, 1.0, 1.0, 1.0)),
        ("paper-test3", (1.8089, 1.0, 1.0, 1.0)),
        ("paper-test2-no-impedance", (0.0, 0.0, 0.0, 0.0)),
    ],
)
def test_paper_test2_target_object_and_gains(name, gains):
    sc = scenario(name)
    ref = sc.reference
    assert isinstance(ref, TipReference)
    assert len(ref.targets) == 1
    assert ref.targets[0].tip == "f1_tip"
    assert ref.targets[0].position == pytest.approx(TIP1_TARGET, abs=1e-15)
    assert isinstance(sc.contact, LinearSpringSpec)
    assert set(sc.contact.anchors) == {"f1_tip"}
    assert sc.contact.anchors["f1_tip"] == pytest.approx(OBJECT_POINT, abs=1e-15)
    imp = sc.impedance
    assert (imp.kf1, imp.kf2, imp.kp, imp.kv) == gains
    assert imp.enabled == any(gains)
    # the joint goal puts fingertip 1 on the target (closed-form IK); finger 2 holds
    r = dataclasses.replace(sc, duration=0.01).run()
    np.testing.assert_allclose(r.tip_ref[-1, 0], TIP1_TARGET, atol=1e-9)
    np.testing.assert_allclose(r.tip_positions[0, 0], TIP1_START, atol=1e-12)
    np.testing.assert_array_equal(r.q_ref[-1, 3:], np.zeros(3))


def test_paper_test2_variants_differ_only_where_the_paper_says():
    with_imp, without, noisy = (
        scenario(n) for n in ("paper-test2", "paper-test2-no-impedance", "paper-test3")
    )
    keep = {"name", "description", "impedance", "noise"}
    for f in dataclasses.fields(Scenario):
        if f.name not in keep:
            assert getattr(with_imp, f.name) == getattr(without, f.name), f.name
            assert getattr(with_imp, f.name) == getattr(noisy, f.name), f.name
    assert without.impedance != with_imp.impedance
    assert noisy.impedance == with_imp.impedance
    assert with_imp.noise is None and without.noise is None
    assert noisy.noise is not None
    assert noisy.noise.signal_power == "measured"
    assert noisy.noise.snr_db > 0


# --------------------------------------------------------------------------- round trip
ROUND_TRIP = """\
# a three-finger sine test with a hand file next to this one
name = "round-trip"
description = "sine on a hand read from a relative TOML path"
hand = "three_finger.toml"
duration = 0.3
dt = 0.002
substeps = 2
q0 = [0.0, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.1, 0.0]

[reference]
type = "sine"
amplitude = [0.1, 0.2, 0.05, 0.1, 0.2, 0.05, 0.1, 0.2, 0.05]
angular_frequency = 2.0
offset = 0.1
phase = 0.5

[joint_gains]
kp = 64.0
kv = 16.0

[orientation]
roll = 0.0
pitch = 0.0
yaw = 0.0
"""


def test_round_trip_with_relative_hand_path(tmp_path, monkeypatch):
    folder = tmp_path / "scenarios"
    folder.mkdir()
    shutil.copy(THREE_TOML, folder / "three_finger.toml")
    path = folder / "round_trip.toml"
    path.write_text(ROUND_TRIP, encoding="utf-8")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the hand path is relative to the file, not the cwd

    sc = load_scenario(path)
    assert scenario(str(path)) == sc
    assert sc.name == "round-trip"
    assert sc.hand == "three_finger.toml"
    assert Path(sc.base_dir) == folder
    assert sc.duration == 0.3 and sc.dt == 0.002 and sc.substeps == 2
    assert sc.q0 == (0.0, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.1, 0.0)
    assert sc.reference == SineReference(
        amplitude=(0.1, 0.2, 0.05) * 3, angular_frequency=2.0, offset=0.1, phase=0.5
    )
    assert sc.joint_gains == JointGainsSpec(kp=64.0, kv=16.0)
    assert sc.contact is None and sc.noise is None

    r = sc.run()
    assert r.n_samples == 151
    assert len(r.joint_names) == 9 and len(r.tip_frames) == 3
    amp = np.array([0.1, 0.2, 0.05] * 3)
    np.testing.assert_allclose(r.q_ref, 0.1 + amp * np.sin(2.0 * r.t[:, None] + 0.5), atol=1e-12)
    np.testing.assert_array_equal(r.q[0], sc.q0)
    assert r.metadata["joint_gains"] == {"kp": 64.0, "kv": 16.0}

    # the same scenario written in Python, on the three-finger preset (the file's hand)
    same = Scenario(
        name="round-trip",
        hand="three",
        duration=0.3,
        dt=0.002,
        substeps=2,
        q0=sc.q0,
        reference=SineReference(amplitude=tuple(amp), angular_frequency=2.0, offset=0.1, phase=0.5),
        joint_gains=JointGainsSpec(kp=64.0, kv=16.0),
    )
    r2 = same.run()
    np.testing.assert_array_equal(r2.q, r.q)
    np.testing.assert_array_equal(r2.tau, r.tau)
    np.testing.assert_array_equal(r2.tip_positions, r.tip_positions)


def test_missing_relative_hand_file_is_a_package_error(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(ROUND_TRIP, encoding="utf-8")  # no three_finger.toml next to it
    with pytest.raises(MultifingerError, match=r"three_finger\.toml"):
        load_scenario(path)


# --------------------------------------------------------------------------- bad files
STEP_BASE = """\
# a joint step scenario
name = "bad"
hand = "paper"
duration = 0.5

[reference]
type = "step"
final = 0.2
"""

TIP_BASE = paper_test2_toml("bad", 0.5)

#: id -> (base, old line, new line(s), field, fragments of the message, fragment of the bad line)
BAD = {
    "unknown key": (
        STEP_BASE,
        "final = 0.2",
        "final = 0.2\nfinall = 0.3",
        "reference.finall",
        ["unknown key", "final", "time", "type"],
        "finall",
    ),
    "unknown top-level key": (
        STEP_BASE,
        "duration = 0.5",
        "duration = 0.5\ndurration = 1.0",
        "durration",
        ["unknown key", "duration", "reference"],
        "durration",
    ),
    "unknown reference type": (
        STEP_BASE,
        'type = "step"',
        'type = "spline"',
        "reference.type",
        ["spline", "sine", "step", "point_to_point", "tip"],
        'type = "spline"',
    ),
    "wrong tip name": (
        TIP_BASE,
        'tip = "f1_tip"',
        'tip = "f3_tip"',
        "reference.targets[0].tip",
        ["f3_tip", "f1_tip", "f2_tip"],
        'tip = "f3_tip"',
    ),
    "wrong second tip name": (
        TIP_BASE,
        "position = [0.115, 0.1537, -0.025]",
        'position = [0.115, 0.1537, -0.025]\n[[reference.targets]]\ntip = "thumb"\n'
        "position = [-0.115, 0.1537, -0.025]",
        "reference.targets[1].tip",
        ["thumb", "f1_tip", "f2_tip"],
        'tip = "thumb"',
    ),
    "wrong anchor tip": (
        TIP_BASE,
        "anchors = { f1_tip",
        "anchors = { f9_tip",
        "contact.anchors.f9_tip",
        ["f9_tip", "f1_tip", "f2_tip"],
        "anchors =",
    ),
    "negative duration": (
        STEP_BASE,
        "duration = 0.5",
        "duration = -0.5",
        "duration",
        ["-0.5", "[s]"],
        "duration = -0.5",
    ),
    "string where number": (
        STEP_BASE,
        "final = 0.2",
        'final = "0.2"',
        "reference.final",
        ["number"],
        'final = "0.2"',
    ),
    "string stiffness": (
        TIP_BASE,
        "stiffness = 1.0",
        'stiffness = "stiff"',
        "contact.stiffness",
        ["number", "N/m"],
        'stiffness = "stiff"',
    ),
    "kp without kv": (
        STEP_BASE,
        "final = 0.2",
        "final = 0.2\n\n[joint_gains]\nkp = 100.0",
        "joint_gains.kp",
        ["kv"],
        "kp = 100.0",
    ),
    "kv without kp": (
        STEP_BASE,
        "final = 0.2",
        "final = 0.2\n\n[joint_gains]\nkv = 20.0",
        "joint_gains.kv",
        ["kp"],
        "kv = 20.0",
    ),
    "negative time constant": (
        STEP_BASE,
        "final = 0.2",
        "final = 0.2\n\n[joint_gains]\ntime_constant = -0.1",
        "joint_gains.time_constant",
        ["> 0"],
        "time_constant",
    ),
    "unknown contact model": (
        TIP_BASE,
        'model = "linear_spring"',
        'model = "magnet"',
        "contact.model",
        ["magnet", "linear_spring", "spring_damper"],
        'model = "magnet"',
    ),
    "zero stiffness": (
        TIP_BASE,
        "stiffness = 1.0",
        "stiffness = 0.0",
        "contact.stiffness",
        ["> 0", "N/m"],
        "stiffness = 0.0",
    ),
    "negative spring-damper stiffness": (
        STEP_BASE,
        "final = 0.2",
        'final = 0.2\n\n[contact]\nmodel = "spring_damper"\ncenter = [0.0, 0.165, -0.035]\n'
        "radius = 0.025\nstiffness = -200.0",
        "contact.stiffness",
        ["> 0"],
        "stiffness = -200.0",
    ),
    "negative impedance gain": (
        TIP_BASE,
        "kf2 = 1.0",
        "kf2 = -1.0",
        "impedance.kf2",
        [">= 0"],
        "kf2 = -1.0",
    ),
    "q0 of the wrong length": (
        STEP_BASE,
        "duration = 0.5",
        "duration = 0.5\nq0 = [0.0, 0.1]",
        "q0",
        ["6 joint angles"],
        "q0 =",
    ),
}


def _edit(base: str, old: str, new: str) -> str:
    assert base.count(old) == 1, old
    return base.replace(old, new)


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_scenario_file_names_field_file_and_line(tmp_path, case):
    base, old, new, field, fragments, bad_line = BAD[case]
    text = _edit(base, old, new)
    path = tmp_path / "bad_scenario.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpecError) as info:
        load_scenario(path)
    e = info.value
    assert e.field == field
    assert e.source == str(path)
    assert e.line == line_of(text, bad_line)
    msg = str(e)
    assert msg.startswith(f"{path}:{e.line}: {field} = ")
    for fragment in fragments:
        assert fragment in msg, (fragment, msg)
    assert "\n" not in msg
    # the same error from text, with the source name given
    with pytest.raises(SpecError) as again:
        loads_scenario(text, "given-name.toml")
    assert str(again.value) == msg.replace(str(path), "given-name.toml", 1)


def test_missing_reference_names_the_file(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('name = "x"\nhand = "paper"\nduration = 1.0\n', encoding="utf-8")
    with pytest.raises(SpecError, match="reference") as info:
        load_scenario(path)
    assert info.value.source == str(path)
    assert "required" in str(info.value)


def test_zero_kv_with_other_impedance_gains_is_unstable(tmp_path):
    text = _edit(TIP_BASE, "kv = 1.0", "kv = 0.0")
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UnstableGainsError) as info:
        load_scenario(path).run()
    assert info.value.gain == "kv"
    assert info.value.value == 0.0
    assert "eq. 74" in str(info.value)
    assert "kv" in str(info.value)


def test_all_impedance_gains_zero_is_the_loop_off(tmp_path):
    text = TIP_BASE
    for g in ("kf1 = 1.8089", "kf2 = 1.0", "kp = 1.0", "kv = 1.0"):
        text = _edit(text, g, g.split("=")[0] + "= 0.0")
    sc = loads_scenario(text)
    assert not sc.impedance.enabled
    sc.build()  # no UnstableGainsError


def test_unreachable_tip_target(tmp_path):
    text = _edit(TIP_BASE, "position = [0.115, 0.1537, -0.025]", "position = [0.4, 0.4, -0.025]")
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UnreachableTargetError) as info:
        load_scenario(path).run()
    assert tuple(info.value.target) == pytest.approx((0.4, 0.4, -0.025))
    assert "out of reach" in str(info.value)


def test_unknown_scenario_name_lists_the_builtins():
    with pytest.raises(SpecError) as info:
        scenario("paper-test9")
    for name in named_scenarios():
        assert name in str(info.value)


# --------------------------------------------------------------------------- behaviour
def test_measured_noise_power_is_the_mean_square_of_the_noiseless_force():
    sc = dataclasses.replace(scenario("paper-test3"), duration=1.0)
    noisy = sc.run()
    clean = dataclasses.replace(sc, noise=None).run()
    # only fingertip 1 touches the object; its per-component mean-square force
    assert np.abs(clean.contact_force[:, 1]).max() == 0.0
    power = float(np.mean(clean.contact_force[:, 0, :] ** 2))
    assert power > 0
    meta = noisy.metadata["noise"]
    assert meta["signal_power"] == pytest.approx(power, rel=1e-12)
    assert meta["snr_db"] == sc.noise.snr_db
    # the applied noise has the variance P_s / 10^(SNR/10)
    noise = noisy.measured_force - noisy.contact_force
    sigma = math.sqrt(power / 10 ** (sc.noise.snr_db / 10))
    assert np.std(noise) == pytest.approx(sigma, rel=0.05)
    assert abs(np.mean(noise)) < 0.1 * sigma
    # the noiseless run measures the true force
    np.testing.assert_array_equal(clean.measured_force, clean.contact_force)


def test_given_noise_power_is_used_as_is():
    sc = dataclasses.replace(scenario("paper-test3"), duration=0.2)
    noise = dataclasses.replace(sc.noise, signal_power=4e-4, snr_db=10.0)
    r = dataclasses.replace(sc, noise=noise).run()
    assert r.metadata["noise"]["signal_power"] == 4e-4
    assert np.std(r.measured_force - r.contact_force) == pytest.approx(
        math.sqrt(4e-4 / 10.0), rel=0.05
    )


MISMATCH = """\
name = "mass-mismatch"
hand = "paper"
duration = 2.0

[reference]
type = "step"
final = 0.3

[mismatch]
mass_fraction = 0.1
"""


def test_mass_mismatch_still_converges():
    sc = loads_scenario(MISMATCH)
    assert sc.mismatch.mass_fraction == 0.1
    r = sc.run()
    assert np.isfinite(r.q).all()
    # settled: at rest, and no drift over the last half second
    assert np.abs(r.v[-1]).max() < 1e-4
    half = np.searchsorted(r.t, r.t[-1] - 0.5)
    assert np.abs(r.q[-1] - r.q[half]).max() < 1e-4
    # at the equilibrium of the computed-torque law with a 10 % heavier model,
    # M_hat kp e = G(q) - G_hat(q), so e = M_hat^-1 (G - G_hat) / kp
    plant = sc.plant()
    believed = mismatched_model(plant, 0.1, 0.0)
    q = r.q[-1]
    expected = (
        np.linalg.solve(
            believed.mass_matrix(q), plant.gravity_torques(q) - believed.gravity_torques(q)
        )
        / sc.joint_gains.gains().kp
    )
    np.testing.assert_allclose(r.joint_error[-1], expected, atol=1e-5)
    assert np.abs(expected).max() > 1e-3  # the mismatch matters
    # a perfect model tracks the step exactly
    exact = loads_scenario(MISMATCH.replace("mass_fraction = 0.1", "mass_fraction = 0.0")).run()
    assert np.abs(exact.joint_error[-1]).max() < 1e-4


def test_point_to_point_tip_reference_ends_at_the_target():
    hand = HandModel.from_spec(preset("paper"))
    q = np.array([0.0, 0.0, 0.0, 0.3, 0.4, 0.0])  # DIP at its start angle, as the IK keeps it
    target = [float(x) for x in hand.fingertip_positions(q)[1]]
    text = f"""\
name = "p2p"
hand = "paper"
duration = 1.0

[reference]
type = "tip"
motion = "point_to_point"
duration = 0.5
start_time = 0.1
[[reference.targets]]
tip = "f2_tip"
position = [{target[0]!r}, {target[1]!r}, {target[2]!r}]
"""
    sc = loads_scenario(text)
    assert sc.reference.motion == "point_to_point"
    r = sc.run()
    # the reference ends exactly on the target; the fingertip gets there
    np.testing.assert_allclose(r.tip_ref[-1, 1], target, atol=1e-9)
    np.testing.assert_allclose(r.q_ref[-1], q, atol=1e-9)
    assert np.linalg.norm(r.tip_positions[-1, 1] - target) < 1e-5  # 0.01 mm
    # minimum jerk: at rest before the start, halfway at mid-move
    before = r.t < 0.1
    np.testing.assert_array_equal(r.q_ref[before], np.zeros((before.sum(), 6)))
    mid = int(np.argmin(np.abs(r.t - 0.35)))
    np.testing.assert_allclose(r.q_ref[mid], q / 2, atol=1e-9)
    # the finger without a target holds its start
    np.testing.assert_allclose(
        r.tip_positions[:, 0], np.tile(TIP1_START, (r.n_samples, 1)), atol=1e-9
    )


# ---------------------------------------------------------------- issue 16: Python API
def test_dotted_overrides_set_nested_fields_and_run_their_checks() -> None:
    sc = scenario("tripod-hold", {"object.mass": 0.06, "grasp.kp": 300.0, "duration": 0.1})
    assert sc.object.mass == 0.06 and sc.grasp.kp == 300.0 and sc.duration == 0.1
    base = scenario("tripod-hold", {"duration": 0.1})
    assert sc == set_path(set_path(base, "object.mass", 0.06), "grasp.kp", 300.0)
    pushed = scenario("tripod-hold", {"duration": 0.1, "disturbance[0].force": [0.0, 0.1, 0.0]})
    assert pushed.disturbance[0].force == (0.0, 0.1, 0.0)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        (
            {"object.masss": 0.1},
            r"^overrides: object.masss = 0.1 is invalid: object \(ObjectSpec\)"
            r" has no field 'masss' \(fields: shape, mass",
        ),
        ({"objct.mass": 0.1}, r"^overrides: objct.mass = 0.1 .* has no field 'objct'"),
        ({"object.mass": -1.0}, r"^overrides: object.mass = -1.0 is invalid: must be in \[1 mg"),
        ({"noise.snr_db": 30.0}, r"^overrides: noise.snr_db = 30.0 .*\(no \[noise\] section\)"),
        ({"q0": "zeros"}, r"^overrides: q0 = 'zeros' is invalid: must be a list of joint angles"),
        ({"q0": [0.0, "a"]}, r"^overrides: q0\[1\] = 'a' is invalid: must be a number \[rad\]"),
        ({"substeps": 0}, r"^overrides: substeps = 0 is invalid: must be an integer in \[1, 10"),
        ({"substeps": 1.5}, r"^overrides: substeps = 1.5 is invalid: must be an integer in \[1, 1"),
        ({"grasp.allocation": "lp"}, r"^overrides: grasp.allocation = 'lp' is invalid: must be o"),
    ],
)
def test_bad_overrides_name_the_field(overrides, match) -> None:
    with pytest.raises(SpecError, match=match):
        scenario("tripod-hold", {"duration": 0.1, **overrides})


def test_q0_that_is_not_a_list_names_the_field_in_python_too() -> None:
    sc = scenario("paper-test2", {"duration": 0.1})
    with pytest.raises(SpecError, match=r"^q0 = 'zeros' is invalid: must be a list of joint"):
        dataclasses.replace(sc, q0="zeros")


def test_a_whole_section_override_is_built_like_the_file_section() -> None:
    ground = {"point": [0.0, -0.2, 0.0], "normal": [0.0, 1.0, 0.0]}
    sc = scenario("tripod-hold", {"duration": 0.1, "ground": ground})
    assert sc.ground.stiffness == 5000.0 and sc.ground.friction == 0.5  # the file's defaults
    with pytest.raises(SpecError, match=r"^overrides: ground.normall = .* unknown|normall"):
        scenario("tripod-hold", {"duration": 0.1, "ground": {**ground, "normall": [0, 1, 0]}})


# ---------------------------------------------------------------- issue 16: defaults that work
def resting(shape: str, mass: float, drop: float = 0.0, duration: float = 0.3, extra: str = ""):
    """A free box or sphere (4 cm) ``drop`` [m] above the default ground, no grasp."""
    dims = "size = [0.04, 0.04, 0.04]" if shape == "box" else "radius = 0.02"
    return loads_scenario(f"""
name = "rest"
hand = "paper"
duration = {duration}
{extra}
[reference]
type = "step"
final = 0.0
[object]
shape = "{shape}"
{dims}
mass = {mass}
position = [0.0, {0.02 + drop}, -0.3]  # far from the fingers
[contact]
model = "coulomb"
[ground]
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
""")


@pytest.mark.parametrize("shape", ["box", "sphere"])
@pytest.mark.parametrize("mass", [0.02, 0.1])
def test_default_stiffness_runs_light_objects_at_the_default_dt(shape: str, mass: float) -> None:
    from multifinger.exceptions import ContactStiffnessError

    sc = resting(shape, mass, drop=0.002)
    assert sc.substeps is None and sc.dt == 1e-3 and sc.ground.stiffness == 5000.0
    too_stiff = r"(contact|ground)\.stiffness = (1000|5000) N/m is too stiff for the time step"
    with pytest.raises(ContactStiffnessError, match=too_stiff):
        dataclasses.replace(sc, substeps=1).run()  # one plant step per period is unstable
    result = sc.run()
    s = sc.summary(result)
    assert s["substeps_auto"] is True and 2 <= s["substeps"] <= 64
    o, g = result.objects, 9.81
    # no energy gain: kinetic + gravitational energy never above its start (the ground's
    # springs store the rest; they give back at most what the fall put in)
    inertia = np.linalg.eigvalsh(sc.object.body().inertia_body).max()
    energy = (
        0.5 * mass * (o.velocity**2).sum(axis=1)
        + 0.5 * inertia * (o.angular_velocity**2).sum(axis=1)
        + mass * g * (o.position[:, 1] - o.position[0, 1])
    )
    assert energy.max() <= 1e-9 * mass * g * 0.002
    assert o.position[:, 1].max() <= o.position[0, 1]  # it never bounces above its release
    # at rest, sunk by its weight over the touching ground points (4 corners, or 1) [m]
    points = 4 if shape == "box" else 1
    assert o.position[-1, 1] == pytest.approx(0.02 - mass * g / (points * 5000.0), abs=1e-9)
    assert np.abs(o.velocity[-1]).max() < 1e-6
    assert s["object"]["dropped"] is None and s["object"]["verdict"] == "not grasped"


def test_explicit_substeps_are_kept_and_reported() -> None:
    sc = resting("sphere", 0.1, duration=0.05, extra="substeps = 3")
    s = sc.summary(sc.run())
    assert s["substeps"] == 3 and s["substeps_auto"] is False
    free = scenario("paper-test2", {"duration": 0.05})  # no free object: one plant step
    assert free.summary(free.run())["substeps"] == 1


def test_too_stiff_for_the_automatic_substeps_names_the_stiffness() -> None:
    # 1 g box (apparent mass m / 5.5 at its corners) on 1e6 N/m: omega dt / 0.3 = 247.2
    stiff = set_path(resting("box", 0.001), "ground.stiffness", 1e6)
    with pytest.raises(
        MultifingerError, match=r"ground.stiffness = 1e\+06 N/m is too stiff.*substeps >= 248"
    ):
        stiff.run()


# ---------------------------------------------------------------- issue 16: verdicts
def test_an_object_on_a_slope_without_a_grasp_has_no_drop_verdict() -> None:
    # a box resting on a 20 degree slope (friction 0.5 > tan 20 deg): nothing holds it
    # but nothing lets it fall either; it used to be reported "object DROPPED"
    angle = math.radians(20.0)
    sc = resting("box", 0.1, duration=0.3)
    tilted = (0.0, math.cos(angle), math.sin(angle))
    rot = (math.sin(angle / 2), 0.0, 0.0, math.cos(angle / 2))  # about x, face on the slope
    sc = set_path(set_path(sc, "ground.normal", tilted), "object.quaternion", rot)
    sc = set_path(sc, "object.position", tuple(0.0201 * np.array(tilted) + [0, 0, -0.3]))
    sc = set_path(sc, "ground.point", (0.0, 0.0, -0.3))
    s = sc.summary(sc.run())["object"]
    assert s["dropped"] is None and s["drop_time_s"] is None and s["verdict"] == "not grasped"
    assert s["displacement_mm"] < 1.0  # it stays on the slope


def test_an_absurd_push_reports_thrown_not_dropped() -> None:
    from multifinger.objects.disturbance import Disturbance

    push = Disturbance(0.1, 0.05, (20.0, 0.0, 0.0))  # 20 N on 50 g for 50 ms: 20 m/s sideways
    sc = scenario("tripod-hold", {"duration": 0.6, "disturbance": (push,)})
    s = sc.summary(sc.run())["object"]
    assert s["dropped"] is True and s["verdict"] == "thrown"
    assert s["max_position_error_mm"] > 1000.0
    slippery = scenario("tripod-hold", {"duration": 0.6, "contact.friction": 0.05})
    s = slippery.summary(slippery.run())["object"]  # it slides out and falls: dropped
    assert s["dropped"] is True and s["verdict"] == "dropped"


def test_pushes_outside_the_run_are_warned_naming_the_field(caplog) -> None:
    import logging

    with caplog.at_level(logging.WARNING, logger="multifinger.scenarios"):
        scenario("tripod-hold", {"duration": 0.87})
        scenario("tripod-hold", {"duration": 1.13})
    messages = " ".join(r.getMessage() for r in caplog.records)
    assert "disturbance[0].start = 1 s is at or after the run's end (duration = 0.87 s)" in messages
    assert (
        "disturbance[0] (1 s to 1.2 s) is cut off at the run's end (duration = 1.13 s)" in messages
    )


def test_a_nested_array_of_tables_override_is_built_like_the_file() -> None:
    """grasp.waypoints given as a list of tables becomes waypoints (was a raw AttributeError)."""
    sc = scenario(
        "tripod-hold",
        {"grasp.waypoints": [{"time": 2.5, "position": [0.0, 0.18, -0.035], "duration": 0.5}]},
    )
    (w,) = sc.grasp.waypoints
    assert (w.time, w.position, w.duration) == (2.5, (0.0, 0.18, -0.035), 0.5)
    with pytest.raises(SpecError, match=r"waypoints\[0\]\.time"):
        scenario("tripod-hold", {"grasp.waypoints": [{"time": "soon", "position": [0, 0, 0]}]})


def test_a_table_where_a_value_belongs_names_the_override() -> None:
    with pytest.raises(SpecError, match=r"overrides: object\.position = .*a table is not a value"):
        scenario("tripod-hold", {"object.position": {"x": 1.0}})
