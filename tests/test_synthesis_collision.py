"""The synthesis' collision geometry (synthesis/collision.py) against independent truths."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest
import trimesh

from multifinger.model import resolve_hand
from multifinger.model.allegro import example_robot_data_file
from multifinger.synthesis.collision import trim_boxes_to_visuals
from multifinger.synthesis.search import collision_for

MESHES = "allegro_hand_description/meshes"


def _one_box(half, placement=None) -> pin.GeometryModel:
    geometry = pin.GeometryModel()
    geometry.addGeometryObject(
        pin.GeometryObject("b", 0, 0, placement or pin.SE3.Identity(), coal.Box(*(2 * half)))
    )
    return geometry


def test_a_box_is_cut_to_its_visual_mesh_and_no_further():
    """A 2 x 2 x 2 box whose mesh ends at z = 0.5: the box ends there; a mesh filling the
    box or missing it leaves it as it is."""
    rng = np.random.default_rng(0)
    placement = pin.SE3(pin.exp3(np.array([0.3, -0.2, 0.5])), np.array([0.1, 0.2, 0.3]))
    mesh = rng.uniform([-1.5, -1.5, -1.5], [1.5, 1.5, 0.5], (400, 3))
    mesh[:8] = [[sx, sy, sz] for sx in (-1.5, 1.5) for sy in (-1.5, 1.5) for sz in (-1.5, 0.5)]
    world = mesh @ placement.rotation.T + placement.translation  # the mesh in the joint frame
    geometry = _one_box(np.ones(3), placement)
    assert len(trim_boxes_to_visuals(geometry, {0: world})) == 1
    g = geometry.geometryObjects[0]
    np.testing.assert_allclose(g.geometry.halfSide, [1.0, 1.0, 0.75], atol=1e-12)
    # the new box's centre is the old frame's (0, 0, -0.25), its axes the old ones
    np.testing.assert_allclose(g.placement.rotation, placement.rotation, atol=1e-12)
    np.testing.assert_allclose(g.placement.translation, placement.act(np.array([0, 0, -0.25])))
    full = _one_box(np.ones(3))
    assert trim_boxes_to_visuals(full, {0: rng.uniform(-2, 2, (50, 3))}) == []
    assert trim_boxes_to_visuals(full, {0: rng.uniform(5, 6, (50, 3))}) == []
    np.testing.assert_allclose(full.geometryObjects[0].geometry.halfSide, np.ones(3))


def _allegro_boxes() -> dict[str, tuple[pin.SE3, np.ndarray]]:
    hand = resolve_hand("allegro")
    out = {}
    for g in collision_for(hand).geometry.geometryObjects:
        if isinstance(g.geometry, coal.Box):
            out[hand.model.frames[g.parentFrame].name] = (
                g.placement,
                np.asarray(g.geometry.halfSide),
            )
    return out


@pytest.mark.parametrize("link, stl, urdf_length", [
    ("link_3.0", "link_3.0", 0.0267), ("link_7.0", "link_3.0", 0.0267),
    ("link_11.0", "link_3.0", 0.0267), ("link_15.0", "link_15.0", 0.0423),
])  # fmt: skip
def test_allegro_distal_boxes_end_where_the_distal_link_does(link, stl, urdf_length):
    """The URDF's distal boxes run from the joint to the fingertip centre (26.7 mm, the
    thumb 42.3 mm); the distal link's STL ends 11 mm before it, where the tip's 12 mm
    sphere begins: the box now ends at the STL's end (read by trimesh, not Pinocchio)."""
    placement, half = _allegro_boxes()[link]
    mesh = trimesh.load(example_robot_data_file(f"{MESHES}/{stl}.STL"))
    z_end = float(mesh.vertices[:, 2].max())
    assert z_end < urdf_length - 0.010
    assert placement.translation[2] + half[2] == pytest.approx(z_end, abs=1e-9)
    assert placement.translation[2] - half[2] == pytest.approx(0.0, abs=1e-9)  # the joint
    # every vertex of the link's mesh inside the URDF box stays inside the trimmed box
    urdf_half = np.array([0.0098, 0.01375, urdf_length / 2])
    local = mesh.vertices - [0.0, 0.0, urdf_length / 2]
    inside = np.all(np.abs(local) <= urdf_half + 1e-12, axis=1)
    assert inside.sum() > 50
    trimmed = np.abs(mesh.vertices[inside] - placement.translation) <= half + 1e-9
    assert trimmed.all()
