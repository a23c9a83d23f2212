"""Screenshots of the docs' scenes by headless Chromium, and the Allegro example behind one.

Split from tests/test_viz.py so that pytest-xdist runs these (the slowest
fixtures of the suite: each scene simulated and rendered twice) beside the
rest. Screenshots are test artefacts (under pytest's tmp dir); with
MULTIFINGER_UPDATE_SCREENSHOTS=1 they are also copied to docs/screenshots/
(the ones docs/visual-tour.md shows).
"""

from __future__ import annotations

import json
import os
import re
import runpy
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import needs_chromium
from multifinger.model import ALLEGRO_TIP_FRAMES
from multifinger.scenarios import Scenario
from multifinger.simulation import SimulationResult
from multifinger.viz import cli as viz_cli
from multifinger.viz.browser import Chromium, changed_fraction, load_rgb

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
DOCS_SHOTS = ROOT / "docs" / "screenshots"
UPDATE = os.environ.get("MULTIFINGER_UPDATE_SCREENSHOTS") == "1"

#: The docs' scenes: name -> CLI arguments (docs/visual-tour.md shows the same commands).
SCENES = {
    "paper-test2": ["paper", "--scenario", "paper-test2", "--at", "0.2"],
    "tripod-grasp": ["three", "--scenario", "tripod-grasp", "--at", "0.9"],
    "allegro-hold": ["--result", "{allegro}/allegro_hold.npz", "--at", "2.5"],
    "trifinger-lift": [
        "trifinger",
        "--scenario",
        "trifinger-lift",
        "--duration",
        "3.5",
        "--at",
        "3.2",
    ],
}
#: Central region compared between a scene and its empty stage (the legend and
#: Meshcat's "Open Controls" bar are outside it).
CROP = (0.05, 0.06, 0.95, 0.84)


def _view(*args: str) -> int:
    return viz_cli.main(["view", *args])


@pytest.fixture(scope="module")
def allegro_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """examples/allegro_hand.py run as its ``__main__`` (default duration), in this process.

    As tests/test_examples.py runs the other examples (``runpy``, the user's
    ``sys.argv`` and working directory): what a ``python examples/x.py`` of its
    own adds is checked there once (~2.5 s of imports each).
    """
    out = tmp_path_factory.mktemp("allegro")
    script = ROOT / "examples" / "allegro_hand.py"
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(out)
        mp.setattr(sys, "argv", [str(script), "--out", str(out)])
        try:
            runpy.run_path(str(script), run_name="__main__")
            code = 0
        except SystemExit as e:
            code = e.code
    assert code in (0, None)
    return out


@pytest.fixture(scope="module")
def shots(
    tmp_path_factory: pytest.TempPathFactory, allegro_run: Path, chromium: Chromium
) -> dict[str, dict[str, Path]]:
    """Each scene's page and screenshot, and its empty stage's (same viewer, nothing drawn).

    The pages are the docs' commands' (``--html``); their screenshots are taken in one
    Chromium (``chromium``), not one per page as ``--screenshot`` starts: the same
    picture (tests/test_viz_objects.py takes a scene with ``--screenshot`` and its empty
    stage in the shared Chromium), ~1.5 s of start-up less each.
    """
    out = tmp_path_factory.mktemp("screenshots")
    pages: dict[str, dict[str, Path]] = {}
    # The scene's page and its empty stage simulate the same scenario: run it once.
    runs: dict[str, SimulationResult] = {}
    real_run = Scenario.run

    def run_once(sc: Scenario, *args, **kwargs) -> SimulationResult:
        key = repr((sc, args, kwargs))
        if key not in runs:
            runs[key] = real_run(sc, *args, **kwargs)
        return runs[key]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Scenario, "run", run_once)
        for name, template in SCENES.items():
            args = [a.format(allegro=allegro_run) for a in template]
            entry = {}
            for kind, extra in (("scene", []), ("empty", ["--empty"])):
                html, png = out / f"{name}-{kind}.html", out / f"{name}-{kind}.png"
                assert _view(*args, *extra, "--html", str(html)) == 0
                chromium.screenshot(html, png)
                entry[f"{kind}_html"], entry[kind] = html, png
            pages[name] = entry
            if UPDATE:
                DOCS_SHOTS.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(entry["scene"], DOCS_SHOTS / f"{name}.png")
    return pages


# ---------------------------------------------------------------------- browser
@needs_chromium
@pytest.mark.parametrize("name", list(SCENES))
def test_screenshot_shows_the_hand(shots: dict[str, dict[str, Path]], name: str) -> None:
    scene, empty = shots[name]["scene"], shots[name]["empty"]
    img = load_rgb(scene)
    assert img.shape == (600, 800, 3)
    # The empty stage rendered (WebGL ran): its background gradient is there, not black.
    stage = load_rgb(empty)
    assert stage[5, 5].min() > 200 and stage.std() > 2
    share = changed_fraction(scene, empty, crop=CROP)
    assert share > 0.03, f"{name}: only {share:.1%} of the view differs from the empty stage"


@needs_chromium
def test_page_is_self_contained(shots: dict[str, dict[str, Path]]) -> None:
    # The screenshots were taken with every host name unresolvable; here the
    # page text itself: no external script, style, image or fetch.
    for entry in shots.values():
        text = entry["scene_html"].read_text(encoding="utf-8")
        assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", text, re.I)
        assert not re.search(r"""(fetch|import)\s*\(\s*["'`]https?:""", text)
        assert not re.search(r"url\(\s*['\"]?https?:", text)
        # The only http strings left are XML namespace names inside three.js.
        others = {m for m in re.findall(r"https?://[^\s\"'<>)]*", text)} - {
            "http://www.w3.org/1999/xhtml",
            "http://www.w3.org/2000/svg",
        }
        assert not others, others


# ---------------------------------------------------------------------- the Allegro hand
def test_allegro_example_holds_the_ball_palm_down(allegro_run: Path) -> None:
    summary = json.loads((allegro_run / "allegro_hold.json").read_text())
    assert summary["tip_frames"] == list(ALLEGRO_TIP_FRAMES)
    assert summary["orientation_rpy_rad"][2] == pytest.approx(-np.pi / 2)  # palm down
    assert not summary["object"]["dropped"]
    assert summary["object"]["final_position_error_mm"] < 1.0  # back after the push
    assert summary["allocation"]["failures"] == 0
    assert summary["torque"]["limited"] and summary["torque"]["saturated_fraction"] == 0.0
    # reported, not bounded: speed is benchmarks/' (a cold numba cache on a loaded
    # machine took 157 s here once, ~7 s warm)
    assert summary["wall_s"] > 0
    page = (allegro_run / "allegro_hold.html").read_text(encoding="utf-8")
    assert "allegro" in page.lower() and "mfCommands" in page
