"""Gain tuning by GA: fitness (eq. 75), evaluator, pymoo GA, checkpoints, runners, CLI."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from multifinger.control import IMPEDANCE_GAIN_NAMES, PAPER_IMPEDANCE_GAINS, ImpedanceGains
from multifinger.exceptions import MultifingerError, SpecError
from multifinger.metrics import overshoot_pct, rise_time, settling_time
from multifinger.scenarios import scenario
from multifinger.tuning import (
    CHECKPOINT_NAME,
    PENALTY,
    FitnessWeights,
    GainSpace,
    ProcessRunner,
    SerialRunner,
    TuningError,
    TuningInterrupted,
    divergence_penalty,
    evaluate_population,
    score_run,
    score_series,
    tune,
    tuning_target,
    unstable_penalty,
)
from multifinger.tuning import evaluate as evaluate_module
from multifinger.tuning.cli import add_parser, run_cli
from multifinger.tuning.fitness import joint_terms
from multifinger.tuning.ga import TuningResult, read_checkpoint
from multifinger.tuning.runners import DaskRunner

#: A short Test 2 keeps every GA here to a fraction of a second per generation.
SHORT = 0.5
#: A small box in which most gains are stable (the paper's [0, 50] mostly diverges
#: at dt = 1 ms, see docs/tuning.md), so a tiny GA makes progress.
SMALL_BOX = {n: (0.0, 1.0) for n in IMPEDANCE_GAIN_NAMES}
ALL_ONES = ImpedanceGains(kf1=1.0, kf2=1.0, kp=1.0, kv=1.0)


@pytest.fixture(scope="module")
def test2():
    return dataclasses.replace(scenario("paper-test2"), duration=SHORT)


def _row(g: ImpedanceGains) -> list[float]:
    return [getattr(g, n) for n in IMPEDANCE_GAIN_NAMES]


def _comparable(result) -> dict:
    d = result.to_dict()
    return {
        k: d[k]
        for k in (
            "best_gains",
            "best_fitness",
            "history",
            "individuals",
            "evaluations",
            "sim_steps_total",
        )
    }


# --------------------------------------------------------------------------- fitness


def test_weights_default_to_the_papers_and_reject_bad_values() -> None:
    w = FitnessWeights()
    assert (w.position, w.velocity, w.rise, w.settling, w.overshoot) == (0.05, 0.05, 0.1, 0.1, 0.1)
    with pytest.raises(SpecError, match=r"weights\.rise"):
        FitnessWeights(rise=-1.0)
    with pytest.raises(SpecError, match=r"weights\.position"):
        FitnessWeights(position=math.nan)


def test_joint_terms_agree_with_the_step_response_metrics(rng: np.random.Generator) -> None:
    t = np.linspace(0.0, 2.0, 401)
    start, goal = np.array([0.1, -0.2, 0.3]), np.array([0.6, -0.9, 0.8])
    y = np.empty((5, len(t), 3))
    for p in range(5):
        for j in range(3):
            zeta, wn = rng.uniform(0.2, 1.5), rng.uniform(2.0, 12.0)
            wd = wn * math.sqrt(abs(1 - zeta**2)) + 1e-9
            decay = np.exp(-zeta * wn * t)
            shape = 1 - decay * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
            y[p, :, j] = start[j] + (goal[j] - start[j]) * shape
    y[4, :, 0] = start[0] + 0.5 * (goal[0] - start[0]) * (1 - np.exp(-t))  # never reaches 90 %
    rise, settle, over = joint_terms(t, y, start, goal)
    for p in range(5):
        for j in range(3):
            tr = rise_time(t, y[p, :, j], start[j], goal[j])
            ts = settling_time(t, y[p, :, j], start[j], goal[j])
            assert rise[p, j] == pytest.approx(tr if math.isfinite(tr) else 2.0, abs=1e-12)
            assert settle[p, j] == pytest.approx(ts if math.isfinite(ts) else 2.0, abs=1e-12)
            assert over[p, j] == pytest.approx(overshoot_pct(y[p, :, j], start[j], goal[j]))
    assert rise[4, 0] == settle[4, 0] == 2.0  # the run duration


def test_a_joint_without_a_step_must_hold_scaled_by_the_largest_step() -> None:
    t = np.linspace(0.0, 1.0, 101)
    start, goal = np.zeros(2), np.array([0.5, 0.0])
    y = np.zeros((1, len(t), 2))
    y[0, :, 0] = 0.5 * np.minimum(t / 0.5, 1.0)
    y[0, :, 1] = np.where(t < 0.3, 0.05 * np.sin(np.pi * t / 0.3), 0.0)  # bump of 0.05 rad
    rise, settle, over = joint_terms(t, y, start, goal)
    assert rise[0, 1] == 0.0
    assert over[0, 1] == pytest.approx(100 * 0.05 / 0.5, rel=1e-3)  # 10 % of S = 0.5 rad
    # inside 2 % of S = 0.01 rad once the bump's tail is below it
    assert 0.25 < settle[0, 1] < 0.3


def test_score_series_scores_each_row_independently_of_the_batch(rng: np.random.Generator) -> None:
    t = np.arange(300) * 1e-3
    q = rng.normal(size=(4, len(t), 6)).cumsum(axis=1) * 0.01
    d_x, d_v = rng.normal(size=(4, len(t), 3)), rng.normal(size=(4, len(t), 3))
    q0, goal = np.zeros(6), np.array([0.3, 0.5, 0.0, 0, 0, 0])
    diverged = np.array([False, True, False, False])
    all_rows = score_series(t, q, q0, goal, slice(0, 3), d_x, d_v, diverged)
    one_by_one = [
        score_series(
            t,
            q[i : i + 1],
            q0,
            goal,
            slice(0, 3),
            d_x[i : i + 1],
            d_v[i : i + 1],
            diverged[i : i + 1],
        )[0]
        for i in range(4)
    ]
    np.testing.assert_array_equal(all_rows, one_by_one)
    assert all_rows[1] == divergence_penalty(math.nan, float(t[-1])) == 2 * PENALTY


def test_non_finite_series_score_the_divergence_penalty_never_nan() -> None:
    t = np.arange(101) * 0.01
    q = np.zeros((2, len(t), 3))
    q[:, :, 0] = np.linspace(0, 1, len(t))
    d = np.zeros((2, len(t), 3))
    q[1, 50:] = np.nan  # diverged half-way
    f = score_series(t, q, np.zeros(3), np.array([1.0, 0, 0]), slice(0, 3), d, d, np.zeros(2, bool))
    assert np.all(np.isfinite(f))
    assert f[0] < PENALTY
    assert f[1] == pytest.approx(PENALTY * 1.5)
    assert divergence_penalty(0.0, 1.0) > divergence_penalty(0.9, 1.0) >= PENALTY


def _responses(rng: np.random.Generator, t: np.ndarray, p_runs: int, kind: int) -> np.ndarray:
    """Step-like progress signals (P, K): damped, too slow, oscillating, early or noisy."""
    tau = rng.uniform(0.02, 0.3, (p_runs, 1))
    w = rng.uniform(0.0, 60.0, (p_runs, 1))
    y = 1.0 - np.exp(-t / tau) * np.cos(w * t)
    if kind == 1:
        y *= 0.6  # never reaches 90 %
    elif kind == 2:
        y += 0.1 * np.sin(40.0 * t)  # never settles in the 2 % band
    elif kind == 3:
        y = 0.5 + 0.5 * y  # already past 10 % at t[0]
    return y + rng.normal(0.0, 0.002, y.shape)


@pytest.mark.parametrize("seed", range(6))
def test_compiled_eq75_equals_score_series(seed: int) -> None:
    """The GA's one-pass kernel against the numpy definition on random series (2nd formulation)."""
    from multifinger.tuning.fitness.eq75 import joint_sizes
    from multifinger.tuning.fitness.eq75_kernel import eq75_rows

    rng = np.random.default_rng(seed)
    p_runs, t = 7, np.arange(400) * 2e-3
    n, j0 = 6, 3
    start = rng.uniform(-1, 1, 3)
    goal = start + rng.choice([-1.0, 1.0], 3) * rng.uniform(0.1, 0.8, 3)
    goal[seed % 3] = start[seed % 3]  # one joint holds
    q = rng.normal(0, 0.1, (p_runs, len(t), n))
    for j in range(3):
        y = _responses(rng, t, p_runs, (seed + j) % 4)
        q[:, :, j0 + j] = start[j] + (goal[j] - start[j]) * y
        if goal[j] == start[j]:
            q[:, :, j0 + j] = start[j] + 0.05 * np.exp(-t / 0.1) * np.sin(30 * t)
    x_ref, v_ref = rng.normal(size=(len(t), 3)), rng.normal(size=(len(t), 3))
    x, xv = rng.normal(size=(p_runs, len(t), 3)), rng.normal(size=(p_runs, len(t), 3))
    force = rng.normal(size=(p_runs, len(t), 3))
    kf = rng.uniform(0, 2, (p_runs, 2))
    diverged = np.zeros(p_runs, bool)
    diverged[1] = True
    q[2, 150:, 0] = np.nan  # a non-finite joint outside the finger
    x[3, 250:] = np.inf
    weights = FitnessWeights(position=0.05, velocity=0.03, rise=0.1, settling=0.2, overshoot=0.07)
    q0, q_goal = np.zeros(n), np.zeros(n)
    q0[j0:], q_goal[j0:] = start, goal
    d_x = x_ref[None] - x - kf[:, :1, None] * force
    d_v = v_ref[None] - xv - kf[:, 1:, None] * force
    want = score_series(t, q, q0, q_goal, slice(j0, j0 + 3), d_x, d_v, diverged, weights)
    moving, size = joint_sizes(start, goal)
    w = np.array([0.05, 0.03, 0.1, 0.2, 0.07])
    out, bad = np.empty(p_runs), np.empty(p_runs)
    # time-major logs seen through transposed views, as the batched simulator gives them
    q_view = np.ascontiguousarray(q.transpose(1, 0, 2)).transpose(1, 0, 2)

    # and the tip's series as strided views of (..., N, 3) logs (one compiled variant: the GA's)
    def strided(a):
        b = np.zeros((*a.shape[:-1], 2, 3))
        b[..., 0, :] = a
        return b[..., 0, :]

    eq75_rows(t, q_view, j0, start, goal, moving, size, strided(x_ref), strided(x),
              strided(v_ref), strided(xv), strided(force), kf, diverged, w, out, bad)  # fmt: skip
    assert np.isnan(out[1]) and np.isnan(bad[1])  # skipped: the caller scores it
    assert bad[2] == t[150] and bad[3] == t[250]
    assert want[2] == divergence_penalty(t[150], float(t[-1]))
    good = np.isnan(bad) & ~diverged
    assert good.sum() == p_runs - 3
    np.testing.assert_allclose(out[good], want[good], rtol=1e-12, atol=0)


