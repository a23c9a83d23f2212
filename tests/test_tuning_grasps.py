"""Tuning for grasps: gain sets of dotted fields, [tuning] sections, robustness sets, GA, CLI."""

from __future__ import annotations

import dataclasses
import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from conftest import cli_error_line
from multifinger.cli import main
from multifinger.control import IMPEDANCE_GAIN_NAMES, PAPER_IMPEDANCE_GAINS, ImpedanceGains
from multifinger.exceptions import SpecError
from multifinger.robustness.paths import get_path, set_path
from multifinger.scenarios import loads_scenario, scenario
from multifinger.tuning import (
    CHECKPOINT_NAME,
    PENALTY,
    ContactSafetyFitness,
    ContactSafetyWeights,
    Eq75Fitness,
    GainSet,
    GainSpace,
    GraspFitness,
    TuningObjective,
    evaluate_objective,
    evaluate_population,
    robustness_set,
    tune,
)
from multifinger.tuning import objective as objective_module
from multifinger.tuning.evaluate import run_scored
from multifinger.tuning.fitness import (
    REFUSED_PENALTY,
    ContactTerms,
    contact_safety_score,
    drop_penalty,
    grasp_score,
    unstable_penalty,
)
from multifinger.tuning.ga import read_checkpoint

#: Short grasp runs: 0.4 s holds the sphere (the push comes at 1 s).
SHORT = 0.4
GRASP_BOUNDS = {
    "grasp.kp": (50.0, 2000.0),
    "grasp.kv": (5.0, 200.0),
    "grasp.min_normal_force": (0.1, 3.0),
}


@pytest.fixture(scope="module")
def hold():
    """tripod-hold, short."""
    return dataclasses.replace(scenario("tripod-hold"), duration=SHORT)


@pytest.fixture(scope="module")
def test2():
    return dataclasses.replace(scenario("paper-test2"), duration=0.5)


def _tripod_text() -> str:
    text = (resources.files("multifinger.scenarios") / "data" / "tripod-hold.toml").read_text()
    return text[: text.index("\n# What `multifinger tune")]


# --------------------------------------------------------------------------- gain sets


def test_the_impedance_gains_are_the_default_set_with_their_old_bounds(test2) -> None:
    gs = GainSet.create(test2)
    assert gs.keys == tuple(f"impedance.{n}" for n in IMPEDANCE_GAIN_NAMES)
    assert gs.names == IMPEDANCE_GAIN_NAMES and gs.impedance_only
    assert gs.lower == (0.0,) * 4 and gs.upper == (50.0,) * 4
    sub = GainSet.create(test2, ["kv", "impedance.kf1"], {"kv": (0.0, 2.0)})
    assert sub.keys == ("impedance.kv", "impedance.kf1") and sub.upper == (2.0, 50.0)
    x = np.array([[0.5, 3.0], [0.1, 0.2]])
    space = GainSpace.create(["kf1", "kv"], {"kv": (0.0, 2.0)}, PAPER_IMPEDANCE_GAINS)
    np.testing.assert_array_equal(sub.impedance_rows(x, test2), space.full(x[:, [1, 0]]))
    assert sub.report(x[0], test2) == {"kf1": 3.0, "kf2": 1.0, "kp": 1.0, "kv": 0.5}


def test_dotted_fields_and_aliases_are_tuned_on_the_scenario(hold) -> None:
    gs = GainSet.create(hold, ["grasp.kp", "max_normal_force"])
    assert gs.keys == ("grasp.kp", "grasp.max_normal_force")  # the declared bounds
    assert (gs.lower, gs.upper) == ((50.0, 3.0), (2000.0, 10.0))
    sc = gs.apply(hold, np.array([123.0, 7.5]))
    assert get_path(sc, "grasp.kp") == 123.0 and sc.grasp.max_force == 7.5
    assert get_path(sc, "grasp.kv") == hold.grasp.kv  # untouched
    np.testing.assert_array_equal(gs.values(hold), [400.0, 5.0])
    assert gs.report([123.0, 7.5], hold) == {"grasp.kp": 123.0, "grasp.max_normal_force": 7.5}


