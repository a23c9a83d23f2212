"""The viewer for real: Meshcat pages rendered by headless Chromium, the live server, the CLI.

Screenshots are test artefacts (under pytest's tmp dir); with
MULTIFINGER_UPDATE_SCREENSHOTS=1 they are also copied to docs/screenshots/
(the ones docs/visual-tour.md shows). Without Chromium the browser tests skip
(scripts/install_chromium.sh installs it; CI runs it).
"""

from __future__ import annotations

import asyncio
import dataclasses
import math
import os
import re
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import needs_chromium
from multifinger.model import ALLEGRO_TIP_FRAMES, HandModel
from multifinger.scenarios import scenario
from multifinger.spec import preset
from multifinger.viz import ForceScale, HandViewer, ViewerError, ViewObject
from multifinger.viz import cli as viz_cli
from multifinger.viz.browser import load_rgb, screenshot
from multifinger.viz.live import ChunkedRun, stream_scenario
from multifinger.viz.viewer import TIME_NODE, allegro_urdf, geometry_bounds, time_text

ROOT = Path(__file__).resolve().parents[1]
DOCS_SHOTS = ROOT / "docs" / "screenshots"
UPDATE = os.environ.get("MULTIFINGER_UPDATE_SCREENSHOTS") == "1"
#: The live view's time label as Meshcat's commands name it.
TIME_PATH = f"/meshcat/{TIME_NODE}"


def test_screenshot_needs_a_page(tmp_path: Path) -> None:
    with pytest.raises(Exception, match=r"no such page|no Chromium"):
        screenshot(tmp_path / "missing.html", tmp_path / "x.png")


@pytest.mark.slow
@needs_chromium
def test_a_shared_chromium_refuses_what_it_cannot_open_and_quits_when_closed(
    tmp_path: Path,
) -> None:
    from multifinger.viz.browser import Chromium

    page = tmp_path / "page.html"
    page.write_text("<!DOCTYPE html><html><body><p id='x'>static</p></body></html>")
    with Chromium(timeout=60) as browser:
        with pytest.raises(ViewerError, match="no such page"):
            browser.screenshot(tmp_path / "missing.html", tmp_path / "x.png")
        assert not (tmp_path / "x.png").exists()
        with pytest.raises(ViewerError, match="no such page"):
            browser.dom(tmp_path / "missing.html")
        # still serving after a refusal; a non-default size is the picture's size
        assert '<p id="x">static</p>' in browser.dom(page)
        png = browser.screenshot(page, tmp_path / "small.png", size=(320, 200))
        assert load_rgb(png).shape == (200, 320, 3)
        proc = browser._proc
    assert proc.poll() is not None  # closed: the browser quit
    with pytest.raises(ViewerError, match="closed"):
        browser.dom(page)


# ---------------------------------------------------------------------- scene content
def _animation_keys(viewer: HandViewer) -> dict[str, int]:
    cmd = viewer.recorder.animation_command
    assert cmd is not None
    return {
        a["path"]: {len(t["keys"]) for t in a["clip"]["tracks"]}.pop() for a in cmd["animations"]
    }


@pytest.mark.parametrize(("fps", "speed"), [(30.0, 1.0), (30.0, 2.0), (10.0, 0.5)])
def test_animation_has_the_right_number_of_frames(fps: float, speed: float) -> None:
    sc = scenario("paper-test2")
    result = ChunkedRun(sc, duration=1.0)
    for _ in result:
        pass
    run = result.result()
    viewer = HandViewer(sc.plant())
    viewer.add_object(sc.contact)
    viewer.play(run, fps=fps, speed=speed)
    expected = math.floor(1.0 * fps / speed + 1e-9) + 1
    assert viewer.n_frames == expected
    keys = _animation_keys(viewer)
    hand_nodes = [p for p in keys if "/hand/visuals/" in p]
    assert len(hand_nodes) == len(viewer.visual_model.geometryObjects)
    assert set(keys.values()) == {expected}  # every track: one key per frame
    assert any("force arrows: " in p and " N per m of arrow (1 cm = " in p for p in keys)
    assert np.allclose(np.diff(viewer.frame_times), speed / fps, atol=1.5e-3)


