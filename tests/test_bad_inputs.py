"""Bad inputs fail cleanly: one line naming the field or option, exit 2, no output left.

Issue 10: hand TOML (physical ranges, finger count, duplicate keys), URDF
inertials, CLI output paths, result files and the Python API.
"""

from __future__ import annotations

import json
import logging
import os
import re
import time
from pathlib import Path

import numpy as np
import pytest

from multifinger.cli import main
from multifinger.exceptions import (
    ArgumentError,
    ModelError,
    OutputPathError,
    SpecError,
    SpecFileError,
    URDFInertialError,
)
from multifinger.io_utils import OutputGroup, atomic_write_text, staged_dir
from multifinger.model import HandModel, allegro_hand
from multifinger.simulation import SimulationResult
from multifinger.spec import HandSpec, preset
from multifinger.urdf import urdf_string

ROOT = Path(__file__).resolve().parents[1]
PAPER_TOML = ROOT / "robots" / "two_finger_paper" / "two_finger_paper.toml"
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0


def run(capsys, argv: list[str]) -> tuple[int, str, list[str]]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err.strip().splitlines()


def one_line(capsys, argv: list[str], *needles: str, code: int = 2) -> str:
    """Run the CLI in-process; assert exit ``code``, one stderr line holding every needle."""
    got, _out, err = run(capsys, argv)
    assert got == code, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    for needle in needles:
        assert needle in err[0], err[0]
    return err[0]


def no_files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()]


# ---------------------------------------------------------------- hand TOML
def hand_toml(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = PAPER_TOML.read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "hand.toml"
    path.write_text(text.replace(old, new, count), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("old", "new", "field", "rule"),
    [
        ("length = 0.05\n", "length = 1e9\n", "fingers[0].phalanges[0].length", "[1 mm, 2 m]"),
        ("length = 0.05\n", "length = 1e-4\n", "fingers[0].phalanges[0].length", "[1 mm, 2 m]"),
        ("mass = 0.034\n", "mass = 1e9\n", "fingers[0].phalanges[0].mass", "[1 mg, 100 kg]"),
        ("mass = 0.034\n", "mass = 1e-9\n", "fingers[0].phalanges[0].mass", "[1 mg, 100 kg]"),
        ("length = 0.07\n", "length = 5.0\n", "palm.length", "[1 mm, 2 m]"),
        ("mass = 0.1\n", "mass = 1000.0\n", "palm.mass", "[1 mg, 100 kg]"),
    ],
    ids=["huge_length", "tiny_length", "huge_mass", "tiny_mass", "huge_palm", "heavy_palm"],
)
def test_hand_outside_physical_ranges(tmp_path, capsys, old, new, field, rule) -> None:
    spec = hand_toml(tmp_path, old, new)
    out = tmp_path / "hand.urdf"
    one_line(capsys, ["urdf", str(spec), "-o", str(out)], field, rule, "hand.toml:")
    assert not out.exists()


def test_two_thousand_fingers_are_refused_up_front(tmp_path, capsys) -> None:
    text = PAPER_TOML.read_text(encoding="utf-8")
    head, _, rest = text.partition("[[fingers]]")
    finger = "[[fingers]]" + rest.split("[[fingers]]")[0]
    path = tmp_path / "big.toml"
    path.write_text(head + finger * 2000, encoding="utf-8")
    t0 = time.monotonic()
    one_line(capsys, ["info", str(path)], "fingers", "at most 100 fingers")
    assert time.monotonic() - t0 < 20


def test_python_hand_with_101_fingers() -> None:
    p = preset("paper")
    with pytest.raises(SpecError, match=r"^fingers = .*at most 100 fingers"):
        HandSpec("big", p.palm, (p.fingers[0],) * 101)


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ('name = "', 'name = "a"\nname = "', "duplicate key 'name'"),
        ("[palm]\n", "[palm]\nlength = 0.07\n", "duplicate key 'palm.length'"),
        ("[palm]\n", "[palm]\n[palm]\n", "table [palm] is declared twice"),
        (
            "mass = 0.034\n",
            "mass = 0.034\nmass = 0.035\n",
            "duplicate key 'fingers.phalanges.mass'",
        ),
    ],
    ids=["top_level", "palm_key", "palm_table", "phalanx_key"],
)
def test_duplicate_toml_keys_are_named(tmp_path, capsys, old, new, needle) -> None:
    spec = hand_toml(tmp_path, old, new)
    with pytest.raises(SpecFileError, match=re.escape(needle)):
        from multifinger.spec import load_spec

        load_spec(spec)
    one_line(capsys, ["info", str(spec)], needle)


