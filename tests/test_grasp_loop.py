"""Free objects in the closed loop: coupling physics, hold/drop verdicts, scenario inputs."""

from __future__ import annotations

import dataclasses
import pickle
import re

import numpy as np
import pytest

from multifinger.exceptions import ContactStiffnessError, SpecError
from multifinger.objects.body_state import quaternion_to_rotation
from multifinger.scenarios import loads_scenario, scenario


def _short(name: str, duration: float = 1.5, **changes):
    return dataclasses.replace(scenario(name), duration=duration, **changes)


def _soft(name: str = "tripod-hold", **changes):
    """One plant step per control period: a contact soft enough for it.

    Fingertip contacts only (``links = false``): the balances below are of the
    fingertip forces the result logs. At 150 N/m the 0.5 N squeeze sinks a tip
    3.3 mm, deeper than the synthesized grasp's links clear the sphere (3.5 mm);
    the links' own forces and moments are checked in tests/test_link_contacts.py.
    """
    sc = _short(name, duration=0.4, substeps=1)
    contact = dataclasses.replace(sc.contact, stiffness=150.0, damping=0.2, links=False)
    return dataclasses.replace(sc, contact=contact, **changes)


def test_object_momentum_changes_by_the_fingertip_forces_and_gravity() -> None:
    """Newton's third law through the logs: m dv = (sum F + m g) dt, step by step."""
    sc = _soft()
    result = sc.run()
    o, dt, m = result.objects, sc.dt, sc.object.mass
    g = sc.build()[0].plant.gravity_vector
    total = result.contact_force.sum(axis=1) + m * g  # the fingertips' forces on the object
    dv = np.diff(o.velocity, axis=0)
    assert np.abs(total[:-1]).max() > 0.1  # the fingers really push
    assert np.allclose(m * dv, total[:-1] * dt, rtol=0, atol=1e-12)


def test_object_angular_momentum_changes_by_the_contact_torques() -> None:
    """L = R I R^T w changes by sum (c - p) x F dt (the integrator's world momentum)."""
    sc = _soft()
    result = sc.run()
    o = result.objects
    inertia = sc.object.body().inertia_body
    rot = np.array([quaternion_to_rotation(q) for q in o.quaternion])
    momentum = np.einsum("kij,jl,kml,km->ki", rot, inertia, rot, o.angular_velocity)
    lever = o.contact_points - o.position[:, None]
    torque = np.cross(lever, result.contact_force).sum(axis=1)
    assert np.abs(torque).max() > 0.0
    assert np.allclose(np.diff(momentum, axis=0), torque[:-1] * sc.dt, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["tripod-hold", "pinch-hold", "five-finger-hold"])
def test_builtin_grasps_hold_against_gravity_and_a_push(name: str) -> None:
    sc = _short(name)
    result = sc.run()
    summary = sc.summary(result)
    assert not summary["object"]["dropped"]
    assert summary["object"]["max_position_error_mm"] < 1.0
    assert summary["allocation"]["failures"] == 0
    assert result.objects.contact_depth[-1].min() > 0.0  # every fingertip still touches


def test_the_object_falls_when_the_fingers_let_go() -> None:
    """Gravity does real work: the fingers open at t = 0.2 s and the sphere drops."""
    sc = _short("tripod-hold", grasp=None, disturbance=())
    opened = tuple(0.8 * x for x in sc.q0)
    sc = dataclasses.replace(
        sc, reference=dataclasses.replace(sc.reference, final=opened, time=0.2)
    )
    result = sc.run()
    summary = sc.summary(result)
    # without a [grasp] nothing claims to hold it: no drop verdict, only how far it moved
    assert summary["object"]["dropped"] is None
    assert summary["object"]["verdict"] == "not grasped"
    assert summary["object"]["displacement_mm"] > 30.0
    # it falls freely once released: y(t) - y(t1) = -g (t - t1)^2 / 2 + v1 (t - t1)
    o, t = result.objects, result.t
    free = np.flatnonzero((o.contact_depth <= 0).all(axis=1) & (t > 0.3))
    k1, k2 = free[0], free[-1]
    dt = t[k2] - t[k1]
    expected = o.velocity[k1, 1] * dt - 0.5 * 9.81 * dt**2
    assert o.position[k2, 1] - o.position[k1, 1] == pytest.approx(expected, rel=1e-2)


def test_too_little_friction_for_the_squeeze_drops_the_object() -> None:
    """The controller believes mu = 0.6; the plant's is 0.05: the sphere slides out."""
    sc = _short("tripod-hold")
    sc = dataclasses.replace(sc, contact=dataclasses.replace(sc.contact, friction=0.05))
    result = sc.run()
    summary = sc.summary(result)
    assert summary["object"]["dropped"]
    assert summary["contacts"]["min_friction_margin"] < 1e-9  # forces on the cone: sliding
    assert result.objects.contact_sliding.any()