def test_the_scenarios_declared_gain_set_is_the_default(hold) -> None:
    gs = GainSet.create(hold)
    assert gs.keys == (
        "grasp.kp",
        "grasp.kv",
        "grasp.min_normal_force",
        "grasp.max_normal_force",
    )
    assert gs.lower == (50.0, 5.0, 0.1, 3.0) and gs.upper == (2000.0, 200.0, 3.0, 10.0)
    over = GainSet.create(hold, bounds={"grasp.kv": (10.0, 20.0)})
    assert over.lower[1] == 10.0 and over.upper[1] == 20.0


@pytest.mark.parametrize(
    ("gains", "bounds", "match"),
    [
        (["grasp.kpp"], None, r"^gains = 'grasp.kpp' is invalid: grasp \(GraspSpec\) has no field"),
        (["friction"], None, r"gains = 'friction' .*ambiguous.*contact\.friction, grasp\.friction"),
        (["grasp.facets"], None, r"gains = 'grasp.facets' .*integer: only real-valued"),
        (["grasp.allocation"], None, r"gains = 'grasp.allocation' .*not a number"),
        (["grasp.kr"], None, r"bounds\.grasp\.kr = '<missing>' .*--bound grasp\.kr=LOW:HIGH"),
        (["grasp.kp"], {"grasp.kv": (1.0, 2.0)}, r"bounds\.grasp\.kv .*is not tuned"),
        (["grasp.kp"], {"grasp.kp": (2.0, 1.0)}, r"bounds\.grasp\.kp .*low >= high"),
        (["grasp.kp"], {"grasp.kp": (0.0, np.inf)}, r"bounds\.grasp\.kp .*finite"),
        (["grasp.kp"], {"grasp.kp": (-5.0, 1.0)}, r"bounds\.grasp\.kp .*grasp\.kp = -5 is refused"),
        (["grasp.kp"], {"grasp.kp": "1:2"}, r"bounds\.grasp\.kp = '1:2' .*\(low, high\)"),
        (["kp"], {"kp": (-1.0, 1.0)}, r"bounds\.kp .*>= 0"),
        (["grasp.kp", "grasp.kp"], None, r"gains = .* must not name grasp\.kp twice"),
        ([], None, r"gains = \[\] .*at least one"),
    ],
)
def test_bad_gain_keys_and_bounds_are_spec_errors_naming_the_field(
    hold, gains, bounds, match
) -> None:
    with pytest.raises(SpecError, match=match):
        GainSet.create(hold, gains, bounds)


# --------------------------------------------------------------------------- [tuning] sections


@pytest.mark.parametrize(
    ("section", "match"),
    [
        ("[tuning.gains]\ngrasp.kpp = [1.0, 2.0]", r"tuning\.gains\.grasp\.kpp .*has no field"),
        ("[tuning.gains]\ngrasp.kp = [2.0, 1.0]", r"tuning\.gains\.grasp\.kp .*low < high"),
        ("[tuning.gains]\ngrasp.kp = [1.0]", r"tuning\.gains\.grasp\.kp .*\[low, high\]"),
        ("[tuning.gains]\ngrasp.kp = [-2.0, 1.0]", r"tuning\.gains\.grasp\.kp .*-2 is refused"),
        ('fitness = "graps"', r"tuning\.fitness = 'graps' .*one of contact-safety, eq75, grasp"),
        ('fitness = "eq75"', r"tuning\.fitness = 'eq75' .*cannot score.*fingertip reference"),
        ("[tuning.weights]\nslipp = 1.0", r"tuning\.weights\.slipp .*position, orientation, slip"),
        ('robustness_set = "nope"', r"tuning\.robustness_set = 'nope' .*faults, object, sensors"),
        ("colour = 1", r"tuning\.colour .*unknown key"),
        ("duration = -1.0", r"tuning\.duration"),
        ("weights = [1.0]", r"tuning\.weights = \[1\.0\] .*table of weight name = value"),
    ],
)
def test_bad_tuning_sections_fail_at_load_time_located(section: str, match: str) -> None:
    lines = section.split("\n")
    if lines[0].startswith("["):  # a subtable: the fitness first
        text = '[tuning]\nfitness = "grasp"\n' + section
    else:
        text = f"[tuning]\n{section}\n"
        if "fitness" not in section:
            text = text.replace("[tuning]\n", '[tuning]\nfitness = "grasp"\n')
        text += "[tuning.gains]\ngrasp.kp = [1.0, 2.0]\n"
    with pytest.raises(SpecError, match=rf"^<t>:\d+: {match}"):
        loads_scenario(_tripod_text() + "\n" + text, "<t>")


