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