@pytest.mark.slow
def test_lift_follows_the_waypoint() -> None:
    sc = scenario("tripod-hold")
    result = sc.run()
    o = result.objects
    rise = o.position[-1, 1] - o.position[0, 1]
    assert rise == pytest.approx(0.02, abs=5e-4)
    # the logged joint reference is the one the grasp tracked: small joint errors
    assert np.abs(result.joint_error).max() < 0.05


def test_pinv_baseline_also_holds_and_reports_its_cone_margin() -> None:
    sc = _short("tripod-hold")
    sc = dataclasses.replace(sc, grasp=dataclasses.replace(sc.grasp, allocation="pinv"))
    result = sc.run()
    summary = sc.summary(result)
    assert summary["allocation"]["method"] == "pinv"
    assert not summary["object"]["dropped"]


def test_failed_allocations_are_counted_and_the_last_forces_kept() -> None:
    """Believing mu = 0.01 with at most 2 N per finger, no forces carry the weight."""
    sc = _short("tripod-hold", duration=0.2)
    grasp = dataclasses.replace(sc.grasp, friction=0.01, max_normal_force=2.0)
    sc = dataclasses.replace(sc, grasp=grasp)
    summary = sc.summary(sc.run())
    alloc = summary["allocation"]
    assert alloc["failures"] == alloc["solves"] > 1
    # the first failure is diagnosed (which constraint binds), the later ones only counted
    assert alloc["first_error"].startswith("no feasible contact forces (friction")
    assert "needs friction >=" in alloc["first_error"]
    assert alloc["last_error"].startswith("no feasible contact forces (undiagnosed): backend")


def test_chunked_and_pickled_runs_with_an_object_equal_the_whole_run() -> None:
    sc = _short("tripod-hold", duration=0.3)
    sim, q0 = sc.build()
    whole = sim.run(0.3, q0)
    sim.reset(q0)
    first = sim.record(100)
    clone = pickle.loads(pickle.dumps(sim))
    second, cloned = sim.record(len(whole.t) - 100), clone.record(len(whole.t) - 100)
    joined = np.concatenate([first.objects.position, second.objects.position])
    assert np.array_equal(joined, whole.objects.position)
    # the state saved as a quaternion restores the rotation to rounding
    assert np.allclose(cloned.objects.position, second.objects.position, rtol=0, atol=1e-12)
    assert sim.state.objects.shape == (1, 13) and sim.state.contact_memory.shape == (3, 3)


def test_too_stiff_a_contact_names_the_substeps_it_needs() -> None:
    """With the object explicit (coupled=False) its apparent mass (m / 3.5 for a solid sphere
    touched at its surface) bounds the stiffness: 0.05 / 3.5 kg (0.3 / 1 ms)^2 = 1286 N/m.
    Coupled (the default) nothing bounds it: the scenario runs at one substep."""
    sc = _short("tripod-hold")
    sc = dataclasses.replace(sc, contact=dataclasses.replace(sc.contact, stiffness=5000.0))
    sim, _ = sc.build()
    assert sim.substeps == 1 and sim.world.coupled
    sim.world.coupled = False
    with pytest.raises(
        ContactStiffnessError, match=r"contact.stiffness = 5000 N/m .* 1286 N/m.* substeps >= 2"
    ):
        sim.world.check_stiffness(sc.dt, 1)
    sim.world.check_stiffness(sc.dt, 2)  # the 2 the error asks for
    assert np.isfinite(sc.run().contact_force).all()


def test_the_implicit_hand_step_carries_contacts_too_stiff_for_an_explicit_one() -> None:
    """k = 10 kN/m on 3.6 g fingertips: omega dt = 1.7 at 1 ms, where an explicit step
    diverges. Held at rest, the fingertips' forces balance the weight."""
    sc = _short("tripod-hold", duration=1.0, disturbance=())
    sc = dataclasses.replace(
        sc,
        contact=dataclasses.replace(sc.contact, stiffness=1e4, damping=5.0),
        object=dataclasses.replace(sc.object, mass=0.5),
        grasp=dataclasses.replace(sc.grasp, waypoints=()),
    )
    result = sc.run()
    summary = sc.summary(result)
    assert not summary["object"]["dropped"]
    weight = 0.5 * sc.build()[0].plant.gravity_vector
    assert np.allclose(result.contact_force[-1].sum(axis=0), -weight, atol=1e-3)