def test_eq75_batch_scores_equal_score_series_on_simulated_runs(test2) -> None:
    from multifinger.tuning.fitness import Eq75Fitness

    gains = np.array([_row(PAPER_IMPEDANCE_GAINS), _row(ALL_ONES), [0.3, 2.0, 0.5, 0.2]])
    batch, q0 = evaluate_module.batch_simulator(test2)
    res = batch.run(gains, test2.duration, q0)
    target = tuning_target(test2)
    i = target.tip_index
    force = res.measured_force[:, :, i]
    d_x = res.tip_ref[None, :, i] - res.tip_positions[:, :, i] - gains[:, 0, None, None] * force
    d_v = (
        res.tip_vel_ref[None, :, i] - res.tip_velocities[:, :, i] - gains[:, 1, None, None] * force
    )
    want = score_series(
        res.t, res.q, target.q0, target.q_goal, target.finger_slice, d_x, d_v, res.diverged
    )
    got = Eq75Fitness().score_batch(test2, res, gains)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


# --------------------------------------------------------------------------- evaluator


def test_batched_evaluation_equals_single_runs_scored_one_by_one(test2) -> None:
    gains = np.array(
        [
            _row(PAPER_IMPEDANCE_GAINS),
            _row(ALL_ONES),
            [0.0, 0.0, 0.0, 0.0],  # loop off
            [0.3, 2.0, 0.5, 0.2],
            [1.0, 1.0, 1.0, 0.0],  # K'_V = 0 with the loop on: unstable (eq. 74)
            [50.0, 50.0, 50.0, 50.0],  # diverges at dt = 1 ms
        ]
    )
    batched, steps = evaluate_population(test2, gains, FitnessWeights())
    assert batched.shape == (len(gains),)
    target = tuning_target(test2)
    single = []
    single_steps = 0
    for row in gains:
        sc = dataclasses.replace(test2, impedance=ImpedanceGains(*row))
        try:
            sim, q0 = sc.build()
        except MultifingerError:
            single.append(unstable_penalty(0.0))
            continue
        try:
            result = sim.run(sc.duration, q0)
        except MultifingerError as e:
            single.append(divergence_penalty(e.time, sc.duration))  # type: ignore[attr-defined]
            single_steps += e.step  # type: ignore[attr-defined]
            continue
        single.append(score_run(result, row, test2, target=target))
        single_steps += len(result.t)
    np.testing.assert_allclose(batched, single, rtol=1e-9, atol=0)
    assert steps == single_steps
    assert batched[4] == unstable_penalty(0.0) == 3 * PENALTY
    assert PENALTY <= batched[5] <= 2 * PENALTY
    assert np.all(batched[:4] < 100.0)