def test_duplicate_key_in_a_scenario_file(tmp_path, capsys) -> None:
    from conftest import paper_test2_toml

    text = paper_test2_toml("dup", 0.1).replace(
        "duration = 0.1\n", "duration = 0.1\nduration = 1\n"
    )
    path = tmp_path / "dup.toml"
    path.write_text(text, encoding="utf-8")
    one_line(capsys, ["simulate", str(path), "--out", str(tmp_path / "out")], "'duration'")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------- URDF inertials
def paper_urdf(tmp_path: Path, old: str, new: str) -> Path:
    text = urdf_string(preset("paper"))
    assert old in text, old
    path = tmp_path / "hand.urdf"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return path


PROXIMAL_MASS = '<mass value="0.034"/>'
PROXIMAL_IXX = 'ixx="4.25e-07"'


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        (PROXIMAL_MASS, '<mass value="nan"/>', r"link 'f1_proximal': mass = nan .*finite"),
        (PROXIMAL_MASS, '<mass value="inf"/>', r"link 'f1_proximal': mass = inf .*finite"),
        (PROXIMAL_MASS, '<mass value="0"/>', r"mass = 0 .*> 0 \[kg\].*massless"),
        (PROXIMAL_MASS, '<mass value="-1"/>', r"mass = -1 .*> 0 \[kg\]"),
        (PROXIMAL_MASS, '<mass value="heavy"/>', r"mass = heavy .*finite number"),
        (PROXIMAL_MASS, "", r"mass = None .*finite number"),
        (PROXIMAL_IXX, 'ixx="nan"', r"inertia ixx = nan .*finite"),
        (PROXIMAL_IXX, "", r"inertia ixx = None .*finite"),
        (PROXIMAL_IXX, 'ixx="-1e-3"', r"negative principal moment"),
    ],
    ids=["nan", "inf", "zero", "negative", "text", "no_mass", "nan_ixx", "no_ixx", "neg_ixx"],
)
def test_impossible_urdf_inertials(tmp_path, old, new, match) -> None:
    path = paper_urdf(tmp_path, old, new)
    with pytest.raises(URDFInertialError, match=match) as e:
        HandModel.from_urdf(path, ["f1_tip", "f2_tip"])
    assert "\n" not in str(e.value)
    assert str(path) in str(e.value)


def test_nan_mass_urdf_in_the_cli_is_one_line_without_parser_noise(tmp_path, capfd) -> None:
    path = paper_urdf(tmp_path, PROXIMAL_MASS, '<mass value="nan"/>')
    html = tmp_path / "out.html"
    code = main(["view", str(path), "--tips", "f1_tip,f2_tip", "--html", str(html)])
    _out, err = capfd.readouterr()  # file-descriptor level: C++ output too
    assert code == 2
    assert err.strip().splitlines() == [
        f"multifinger view: error: {path}: link 'f1_proximal': mass = nan is invalid: "
        "must be a finite number [kg]"
    ]
    assert not html.exists()


def test_triangle_inequality_warns_by_default_and_errors_on_request(tmp_path, caplog) -> None:
    # ixx > iyy + izz: no rigid body has it (the Allegro file has such links)
    path = paper_urdf(tmp_path, PROXIMAL_IXX, 'ixx="2e-05"')
    with caplog.at_level(logging.WARNING, logger="multifinger.model"):
        hand = HandModel.from_urdf(path, ["f1_tip", "f2_tip"])
    assert hand.nq == 6
    assert any("f1_proximal" in r.message and "triangle" in r.message for r in caplog.records)
    with pytest.raises(URDFInertialError, match=r"f1_proximal.*triangle inequality"):
        HandModel.from_urdf(path, ["f1_tip", "f2_tip"], implausible_inertia="error")


def test_zero_inertia_is_not_positive_definite(tmp_path) -> None:
    path = paper_urdf(tmp_path, PROXIMAL_IXX, 'ixx="0"')
    with pytest.raises(URDFInertialError, match=r"positive definite"):
        HandModel.from_urdf(path, ["f1_tip", "f2_tip"], implausible_inertia="error")


