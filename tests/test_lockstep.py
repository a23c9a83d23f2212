"""Lockstep batches of grasp runs: each run equals the run simulated alone; refusals run alone."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from multifinger.control.grasp_controller import counting_failures_only
from multifinger.exceptions import NotBatchableError, SimulationDivergedError
from multifinger.model.reuse import reusing_models
from multifinger.robustness import prepare
from multifinger.robustness.campaign import run_chunk
from multifinger.scenarios import NoiseSpec, scenario
from multifinger.simulation import SimulationResult
from multifinger.simulation.lockstep import LockstepBatch, prepare_run, run_scenarios
from multifinger.simulation.plants.batch_pinocchio import typed_list

VARY = ("contact.friction=0.2:0.9", "object.mass=0.02:0.2")
TOLERANCE = 1e-9  # bit for bit on one machine; the tolerance lets another processor differ
ARRAYS = (
    "t", "q", "v", "tau", "tau_command", "q_ref", "v_ref", "tip_positions", "tip_velocities",
    "tip_ref", "tip_vel_ref", "contact_force", "measured_force",
)  # fmt: skip
TIMINGS = ("solve_us_p50", "solve_us_p99")  # the allocation's own solve times


@pytest.fixture(scope="module")
def campaign():
    """Eight trials of the docs' campaign, 0.5 s: three drop early (with failed allocations)."""
    return prepare(scenario("tripod-hold", {"duration": 0.5}), 8, VARY)


def _without_timings(metadata: dict) -> dict:
    out = dict(metadata)
    if "allocation" in out:
        out["allocation"] = {k: v for k, v in out["allocation"].items() if k not in TIMINGS}
    return out


def assert_same_run(alone: SimulationResult, batched: SimulationResult) -> None:
    for name in ARRAYS:
        a, b = getattr(alone, name), getattr(batched, name)
        if a is None:
            assert b is None, name
            continue
        assert a.shape == b.shape, name
        np.testing.assert_allclose(b, a, rtol=0.0, atol=TOLERANCE, err_msg=name)
    assert (alone.objects is None) == (batched.objects is None)
    if alone.objects is not None:
        for f in dataclasses.fields(alone.objects):
            a, b = getattr(alone.objects, f.name), getattr(batched.objects, f.name)
            if isinstance(a, np.ndarray):
                np.testing.assert_allclose(b, a, rtol=0.0, atol=TOLERANCE, err_msg=f.name)
            else:
                assert a == b, f.name
    assert repr(_without_timings(batched.metadata)) == repr(_without_timings(alone.metadata))


def _runs(variants, *, batched: bool) -> list:
    with reusing_models(), counting_failures_only():
        if batched:
            return run_scenarios(variants, stop_on_drop=True)
        out = []
        for sc in variants:
            try:
                out.append(sc.run(stop_on_drop=True))
            except Exception as e:
                out.append(e)
        return out


def test_lockstep_runs_equal_runs_alone(campaign):
    variants = [campaign.variant(t) for t in range(campaign.n_trials)]
    alone = _runs(variants, batched=False)
    batched = _runs(variants, batched=True)
    stops = [r.stopped_early is not None for r in alone]
    failures = [r.metadata["allocation"]["failures"] for r in alone]
    assert 0 < sum(stops) < len(stops), "some runs drop early, some hold"
    assert any(failures), "some allocations fail (the per-run fallback path)"
    for sc, a, b in zip(variants, alone, batched, strict=True):
        assert isinstance(b, SimulationResult)
        assert_same_run(a, b)
        sa, sb = sc.summary(a), sc.summary(b)
        assert repr(_without_timings(sb)) == repr(_without_timings(sa))


def test_campaign_chunk_in_lockstep_gives_the_per_run_entries(campaign):
    cases = list(range(campaign.n_cases))
    batched = run_chunk(campaign, cases)
    alone = run_chunk(dataclasses.replace(campaign, lockstep=False), cases)

    def strip(e):
        assert e["cpu_s"] > 0 and e["wall_s"] > 0
        return {k: v for k, v in e.items() if k not in ("cpu_s", "wall_s")}

    assert [strip(e) for e in batched] == [strip(e) for e in alone]
    assert {e["stopped_early"] for e in alone} == {None, "dropped"}
    assert any(e["allocation_failures"] for e in alone)


def test_pinv_allocation_and_a_refused_case_in_one_chunk():
    """A chunk mixing batchable cases (pinv allocation: its Python path) and refused ones."""
    sc = scenario("tripod-hold", {"duration": 0.2, "grasp.allocation": "pinv"})
    camp = prepare(sc, 3, ("object.mass=0.02:0.2", "mismatch.mass_fraction=0.0:0.1"))
    cases = list(range(camp.n_cases))
    batched = run_chunk(camp, cases)
    alone = run_chunk(dataclasses.replace(camp, lockstep=False), cases)
    strip = [{k: v for k, v in e.items() if k not in ("cpu_s", "wall_s")} for e in batched]
    assert strip == [{k: v for k, v in e.items() if k not in ("cpu_s", "wall_s")} for e in alone]