def test_camera_frames_the_hand() -> None:
    hand = HandModel.from_spec(preset("paper"))
    q = np.array([0.3, 0.5, 0.3, -0.3, -0.5, -0.3])
    viewer = HandViewer(hand)
    viewer.show(q)
    rec = viewer.recorder
    # The scene root puts the hand's bounding-box centre at the origin...
    root = np.array(rec.transform(["meshcat", "multifinger"])).reshape(4, 4).T
    pts = geometry_bounds(hand.model, viewer.visual_model, [q])
    view = pts @ root[:3, :3].T + root[:3, 3]
    assert np.allclose(0.5 * (view.min(axis=0) + view.max(axis=0)), 0.0, atol=1e-9)
    radius = float(np.linalg.norm(0.5 * (view.max(axis=0) - view.min(axis=0))))
    # ...and the camera sits a couple of hand sizes away, above it, not 3 m off.
    x, y, z = rec.properties(["Cameras", "default", "rotated", "<object>"])["position"]
    cam = np.array([x, -z, y])  # back from Meshcat's y-up camera frame
    assert radius < np.linalg.norm(cam) < 3 * radius
    assert cam[2] > 0
    assert np.allclose(cam, viewer.camera_position)
    # Meshcat's default camera (3, 1, 0) would be ~25 hand sizes away.
    assert np.linalg.norm(cam) < 0.2 * np.linalg.norm([3.0, 1.0, 0.0])


def test_markers_and_legend() -> None:
    viewer = HandViewer("three")
    sc = scenario("tripod-grasp")
    viewer.add_object(sc.contact)
    tips = viewer.hand.fingertip_positions(viewer.hand.neutral())
    viewer.add_targets(tips)
    viewer.add_forces(np.tile([0.0, 0.0, -0.02], (3, 1)))
    paths = viewer.recorder.paths()
    assert any(p.startswith("/meshcat/multifinger/object/sphere") for p in paths)
    assert sum(p.startswith("/meshcat/multifinger/targets/") for p in paths) == 3
    label = viewer.force_scale.label
    assert label == "force arrows: 0.5 N per m of arrow (1 cm = 5 mN)"
    assert sum(p.startswith(f"/meshcat/multifinger/{label}/") for p in paths) == 6
    page = viewer.to_html()
    assert label in page and "fingertip targets" in page
    empty = viewer.to_html(content=False)
    assert "multifinger/hand" not in str(viewer.recorder.commands(content=False))
    assert len(empty) < len(page)


def test_force_scale_is_round() -> None:
    assert ForceScale.for_max_force(0.055, 0.1).newtons_per_cm == 0.01
    assert (
        ForceScale.for_max_force(3.0, 0.05).label
        == "force arrows: 100 N per m of arrow (1 cm = 1 N)"
    )
    assert ForceScale.for_max_force(0.0, 0.1).newtons_per_cm == 0.1


def test_force_arrows_start_at_the_contact_with_the_stated_scale() -> None:
    viewer = HandViewer("three")
    sc = scenario("tripod-grasp")
    viewer.add_object(sc.contact)
    forces = np.array([[0.0, 0.0, -0.02], [0.01, 0.0, 0.0], [0.0, 0.015, 0.0]])  # [N]
    viewer.add_forces(forces)
    scale = viewer.force_scale
    assert scale.newtons_per_metre == pytest.approx(0.5)  # 1 cm = 5 mN
    assert scale.label.startswith("force arrows: 0.5 N per m of arrow")
    assert scale.label in viewer.to_html()  # stated in the page's legend
    rec = viewer.recorder
    centre, radius = np.array(sc.contact.center), sc.contact.radius
    tips = viewer.hand.fingertip_positions(viewer.hand.neutral())
    _, head_length, _ = viewer._arrow_dims()
    for k, tip in enumerate(viewer.tip_frames):
        base = f"meshcat/multifinger/{scale.label}/{tip}".split("/")
        m = np.array(rec.transform(base)).reshape(4, 4).T
        # the tail: the sphere's surface point under the fingertip
        d = tips[k] - centre
        assert np.allclose(m[:3, 3], centre + radius * d / np.linalg.norm(d), atol=1e-12)
        assert np.allclose(m[:3, 1], forces[k] / np.linalg.norm(forces[k]), atol=1e-12)  # +y
        shaft = np.array(rec.transform([*base, "shaft"])).reshape(4, 4).T
        head = np.array(rec.transform([*base, "head"])).reshape(4, 4).T
        length = np.linalg.norm(shaft[:3, 1]) + head_length  # shaft scaled along y, then head
        assert length == pytest.approx(np.linalg.norm(forces[k]) / scale.newtons_per_metre)
        assert head[1, 3] == pytest.approx(np.linalg.norm(shaft[:3, 1]))