def test_links_without_inertial_are_massless_and_fine(tmp_path) -> None:
    hand = HandModel.from_urdf(paper_urdf(tmp_path, "x", "x"), ["f1_tip", "f2_tip"])
    assert hand.nq == 6  # the f*_tip links have no <inertial>


@pytest.mark.parametrize(
    ("text", "match"),
    [("<robot name='x'><link", "not a well-formed URDF"), ("<sdf/>", "root element is <sdf>")],
    ids=["truncated_xml", "not_urdf"],
)
def test_unreadable_urdf_files(tmp_path, text, match) -> None:
    path = tmp_path / "bad.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ModelError, match=match) as e:
        HandModel.from_urdf(path, ["tip"])
    assert "\n" not in str(e.value)


def test_invalid_urdf_structure_is_one_line_of_ours(tmp_path, capfd) -> None:
    path = paper_urdf(tmp_path, 'type="revolute"', 'type="weird"')
    with pytest.raises(ModelError, match=r"Pinocchio cannot load the URDF") as e:
        HandModel.from_urdf(path, ["f1_tip"])
    assert "\n" not in str(e.value)
    assert capfd.readouterr().err == ""  # the C++ parser's noise is not printed


def test_allegro_loads_without_warnings(caplog) -> None:
    with caplog.at_level(logging.WARNING):
        hand = allegro_hand()
    assert hand.nq == 16
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]


# ---------------------------------------------------------------- Python API
def test_from_spec_takes_a_preset_name() -> None:
    assert HandModel.from_spec("paper").joint_names == preset("paper").joint_names()


def test_from_spec_unknown_preset() -> None:
    with pytest.raises(SpecError, match=r"^preset = 'nope' is invalid: must be one of paper"):
        HandModel.from_spec("nope")


def test_from_spec_wrong_type() -> None:
    with pytest.raises(ArgumentError, match=r"^argument spec = 42 .*HandSpec or a preset name"):
        HandModel.from_spec(42)  # type: ignore[arg-type]


def test_save_npz_into_a_missing_folder_leaves_nothing(tmp_path) -> None:
    result = _tiny_result()
    with pytest.raises(OutputPathError, match=r"does not exist"):
        result.save_npz(tmp_path / "no" / "run.npz")
    assert no_files(tmp_path) == []


def test_output_group_is_all_or_nothing(tmp_path) -> None:
    with pytest.raises(RuntimeError), OutputGroup("--out", create_dirs=True) as group:
        group.write_text(tmp_path / "new" / "a.txt", "a")
        group.write_text(tmp_path / "new" / "b.txt", "b")
        raise RuntimeError("the third file failed")
    assert list(tmp_path.iterdir()) == []  # nor the folder it made


def test_output_group_rename_failure_leaves_nothing(tmp_path) -> None:
    with pytest.raises(OutputPathError, match=r"^--out .*b\.txt: is a folder"):
        with OutputGroup("--out") as group:
            group.write_text(tmp_path / "a.txt", "a")
            group.write_text(tmp_path / "b.txt", "b")
            (tmp_path / "b.txt").mkdir()  # appears while the command runs
    assert no_files(tmp_path) == []


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, monkeypatch) -> None:
    target = tmp_path / "x.txt"
    target.write_text("old", encoding="utf-8")

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OutputPathError, match="no space left"):
        atomic_write_text(target, "new", "--out")
    assert target.read_text(encoding="utf-8") == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.txt"]


