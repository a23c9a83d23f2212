"""Every example runs (in a subprocess, as a user would run it) and succeeds."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Extra arguments that keep an example short and inside the test's tmp dir.
ARGS: dict[str, list[str]] = {
    "custom_hand.py": ["--out", "{tmp}"],
    "two_finger_paper.py": ["--out", "{tmp}", "--duration-scale", "0.25"],
    "three_finger_grasp.py": ["--out", "{tmp}", "--duration", "0.5"],
    "tune_paper_gains.py": ["--out", "{tmp}"],
    "allegro_hand.py": ["--out", "{tmp}", "--duration", "1.0"],
    "hold_object.py": ["--out", "{tmp}", "--duration", "1.5"],
    "trifinger_lift.py": ["--out", "{tmp}", "--duration", "3.2"],
}


def test_every_example_is_listed_in_the_index() -> None:
    index = (EXAMPLES / "README.md").read_text()
    for script in EXAMPLES.glob("*.py"):
        assert f"`{script.name}`" in index, f"{script.name} missing from examples/README.md"


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_example_runs(script: str, tmp_path: Path) -> None:
    args = [a.format(tmp=tmp_path) for a in ARGS.get(script, [])]
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
