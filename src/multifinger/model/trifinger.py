r"""The TriFinger platform (TriFingerEdu): three example-robot-data fingers, one URDF.

example-robot-data ships one finger of the open-source TriFinger platform,
``finger_edu_description/robots/finger_edu.urdf`` (three revolute joints
*upper*, *middle*, *lower*; fingertip link ``finger_tip_link``; STL meshes).
:func:`trifinger_urdf_string` composes three copies of it into one URDF with
yourdfpy, placed as in the published TriFingerEdu model, and :func:`trifinger`
loads that URDF with :meth:`HandModel.from_urdf`.

Placement (robot_properties_fingers, ``xacro/edu/trifingeredu.urdf.xacro``):
the root link ``base_link`` is the platform frame, on the arena floor at its
centre, z up. Finger :math:`\theta \in \{0, 120, 240\}` has its base frame at
:math:`R_z(-\theta)\,(-0.0455, 0, 0.283)` m, turned by :math:`R_z(-\theta)`
(the published file turns by minus the finger's name), where
0.283 m = 0.363 - 0.08 is the height of the finger bases above the floor and
0.0455 m = 0.0195 + 0.006 + 0.02 their offset from the vertical centre axis.

Choices, all documented in ``docs/hands.md``:

* joint limits: the platform's software limits (``trifinger_simulation``,
  ``trifingerpro_limits.py``) upper [-0.33, 1.0], middle [0, 1.57], lower
  [-2.7, 0] rad, inside the URDF's own ±π/2, ±π/2, ±π (``joint_limits="urdf"``
  keeps those); every joint's effort limit is the platform's 0.396 N m and its
  velocity limit 10 rad/s;
* the lower link's principal moment :math:`I_{zz} = 0` (MuJoCo refuses it) is
  set to :data:`LOWER_LINK_IZZ` = 2.16e-6 kg m²: the file's inertia is the
  Solo lower leg's rounded to 5 decimals (its comment says so), and
  example-robot-data's ``solo_description`` gives that leg's
  :math:`I_{zz}` = 2.16e-6 kg m², which also satisfies the triangle inequality;
* the fingertip is a sphere of radius :data:`TIP_RADIUS` = 9.5 mm centred on the
  tip frame: the vertices of ``lower_link.stl`` below the tip centre lie 9.4 to
  9.5 mm from it (the URDF's tip link has no collision geometry).

The **TriFingerPro** (:func:`trifingerpro`), the robot of the Real Robot
Challenge 2020, is not composed: robot_properties_fingers (PyPI
``robot-properties-fingers``, the TriFinger maintainers' models) ships it
whole as ``urdf/pro/trifingerpro.urdf``, which :func:`trifingerpro_to_urdf`
takes with the platform's torque and velocity limits (see its docstring).
"""

from __future__ import annotations

import copy
import math
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yourdfpy
from lxml import etree

from multifinger.exceptions import ModelError, SpecError
from multifinger.model.allegro import example_robot_data_file
from multifinger.model.hand_model import HandModel
from multifinger.model.orientation import STANDARD_GRAVITY, Orientation
from multifinger.urdf.canonical import canonical_text

#: The single finger in example-robot-data (below ``share/example-robot-data/robots/``).
FINGER_EDU_URDF = "finger_edu_description/robots/finger_edu.urdf"
#: Name of the composed robot and of its root link (the platform frame, z up).
ROBOT_NAME = "trifinger"
ROOT_LINK = "base_link"
#: The fingers, named by their angle about the vertical axis [deg].
FINGER_ANGLES_DEG = (0, 120, 240)
#: Fingertip frames, one per finger, in q order.
TRIFINGER_TIP_FRAMES = tuple(f"finger{a}_tip" for a in FINGER_ANGLES_DEG)
#: Height of each finger's base frame above the floor [m] (0.363 - 0.08).
FINGER_BASE_HEIGHT = 0.283
#: x of each finger's base frame in its turned frame [m]: -(0.0195 + 0.006 + 0.02).
FINGER_BASE_OFFSET = -0.0455
#: Joint position limits (lower, upper) [rad] of the upper, middle, lower joint:
#: the platform's software limits.
JOINT_LIMITS = ((-0.33, 1.0), (0.0, 1.57), (-2.7, 0.0))
#: The platform's initial joint position of each finger [rad].
INITIAL_POSITION = (0.0, 0.9, -1.7)
#: The platform's software torque limit of every joint [N m].
TORQUE_LIMIT = 0.396
#: The platform's joint velocity limit [rad/s].
VELOCITY_LIMIT = 10.0
#: Fingertip sphere radius [m], centred on the tip frame.
TIP_RADIUS = 0.0095
#: I_zz of the lower link in the composed URDF [kg m^2] (0 in finger_edu.urdf).
LOWER_LINK_IZZ = 2.16e-6
#: Hand orientation putting gravity along -z of the platform frame: the
#: framework's earth has y up, so the platform's z axis is turned onto it.
TRIFINGER_UPRIGHT = Orientation(roll=-math.pi / 2)

