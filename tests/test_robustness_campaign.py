"""Robustness campaigns: field paths, sampling, runners, resume, statistics, CLI."""

from __future__ import annotations

import copy
import json
import math
import os
import re
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from multifinger.cli import main
from multifinger.control import NO_IMPEDANCE, ImpedanceGains
from multifinger.exceptions import CampaignError, FieldPathError, SpecError
from multifinger.lifecycle import child_command
from multifinger.robustness import (
    Variation,
    campaign_document,
    comparison_rows,
    format_table,
    get_path,
    prepare,
    resolve_key,
    run_campaign,
    set_path,
    wilson_interval,
)
from multifinger.robustness.campaign import CHECKPOINT_NAME
from multifinger.robustness.paths import seed_paths
from multifinger.robustness.report import Z95, campaign_csv, summarize
from multifinger.scenarios import NoiseSpec, scenario

ROOT = Path(__file__).resolve().parents[1]
SHORT = 0.3  # [s] simulated per run
VARY = ("contact.friction=0.2:0.9", "object.mass=0.02:0.2")


@pytest.fixture(scope="module")
def tripod():
    return scenario("tripod-hold", {"duration": SHORT})


def comparable(doc: dict) -> dict:
    """campaign.json without what depends on how it ran (wall times, runner)."""
    doc = copy.deepcopy(doc)
    doc.pop("execution")
    for e in doc["trials"]:
        assert e.pop("wall_s") > 0 and e.pop("cpu_s") > 0
    return doc


def small(tripod, trials=3, **kw):
    return prepare(tripod, trials, VARY, seed=7, compare="allocation=qp,pinv", **kw)


# --------------------------------------------------------------------------- dotted paths


def test_set_path_replaces_nested_frozen_fields_and_leaves_the_original(tripod) -> None:
    varied = set_path(tripod, "contact.friction", 0.3)
    assert varied.contact.friction == 0.3 and tripod.contact.friction == 0.8
    assert varied.grasp == tripod.grasp and varied.object == tripod.object
    pushed = set_path(tripod, "disturbance[0].force[0]", 1.5)
    assert pushed.disturbance[0].force == (1.5, 0.0, 0.0)
    assert tripod.disturbance[0].force == (0.3, 0.0, 0.0)
    assert get_path(pushed, "disturbance[-1].force[0]") == 1.5
    assert set_path(tripod, "duration", 0.2).duration == 0.2
    assert resolve_key(tripod, "allocation") == "grasp.allocation"
    assert resolve_key(tripod, "mass") == "object.mass"
    assert resolve_key(tripod, "contact.friction") == "contact.friction"


@pytest.mark.parametrize(
    ("key", "match"),
    [
        (
            "contact.frictoin",
            r"contact \(CoulombContactSpec\) has no field 'frictoin'; valid: .*"
            r"friction",
        ),
        ("noise.seed", r"noise is not set in this scenario \(no \[noise\] section\)"),
        ("object.mass.x", r"object.mass is a value, not a section"),
        ("disturbance[3].start", r"disturbance has 1 entries, there is no \[3\]"),
        ("friction", r"friction: is ambiguous.*valid: contact.friction, grasp.friction"),
        ("frobnicate", r"frobnicate: is not a field of the scenario; valid: .*object.mass"),
        ("contact..friction", r"'' is not a field name"),
    ],
)
def test_a_path_that_names_no_field_says_which_fields_exist(tripod, key, match) -> None:
    with pytest.raises(FieldPathError, match=match):
        resolve_key(tripod, key)


def test_set_path_runs_the_dataclasses_own_checks_and_names_the_full_path(tripod) -> None:
    with pytest.raises(SpecError, match=r"^contact.friction = -1.0 is invalid: must be >= 0"):
        set_path(tripod, "contact.friction", -1.0)
    with pytest.raises(SpecError, match=r"^grasp.allocation = 'lp' is invalid: must be one of"):
        set_path(tripod, "grasp.allocation", "lp")
    with pytest.raises(SpecError, match=r"^duration = -1.0 is invalid"):
        set_path(tripod, "duration", -1.0)
    with pytest.raises(FieldPathError, match=r"contact \(CoulombContactSpec\) has no field 'mu'"):
        set_path(tripod, "contact.mu", 0.5)