def test_the_page_shows_the_simulated_time() -> None:
    sc = dataclasses.replace(scenario("paper-test2"), duration=0.5)
    run = sc.run()
    viewer = HandViewer(sc.plant())
    viewer.add_object(sc.contact)
    assert '<div id="mf-time"' not in viewer.to_html()  # no run played: no time
    viewer.play(run, fps=10, at=0.2)
    page = viewer.to_html()
    assert viewer.still_time == pytest.approx(0.2, abs=1e-9)
    assert '<div id="mf-time">t = 0.200 s</div>' in page
    times = re.search(r"var times = \[([^\]]*)\];", page).group(1)
    assert np.allclose([float(x) for x in times.split(",")], viewer.frame_times, atol=1e-6)
    assert np.allclose(viewer.frame_times, np.arange(6) * 0.1, atol=1e-9)
    assert "var fps = 10," in page
    viewer.play(run, fps=10)  # no --at: the still scene is the last frame
    assert '<div id="mf-time">t = 0.500 s</div>' in viewer.to_html()


@pytest.mark.slow
@needs_chromium
def test_the_time_overlay_follows_the_animation_in_a_browser(tmp_path: Path, chromium) -> None:
    from multifinger.viz.browser import page_dom

    sc = dataclasses.replace(scenario("paper-test2"), duration=0.5)
    run = sc.run()
    found = {}
    # the still page in a Chromium of its own (--dump-dom), the played one in the shared
    # browser (the animation runs there in virtual time too)
    for name, at, browser in (("still", 0.2, None), ("played", None, chromium)):
        viewer = HandViewer(sc.plant())
        viewer.add_object(sc.contact)
        viewer.play(run, fps=10, at=at)
        dom = page_dom(viewer.save_html(tmp_path / f"{name}.html"), browser=browser)
        found[name] = re.search(
            r'<div id="mf-time" data-source="(\w+)" data-animator-time="([^"]*)">([^<]*)</div>', dom
        )
    # the script ran (only it sets data-source); the still page keeps its frame's time
    assert found["still"].group(1, 3) == ("still", "t = 0.200 s")
    # the played one shows the frame of the animator's clock at the moment the DOM was
    # read: headless Chromium reads it at a virtual time that varies from run to run
    # (performance.now() measured 1.0-10 s, the animation still playing in about 1 run
    # of 4), so the test checks the mapping, not the instant
    source, clock, text = found["played"].groups()
    assert source == "animation" and 0.0 < float(clock) <= 0.5 + 1e-9
    frame = min(5, max(0, math.floor(float(clock) * 10 + 0.5)))  # as Math.round
    assert text == time_text(viewer.frame_times[frame])


def test_object_from_result_metadata() -> None:
    obj = ViewObject.sphere((0.1, 0.0, 0.02), 0.025)
    assert ViewObject.from_any(obj.as_dict()) == obj
    springs = ViewObject.from_any(scenario("paper-test2").contact)
    assert springs.kind == "points" and "f1_tip" in springs.anchors


# ---------------------------------------------------------------------- CLI
def _view(*args: str) -> int:
    return viz_cli.main(["view", *args])


