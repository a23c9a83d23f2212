"""Early stop (simulation/stop_condition.py): honest truncation, same drop verdict."""

from __future__ import annotations

import numpy as np
import pytest

from multifinger.exceptions import ArgumentError, SpecError
from multifinger.robustness import set_path
from multifinger.scenarios import scenario
from multifinger.simulation import ObjectDropped, SimulationResult
from multifinger.simulation.driver import CHECK_EVERY
from multifinger.simulation.result import ARRAY_FIELDS
from multifinger.simulation.stop_condition import DROP_DISTANCE

SERIES = ARRAY_FIELDS  # every array series of a result


@pytest.fixture(scope="module")
def slipping():
    """tripod-hold with the plant's mu at 0.3 (the controller believes 0.6): it drops."""
    return set_path(scenario("tripod-hold", {"duration": 0.6}), "contact.friction", 0.3)


@pytest.fixture(scope="module")
def full_and_stopped(slipping):
    return slipping.run(), slipping.run(stop_on_drop=True)


def test_a_stopped_run_is_the_first_samples_of_the_full_run(full_and_stopped) -> None:
    full, stopped = full_and_stopped
    k = stopped.n_samples
    assert 1 < k < full.n_samples
    for name in SERIES:
        assert np.array_equal(getattr(stopped, name), getattr(full, name)[:k]), name
    for name in ("position", "quaternion", "velocity", "contact_depth", "slip_velocity"):
        assert np.array_equal(getattr(stopped.objects, name), getattr(full.objects, name)[:k])
    assert stopped.tau_command is not None
    assert np.array_equal(stopped.tau_command, full.tau_command[:k])


def test_the_stop_is_where_the_full_run_first_leaves_the_drop_distance(
    slipping, full_and_stopped
) -> None:
    full, stopped = full_and_stopped
    # independent of the stop's own code: the full run's distances, by hand
    target = slipping.object_target()
    p_d = np.array([target.sample(np.array([t]))[0][0] for t in full.t])
    distance = np.sqrt(((full.objects.position - p_d) ** 2).sum(axis=1))
    first = int(np.argmax(distance > DROP_DISTANCE))
    assert distance[first] > DROP_DISTANCE and (distance[:first] <= DROP_DISTANCE).all()
    info = stopped.stopped_early
    assert info["reason"] == "dropped" and info["distance_m"] == DROP_DISTANCE
    assert info["detected_time"] == pytest.approx(full.t[first], abs=1e-12)
    # it ends with the check block the drop was found in: at most CHECK_EVERY steps later
    assert info["time"] == stopped.t[-1]
    assert 0 <= round((info["time"] - info["detected_time"]) / 1e-3) <= CHECK_EVERY
    assert info["requested_duration"] == 0.6
    assert stopped.metadata["duration"] == pytest.approx(stopped.t[-1])
    assert full.stopped_early is None and full.metadata["duration"] == 0.6


def test_the_summary_says_it_stopped_and_keeps_the_verdict(slipping, full_and_stopped) -> None:
    full, stopped = full_and_stopped
    s_full, s_stop = slipping.summary(full), slipping.summary(stopped)
    assert "stopped_early" not in s_full
    assert s_stop["stopped_early"]["reason"] == "dropped"
    assert s_full["object"]["dropped"] and s_stop["object"]["dropped"]
    # the maxima cover the samples simulated: the stopped run's are not larger
    err_stop = s_stop["object"]["max_position_error_mm"]
    assert DROP_DISTANCE * 1e3 < err_stop <= s_full["object"]["max_position_error_mm"]


def test_a_held_run_is_unchanged_by_the_stop_condition() -> None:
    sc = scenario("tripod-hold", {"duration": 0.3})
    plain, guarded = sc.run(), sc.run(stop_on_drop=True)
    assert guarded.stopped_early is None
    for name in SERIES:
        assert np.array_equal(getattr(guarded, name), getattr(plain, name)), name
    assert guarded.objects == plain.objects
    assert untimed(guarded.metadata) == untimed(plain.metadata)
    assert untimed(sc.summary(guarded)) == untimed(sc.summary(plain))


def untimed(d: dict) -> dict:
    """A metadata or summary dict without the solve-time percentiles (wall-clock)."""
    alloc = {k: v for k, v in d["allocation"].items() if not k.startswith("solve_us")}
    return {**d, "allocation": alloc}


def test_the_stop_survives_saving(tmp_path, full_and_stopped) -> None:
    _, stopped = full_and_stopped
    loaded = SimulationResult.load_npz(stopped.save_npz(tmp_path / "run.npz"))
    assert loaded.stopped_early == stopped.stopped_early
    assert loaded.n_samples == stopped.n_samples


def test_a_stopped_record_leaves_the_loop_where_it_stopped(slipping) -> None:
    sim, q0 = slipping.build()
    sim.reset(q0)
    result = sim.record(600, stop_when=ObjectDropped(slipping.object_target()))
    k = result.n_samples
    assert k < 600 and sim.state.step == k
    assert result.stopped_early["requested_duration"] == pytest.approx(599 * 1e-3)  # 600 samples
    # and it continues from there without repeating a sample
    more = sim.record(10)
    assert more.t[0] == pytest.approx(k * 1e-3)


def test_bad_stop_conditions_are_refused(slipping) -> None:
    sim, q0 = slipping.build()
    with pytest.raises(ArgumentError, match=r"stop_when = 'dropped' is invalid: must be None or"):
        sim.run(0.1, q0, stop_when="dropped")  # type: ignore[arg-type]
    with pytest.raises(SpecError, match=r"distance = -0.01 is invalid: must be > 0 \[m\]"):
        ObjectDropped(slipping.object_target(), -0.01)
    fixed = scenario("paper-test2")
    with pytest.raises(SpecError, match=r"stop_on_drop = True is invalid: needs an \[object\]"):
        fixed.run(stop_on_drop=True)
    with pytest.raises(SpecError, match=r"stop_on_drop = 'yes' is invalid: must be true or false"):
        fixed.run(stop_on_drop="yes")  # type: ignore[arg-type]
    plain_sim, plain_q0 = fixed.build()
    with pytest.raises(ArgumentError, match=r"stop_when = 'ObjectDropped' .* needs a free object"):
        plain_sim.run(0.1, plain_q0, stop_when=ObjectDropped(slipping.object_target()))