# --------------------------------------------------------------------------- sampling


def test_each_trial_draws_from_its_own_generator(tripod) -> None:
    c = prepare(tripod, 50, VARY, seed=3)
    forward = [c.params(i) for i in range(50)]
    backward = [c.params(i) for i in reversed(range(50))][::-1]
    assert forward == backward  # independent of order and of which trials ran before
    assert c.params(10) == prepare(tripod, 1000, VARY, seed=3).params(10)  # nor of N
    friction = np.array([p["contact.friction"] for p in forward])
    assert friction.min() >= 0.2 and friction.max() <= 0.9 and len(set(friction)) == 50
    assert forward != [prepare(tripod, 50, VARY, seed=4).params(i) for i in range(50)]


def test_a_grid_has_n_points_per_key(tripod) -> None:
    c = prepare(tripod, 3, VARY, grid=True)
    assert c.n_trials == 9
    points = [(p["contact.friction"], p["object.mass"]) for p in map(c.params, range(9))]
    f, m = np.linspace(0.2, 0.9, 3), np.linspace(0.02, 0.2, 3)
    assert points == [(a, b) for a in f for b in m]
    facets = prepare(tripod, 3, ["grasp.facets=4:9"])
    assert all(isinstance(facets.params(i)["grasp.facets"], int) for i in range(3))


def test_the_scenarios_own_seeds_change_per_trial_and_not_per_setting(tripod) -> None:
    noisy = set_path(tripod, "noise", NoiseSpec(snr_db=30.0, signal_power=1e-2, seed=5))
    assert seed_paths(noisy) == ["noise.seed"]
    c = prepare(noisy, 4, VARY, compare="allocation=qp,pinv")
    seeds = [c.variant(*c.case(k)).noise.seed for k in range(c.n_cases)]
    assert seeds[0::2] == seeds[1::2]  # the same trial under both settings
    assert len(set(seeds[0::2])) == 4
    assert prepare(noisy, 4, VARY, reseed=False).variant(0).noise.seed == 5


def test_variations_are_checked_up_front(tripod) -> None:
    with pytest.raises(SpecError, match=r"--vary contact.friction .*needs LOW < HIGH"):
        prepare(tripod, 3, ["contact.friction=0.9:0.2"])
    with pytest.raises(SpecError, match=r"must be KEY=LOW:HIGH"):
        prepare(tripod, 3, ["contact.friction"])
    with pytest.raises(FieldPathError, match=r"--vary grasp.allocation: holds 'qp', not a num"):
        prepare(tripod, 3, ["allocation=0:1"])
    with pytest.raises(SpecError, match=r"--compare.*grasp.allocation = 'lp' is invalid"):
        prepare(tripod, 3, compare="allocation=qp,lp")
    with pytest.raises(SpecError, match=r"has no \[object\]"):
        prepare(scenario("paper-test2"), 3)
    with pytest.raises(SpecError, match=r"SCENARIO = 'tripod-hold' .* has no \[grasp\]: a rob"):
        prepare(set_path(tripod, "grasp", None), 3)
    assert Variation.parse("object.mass=0.02:0.2") == Variation("object.mass", 0.02, 0.2)


# --------------------------------------------------------------------------- runs


def test_refused_variants_are_recorded_not_raised(tripod) -> None:
    c = prepare(tripod, 6, ["object.mass=-0.2:0.2"], seed=2)
    result = run_campaign(c, chunk_size=2)
    for e in result.entries:
        mass = e["params"]["object.mass"]
        if mass < 1e-5:
            assert e["status"] == "error" and not e["success"]
            assert e["error"].startswith(f"object.mass = {mass!r} is invalid")
            assert e["dropped"] is None and e["max_position_error_mm"] is None
        elif mass < 0.03:  # too light for 1000 N/m at 1 kHz: the substeps are chosen, it runs
            assert e["status"] == "ok" and isinstance(e["dropped"], bool), e
        elif mass > 0.05:  # heavy enough for the contact stiffness: runs
            assert e["status"] == "ok" and isinstance(e["dropped"], bool), e
    masses = sorted(round(e["params"]["object.mass"], 3) for e in result.entries)
    assert masses == [-0.095, -0.059, 0.007, 0.128, 0.14, 0.158]  # all three kinds
    assert {e["status"] for e in result.entries} == {"ok", "error"}
    s = summarize(result.entries)
    assert s["error"] == sum(e["status"] == "error" for e in result.entries)
    assert s["errors"][0]["cases"] >= 1