def test_a_tuning_section_may_write_dotted_keys_quoted_or_nested() -> None:
    nested = "[tuning]\nfitness = 'grasp'\n[tuning.gains]\ngrasp.kv = [1.0, 9.0]\n"
    quoted = "[tuning]\nfitness = 'grasp'\n[tuning.gains]\n\"grasp.kv\" = [1.0, 9.0]\n"
    a = loads_scenario(_tripod_text() + nested, "<a>").tuning
    b = loads_scenario(_tripod_text() + quoted, "<b>").tuning
    assert a == b and a.gains == (("grasp.kv", 1.0, 9.0),)


def test_a_tuning_section_made_in_python_checks_its_weights() -> None:
    from multifinger.scenarios.tuning_section import TuningSpec

    assert TuningSpec(weights={"slip": 2}).weights == TuningSpec(weights=[("slip", 2.0)]).weights
    for bad, match in (([1], r"weights = \[1\]"), ({"slip": "a"}, r"weights\.slip = 'a'")):
        with pytest.raises(SpecError, match=match):
            TuningSpec(weights=bad)


# --------------------------------------------------------------------------- robustness sets


def test_the_faults_set_resolves_against_a_grasp(hold) -> None:
    rs = robustness_set("faults", hold)
    assert [f.name for f in rs.faults] == [
        "nominal",
        "force-bias",
        "force-delay",
        "mass+50%",
        "mu-low",
    ]
    assert rs.skipped == ()
    nominal, bias, delay, heavy, slippery = rs.variants(hold)
    assert nominal == hold
    assert bias.sensors.force_bias == (0.1, 0.0, 0.0) and hold.sensors is None
    assert delay.sensors.force_delay == 5
    assert heavy.object.mass == pytest.approx(1.5 * hold.object.mass)
    assert heavy.grasp.object_mass == hold.object.mass  # the controller keeps its belief
    np.testing.assert_allclose(heavy.grasp.object_inertia, hold.object.body().inertia_body)
    assert slippery.contact.friction == pytest.approx(0.6 * hold.contact.friction)
    assert slippery.grasp.friction == hold.grasp.friction


def test_faults_a_scenario_has_no_field_for_are_left_out(test2) -> None:
    rs = robustness_set("faults", test2)
    assert [f.name for f in rs.faults] == ["nominal", "force-bias", "force-delay"]
    assert rs.skipped == ("mass+50%", "mu-low")
    assert rs.describe()["skipped"] == ["mass+50%", "mu-low"]


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("nope", r"robustness_set = 'nope' .*one of faults, object, sensors"),
        ([], r"robustness_set = \[\] .*non-empty list"),
        (
            [{}, {"object.mas": 1.0}],
            r"robustness\[1\]\.object\.mas: object \(ObjectSpec\) has no field 'mas'",
        ),
        ([{"object.mass": -1.0}], r"robustness\[0\]\.object\.mass = -1\.0"),
        ([3], r"robustness\[0\] = 3 .*Fault or a mapping"),
    ],
)
def test_bad_robustness_sets_are_spec_errors(hold, spec, match) -> None:
    with pytest.raises(SpecError, match=match):
        robustness_set(spec, hold)


def test_a_robustness_set_averages_the_fitness_over_its_variants(hold) -> None:
    gs = GainSet.create(hold, ["grasp.kp"], {"grasp.kp": (50.0, 2000.0)})
    fitness = GraspFitness()
    rs = robustness_set([{}, {"object.mass": 0.06, "grasp.object_mass": 0.05}], hold)
    heavy = set_path(set_path(hold, "object.mass", 0.06), "grasp.object_mass", 0.05)
    x = np.array([[400.0], [1500.0]])
    mean, steps = evaluate_objective(hold, x, TuningObjective(gs, fitness, rs))
    for i, row in enumerate(x):  # each variant simulated on its own, by hand
        alone = [run_scored(set_path(sc, "grasp.kp", row[0]), fitness)[0] for sc in (hold, heavy)]
        assert mean[i] == pytest.approx(np.mean(alone), rel=1e-12)
        assert alone[0] != alone[1]
    assert steps == 2 * 2 * (round(SHORT / hold.dt) + 1)