def test_not_batchable_scenarios_raise_and_run_alone():
    noisy = scenario("tripod-hold", {"duration": 0.1})
    noisy = dataclasses.replace(noisy, noise=NoiseSpec(snr_db=40.0, signal_power=1e-2, seed=3))
    with pytest.raises(NotBatchableError, match="noise"):
        prepare_run(noisy, True, 0)
    mismatched = scenario("tripod-hold", {"duration": 0.1, "mismatch.mass_fraction": 0.1})
    with pytest.raises(NotBatchableError, match="sensing stage"):
        prepare_run(mismatched, True, 0)
    # the campaign runs them alone: the same entries as without the lockstep
    camp = prepare(noisy, 2, ("object.mass=0.02:0.2",))
    batched = run_chunk(camp, [0, 1])
    alone = run_chunk(dataclasses.replace(camp, lockstep=False), [0, 1])
    assert [e["max_slip_mm"] for e in batched] == [e["max_slip_mm"] for e in alone]
    assert [e["status"] for e in batched] == ["ok", "ok"]
    # and run_scenarios gives Scenario.run's results
    results = run_scenarios([noisy, noisy])
    assert_same_run(noisy.run(), results[0])


def test_shared_hands_are_refused(campaign):
    with reusing_models():  # the same slot twice: one hand for both runs
        runs = [prepare_run(campaign.variant(t), True, 0) for t in range(2)]
    with pytest.raises(NotBatchableError, match="share a hand"):
        LockstepBatch([r.sim for r in runs], runs[0].steps, [r.stop for r in runs])


def test_a_run_that_fails_leaves_the_batch_alone(campaign):
    variants = [campaign.variant(t) for t in (0, 1, 3)]
    with reusing_models(), counting_failures_only():
        runs = [prepare_run(sc, True, p) for p, sc in enumerate(variants)]
        batch = LockstepBatch([r.sim for r in runs], runs[0].steps, [r.stop for r in runs])
        lane = batch.lanes[1]
        before, calls = lane.steps.before, [0]

        def failing(i, out):
            calls[0] += 1
            if i == 100:
                raise SimulationDivergedError(i, i * 1e-3, "a test's failure")
            return before(i, out)

        lane.steps = dataclasses.replace(lane.steps, before=failing)
        got = batch.run()
        assert isinstance(got[1], SimulationDivergedError) and calls[0] == 101
        alone = _runs([variants[0], variants[2]], batched=False)
        assert_same_run(alone[0], runs[0].finished(got[0]))
        assert_same_run(alone[1], runs[2].finished(got[2]))


def test_typed_lists_reference_the_runs_arrays():
    from multifinger.simulation.lockstep import log_torques_all

    tau, log = np.zeros(3), np.zeros((2, 3))
    items = typed_list([(tau, log)], "test")
    tau[:] = (1.0, 2.0, 3.0)  # after the list was built: the kernel must see it
    log_torques_all(1, items, np.ones(1, dtype=np.bool_))
    assert log[1].tolist() == [1.0, 2.0, 3.0] and not log[0].any()
    with pytest.raises(NotBatchableError, match="differ in type"):
        typed_list([(tau, log), (np.zeros(3, dtype=np.int64), log)], "test")


def test_grasp_tuning_scores_in_lockstep_equal_the_runs_alone(monkeypatch):
    """evaluate_objective's grasp individuals (held, dropped, refused) in one batch."""
    from multifinger.tuning import GainSet, TuningObjective, evaluate_objective
    from multifinger.tuning import objective as tuning_objective
    from multifinger.tuning.fitness import GraspFitness

    hold = scenario("tripod-hold", {"duration": 0.4, "contact.friction": 0.35})
    gains = GainSet.create(
        hold,
        ["grasp.kp", "grasp.kv", "grasp.min_normal_force", "grasp.max_normal_force"],
        {"grasp.kp": (1.0, 3000.0), "grasp.kv": (1.0, 300.0)},
    )
    x = np.array(
        [
            [500.0, 50.0, 0.5, 5.0],
            [1500.0, 150.0, 2.0, 8.0],
            [60.0, 5.0, 0.1, 3.0],  # soft: drops
            [500.0, 50.0, 4.0, 3.5],  # refused: min above max
            [2000.0, 10.0, 1.0, 6.0],
        ]
    )
    objective = TuningObjective(gains, GraspFitness())
    batched = evaluate_objective(hold, x, objective)

    def alone(*args, **kwargs):
        raise NotBatchableError("this test's runs alone")

    monkeypatch.setattr(tuning_objective, "prepare_run", alone)
    each = evaluate_objective(hold, x, objective)
    np.testing.assert_allclose(batched[0], each[0], rtol=0.0, atol=TOLERANCE)
    assert batched[1] == each[1]