@pytest.mark.slow
def test_early_stop_keeps_every_verdict_and_cuts_only_dropped_runs() -> None:
    sc = scenario("tripod-hold", {"duration": 0.8})
    vary = ["contact.friction=0.2:0.9", "object.mass=0.04:0.2"]
    # serial: the runner does not change a run (test_serial_workers_and_chunking_...), and
    # beside the suite's other worker a pool of 2 only added its start-up
    fast = run_campaign(prepare(sc, 10, vary, seed=3, compare="allocation=qp,pinv"))
    slow = run_campaign(
        prepare(sc, 10, vary, seed=3, compare="allocation=qp,pinv", early_stop=False)
    )
    stopped = 0
    for a, b in zip(fast.entries, slow.entries, strict=True):
        assert (a["case"], a["params"], a["status"]) == (b["case"], b["params"], b["status"])
        assert (a["dropped"], a["success"]) == (b["dropped"], b["success"]), a
        assert b["stopped_early"] is None
        if a["status"] != "ok":
            continue
        if a["stopped_early"] is None:  # ran the whole duration: every metric is the same
            assert a["simulated_s"] == b["simulated_s"] == pytest.approx(0.8)
            for m in ("max_position_error_mm", "max_slip_mm", "min_friction_margin"):
                assert a[m] == b[m], (a, m)
        else:
            stopped += 1
            assert a["stopped_early"] == "dropped" and a["dropped"]
            assert a["simulated_s"] < 0.8
            assert 30.0 < a["max_position_error_mm"] <= b["max_position_error_mm"]
    held = sum(e["success"] for e in fast.entries)
    assert stopped >= 3 and held >= 3  # both kinds are in the set
    assert summarize(fast.entries)["stopped_early"] == stopped
    assert summarize(fast.entries)["success_rate"] == summarize(slow.entries)["success_rate"]
    assert fast.campaign.config()["early_stop"] and not slow.campaign.config()["early_stop"]