def test_kv_zero_with_the_loop_on_and_a_diverging_run_are_penalised(test2) -> None:
    f, steps = evaluate_population(test2, np.array([[1.0, 1.0, 1.0, 0.0]]), FitnessWeights())
    assert f[0] == 3 * PENALTY and steps == 0
    f, steps = evaluate_population(test2, np.array([[0.0, 0.0, 40.0, 40.0]]), FitnessWeights())
    assert PENALTY <= f[0] <= 2 * PENALTY
    assert 0 < steps < round(SHORT / test2.dt) + 1


def test_a_scenario_without_a_fingertip_target_cannot_be_tuned() -> None:
    with pytest.raises(SpecError, match=r"reference\.type.*fingertip reference"):
        tuning_target(scenario("paper-test1-step"))


# --------------------------------------------------------------------------- search space


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (
            {"names": ["kf1", "kx"]},
            r"gains = 'kx' is invalid: unknown gain; valid: kf1, kf2, kp, kv",
        ),
        ({"names": []}, r"gains .*at least one"),
        ({"bounds": {"kv": (5.0, 5.0)}}, r"bounds\.kv .*0 <= low < high"),
        ({"bounds": {"kp": (3.0, 1.0)}}, r"bounds\.kp .*low >= high"),
        ({"bounds": {"kf1": (-1.0, 1.0)}}, r"bounds\.kf1 .*>= 0"),
        ({"bounds": {"kf2": (0.0, math.inf)}}, r"bounds\.kf2 .*finite"),
        ({"bounds": {"kz": (0.0, 1.0)}}, r"bounds\.kz .*unknown gain"),
        ({"names": ["kf1"], "bounds": {"kv": (0.0, 1.0)}}, r"bounds\.kv .*not tuned"),
    ],
)
def test_bad_gain_names_and_bounds_are_spec_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(SpecError, match=match):
        GainSpace.create(**kwargs)