BASE = """
name = "bad"
hand = "three"
duration = 0.1
substeps = 4
q0 = [0.981470, 1.050565, 1.031018, 0.981470, 1.050565, 1.031018, 0.981470, 1.050565, 1.031018]
[reference]
type = "step"
final = 0.0
[object]
shape = "sphere"
radius = 0.025
mass = 0.05
position = [0.0, 0.17, -0.035]
[contact]
model = "coulomb"
[grasp]
"""


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("mass = 0.05", "mass = -1.0", r"object.mass = -1.0"),
        ("mass = 0.05", "mass = 0.0", r"object.mass = 0.0"),
        (
            'shape = "sphere"',
            'shape = "torus"',
            r"object.shape = 'torus'.*box, capsule, cylinder, mesh, sphere",
        ),
        ("radius = 0.025", "size = [0.05, 0.05, 0.05]", r"object.(radius|size)"),
        ("position = [0.0, 0.17, -0.035]", "position = [0.0, 0.05, -0.025]", r"inside the palm"),
        ("position = [0.0, 0.17, -0.035]", "position = [0.0, 0.17, -0.02]", r"inside the sphere"),
        ('model = "coulomb"', 'model = "coulomb"\nfriction = -0.1', r"contact.friction = -0.1"),
        ("[grasp]", "[grasp]\nfacets = 2", r"grasp.facets = 2"),
        ("[grasp]", '[grasp]\nsolver = "nope"', r"grasp.solver"),
        ("[grasp]", '[grasp]\nallocation = "magic"', r"grasp.allocation = 'magic'"),
        ("[grasp]", "[grasp]\nmin_normal_force = 2.0\nmax_normal_force = 1.0", r"max_normal_force"),
        (
            'model = "coulomb"',
            'model = "spring_damper"\ncenter = [0, 0.17, -0.035]\nradius = 0.025',
            r"contact.model = 'spring_damper'.*coulomb",
        ),
        ("[grasp]", "[ground]\npoint = [0, 0.1, 0]\nnormal = [0, 0, 0]\n[grasp]", r"ground.normal"),
        (
            "[grasp]",
            "[ground]\npoint = [0, 0.2, 0]\nnormal = [0, 1, 0]\n[grasp]",
            r"below the ground",
        ),
        (
            "mass = 0.05",
            "mass = 0.05\ninertia = [[1e-5, 0, 0], [0, 1e-5, 0], [0, 0, 3e-5]]",
            r"object.inertia",
        ),
    ],
)
def test_bad_grasp_scenarios_name_the_field(old: str, new: str, match: str) -> None:
    assert old in BASE
    with pytest.raises(SpecError, match=match):
        loads_scenario(BASE.replace(old, new, 1))


def test_a_grasp_needs_an_object() -> None:
    text = BASE.split("[object]")[0] + "[grasp]\n"
    with pytest.raises(SpecError, match=r"grasp .* needs an \[object\]"):
        loads_scenario(text)


def test_simulate_writes_the_object_series_summary_and_figures(tmp_path) -> None:
    from multifinger.cli import main

    assert main(["simulate", "tripod-hold", "--duration", "0.3", "--out", str(tmp_path)]) == 0
    import json

    summary = json.loads((tmp_path / "summary.json").read_text())
    for section, key in [
        ("object", "dropped"),
        ("object", "max_position_error_mm"),
        ("object", "max_orientation_error_deg"),
        ("contacts", "max_slip_mm"),
        ("contacts", "min_friction_margin"),
        ("allocation", "solver"),
        ("allocation", "failures"),
        ("allocation", "solve_us_p50"),
        ("allocation", "solve_us_p99"),
    ]:
        assert key in summary[section], (section, key)
    assert summary["allocation"]["solver"] == "daqp" and summary["object"]["dropped"] is False
    with np.load(tmp_path / "tripod-hold.npz") as data:
        k = len(data["t"])
        assert data["object_position"].shape == (k, 3)
        assert data["object_quaternion"].shape == (k, 4)
        assert data["object_velocity"].shape == (k, 3)
        assert data["object_angular_velocity"].shape == (k, 3)
        assert data["contact_force"].shape == (k, 3, 3)
        assert np.allclose(np.linalg.norm(data["object_quaternion"], axis=1), 1.0)
    for png in ("object_error.png", "contact_forces.png"):
        assert (tmp_path / png).stat().st_size > 10_000


def test_result_with_an_object_round_trips_through_npz(tmp_path) -> None:
    from multifinger.simulation import SimulationResult

    result = _short("pinch-hold", duration=0.1).run()
    back = SimulationResult.load_npz(result.save_npz(tmp_path / "r.npz"))
    assert back.objects == result.objects and back == result


