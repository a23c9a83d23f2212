"""The ``multifinger`` command line: URDF output, ``info``, and one-line errors."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import cli_error_line
from multifinger.cli import main
from multifinger.spec import preset
from multifinger.urdf import urdf_differences, urdf_string

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"paper": "two_finger_paper", "three": "three_finger", "five": "five_finger"}
PAPER_TOML = ROOT / "robots" / "two_finger_paper" / "two_finger_paper.toml"

INERTIA_HEADER = "[fingers.phalanges.inertia]"
PHALANX_HEADER = "[[fingers.phalanges]]"


def run(capsys, argv):
    """Run the CLI in-process; return (exit code, stdout, stderr).

    argparse usage errors leave through SystemExit; both ways count.
    """
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, out, err):
    assert code == 2
    assert out == ""
    assert "Traceback" not in err
    assert err.endswith("\n")
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].strip()
    return lines[0]


# --------------------------------------------------------------------------- bad spec files
def nth_line(lines: list[str], exact: str, n: int) -> int:
    """0-based index of the n-th (1-based) line equal to ``exact``."""
    hits = [i for i, line in enumerate(lines) if line == exact]
    assert len(hits) >= n, (exact, n)
    return hits[n - 1]


def last_before(lines: list[str], index: int, prefix: str) -> int:
    """0-based index of the last line at or before ``index`` starting with ``prefix``."""
    return max(i for i in range(index + 1) if lines[i].startswith(prefix))


#: id -> (line to edit, its occurrence, new line or None to delete,
#:        field, valid-range fragment, prefix of the line the error is expected on
#:        (searched backwards from the edit; None = the edited line itself))
LINE_CASES = {
    "negative_length": (
        "length = 0.03",
        2,
        "length = -0.03",
        "fingers[1].phalanges[1].length",
        "must be > 0 [m]",
        None,
    ),
    "zero_length": (
        "length = 0.05",
        1,
        "length = 0",
        "fingers[0].phalanges[0].length",
        "must be > 0 [m]",
        None,
    ),
    "zero_mass": (
        "mass = 0.012",
        1,
        "mass = 0.0",
        "fingers[0].phalanges[2].mass",
        "must be > 0 [kg]",
        None,
    ),
    "zero_palm_mass": ("mass = 0.1", 1, "mass = 0.0", "palm.mass", "must be > 0 [kg]", None),
    "com_beyond_length": (
        "com = 0.015",
        2,
        "com = 0.031",
        "fingers[1].phalanges[1].com",
        "must be in [0, 0.03] [m]",
        None,
    ),
    "inertia_not_positive_definite": (
        "iyz = 0.0",
        4,
        "iyz = 8e-06",
        "fingers[1].phalanges[0].inertia.ixy/ixz/iyz",
        "positive definite",
        INERTIA_HEADER,
    ),
    "inertia_triangle_inequality": (
        "ixx = 1.5e-07",
        1,
        "ixx = 9e-07",
        "fingers[0].phalanges[2].inertia.ixx/iyy/izz",
        "triangle inequality",
        INERTIA_HEADER,
    ),
    "upper_not_above_lower": (
        "upper = 1.5707963267948966",
        6,
        "upper = -1.5707963267948966",
        "fingers[1].phalanges[2].joint.upper",
        "must be > lower = -1.5708 [rad]",
        None,
    ),
    "string_for_number": (
        "mass = 0.034",
        1,
        'mass = "0.034"',
        "fingers[0].phalanges[0].mass",
        "must be a number [kg]",
        None,
    ),
    "bool_for_number": (
        "tip_radius = 0.005",
        2,
        "tip_radius = false",
        "fingers[1].tip_radius",
        "must be a number [m]",
        None,
    ),
    "nan": ("width = 0.05", 1, "width = nan", "palm.width", "must be a finite number [m]", None),
    "inf": (
        "velocity = 10.0",
        3,
        "velocity = -inf",
        "fingers[0].phalanges[2].joint.velocity",
        "must be a finite number [rad/s]",
        None,
    ),
    "huge_integer": (
        "height = 0.1",
        1,
        "height = 2" + "0" * 330,
        "palm.height",
        "must be a finite number [m]",
        None,
    ),
    "base_position_two_numbers": (
        "    -0.025,",
        2,
        None,
        "fingers[1].base_position",
        "must be a list of 3 numbers [m]",
        "base_position = ",
    ),
    "base_position_string_element": (
        "    0.1,",
        1,
        '    "0.1",',
        "fingers[0].base_position[1]",
        "must be a number [m]",
        "base_position = ",
    ),
    "unknown_key": (
        "com = 0.01",
        1,
        "comm = 0.01",
        "fingers[0].phalanges[2].comm",
        "unknown key; valid keys: length, mass, com, inertia, radius, joint",
        None,
    ),
    "missing_key": (
        "height = 0.1",
        1,
        None,
        "palm.height",
        "this key is required",
        "[palm]",
    ),
    "missing_phalanx_key": (
        "com = 0.025",
        2,
        None,
        "fingers[1].phalanges[0].com",
        "this key is required",
        PHALANX_HEADER,
    ),
    "bad_name": ('name = "two_finger_paper"', 1, 'name = "two-finger"', "name", "letters", None),
}


def edit_lines(case: str) -> tuple[str, int]:
    exact, n, new, _, _, anchor = LINE_CASES[case]
    lines = PAPER_TOML.read_text(encoding="utf-8").split("\n")
    i = nth_line(lines, exact, n)
    expected = i if anchor is None else last_before(lines, i, anchor)
    if new is None:
        del lines[i]
    else:
        lines[i] = new
    return "\n".join(lines), expected + 1


@pytest.mark.parametrize("command", ["urdf", "info"])
@pytest.mark.parametrize("case", sorted(LINE_CASES))
def test_bad_spec_file(tmp_path, capsys, case, command):
    text, line = edit_lines(case)
    _, _, _, field, valid, _ = LINE_CASES[case]
    spec = tmp_path / "hand.toml"
    spec.write_text(text, encoding="utf-8")
    out_file = tmp_path / "hand.urdf"
    argv = [command, str(spec)] + (["-o", str(out_file)] if command == "urdf" else [])
    msg = assert_one_line_error(*run(capsys, argv))
    assert msg.startswith(f"multifinger {command}: error: {spec}:{line}: {field} = "), msg
    assert valid in msg
    assert not out_file.exists()


def test_zero_fingers(tmp_path, capsys):
    text = PAPER_TOML.read_text(encoding="utf-8")
    text = text[: text.index("[[fingers]]")]
    text = text.replace('name = "two_finger_paper"\n', 'name = "two_finger_paper"\nfingers = []\n')
    line = text.split("\n").index("fingers = []") + 1
    spec = tmp_path / "none.toml"
    spec.write_text(text, encoding="utf-8")
    msg = assert_one_line_error(*run(capsys, ["urdf", str(spec)]))
    assert msg.startswith(f"multifinger urdf: error: {spec}:{line}: fingers = ")
    assert "a hand needs at least 1 finger" in msg


def test_missing_fingers_key(tmp_path, capsys):
    text = PAPER_TOML.read_text(encoding="utf-8")
    spec = tmp_path / "nofingers.toml"
    spec.write_text(text[: text.index("[[fingers]]")], encoding="utf-8")
    msg = assert_one_line_error(*run(capsys, ["urdf", str(spec)]))
    expected = f"{spec}: fingers = '<missing>' is invalid: this key is required"
    assert msg == f"multifinger urdf: error: {expected}"


@pytest.mark.parametrize("phalanges", [2, 4])
def test_wrong_number_of_phalanges(tmp_path, capsys, phalanges):
    lines = PAPER_TOML.read_text(encoding="utf-8").split("\n")
    second_finger = nth_line(lines, "[[fingers]]", 2)
    first = nth_line(lines, PHALANX_HEADER, 4)  # first phalanx of finger 2
    nxt = nth_line(lines, PHALANX_HEADER, 5)
    block = lines[first:nxt]
    lines[first:nxt] = block * (phalanges - 2)
    spec = tmp_path / "phalanges.toml"
    spec.write_text("\n".join(lines), encoding="utf-8")
    msg = assert_one_line_error(*run(capsys, ["urdf", str(spec)]))
    assert msg.startswith(
        f"multifinger urdf: error: {spec}:{second_finger + 1}: fingers[1].phalanges = "
    )
    assert f"<{phalanges} phalanges>" in msg
    assert "a finger has exactly 3 phalanges" in msg


@pytest.mark.parametrize(
    "exact, n, new",
    [("[palm]", 1, "[palm"), ("com = 0.01", 2, "com = "), ("ixy = 0.0", 3, "ixy = 0.0.0")],
    ids=["header", "missing_value", "bad_float"],
)
def test_toml_syntax_error(tmp_path, capsys, exact, n, new):
    lines = PAPER_TOML.read_text(encoding="utf-8").split("\n")
    i = nth_line(lines, exact, n)
    lines[i] = new
    spec = tmp_path / "syntax.toml"
    spec.write_text("\n".join(lines), encoding="utf-8")
    msg = assert_one_line_error(*run(capsys, ["urdf", str(spec)]))
    assert msg.startswith(f"multifinger urdf: error: {spec}:{i + 1}: TOML syntax error: ")


@pytest.mark.parametrize("content", ["", "\n  \n"])
def test_empty_file(tmp_path, capsys, content):
    spec = tmp_path / "empty.toml"
    spec.write_text(content, encoding="utf-8")
    msg = assert_one_line_error(*run(capsys, ["urdf", str(spec)]))
    assert msg.startswith(f"multifinger urdf: error: {spec}: ")
    assert "empty" in msg


@pytest.mark.parametrize("command", ["urdf", "info"])
def test_missing_file(tmp_path, capsys, command):
    spec = tmp_path / "missing.toml"
    msg = assert_one_line_error(*run(capsys, [command, str(spec)]))
    assert msg == f"multifinger {command}: error: {spec}: no such file"


def test_directory_as_spec(tmp_path, capsys):
    msg = assert_one_line_error(*run(capsys, ["urdf", str(tmp_path)]))
    assert "cannot read the file" in msg


def test_binary_file(tmp_path, capsys):
    spec = tmp_path / "binary.toml"
    spec.write_bytes(b"\x80\x81\xff not utf-8\n\n")
    msg = assert_one_line_error(*run(capsys, ["urdf", str(spec)]))
    assert msg.startswith(f"multifinger urdf: error: {spec}: cannot read the file")


def test_integer_over_python_digit_limit(tmp_path, capsys):
    text = PAPER_TOML.read_text(encoding="utf-8").replace(
        "height = 0.1\n", "height = " + "9" * 5000 + "\n", 1
    )
    spec = tmp_path / "digits.toml"
    spec.write_text(text, encoding="utf-8")
    msg = assert_one_line_error(*run(capsys, ["urdf", str(spec)]))
    assert msg.startswith(f"multifinger urdf: error: {spec}")


@pytest.mark.parametrize("name", ["six", "Paper", "robots/nope"])
def test_unknown_preset(capsys, name):
    msg = assert_one_line_error(*run(capsys, ["urdf", name]))
    assert msg.startswith("multifinger urdf: error: SPEC = ")
    assert "must be a preset (paper, three, five) or a TOML specification file" in msg


@pytest.mark.parametrize(
    "argv",
    [["frobnicate", "paper"], [], ["urdf"], ["info"], ["urdf", "paper", "--bogus"]],
    ids=["unknown_subcommand", "no_subcommand", "urdf_no_spec", "info_no_spec", "unknown_option"],
)
def test_usage_errors(capsys, argv):
    msg = assert_one_line_error(*run(capsys, argv))
    assert msg.startswith("multifinger")
    assert "error:" in msg
    if argv and argv[0] == "frobnicate":
        assert "frobnicate" in msg


def test_output_into_missing_directory(tmp_path, capsys):
    out_file = tmp_path / "no" / "such" / "dir" / "hand.urdf"
    msg = assert_one_line_error(*run(capsys, ["urdf", "paper", "-o", str(out_file)]))
    assert msg.startswith("multifinger urdf: error: ")
    assert str(out_file) in msg
    assert not out_file.parent.exists()


def test_output_onto_a_directory(tmp_path, capsys):
    assert_one_line_error(*run(capsys, ["urdf", "paper", "-o", str(tmp_path)]))


@pytest.mark.slow
def test_subprocess_bad_spec_has_no_traceback(tmp_path):
    text, line = edit_lines("negative_length")
    spec = tmp_path / "bad.toml"
    spec.write_text(text, encoding="utf-8")
    out_file = tmp_path / "bad.urdf"
    error = cli_error_line(["urdf", str(spec), "-o", str(out_file)], tmp_path)
    assert error == (
        f"multifinger urdf: error: {spec}:{line}: fingers[1].phalanges[1].length = -0.03 "
        "is invalid: must be > 0 [m]"
    )
    assert not out_file.exists()


# --------------------------------------------------------------------------- success paths
@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_urdf_from_preset_matches_committed(tmp_path, capsys, name):
    committed = ROOT / "robots" / ROBOTS[name] / f"{ROBOTS[name]}.urdf"
    out_file = tmp_path / "x.urdf"
    code, out, err = run(capsys, ["urdf", name, "-o", str(out_file)])
    assert (code, out, err) == (0, "", "")
    # as documents, numbers to 1e-9: the last digit may differ on another processor
    assert urdf_differences(out_file.read_text(), committed.read_text()) == []


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_urdf_from_toml_matches_committed(tmp_path, capsys, monkeypatch, name):
    robot = ROBOTS[name]
    committed = (ROOT / "robots" / robot / f"{robot}.urdf").read_text()
    # relative path, as in the issue: multifinger urdf robots/five_finger/five_finger.toml -o x.urdf
    monkeypatch.chdir(ROOT)
    out_file = tmp_path / "x.urdf"
    code, out, err = run(capsys, ["urdf", f"robots/{robot}/{robot}.toml", "-o", str(out_file)])
    assert (code, out, err) == (0, "", "")
    assert urdf_differences(out_file.read_text(), committed) == []
    # and an absolute path
    out_abs = tmp_path / "y.urdf"
    code, _, _ = run(
        capsys, ["urdf", str(ROOT / "robots" / robot / f"{robot}.toml"), "-o", str(out_abs)]
    )
    assert code == 0
    assert out_abs.read_bytes() == out_file.read_bytes()  # one process: the same bytes


@pytest.mark.parametrize("stdout_args", [[], ["-o", "-"]])
def test_urdf_to_stdout(capsys, stdout_args):
    committed = (ROOT / "robots" / "five_finger" / "five_finger.urdf").read_text(encoding="utf-8")
    code, out, err = run(capsys, ["urdf", "five", *stdout_args])
    assert code == 0
    assert err == ""
    assert urdf_differences(out, committed) == []
    assert out == urdf_string(preset("five"))
    assert out.lstrip().startswith("<?xml") or out.lstrip().startswith("<robot")
    assert '<robot name="five_finger"' in out


def test_urdf_of_edited_toml_differs(tmp_path, capsys):
    """The TOML really drives the URDF (not the preset of the same name)."""
    text = PAPER_TOML.read_text(encoding="utf-8").replace("length = 0.05\n", "length = 0.06\n", 1)
    spec = tmp_path / "longer.toml"
    spec.write_text(text.replace("com = 0.025\n", "com = 0.03\n", 1), encoding="utf-8")
    code, out, _ = run(capsys, ["urdf", str(spec)])
    assert code == 0
    committed = (ROOT / "robots" / "two_finger_paper" / "two_finger_paper.urdf").read_text()
    assert out != committed
    assert "0.06" in out


def test_info_paper(capsys):
    code, out, err = run(capsys, ["info", "paper"])
    assert code == 0
    assert err == ""
    assert "fingers: 2" in out
    tips = re.findall(r"(f\d_tip): \(\s*(-?[\d.]+),\s*(-?[\d.]+),\s*(-?[\d.]+)\)", out)
    assert tips == [
        ("f1_tip", "135.00", "100.00", "-25.00"),
        ("f2_tip", "-135.00", "100.00", "-25.00"),
    ]


def test_info_from_toml(capsys):
    code, out, _ = run(capsys, ["info", str(ROOT / "robots" / "five_finger" / "five_finger.toml")])
    assert code == 0
    assert "fingers: 5" in out
    assert len(re.findall(r"f\d_tip: \(", out)) == 5
