"""``multifinger simulate`` and ``multifinger paper``: outputs and one-line errors."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from conftest import cli_error_line, paper_test2_toml
from multifinger.cli import main
from multifinger.scenarios import named_scenarios
from multifinger.simulation import SimulationResult

SINE = """\
name = "cli-sine"
hand = "paper"
duration = 0.1

[reference]
type = "sine"
amplitude = 0.1
angular_frequency = 2.0
"""

TIP = paper_test2_toml("cli-tip", 0.1)


def run(capsys, argv):
    """Run the CLI in-process; return (exit code, stdout, stderr)."""
    try:
        code = main(argv)
    except SystemExit as e:  # argparse usage errors
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code, out, err) -> str:
    assert code == 2
    assert out == ""
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert err.endswith("\n")
    return lines[0]


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), start=1) if fragment in line)


# --------------------------------------------------------------------------- simulate
def test_simulate_builtin_scenario(tmp_path, capsys):
    out_dir = tmp_path / "out"
    code, out, err = run(
        capsys, ["simulate", "paper-test1-step", "--out", str(out_dir), "--duration", "0.2"]
    )
    assert code == 0, err
    npz = out_dir / "paper-test1-step.npz"
    csv_path = out_dir / "paper-test1-step.csv"
    summary_path = out_dir / "summary.json"
    for p in (npz, csv_path, summary_path):
        assert p.is_file(), p
    assert str(npz) in out

    r = SimulationResult.load_npz(npz)
    assert r.n_samples == 201  # 0.2 s at 1 kHz, both ends
    assert r.t[-1] == pytest.approx(0.2)
    np.testing.assert_allclose(r.q_ref[1:], math.radians(20.0))

    with csv_path.open(newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "t" and "q_f1_mcp" in rows[0]
    assert len(rows) == 1 + 201
    j = rows[0].index("q_f1_mcp")
    assert float(rows[-1][j]) == pytest.approx(r.q[-1, r.joint_names.index("f1_mcp")])

    summary = json.loads(summary_path.read_text())
    assert summary["scenario"] == "paper-test1-step"
    assert summary["duration_s"] == 0.2
    assert summary["samples"] == 201
    # at t = 0 the joints are at 0 and the reference is already at 20 degrees
    assert summary["max_abs_joint_error_rad"] == pytest.approx(math.radians(20.0))
    assert summary["final_abs_joint_error_rad"] == pytest.approx(
        float(np.abs(r.q_ref[-1] - r.q[-1]).max())
    )
    assert summary["final_tip_mm"]["f1_tip"] == pytest.approx(
        (r.tip_positions[-1, 0] * 1e3).tolist()
    )
    assert summary["max_contact_force_N"] == 0.0


def test_simulate_scenario_file(tmp_path, capsys):
    path = tmp_path / "my_scenario.toml"
    path.write_text(TIP, encoding="utf-8")
    out_dir = tmp_path / "out"
    code, _, err = run(capsys, ["simulate", str(path), "--out", str(out_dir)])
    assert code == 0, err
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["scenario"] == "cli-tip"
    assert summary["samples"] == 101
    assert summary["max_contact_force_N"] > 0
    r = SimulationResult.load_npz(out_dir / "cli-tip.npz")
    assert r.metadata["impedance"] == {"kf1": 1.8089, "kf2": 1.0, "kp": 1.0, "kv": 1.0}


#: id -> (base text, old, new, field, fragment of the bad line)
BAD = {
    "unknown key": (SINE, "amplitude = 0.1", "amplitud = 0.1", "reference.amplitud", "amplitud"),
    "string where number": (SINE, "duration = 0.1", 'duration = "short"', "duration", "duration"),
    "wrong tip": (TIP, 'tip = "f1_tip"', 'tip = "index"', "reference.targets[0].tip", "index"),
    "zero stiffness": (TIP, "stiffness = 1.0", "stiffness = 0.0", "contact.stiffness", "stiffness"),
    "negative gain": (TIP, "kf1 = 1.8089", "kf1 = -1.8089", "impedance.kf1", "kf1"),
    "unknown reference type": (
        SINE,
        'type = "sine"',
        'type = "cosine"',
        "reference.type",
        "cosine",
    ),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_simulate_bad_file_is_one_located_line(tmp_path, capsys, case):
    base, old, new, field, fragment = BAD[case]
    text = base.replace(old, new)
    assert text != base
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    out_dir = tmp_path / "out"
    msg = one_line_error(*run(capsys, ["simulate", str(path), "--out", str(out_dir)]))
    assert msg.startswith(f"multifinger simulate: error: {path}:{line_of(text, fragment)}: ")
    assert f" {field} = " in msg
    assert not out_dir.exists()


def test_simulate_unstable_gains_is_one_line(tmp_path, capsys):
    path = tmp_path / "unstable.toml"
    path.write_text(TIP.replace("kv = 1.0", "kv = 0.0"), encoding="utf-8")
    msg = one_line_error(*run(capsys, ["simulate", str(path), "--out", str(tmp_path / "o")]))
    assert "kv" in msg and "eq. 74" in msg


def test_simulate_missing_file(tmp_path, capsys):
    path = tmp_path / "nowhere.toml"
    msg = one_line_error(*run(capsys, ["simulate", str(path), "--out", str(tmp_path / "o")]))
    assert str(path) in msg


def test_simulate_unknown_name_lists_the_builtins(tmp_path, capsys):
    msg = one_line_error(*run(capsys, ["simulate", "paper-test4", "--out", str(tmp_path)]))
    assert "paper-test4" in msg
    names = named_scenarios()
    assert len(names) >= 6
    for name in names:
        assert name in msg


@pytest.mark.parametrize("duration", ["-1", "0", "abc", "inf"])
def test_simulate_bad_duration(tmp_path, capsys, duration):
    msg = one_line_error(
        *run(
            capsys, ["simulate", "paper-test1-step", "--out", str(tmp_path), "--duration", duration]
        )
    )
    assert "--duration" in msg


@pytest.mark.slow
def test_subprocess_bad_file_has_no_traceback(tmp_path):
    text = TIP.replace('tip = "f1_tip"', 'tip = "f7_tip"')
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    line = cli_error_line(["simulate", str(path), "--out", str(tmp_path / "o")], tmp_path)
    assert line == (
        f"multifinger simulate: error: {path}:{line_of(text, 'f7_tip')}: "
        "reference.targets[0].tip = 'f7_tip' is invalid: must be one of f1_tip, f2_tip"
    )


# --------------------------------------------------------------------------- paper
def test_paper_quick_without_figures(tmp_path, capsys):
    out_dir = tmp_path / "paper"
    code, out, err = run(
        capsys, ["paper", "--out", str(out_dir), "--duration-scale", "0.25", "--no-figures"]
    )
    assert code == 0, err
    assert "T2 impedance: position error" in out
    assert "0.69" in out
    assert str(out_dir / "results.json") in out
    results = json.loads((out_dir / "results.json").read_text())
    for key in ("test1", "test2", "test3", "paper"):
        assert key in results
    # sine 6 s + step 2 s + three Test 2 runs of 3 s (scenario durations)
    assert results["simulated_s"] == pytest.approx(0.25 * (6.0 + 2.0 + 3 * 3.0))
    assert not list(out_dir.glob("*.png"))
    assert "figures" not in results
    assert len(list((out_dir / "runs").glob("*.npz"))) == 5


@pytest.mark.parametrize("scale", ["-1", "0", "nan", "x"])
def test_paper_bad_duration_scale(tmp_path, capsys, scale):
    out_dir = tmp_path / "paper"
    msg = one_line_error(
        *run(capsys, ["paper", "--out", str(out_dir), "--duration-scale", scale, "--no-figures"])
    )
    assert "--duration-scale" in msg
    assert not out_dir.exists()


@pytest.mark.parametrize("name", ["paper-test1-step", "tripod-hold"])
def test_summary_json_is_exactly_scenario_summary(tmp_path, capsys, name):
    from multifinger.scenarios import scenario

    code, _out, err = run(capsys, ["simulate", name, "--out", str(tmp_path), "--duration", "0.1"])
    assert code == 0, err
    written = json.loads((tmp_path / "summary.json").read_text())
    sc = scenario(name, {"duration": 0.1})
    again = json.loads(json.dumps(sc.summary(sc.run())))
    for doc in (written, again):  # the allocator's solve times are wall-clock measurements
        for key in ("solve_us_p50", "solve_us_p99"):
            doc.get("allocation", {}).pop(key, None)
    assert written == again  # the same run in the same process: every other value is exact
    assert {"scenario", "samples", "final_tip_error_mm", "torque", "substeps"} <= set(written)
    if name == "tripod-hold":
        assert written["object"]["verdict"] == "held" and written["substeps_auto"] is True


def test_simulate_without_a_grasp_prints_no_drop_verdict(tmp_path, capsys):
    text = """\
name = "free-box"
hand = "paper"
duration = 0.1
[reference]
type = "step"
final = 0.0
[object]
shape = "box"
size = [0.04, 0.04, 0.04]
mass = 0.1
position = [0.0, 0.02, -0.3]
[contact]
model = "coulomb"
[ground]
point = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
"""
    path = tmp_path / "free.toml"
    path.write_text(text)
    code, out, err = run(capsys, ["simulate", str(path), "--out", str(tmp_path / "out")])
    assert code == 0, err
    # it settles by its weight on 4 ground corners: m g / (4 k) = 0.04905 mm
    assert "object not grasped (moved 0.0491 mm)" in out and "DROPPED" not in out
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["object"]["dropped"] is None and summary["substeps"] == 2