# Per-finger colours of the published TriFingerEdu model.
_COLORS = {0: (0.6, 0.0, 0.0, 1.0), 120: (0.0, 0.6, 0.0, 1.0), 240: (0.0, 0.0, 0.6, 1.0)}
_REVOLUTE = (
    "finger_base_to_upper_joint",
    "finger_upper_to_middle_joint",
    "finger_middle_to_lower_joint",
)


def _rename(name: str, angle: int) -> str:
    """``finger_upper_link`` -> ``finger120_upper_link``; the tip link -> ``finger120_tip``."""
    if name == "finger_tip_link":
        return f"finger{angle}_tip"
    return f"finger{angle}_" + name.removeprefix("finger_")


def _placement(angle_deg: float) -> np.ndarray:
    """4x4 pose of a finger's base frame in the platform frame (published xacro)."""
    a = -math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    t = np.eye(4)
    t[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    t[:3, 3] = [FINGER_BASE_OFFSET * c, FINGER_BASE_OFFSET * s, FINGER_BASE_HEIGHT]
    return t


def trifinger_joint_names() -> list[str]:
    """The nine revolute joints in q order (finger 0, 120, 240; upper, middle, lower)."""
    return [_rename(j, a) for a in FINGER_ANGLES_DEG for j in _REVOLUTE]


def trifinger_initial_position() -> np.ndarray:
    """The platform's initial configuration, (0, 0.9, -1.7) rad per finger, (9,)."""
    return np.tile(INITIAL_POSITION, len(FINGER_ANGLES_DEG)).astype(float)


@lru_cache(maxsize=1)
def _finger_edu() -> yourdfpy.Robot:
    path = example_robot_data_file(FINGER_EDU_URDF)
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    except Exception as e:  # yourdfpy raises assorted types on malformed files
        raise ModelError(f"{path}: yourdfpy cannot read finger_edu.urdf: {e}") from e
    return urdf.robot


def trifinger_to_urdf(
    *,
    torque_limit: float = TORQUE_LIMIT,
    joint_limits: Literal["platform", "urdf"] = "platform",
) -> yourdfpy.URDF:
    """Compose the three fingers into one yourdfpy model.

    Each finger's links and joints are copied from ``finger_edu.urdf`` with the
    prefix ``finger{angle}_`` (``finger_`` dropped, the tip link named
    ``finger{angle}_tip``); the file's own ``base_link`` and ``base_to_finger``
    joint are replaced by the fixed joint ``finger{angle}_base_joint`` from the
    root link. Mesh file names are kept (``package://example-robot-data/...``).

    Args:
        torque_limit: Effort limit of every joint [N m], > 0.
        joint_limits: ``"platform"`` (the software limits :data:`JOINT_LIMITS`)
            or ``"urdf"`` (finger_edu.urdf's own limits).

    Raises:
        SpecError: If ``torque_limit`` is not a finite number > 0 or
            ``joint_limits`` is unknown.
        ModelError: If example-robot-data or its finger_edu.urdf is missing.
    """
    if not (isinstance(torque_limit, (int, float)) and math.isfinite(torque_limit)):
        raise SpecError("torque_limit", torque_limit, "must be a finite number > 0 [N m]")
    if torque_limit <= 0.0:
        raise SpecError("torque_limit", torque_limit, "must be a finite number > 0 [N m]")
    if joint_limits not in ("platform", "urdf"):
        raise SpecError("joint_limits", joint_limits, "must be 'platform' or 'urdf'")
    finger = _finger_edu()
    links = [yourdfpy.Link(name=ROOT_LINK)]
    joints: list[yourdfpy.Joint] = []
    materials = []
    for angle in FINGER_ANGLES_DEG:
        material = f"finger{angle}_material"
        materials.append(
            yourdfpy.Material(name=material, color=yourdfpy.Color(rgba=np.array(_COLORS[angle])))
        )
        for link in finger.links:
            if link.name == "base_link":
                continue
            new = copy.deepcopy(link)
            new.name = _rename(link.name, angle)
            for visual in new.visuals:
                visual.material = yourdfpy.Material(name=material)
            if link.name == "finger_lower_link" and new.inertial is not None:
                if new.inertial.inertia[2, 2] == 0.0:
                    new.inertial.inertia[2, 2] = LOWER_LINK_IZZ
            links.append(new)
        joints.append(
            yourdfpy.Joint(
                name=f"finger{angle}_base_joint",
                type="fixed",
                parent=ROOT_LINK,
                child=_rename("finger_base_link", angle),
                origin=_placement(angle),
            )
        )
        for joint in finger.joints:
            if joint.name == "base_to_finger":
                continue
            new = copy.deepcopy(joint)
            new.name = _rename(joint.name, angle)
            new.parent, new.child = _rename(joint.parent, angle), _rename(joint.child, angle)
            if new.type == "revolute":
                k = _REVOLUTE.index(joint.name)
                lower, upper = (
                    JOINT_LIMITS[k]
                    if joint_limits == "platform"
                    else (new.limit.lower, new.limit.upper)
                )
                new.limit = yourdfpy.Limit(
                    effort=float(torque_limit),
                    velocity=VELOCITY_LIMIT,
                    lower=float(lower),
                    upper=float(upper),
                )
            joints.append(new)
    robot = yourdfpy.Robot(name=ROBOT_NAME, links=links, joints=joints, materials=materials)
    # The null handler writes mesh file names as they are (yourdfpy's default
    # handler would try to resolve them, and write machine-specific paths).
    return yourdfpy.URDF(
        robot=robot,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )


def trifinger_urdf_string(
    *,
    torque_limit: float = TORQUE_LIMIT,
    joint_limits: Literal["platform", "urdf"] = "platform",
) -> str:
    """The composed TriFinger URDF text (same arguments, same bytes on every machine).

    Numbers are written with 12 significant digits
    (:mod:`multifinger.urdf.canonical`); :func:`trifinger` builds its model from
    the same document in full precision.

    Args:
        torque_limit: Effort limit of every joint [N m], > 0.
        joint_limits: ``"platform"`` or ``"urdf"`` (see :func:`trifinger_to_urdf`).
    """
    return canonical_text(_trifinger_tree(torque_limit, joint_limits))


def _trifinger_tree(torque_limit: float, joint_limits: str) -> etree._ElementTree:
    tree = trifinger_to_urdf(torque_limit=torque_limit, joint_limits=joint_limits).write_xml()
    comment = etree.Comment(
        " Generated by multifinger (multifinger urdf trifinger): three copies of "
        "example-robot-data's finger_edu.urdf placed as in robot_properties_fingers' "
        "trifingeredu.urdf.xacro; lower-link izz = 2.16e-6 kg m^2 (0 in finger_edu.urdf); "
        "see docs/hands.md. "
    )
    tree.getroot().insert(0, comment)
    return tree


def mesh_package_dirs() -> list[str]:
    """Folders that resolve the URDF's ``package://example-robot-data/...`` mesh paths.

    Pass them as ``package_dirs`` to Pinocchio's geometry loaders.
    """
    # .../share/example-robot-data/robots/finger_edu_description/robots/finger_edu.urdf
    return [str(example_robot_data_file(FINGER_EDU_URDF).parents[4])]


def trifinger(
    *,
    orientation: Orientation | None = None,
    gravity: float = STANDARD_GRAVITY,
    torque_limit: float = TORQUE_LIMIT,
    tip_radius: float | None = None,
    joint_limits: Literal["platform", "urdf"] = "platform",
) -> HandModel:
    """The TriFinger platform: 9 joints, fingertip frames ``finger0_tip``, ...

    The composed URDF (:func:`trifinger_urdf_string`) is written to a temporary
    file and loaded with :meth:`HandModel.from_urdf`. The joints are in the
    order of :func:`trifinger_joint_names`; :attr:`HandModel.finger_slices`
    are ``0:3``, ``3:6``, ``6:9``.

    Args:
        orientation: Platform orientation with respect to the earth; default
            :data:`TRIFINGER_UPRIGHT` (gravity along -z of the platform frame).
        gravity: Gravity magnitude [m/s^2].
        torque_limit: Effort limit of every joint [N m] (the platform's 0.396).
        tip_radius: Fingertip sphere radius [m] (:attr:`HandModel.tip_radii`);
            default :data:`TIP_RADIUS`.
        joint_limits: ``"platform"`` (software limits) or ``"urdf"``.

    Raises:
        SpecError: If an argument is out of range.
        ModelError: If example-robot-data is missing.
    """
    radius = TIP_RADIUS if tip_radius is None else tip_radius
    _check_tip_radius(radius, tip_radius)
    tree = _trifinger_tree(torque_limit, joint_limits)  # full precision, not the file's digits
    return _hand_of_tree(tree, "trifinger", TRIFINGER_TIP_FRAMES, radius, orientation, gravity)


def _check_tip_radius(radius: object, given: object) -> None:
    """Refuse a fingertip radius that is not a finite number in [0, 0.1] m (naming ``given``)."""
    if not (isinstance(radius, (int, float)) and math.isfinite(radius) and 0.0 <= radius <= 0.1):
        raise SpecError("tip_radius", given, "must be a finite number in [0, 0.1] [m]")


def _hand_of_tree(
    tree: Any,
    name: str,
    tips: tuple[str, ...],
    radius: float,
    orientation: Orientation | None,
    gravity: float,
) -> HandModel:
    """The :class:`HandModel` of a composed URDF tree (written to a temporary file, loaded)."""
    text = etree.tostring(tree, xml_declaration=True, encoding="utf-8").decode("utf-8")
    with tempfile.TemporaryDirectory(prefix=f"multifinger-{name}-") as tmp:
        path = Path(tmp) / f"{name}.urdf"
        path.write_text(text, encoding="utf-8")
        return HandModel.from_urdf(
            path,
            tips,
            orientation=orientation or TRIFINGER_UPRIGHT,
            gravity=gravity,
            implausible_inertia="error",
            tip_radii=[float(radius)] * len(tips),
        )


# ---------------------------------------------------------------------- TriFingerPro
#: The TriFingerPro in robot_properties_fingers (below its ``urdf/`` folder).
TRIFINGERPRO_URDF = "pro/trifingerpro.urdf"
#: Name of the TriFingerPro model (the URDF's robot name).
PRO_ROBOT_NAME = "trifingerpro"
#: The TriFingerPro's fingertip frames, one per finger, in q order (the URDF's tip links).
TRIFINGERPRO_TIP_FRAMES = tuple(f"finger_tip_link_{a}" for a in FINGER_ANGLES_DEG)
#: Height of the TriFingerPro's upper holder (the fingers' upper joints) above the floor
#: [m] (the URDF's ``base_to_upper_holder_joint``).
PRO_HOLDER_HEIGHT = 0.29
#: Vertices of the tip's collision mesh below the tip frame must lie this close to one
#: sphere about it for :func:`trifingerpro_tip_radius` to call it one [m].
TIP_SPHERE_TOLERANCE = 1e-4


def _rpf() -> Any:
    """The ``robot_properties_fingers`` module, or a :class:`ModelError` saying how to get it."""
    try:
        import robot_properties_fingers
    except ImportError:
        raise ModelError(
            "robot-properties-fingers is not installed: pip install robot-properties-fingers "
            "(a dependency of multifinger: the TriFinger maintainers' official models)"
        ) from None
    return robot_properties_fingers


def trifingerpro_urdf_path() -> Path:
    """robot_properties_fingers' ``urdf/pro/trifingerpro.urdf`` (installed with the package).

    Raises:
        ModelError: If robot-properties-fingers is missing or has no such file.
    """
    path = Path(_rpf().get_urdf_base_path("pro")) / Path(TRIFINGERPRO_URDF).name
    if not path.is_file():
        raise ModelError(f"robot-properties-fingers has no file {TRIFINGERPRO_URDF!r} ({path})")
    return path


def pro_mesh_package_dirs() -> list[str]:
    """Folders that resolve the Pro URDF's ``package://robot_properties_fingers/...`` mesh paths.

    Pass them as ``package_dirs`` to Pinocchio's geometry loaders: the folder
    that holds the installed ``robot_properties_fingers`` package.
    """
    return [str(Path(_rpf().__file__).resolve().parents[1])]


def _package_file(filename: str) -> Path:
    """The file of a ``package://robot_properties_fingers/...`` name."""
    prefix = "package://"
    if not filename.startswith(prefix):
        return Path(filename)
    return Path(pro_mesh_package_dirs()[0]) / filename.removeprefix(prefix)


@lru_cache(maxsize=1)
def _finger_pro() -> yourdfpy.Robot:
    path = trifingerpro_urdf_path()
    try:
        urdf = yourdfpy.URDF.load(str(path), build_scene_graph=False, load_meshes=False)
    except Exception as e:  # yourdfpy raises assorted types on malformed files
        raise ModelError(f"{path}: yourdfpy cannot read trifingerpro.urdf: {e}") from e
    return urdf.robot


@lru_cache(maxsize=1)
def trifingerpro_tip_radius() -> float:
    r"""The TriFingerPro's fingertip radius [m], read from the URDF's tip collision mesh.

    The URDF gives the tip link ``finger_tip_link_0`` one collision mesh,
    ``meshes/pro/tip_sim.stl`` (a hemisphere on a short stem), at the tip
    frame. Its vertices at or below the frame's origin (z <= 0 in the tip
    frame) all lie at one distance from it, within
    :data:`TIP_SPHERE_TOLERANCE`: that distance, rounded to a micrometre
    (10.0 mm), is the radius of a sphere centred on the tip frame.

    Raises:
        ModelError: If the mesh is missing, cannot be read, or is no sphere about the frame.
    """
    import trimesh

    link = next(lk for lk in _finger_pro().links if lk.name == TRIFINGERPRO_TIP_FRAMES[0])
    meshes = [c for c in link.collisions if c.geometry.mesh is not None]
    if len(meshes) != 1:
        raise ModelError(f"{TRIFINGERPRO_TIP_FRAMES[0]}: expected one collision mesh")
    collision = meshes[0]
    file = _package_file(collision.geometry.mesh.filename)
    try:
        mesh = trimesh.load(str(file), force="mesh")
    except Exception as e:  # trimesh raises assorted types on unreadable files
        raise ModelError(f"{file}: trimesh cannot read the fingertip mesh: {e}") from e
    scale = 1.0 if collision.geometry.mesh.scale is None else collision.geometry.mesh.scale
    origin = np.eye(4) if collision.origin is None else collision.origin
    vertices = np.asarray(mesh.vertices) * scale @ origin[:3, :3].T + origin[:3, 3]
    distance = np.linalg.norm(vertices[vertices[:, 2] <= 0.0], axis=1)
    if len(distance) == 0 or np.ptp(distance) > TIP_SPHERE_TOLERANCE:
        raise ModelError(
            f"{file}: the fingertip mesh below the tip frame is no sphere about it "
            f"(distances {distance.min(initial=0):.4g} to {distance.max(initial=0):.4g} m)"
        )
    return round(float(np.median(distance)), 6)


def trifingerpro_joint_names() -> list[str]:
    """The TriFingerPro's nine revolute joints in q order (the URDF's names)."""
    return [f"{j}_{a}" for a in FINGER_ANGLES_DEG for j in _REVOLUTE]


def trifingerpro_to_urdf(*, torque_limit: float = TORQUE_LIMIT) -> yourdfpy.URDF:
    """The TriFingerPro URDF of robot_properties_fingers, ready for Pinocchio.

    The file is taken as it is (links, joints, the URDF's joint limits, which
    are the robot's software limits, meshes as ``package://`` names) with two
    changes: every revolute joint's effort limit is ``torque_limit`` and its
    velocity limit :data:`VELOCITY_LIMIT` (the file says 1000 and 1000), and
    the ``<inertial>`` of a link of mass 0 (the base, the finger holders and
    the visual-only links) is removed, which makes it massless (the project's
    URDF check refuses a mass of 0).

    Args:
        torque_limit: Effort limit of every joint [N m], > 0.

    Raises:
        SpecError: If ``torque_limit`` is not a finite number > 0.
        ModelError: If robot-properties-fingers or its URDF is missing.
    """
    if (
        isinstance(torque_limit, bool)
        or not isinstance(torque_limit, (int, float))
        or not math.isfinite(torque_limit)
        or torque_limit <= 0.0
    ):
        raise SpecError("torque_limit", torque_limit, "must be a finite number > 0 [N m]")
    robot = copy.deepcopy(_finger_pro())
    for link in robot.links:
        if link.inertial is not None and link.inertial.mass == 0.0:
            link.inertial = None
    for joint in robot.joints:
        if joint.type == "revolute":
            joint.limit = yourdfpy.Limit(
                effort=float(torque_limit),
                velocity=VELOCITY_LIMIT,
                lower=float(joint.limit.lower),
                upper=float(joint.limit.upper),
            )
    return yourdfpy.URDF(
        robot=robot,
        build_scene_graph=False,
        load_meshes=False,
        filename_handler=yourdfpy.filename_handler_null,
    )


def _trifingerpro_tree(torque_limit: float) -> etree._ElementTree:
    tree = trifingerpro_to_urdf(torque_limit=torque_limit).write_xml()
    comment = etree.Comment(
        " Generated by multifinger (multifinger urdf trifingerpro): robot_properties_fingers' "
        "pro/trifingerpro.urdf with every joint's effort limit the platform's torque limit, "
        "its velocity limit 10 rad/s and the links of mass 0 massless; see docs/hands.md. "
    )
    tree.getroot().insert(0, comment)
    return tree


def trifingerpro_urdf_string(*, torque_limit: float = TORQUE_LIMIT) -> str:
    """The TriFingerPro URDF text (:func:`trifingerpro_to_urdf`), the same bytes on every machine.

    Numbers are written with 12 significant digits
    (:mod:`multifinger.urdf.canonical`); :func:`trifingerpro` builds its model
    from the same document in full precision.

    Args:
        torque_limit: Effort limit of every joint [N m], > 0.
    """
    return canonical_text(_trifingerpro_tree(torque_limit))


def trifingerpro(
    *,
    orientation: Orientation | None = None,
    gravity: float = STANDARD_GRAVITY,
    torque_limit: float = TORQUE_LIMIT,
    tip_radius: float | None = None,
) -> HandModel:
    r"""The TriFingerPro, the robot of the Real Robot Challenge 2020: 9 joints.

    robot_properties_fingers' ``trifingerpro.urdf``
    (:func:`trifingerpro_to_urdf`) loaded with :meth:`HandModel.from_urdf`.
    Its root link ``base_link`` is the platform frame (z up, the origin at the
    arena's centre on the floor): trifinger_simulation loads the same file
    with its base at the world origin, unturned, and its table's top at
    z = 0. The three fingers hang from the upper holder
    :data:`PRO_HOLDER_HEIGHT` (0.29 m) above the floor at 0, 120 and 240 deg
    (turned by minus the angle), each with links of 0.16 m from the upper to
    the middle and from the middle to the lower joint and 0.16 m from the
    lower joint to the tip. The joints are in the order of
    :func:`trifingerpro_joint_names`; the fingertip frames are
    :data:`TRIFINGERPRO_TIP_FRAMES` and the tip a sphere of radius
    :func:`trifingerpro_tip_radius` (10 mm) on them.

    Args:
        orientation: Platform orientation with respect to the earth; default
            :data:`TRIFINGER_UPRIGHT` (gravity along -z of the platform frame).
        gravity: Gravity magnitude [m/s^2].
        torque_limit: Effort limit of every joint [N m] (the platform's 0.396).
        tip_radius: Fingertip sphere radius [m]; default the URDF's
            (:func:`trifingerpro_tip_radius`).

    Raises:
        SpecError: If an argument is out of range.
        ModelError: If robot-properties-fingers is missing.
    """
    radius = trifingerpro_tip_radius() if tip_radius is None else tip_radius
    _check_tip_radius(radius, tip_radius)
    tree = _trifingerpro_tree(torque_limit)
    return _hand_of_tree(
        tree, "trifingerpro", TRIFINGERPRO_TIP_FRAMES, radius, orientation, gravity
    )
