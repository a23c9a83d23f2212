"""Contact switching with force hand-over (control/contact_phases.py).

Independent truths:

* on a fixed grasp and wrench the released finger's normal force follows the
  ramp's closed form ``(1 - s) F0`` (its upper bound binds: its share of the
  load is F0 at every step), while the others produce the wrench exactly;
  after the ramp it carries exactly zero; a join rises as ``s U`` the same way;
* Newton on the held object: during a five-finger hand-over (the thumb and
  three fingers keep it while finger 1 leaves and comes back) the fingertips'
  forces along gravity support the weight at every sample (1.2 s simulated,
  about 0.4 s once the compiled kernels are loaded);
* a release that would leave the grasp infeasible (a two-finger pinch letting
  one finger go) is refused every step, counted and logged, and the object
  stays held; a ramp made infeasible by a changed wrench is aborted;
* a run cut in chunks equals the whole run bit for bit (the schedule's
  progress is part of the controller's state);
* bad phases: one line naming the field, exit 2 from the CLI.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from multifinger.cli import main
from multifinger.control.contact_phases import ContactPhase, ContactSchedule
from multifinger.exceptions import SpecError
from multifinger.grasp import QPAllocator
from multifinger.scenarios import scenario

F_MIN, F_MAX = 0.3, 5.0  # [N]


def square_grasp(mass: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Four contacts on a 3 cm sphere's equator holding ``mass`` [kg] against gravity (-z)."""
    angles = np.arange(4) * np.pi / 2 + 0.3
    u = np.stack([np.cos(angles), np.sin(angles), np.zeros(4)], axis=1)
    return 0.03 * u, -u, np.array([0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0])


def drive(schedule, alloc, steps, wrench_at=None, dt=1e-3, mass=0.1):
    """Run the schedule on the fixed grasp; the normal forces of every step (K, N)."""
    p, n, w = square_grasp(mass)
    forces = alloc.solve(p, n, w)
    out = []
    touching = np.ones(4, dtype=bool)
    for k in range(steps):
        t = k * dt
        wk = w if wrench_at is None else wrench_at(t)
        active = schedule.mask(touching)
        forces = schedule.solve(t, alloc, p, n, wk, np.zeros(3), touching, active, forces, True)
        assert np.abs(forces[~active]).max(initial=0.0) == 0.0
        residual = alloc.check(p, n, forces, wk, active=active)
        assert residual.ok, (t, residual.violations)
        out.append(np.einsum("ij,ij->i", forces, n))
    return np.array(out)


def test_a_release_follows_the_ramp_and_a_join_rises_the_same_way() -> None:
    alloc = QPAllocator(4, friction=0.8, min_normal_force=F_MIN, max_normal_force=F_MAX)
    phases = [ContactPhase(0.01, release=(1,), ramp=0.05), ContactPhase(0.1, join=(1,), ramp=0.05)]
    sched = ContactSchedule(phases, 4, min_normal_force=F_MIN, max_normal_force=F_MAX)
    fn = drive(sched, alloc, 200, mass=0.3)
    f0 = fn[9, 1]  # the share of finger 1 before the release
    assert f0 > F_MIN + 0.1  # it carries load (not only the squeeze)
    for k in range(10, 61):  # s = (t - 0.01) / 0.05
        s = min((k * 1e-3 - 0.01) / 0.05, 1.0)
        assert fn[k, 1] == pytest.approx((1 - s) * f0, abs=1e-6), k
    assert np.all(fn[61:100, 1] == 0.0)  # out of the active set: exactly nothing
    assert fn[61:100][:, [0, 2, 3]].min() >= F_MIN - 1e-9  # the others hold it
    for k in range(100, 150):  # the join: s U until it reaches its share, U = 5 N
        s = (k * 1e-3 - 0.1) / 0.05
        assert fn[k, 1] == pytest.approx(min(s * F_MAX, f0), abs=1e-6), k
    assert np.abs(fn[-1] - fn[9]).max() < 1e-6  # back to the first allocation
    assert sched.stats.completed == 2 and sched.stats.refused == sched.stats.aborted == 0
    assert [e[2] for e in sched.stats.events] == ["start", "done", "start", "done"]
    assert alloc.uniform_bounds  # the ordinary bounds after the phases