def test_untuned_gains_stay_at_the_scenarios_values() -> None:
    space = GainSpace.create(["kv", "kf1"], {"kv": (0.0, 2.0)}, PAPER_IMPEDANCE_GAINS)
    assert space.names == ("kf1", "kv")
    full = space.full(np.array([[3.0, 0.5]]))
    np.testing.assert_array_equal(full, [[3.0, 1.0, 1.0, 0.5]])
    assert space.upper == (50.0, 2.0)


def test_tune_rejects_an_unknown_scenario_and_bad_settings(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match=r"SCENARIO = 'no-such-scenario'.*paper-test2"):
        tune("no-such-scenario", generations=1, population=2)
    with pytest.raises(SpecError, match=r"population = 1"):
        tune("paper-test2", generations=1, population=1, duration=SHORT)
    with pytest.raises(SpecError, match=r"duration"):
        tune("paper-test2", generations=1, population=2, duration=-1.0)
    with pytest.raises(SpecError, match=r"gains = 'kq'"):
        tune("paper-test2", gains=["kq"], generations=1, population=2, duration=SHORT)


# --------------------------------------------------------------------------- the GA


def test_a_short_ga_beats_the_untuned_all_ones_gains(tmp_path: Path) -> None:
    result = tune(
        "paper-test2", bounds=SMALL_BOX, generations=3, population=6, seed=0, duration=SHORT
    )
    untuned = result.reference_fitness["all_ones"]["fitness"]
    assert result.best_fitness < untuned
    assert result.best_fitness < result.reference_fitness["paper"]["fitness"]
    best = [h["best"] for h in result.history]
    assert best == sorted(best, reverse=True)  # elitist: never worse
    assert result.best_fitness == min(i["fitness"] for i in result.individuals)
    assert result.evaluations == len(result.individuals) <= 3 * 6
    json_path, png = result.write(tmp_path)
    data = json.loads(json_path.read_text())
    for key in (
        "best_gains",
        "best_fitness",
        "evaluations",
        "sim_steps_total",
        "wall_s",
        "history",
        "individuals",
    ):
        assert key in data
    assert set(data["best_gains"]) == set(IMPEDANCE_GAIN_NAMES)
    assert png.stat().st_size > 1000 and png.read_bytes()[:4] == b"\x89PNG"