# --------------------------------------------------------------------------- evaluation


def test_an_impedance_gain_set_with_eq75_is_the_batched_seam_exactly(test2) -> None:
    """Gains tuned in another order reach evaluate_population in kf1, kf2, kp, kv order."""
    gs = GainSet.create(test2, ["kv", "kp", "kf2", "kf1"])
    x = np.array([[1.8089, 1.0, 1.0, 1.0], [0.0, 0.0, 0.0, 0.0], [0.2, 0.1, 0.5, 0.5]])
    got = evaluate_objective(test2, x[:, ::-1], TuningObjective(gs, Eq75Fitness()))
    want = evaluate_population(test2, x)
    np.testing.assert_array_equal(got[0], want[0])
    assert got[1] == want[1]


def test_refused_and_unstable_individuals_are_penalised_without_a_run(hold) -> None:
    gs = GainSet.create(hold, ["grasp.min_normal_force", "grasp.max_normal_force"])
    f, steps = evaluate_objective(hold, np.array([[4.0, 3.5]]), TuningObjective(gs, GraspFitness()))
    assert f[0] == REFUSED_PENALTY and steps == 0  # min above max: GraspSpec refuses it
    mixed = GainSet.create(hold, ["kp", "kv", "grasp.kp"], {"grasp.kp": (1.0, 10.0)})
    f, steps = evaluate_objective(
        hold, np.array([[1.0, 0.0, 5.0]]), TuningObjective(mixed, GraspFitness())
    )
    assert f[0] == unstable_penalty(0.0) == 3 * PENALTY and steps == 0  # K'_V = 0, eq. (74)


def test_a_drop_is_penalised_by_its_time(hold) -> None:
    sc = set_path(dataclasses.replace(hold, duration=1.0), "contact.friction", 0.3)
    value, _, result = run_scored(sc, GraspFitness())
    terms = GraspFitness().terms(sc, result)
    assert terms["dropped"] and sc.summary(result)["object"]["dropped"]
    t_drop = terms["drop_time_s"]
    assert 0.0 < t_drop < 1.0
    assert value == drop_penalty(t_drop, 1.0) == pytest.approx(PENALTY * (1 - 0.5 * t_drop))
    distance = np.linalg.norm(
        result.objects.position - sc.object_target().sample(result.t)[0], axis=1
    )
    k = int(np.flatnonzero(distance > 0.03)[0])  # the first sample beyond 3 cm
    assert t_drop == result.t[k]
    # the evaluator stopped the run at the drop: the whole run scores the same
    full = dataclasses.replace(sc, noise=None).run()
    assert full.stopped_early is None and len(full.t) == 1001 > len(result.t)
    assert result.stopped_early["reason"] == "dropped"
    assert GraspFitness().score(sc, full) == value


def test_the_grasp_fitness_of_a_held_object_is_its_weighted_summary(hold) -> None:
    value, _, result = run_scored(hold, GraspFitness({"slip": 2.0}))
    s = hold.summary(result)
    want = (
        s["object"]["max_position_error_mm"]
        + 0.1 * s["object"]["max_orientation_error_deg"]
        + 2.0 * s["contacts"]["max_slip_mm"]
        + 10.0 * (1.0 - s["contacts"]["min_friction_margin"])
    )
    assert not s["object"]["dropped"] and value == pytest.approx(want, rel=1e-12)


# --------------------------------------------------------------------------- the GA