def test_a_release_that_leaves_too_little_is_refused_and_a_spoilt_ramp_aborted(caplog) -> None:
    alloc = QPAllocator(4, friction=0.8, min_normal_force=F_MIN, max_normal_force=1.0)
    # three fingers at 1 N each can hold 0.1 kg only with the friction all of them give
    sched = ContactSchedule(
        [ContactPhase(0.0, release=(0, 1), ramp=0.02)], 4, min_normal_force=F_MIN,
        max_normal_force=1.0,
    )  # fmt: skip
    with caplog.at_level(logging.WARNING):
        fn = drive(sched, alloc, 30)
    assert sched.stats.refused == 30 and sched.stats.completed == 0
    first = sched.stats.first_refusal
    assert "contact phase 0 refused at 0 s: its end state is infeasible" in first
    assert sum("refused" in r.message for r in caplog.records) == 1  # logged once
    assert fn.min() > F_MIN - 1e-9  # everybody still holds
    # the wrench grows during a release ramp: the step it cannot be done, the ramp aborts
    alloc = QPAllocator(4, friction=0.8, min_normal_force=F_MIN, max_normal_force=1.0)
    sched = ContactSchedule(
        [ContactPhase(0.0, release=(1,), ramp=0.05)], 4, min_normal_force=F_MIN,
        max_normal_force=1.0,
    )  # fmt: skip
    w = square_grasp()[2]
    fn = drive(sched, alloc, 40, wrench_at=lambda t: w * (1.0 if t < 0.02 else 2.5))
    assert sched.stats.aborted == 1 and sched.stats.completed == 0
    assert fn[21, 1] > 0.5  # finger 1 took its load back


def test_bad_phases_name_the_field() -> None:
    with pytest.raises(SpecError, match=r"ramp.*must be > 0"):
        ContactPhase(1.0, release=(1,), ramp=0.0)
    with pytest.raises(SpecError, match=r"release\[1\].*listed twice"):
        ContactPhase(1.0, release=(1, 1))
    with pytest.raises(SpecError, match=r"release\[0\].*finger index"):
        ContactPhase(1.0, release=(True,))
    with pytest.raises(SpecError, match=r"join.*finger 2 is also released"):
        ContactPhase(1.0, release=(2,), join=(2,))
    with pytest.raises(SpecError, match=r"release or join at least one"):
        ContactPhase(1.0)
    with pytest.raises(SpecError, match=r"phases\[1\].release.*finger 7 is not in the hand"):
        ContactSchedule([ContactPhase(0.0, release=(1,)), ContactPhase(1.0, release=(7,))], 4,
                        min_normal_force=0.0, max_normal_force=1.0)  # fmt: skip
    with pytest.raises(SpecError, match=r"phases\[1\].time.*>= the phase before it"):
        ContactSchedule([ContactPhase(2.0, release=(1,)), ContactPhase(1.0, join=(1,))], 4,
                        min_normal_force=0.0, max_normal_force=1.0)  # fmt: skip
    with pytest.raises(SpecError, match=r"phases\[1\].release.*finger 1 is not in the grasp"):
        ContactSchedule([ContactPhase(0.0, release=(1,)), ContactPhase(1.0, release=(1,))], 4,
                        min_normal_force=0.0, max_normal_force=1.0)  # fmt: skip
    with pytest.raises(SpecError, match=r"phases\[1\].join.*already in the grasp"):
        ContactSchedule([ContactPhase(0.0, join=(1,)), ContactPhase(1.0, join=(1,))], 4,
                        min_normal_force=0.0, max_normal_force=1.0)  # fmt: skip