def test_same_seed_same_run_other_seed_other_run() -> None:
    kw = dict(bounds=SMALL_BOX, generations=2, population=4, duration=SHORT)
    a, b = tune("paper-test2", seed=3, **kw), tune("paper-test2", seed=3, **kw)
    c = tune("paper-test2", seed=4, **kw)
    assert _comparable(a) == _comparable(b)
    assert _comparable(a)["individuals"] != _comparable(c)["individuals"]


def test_an_interrupted_run_resumed_equals_the_uninterrupted_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    kw = dict(bounds=SMALL_BOX, population=5, seed=11, duration=SHORT)
    whole = tune("paper-test2", generations=4, checkpoint=tmp_path / "whole", **kw)

    real = evaluate_module.evaluate_population
    calls = {"n": 0}

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:  # during generation 3
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluate_module, "evaluate_population", interrupted)
    with pytest.raises(KeyboardInterrupt):
        tune("paper-test2", generations=4, checkpoint=tmp_path / "cut", **kw)
    monkeypatch.setattr(evaluate_module, "evaluate_population", real)
    saved = read_checkpoint(tmp_path / "cut" / CHECKPOINT_NAME)
    assert saved["done"] == 2
    resumed = tune("paper-test2", generations=4, checkpoint=tmp_path / "cut", resume=True, **kw)
    assert _comparable(resumed) == _comparable(whole)


def test_a_finished_run_extended_by_resume_equals_a_longer_run(tmp_path: Path) -> None:
    kw = dict(bounds=SMALL_BOX, population=5, seed=2, duration=SHORT)
    whole = tune("paper-test2", generations=4, **kw)
    tune("paper-test2", generations=2, checkpoint=tmp_path, **kw)
    more = tune("paper-test2", generations=4, checkpoint=tmp_path, resume=True, **kw)
    assert _comparable(more) == _comparable(whole)


def test_checkpoints_guard_against_lost_or_mismatched_work(tmp_path: Path) -> None:
    kw = dict(bounds=SMALL_BOX, generations=1, population=3, seed=0, duration=SHORT)
    tune("paper-test2", checkpoint=tmp_path, **kw)
    with pytest.raises(SpecError, match=r"already holds a checkpoint.*--resume"):
        tune("paper-test2", checkpoint=tmp_path, **kw)
    with pytest.raises(SpecError, match=r"seed .*written with seed = 0"):
        tune("paper-test2", checkpoint=tmp_path, resume=True, **{**kw, "seed": 1})
    tune("paper-test2", checkpoint=tmp_path, resume=True, **{**kw, "generations": 2})
    with pytest.raises(SpecError, match=r"generations = 1 .*must be >= 2.*already holds 2"):
        tune("paper-test2", checkpoint=tmp_path, resume=True, **kw)
    with pytest.raises(TuningError, match=r"no checkpoint to resume"):
        tune("paper-test2", checkpoint=tmp_path / "empty", resume=True, **kw)
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / CHECKPOINT_NAME).write_bytes(b"not a pickle")
    with pytest.raises(TuningError, match=r"not a readable tuning checkpoint"):
        tune("paper-test2", checkpoint=tmp_path / "bad", resume=True, **kw)


