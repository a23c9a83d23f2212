"""The viewer with a free object: its shape and pose, contact arrows, friction cones, ground.

Runs of tripod-hold shortened to 0.5 s (the object held by three fingertips);
the drawn scene is read back from the recorder (scene tree and animation
tracks) and compared with the recorded run. The screenshot is a test artefact;
with MULTIFINGER_UPDATE_SCREENSHOTS=1 it is also copied to
docs/screenshots/tripod-hold.png (as tests/test_viz.py does for its scenes).
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import umsgpack
from meshcat.servers.tree import find_node

from conftest import skip_without_chromium
from multifinger.objects.body_state import quaternion_to_rotation
from multifinger.scenarios import scenario
from multifinger.scenarios.grasp_sections import GroundSpec
from multifinger.simulation import SimulationResult
from multifinger.viz import HandViewer, ViewerError, ViewObject
from multifinger.viz import cli as viz_cli
from multifinger.viz.browser import changed_fraction, load_rgb
from multifinger.viz.live import ChunkedRun, stream_scenario
from multifinger.viz.object_view import Y_TO_Z, FrictionCones

ROOT = Path(__file__).resolve().parents[1]
DOCS_SHOT = ROOT / "docs" / "screenshots" / "tripod-hold.png"
UPDATE = os.environ.get("MULTIFINGER_UPDATE_SCREENSHOTS") == "1"
DURATION = 0.5  # [s] of tripod-hold: fast, and the fingertips hold the sphere throughout
OBJECT = "/meshcat/multifinger/object/free sphere (r = 25 mm)"
CONES = "/meshcat/multifinger/friction cones: mu = 0.6 ([grasp].friction)"


@pytest.fixture(scope="module")
def hold() -> tuple:
    """tripod-hold, 0.5 s: the scenario and its run."""
    sc = dataclasses.replace(scenario("tripod-hold"), duration=DURATION)
    return sc, sc.run()


def _viewer(sc, result: SimulationResult | None = None, **kw) -> HandViewer:  # type: ignore[no-untyped-def]
    viewer = HandViewer(sc.plant(), title=sc.name)
    viewer.add_scenario(sc, **kw)
    if result is not None:
        viewer.play(result, fps=30)
    return viewer


def _tracks(viewer: HandViewer) -> dict[str, dict[str, np.ndarray]]:
    """Animation tracks: path -> {"position"/"quaternion"/"scale": (frames, n) values}."""
    cmd = viewer.recorder.animation_command
    assert cmd is not None
    out: dict[str, dict[str, np.ndarray]] = {}
    for a in cmd["animations"]:
        out[a["path"]] = {
            t["name"].lstrip("."): np.array([k["value"] for k in t["keys"]], dtype=float)
            for t in a["clip"]["tracks"]
        }
    return out


def _matrix(viewer: HandViewer, path: str) -> np.ndarray:
    m = viewer.recorder.transform([p for p in path.split("/") if p])
    assert m is not None, path
    return np.array(m).reshape(4, 4).T


def _geometry(viewer: HandViewer, path: str) -> dict:
    node = find_node(viewer.recorder.tree, [p for p in path.split("/") if p])
    assert node.object is not None, path
    return umsgpack.unpackb(node.object)["object"]["geometries"][0]


def _same_rotation(q1: np.ndarray, q2: np.ndarray) -> bool:
    return bool(np.allclose(quaternion_to_rotation(q1), quaternion_to_rotation(q2), atol=1e-9))


def _modified(result: SimulationResult, **metadata) -> SimulationResult:  # type: ignore[no-untyped-def]
    other = copy.deepcopy(result)
    other.metadata.update(metadata)
    return other


# ---------------------------------------------------------------------- the object
def test_scenario_run_stores_the_object_description(hold: tuple) -> None:
    sc, result = hold
    assert result.metadata["object"] == sc.object.description()
    assert result.metadata["object"] == {"shape": "sphere", "mass": 0.05, "radius": 0.025}
    streamed = ChunkedRun(sc, chunk=0.12)
    for _ in streamed:
        pass
    joined = streamed.result()
    assert joined.objects == result.objects  # chunks join into the whole run's object series
    assert joined.metadata["object"] == result.metadata["object"]


def test_the_object_is_drawn_and_follows_the_recorded_pose(hold: tuple) -> None:
    sc, result = hold
    viewer = _viewer(sc, result)
    assert f"{OBJECT}/sphere" in viewer.recorder.paths()
    assert _geometry(viewer, f"{OBJECT}/sphere")["radius"] == pytest.approx(0.025)
    idx = viewer.frame_indices(result, 30)
    track = _tracks(viewer)[OBJECT]
    # One key per frame, at the recorded pose of that frame (hand base frame:
    # the object node hangs under the scene root, like the hand).
    assert np.allclose(track["position"], result.objects.position[idx], atol=1e-12)
    assert all(
        _same_rotation(a, b) for a, b in zip(track["quaternion"], result.objects.quaternion[idx])
    )
    assert np.ptp(track["position"][:, 1]) > 1e-5  # it moves (settles ~20 um into the grasp)
    # The still scene is the last frame.
    still = _matrix(viewer, OBJECT)
    assert np.allclose(still[:3, 3], result.objects.position[idx[-1]])
    page = viewer.to_html()
    assert "free sphere (r = 25 mm)" in page


def test_box_and_cylinder_have_their_size_and_the_cylinder_axis_is_body_z(hold: tuple) -> None:
    sc, result = hold
    spin = copy.deepcopy(result)
    # A made-up rotation about the hand's x axis, 2 rad over the run.
    angle = 4.0 * spin.t
    spin.objects.quaternion = np.stack(
        [np.sin(angle / 2), 0 * angle, 0 * angle, np.cos(angle / 2)], axis=1
    )
    spin.metadata["object"] = {"shape": "cylinder", "radius": 0.02, "length": 0.06}
    viewer = HandViewer(sc.plant())
    viewer.play(spin, fps=30)  # the shape from the metadata
    node = "/meshcat/multifinger/object/free cylinder (r = 20 mm, l = 60 mm)"
    geometry = _geometry(viewer, f"{node}/cylinder")
    assert geometry["type"] == "CylinderGeometry" and geometry["height"] == pytest.approx(0.06)
    mesh = _matrix(viewer, f"{node}/cylinder")
    assert np.allclose(mesh[:3, :3], Y_TO_Z) and np.allclose(mesh[:3, :3] @ [0, 1, 0], [0, 0, 1])
    idx = viewer.frame_indices(spin, 30)
    for k, q in enumerate(_tracks(viewer)[node]["quaternion"]):
        # Meshcat's cylinder axis (y), through both transforms, is the body z axis.
        drawn_axis = quaternion_to_rotation(q) @ mesh[:3, :3] @ [0.0, 1.0, 0.0]
        body_z = quaternion_to_rotation(spin.objects.quaternion[idx[k]])[:, 2]
        assert np.allclose(drawn_axis, body_z, atol=1e-9)
    box = HandViewer(sc.plant())
    box.add_object({"shape": "box", "size": [0.04, 0.03, 0.02], "mass": 0.1})
    g = _geometry(box, "/meshcat/multifinger/object/free box (40 x 30 x 20 mm)/box")
    assert [g["width"], g["height"], g["depth"]] == pytest.approx([0.04, 0.03, 0.02])


def _positions(geometry: dict) -> np.ndarray:
    """The vertices (V, 3) of a BufferGeometry as the recorder holds it (a msgpack Ext)."""
    array = geometry["data"]["attributes"]["position"]["array"]
    return np.frombuffer(getattr(array, "data", array), dtype=np.float32).reshape(-1, 3)


def test_capsule_and_mesh_are_drawn_as_their_triangles(hold: tuple, tmp_path: Path) -> None:
    """A capsule (trimesh's) spans r + l/2 along body z; a mesh is its hull's triangles."""
    import trimesh

    sc, _ = hold
    viewer = HandViewer(sc.plant())
    viewer.add_object({"shape": "capsule", "radius": 0.01, "length": 0.04, "mass": 0.1})
    node = "/meshcat/multifinger/object/free capsule (r = 10 mm, l = 40 mm)/capsule"
    g = _geometry(viewer, node)
    assert g["type"] == "BufferGeometry"
    xyz = _positions(g)
    assert np.allclose(xyz.min(axis=0), [-0.01, -0.01, -0.03], atol=1e-6)
    assert np.allclose(xyz.max(axis=0), [0.01, 0.01, 0.03], atol=1e-6)
    moved = trimesh.creation.box((0.04, 0.03, 0.02))
    moved.apply_translation([0.1, 0.0, 0.0])  # drawn about its centre of mass
    moved.export(tmp_path / "brick.stl")
    mesh = HandViewer(sc.plant())
    view = mesh.add_object({"shape": "mesh", "file": str(tmp_path / "brick.stl"), "mass": 0.1})
    assert view.as_dict() == {"shape": "mesh", "file": str(tmp_path / "brick.stl"), "scale": 1.0}
    g = _geometry(mesh, "/meshcat/multifinger/object/free mesh (brick.stl, 12 faces)/mesh")
    assert np.allclose(np.abs(_positions(g)).max(axis=0), [0.02, 0.015, 0.01], atol=1e-6)
    assert view.bounding_radius == pytest.approx(0.5 * math.sqrt(0.04**2 + 0.03**2 + 0.02**2))


def test_arrows_are_at_the_contact_points_and_only_while_touching(hold: tuple) -> None:
    sc, result = hold
    lifted = copy.deepcopy(result)
    half = len(lifted.t) // 2
    lifted.objects.contact_depth[half:, 0] = -1e-3  # fingertip 1 lets go half-way...
    lifted.contact_force[half:, 0] = [0.3, 0.0, 0.0]  # ...a force there must not be drawn
    viewer = _viewer(sc, lifted)
    label = viewer.force_scale.label
    tracks = _tracks(viewer)
    idx = viewer.frame_indices(lifted, 30)
    for k, tip in enumerate(viewer.tip_frames):
        base = tracks[f"/meshcat/multifinger/{label}/{tip}"]
        touching = lifted.objects.contact_depth[idx, k] > 0
        on = touching & (np.linalg.norm(lifted.contact_force[idx, k], axis=1) > 1e-9)
        assert np.allclose(base["position"][on], lifted.objects.contact_points[idx[on], k])
        head = tracks[f"/meshcat/multifinger/{label}/{tip}/head"]["scale"][:, 0]
        dot = tracks[f"/meshcat/multifinger/contacts/{tip}"]["scale"][:, 0]
        assert np.all(head[on] > 1e-3) and np.all(head[~touching] < 1e-5)
        assert np.all(dot[on] == 1.0) and np.all(dot[~touching] < 1e-5)
    assert (lifted.objects.contact_depth[idx, 0] <= 0).sum() >= 5


def test_cones_only_with_the_option(hold: tuple) -> None:
    sc, result = hold
    plain = _viewer(sc, result)
    assert not any("friction cones" in p for p in plain.recorder.paths())
    assert "friction cones" not in plain.to_html()
    viewer = _viewer(sc, result, cones=True)
    assert viewer.cones == FrictionCones(0.6, 8, "[grasp].friction")
    assert sum(p.startswith(f"{CONES}/") for p in viewer.recorder.paths()) == 3
    # The allocator's 8-edge pyramid: every edge atan(mu) from the axis (+z of its frame).
    packed = _geometry(viewer, f"{CONES}/f1_tip")["data"]["attributes"]["position"]["array"]
    vertices = np.frombuffer(packed.data, dtype=np.float32).reshape(-1, 3).astype(float)
    edges = vertices[1:9]
    aperture = np.arctan2(np.hypot(edges[:, 0], edges[:, 1]), edges[:, 2])
    assert np.allclose(aperture, math.atan(0.6), atol=1e-6)
    # scaled to be seen: as high as the sphere's radius (25 mm), past the fingertip at its apex
    assert viewer.cone_height() == pytest.approx(max(0.025, 3 * viewer._marker_size()))
    assert np.allclose(edges[:, 2], viewer.cone_height(), atol=1e-6)
    assert viewer.cone_height() > 2 * float(sc.plant().tip_radii.max())
    assert f"{viewer.cone_height() * 1e3:.3g} mm high" in viewer.to_html()
    tracks = _tracks(viewer)
    idx = viewer.frame_indices(result, 30)
    for k, tip in enumerate(viewer.tip_frames):
        cone = tracks[f"{CONES}/{tip}"]
        touching = result.objects.contact_depth[idx, k] > 0
        assert touching.sum() >= len(idx) - 1
        assert np.allclose(
            cone["position"][touching], result.objects.contact_points[idx, k][touching]
        )
        rots = np.array([quaternion_to_rotation(q) for q in cone["quaternion"][touching]])
        outward = result.objects.contact_normals[idx, k][touching]
        assert np.allclose(rots[:, :, 2], outward, atol=1e-9)  # along the OUTWARD normal
        # the whole pyramid lies outside the sphere: apex on its surface, base beyond
        centres = result.objects.position[idx][touching]
        world = np.einsum("kij,vj->kvi", rots, vertices) + cone["position"][touching][:, None]
        dist = np.linalg.norm(world - centres[:, None], axis=2)
        assert np.all(dist[:, 1:] > 0.025 + 1e-4), dist.min()  # every vertex but the apex
        assert np.allclose(dist[:, 0], 0.025, atol=2e-3)  # the apex: at the contact
    # Without a [grasp]: the plant's mu, a near-cone pyramid.
    ungrasped = dataclasses.replace(sc, grasp=None, disturbance=())
    assert FrictionCones.from_scenario(ungrasped) == FrictionCones(0.8, 32, "[contact].friction")


def test_cones_need_a_free_object(capsys: pytest.CaptureFixture[str]) -> None:
    sc = scenario("tripod-grasp")
    with pytest.raises(ViewerError, match=r"friction cones need a free object.*tripod-grasp"):
        HandViewer(sc.plant()).add_scenario(sc, cones=True)
    assert viz_cli.main(["view", "three", "--scenario", "tripod-grasp", "--cones"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "friction cones need a free object" in err[0]


def test_ground_is_a_thin_box_on_the_plane(hold: tuple) -> None:
    sc, _ = hold
    up = -sc.plant().gravity_vector / np.linalg.norm(sc.plant().gravity_vector)
    point = np.array(sc.object.position) - 0.04 * up
    grounded = dataclasses.replace(sc, ground=GroundSpec(tuple(point), tuple(up)))
    viewer = _viewer(grounded)
    assert viewer.ground is not None
    m = _matrix(viewer, "/meshcat/multifinger/ground")
    g = _geometry(viewer, "/meshcat/multifinger/ground")
    thickness = g["depth"]
    assert thickness < 0.01 * g["width"]
    assert np.allclose(m[:3, 2], up)  # box z along the normal
    top = m[:3, 3] + 0.5 * thickness * up
    assert abs(np.dot(top - point, up)) < 1e-12  # the top face is the plane
    assert "ground" in viewer.to_html()
    plain = _viewer(sc)
    assert plain.ground is None and "/meshcat/multifinger/ground" not in plain.recorder.paths()


def test_fixed_object_scenes_are_unchanged() -> None:
    sc = dataclasses.replace(scenario("tripod-grasp"), duration=0.3)
    viewer = _viewer(sc, sc.run())
    paths = viewer.recorder.paths()
    assert viewer.object is not None and viewer.object.kind == "sphere"
    assert [p for p in paths if "/object/" in p] == [
        "/meshcat/multifinger/object/sphere (r = 25 mm)"
    ]
    assert not any("friction cones" in p or p.endswith("/ground") for p in paths)
    node = find_node(
        viewer.recorder.tree, ["meshcat", "multifinger", "object", "sphere (r = 25 mm)"]
    )
    assert "depthWrite" not in umsgpack.unpackb(node.object)["object"]["materials"][0]


# ---------------------------------------------------------------------- bad input
def test_a_free_object_without_its_shape_is_one_clear_error(
    hold: tuple, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sc, result = hold
    bare = copy.deepcopy(result)
    del bare.metadata["object"]
    bare.metadata["scenario"] = "a-moved-scenario-file"
    with pytest.raises(ViewerError, match=r"free object .* no description of its shape"):
        HandViewer(sc.plant()).play(bare)
    run = tmp_path / "bare.npz"
    bare.save_npz(run)
    assert (
        viz_cli.main(["view", "three", "--result", str(run), "--html", str(tmp_path / "x.html")])
        == 2
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no description of its shape" in err[0] and "--scenario" in err[0]
    assert not (tmp_path / "x.html").exists()
    with pytest.raises(Exception, match=r"object.radius"):
        ViewObject.from_any({"shape": "sphere", "mass": 0.1})


# ---------------------------------------------------------------------- CLI, live
def test_cli_views_a_saved_run_with_cones(hold: tuple, tmp_path: Path) -> None:
    _, result = hold
    run = tmp_path / "tripod-hold.npz"
    result.save_npz(run)  # as `multifinger simulate tripod-hold --out D` writes it
    out = tmp_path / "out.html"
    assert viz_cli.main(["view", "--result", str(run), "--cones", "--html", str(out)]) == 0
    text = out.read_text(encoding="utf-8")
    assert "free sphere (r = 25 mm)" in text and "friction cones: mu = 0.6" in text


def test_live_stream_moves_the_object(hold: tuple) -> None:
    sc, _ = hold
    viewer = HandViewer(sc.plant(), title=sc.name)  # offline: the live code path, recorded
    stats = stream_scenario(sc, speed=5.0, viewer=viewer, cones=True)
    assert stats.completed and stats.result.objects is not None
    last = stats.result.objects.position[-1]
    assert np.allclose(_matrix(viewer, OBJECT)[:3, 3], last, atol=1e-4)
    assert sum(p.startswith(f"{CONES}/") for p in viewer.recorder.paths()) == 3


@pytest.mark.slow
def test_live_cli_streams_tripod_hold(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # In this process (the imports are paid): tests/test_lifecycle.py runs the live
    # view as a real process.
    t0 = time.monotonic()
    code = viz_cli.main(
        [
            "view",
            "three",
            "--scenario",
            "tripod-hold",
            "--live",
            "--cones",
            "--duration",
            str(DURATION),
            "--speed",
            "4",
            "--max-seconds",
            "1",
            "--html",
            str(tmp_path / "live.html"),
        ]
    )
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:]
    assert "streamed tripod-hold" in out.out
    page = (tmp_path / "live.html").read_text(encoding="utf-8")
    assert "free sphere (r = 25 mm)" in page and "friction cones: mu = 0.6" in page
    assert time.monotonic() - t0 < 30


# ---------------------------------------------------------------------- browser
@pytest.mark.slow
@pytest.mark.skipif(skip_without_chromium(), reason="no Chromium: run scripts/install_chromium.sh")
def test_screenshot_of_tripod_hold(tmp_path: Path, chromium) -> None:
    # The scene by the docs' command (--screenshot: a Chromium of its own, as a user's);
    # its empty stage in the shared one (tests/test_viz_screenshots.py takes all its
    # pictures there): the two ways must frame and render alike for the comparison.
    args = ["three", "--scenario", "tripod-hold", "--duration", str(DURATION), "--cones"]
    shots = {}
    for kind, extra in (("scene", []), ("empty", ["--empty"])):
        html, png = tmp_path / f"{kind}.html", tmp_path / f"{kind}.png"
        shot = ["--screenshot", str(png)] if kind == "scene" else []
        assert viz_cli.main(["view", *args, *extra, "--html", str(html), *shot]) == 0
        if kind == "empty":
            chromium.screenshot(html, png)
        shots[kind] = png
    img = load_rgb(shots["scene"])
    assert img.shape == (600, 800, 3)
    assert changed_fraction(shots["scene"], shots["empty"], crop=(0.05, 0.06, 0.95, 0.84)) > 0.03
    # The amber sphere is in the picture (red high, blue well below it).
    amber = (img[..., 0] > 200) & (img[..., 1] > 150) & (img[..., 2] < 150)
    assert amber.sum() > 2000
    if UPDATE:
        DOCS_SHOT.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shots["scene"], DOCS_SHOT)
