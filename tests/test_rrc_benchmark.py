"""The ``multifinger rrc`` benchmark: bad input, trials per level, JSON fields, determinism."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from multifinger.cli import main
from multifinger.exceptions import DamagedFileError, SpecError
from multifinger.robustness.campaign import CHECKPOINT_NAME, _read_checkpoint
from multifinger.rrc import task
from multifinger.rrc.benchmark import (
    ENTRY_TYPES,
    FAILURES,
    HAND_JUMP,
    RRCCampaign,
    _failure,
    draw_trial,
    output_names,
    rounded,
)
from multifinger.rrc.plan import MAX_EPISODE, check_episode, min_episode

POSE_FIELDS = (
    "goal_position",
    "goal_quaternion",
    "initial_position",
    "initial_quaternion",
    "final_position",
    "final_quaternion",
)


def _run(tmp_path: Path, *args: str) -> int:
    """``multifinger rrc ARGS``' exit code (a usage error exits from the parser)."""
    try:
        return main(["rrc", "--quiet", *args])
    except SystemExit as e:
        return int(e.code)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--level", "0", "--trials", "2"], "--level"),
        (["--level", "5", "--trials", "2"], "--level"),
        (["--level", "x", "--trials", "2"], "--level"),
        (["--level", "4", "--trials", "2", "--episode", "2"], "--episode"),
        (["--level", "1", "--trials", "2", "--episode", "31"], "--episode"),
        (["--level", "1", "--trials", "2", "--episode", "nan"], "--episode"),
        (["--level", "1", "--trials", "0"], "--trials"),
        (["--level", "1", "--trials", "2", "--resume"], "--resume"),
        (["--level", "1", "--trials", "2", "--robot", "xyz"], "--robot"),
        (["--level", "1", "--trials", "2", "--robot", "Pro"], "--robot"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, args, field):
    out = tmp_path / "out"
    assert _run(tmp_path, *args, "--out", str(out)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err, err
    assert not out.exists()


def test_episode_range_names_the_shortest_plan():
    for level in task.LEVELS:
        low = min_episode(level)
        assert check_episode(low, level) == low
        assert check_episode(MAX_EPISODE, level) == MAX_EPISODE
        with pytest.raises(SpecError, match=rf"--episode.*\[{low:g}, 30\] s at level {level}"):
            check_episode(low - 0.01, level)
    assert min_episode(4) > min_episode(3)  # the turn takes time
    with pytest.raises(SpecError, match="level"):
        RRCCampaign(5, 2)


def test_trials_are_drawn_per_index_from_the_task_samplers():
    a, b = draw_trial(3, 4, 7), draw_trial(3, 4, 7)
    assert a == b and draw_trial(3, 4, 8) != a and draw_trial(4, 4, 7) != a
    rng = np.random.default_rng([3, 4, 7])
    assert a[0] == task.sample_initial_pose(rng) and a[1] == task.sample_goal(4, rng)


def test_rounding_keeps_types_and_drops_negative_zero():
    x = rounded({"a": [1.234567891234, -1e-30 * 0.0, 3], "b": True, "c": None, "d": "s"})
    assert x == {"a": [1.234568, 0.0, 3], "b": True, "c": None, "d": "s"}
    assert math.copysign(1.0, x["a"][1]) == 1.0 and type(x["a"][2]) is int


def test_failure_categories_of_a_floor_goal_missed():
    goal = task.Goal(1, task.Pose((0.05, 0.0, 0.0325), (0.0, 0.0, 0.0, 1.0)))
    far = task.Pose((-0.05, 0.0, 0.0325), (0.0, 0.0, 0.0, 1.0))
    campaign = RRCCampaign(1, 1)
    assert _failure(campaign, None, goal, far) == "push fell short"
    assert _failure(campaign, None, goal, far, tipped=True) == "push tipped the cube"
    assert _failure(campaign, None, goal, goal.pose, tipped=True) is None  # there anyway
    assert "push tipped the cube" in FAILURES


def test_a_hand_that_jumps_between_stages_is_not_a_success(monkeypatch):
    """A stage followed by another that ends with the hand off its reference: no success.

    The next stage starts on its own start configuration, so the hand would
    jump there; the trial's cube ends on its goal and is still not a success
    (the last stage's own error carries into nothing and does not count).
    """
    from multifinger.rrc import benchmark, execute

    campaign = RRCCampaign(1, 1)
    _, goal = draw_trial(campaign.seed, 1, 0)

    def stage(jump: float) -> dict:
        return {"kind": "push", "hand_jump_rad": jump, "duration_s": 1.0, "max_torque_Nm": 0.1,
                "max_torque_command_Nm": 0.1, "saturated_fraction": 0.0}  # fmt: skip

    for stages, success in (([stage(1e-9), stage(2.0)], True), ([stage(0.06), stage(0.0)], False)):
        done = execute.Execution(stages=stages, final=goal.pose, pushes=2)
        monkeypatch.setattr(execute, "execute_trial", lambda *a, done=done, **k: done)
        entry = benchmark.run_rrc_trial(campaign, 0)
        assert entry["success"] is success
        assert entry["failure"] == (None if success else "hand left its reference")
        assert entry["max_hand_jump_rad"] == stages[0]["hand_jump_rad"]
    assert "hand left its reference" in FAILURES


def _check_document(doc: dict, level: int, trials: int, episode: float, seed: int = 0) -> None:
    assert doc["config"]["level"] == level and doc["config"]["episode_s"] == episode
    assert doc["config"]["seed"] == seed
    assert len(doc["trials"]) == trials
    for i, e in enumerate(doc["trials"]):
        assert e["trial"] == i and e["level"] == level
        for name, kinds in ENTRY_TYPES.items():
            if name in ("wall_s", "cpu_s"):
                assert name not in e  # timings live in the execution file
                continue
            assert isinstance(e[name], kinds), (name, e[name])
        for name in POSE_FIELDS:
            assert len(e[name]) == (3 if name.endswith("position") else 4)
            assert all(isinstance(x, float) for x in e[name])
        initial, goal = draw_trial(seed, level, i)
        assert np.allclose(e["initial_position"], initial.position, atol=1e-6)
        assert np.allclose(e["goal_position"], goal.pose.position, atol=1e-6)
        task.check_goal_pose(goal.pose)
        final = task.Pose(e["final_position"], e["final_quaternion"])
        # the cost and verdict are the task's, recomputed here from the written poses
        score = goal.evaluate(final)
        assert e["cost"] == pytest.approx(score.cost, abs=1e-5)
        jump = max((st["hand_jump_rad"] for st in e["stages"][:-1]), default=0.0)
        assert e["max_hand_jump_rad"] == pytest.approx(jump, abs=1e-9)
        assert e["success"] == (
            score.success and e["status"] in ("ok", "no grasp") and jump <= HAND_JUMP
        )
        assert (e["failure"] is None) == e["success"] and (e["failure"] in (None, *FAILURES))
        if e["status"] == "no grasp" and e["pushes"] == 0:  # nothing moved the cube
            assert e["final_position"] == e["initial_position"]
        assert e["pushes"] == sum(s["kind"] == "push" for s in e["stages"])
        for s in e["stages"]:  # each stage is a scenario document: the plan as data
            assert s["kind"] in ("push", "grasp")
            assert s["scenario"]["hand"] == doc["config"]["hand"]
            assert s["max_torque_Nm"] <= task.TORQUE_LIMIT + 1e-9
        if e["max_torque_Nm"] is not None:  # the plant's limit stage: never above 0.396 N m
            assert e["max_torque_Nm"] <= task.TORQUE_LIMIT + 1e-9
    s = doc["summary"]
    assert s["trials"] == trials and s["successes"] == sum(e["success"] for e in doc["trials"])
    lo, hi = s["success_ci95"]
    assert 0.0 <= lo <= s["success_rate"] <= hi <= 1.0
    assert s["median_cost"] == pytest.approx(np.median([e["cost"] for e in doc["trials"]]))


#: One trial per level, each the seed's trial 0 with a short plan that still takes its
#: level's path: (level, seed, episode [s], the stages it runs). Level 1: a 30-60 mm
#: push delivers the cube to its floor goal; level 2: a push to within reach, then the
#: grasp that lifts it to (0, 0, 0.0825); level 3: a cube near the centre carried to
#: a raised goal; level 4: the same with the turn (50 of 85 deg: the grasp's range).
#: The other paths are timed in the campaigns (docs/manipulation.md).
LEVEL_TRIALS = (
    (1, 5, min_episode(1), ["push"]),
    (2, 104, 7.5, ["push", "grasp"]),
    (3, 2197, min_episode(3), ["grasp"]),
    (4, 1420, min_episode(4), ["grasp"]),
)


@pytest.mark.slow
@pytest.mark.parametrize(("level", "seed", "episode", "kinds"), LEVEL_TRIALS)
def test_a_trial_per_level(tmp_path, capsys, level, seed, episode, kinds):
    """One trial of each level end to end, on its level's path (level 1's two more in the
    determinism test)."""
    out = tmp_path / "out"
    rc = _run(
        tmp_path,
        "--level",
        str(level),
        "--trials",
        "1",
        "--seed",
        str(seed),
        "--episode",
        str(episode),
        "--robot",
        "edu",  # the trials were chosen on the Edu
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert rc == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith(f"rrc level {level} (edu): ") and "median cost" in line
    assert sorted(p.name for p in out.iterdir()) == sorted(output_names(level))
    doc = json.loads((out / f"rrc-level{level}.json").read_text())
    _check_document(doc, level, 1, episode, seed)
    e = doc["trials"][0]
    assert [s["kind"] for s in e["stages"]] == kinds
    if level == 4:  # the turn was planned and made: the cube ends nearer the goal's orientation
        assert e["rotation_planned"] > 0.5
        assert e["rotation_error"] < e["rotation_needed"] - 0.5
    else:  # each of these plans reaches its goal
        assert e["success"], e
    execution = json.loads((out / f"rrc-level{level}-execution.json").read_text())
    assert execution["runner"]["kind"] == "serial" and execution["wall_s"] > 0


@pytest.mark.slow
def test_serial_workers_and_resumed_runs_write_the_same_bytes(tmp_path):
    # level 1, seed 27: both trials are one 30-70 mm push each (no grasp search), the
    # cheapest trials that simulate (0.3 s of CPU each)
    episode = min_episode(1)
    args = ["--level", "1", "--trials", "2", "--seed", "27", "--episode", str(episode)]
    args += ["--robot", "edu"]  # chosen on the Edu
    args += ["--chunk-size", "1"]
    name = "rrc-level1.json"
    ck = tmp_path / "ck"
    assert (
        _run(
            tmp_path,
            *args,
            "--workers",
            "1",
            "--checkpoint",
            str(ck),
            "--out",
            str(tmp_path / "serial"),
        )
        == 0
    )
    assert _run(tmp_path, *args, "--workers", "2", "--out", str(tmp_path / "pool")) == 0
    serial = (tmp_path / "serial" / name).read_bytes()
    doc = json.loads(serial)
    _check_document(doc, 1, 2, episode, 27)
    assert [e["pushes"] for e in doc["trials"]] == [1, 1]
    assert (tmp_path / "pool" / name).read_bytes() == serial
    # a campaign cut after its first trial, resumed: the same file
    path = ck / CHECKPOINT_NAME
    state = json.loads(path.read_text())
    state["entries"] = {"0": state["entries"]["0"]}
    path.write_text(json.dumps(state))
    assert (
        _run(
            tmp_path,
            *args,
            "--workers",
            "1",
            "--checkpoint",
            str(ck),
            "--resume",
            "--out",
            str(tmp_path / "resumed"),
        )
        == 0
    )
    assert (tmp_path / "resumed" / name).read_bytes() == serial
    resumed = json.loads((tmp_path / "resumed" / "rrc-level1-execution.json").read_text())
    assert resumed["resumed_trials"] == 1
    # a checkpoint whose entry is not the campaign's trial is refused, naming the field
    state = json.loads(path.read_text())
    state["entries"]["1"]["goal_position"] = [0.0, 0.0, 0.05]
    path.write_text(json.dumps(state))
    with pytest.raises(DamagedFileError, match="entry 1: goal_position"):
        _read_checkpoint(path, RRCCampaign(1, 2, 27, episode, "edu"))