def test_a_small_grasp_ga_improves_on_its_start(tmp_path: Path) -> None:
    result = tune(
        "tripod-hold",
        gains=list(GRASP_BOUNDS),
        bounds=GRASP_BOUNDS,
        generations=3,
        population=4,
        seed=1,
        duration=SHORT,
    )
    assert result.fitness["name"] == "grasp"  # from the scenario's [tuning]
    first = min(i["fitness"] for i in result.individuals if i["generation"] == 1)
    assert result.best_fitness < first  # later generations found better gains
    # the history's best is the running minimum of the individuals' fitness
    by_generation = [
        min(i["fitness"] for i in result.individuals if i["generation"] <= h["generation"])
        for h in result.history
    ]
    assert [h["best"] for h in result.history] == by_generation
    assert set(result.best_gains) == set(GRASP_BOUNDS)
    for key, (lo, hi) in GRASP_BOUNDS.items():
        assert lo <= result.best_gains[key] <= hi
    # the reported terms of the best individual give back its fitness
    assert grasp_score(result.best_terms, SHORT, GraspFitness().weights) == pytest.approx(
        result.best_fitness, rel=1e-12
    )
    assert result.reference_fitness["scenario"]["gains"]["grasp.kp"] == 400.0
    json_path, png = result.write(tmp_path)
    data = json.loads(json_path.read_text())
    assert data["fitness"]["name"] == "grasp" and data["space"]["tuned"]["grasp.kv"] == [5, 200]
    assert png.stat().st_size > 1000


def test_a_contact_safety_ga_on_test2_improves_on_its_start(test2) -> None:
    box = {n: (0.0, 2.0) for n in IMPEDANCE_GAIN_NAMES}
    result = tune(test2, fitness="contact-safety", bounds=box, generations=3, population=6)
    first = min(i["fitness"] for i in result.individuals if i["generation"] == 1)
    assert result.best_fitness < first  # later generations found better gains
    assert set(result.reference_fitness) == {"scenario", "paper", "all_ones", "off"}
    # the best individual's terms, from a fresh single run, give back its (lockstep) fitness
    tip = result.best_terms["fingertips"]["f1_tip"]
    terms = ContactTerms(**{k: np.inf if v is None else v for k, v in tip.items() if k != "held"})
    score = contact_safety_score([terms], test2.duration, ContactSafetyWeights())
    assert score == pytest.approx(result.best_fitness, rel=1e-9)


@pytest.mark.slow
def test_an_interrupted_grasp_tuning_resumes_to_the_uninterrupted_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    kw = dict(
        gains=list(GRASP_BOUNDS),
        bounds=GRASP_BOUNDS,
        population=3,
        seed=4,
        duration=0.2,
        robustness=[{}, {"contact.friction": 0.6}],
    )
    whole = tune("tripod-hold", generations=3, checkpoint=tmp_path / "whole", **kw)
    real = objective_module.evaluate_objective
    calls = {"n": 0}

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(objective_module, "evaluate_objective", interrupted)
    with pytest.raises(KeyboardInterrupt):
        tune("tripod-hold", generations=3, checkpoint=tmp_path / "cut", **kw)
    monkeypatch.setattr(objective_module, "evaluate_objective", real)
    saved = read_checkpoint(tmp_path / "cut" / CHECKPOINT_NAME)
    assert saved["done"] == 2 and saved["config"]["fitness"]["shown"] == repr(GraspFitness())
    again = tune("tripod-hold", generations=3, checkpoint=tmp_path / "cut", resume=True, **kw)
    keys = ("best_gains", "best_fitness", "history", "individuals", "evaluations")
    assert {k: getattr(again, k) for k in keys} == {k: getattr(whole, k) for k in keys}
    assert again.robustness["faults"][1]["overrides"] == {"contact.friction": 0.6}
    resume = dict(kw, generations=4, checkpoint=tmp_path / "cut", resume=True)
    with pytest.raises(SpecError, match=r"fitness = .*written with fitness = grasp\("):
        tune("tripod-hold", fitness=GraspFitness({"slip": 3.0}), **resume)
    with pytest.raises(SpecError, match=r"gains = .*written with gains = grasp\.kp in"):
        tune("tripod-hold", **dict(resume, gains=["grasp.kp"], bounds=None))
    with pytest.raises(SpecError, match=r"robustness = .*written with robustness"):
        tune("tripod-hold", **dict(resume, robustness="object"))


# --------------------------------------------------------------------------- CLI


