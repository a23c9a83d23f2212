"""Resource limits checked before the work starts (issue 16, part 5).

Bad sizes (substeps, random pushes, --fps, population, trials, a grid of
too many points, a log stride) are one line naming the field, its value and
the valid range, exit code 2, nothing written; a run whose logs would not
fit in memory is refused up front with the GB numbers and what to do; and a
run logged every k-th step holds exactly every k-th sample of the full run.
"""

from __future__ import annotations

import logging
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from multifinger import resource_limits
from multifinger.cli import main
from multifinger.exceptions import MemoryLimitError, SpecError
from multifinger.resource_limits import (
    MAX_FPS,
    MAX_POPULATION,
    MAX_RANDOM_PUSHES,
    MAX_SUBSTEPS,
    MAX_TRIALS,
    WARN_TRIALS,
    log_bytes,
)
from multifinger.scenarios import scenario
from multifinger.simulation.result import ARRAY_FIELDS


def builtin_toml(name: str) -> str:
    return (resources.files("multifinger.scenarios") / "data" / f"{name}.toml").read_text()


def scenario_file(tmp_path: Path, name: str, top: str = "", tail: str = "") -> Path:
    """A built-in scenario with ``top`` lines before its first table and ``tail`` appended."""
    text = builtin_toml(name)
    first_table = text.index("\n[") + 1
    path = tmp_path / f"{name}-edited.toml"
    path.write_text(text[:first_table] + top + "\n" + text[first_table:] + "\n" + tail)
    return path


