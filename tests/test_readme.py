"""The README's two set-up commands exist, and CI runs the test command."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks(text: str) -> list[str]:
    return re.findall(r"```bash\n(.*?)```", text, flags=re.S)


def test_ci_runs_the_readme_test_command() -> None:
    setup = ROOT.joinpath("README.md").read_text().split("## Use")[0]
    blocks = [b.strip() for b in _bash_blocks(setup)]
    assert len(blocks) == 2, "the set-up section must give exactly two commands"
    main_job, tests = blocks
    assert "examples/two_finger_paper.py" in main_job
    assert "pytest" in tests
    ci = ROOT.joinpath(".ci", "run").read_text().splitlines()
    assert tests in ci, ".ci/run must call the README's test command verbatim"


def _use_commands() -> list[list[str]]:
    """The ``multifinger ...`` lines of the README's Use section, as argument lists."""
    use = ROOT.joinpath("README.md").read_text().split("## Use")[1].split("\n## ")[0]
    lines = []
    for block in _bash_blocks(use):
        for line in block.splitlines():
            words = line.split("#")[0].split()
            if words[:1] == ["multifinger"]:
                lines.append(words[1:])
    return lines


def test_every_use_command_parses_and_the_robustness_command_is_listed() -> None:
    from multifinger.cli import get_argument_parser

    commands = _use_commands()
    assert {c[0] for c in commands} >= {"urdf", "info", "paper", "simulate", "tune", "view"}
    assert "robustness" in {c[0] for c in commands}
    parser = get_argument_parser()
    for argv in commands:
        parser.parse_args(argv)  # exits 2 (SystemExit) on a stale option


def test_what_the_use_commands_import_is_a_core_dependency() -> None:
    """``pip install .`` alone serves the README: meshcat and example-robot-data are core."""
    import tomllib

    project = tomllib.loads(ROOT.joinpath("pyproject.toml").read_text())["project"]
    core = {re.split(r"[<>=\[ ]", d, maxsplit=1)[0] for d in project["dependencies"]}
    assert {"pin", "meshcat", "example-robot-data", "pymoo", "qpsolvers", "daqp"} <= core
    # the extras that remain are for clusters and tests, and name nothing the core lacks
    extras = project["optional-dependencies"]
    assert extras["viz"] == [] and extras["allegro"] == []