CLI = ["tune", "--generations", "1", "--population", "2", "--duration", "0.2", "--quiet"]


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--fitness", "nope"], "fitness = 'nope' is invalid: must be a fitness function"),
        (["--gains", "grasp.kpp"], "gains = 'grasp.kpp' is invalid: grasp (GraspSpec) has no"),
        (["--bound", "grasp.kp=3:1"], "bounds.grasp.kp = (3.0, 1.0) is invalid"),
        (["--weight", "slip"], "--weight = 'slip' is invalid: must be NAME=VALUE"),
        (["--weight", "slipp=1"], "weights.slipp = 1.0 is invalid: is not a weight"),
        (["--robustness-set", "nope"], "robustness_set = 'nope' is invalid"),
    ],
)
def test_cli_bad_input_is_one_line_exit_2(
    tmp_path: Path, capsys, extra: list[str], match: str
) -> None:
    args = [*CLI, "--scenario", "tripod-hold", "--out", str(tmp_path / "o"), *extra]
    assert main(args) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1, err
    assert err.startswith("multifinger tune: error: ") and match in err
    assert not (tmp_path / "o").exists()  # nothing written


@pytest.mark.slow
def test_cli_bad_input_in_a_real_process_is_one_line(tmp_path: Path) -> None:
    """The same in a real interpreter: exit 2, one line, no traceback (conftest.cli_error_line)."""
    line = cli_error_line(
        [*CLI, "--scenario", "tripod-hold", "--out", str(tmp_path / "o"), "--fitness", "nope"],
        tmp_path,
    )
    assert line.startswith("multifinger tune: error: fitness = 'nope' is invalid")


def test_cli_tunes_a_grasp_over_a_robustness_set(tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    args = [*CLI, "--scenario", "tripod-hold", "--gains", "grasp.kp", "--weight", "slip=2"]
    assert main([*args, "--robustness-set", "object", "--out", str(out)]) == 0
    data = json.loads((out / "tuning.json").read_text())
    assert data["fitness"] == {
        "name": "grasp",
        "weights": {"position": 1.0, "orientation": 0.1, "slip": 2.0, "friction_margin": 10.0},
    }
    assert [f["name"] for f in data["robustness"]["faults"]] == ["nominal", "mass+50%", "mu-low"]
    assert list(data["best_gains"]) == ["grasp.kp"] and data["evaluations"] == 2
    assert "(grasp; scenario's gains:" in capsys.readouterr().out


def test_contact_safety_is_given_the_impedance_gains_on_the_command_line(tmp_path) -> None:
    out = tmp_path / "o"
    bounds = [f"--bound={n}=0:1" for n in IMPEDANCE_GAIN_NAMES]
    code = main(
        [
            *CLI,
            "--scenario",
            "paper-test2",
            "--fitness",
            "contact-safety",
            *bounds,
            "--out",
            str(out),
        ]
    )
    assert code == 0
    data = json.loads((out / "tuning.json").read_text())
    assert data["fitness"]["name"] == "contact-safety"
    assert set(data["best_gains"]) == set(IMPEDANCE_GAIN_NAMES)
    paper = data["reference_fitness"]["paper"]
    assert paper["gains"] == dict(zip(IMPEDANCE_GAIN_NAMES, [1.8089, 1.0, 1.0, 1.0]))
    sc = dataclasses.replace(scenario("paper-test2"), duration=0.2)
    want = run_scored(
        dataclasses.replace(sc, impedance=PAPER_IMPEDANCE_GAINS), ContactSafetyFitness()
    )
    assert paper["fitness"] == pytest.approx(want[0], rel=1e-12)
    assert set(data["best_gains"]) == set(IMPEDANCE_GAIN_NAMES)
    ImpedanceGains(**data["best_gains"])  # valid gains (raises otherwise)


def test_a_checkpoint_of_another_format_is_refused(tmp_path: Path) -> None:
    import pickle

    from multifinger.tuning import TuningError

    path = tmp_path / CHECKPOINT_NAME
    path.write_bytes(pickle.dumps({"format": "multifinger-tuning-checkpoint/2", "config": {}}))
    with pytest.raises(TuningError, match=r"a pickled checkpoint .*not read"):
        tune("paper-test2", generations=1, population=2, checkpoint=tmp_path, resume=True)
    document = json.dumps({"format": "multifinger-tuning-checkpoint/2"})
    with open(path, "wb") as f:
        np.savez(f, document=np.array(document))
    with pytest.raises(TuningError, match=r"another multifinger version .*checkpoint/2.*/3"):
        tune("paper-test2", generations=1, population=2, checkpoint=tmp_path, resume=True)