def one_line(capsys, argv: list[str], *needles: str) -> str:
    """In-process CLI: exit 2, one stderr line holding every needle, no stdout."""
    code = main(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert out == ""
    assert len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# ------------------------------------------------------------ scenario fields
@pytest.mark.parametrize(
    ("line", "needles"),
    [
        ("substeps = 0", ["substeps = 0 is invalid", f"[1, {MAX_SUBSTEPS}]"]),
        ("substeps = -3", ["substeps = -3 is invalid", f"[1, {MAX_SUBSTEPS}]"]),
        ("substeps = 1001", ["substeps = 1001 is invalid", f"[1, {MAX_SUBSTEPS}]"]),
        ("substeps = 2.5", ["substeps = 2.5 is invalid", "integer"]),
        ("log_every = 0", ["log_every = 0 is invalid", "integer >= 1"]),
        ("log_every = 100000", ["log_every = 100000 is invalid", "at least two samples"]),
    ],
    ids=[
        "substeps0",
        "substeps_negative",
        "substeps_huge",
        "substeps_float",
        "every0",
        "every_big",
    ],
)
def test_scenario_size_fields_are_one_line(tmp_path, capsys, line, needles) -> None:
    path = scenario_file(tmp_path, "paper-test2", top=line)
    out = tmp_path / "out"
    one_line(capsys, ["simulate", str(path), "--duration", "0.05", "--out", str(out)], *needles)
    assert not out.exists()


@pytest.mark.parametrize(
    ("count", "rule"), [(MAX_RANDOM_PUSHES + 1, f"[1, {MAX_RANDOM_PUSHES}]"), (0, "[1, ")]
)
def test_random_push_count_is_bounded(tmp_path, capsys, count, rule) -> None:
    path = scenario_file(tmp_path, "tripod-hold", tail=f"[random_pushes]\ncount = {count}\n")
    out = tmp_path / "out"
    one_line(capsys, ["simulate", str(path), "--out", str(out)], f"count = {count}", rule)
    assert not out.exists()


def test_substeps_0_in_the_python_api_is_a_field_error_not_a_zero_division() -> None:
    import dataclasses

    from multifinger.simulation import Simulator

    base = scenario("tripod-hold")
    with pytest.raises(SpecError, match=r"^substeps = 0 is invalid: must be an integer in \[1, "):
        dataclasses.replace(base, substeps=0)
    sim, _ = scenario("paper-test2").build()
    with pytest.raises(SpecError, match=rf"substeps = 5000 is invalid: .*\[1, {MAX_SUBSTEPS}\]"):
        Simulator(sim.plant, sim.controller, sim.reference, substeps=5000)


# ------------------------------------------------------------ command-line sizes
@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["simulate", "paper-test2", "--log-every", "0"], ["--log-every", "'0' must be >= 1"]),
        (["view", "paper", "--fps", "1000"], ["--fps", f"(0, {MAX_FPS:g}]"]),
        (["view", "paper", "--fps", "0"], ["--fps", "positive"]),
        (
            ["tune", "--population", str(MAX_POPULATION + 1)],
            ["--population", f"[2, {MAX_POPULATION}]"],
        ),
        (["tune", "--population", "1"], ["--population", "'1' must be >= 2"]),
        (
            ["robustness", "tripod-hold", "--trials", str(MAX_TRIALS + 1)],
            ["--trials", f"[1, {MAX_TRIALS}]"],
        ),
    ],
    ids=["log_every0", "fps_huge", "fps0", "population_huge", "population1", "trials_huge"],
)
def test_command_line_sizes_are_one_line(tmp_path, capsys, argv, needles) -> None:
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_info:  # argparse: one line, exit 2
        main([*argv, "--out", str(out)] if argv[0] != "view" else argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    for needle in needles:
        assert needle in err[0], err[0]
    assert not out.exists()


def test_a_grid_of_too_many_points_is_refused_before_it_runs(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    argv = ["robustness", "tripod-hold", "--grid", "--trials", "1001", "--out", str(out)]
    argv += ["--vary", "contact.friction=0.3:0.9", "--vary", "object.mass=0.02:0.06"]
    one_line(capsys, argv, "--trials = 1001", "1002001 runs", "1001^2 grid points", "1000000")
    assert not out.exists()


def test_a_big_grid_warns_with_its_number_of_trials(caplog) -> None:
    from multifinger.robustness.campaign import prepare

    base = scenario("tripod-hold")
    vary = ["contact.friction=0.3:0.9", "object.mass=0.02:0.06"]
    with caplog.at_level(logging.WARNING, logger="multifinger.robustness.campaign"):
        campaign = prepare(base, 101, vary, grid=True)  # 10201 > WARN_TRIALS
        assert campaign.n_trials == 101**2 > WARN_TRIALS
    assert [r.getMessage() for r in caplog.records] == [
        "tripod-hold: the campaign runs 10201 simulations (101^2 grid points)"
    ]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="multifinger.robustness.campaign"):
        prepare(base, 100, vary, grid=True)  # 10000: not more than WARN_TRIALS
    assert caplog.records == []


def test_population_bound_in_the_python_api(tmp_path) -> None:
    from multifinger.tuning import tune

    with pytest.raises(
        SpecError, match=rf"population = 10001 is invalid: .*\[2, {MAX_POPULATION}\]"
    ):
        tune("paper-test2", population=MAX_POPULATION + 1, generations=1, workers=1)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------ memory
def test_log_bytes_counts_every_series() -> None:
    sc = scenario("tripod-hold", {"duration": 0.1})
    result = sc.run()
    n, nf = result.q.shape[1], result.tip_positions.shape[1]
    sim, _ = sc.build()
    width = len(sim.world.row)
    arrays = sum(getattr(result, name).nbytes for name in ARRAY_FIELDS)
    objects = sum(a.nbytes for a in result.objects.arrays().values())
    estimate = log_bytes(result.n_samples, n, nf, world_width=width)
    # the estimate holds what the result keeps (plus the raw object log it is unpacked from)
    assert arrays + objects <= estimate <= 2.5 * (arrays + objects)


def test_a_run_whose_logs_do_not_fit_is_refused_up_front(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(resource_limits, "available_memory", lambda: 50_000_000)  # 50 MB
    out = tmp_path / "out"
    line = one_line(
        capsys,
        ["simulate", "five-finger-hold", "--duration", "60", "--out", str(out)],
        "GB of memory",
        "GB available",
        "shorter run",
        "--log-every",
    )
    assert not out.exists()
    every = int(line.split("--log-every ")[1].split()[0])  # the advice fits
    sc = scenario("five-finger-hold", {"duration": 60.0, "log_every": every})
    sim, _ = sc.build()
    assert sim.log_bytes(60_001, every) <= resource_limits.MEMORY_FRACTION * 50_000_000
    sim.check_memory(60_001, every)  # no raise
    with pytest.raises(MemoryLimitError) as info:
        sim.check_memory(60_001, 1)
    assert info.value.need == sim.log_bytes(60_001, 1) > info.value.available


def test_a_batch_whose_logs_do_not_fit_is_refused(monkeypatch) -> None:
    from multifinger.simulation import BatchSimulator

    monkeypatch.setattr(resource_limits, "available_memory", lambda: 10_000_000)
    sim, q0 = scenario("paper-test2").build()
    batch = BatchSimulator(sim.plant, sim.controller, sim.reference, sim.contact)
    with pytest.raises(MemoryLimitError, match=r"the logs of the 30 runs need .* GB .*population"):
        batch.run(np.ones((30, 4)), 20.0, q0)


# ------------------------------------------------------------ strided logs
@pytest.mark.parametrize("name", ["paper-test2", "tripod-hold"])
def test_a_strided_log_is_every_kth_sample_of_the_full_run(name, monkeypatch) -> None:
    from multifinger.simulation import simulator as simulator_module

    monkeypatch.setattr(simulator_module, "_STRIDE_CHUNK", 35)  # several chunks
    sc = scenario(name, {"duration": 0.2})
    full = sc.run()
    strided = scenario(name, {"duration": 0.2, "log_every": 7}).run()
    for field in ARRAY_FIELDS:
        np.testing.assert_array_equal(getattr(strided, field), getattr(full, field)[::7])
    if full.objects is not None:
        np.testing.assert_array_equal(strided.objects.position, full.objects.position[::7])
    assert strided.metadata["log_every"] == 7
    assert strided.metadata["duration"] == full.metadata["duration"] == 0.2
    assert strided.n_samples == len(range(0, full.n_samples, 7))


def test_simulate_log_every_writes_the_strided_run(tmp_path, capsys) -> None:
    import json

    out = tmp_path / "out"
    argv = ["simulate", "paper-test2", "--duration", "0.3", "--log-every", "10"]
    assert main([*argv, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["samples"] == 31
    capsys.readouterr()


def test_a_strided_run_that_stops_early_is_a_prefix_of_the_full_one(monkeypatch) -> None:
    import dataclasses

    from multifinger.robustness.paths import set_path
    from multifinger.simulation import simulator as simulator_module

    slippery = set_path(scenario("tripod-hold"), "contact.friction", 0.05)  # drops at once
    full = slippery.run(stop_on_drop=True)
    monkeypatch.setattr(simulator_module, "_STRIDE_CHUNK", 100)
    strided = dataclasses.replace(slippery, log_every=5).run(stop_on_drop=True)
    stop, stop_full = strided.stopped_early, full.stopped_early
    assert stop is not None and stop_full is not None
    assert stop["detected_time"] == stop_full["detected_time"]
    assert stop["requested_duration"] == stop_full["requested_duration"] == slippery.duration
    assert stop["time"] <= stop_full["time"]  # it ends with its chunk's check block
    k = strided.n_samples
    assert 0 < k < full.n_samples
    for field in ARRAY_FIELDS:
        np.testing.assert_array_equal(getattr(strided, field), getattr(full, field)[::5][:k])
    np.testing.assert_array_equal(strided.objects.position, full.objects.position[::5][:k])


def test_a_campaign_whose_runs_do_not_fit_is_refused_before_it_starts(
    tmp_path, capsys, monkeypatch
) -> None:
    monkeypatch.setattr(resource_limits, "available_memory", lambda: 5_000_000)  # 5 MB
    out = tmp_path / "out"
    argv = ["robustness", "tripod-hold", "--trials", "4", "--workers", "2", "--out", str(out)]
    one_line(capsys, argv, "the logs of 2 runs at once need", "GB available", "--workers")
    assert not out.exists()
