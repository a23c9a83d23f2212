"""Turn a :class:`~multifinger.spec.HandSpec` into a URDF, through yourdfpy.

The names are a public contract (see ``docs/conventions.md``):

* root link ``palm`` (its frame is the paper's hand base frame);
* links ``f{i}_proximal``, ``f{i}_intermediate``, ``f{i}_distal`` and the
  massless fingertip link ``f{i}_tip`` at the contact point;
* revolute joints ``f{i}_mcp``, ``f{i}_pip``, ``f{i}_dip`` about local z, in that
  order for i = 1..N, so q is finger-major; fixed joint ``f{i}_tip_joint``.

Phalanges are drawn as cylinders along their local x, the palm as a box and the
fingertips as spheres centred on the contact point.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import yourdfpy
from lxml import etree

from multifinger.exceptions import ModelError
from multifinger.spec.finger import JOINT_SUFFIXES, PHALANX_SUFFIXES, rpy_to_matrix
from multifinger.spec.hand import HandSpec
from multifinger.spec.presets import as_spec
from multifinger.urdf.canonical import canonical_text

#: Root link name of every generated hand.
ROOT_LINK = "palm"

_COLORS = {
    "palm": (0.55, 0.57, 0.6, 1.0),
    "phalanx": (0.2, 0.45, 0.8, 1.0),
    "tip": (0.95, 0.55, 0.15, 1.0),
}


def _pose(xyz: tuple[float, ...] | np.ndarray, rpy: tuple[float, ...] = (0.0, 0.0, 0.0)):
    """4x4 homogeneous transform from a translation [m] and URDF rpy [rad]."""
    t = np.eye(4)
    t[:3, :3] = rpy_to_matrix(*rpy)
    t[:3, 3] = xyz
    return t


# A cylinder's URDF axis is z; turn it onto the phalanx's x axis.
_X_CYLINDER_RPY = (0.0, np.pi / 2, 0.0)


def hand_to_urdf(spec: HandSpec | str) -> yourdfpy.URDF:
    """Build the yourdfpy model of a hand.

    Args:
        spec: The hand, or the name of a preset (``paper``, ``three``, ``five``).

    Returns:
        A yourdfpy URDF (no scene graph is built; nothing is loaded from disk).
    """
    spec = as_spec(spec)
    materials = [
        yourdfpy.Material(name=name, color=yourdfpy.Color(rgba=np.array(rgba)))
        for name, rgba in _COLORS.items()
    ]
    palm = spec.palm
    links = [
        yourdfpy.Link(
            name=ROOT_LINK,
            inertial=yourdfpy.Inertial(
                origin=_pose(palm.center),
                mass=palm.mass,
                inertia=np.diag(palm.inertia_diagonal()),
            ),
            visuals=[
                yourdfpy.Visual(
                    name="palm_visual",
                    origin=_pose(palm.center),
                    geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=palm.size)),
                    material=yourdfpy.Material(name="palm"),
                )
            ],
            collisions=[
                yourdfpy.Collision(
                    name="palm_collision",
                    origin=_pose(palm.center),
                    geometry=yourdfpy.Geometry(box=yourdfpy.Box(size=palm.size)),
                )
            ],
        )
    ]
    joints = []
    for i, finger in enumerate(spec.fingers, start=1):
        parent = ROOT_LINK
        origin = _pose(finger.base_position, finger.base_rpy)
        for phalanx, joint_suffix, link_suffix in zip(
            finger.phalanges, JOINT_SUFFIXES, PHALANX_SUFFIXES
        ):
            link = f"f{i}_{link_suffix}"
            cylinder = yourdfpy.Geometry(
                cylinder=yourdfpy.Cylinder(radius=phalanx.radius, length=phalanx.length)
            )
            cyl_origin = _pose((phalanx.length / 2, 0.0, 0.0), _X_CYLINDER_RPY)
            links.append(
                yourdfpy.Link(
                    name=link,
                    inertial=yourdfpy.Inertial(
                        origin=_pose((phalanx.com, 0.0, 0.0)),
                        mass=phalanx.mass,
                        inertia=phalanx.inertia.matrix(),
                    ),
                    visuals=[
                        yourdfpy.Visual(
                            name=f"{link}_visual",
                            origin=cyl_origin,
                            geometry=cylinder,
                            material=yourdfpy.Material(name="phalanx"),
                        )
                    ],
                    collisions=[
                        yourdfpy.Collision(
                            name=f"{link}_collision", origin=cyl_origin, geometry=cylinder
                        )
                    ],
                )
            )
            limits = phalanx.joint
            joints.append(
                yourdfpy.Joint(
                    name=f"f{i}_{joint_suffix}",
                    type="revolute",
                    parent=parent,
                    child=link,
                    origin=origin,
                    axis=np.array([0.0, 0.0, 1.0]),
                    limit=yourdfpy.Limit(
                        effort=limits.effort,
                        velocity=limits.velocity,
                        lower=limits.lower,
                        upper=limits.upper,
                    ),
                )
            )
            parent = link
            origin = _pose((phalanx.length, 0.0, 0.0))
        # The distal link carries the fingertip sphere; the massless tip link
        # marks the contact point (Pinocchio turns it into frame f{i}_tip).
        sphere = yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=finger.tip_radius))
        distal = links[-1]
        distal.visuals.append(
            yourdfpy.Visual(
                name=f"f{i}_tip_visual",
                origin=origin,
                geometry=sphere,
                material=yourdfpy.Material(name="tip"),
            )
        )
        distal.collisions.append(
            yourdfpy.Collision(name=f"f{i}_tip_collision", origin=origin, geometry=sphere)
        )
        links.append(yourdfpy.Link(name=f"f{i}_tip"))
        joints.append(
            yourdfpy.Joint(
                name=f"f{i}_tip_joint",
                type="fixed",
                parent=parent,
                child=f"f{i}_tip",
                origin=origin,
            )
        )
    robot = yourdfpy.Robot(name=spec.name, links=links, joints=joints, materials=materials)
    return yourdfpy.URDF(robot=robot, build_scene_graph=False, load_meshes=False)


def urdf_string(spec: HandSpec | str) -> str:
    """Return the URDF text of a hand or preset.

    Deterministic on every machine: the same spec gives the same bytes, numbers
    written with 12 significant digits (:mod:`multifinger.urdf.canonical`).
    """
    return canonical_text(hand_to_urdf(spec).write_xml())


def exact_urdf_string(spec: HandSpec | str) -> str:
    """The URDF text of a hand with every number in full precision (``repr``).

    What :class:`~multifinger.model.HandModel` is built from: the model's joint
    limits are then exactly the spec's (a joint at -pi/2 is inside a -pi/2
    limit). The last digit may differ between processors; files are written
    with :func:`urdf_string`.
    """
    tree = hand_to_urdf(spec).write_xml()
    return etree.tostring(tree, xml_declaration=True, pretty_print=True, encoding="utf-8").decode()


def write_urdf(spec: HandSpec | str, path: str | Path) -> None:
    """Write the URDF of a hand or preset to ``path`` (atomically: no partial file on failure)."""
    from multifinger.io_utils import atomic_write_text

    atomic_write_text(path, urdf_string(spec), "path")


def validate_urdf(text: str) -> yourdfpy.URDF:
    """Parse URDF text with yourdfpy and check it is a valid URDF.

    Args:
        text: URDF XML.

    Returns:
        The parsed model.

    Raises:
        ModelError: If yourdfpy cannot parse it or its validation fails.
    """
    try:
        model = yourdfpy.URDF.load(
            io.BytesIO(text.encode("utf-8")), build_scene_graph=True, load_meshes=False
        )
    except Exception as e:  # yourdfpy raises assorted types on malformed XML
        raise ModelError(f"yourdfpy cannot read the URDF: {e}") from e
    if not model.validate():
        raise ModelError("yourdfpy rejects the URDF (see its log for the failing element)")
    return model