# --------------------------------------------------------------------------- runners


@pytest.mark.parametrize("name", ["eq75", "contact-safety"])
def test_warm_up_runs_every_kernel_of_a_lockstep_evaluation(test2, name: str) -> None:
    from multifinger.tuning.fitness import fitness_function

    batch, q0 = evaluate_module.batch_simulator(test2)
    result = batch.warm_up(q0)
    assert result.steps == 2 and len(result.diverged) == 2 and not result.diverged.any()
    evaluate_module.warm_up(test2, fitness_function(name, {}))  # scores a two-sample run


@pytest.mark.slow
def test_warm_up_leaves_no_kernel_for_a_forked_worker_to_load() -> None:
    """In a fresh process, warm_up compiles (or loads) every kernel a chunk calls."""
    import subprocess
    import sys

    code = """
import numpy as np
from multifinger.scenarios import scenario
from multifinger.tuning import evaluate
from multifinger.tuning.fitness import Eq75Fitness
from multifinger.simulation import batch
from multifinger.control import hand_controller
from multifinger.tuning.fitness import eq75_kernel
from multifinger.contact import linear_spring
kernels = [batch.advance, batch.plant_torques, batch.split_plant_torques,
           hand_controller.impedance_split, eq75_kernel.eq75_rows, linear_spring._spring_forces]
assert not any(k.signatures for k in kernels)
sc = scenario("paper-test2", {"duration": 0.3})
evaluate.warm_up(sc, Eq75Fitness())
warm = [len(k.signatures) for k in kernels]
rng = np.random.default_rng(0)
gains = np.vstack([rng.uniform(0.1, 2.0, (14, 4)), [[50.0, 50.0, 50.0, 50.0]]])  # one diverges
evaluate.evaluate_population(sc, gains)  # a worker's chunk
print((warm, [len(k.signatures) for k in kernels]))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    warm, after = eval(out.stdout.strip().splitlines()[-1])
    assert all(c >= 1 for c in warm)
    assert warm[1] == 2  # plant_torques: the two-call path's views and the gathered rows
    assert after == warm  # the chunk compiled nothing more


def test_generations_are_split_by_the_rows_that_will_be_simulated(test2) -> None:
    from multifinger.tuning.objective import simulated_rows
    from multifinger.tuning.runners import split_rows

    unstable = [1.0, 1.0, 1.0, 0.0]  # K'_V = 0: a penalty, no simulation (eq. 74)
    gains = np.array([unstable] * 5 + [_row(ALL_ONES)] * 6 + [[0.3, 2.0, 0.5, 0.2]] * 3)
    simulated = simulated_rows(test2, gains, FitnessWeights())
    np.testing.assert_array_equal(simulated, [False] * 5 + [True] * 9)
    for n in (1, 2, 3, 4, 20):
        chunks = split_rows(test2, gains, FitnessWeights(), n)
        assert len(chunks) == min(n, len(gains))
        np.testing.assert_array_equal(np.sort(np.concatenate(chunks)), np.arange(len(gains)))
        busy = [int(simulated[c].sum()) for c in chunks]
        assert max(busy) - min(busy) <= 1  # contiguous halves would give 2 and 7
        assert all(np.all(np.diff(c) > 0) for c in chunks)
    with ProcessRunner(3) as runner:
        pooled = runner.evaluate(test2, gains, FitnessWeights())
    serial = SerialRunner().evaluate(test2, gains, FitnessWeights())
    np.testing.assert_array_equal(pooled[0], serial[0])
    assert pooled[1] == serial[1]


def test_runners_drop_their_pool_when_pickled(test2) -> None:
    gains = np.array([_row(ALL_ONES), [0.2, 0.1, 0.5, 0.5], [0.0, 0.0, 0.0, 0.0]])
    with ProcessRunner(2) as runner:
        first = runner.evaluate(test2, gains, FitnessWeights())
        clone = pickle.loads(pickle.dumps(runner))
    assert clone._pool is None
    with clone:
        again = clone.evaluate(test2, gains, FitnessWeights())  # re-attached on use
    serial = SerialRunner().evaluate(test2, gains, FitnessWeights())
    np.testing.assert_array_equal(first[0], serial[0])
    np.testing.assert_array_equal(again[0], serial[0])
    assert first[1] == again[1] == serial[1]
    dask = pickle.loads(pickle.dumps(DaskRunner("tcp://127.0.0.1:1")))
    assert dask._client is None and dask.address == "tcp://127.0.0.1:1"


@pytest.mark.slow
def test_serial_process_pool_and_dask_give_identical_runs() -> None:
    distributed = pytest.importorskip("distributed")
    kw = dict(bounds=SMALL_BOX, generations=2, population=6, seed=5, duration=SHORT)
    serial = tune("paper-test2", **kw)
    pooled = tune("paper-test2", workers=2, **kw)
    assert pooled.runner == {"kind": "processes", "workers": 2}
    # One Dask worker: every chunk still goes through the scheduler and the
    # worker's (un)pickling; splitting over several processes is the pool's case.
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        dask = tune("paper-test2", scheduler=cluster.scheduler_address, **kw)
    assert dask.runner["kind"] == "dask"
    assert _comparable(serial) == _comparable(pooled) == _comparable(dask)


def test_an_unreachable_scheduler_is_one_clear_error() -> None:
    pytest.importorskip("distributed")
    runner = DaskRunner("tcp://127.0.0.1:9", timeout=1.0)
    with pytest.raises(MultifingerError, match=r"cannot reach the Dask scheduler"):
        runner.attach()


# --------------------------------------------------------------------------- CLI


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="multifinger")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    return parser


def test_cli_tune_writes_json_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "out"
    args = _parser().parse_args(
        [
            "tune",
            "--scenario",
            "paper-test2",
            "--generations",
            "2",
            "--population",
            "4",
            "--seed",
            "1",
            "--duration",
            str(SHORT),
            "--out",
            str(out),
            *[f"--bound={n}=0:1" for n in IMPEDANCE_GAIN_NAMES],
        ]
    )
    assert args.handler is run_cli
    assert run_cli(args) == 0
    data = json.loads((out / "tuning.json").read_text())
    for key in ("best_gains", "best_fitness", "evaluations", "sim_steps_total", "wall_s"):
        assert key in data
    assert data["evaluations"] == len(data["individuals"])
    assert data["sim_steps_total"] > 0 and data["wall_s"] > 0
    assert (out / "convergence.png").exists()
    assert (out / "checkpoint" / CHECKPOINT_NAME).exists()
    printed = capsys.readouterr()
    assert "best fitness" in printed.out
    assert "tune paper-test2" in printed.err  # the progress bar
    # --resume of the finished run reproduces it
    again = _parser().parse_args([*args_list(args), "--resume", "--quiet"])
    assert run_cli(again) == 0
    assert json.loads((out / "tuning.json").read_text())["individuals"] == data["individuals"]


def args_list(args: argparse.Namespace) -> list[str]:
    out = [
        "tune",
        "--scenario",
        args.scenario,
        "--generations",
        str(args.generations),
        "--population",
        str(args.population),
        "--seed",
        str(args.seed),
        "--duration",
        str(args.duration),
        "--out",
        args.out,
    ]
    return out + [f"--bound={b}" for b in args.bound]


def test_cli_errors_are_multifinger_errors(tmp_path: Path, monkeypatch) -> None:
    parser = _parser()
    base = [
        "tune",
        "--out",
        str(tmp_path),
        "--generations",
        "1",
        "--population",
        "2",
        "--duration",
        str(SHORT),
        "--quiet",
    ]
    with pytest.raises(SpecError, match=r"SCENARIO = 'nope'"):
        run_cli(parser.parse_args([*base, "--scenario", "nope"]))
    with pytest.raises(SpecError, match=r"--bound = 'kf1=3'"):
        run_cli(parser.parse_args([*base, "--bound", "kf1=3"]))
    with pytest.raises(SpecError, match=r"bounds\.kv .*low >= high"):
        run_cli(parser.parse_args([*base, "--bound", "kv=2:1"]))
    with pytest.raises(SpecError, match=r"gains = 'kk'"):
        run_cli(parser.parse_args([*base, "--gains", "kf1,kk"]))

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(evaluate_module, "evaluate_population", stop)
    # Interrupted in the first generation: nothing to resume, so nothing is left.
    with pytest.raises(
        TuningInterrupted,
        match=r"^interrupted before the first generation completed; nothing was written$",
    ):
        run_cli(parser.parse_args([*base, "--out", str(tmp_path / "cut")]))
    assert not (tmp_path / "cut").exists()
    with pytest.raises(SystemExit) as exit_info:  # argparse: usage error, exit 2
        parser.parse_args([*base, "--workers", "0"])
    assert exit_info.value.code == 2


def test_cli_interrupted_after_the_last_generation_resumes_to_the_same_result(
    tmp_path: Path, monkeypatch
) -> None:
    """A SIGTERM while the outputs are written (the GA done) is "interrupted", exit 130."""
    from multifinger.tuning.ga import TuningResult

    parser = _parser()
    base = ["tune", "--generations", "2", "--population", "3", "--duration", str(SHORT)]
    base += ["--seed", "3", "--workers", "1", "--quiet"]
    assert run_cli(parser.parse_args([*base, "--out", str(tmp_path / "whole")])) == 0
    whole = json.loads((tmp_path / "whole" / "tuning.json").read_text())

    real_plot = TuningResult.plot

    def stop(self, path):
        raise KeyboardInterrupt

    monkeypatch.setattr(TuningResult, "plot", stop)
    cut = tmp_path / "cut"
    with pytest.raises(TuningInterrupted, match=r"^interrupted; resume with --resume$"):
        run_cli(parser.parse_args([*base, "--out", str(cut)]))
    assert not (cut / "tuning.json").exists()  # both outputs or neither
    assert not (cut / "convergence.png").exists()
    monkeypatch.setattr(TuningResult, "plot", real_plot)
    assert run_cli(parser.parse_args([*base, "--out", str(cut), "--resume"])) == 0
    got = json.loads((cut / "tuning.json").read_text())
    for key in ("best_gains", "best_fitness", "history", "individuals", "evaluations"):
        assert got[key] == whole[key]


def test_convergence_plot_labels_stay_clear_of_the_data() -> None:
    import matplotlib.pyplot as plt

    history = [
        {
            "generation": g,
            "evaluations": 30 * g,
            "best": 80.0 / g**2 + 0.57,
            "mean": 1e4 / g**3 + 0.6,
        }
        for g in range(1, 41)
    ]
    refs = {  # two references with nearly the same fitness: their labels once overlapped
        "scenario": {"gains": {}, "fitness": 2.292, "terms": {}},
        "paper": {"gains": {}, "fitness": 2.292, "terms": {}},
        "all_ones": {"gains": {}, "fitness": 2.65, "terms": {}},
        "off": {"gains": {}, "fitness": 3.436, "terms": {}},
    }
    result = TuningResult(
        scenario="paper-test2",
        duration=3.0,
        space={},
        generations=40,
        population=30,
        seed=0,
        weights={},
        best_gains={},
        best_fitness=0.58,
        history=history,
        individuals=[],
        reference_fitness=refs,
        evaluations=1200,
        sim_steps_total=1,
        wall_s=1.0,
        fitness={"name": "contact-safety"},
    )
    fig = result.figure()
    try:
        fig.canvas.draw()
        ax = fig.axes[0]
        assert not ax.texts  # no annotation on the axes
        legend = fig.legends[0]
        names = [t.get_text() for t in legend.get_texts()]
        assert names == [
            "best",
            "population mean",
            "scenario = paper gains: 2.292",
            "all_ones gains: 2.65",
            "off gains: 3.436",
        ]
        renderer = fig.canvas.get_renderer()
        box, plot = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert not box.overlaps(plot), (box, plot)  # the legend is outside the data area
        # ... and inside the figure
        assert fig.bbox.contains(box.x0, box.y0) and fig.bbox.contains(box.x1, box.y1)
        refs_drawn = sorted(ln.get_ydata()[0] for ln in ax.get_lines()[2:])
        assert refs_drawn == [2.292, 2.65, 3.436]
    finally:
        plt.close(fig)
