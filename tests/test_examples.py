"""Every example runs, as its ``__main__``, and succeeds.

The examples run in this process (``runpy``, with ``sys.argv`` and the working
directory a user would have): the worker's imports are already paid, where a
fresh interpreter per example cost ~2 s of imports each. What a subprocess
would add, a ``python examples/x.py`` of its own, is checked once here
(``custom_hand.py``); ``allegro_hand.py`` runs the same way in
tests/test_viz_screenshots.py (its default length, its JSON checked), and
``two_finger_paper.py --view`` in tests/test_viz.py.
"""

from __future__ import annotations

import runpy
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: Extra arguments that keep an example short and inside the test's tmp dir.
ARGS: dict[str, list[str]] = {
    "custom_hand.py": ["--out", "{tmp}"],
    # The example is `multifinger paper`: its run, table and results.json here; the
    # numbers (at scale 0.5) and the figures (the same reproduce(), figures=True;
    # matplotlib took ~3/4 of this test) are checked by tests/test_paper.py.
    "two_finger_paper.py": ["--out", "{tmp}", "--duration-scale", "0.1", "--no-figures"],
    "three_finger_grasp.py": ["--out", "{tmp}", "--duration", "0.5"],
    "tune_paper_gains.py": ["--out", "{tmp}"],
    # Both run their two allocators, summaries, figures and page over a short
    # run: the hold, push and lift themselves are tests/test_grasp_loop.py's and
    # tests/test_trifinger_lift.py's (full length, with their numbers checked).
    "hold_object.py": ["--out", "{tmp}", "--duration", "0.4"],
    "trifinger_lift.py": ["--out", "{tmp}", "--duration", "0.6"],
}
#: Examples run in full by another file (as their ``__main__``, as here).
RUN_ELSEWHERE = {
    "allegro_hand.py": "tests/test_viz_screenshots.py::allegro_run (default length, JSON checked)",
}
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py"))


def test_every_example_is_listed_in_the_index() -> None:
    index = (EXAMPLES / "README.md").read_text()
    for script in SCRIPTS:
        assert f"`{script}`" in index, f"{script} missing from examples/README.md"


def test_every_example_runs_somewhere() -> None:
    for script in SCRIPTS:
        assert (script in ARGS) != (script in RUN_ELSEWHERE), script
    for script, where in RUN_ELSEWHERE.items():
        path, _, name = where.partition(" ")[0].partition("::")
        text = (EXAMPLES.parent / path).read_text(encoding="utf-8")
        assert f"def {name}(" in text and f'"{script}"' in text, (script, where)


@pytest.mark.parametrize("script", [s for s in SCRIPTS if s in ARGS])
def test_example_runs(
    script: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    args = [a.format(tmp=tmp_path) for a in ARGS[script]]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "argv", [str(EXAMPLES / script), *args])
    try:
        runpy.run_path(str(EXAMPLES / script), run_name="__main__")
        code = 0
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code in (0, None), err[-3000:]
    assert "Traceback" not in err


def test_an_example_runs_as_a_user_runs_it(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "custom_hand.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    assert (tmp_path / "four_finger.urdf").is_file()