def test_staged_dir_failure_leaves_nothing(tmp_path) -> None:
    with pytest.raises(RuntimeError), staged_dir(tmp_path / "out") as stage:
        (stage / "results.json").write_text("{}", encoding="utf-8")
        raise RuntimeError("the figures failed")
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- CLI output paths
def test_simulate_out_is_a_file(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    one_line(capsys, ["simulate", "paper-test2", "--out", str(f)], f"--out {f}: is a file")
    assert f.read_text(encoding="utf-8") == "x"


def test_simulate_out_under_a_file(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    one_line(
        capsys, ["simulate", "paper-test2", "--out", str(f / "sub")], "--out", "sits under the file"
    )


@pytest.mark.skipif(IS_ROOT, reason="root writes into read-only folders")
def test_simulate_out_not_writable(tmp_path, capsys) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        one_line(capsys, ["simulate", "paper-test2", "--out", str(ro / "x")], "not writable")
    finally:
        ro.chmod(0o700)


def test_simulate_summary_path_is_a_folder(tmp_path, capsys) -> None:
    (tmp_path / "summary.json").mkdir()
    t0 = time.monotonic()
    one_line(
        capsys,
        ["simulate", "paper-test2", "--out", str(tmp_path), "--duration", "0.05"],
        "summary.json: is a folder",
    )
    assert time.monotonic() - t0 < 5  # found before simulating
    assert no_files(tmp_path) == []


def test_simulate_writes_all_three_files(tmp_path, capsys) -> None:
    code, _out, _err = run(
        capsys, ["simulate", "paper-test2", "--out", str(tmp_path / "o"), "--duration", "0.05"]
    )
    assert code == 0
    names = sorted(p.name for p in (tmp_path / "o").iterdir())
    assert names == ["paper-test2.csv", "paper-test2.npz", "summary.json"]


def test_urdf_output_is_a_folder(tmp_path, capsys) -> None:
    one_line(capsys, ["urdf", "paper", "-o", str(tmp_path)], "--output", "is a folder")


def test_urdf_output_under_a_file(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    one_line(capsys, ["urdf", "paper", "-o", str(f / "h.urdf")], "--output", "sits under the file")


def test_paper_out_is_a_file(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    one_line(capsys, ["paper", "--out", str(f), "--no-figures"], f"--out {f}: is a file")


TUNE = ["tune", "--generations", "1", "--population", "2", "--duration", "0.2", "--quiet"]


def test_tune_out_is_a_file(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    one_line(capsys, [*TUNE, "--out", str(f)], f"--out {f}: is a file")


def test_unwritable_tuning_json_is_found_before_the_ga(tmp_path, capsys) -> None:
    (tmp_path / "tuning.json").mkdir()
    t0 = time.monotonic()
    one_line(capsys, [*TUNE, "--out", str(tmp_path)], "tuning.json: is a folder")
    assert time.monotonic() - t0 < 5
    assert not (tmp_path / "checkpoint").exists()


def test_tune_checkpoint_is_a_file(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    one_line(
        capsys,
        [*TUNE, "--out", str(tmp_path / "o"), "--checkpoint", str(f)],
        f"--checkpoint {f}: is a file",
    )
    assert not (tmp_path / "o").exists()


def test_unreachable_scheduler_leaves_no_checkpoint_folder(tmp_path, capsys) -> None:
    from multifinger.tuning import runners

    class Fast(runners.DaskRunner):
        def __init__(self, scheduler, chunks=None, timeout=10.0):
            super().__init__(scheduler, chunks, timeout=1.0)

    mp = pytest.MonkeyPatch()
    mp.setattr(runners, "DaskRunner", Fast)
    try:
        one_line(
            capsys,
            [*TUNE, "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:9"],
            "cannot reach the Dask scheduler",
        )
    finally:
        mp.undo()
    assert not (tmp_path / "o").exists()


def test_view_html_is_a_folder(tmp_path, capsys) -> None:
    one_line(capsys, ["view", "paper", "--html", str(tmp_path)], "--html", "is a folder")


def test_view_html_under_a_file(tmp_path, capsys) -> None:
    f = tmp_path / "file"
    f.write_text("x", encoding="utf-8")
    one_line(capsys, ["view", "paper", "--html", str(f / "v.html")], "--html", "sits under")


# ---------------------------------------------------------------- result files
def _tiny_result() -> SimulationResult:
    import dataclasses

    from multifinger.scenarios import scenario

    return dataclasses.replace(scenario("paper-test2"), duration=0.02).run()


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("run") / "run.npz"
    _tiny_result().save_npz(path)
    return path


def test_view_truncated_result(tmp_path, capsys, saved_run) -> None:
    bad = tmp_path / "cut.npz"
    bad.write_bytes(saved_run.read_bytes()[: saved_run.stat().st_size // 2])
    html = tmp_path / "v.html"
    one_line(
        capsys, ["view", "--result", str(bad), "--html", str(html)], str(bad), "not a multifinger"
    )
    assert not html.exists()


def test_view_text_file_as_result(tmp_path, capsys) -> None:
    bad = tmp_path / "notes.npz"
    bad.write_text("hello", encoding="utf-8")
    one_line(capsys, ["view", "--result", str(bad)], str(bad), "not a multifinger result")


def test_view_result_with_nan_q(tmp_path, capsys, saved_run) -> None:
    import dataclasses

    r = SimulationResult.load_npz(saved_run)
    q = r.q.copy()
    q[3:, 0] = np.nan
    bad = tmp_path / "nan.npz"
    dataclasses.replace(r, q=q).save_npz(bad)
    html = tmp_path / "v.html"
    one_line(
        capsys,
        ["view", "--result", str(bad), "--html", str(html)],
        "--result",
        "q is not finite",
        "sample 3",
    )
    assert not html.exists()


def test_load_npz_of_a_truncated_file_is_a_spec_file_error(tmp_path, saved_run) -> None:
    bad = tmp_path / "cut.npz"
    bad.write_bytes(saved_run.read_bytes()[:100])
    with pytest.raises(SpecFileError, match="not a multifinger result file"):
        SimulationResult.load_npz(bad)


# ---------------------------------------------------------------- unforeseen errors
def test_a_bug_is_exit_1_with_a_pointer_to_report_it(capsys, monkeypatch) -> None:
    from multifinger import cli

    def boom(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setitem(cli.COMMANDS, "info", (boom, "help"))
    line = one_line(capsys, ["info", "paper"], "ZeroDivisionError", "report", code=1)
    assert cli.REPORT_URL in line


def test_an_interruption_is_one_line(capsys, monkeypatch) -> None:
    from multifinger import cli

    def stop(args):
        raise KeyboardInterrupt

    monkeypatch.setitem(cli.COMMANDS, "info", (stop, "help"))
    one_line(capsys, ["info", "paper"], "interrupted", code=130)


def test_summary_json_is_valid_json(tmp_path, capsys) -> None:
    assert main(["simulate", "paper-test2", "--out", str(tmp_path), "--duration", "0.05"]) == 0
    capsys.readouterr()
    assert json.loads((tmp_path / "summary.json").read_text())["samples"] > 1


# ---------------------------------------------------------------- one target per fingertip
DUPLICATE_TIPS = """name = "dup"
hand = "paper"
duration = 0.1

[reference]
type = "tip"

[[reference.targets]]
tip = "f1_tip"
position = [0.115, 0.1537, -0.025]

[[reference.targets]]
tip = "f2_tip"
position = [-0.115, 0.1537, -0.025]

[[reference.targets]]
tip = "f1_tip"
position = [0.12, 0.15, -0.025]
"""


def test_two_targets_for_one_fingertip_in_a_scenario(tmp_path, capsys) -> None:
    path = tmp_path / "dup.toml"
    path.write_text(DUPLICATE_TIPS, encoding="utf-8")
    out = tmp_path / "out"
    line = one_line(
        capsys,
        ["simulate", str(path), "--out", str(out)],
        "reference.targets[2].tip = 'f1_tip'",
        "targets[0]",
        "one target per fingertip",
        "dup.toml:",
    )
    assert "Traceback" not in line
    assert not out.exists() or not no_files(out)


def test_two_targets_for_one_fingertip_in_python() -> None:
    from multifinger.scenarios.references import TipReference, TipTarget

    first = TipTarget("f1_tip", (0.115, 0.1537, -0.025))
    other = TipTarget("f2_tip", (-0.115, 0.1537, -0.025))
    again = TipTarget("f1_tip", (0.12, 0.15, -0.025))
    with pytest.raises(SpecError, match=r"^targets\[2\]\.tip = 'f1_tip' .*targets\[0\]"):
        TipReference((first, other, again))
    assert len(TipReference((first, other)).targets) == 2


# ---------------------------------------------------------------- API misuse: ArgumentError
def test_metrics_with_a_bad_argument_raise_argument_error() -> None:
    from multifinger.metrics import rise_time, settling_time, step_metrics

    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ArgumentError, match=r"^argument y = 'abc' is invalid: an array") as info:
        rise_time(t, "abc", 0.0, 1.0)
    assert "\n" not in str(info.value)
    with pytest.raises(ArgumentError, match=r"^argument band = -1\.0 is invalid"):
        settling_time(t, t, 0.0, 1.0, band=-1.0)
    with pytest.raises(ArgumentError, match=r"^argument final\[1\] = 0\.0 .*zero step"):
        step_metrics(t, np.stack([t, t]), 0.0, [1.0, 0.0])
    assert not issubclass(ArgumentError, SpecError)  # API misuse, not file content


def test_runner_with_zero_workers_is_argument_error() -> None:
    from multifinger.tuning.runners import make_runner

    with pytest.raises(ArgumentError, match=r"^argument workers = 0 is invalid: .*integer >= 1"):
        make_runner(workers=0)


def test_urdf_of_a_non_spec_is_argument_error() -> None:
    with pytest.raises(ArgumentError, match=r"^argument spec = 3\.5 .*HandSpec or a preset name"):
        urdf_string(3.5)  # type: ignore[arg-type]
    assert urdf_string("paper") == urdf_string(preset("paper"))


# ---------------------------------------------------------------- hand names
def test_resolve_hand_with_an_unknown_name_lists_the_valid_names() -> None:
    from multifinger.model import hand_names, resolve_hand

    with pytest.raises(SpecError) as info:
        resolve_hand("six")
    message = str(info.value)
    assert message.startswith("hand = 'six' is invalid: ")
    assert "\n" not in message
    for name in hand_names():
        assert name in message
    assert "hand TOML file" in message
    assert set(hand_names()) >= {"paper", "three", "five", "allegro"}


def test_info_with_an_unknown_hand_names_spec_and_lists_the_hands(capsys) -> None:
    one_line(capsys, ["info", "six"], "SPEC = 'six'", "paper, three, five", "allegro")


def test_scenario_with_an_unknown_hand(tmp_path, capsys) -> None:
    path = tmp_path / "sc.toml"
    path.write_text(
        'name = "sc"\nhand = "six"\nduration = 0.1\n\n[reference]\ntype = "step"\nfinal = 0.1\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    one_line(capsys, ["simulate", str(path), "--out", str(out)], "hand", "'six'", "allegro")
    assert not out.exists() or not no_files(out)


def test_info_of_the_named_allegro_hand(capsys) -> None:
    assert main(["info", "allegro"]) == 0
    out, _err = capsys.readouterr()
    assert "joints: 16" in out


def test_a_fixed_sphere_inside_the_palm_is_refused() -> None:
    """Reproduction 2 of issue 10: a spring_damper sphere entirely inside the palm ran silently."""
    from multifinger.scenarios import loads_scenario

    text = """
name = "palm"
hand = "three"
duration = 0.1
[reference]
type = "step"
final = 0.1
[contact]
model = "spring_damper"
center = [0.0, 0.05, -0.035]
radius = 0.01
"""
    with pytest.raises(SpecError, match=r"contact.center .* entirely inside the palm"):
        loads_scenario(text)


# ---------------------------------------------------------------- issue 16: no silent nonsense
def paper_urdf_first_limit(tmp_path: Path, lower: str, upper: str) -> Path:
    """The paper hand's URDF with the first joint's (f1_mcp) limit set to ``lower``, ``upper``."""
    text = urdf_string(preset("paper"))
    limit = f'lower="{lower}" upper="{upper}"'
    text, n = re.subn(r'lower="[^"]*" upper="[^"]*"', limit, text, count=1)
    assert n == 1
    path = tmp_path / "hand.urdf"
    path.write_text(text, encoding="utf-8")
    return path


def test_urdf_joint_with_lower_above_upper_is_refused(tmp_path) -> None:
    path = paper_urdf_first_limit(tmp_path, "0.5", "-0.5")
    with pytest.raises(ModelError, match=r"joint 'f1_mcp': limit lower = 0.5 > upper = -0.5"):
        HandModel.from_urdf(path, ["f1_tip", "f2_tip"])


def test_urdf_joint_limit_that_is_not_a_number_is_refused(tmp_path) -> None:
    path = paper_urdf_first_limit(tmp_path, "low", "1.0")
    with pytest.raises(ModelError, match=r"joint 'f1_mcp': limit lower = 'low' is invalid"):
        HandModel.from_urdf(path, ["f1_tip", "f2_tip"])


def test_urdf_mimic_joint_is_refused_saying_it_is_not_supported(tmp_path) -> None:
    # the f1 PIP joint mimics the MCP: Pinocchio would make it an independent motor
    old = '<child link="f1_intermediate"/>'
    path = paper_urdf(tmp_path, old, old + '\n    <mimic joint="f1_mcp" multiplier="1.0"/>')
    with pytest.raises(
        ModelError, match=r"joint 'f1_pip' mimics joint 'f1_mcp': mimic joints are not supported"
    ):
        HandModel.from_urdf(path, ["f1_tip", "f2_tip"])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"orientation": "upright"}, r"argument orientation = 'upright' is invalid: an Orient"),
        ({"implausible_inertia": True}, r"argument implausible_inertia = True .*'warn' or 'err"),
        ({"gravity": "9.81"}, r"argument gravity = '9.81' is invalid: a number"),
    ],
)
def test_from_urdf_arguments_of_the_wrong_kind_name_the_argument(tmp_path, kwargs, match) -> None:
    path = paper_urdf(tmp_path, PROXIMAL_MASS, PROXIMAL_MASS)
    with pytest.raises(ArgumentError, match=match):
        HandModel.from_urdf(path, ["f1_tip", "f2_tip"], **kwargs)
    with pytest.raises(ArgumentError, match=r"argument tip_frames = 'f1_tip' is invalid"):
        HandModel.from_urdf(path, "f1_tip")


@pytest.mark.parametrize(
    ("where", "value", "match"),
    [
        ("tip_radius", 0.5, r"fingers\[0\]\.tip_radius = 0.5 is invalid: must be in \[0.1 mm, 10"),
        ("tip_radius", 1e-6, r"fingers\[0\]\.tip_radius = 1e-06 is invalid: must be in \[0.1 mm"),
        ("radius", 0.3, r"fingers\[0\]\.phalanges\[0\]\.radius = 0.3 is invalid: must be in"),
    ],
)
def test_fingertip_and_phalanx_radii_outside_the_physical_range(where, value, match) -> None:
    from multifinger.spec.toml_io import spec_from_dict, spec_to_dict

    data = spec_to_dict(preset("paper"))
    if where == "tip_radius":
        data["fingers"][0]["tip_radius"] = value
    else:
        data["fingers"][0]["phalanges"][0]["radius"] = value
    with pytest.raises(SpecError, match=match):
        spec_from_dict(data)


def test_min_contacts_above_the_number_of_fingers_is_refused() -> None:
    from multifinger.scenarios import scenario

    with pytest.raises(SpecError, match=r"grasp.min_contacts = 4 is invalid: must be <= 3, the f"):
        scenario("tripod-hold", {"duration": 0.1, "grasp.min_contacts": 4})


def test_object_ranges_are_the_stated_1_mg_to_100_kg_and_1_mm_to_2_m() -> None:
    from multifinger.objects import LENGTH_RANGE, MASS_RANGE, Box, Sphere

    assert MASS_RANGE == (1e-6, 100.0) and LENGTH_RANGE == (1e-3, 2.0)
    Sphere(1e-6, 1e-3), Sphere(100.0, 2.0)  # the ends are accepted
    with pytest.raises(SpecError, match=r"^mass = 200.0 is invalid: must be in \[1 mg, 100 kg\]"):
        Sphere(200.0, 0.1)
    with pytest.raises(SpecError, match=r"^mass = 5e-07 is invalid: must be in \[1 mg, 100 kg\]"):
        Sphere(5e-7, 0.1)
    with pytest.raises(SpecError, match=r"^radius = 0.0005 is invalid: must be in \[1 mm, 2 m\]"):
        Sphere(0.1, 5e-4)
    with pytest.raises(SpecError, match=r"^size = .* every edge must be in \[1 mm, 2 m\]"):
        Box(0.1, (0.1, 3.0, 0.1))


def test_a_scenario_object_outside_the_range_names_the_field() -> None:
    from multifinger.scenarios import scenario

    with pytest.raises(SpecError, match=r"object.mass = 150.0 is invalid: must be in \[1 mg, 100"):
        scenario("tripod-hold", {"object.mass": 150.0})


def test_package_ships_py_typed() -> None:
    import tomllib
    from importlib import resources

    assert (resources.files("multifinger") / "py.typed").is_file()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "py.typed" in project["tool"]["setuptools"]["package-data"]["multifinger"]