def test_serial_workers_and_chunking_give_identical_campaigns(tripod) -> None:
    c = small(tripod)
    serial = campaign_document(run_campaign(c))
    pooled = campaign_document(run_campaign(c, workers=2, chunk_size=1))
    assert pooled["execution"]["runner"] == {"kind": "processes", "workers": 2}
    assert comparable(serial) == comparable(pooled)
    assert json.dumps(comparable(serial)) == json.dumps(comparable(pooled))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def dask_cluster():
    """A real ``dask scheduler`` and ``dask worker`` on 127.0.0.1 (dying with this process)."""
    distributed = pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
    }
    common = ["--no-dashboard"]
    procs = [
        subprocess.Popen(
            child_command(
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                *common,
            ),
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    raise RuntimeError("the dask scheduler did not start") from None
                time.sleep(0.2)
        procs.append(
            subprocess.Popen(
                child_command(
                    "distributed.cli.dask_worker",
                    address,
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "2",
                    "--no-nanny",
                    *common,
                ),
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        with distributed.Client(address, timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
        yield address
    finally:  # a test cluster: killed, not shut down gracefully (that took 20 s)
        for p in reversed(procs):
            p.kill()
        for p in reversed(procs):
            p.wait(timeout=20)


@pytest.mark.slow
def test_a_dask_cluster_gives_the_serial_campaign(tripod, dask_cluster) -> None:
    c = small(tripod)
    serial = campaign_document(run_campaign(c))
    dask = campaign_document(run_campaign(c, scheduler=dask_cluster, chunk_size=2))
    assert dask["execution"]["runner"]["kind"] == "dask"
    assert comparable(serial) == comparable(dask)


def test_an_interrupted_campaign_resumes_to_the_uninterrupted_result(tripod, tmp_path) -> None:
    c = small(tripod)
    tmp_path = tmp_path / "new" / "checkpoint"  # created on the first write
    whole = campaign_document(run_campaign(c))
    calls = []

    def stop_after_two_chunks(done: int, total: int) -> None:
        calls.append(done)
        if len(calls) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(c, chunk_size=2, checkpoint=tmp_path, on_chunk=stop_after_two_chunks)
    saved = json.loads((tmp_path / CHECKPOINT_NAME).read_text())
    assert sorted(map(int, saved["entries"])) == [0, 1, 2, 3]
    with pytest.raises(CampaignError, match=r"already holds a checkpoint.*--resume"):
        run_campaign(c, checkpoint=tmp_path)
    with pytest.raises(CampaignError, match=r"written for another campaign \(different seed"):
        run_campaign(
            prepare(tripod, 3, VARY, seed=8, compare="allocation=qp,pinv"),
            checkpoint=tmp_path,
            resume=True,
        )
    resumed = run_campaign(c, chunk_size=3, checkpoint=tmp_path, resume=True)
    assert resumed.resumed == 4
    assert comparable(campaign_document(resumed)) == comparable(whole)
    with pytest.raises(CampaignError, match=r"no checkpoint to resume"):
        run_campaign(c, checkpoint=tmp_path / "none", resume=True)
    (tmp_path / "bad").mkdir(parents=True)
    (tmp_path / "bad" / CHECKPOINT_NAME).write_text("{not json")
    with pytest.raises(CampaignError, match=r"not a readable campaign checkpoint"):
        run_campaign(c, checkpoint=tmp_path / "bad", resume=True)


# --------------------------------------------------------------------------- statistics


def test_the_wilson_interval_matches_its_closed_forms() -> None:
    z2 = Z95**2
    for n in (1, 7, 50, 1000):
        assert wilson_interval(0, n) == (0.0, pytest.approx(z2 / (n + z2)))
        assert wilson_interval(n, n) == (pytest.approx(n / (n + z2)), 1.0)
    # s = n/2: centred on 1/2, half-width z / (2 sqrt(n + z^2))
    lo, hi = wilson_interval(25, 50)
    half = Z95 / (2 * math.sqrt(50 + z2))
    assert (lo, hi) == (pytest.approx(0.5 - half), pytest.approx(0.5 + half))
    # its bounds are the roots of (p - p_hat)^2 = z^2 p (1 - p) / n
    for s, n in ((3, 10), (97, 100), (412, 1000)):
        for p in wilson_interval(s, n):
            assert (p - s / n) ** 2 == pytest.approx(z2 * p * (1 - p) / n)
    stats = pytest.importorskip("scipy.stats")
    ci = stats.binomtest(17, 40).proportion_ci(0.95, method="wilson")
    assert wilson_interval(17, 40) == (pytest.approx(ci.low), pytest.approx(ci.high))
    assert wilson_interval(0, 0) == (0.0, 1.0)
    with pytest.raises(ValueError, match=r"successes = 5 must be in \[0, n = 4\]"):
        wilson_interval(5, 4)


def test_the_compare_table_puts_the_same_trials_side_by_side(tripod) -> None:
    c = small(tripod)
    result = run_campaign(c)
    assert [e["setting"] for e in result.entries] == ["qp", "pinv"] * 3
    for qp, pinv in zip(result.entries[0::2], result.entries[1::2]):
        assert qp["params"] == pinv["params"] and qp["trial"] == pinv["trial"]
    rows = comparison_rows(result)
    assert [r["setting"] for r in rows] == ["qp", "pinv"]
    for r in rows:
        mine = [e for e in result.entries if e["setting"] == r["setting"]]
        assert r["cases"] == 3
        assert r["successes"] == sum(e["success"] for e in mine)
        errors = [e["max_position_error_mm"] for e in mine if e["status"] == "ok"]
        assert r["median_max_position_error_mm"] == pytest.approx(float(np.median(errors)))
        held = [e["max_position_error_mm"] for e in mine if e["success"]]
        want = float(np.median(held)) if held else None
        assert r["median_max_position_error_mm_held"] == pytest.approx(want)
    table = format_table(rows, "grasp.allocation").splitlines()
    assert table[0].startswith("| grasp.allocation | cases | success | 95 % CI")
    assert table[2].startswith("| qp | 3 | ") and table[3].startswith("| pinv | 3 | ")
    doc = campaign_document(result)
    assert doc["compare"]["table"] == rows
    assert doc["summary"]["cases"] == 6


IMPEDANCE_ON = "{kf1 = 0.005, kf2 = 0, kp = 100, kv = 1}"
IMPEDANCE_OFF = "{kf1 = 0, kf2 = 0, kp = 0, kv = 0}"


def test_several_compares_run_every_trial_under_each_combination(tripod) -> None:
    c = prepare(
        tripod,
        2,
        VARY,
        seed=7,
        compare=[f"impedance={IMPEDANCE_OFF},{IMPEDANCE_ON}", "allocation=qp,pinv"],
    )
    assert c.compare_keys == ("impedance", "grasp.allocation") and c.n_cases == 8
    off, on = "{kf1 = 0, kf2 = 0, kp = 0, kv = 0}", "{kf1 = 0.005, kf2 = 0, kp = 100, kv = 1}"
    assert c.settings == (
        {"impedance": off, "grasp.allocation": "qp"},
        {"impedance": off, "grasp.allocation": "pinv"},
        {"impedance": on, "grasp.allocation": "qp"},
        {"impedance": on, "grasp.allocation": "pinv"},
    )
    # each case's scenario holds its setting, built as the [impedance] table of a file would be
    want_on = ImpedanceGains(kf1=0.005, kf2=0.0, kp=100.0, kv=1.0)
    for case in range(c.n_cases):
        trial, setting = c.case(case)
        sc = c.variant(trial, setting)
        assert sc.grasp.allocation == setting["grasp.allocation"]
        assert sc.impedance == (want_on if setting["impedance"] == on else NO_IMPEDANCE)
        assert sc.contact.friction == c.params(trial)["contact.friction"]
    result = run_campaign(c)
    for trial in range(2):  # the same values under all four settings
        mine = [e for e in result.entries if e["trial"] == trial]
        assert [e["setting"] for e in mine] == list(c.settings)
        assert len({json.dumps(e["params"]) for e in mine}) == 1
    rows = comparison_rows(result)
    assert [r["setting"] for r in rows] == list(c.settings)
    assert all(r["cases"] == 2 for r in rows)
    table = format_table(rows, c.compare_keys).splitlines()
    assert table[0].startswith("| impedance | grasp.allocation | cases | success |")
    assert table[1] == "|" + "---|" * 11
    assert table[4].startswith(f"| {on} | qp | 2 | ")
    doc = campaign_document(result)
    assert doc["compare"]["keys"] == ["impedance", "grasp.allocation"]
    assert doc["config"]["compare"][0]["values"] == [off, on]
    assert "values_sha256" in doc["config"]["compare"][0]
    assert doc["config"]["compare"][1] == {"key": "grasp.allocation", "values": ["qp", "pinv"]}
    head = campaign_csv(result).splitlines()[0]
    assert head.startswith("case,trial,impedance,grasp.allocation,contact.friction,")


def test_a_compared_section_the_scenario_lacks_gets_per_trial_seeds(tripod) -> None:
    assert tripod.sensors is None
    c = prepare(tripod, 3, seed=1, compare="sensors=none,{force_dropout = 0.3}")
    assert c.settings == (None, "{force_dropout = 0.3}")
    assert "sensors.seed" in c.seeds
    seeds = set()
    for trial in range(3):
        assert c.variant(trial, None).sensors is None
        faulty = c.variant(trial, "{force_dropout = 0.3}").sensors
        assert faulty.force_dropout == 0.3 and faulty.force_bias == (0.0, 0.0, 0.0)
        assert faulty.seed == c.trial_seeds(trial)["sensors.seed"]
        seeds.add(faulty.seed)
    assert len(seeds) == 3


@pytest.mark.parametrize(
    ("compare", "error", "match"),
    [
        (
            ["impedance={kf1 = 1}"],
            SpecError,
            r"--compare impedance.kf2 = '<missing>' is invalid: this key is required",
        ),
        (
            ["impedance={kf1 = 1, kf2 = 0, kp = 0, kv = 0, kx = 2}"],
            SpecError,
            r"--compare impedance.kx = 2 is invalid: unknown key; valid keys: kf1, kf2, kp, kv",
        ),
        (
            ["impedance.kp={kp = 1}"],
            SpecError,
            r"--compare impedance.kp = '\{kp = 1\}' is invalid: an inline table sets a whole "
            r"top-level section",
        ),
        (["impedance={kp = }"], SpecError, r"must be a TOML inline table"),
        (["allocation=qp", "allocation=pinv"], SpecError, r"--compare = 'grasp.allocation' is "),
        (["allocation={qp"], SpecError, r"must be KEY=A,B,\.\.\. e.g. allocation=qp,pinv"),
        (["friction=0.5,0.6"], FieldPathError, r"--compare friction: is ambiguous"),
    ],
)
def test_bad_compares_are_refused_naming_the_option(tripod, compare, error, match) -> None:
    with pytest.raises(error, match=match):
        prepare(tripod, 2, compare=compare)


# --------------------------------------------------------------------------- CLI


def run_cli(capsys, argv):
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (
            ["--vary", "contact.frictoin=0.2:0.9"],
            r"--vary contact.frictoin: contact .*has no "
            r"field 'frictoin'; valid: .*friction",
        ),
        (
            ["--vary", "contact.friction=0.9:0.2"],
            r"--vary contact.friction = '0.9:0.2' is "
            r"invalid: needs LOW < HIGH",
        ),
        (["--vary", "contact.friction=a:b"], r"LOW and HIGH must be numbers"),
        (["--trials", "0"], r"argument --trials: '0' must be >= 1"),
        (["--compare", "allocation=qp,lp"], r"grasp.allocation = 'lp' is invalid"),
        (["--resume"], r"--resume needs --checkpoint DIR"),
    ],
)
def test_cli_errors_are_one_line_and_leave_no_files(capsys, tmp_path, extra, match) -> None:
    out = tmp_path / "out"
    argv = ["robustness", "tripod-hold", "--trials", "2", "--duration", "0.3", "--out", str(out)]
    code, stdout, err = run_cli(capsys, [*argv, "--workers", "1", "--quiet", *extra])
    assert code == 2 and stdout == ""
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re.search(match, err), err
    assert not out.exists()


@pytest.mark.slow
def test_cli_error_from_a_real_process(tmp_path) -> None:
    from conftest import cli_error_line

    line = cli_error_line(
        ["robustness", "tripod-hold", "--trials", "2", "--vary", "mu=0:1", "--out", "o"], tmp_path
    )
    assert line.startswith("multifinger robustness: error: --vary mu: is not a field")
    assert not (tmp_path / "o").exists()


def test_cli_writes_the_campaign_and_prints_the_table(capsys, tmp_path) -> None:
    out = tmp_path / "out"
    argv = ["robustness", "tripod-hold", "--trials", "2", "--duration", "0.3", "--seed", "7"]
    argv += ["--vary", VARY[0], "--vary", VARY[1], "--compare", "allocation=qp,pinv"]
    code, stdout, err = run_cli(capsys, [*argv, "--workers", "1", "--quiet", "--out", str(out)])
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == [
        "campaign.csv",
        "campaign.json",
        "success_heatmap.png",
        "success_vs_contact_friction.png",
        "success_vs_object_mass.png",
    ]
    doc = json.loads((out / "campaign.json").read_text())
    assert doc["config"]["vary"][1]["key"] == "object.mass"
    assert len(doc["trials"]) == 4
    rows = (out / "campaign.csv").read_text().splitlines()
    assert rows[0].startswith("case,trial,grasp.allocation,contact.friction,object.mass,status")
    assert len(rows) == 5
    assert stdout.splitlines()[0].startswith("| grasp.allocation | cases |")
    assert "runs held the object" in stdout.splitlines()[-1]
    # the same campaign from the library
    lib = run_campaign(
        prepare(
            scenario("tripod-hold", {"duration": 0.3}),
            2,
            VARY,
            seed=7,
            compare="allocation=qp,pinv",
        )
    )
    assert comparable(campaign_document(lib)) == comparable(doc)


def test_cli_takes_several_compares_and_a_section_table(capsys, tmp_path) -> None:
    out = tmp_path / "out"
    argv = ["robustness", "tripod-hold", "--trials", "1", "--duration", "0.2", "--quiet"]
    argv += ["--compare", f"impedance={IMPEDANCE_OFF},{IMPEDANCE_ON}"]
    argv += ["--compare", "allocation=qp,pinv", "--workers", "1", "--out", str(out)]
    code, stdout, err = run_cli(capsys, argv)
    assert code == 0, err
    lines = stdout.splitlines()
    assert lines[0].startswith("| impedance | grasp.allocation | cases |")
    assert len([x for x in lines if x.startswith("| {kf1")]) == 4
    rows = (out / "campaign.csv").read_text().splitlines()
    assert rows[0].startswith("case,trial,impedance,grasp.allocation,status")
    assert rows[3].startswith('2,0,"{kf1 = 0.005, kf2 = 0, kp = 100, kv = 1}",qp,ok')


def test_a_setting_is_found_by_its_label_not_by_equality(tripod) -> None:
    """Labels 1 and True are distinct (by repr) though 1 == True: each picks its own value."""
    from multifinger.robustness import Comparison

    c = prepare(tripod, 1, compare=Comparison("contact.friction", (0.5, 0.9), labels=(1, True)))
    assert c.settings == (1, True)
    assert c.variant(0, 1).contact.friction == 0.5
    assert c.variant(0, True).contact.friction == 0.9
    with pytest.raises(SpecError, match="setting"):
        c.variant(0, "0.7")


# --------------------------------------------------------------------------- figures
def _synthetic_result(tripod, trials: int = 150):
    """A campaign result without running it: success iff mu > 0.5 and mass < 0.15 kg."""
    from multifinger.robustness import CampaignResult

    campaign = prepare(tripod, trials, VARY, seed=7, compare="allocation=qp,pinv")
    entries = []
    for c in range(campaign.n_cases):
        trial, setting = campaign.case(c)
        p = campaign.params(trial)
        ok = p["contact.friction"] > 0.5 and (setting == "qp" or p["object.mass"] < 0.15)
        entries.append(
            {
                "case": c,
                "trial": trial,
                "setting": setting,
                "params": p,
                "status": "ok",
                "success": bool(ok),
            }
        )
    return CampaignResult(campaign, entries, 0.0)


@pytest.mark.parametrize("seed", range(6))
def test_count_bins_hold_the_minimum(seed) -> None:
    from multifinger.robustness.report import MIN_BIN_RUNS, count_bins

    rng = np.random.default_rng(seed)
    n = int(rng.integers(10, 400))
    values = rng.uniform(0.2, 0.9, n)
    if seed % 2:  # ties: a grid of points, each repeated
        values = np.repeat(np.linspace(0.2, 0.9, int(rng.integers(2, 12))), max(1, n // 11))
    edges = count_bins(values, 0.2, 0.9)
    counts = np.histogram(values, bins=edges)[0]
    assert counts.sum() == values.size  # every value in a bin
    assert counts.min() >= MIN_BIN_RUNS, (counts, edges)
    assert len(counts) <= 10 and np.all(np.diff(edges) > 0)
    assert edges[0] == 0.2 and edges[-1] == 0.9
    for e in edges[1:-1]:  # no edge splits equal values
        assert not np.any(values == e)
    if values.size >= 2 * MIN_BIN_RUNS and np.unique(values).size >= 2 * values.size / 10:
        assert len(counts) >= 2  # enough distinct draws give several bins


def test_count_bins_of_few_runs_is_one_bin() -> None:
    from multifinger.robustness.report import count_bins

    assert count_bins([0.3, 0.5, 0.4], 0.2, 0.9).tolist() == [0.2, 0.9]
    assert count_bins([], 0.2, 0.9).tolist() == [0.2, 0.9]


def test_field_units_come_from_the_docstrings(tripod) -> None:
    from multifinger.robustness.paths import axis_label, field_unit

    assert field_unit(tripod, "object.mass") == "kg"
    assert field_unit(tripod, "contact.stiffness") == "N/m"
    assert field_unit(tripod, "contact.damping") == "N s/m"
    assert field_unit(tripod, "contact.friction") == "-"  # a coefficient; not "[grasp]"
    assert field_unit(tripod, "grasp.facets") == "-"  # an integer
    assert field_unit(tripod, "disturbance[0].force[0]") == "N"
    assert field_unit(tripod, "grasp.kp") == "1/s^2"
    assert axis_label(tripod, "object.mass") == "object.mass [kg]"
    with pytest.raises(FieldPathError, match="no field 'nope'"):
        field_unit(tripod, "object.nope")


def test_campaign_figures_bins_units_and_wilson_points(tripod) -> None:
    import matplotlib.pyplot as plt
    from scipy.stats import binomtest

    from multifinger.robustness.report import MIN_BIN_RUNS, make_figures

    result = _synthetic_result(tripod)
    figs = make_figures(result)
    try:
        assert sorted(figs) == [
            "success_heatmap.png",
            "success_vs_contact_friction.png",
            "success_vs_object_mass.png",
        ]
        for name, key, unit in (
            ("success_vs_contact_friction.png", "contact.friction", "[-]"),
            ("success_vs_object_mass.png", "object.mass", "[kg]"),
        ):
            ax = figs[name].axes[0]
            assert ax.get_xlabel() == f"{key} {unit}"
            assert ax.get_ylabel() == "success rate [%]"
            assert len(ax.containers) == 2  # one series per compared setting
            for container, setting in zip(ax.containers, ("qp", "pinv")):
                line, _, (xbars, ybars) = container.lines
                assert line.get_linestyle() == "None"  # points, not a line through them
                group = [e for e in result.entries if e["setting"] == setting]
                values = np.array([e["params"][key] for e in group])
                ok = np.array([e["success"] for e in group])
                spans = [seg[:, 0] for seg in xbars.get_segments()]  # each bin's extent
                assert len(spans) >= 2
                for (lo, hi), y, seg in zip(spans, line.get_ydata(), ybars.get_segments()):
                    inside = (values >= lo) & (values < hi) | (values == hi)
                    n, s = int(inside.sum()), int(ok[inside].sum())
                    assert n >= MIN_BIN_RUNS
                    assert y == pytest.approx(100 * s / n, abs=1e-9)
                    ci = binomtest(s, n).proportion_ci(0.95, method="wilson")
                    assert sorted(seg[:, 1]) == pytest.approx(
                        [100 * ci.low, 100 * ci.high], abs=1e-6
                    )
                assert sum(
                    int(((values >= lo) & (values < hi) | (values == hi)).sum()) for lo, hi in spans
                ) == len(values)
        heat = figs["success_heatmap.png"]
        panels = [ax for ax in heat.axes if ax.get_label() != "<colorbar>"]
        assert len(panels) == 2
        assert panels[0].get_xlabel() == "contact.friction [-]"
        assert panels[0].get_ylabel() == "object.mass [kg]"
        assert heat.axes[-1].get_ylabel() == "success rate [%]"
        counts = [int(re.search(r"\((\d+)\)", t.get_text()).group(1)) for t in panels[0].texts]
        assert len(counts) >= 4 and sum(counts) == 150
        assert min(counts) >= MIN_BIN_RUNS, counts  # no 3-run cells
    finally:
        plt.close("all")