def test_cli_refuses_an_object_inside_the_palm_in_one_line(tmp_path) -> None:
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text(BASE.replace("position = [0.0, 0.17, -0.035]", "position = [0.0, 0.05, -0.035]"))
    done = subprocess.run(
        [sys.executable, "-m", "multifinger", "simulate", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "object.position" in lines[0] and "inside the palm" in lines[0]
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_an_object_rests_on_the_ground_at_mg_over_k_beside_an_open_hand() -> None:
    """The ground inside the hand simulator: a sphere settles mg/k into it, untouched."""
    text = BASE.replace("[grasp]\n", "") + (
        "[ground]\npoint = [0.0, 0.12, 0.0]\nnormal = [0.0, 1.0, 0.0]\n"
        "stiffness = 2000.0\ndamping = 5.0\nfriction = 0.5\n"
    )
    text = text.replace("position = [0.0, 0.17, -0.035]", "position = [0.0, 0.145, -0.035]")
    q_open = "q0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]"
    text = "\n".join(q_open if line.startswith("q0 =") else line for line in text.splitlines())
    sc = dataclasses.replace(loads_scenario(text), duration=1.0)
    result = sc.run()
    o = result.objects
    assert (o.contact_depth <= 0).all()  # no fingertip touches it
    sink = 0.145 - o.position[-1, 1]
    assert sink == pytest.approx(0.05 * 9.81 / 2000.0, rel=1e-3)
    assert result.metadata["contact"]["friction"] == 0.8


def _spans(ax):
    """(start, end, label) of the axvspan rectangles of an axis."""
    from matplotlib.patches import Rectangle

    out = []
    for p in ax.patches:
        if isinstance(p, Rectangle):
            x0 = p.get_x()
            out.append((round(x0, 9), round(x0 + p.get_width(), 9), p.get_label()))
    return sorted(out)


def test_grasp_figures_shade_the_push_and_the_lift() -> None:
    import matplotlib.pyplot as plt

    from multifinger.reports import (
        EventWindow,
        contact_force_plot,
        object_error_plot,
        scenario_windows,
    )
    from multifinger.reports.grasp_figures import allocation_comparison_plot

    sc = _short("tripod-hold", duration=0.3)
    # tripod-hold.toml: a push over 1-1.2 s, a 2 cm lift up (against gravity) reached at 3 s in 1 s
    windows = scenario_windows(sc)
    assert windows == (EventWindow("push", 1.0, 1.2), EventWindow("lift", 2.0, 3.0))
    result = sc.run()
    friction = sc.contact.friction
    figs = [
        object_error_plot(result, sc.object_target(), windows),
        contact_force_plot(result, friction, windows),
        allocation_comparison_plot({"qp": result}, sc.object_target(), friction, windows),
    ]
    try:
        for fig in figs:
            for ax in fig.axes:
                spans = _spans(ax)
                assert [(a, b) for a, b, _ in spans] == [(1.0, 1.2), (2.0, 3.0)], spans
            labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
            assert labels[:2] == ["push", "lift"]
        assert _spans(object_error_plot(result, sc.object_target()).axes[0]) == []
    finally:
        plt.close("all")


def test_windows_of_random_pushes_and_of_a_move_down() -> None:
    from multifinger.objects.disturbance import RandomPushes
    from multifinger.reports import EventWindow, scenario_windows

    sc = _short("tripod-hold")
    pushes = RandomPushes(count=3, duration=0.1, start=0.5, end=2.0, seed=4)
    down = dataclasses.replace(sc.grasp.waypoints[0], position=(0.0, 0.15, -0.035))
    sc = dataclasses.replace(
        sc,
        disturbance=(),
        random_pushes=pushes,
        grasp=dataclasses.replace(sc.grasp, waypoints=(down,)),
    )
    g = sc.plant().gravity_vector
    assert g[1] < 0  # up is +y here: the waypoint at y = 0.15 m is below the start (0.17 m)
    drawn = sorted(d.start for d in pushes.draw(g))
    windows = scenario_windows(sc)
    assert [w for w in windows if w.kind == "push"] == [
        EventWindow("push", t, t + 0.1) for t in drawn
    ]
    assert [w for w in windows if w.kind != "push"] == [EventWindow("move", 2.0, 3.0)]


def test_a_fading_support_lets_the_object_fall_as_the_closed_form() -> None:
    """A support of m g that fades to zero over T: y(t) = -g t^3 / (6 T), then free fall.

    The object starts at rest, away from the fingers; the support's force
    (m g against gravity, ``fade``) leaves the net force m g t / T downwards,
    so v(t) = -g t^2 / (2 T) and y(t) - y(0) = -g t^3 / (6 T) for t <= T;
    after T it falls freely from v(T) = -g T / 2.
    """
    from multifinger.objects.disturbance import Disturbance

    base = scenario("tripod-hold")
    m, g, T = base.object.mass, 9.81, 0.2
    support = Disturbance(0.0, T, (0.0, m * g, 0.0), fade=True)
    far = dataclasses.replace(base.object, position=(0.3, *base.object.position[1:]))
    sc = _short("tripod-hold", 0.3, grasp=None, disturbance=(support,), object=far)
    result = sc.run()
    o, t = result.objects, result.t
    assert (o.contact_depth <= 0).all()  # nothing touches it
    y = o.position[:, 1] - o.position[0, 1]
    ramp = (t > 0.02) & (t <= T)
    assert y[ramp] == pytest.approx(-g * t[ramp] ** 3 / (6 * T), rel=2e-2)
    after = t > T + 0.01
    k = int(np.argmin(np.abs(t - T)))
    expected = y[k] - g * T / 2 * (t[after] - t[k]) - 0.5 * g * (t[after] - t[k]) ** 2
    assert y[after] == pytest.approx(expected, rel=2e-2)
    # a constant window of the same force holds it still instead
    held = _short("tripod-hold", 0.1, grasp=None, object=far,
                  disturbance=(Disturbance(0.0, 1.0, (0.0, m * g, 0.0)),))  # fmt: skip
    assert np.abs(held.run().objects.position[:, 1] - o.position[0, 1]).max() < 1e-9


def test_fade_is_checked_and_scales_the_wrench_linearly() -> None:
    from multifinger.objects.disturbance import Disturbance, disturbance_wrench

    d = Disturbance(0.5, 0.2, (0.0, 2.0, 0.0), (0.1, 0.0, 0.0), known=True, fade=True)
    t = np.array([0.4, 0.5, 0.55, 0.6, 0.69, 0.7, 0.8])
    force, torque = disturbance_wrench([d], t)
    share = np.array([0.0, 1.0, 0.75, 0.5, 0.05, 0.0, 0.0])
    assert force[:, 1] == pytest.approx(2.0 * share, abs=1e-12)
    assert torque[:, 0] == pytest.approx(0.1 * share, abs=1e-12)
    assert disturbance_wrench([d], t, known_only=True)[0] == pytest.approx(force)
    with pytest.raises(SpecError, match="fade"):
        Disturbance(0.0, 1.0, fade="yes")  # type: ignore[arg-type]
    # in a scenario file
    sc = scenario("tripod-hold", {"disturbance": ({"start": 0.0, "duration": 0.3, "fade": True},)})
    assert sc.disturbance[0].fade is True


def test_a_parked_finger_holds_its_joints_while_the_others_follow_the_object() -> None:
    """``[grasp] parked``: its joint reference stays the hand plan's; the others' move.

    The tripod lifts its sphere 5 mm with f3 parked: f3's logged joint
    reference is q0's to the last bit at every step, f1's and f2's fingertip
    references rise by the lift (the target's minimum-jerk move).
    """
    base = scenario("tripod-hold")
    lift = dataclasses.replace(
        base.grasp.waypoints[0], time=0.3, position=(0.0, 0.175, -0.035), duration=0.2
    )
    grasp = dataclasses.replace(base.grasp, waypoints=(lift,), parked=("f3_tip",))
    sc = _short("tripod-hold", 0.35, grasp=grasp, disturbance=())
    result = sc.run()
    f3 = sc.plant().finger_slices[2]
    assert (result.q_ref[:, f3] == np.asarray(sc.q0)[f3]).all()
    assert (result.v_ref[:, f3] == 0.0).all()
    rise = result.tip_ref[-1, :, 1] - result.tip_ref[0, :, 1]
    assert rise[:2] == pytest.approx([0.005, 0.005], abs=1e-6)  # f1, f2 follow the lift
    assert rise[2] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("parked", "message"),
    [
        (("f9_tip",), "grasp.parked = 'f9_tip' is invalid: must be a fingertip frame of the hand"),
        (("f1_tip", "f2_tip", "f3_tip"), "must leave a finger to grasp with"),
        (("f1_tip", "f1_tip"), "must be distinct fingertip frame names"),
    ],
)
def test_bad_parked_fingers_are_refused_naming_the_field(parked, message) -> None:
    base = scenario("tripod-hold")
    with pytest.raises(SpecError, match=re.escape(message)):
        dataclasses.replace(base, grasp=dataclasses.replace(base.grasp, parked=parked)).build()