def test_a_bad_phase_in_a_scenario_file_is_one_line_and_exit_2(tmp_path, capsys) -> None:
    from importlib.resources import files

    text = (files("multifinger.scenarios") / "data" / "five-finger-hold.toml").read_text()
    text += "\n[[grasp.phases]]\ntime = 1.0\nrelease = [1]\nramp = -0.3\n"
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "out"
    code = main(["simulate", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "grasp.phases[0].ramp" in err and "> 0" in err
    assert not out.exists()


PINCH = {
    "duration": 0.15,
    "disturbance": [],
    "grasp.waypoints": [],
    "grasp.phases": [{"time": 0.05, "release": [0], "ramp": 0.05}],
}


def test_a_pinch_refuses_to_let_go_and_keeps_the_box(caplog) -> None:
    sc = scenario("pinch-hold", PINCH)
    with caplog.at_level(logging.WARNING, logger="multifinger.control.contact_phases"):
        result = sc.run()
    summary = result.metadata["allocation"]["contact_phases"]
    assert summary["completed"] == 0 and summary["aborted"] == 0
    assert summary["refused_steps"] == int(np.sum(result.t >= 0.05 - 1e-12))  # every step
    assert "fewer than min_contacts = 2" in summary["first_refusal"]
    assert sum("refused" in r.message for r in caplog.records) == 1
    assert result.metadata["allocation"]["failures"] == 0
    force = np.linalg.norm(result.contact_force, axis=2)
    assert force[-20:].min() > 0.4  # both fingers still press (min_normal_force 0.5 N)
    start = np.array(sc.object.position)
    assert np.linalg.norm(result.objects.position[-1] - start) < 2e-3


FIVE = {
    "disturbance": [],
    "grasp.waypoints": [],
    "grasp.phases": [
        {"time": 0.3, "release": [1], "ramp": 0.3},
        {"time": 0.8, "join": [1], "ramp": 0.2},
    ],
}


def test_five_fingers_hand_over_never_lets_the_support_drop() -> None:
    sc = scenario("five-finger-hold", {**FIVE, "duration": 1.2})
    result = sc.run()
    alloc = result.metadata["allocation"]
    assert alloc["failures"] == 0 and alloc["fallbacks"] == 0 and not alloc["released"]
    summary = alloc["contact_phases"]
    assert summary["completed"] == 2 and summary["refused_steps"] == 0
    g = np.array(result.metadata["gravity_vector"])
    up = -g / np.linalg.norm(g)
    weight = sc.object.mass * np.linalg.norm(g)
    support = (result.contact_force @ up).sum(axis=1)  # Newton: sum of f . up = m g + m a
    held = result.t >= 0.1  # after the grasp settles
    assert support[held].min() >= weight - 0.01 * weight  # 1 % (measured 0.15 %)
    error = np.linalg.norm(result.objects.position - np.array(sc.object.position), axis=1)
    assert error[held].max() < 1e-3  # the hold tolerance (measured 0.1 mm)
    force_1 = np.linalg.norm(result.contact_force[:, 1], axis=1)
    out = (result.t > 0.61) & (result.t < 0.8)
    assert force_1[out].max() < 0.01  # released: it only rests there (measured 1 mN)
    assert force_1[result.t < 0.3][-50:].min() > 0.25  # it held before
    assert force_1[-50:].min() > 0.25  # and holds again


def test_a_hand_over_run_in_chunks_equals_the_whole_run() -> None:
    # released in the settling grasp, finger 1 comes off the box (its joint reference
    # is where it touched): the join waits for it to touch again, which it does not here
    phases = [
        {"time": 0.15, "release": [1], "ramp": 0.05},
        {"time": 0.2, "join": [1], "ramp": 0.04},
    ]
    sc = scenario("five-finger-hold", {**FIVE, "duration": 0.25, "grasp.phases": phases})
    sim, q0 = sc.build()
    whole = sim.run(sc.duration, q0)
    schedule = sim.controller.phases
    assert schedule.stats.completed == 1 and schedule.phase == 1 and not schedule.ramping
    assert np.linalg.norm(whole.contact_force[-20:, 1], axis=1).max() == 0.0
    sim.reset(q0)
    sizes = (170, 15, 20, 15)  # cuts inside the release ramp, at its end, while the join waits
    parts = [sim.record(k) for k in sizes] + [sim.record(len(whole.t) - sum(sizes))]
    for name in ("q", "v", "tau", "contact_force"):
        joined = np.concatenate([getattr(p, name) for p in parts])
        assert np.array_equal(joined, getattr(whole, name)), name
    joined = np.concatenate([p.objects.position for p in parts])
    assert np.array_equal(joined, whole.objects.position)
    # steps planned ahead (step() plans 1000), then a record from inside the release ramp
    sim.reset(q0)
    sim.step(160)
    sim.step(15)
    rest = sim.record(len(whole.t) - 175)
    assert np.array_equal(rest.q, whole.q[175:])
    assert np.array_equal(rest.contact_force, whole.contact_force[175:])


def test_a_placing_release_hands_the_whole_load_to_the_support() -> None:
    """Every finger released onto the floor: the fingers' lift is (1 - s) of the weight.

    Newton on the fingers' share: their forces along gravity sum to the wrench
    scaled by the ramp, then to exactly nothing; a wrench the grasp cannot make
    mid-ramp (the cube on the floor, the grasp slipped) is met with the closest
    forces within the ramp's bounds, and the ramp goes on instead of aborting.
    """
    p, n, w = square_grasp(0.1)
    for grow in (1.0, 5.0):  # 5 x the weight: beyond four fingers at 1 N with mu = 0.8
        alloc = QPAllocator(4, friction=0.8, min_normal_force=F_MIN, max_normal_force=1.0)
        phases = [ContactPhase(0.01, release=(0, 1, 2, 3), ramp=0.05, place=True)]
        sched = ContactSchedule(phases, 4, min_normal_force=F_MIN, max_normal_force=1.0)
        forces = alloc.solve(p, n, w)
        touching = np.ones(4, dtype=bool)
        for k in range(80):
            t = k * 1e-3
            wk = w * (grow if t >= 0.03 else 1.0)
            active = sched.mask(touching)
            if not active.any():  # as the grasp controller: no contact in the grasp, no solve
                forces = np.zeros_like(forces)
                continue
            forces = sched.solve(t, alloc, p, n, wk, np.zeros(3), touching, active, forces, True)
            s = min(max((t - 0.01) / 0.05, 0.0), 1.0)
            lift = forces[:, 2].sum()
            if grow == 1.0 or t < 0.03:
                assert lift == pytest.approx((1.0 - s) * w[2], abs=1e-6), k
            else:  # beyond the grasp: at most the scaled bounds' worth
                fn = np.einsum("ij,ij->i", forces, n)
                assert fn.max() <= (1.0 - s) * 1.0 + 1e-6, k
        assert np.all(forces == 0.0) and not sched.mask(touching).any()
        assert sched.stats.completed == 1 and sched.stats.aborted == 0
        assert ("closest" in [e[2] for e in sched.stats.events]) == (grow > 1.0)