def _one_line_error(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert _view(*args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    return err


def test_cli_errors_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert "SPEC_OR_URDF" in _one_line_error(capsys, "no-such-hand")
    assert "no such file" in _one_line_error(capsys, "paper", "--result", str(tmp_path / "x.npz"))
    assert "--tips" in _one_line_error(capsys, str(allegro_urdf()))
    assert "positive" in _one_line_error(capsys, "paper", "--speed", "0")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a result")
    assert "not a multifinger result" in _one_line_error(capsys, "paper", "--result", str(bad))
    run = tmp_path / "tripod.npz"
    scenario("tripod-grasp").run().save_npz(run)
    assert "joints" in _one_line_error(capsys, "paper", "--result", str(run))


def test_cli_wired_into_multifinger(capsys: pytest.CaptureFixture[str]) -> None:
    from multifinger import cli

    args = cli.get_argument_parser().parse_args(["view", "paper", "--html", "x.html"])
    assert args.command == "view" and args.handler is not None  # wired, meshcat present
    capsys.readouterr()
    assert cli.main(["view", "no-such-hand"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_cli_writes_a_playback_page(tmp_path: Path) -> None:
    run = tmp_path / "run.npz"
    sc = scenario("paper-test2")
    ChunkedRun(sc, duration=0.5)  # builds
    result = sc.run()
    result.save_npz(run)
    out = tmp_path / "out.html"
    assert _view("paper", "--result", str(run), "--html", str(out), "--fps", "10") == 0
    text = out.read_text(encoding="utf-8")
    assert "mfCommands" in text and "force arrows: " in text and "N per m of arrow" in text
    assert f"{math.floor(result.t[-1] * 10 + 1e-9) + 1} frames" in text


def test_cli_views_a_urdf_with_named_tips(tmp_path: Path) -> None:
    out = tmp_path / "allegro.html"
    tips = ",".join(ALLEGRO_TIP_FRAMES)
    assert _view(str(allegro_urdf()), "--tips", tips, "--html", str(out)) == 0
    assert out.stat().st_size > 1e6  # the STL meshes are embedded
    assert _view(str(allegro_urdf()), "--tips", "allegro", "--html", str(out)) == 0  # shortcut


# ---------------------------------------------------------------------- live
def _websocket_counter(url: str) -> dict:
    """Connect to Meshcat's websocket like a browser; count the messages it gets.

    Also keeps the texts of the time label (``state["times"]``): the text
    textures of the ``set_object`` commands at the label's path, in order.
    """
    import tornado.websocket
    import umsgpack

    ws_url = url.replace("http://", "ws://").split("/static")[0] + "/"
    state: dict = {"messages": 0, "connected": threading.Event(), "times": []}

    async def listen() -> None:
        conn = await tornado.websocket.websocket_connect(ws_url)
        state["connected"].set()
        while (message := await conn.read_message()) is not None:
            state["messages"] += 1
            command = umsgpack.unpackb(message) if isinstance(message, bytes) else {}
            if command.get("type") == "set_object" and command.get("path") == TIME_PATH:
                textures = command["object"].get("textures", [])
                state["times"] += [x["text"] for x in textures if x.get("type") == "_text"]

    def run() -> None:
        try:
            asyncio.run(asyncio.wait_for(listen(), 30))
        except Exception as e:  # the server going away ends the read
            state["error"] = e

    state["thread"] = threading.Thread(target=run, daemon=True)
    state["thread"].start()
    assert state["connected"].wait(10), "no websocket connection to the live server"
    return state


@pytest.mark.slow
def test_live_server_streams_frames_then_stops() -> None:
    t0 = time.monotonic()
    sc = scenario("paper-test2")
    viewer = HandViewer(sc.plant(), live=True)
    proc = viewer.vis.window.server_proc
    assert viewer.url.startswith("http://127.0.0.1:")
    client: dict = {}
    try:
        stats = stream_scenario(
            sc,
            speed=2.0,
            max_seconds=1.0,
            viewer=viewer,
            on_ready=lambda url: client.setdefault("ws", _websocket_counter(url)),
        )
    finally:
        viewer.close()
    assert proc.poll() is not None  # the server process is gone
    client["ws"]["thread"].join(10)
    assert stats.frames >= 20 and not stats.completed  # 1 s at 30 fps, cut by max_seconds
    # paced at real time: at least the 1 s shown; the cut itself is the frame count
    # (frames are due by the clock, so 31 whatever the load); the upper bound only
    # catches a stream that does not stop (6 s seen on a machine loaded 4x over)
    assert 0.9 < stats.wall_time < 15.0
    assert stats.sim_time == pytest.approx(2.0 * (stats.frames - 1) / 30, abs=0.01)
    # The browser got the scene and then every frame's updates.
    assert client["ws"]["messages"] > 5 * stats.frames
    # ... with the simulated time of each frame's sample: frame k shows the sample at
    # k * speed / fps = k / 15 s (1 ms samples: within half a step), as a recorded page.
    times = client["ws"]["times"]
    assert len(times) == stats.frames
    assert all(re.fullmatch(r"t = \d+\.\d{3} s", x) for x in times), times[:3]
    shown = np.array([float(x.split()[2]) for x in times])
    assert np.allclose(shown, np.arange(stats.frames) * 2.0 / 30, atol=1e-3)
    assert times[-1] == time_text(stats.sim_time) and viewer.shown_time == stats.sim_time
    assert time.monotonic() - t0 < 30


@pytest.mark.slow
def test_live_cli_stops_by_itself(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # In this process (the imports are paid); tests/test_lifecycle.py runs and
    # kills `view paper --live` as a real process.
    t0 = time.monotonic()
    code = viz_cli.main(
        [
            "view",
            "paper",
            "--live",
            "--speed",
            "4",
            "--max-seconds",
            "2",
            "--html",
            str(tmp_path / "live.html"),
        ]
    )
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:]
    assert "live view: http://127.0.0.1:" in out.out
    assert "streamed paper-test2" in out.out
    assert (tmp_path / "live.html").stat().st_size > 1e5
    assert time.monotonic() - t0 < 30


def test_chunked_run_matches_the_scenario_run() -> None:
    import dataclasses

    sc = dataclasses.replace(scenario("tripod-grasp"), duration=0.6)
    run = ChunkedRun(sc, chunk=0.07)
    pieces = list(run)
    assert len(pieces) == math.ceil(0.6 / 0.07)
    streamed, whole = run.result(), sc.run()
    assert streamed.n_samples == whole.n_samples
    # One simulator recording chunk after chunk: exactly the whole run.
    assert np.array_equal(streamed.t, whole.t)
    assert np.array_equal(streamed.q, whole.q)
    assert np.array_equal(streamed.contact_force, whole.contact_force)


@pytest.mark.slow
def test_paper_example_view_streams_test2(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``examples/two_finger_paper.py --view`` serves Test 2 live and returns by itself.

    The example runs as ``__main__`` in this process (as tests/test_examples.py
    runs the examples); the browser it opens is recorded, not started.
    """
    import runpy
    import webbrowser

    opened: list[str] = []
    monkeypatch.setattr(webbrowser, "open", lambda url, *a, **k: opened.append(url) or True)
    script = ROOT / "examples" / "two_finger_paper.py"
    argv = [str(script), "--out", str(tmp_path), "--duration-scale", "0.1", "--no-figures"]
    monkeypatch.setattr(sys, "argv", [*argv, "--view"])
    t0 = time.monotonic()
    with pytest.raises(SystemExit) as done:
        runpy.run_path(str(script), run_name="__main__")
    out = capsys.readouterr()
    assert done.value.code == 0, out.err[-2000:]
    assert "live view of Test 2: http://127.0.0.1:" in out.out
    assert "streamed Test 2: 9" in out.out  # 3 s at 30 fps: 90 or 91 frames
    assert opened and opened[0].startswith("http://127.0.0.1:")
    assert time.monotonic() - t0 < 60


def test_view_rejects_a_scenario_of_another_hand_before_simulating(capsys) -> None:
    from multifinger.cli import main

    code = main(["view", "paper", "--scenario", "tripod-grasp", "--html", "/nonexistent/x.html"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "scenario 'tripod-grasp' runs a hand with 9 joints" in err[0]
