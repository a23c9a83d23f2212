"""Meshcat views of a hand: the hand, the object, fingertip targets, contacts, force arrows.

:class:`HandViewer` draws a :class:`~multifinger.model.HandModel` through
Pinocchio's ``MeshcatVisualizer`` (the visual ``GeometryModel`` is built from
the hand's URDF: the generated one for a spec, the file for a URDF hand), adds
the grasped object, the fingertip targets, the contact points and the
contact-force arrows, and plays a :class:`~multifinger.simulation.SimulationResult`
back as a Meshcat animation with time controls.

Two back ends, one API:

* offline (default): the scene is recorded in this process
  (:class:`~multifinger.viz._recorder.SceneRecorder`) and :meth:`HandViewer.to_html`
  gives ONE standalone page (Meshcat's JavaScript embedded, no network, no
  server);
* live (``live=True``): Meshcat's own server (a subprocess on 127.0.0.1)
  serves the scene to a browser and every update is streamed to it
  (see :mod:`multifinger.viz.live`).

Scene layout (Meshcat is z-up): everything drawn hangs under ``/meshcat/multifinger``,
whose transform turns the hand base frame so that the earth's up (the paper's
``y_e``, from the hand's :class:`~multifinger.model.Orientation`) is Meshcat's
``z`` and puts the centre of the hand's bounding box at the origin, where the
orbit controls look; the camera is placed from that box (see
:meth:`HandViewer.frame_camera`), the grid is scaled to the hand and laid under
it. Colours: targets green wire spheres, contact points dark red, force arrows
red, each starting at the point where its force acts (length = force; the
scale is in the legend and in the scene-tree name
``force arrows: 10 N per m of arrow (1 cm = 100 mN)``), object translucent
amber (a sphere, or a free sphere, box or cylinder moved to its recorded pose)
or purple points (the paper's spring anchors), friction cones translucent
purple, outside the object (:meth:`HandViewer.cone_height` high), the ground
grey. A played run shows the simulated time of the frame on view (top left,
``#mf-time``; kept up to date by the page's script while the animation plays).
A live view (Meshcat's own page, which takes scene commands only) shows it as
a text label in the scene, ``/meshcat/multifinger_time``, near the top of the
view and facing the camera, rewritten with every frame sent
(:meth:`HandViewer.show_time`).
"""

from __future__ import annotations

import contextlib
import io
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from meshcat.animation import Animation, AnimationFrameVisualizer
from pinocchio.visualize import MeshcatVisualizer

from multifinger.contact import LinearSpring, SpringDamper
from multifinger.exceptions import ModelError, SpecError
from multifinger.model import URDF_HANDS, HandModel, Orientation, resolve_hand
from multifinger.model.resolve import allegro_urdf
from multifinger.model.trifinger import (
    PRO_ROBOT_NAME,
    mesh_package_dirs,
    pro_mesh_package_dirs,
    trifinger_urdf_string,
    trifingerpro_urdf_string,
)
from multifinger.model.trifinger import ROBOT_NAME as TRIFINGER_NAME
from multifinger.simulation import SimulationResult
from multifinger.urdf import urdf_string
from multifinger.viz._errors import ViewerError
from multifinger.viz._recorder import SceneRecorder
from multifinger.viz.object_view import (
    FrictionCones,
    GroundView,
    ObjectFrame,
    cone_mesh,
    contact_rotations,
    shape_geometry,
)

log = logging.getLogger(__name__)


#: The Allegro hand palm up (its palm normal, hand +x, along the earth's up):
#: gravity is along -x of the hand base frame. Used by ``examples/allegro_hand.py``
#: and by ``multifinger view allegro``.
ALLEGRO_PALM_UP = Orientation(yaw=math.pi / 2)
#: The camera direction for the palm-up Allegro hand (view frame, z up): from
#: the thumb side, above the palm, so the object and all four tips are seen.
ALLEGRO_VIEW_DIRECTION = (1.0, -0.5, 0.7)

#: Colours (0xRRGGBB).
FORCE_COLOR = 0xD62728
CONTACT_COLOR = 0x8B0000
TARGET_COLOR = 0x2CA02C
OBJECT_COLOR = 0xF2B134
ANCHOR_COLOR = 0x9467BD
CONE_COLOR = 0x9467BD
GROUND_COLOR = 0x8C8C8C

ROOT = "multifinger"
HAND_NODE = f"{ROOT}/hand"
#: A live view's time label (outside ROOT: in the camera's frame, z up, origin at the hand centre).
TIME_NODE = f"{ROOT}_time"
#: Meshcat's camera; its position is in the "rotated" (y-up) frame.
CAMERA_PATH = ("Cameras", "default", "rotated", "<object>")
#: Meshcat's perspective camera: PerspectiveCamera(75, aspect, 0.01, 100).
CAMERA_FOV_DEG = 75.0
#: A hidden marker is scaled by this (animation tracks cannot switch objects off).
_HIDDEN = 1e-6
#: Meshcat is z-up; the paper's earth frame is y-up: Rx(+90 deg) maps y_e to z.
_EARTH_TO_MESHCAT = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


# ---------------------------------------------------------------------- the object
@dataclass(frozen=True)
class ViewObject:
    """What is drawn as the grasped object.

    Attributes:
        kind: ``"sphere"`` (a fixed sphere: centre, radius), ``"points"`` (one
            object point per fingertip, the paper's spring anchors) or
            ``"free"`` (a free rigid object of ``shape``, moved to the pose
            recorded in each frame).
        center: Sphere centre, or a free object's initial centre of mass, in
            the hand base frame [m].
        radius: Sphere or cylinder radius [m].
        anchors: Fingertip frame -> object point [m].
        shape: A free object's shape: ``"sphere"``, ``"box"``, ``"cylinder"``,
            ``"capsule"`` or ``"mesh"``.
        size: A free box's full edge lengths [m].
        length: A free cylinder's length (a capsule's segment) along its body z [m].
        file: A free mesh's file (as the scenario gave it, resolved).
        scale: A free mesh's file units to metres.
        hull: A free mesh's convex hull in body axes: vertices (V, 3) [m] and
            triangles (F, 3), as nested tuples.
        quaternion: A free object's initial orientation (x, y, z, w).
        posed: Whether ``center``/``quaternion`` are known (False for a shape
            read from a result's metadata: the run gives the pose).
    """

    kind: str
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    anchors: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    shape: str = ""
    size: tuple[float, float, float] | None = None
    length: float = 0.0
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    posed: bool = True
    file: str = ""
    scale: float = 1.0
    hull: tuple[tuple[tuple[float, ...], ...], tuple[tuple[int, ...], ...]] | None = None

    @classmethod
    def sphere(cls, center: Sequence[float], radius: float) -> ViewObject:
        """A sphere [m]."""
        c = np.asarray(center, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise SpecError("object.center", list(center), "must be 3 finite numbers [m]")
        if not (radius > 0 and math.isfinite(radius)):
            raise SpecError("object.radius", radius, "must be a positive number [m]")
        return cls("sphere", (float(c[0]), float(c[1]), float(c[2])), float(radius))

    @classmethod
    def points(cls, anchors: Mapping[str, Sequence[float]]) -> ViewObject:
        """Object points, one per fingertip frame [m]."""
        return cls("points", anchors={k: tuple(map(float, v)) for k, v in anchors.items()})  # type: ignore[misc]

    @classmethod
    def free(
        cls,
        shape: str,
        *,
        radius: float | None = None,
        size: Sequence[float] | None = None,
        length: float | None = None,
        position: Sequence[float] | None = None,
        quaternion: Sequence[float] | None = None,
        file: str | None = None,
        scale: float | None = None,
    ) -> ViewObject:
        """A free rigid object (sizes in [m]): a sphere, box, cylinder, capsule or convex mesh.

        Args:
            shape: ``"sphere"``, ``"box"``, ``"cylinder"``, ``"capsule"`` (axis =
                body z) or ``"mesh"``.
            radius: Sphere, cylinder or capsule radius [m].
            size: Box full edge lengths (3,) [m].
            length: Cylinder length, or a capsule's segment [m].
            file: A mesh's file (read again here: its convex hull is drawn).
            scale: A mesh's file units to metres (default 1).
            position: Initial centre of mass [m] (None: given by the run played).
            quaternion: Initial orientation (x, y, z, w).

        Raises:
            SpecError: If the shape is unknown or a size is missing or not positive.
        """
        from multifinger.viz.object_view import FREE_SHAPES

        if shape not in FREE_SHAPES:
            raise SpecError("object.shape", shape, f"must be one of {', '.join(FREE_SHAPES)}")

        def positive(name: str, value: Any) -> float:
            if value is None:
                raise SpecError(f"object.{name}", "<missing>", f"a {shape} needs its {name} [m]")
            x = float(value)
            if not (x > 0 and math.isfinite(x)):
                raise SpecError(f"object.{name}", value, "must be a positive number [m]")
            return x

        r = positive("radius", radius) if shape in ("sphere", "cylinder", "capsule") else 0.0
        ell = positive("length", length) if shape in ("cylinder", "capsule") else 0.0
        hull = None
        if shape == "mesh":
            from multifinger.objects import ConvexMesh

            if not isinstance(file, str) or not file:
                raise SpecError("object.file", file, "a mesh needs its file")
            body = ConvexMesh.from_file(file, 1.0, scale=1.0 if scale is None else scale)
            hull = (
                tuple(tuple(float(x) for x in p) for p in body.hull_vertices),
                tuple(tuple(int(i) for i in f) for f in body.hull_faces),
            )
        box = None
        if shape == "box":
            edges = list(size) if size is not None else None
            if edges is None or len(edges) != 3:
                raise SpecError("object.size", size, "a box needs 3 full edge lengths [m]")
            box = tuple(positive("size", e) for e in edges)
        c = np.zeros(3) if position is None else np.asarray(position, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise SpecError("object.position", position, "must be 3 finite numbers [m]")
        quat = np.array([0.0, 0.0, 0.0, 1.0] if quaternion is None else quaternion, dtype=float)
        if quat.shape != (4,) or not np.all(np.isfinite(quat)) or np.linalg.norm(quat) < 1e-9:
            raise SpecError("object.quaternion", quaternion, "must be 4 numbers x, y, z, w")
        quat /= np.linalg.norm(quat)
        return cls(
            "free",
            (float(c[0]), float(c[1]), float(c[2])),
            r,
            shape=shape,
            size=box,  # type: ignore[arg-type]
            length=ell,
            quaternion=(float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])),
            posed=position is not None,
            file=file if hull is not None else "",  # type: ignore[arg-type]
            scale=1.0 if scale is None else float(scale),
            hull=hull,
        )

    @classmethod
    def from_any(cls, obj: Any, tip_frames: Sequence[str] = ()) -> ViewObject:
        """From a contact spec or model, a free object's spec, a metadata dict, or a ViewObject.

        Accepts :class:`~multifinger.scenarios.SpringDamperSpec`,
        :class:`~multifinger.scenarios.LinearSpringSpec`, :class:`SpringDamper`,
        :class:`LinearSpring` (needs ``tip_frames``), a free object's
        :class:`~multifinger.scenarios.grasp_sections.ObjectSpec`, or a dict
        ``{"model": "spring_damper", "center": [...], "radius": r}`` /
        ``{"model": "linear_spring", "anchors": {tip: [...]}}`` /
        ``{"shape": "box", "size": [...], ...}`` (``ObjectSpec.description()``)
        as stored in a result's ``metadata["object"]``.

        Raises:
            ViewerError: For the frictional contact law of a free object
                (``model = "coulomb"``), which has nothing to draw by itself.
            SpecError: If the object is malformed.
        """
        from multifinger.scenarios.grasp_sections import ObjectSpec

        if isinstance(obj, ViewObject):
            return obj
        if isinstance(obj, ObjectSpec):
            return cls.free(
                obj.shape,
                radius=obj.radius,
                size=obj.size,
                length=obj.length,
                position=obj.position,
                quaternion=obj.quaternion,
                file=obj.file,
                scale=obj.scale,
            )
        if isinstance(obj, Mapping) and "shape" in obj:
            return cls.free(
                str(obj["shape"]),
                radius=obj.get("radius"),
                size=obj.get("size"),
                length=obj.get("length"),
                position=obj.get("position"),
                quaternion=obj.get("quaternion"),
                file=obj.get("file"),
                scale=obj.get("scale"),
            )
        if isinstance(obj, Mapping) and obj.get("model") == "coulomb":
            raise ViewerError(
                "the 'coulomb' contact acts on a free object: draw the scenario's [object] "
                "(HandViewer.add_scenario(sc) or add_object(sc.object))"
            )
        if isinstance(obj, SpringDamper):
            return cls.sphere(obj.center, obj.radius)
        if isinstance(obj, LinearSpring):
            if len(tip_frames) != len(obj.anchors):
                raise ViewerError("a LinearSpring needs the hand's fingertip names")
            return cls.points({t: a for t, a in zip(tip_frames, obj.anchors) if a is not None})
        if isinstance(obj, Mapping):
            model = obj.get("model")
            if model == "spring_damper" or "radius" in obj:
                return cls.sphere(obj["center"], float(obj["radius"]))
            if model == "linear_spring" or "anchors" in obj:
                return cls.points(obj["anchors"])
            raise SpecError("object", dict(obj), "needs model 'spring_damper' or 'linear_spring'")
        describe = getattr(obj, "object_description", None)
        if callable(describe):  # any registered contact law's spec
            return cls.from_any(describe(), tip_frames)
        raise SpecError("object", type(obj).__name__, "must be a contact spec, model or dict")

    def as_dict(self) -> dict[str, Any]:
        """The JSON form stored in a result's ``metadata["object"]``."""
        if self.kind == "free":
            d: dict[str, Any] = {"shape": self.shape}
            if self.shape in ("sphere", "cylinder", "capsule"):
                d["radius"] = self.radius
            if self.shape in ("cylinder", "capsule"):
                d["length"] = self.length
            if self.shape == "mesh":
                d["file"], d["scale"] = self.file, self.scale
            if self.size is not None:
                d["size"] = list(self.size)
            if self.posed:
                d["position"], d["quaternion"] = list(self.center), list(self.quaternion)
            return d
        if self.kind == "sphere":
            return {"model": "spring_damper", "center": list(self.center), "radius": self.radius}
        return {"model": "linear_spring", "anchors": {k: list(v) for k, v in self.anchors.items()}}

    def contact_points(self, tips: np.ndarray, tip_frames: Sequence[str]) -> np.ndarray:
        """Where each fingertip's force acts on the object, (N, 3) [m].

        Sphere: the surface point under the fingertip; points: the tip's anchor
        (the fingertip itself when it has none); a free object: the fingertip
        (its contact points come with each recorded frame).
        """
        if self.kind == "free":
            return np.array(tips, dtype=float, copy=True)
        if self.kind == "sphere":
            c = np.asarray(self.center)
            d = tips - c
            n = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
            return c + self.radius * n
        out = np.array(tips, dtype=float, copy=True)
        for k, name in enumerate(tip_frames):
            if name in self.anchors:
                out[..., k, :] = self.anchors[name]
        return out

    def bounds_points(self) -> np.ndarray:
        """Points whose box contains the object [m] (none for a free object of unknown pose)."""
        if self.kind == "free":
            if not self.posed:
                return np.zeros((0, 3))
            return self.bounds_at(np.asarray(self.center)[None, :])
        if self.kind == "sphere":
            c, r = np.asarray(self.center), self.radius
            return np.array([c - r, c + r])
        return np.array(list(self.anchors.values())).reshape(-1, 3)

    @property
    def is_free(self) -> bool:
        """Whether this is a free object (moved by the run)."""
        return self.kind == "free"

    @property
    def bounding_radius(self) -> float:
        """A free object's largest distance from its centre [m]."""
        if self.shape == "box" and self.size is not None:
            return 0.5 * float(np.linalg.norm(self.size))
        if self.shape == "cylinder":
            return float(math.hypot(self.radius, 0.5 * self.length))
        if self.shape == "capsule":
            return self.radius + 0.5 * self.length
        if self.shape == "mesh" and self.hull is not None:
            return float(np.max(np.linalg.norm(np.array(self.hull[0]), axis=1)))
        return self.radius

    @property
    def inner_radius(self) -> float:
        """A free object's smallest half-extent [m] (see :meth:`HandViewer.cone_height`)."""
        if self.shape == "box" and self.size is not None:
            return 0.5 * float(min(self.size))
        if self.shape == "cylinder":
            return min(self.radius, 0.5 * self.length)
        if self.shape == "mesh" and self.hull is not None:
            return 0.5 * float(np.min(np.ptp(np.array(self.hull[0]), axis=0)))
        return self.radius

    def bounds_at(self, centres: np.ndarray) -> np.ndarray:
        """Corners of cubes around a free object's centres (K, 3) -> (8 K, 3) [m]."""
        r = self.bounding_radius
        corners = np.array([[sx, sy, sz] for sx in (-r, r) for sy in (-r, r) for sz in (-r, r)])
        return (np.asarray(centres)[:, None, :] + corners[None]).reshape(-1, 3)

    def label(self) -> str:
        """A free object's scene-tree name, e.g. ``free box (40 x 30 x 20 mm)``."""
        if self.shape == "box" and self.size is not None:
            dims = " x ".join(f"{e * 1e3:.3g}" for e in self.size)
            return f"free box ({dims} mm)"
        if self.shape == "cylinder":
            return f"free cylinder (r = {self.radius * 1e3:.3g} mm, l = {self.length * 1e3:.3g} mm)"
        if self.shape == "capsule":
            return f"free capsule (r = {self.radius * 1e3:.3g} mm, l = {self.length * 1e3:.3g} mm)"
        if self.shape == "mesh" and self.hull is not None:
            name = Path(self.file).name if self.file else "mesh"
            return f"free mesh ({name}, {len(self.hull[1])} faces)"
        return f"free sphere (r = {self.radius * 1e3:.3g} mm)"


# ---------------------------------------------------------------------- hands
def hand_and_urdf(
    name_or_path: str | Path | HandModel,
    tips: Sequence[str] | None = None,
    *,
    orientation: Orientation | None = None,
) -> tuple[HandModel, Path | None]:
    """A hand model and its URDF file (None for a generated hand).

    Args:
        name_or_path: A :class:`HandModel`; what
            :func:`multifinger.model.resolve_hand` accepts (a preset, a named
            URDF hand such as ``allegro``, a hand TOML); or a ``.urdf`` file
            (then ``tips`` names its fingertip frames).
        tips: Fingertip frames of a URDF hand.
        orientation: Hand orientation (gravity, and the view's up direction);
            ignored for a :class:`HandModel`, which keeps its own. The Allegro
            hand defaults to :data:`ALLEGRO_PALM_UP`.

    Raises:
        SpecError: If the name is none of these.
        ModelError: If a URDF has no ``tips`` or cannot be loaded.
    """
    if isinstance(name_or_path, HandModel):
        return name_or_path, None
    name = str(name_or_path)
    p = Path(name)
    if p.suffix.lower() == ".urdf":
        if not p.is_file():
            raise ModelError(f"{p}: no such URDF file")
        if not tips:
            raise ModelError(
                f"{p}: a URDF hand needs its fingertip frames: --tips NAME,NAME,... "
                "(e.g. link_3.0_tip,link_7.0_tip,link_11.0_tip,link_15.0_tip for the Allegro hand)"
            )
        return HandModel.from_urdf(p, tips, orientation=orientation), p
    if name == "allegro" and orientation is None:
        orientation = ALLEGRO_PALM_UP
    try:
        hand = resolve_hand(name, orientation=orientation, field="SPEC_OR_URDF")
    except SpecError as e:
        if e.field != "SPEC_OR_URDF" or e.source is not None:
            raise  # the content of a hand TOML
        raise SpecError(e.field, e.value, f"{e.valid}, or a .urdf file") from None
    return hand, URDF_HANDS.get(name).urdf() if name in URDF_HANDS else None


def start_meshcat_server(timeout: float = 30.0) -> Any:
    """Start Meshcat's server in a child process that dies with this one.

    ``meshcat.Visualizer()`` starts ``meshcat.servers.zmqserver`` in a new
    session and kills it only at a normal exit, so a SIGKILLed parent left it
    running (and its port taken). Here the server runs through
    :func:`multifinger.lifecycle.child_command` (a death signal on Linux, a
    parent watchdog elsewhere) and the visualizer connects to its ZeroMQ URL.

    Returns:
        A connected ``meshcat.visualizer.ViewerWindow`` whose ``server_proc``
        is the server (:meth:`HandViewer.close` stops it).

    Raises:
        ViewerError: If the server does not start.
    """
    import re
    import subprocess
    import time

    from meshcat.visualizer import ViewerWindow

    from multifinger.lifecycle import child_command

    proc = subprocess.Popen(
        child_command("meshcat.servers.zmqserver"),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # Ctrl-C in a terminal reaches us; we stop it
    )
    zmq_url = None
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    while zmq_url is None:
        line = proc.stdout.readline().decode("utf-8", "replace").strip()
        found = re.search(r"zmq_url=(\S+)", line)
        if found:
            zmq_url = found.group(1)
        elif not line and (proc.poll() is not None or time.monotonic() > deadline):
            proc.kill()
            raise ViewerError(
                f"the Meshcat server did not start (exit code {proc.wait()}): is port 7000 "
                "or 6000 taken by another process?"
            )
    proc.stdout.readline()  # web_url=... (asked from the server below)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL
            window = ViewerWindow(zmq_url=zmq_url, start_server=False, server_args=[])
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    window.server_proc = proc
    return window


def _package_dirs(urdf: Path, extra: Sequence[str | Path] | None) -> list[str]:
    # ``package://pkg/...`` resolves against any listed folder that holds pkg/:
    # every ancestor of the URDF covers the usual layouts (example-robot-data's
    # share/example-robot-data/robots/..., a ROS package's share/pkg/urdf/...).
    dirs = [str(Path(d)) for d in (extra or ())]
    dirs += [str(a) for a in urdf.resolve().parents]
    return dirs


def visual_model(
    hand: HandModel,
    urdf: str | Path | None = None,
    package_dirs: Sequence[str | Path] | None = None,
) -> pin.GeometryModel:
    """The visual :class:`pinocchio.GeometryModel` of a hand.

    Generated hands take it from :func:`~multifinger.urdf.urdf_string` of
    their spec; URDF hands from ``urdf`` (the Allegro hand is found by its
    model name when ``urdf`` is None).

    Raises:
        ModelError: If the geometry cannot be loaded.
    """
    try:
        if urdf is None and hand.spec is not None:
            return pin.buildGeomFromUrdfString(
                hand.model, urdf_string(hand.spec), pin.GeometryType.VISUAL
            )
        if urdf is None and hand.model.name == TRIFINGER_NAME:
            return pin.buildGeomFromUrdfString(
                hand.model,
                trifinger_urdf_string(),
                pin.GeometryType.VISUAL,
                package_dirs=[*(package_dirs or ()), *mesh_package_dirs()],
            )
        if urdf is None and hand.model.name == PRO_ROBOT_NAME:
            return pin.buildGeomFromUrdfString(
                hand.model,
                trifingerpro_urdf_string(),
                pin.GeometryType.VISUAL,
                package_dirs=[*(package_dirs or ()), *pro_mesh_package_dirs()],
            )
        if urdf is None and hand.model.name.startswith("allegro_hand_"):
            urdf = allegro_urdf(hand.model.name.removeprefix("allegro_hand_"))
        if urdf is None:
            raise ModelError(
                f"hand {hand.model.name!r} was loaded from a URDF: pass urdf=PATH to draw it"
            )
        path = Path(urdf)
        return pin.buildGeomFromUrdf(
            hand.model,
            str(path),
            pin.GeometryType.VISUAL,
            package_dirs=_package_dirs(path, package_dirs),
        )
    except (RuntimeError, ValueError) as e:
        raise ModelError(f"cannot load the hand's visual geometry: {e}") from e


def geometry_bounds(
    model: pin.Model, geom: pin.GeometryModel, qs: Sequence[np.ndarray]
) -> np.ndarray:
    """Corners of every visual geometry's box at each configuration, (K, 3) [m], hand frame."""
    data, gdata = model.createData(), geom.createData()
    local = []
    for obj in geom.geometryObjects:
        g = obj.geometry
        g.computeLocalAABB()
        lo, hi = np.array(g.aabb_local.min_), np.array(g.aabb_local.max_)
        corners = np.array(
            [
                [(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                for i in (0, 1)
                for j in (0, 1)
                for k in (0, 1)
            ]
        )
        local.append(corners * np.asarray(obj.meshScale))
    pts = []
    for q in qs:
        pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for i, corners in enumerate(local):
            m = gdata.oMg[i]
            pts.append(corners @ np.asarray(m.rotation).T + np.asarray(m.translation))
    return np.vstack(pts) if pts else np.zeros((1, 3))


# ---------------------------------------------------------------------- force scale
@dataclass(frozen=True)
class ForceScale:
    """Arrow length per newton, chosen so that 1 cm is a round force.

    Attributes:
        newtons_per_cm: The force drawn as a 1 cm arrow [N].
    """

    newtons_per_cm: float

    @property
    def metres_per_newton(self) -> float:
        """Arrow length per newton [m/N]."""
        return 0.01 / self.newtons_per_cm

    @property
    def newtons_per_metre(self) -> float:
        """The force a 1 m arrow stands for [N/m of arrow]."""
        return float(f"{100.0 * self.newtons_per_cm:.6g}")

    @property
    def label(self) -> str:
        """E.g. ``force arrows: 2 N per m of arrow (1 cm = 20 mN)``.

        ``per m``, not ``/m``: the label is also a scene-tree name, where ``/``
        separates paths.
        """
        return (
            f"force arrows: {self.newtons_per_metre:g} N per m of arrow "
            f"(1 cm = {_format_force(self.newtons_per_cm)})"
        )

    @classmethod
    def for_max_force(cls, max_force: float, longest: float) -> ForceScale:
        """The round scale (1, 2 or 5 x 10^k N per cm) drawing ``max_force`` <= ``longest`` m."""
        if not (max_force > 0 and math.isfinite(max_force)) or not longest > 0:
            return cls(0.1)
        raw = max_force * 0.01 / longest
        exp = math.floor(math.log10(raw))
        for m in (1.0, 2.0, 5.0, 10.0):
            if m * 10**exp >= raw * (1 - 1e-9):
                return cls(float(f"{m * 10**exp:.3g}"))
        return cls(10.0 ** (exp + 1))  # pragma: no cover


def _format_force(newtons: float) -> str:
    if newtons >= 1.0:
        return f"{newtons:g} N"
    if newtons >= 1e-3:
        return f"{newtons * 1e3:g} mN"
    return f"{newtons * 1e6:g} µN"


def _fit_distance(points: np.ndarray, direction: np.ndarray, aspect: float = 1.2) -> float:
    """Camera distance along ``direction`` (unit, from the target) that keeps ``points`` in view.

    The camera looks at the origin with Meshcat's 75° vertical field of view;
    each point must project inside 90 % of it, horizontally for a window at
    least ``aspect`` times wider than tall, and lie 1 cm or more in front.
    """
    forward = -direction
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:  # looking straight down or up
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    tan_v = 0.9 * math.tan(math.radians(CAMERA_FOV_DEG / 2))
    tan_h = tan_v * aspect
    along = points @ direction  # toward the camera
    need = np.maximum(np.abs(points @ up) / tan_v, np.abs(points @ right) / tan_h)
    return float(max(np.max(along + need), np.max(along) + 0.01, 0.05))


def _rotation_y_to(d: np.ndarray) -> np.ndarray:
    """A rotation that maps the y axis (three.js cylinders) onto the unit vector ``d``."""
    y = np.array([0.0, 1.0, 0.0])
    c = float(np.dot(y, d))
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(y, d)
    s = np.linalg.norm(axis)
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    angle = math.atan2(s, c)
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def _set_pose(
    node: Any, rotation: np.ndarray, position: np.ndarray, scale: Sequence[float] = (1, 1, 1)
) -> None:
    """Place a node: a live/recorded path, or one animation frame (tracks)."""
    if isinstance(node, AnimationFrameVisualizer):
        t = np.eye(4)
        t[:3, :3], t[:3, 3] = rotation, position
        node.set_transform(t)  # position + quaternion tracks
        node.set_property("scale", "vector3", [float(s) for s in scale])
    else:
        t = np.eye(4)
        t[:3, :3] = rotation * np.asarray(scale, dtype=float)[None, :]
        t[:3, 3] = position
        node.set_transform(t)


# ---------------------------------------------------------------------- the viewer
class HandViewer:
    """A Meshcat view of a hand, offline (one HTML page) or live (served on localhost).

    Args:
        hand: A :class:`HandModel`, or what :func:`hand_and_urdf` accepts (preset,
            ``allegro``, hand TOML, ``.urdf`` path).
        tips: Fingertip frames when ``hand`` is a URDF path.
        urdf: The URDF of a HandModel that was loaded from one (the Allegro
            hand is found by itself).
        package_dirs: Extra folders for ``package://`` mesh paths.
        orientation: Which way is up in the view (default the hand's own
            orientation; a HandModel's gravity is left unchanged).
        live: Serve the scene with Meshcat's server (a subprocess on
            127.0.0.1) and stream every update; call :meth:`close` at the end.
        title: Legend and page title (default the hand's name).
        view_direction: Direction from the hand to the camera in the view
            frame (z up), or None to choose it from the hand's shape.

    Raises:
        ModelError, SpecError: If the hand or its geometry cannot be loaded.
    """

    def __init__(
        self,
        hand: HandModel | str | Path,
        *,
        tips: Sequence[str] | None = None,
        urdf: str | Path | None = None,
        package_dirs: Sequence[str | Path] | None = None,
        orientation: Orientation | None = None,
        live: bool = False,
        title: str | None = None,
        view_direction: Sequence[float] | None = None,
    ) -> None:
        self.hand, found_urdf = hand_and_urdf(hand, tips, orientation=orientation)
        self.urdf = Path(urdf) if urdf is not None else found_urdf
        self.visual_model = visual_model(self.hand, self.urdf, package_dirs)
        self.live = live
        self.title = title or self.hand.model.name
        self.view_direction = None if view_direction is None else np.asarray(view_direction, float)
        if live:
            self.vis = meshcat.Visualizer(window=start_meshcat_server())
            self.recorder: SceneRecorder | None = None
        else:
            self.recorder = SceneRecorder()
            self.vis = meshcat.Visualizer(window=self.recorder)
        self.viz = MeshcatVisualizer(self.hand.model, None, self.visual_model)
        self.viz.initViewer(viewer=self.vis)
        self.viz.loadViewerModel(rootNodeName=HAND_NODE)
        self.object: ViewObject | None = None
        self.ground: GroundView | None = None
        self.cones: FrictionCones | None = None
        self._object_node: str | None = None
        self.force_scale: ForceScale | None = None
        self.animation: Animation | None = None
        self.n_frames = 0
        self.frame_times: np.ndarray = np.zeros(0)
        self.still_time: float | None = None  # simulated time of the still scene [s]
        self.shown_time: float | None = None  # live: simulated time last shown [s]
        self._targets_drawn = False
        self._arrows_drawn = False
        self._q = np.clip(
            self.hand.neutral(),
            self.hand.model.lowerPositionLimit,
            self.hand.model.upperPositionLimit,
        )
        self._extra_bounds: list[np.ndarray] = []
        self.orientation = orientation or self.hand.orientation
        self._view_rotation = _EARTH_TO_MESHCAT @ self.orientation.rotation()
        self._center_view = np.zeros(3)
        self._half_extent = np.full(3, 0.05)
        self.camera_position = np.zeros(3)  # in the view frame (z up), from the hand centre
        self._stage()
        self.show(self._q)

    # ------------------------------------------------------------------ basics
    @property
    def url(self) -> str | None:
        """The live page's address (None offline)."""
        return None if not self.live else self.vis.url()

    @property
    def tip_frames(self) -> tuple[str, ...]:
        """The hand's fingertip frames."""
        return self.hand.tip_frames

    def _node(self, path: str, target: Any = None) -> Any:
        return (target if target is not None else self.vis)[path]

    def _stage(self) -> None:
        self.vis["/Background"].set_property("top_color", [0.97, 0.97, 0.98])
        self.vis["/Background"].set_property("bottom_color", [0.78, 0.80, 0.84])

    def show(self, q: Sequence[float] | np.ndarray | None = None, *, frame: bool = True) -> None:
        """Draw the hand at ``q`` [rad] (default the last shown, first the zero pose).

        Args:
            q: Joint positions.
            frame: Re-frame the camera on the hand at ``q``.
        """
        if q is not None:
            q = np.asarray(q, dtype=float)
            if q.shape != (self.hand.nq,):
                raise ViewerError(f"q has {q.size} entries; the hand has {self.hand.nq} joints")
            self._q = q
        self.viz.display(self._q)
        if frame:
            self.frame_camera([self._q])

    # ------------------------------------------------------------------ markers
    def _marker_size(self) -> float:
        spec = self.hand.spec
        if spec is not None:
            return float(spec.fingers[0].tip_radius) * 1.15
        if self.hand.tip_radii.max() > 0.0:
            return float(self.hand.tip_radii.max()) * 1.15
        if self.hand.model.name.startswith("allegro_hand_"):
            return 0.0125  # the Allegro fingertip sphere (r = 12 mm)
        return 0.006

    def add_object(self, obj: Any) -> ViewObject:
        """Draw the grasped object (see :meth:`ViewObject.from_any`)."""
        view = ViewObject.from_any(obj, self.tip_frames)
        self.object = view
        self.vis[f"{ROOT}/object"].delete()
        self._object_node = None
        if view.is_free:
            geometry, local = shape_geometry(
                view.shape,
                view.radius,
                view.size,
                view.length,
                None if view.hull is None else (np.array(view.hull[0]), np.array(view.hull[1])),
            )
            # No depth writes: the cones inside the translucent body stay visible.
            mat = mg.MeshPhongMaterial(
                color=OBJECT_COLOR, opacity=0.45, transparent=True, depthWrite=False
            )
            self._object_node = f"{ROOT}/object/{view.label()}"
            mesh = self.vis[f"{self._object_node}/{view.shape}"]
            mesh.set_object(geometry, mat)
            _set_pose(mesh, local, np.zeros(3))
            if view.posed:
                self._draw_object_pose(None, np.asarray(view.center), np.asarray(view.quaternion))
            else:  # hidden until a frame gives its pose
                _set_pose(self.vis[self._object_node], np.eye(3), np.zeros(3), (_HIDDEN,) * 3)
            if self.cones is not None:
                self.add_friction_cones(self.cones)
        elif view.kind == "sphere":
            mat = mg.MeshPhongMaterial(color=OBJECT_COLOR, opacity=0.45, transparent=True)
            node = self.vis[f"{ROOT}/object/sphere (r = {view.radius * 1e3:.3g} mm)"]
            node.set_object(mg.Sphere(view.radius), mat)
            _set_pose(node, np.eye(3), np.asarray(view.center))
        else:
            r = 0.5 * self._marker_size()
            for tip, point in view.anchors.items():
                node = self.vis[f"{ROOT}/object/point {tip}"]
                node.set_object(mg.Sphere(r), mg.MeshPhongMaterial(color=ANCHOR_COLOR))
                _set_pose(node, np.eye(3), np.asarray(point))
        self._extra_bounds.append(view.bounds_points())
        self.frame_camera([self._q])
        return view

    def add_ground(self, ground: Any) -> GroundView:
        """Draw a ground plane (a :class:`~multifinger.scenarios.GroundSpec`, dict or GroundView).

        It is a thin grey box, three hand sizes across, whose top face is the
        plane, centred under the view; it does not count in the camera framing.
        """
        self.ground = GroundView.from_any(ground)
        self._place_ground()
        return self.ground

    def _place_ground(self) -> None:
        assert self.ground is not None
        span = 3.0 * self._size()
        thickness = 0.004 * span
        centre = self._view_rotation.T @ self._center_view  # the view centre, hand frame
        rot, pos = self.ground.box_pose(centre, thickness)
        node = self.vis[f"{ROOT}/ground"]
        node.set_object(
            mg.Box([span, span, thickness]),
            mg.MeshPhongMaterial(color=GROUND_COLOR, opacity=0.6, transparent=True),
        )
        _set_pose(node, rot, pos)

    def add_friction_cones(self, cones: FrictionCones | float | None = None) -> FrictionCones:
        """Draw friction cones at the touching contacts of the free object.

        Args:
            cones: A :class:`FrictionCones`, or μ (a 32-facet pyramid), or
                None for those already set.

        Raises:
            ViewerError: If no free object is drawn (add it first).
        """
        if cones is None:
            cones = self.cones
        if cones is None:
            raise ViewerError("give the friction coefficient of the cones")
        if not isinstance(cones, FrictionCones):
            cones = FrictionCones(float(cones))
        if self.object is None or not self.object.is_free:
            raise ViewerError(
                "friction cones are drawn at the contacts of a free object: add it first "
                "(add_scenario(sc) or add_object(sc.object))"
            )
        if self.cones is not None:
            self.vis[f"{ROOT}/{self.cones.label}"].delete()
        self.cones = cones
        mesh = cone_mesh(cones.friction, cones.facets, self.cone_height())
        # Drawn over the fingertip at its apex (no depth test), translucent.
        mat = mg.MeshPhongMaterial(
            color=CONE_COLOR, opacity=0.4, transparent=True, depthTest=False, depthWrite=False
        )
        for tip in self.tip_frames:
            node = self.vis[f"{ROOT}/{cones.label}/{tip}"]
            node.set_object(mesh, mat)
            _set_pose(node, np.eye(3), np.zeros(3), (_HIDDEN,) * 3)  # shown while touching
        return cones

    def cone_height(self) -> float:
        """Height of the drawn friction pyramids [m] (a drawing size, not a force).

        The object's smallest half-extent, and at least three fingertip-marker
        radii, so that each pyramid reaches out past the fingertip that sits
        at its apex.
        """
        inner = self.object.inner_radius if self.object is not None else 0.0
        return max(inner, 3.0 * self._marker_size())

    def add_scenario(self, sc: Any, *, cones: bool = False, object_view: Any = None) -> None:
        """Draw what a scenario puts around the hand: its object, its ground, optionally cones.

        The object is the free ``[object]`` if there is one, else the fixed
        object of its contact law (a sphere, or the paper's spring anchors).

        Args:
            sc: A :class:`~multifinger.scenarios.Scenario`.
            cones: Draw friction cones at the touching contacts, with μ of
                ``[grasp].friction`` (the controller's belief; the pyramid of
                its ``facets``) or else ``[contact].friction`` (see
                :meth:`FrictionCones.from_scenario`).
            object_view: Draw this instead of the scenario's object (e.g. a
                result's ``metadata["object"]``).

        Raises:
            ViewerError: If ``cones`` is asked of a scenario without a free object.
        """
        free = getattr(sc, "object", None)
        view = object_view if object_view is not None else free if free is not None else sc.contact
        if cones:
            wanted = FrictionCones.from_scenario(sc)  # refuse before drawing anything
        if view is not None:
            self.add_object(view)
        if free is not None:
            waypoints = getattr(getattr(sc, "grasp", None), "waypoints", ()) or ()
            if waypoints and self.object is not None and self.object.is_free:
                where = np.array([w.position for w in waypoints], dtype=float)
                self._extra_bounds.append(self.object.bounds_at(where))
                self.frame_camera([self._q])
        if getattr(sc, "ground", None) is not None:
            self.add_ground(sc.ground)
        if cones:
            self.add_friction_cones(wanted)

    def add_targets(
        self, targets: np.ndarray | Sequence[Sequence[float]] | Mapping[str, Sequence[float]]
    ) -> None:
        """Draw fingertip targets (green wire spheres), (N, 3) or {tip: point} [m]."""
        pts = self._per_tip(targets, "targets")
        self._draw_targets(pts)
        self._extra_bounds.append(pts[np.isfinite(pts).all(axis=1)])
        self.frame_camera([self._q])

    def add_forces(
        self,
        forces: np.ndarray | Sequence[Sequence[float]],
        points: np.ndarray | None = None,
        *,
        scale: ForceScale | None = None,
    ) -> None:
        """Draw contact-force arrows (N, 3) [N] at ``points`` (default: the contact points)."""
        f = np.asarray(forces, dtype=float).reshape(self.hand.n_fingers, 3)
        tips = self.hand.fingertip_positions(self._q)
        if points is None:
            points = self._contact_points(tips)
        self._ensure_arrows(
            scale
            or ForceScale.for_max_force(float(np.linalg.norm(f, axis=1).max()), 0.25 * self._size())
        )
        self._draw_forces(None, np.asarray(points, dtype=float), f)

    def _per_tip(self, values: Any, name: str) -> np.ndarray:
        n = self.hand.n_fingers
        if isinstance(values, Mapping):
            out = np.full((n, 3), np.nan)
            for tip, p in values.items():
                if tip not in self.tip_frames:
                    raise SpecError(
                        f"{name}.{tip}",
                        p,
                        f"unknown fingertip; valid: {', '.join(self.tip_frames)}",
                    )
                out[self.tip_frames.index(tip)] = p
            return out
        a = np.asarray(values, dtype=float)
        if a.shape != (n, 3):
            raise ViewerError(f"{name} must be ({n}, 3), one point per fingertip; got {a.shape}")
        return a

    def _draw_targets(self, pts: np.ndarray, target: Any = None) -> None:
        r = self._marker_size()
        for k, tip in enumerate(self.tip_frames):
            node = self._node(f"{ROOT}/targets/{tip}", target)
            if target is None and not self._targets_drawn:
                mat = mg.MeshBasicMaterial(color=TARGET_COLOR, wireframe=True, opacity=0.8)
                node.set_object(mg.Sphere(r), mat)
            ok = bool(np.isfinite(pts[k]).all())
            _set_pose(
                node, np.eye(3), pts[k] if ok else np.zeros(3), (1, 1, 1) if ok else (_HIDDEN,) * 3
            )
        if target is None:
            self._targets_drawn = True

    def _contact_points(self, tips: np.ndarray) -> np.ndarray:
        if self.object is None:
            return tips
        return self.object.contact_points(tips, self.tip_frames)

    def _arrow_root(self) -> str:
        assert self.force_scale is not None
        return f"{ROOT}/{self.force_scale.label}"

    def _arrow_dims(self) -> tuple[float, float, float]:
        r = max(0.0006, 0.005 * self._size())
        return r, 4.5 * r, 2.4 * r  # shaft radius, head length, head radius

    def _ensure_arrows(self, scale: ForceScale) -> None:
        if self._arrows_drawn and self.force_scale == scale:
            return
        if self.force_scale is not None:
            self.vis[self._arrow_root()].delete()
            self.vis[f"{ROOT}/contacts"].delete()
        self.force_scale = scale
        r, hl, hr = self._arrow_dims()
        red = mg.MeshPhongMaterial(color=FORCE_COLOR)
        for tip in self.tip_frames:
            base = f"{self._arrow_root()}/{tip}"
            shaft = self.vis[f"{base}/shaft/cylinder"]
            shaft.set_object(mg.Cylinder(1.0, r), red)
            _set_pose(shaft, np.eye(3), np.array([0.0, 0.5, 0.0]))
            head = self.vis[f"{base}/head/cone"]
            head.set_object(mg.Cylinder(hl, radiusTop=0.0, radiusBottom=hr), red)
            _set_pose(head, np.eye(3), np.array([0.0, 0.5 * hl, 0.0]))
            dot = self.vis[f"{ROOT}/contacts/{tip}"]
            dot.set_object(mg.Sphere(1.6 * r), mg.MeshPhongMaterial(color=CONTACT_COLOR))
        self._arrows_drawn = True

    def _draw_forces(self, target: Any, points: np.ndarray, forces: np.ndarray) -> None:
        assert self.force_scale is not None
        _, hl, _ = self._arrow_dims()
        per_newton = self.force_scale.metres_per_newton
        for k, tip in enumerate(self.tip_frames):
            f = forces[k]
            mag = float(np.linalg.norm(f))
            length = mag * per_newton
            base = f"{self._arrow_root()}/{tip}"
            shown = mag > 1e-12 and length > 1e-5
            rot = _rotation_y_to(f / mag) if shown else np.eye(3)
            p = points[k] if np.isfinite(points[k]).all() else np.zeros(3)
            _set_pose(self._node(base, target), rot, p)
            shaft_len = max(length - hl, 0.0)
            head_scale = min(1.0, length / hl) if shown else _HIDDEN
            _set_pose(
                self._node(f"{base}/shaft", target),
                np.eye(3),
                np.zeros(3),
                (1.0, max(shaft_len, _HIDDEN), 1.0) if shown and shaft_len > 0 else (_HIDDEN,) * 3,
            )
            _set_pose(
                self._node(f"{base}/head", target),
                np.eye(3),
                np.array([0.0, shaft_len, 0.0]),
                (head_scale,) * 3,
            )
            _set_pose(
                self._node(f"{ROOT}/contacts/{tip}", target),
                np.eye(3),
                p,
                (1, 1, 1) if shown else (_HIDDEN,) * 3,
            )

    def _draw_object_pose(self, target: Any, position: np.ndarray, quaternion: np.ndarray) -> None:
        assert self._object_node is not None
        from multifinger.objects.body_state import quaternion_to_rotation

        _set_pose(
            self._node(self._object_node, target), quaternion_to_rotation(quaternion), position
        )

    def _draw_cones(self, target: Any, frame: ObjectFrame) -> None:
        """Each touching contact's pyramid: apex at the contact, axis along the OUTWARD normal.

        Drawn outside the object (the mirror image of the cone of forces on
        it), where the body does not hide it: a force on the object (its arrow
        points in) is inside the friction cone when the arrow's line, continued
        out of the object, runs inside the pyramid.
        """
        assert self.cones is not None
        frames = contact_rotations(-np.asarray(frame.contact_normals, dtype=float))
        touching = frame.touching
        for k, tip in enumerate(self.tip_frames):
            p = frame.contact_points[k]
            shown = bool(touching[k]) and bool(np.isfinite(p).all())
            _set_pose(
                self._node(f"{ROOT}/{self.cones.label}/{tip}", target),
                frames[k] if shown else np.eye(3),
                p if shown else np.zeros(3),
                (1, 1, 1) if shown else (_HIDDEN,) * 3,
            )

    # ------------------------------------------------------------------ one frame
    def draw_state(
        self,
        q: np.ndarray,
        *,
        forces: np.ndarray | None = None,
        targets: np.ndarray | None = None,
        tips: np.ndarray | None = None,
        target: Any = None,
        object_frame: ObjectFrame | None = None,
    ) -> None:
        """Draw one state: hand at ``q``, force arrows, targets (live or one animation frame).

        Args:
            q: Joint positions [rad].
            forces: Fingertip forces on the object (N, 3) [N], or None.
            targets: Fingertip targets (N, 3) [m], or None.
            tips: Fingertip positions (N, 3) [m] (default from ``q``).
            target: An :class:`AnimationFrameVisualizer` to record into, or
                None to draw now.
            object_frame: The free object's pose and contacts: the object is
                moved there, the arrows drawn at its contact points while
                each fingertip touches (depth > 0), and the friction cones.
        """
        if target is None:
            self._q = np.asarray(q, dtype=float)
            self.viz.display(self._q)
        else:
            saved = self.viz.viewer
            self.viz.viewer = target
            try:
                self.viz.display(q)
            finally:
                self.viz.viewer = saved
        if targets is not None:
            self._draw_targets(np.asarray(targets, dtype=float), target)
        points = None
        if object_frame is not None and self._object_node is not None:
            self._draw_object_pose(target, object_frame.position, object_frame.quaternion)
            if self.cones is not None:
                self._draw_cones(target, object_frame)
            points = object_frame.contact_points
            if forces is not None:  # only while touching
                forces = np.where(object_frame.touching[:, None], np.asarray(forces), 0.0)
        if forces is not None:
            if points is None:
                if tips is None:
                    tips = self.hand.fingertip_positions(q)
                points = self._contact_points(np.asarray(tips))
            if self.force_scale is None:
                self._ensure_arrows(ForceScale(0.1))
            self._draw_forces(target, points, np.asarray(forces))

    # ------------------------------------------------------------------ playback
    def frame_indices(
        self, result: SimulationResult, fps: float = 30.0, speed: float = 1.0
    ) -> np.ndarray:
        """Sample indices of the animation frames: one every ``speed / fps`` s of simulated time."""
        if not (fps > 0 and speed > 0):
            raise ViewerError("fps and speed must be positive")
        t = np.asarray(result.t)
        if t.size == 0:
            raise ViewerError("the result has no samples")
        span = float(t[-1] - t[0])
        n = math.floor(span * fps / speed + 1e-9) + 1
        times = t[0] + np.arange(n) * speed / fps
        idx = np.clip(np.searchsorted(t, times - 1e-12), 0, t.size - 1)
        return idx

    def check_result(self, result: SimulationResult) -> None:
        """Raise :class:`ViewerError` if ``result`` is not a run of this hand."""
        if result.q.ndim != 2 or result.q.shape[1] != self.hand.nq:
            raise ViewerError(
                f"the result has {result.q.shape[-1]} joints but hand {self.hand.model.name!r} "
                f"has {self.hand.nq}: give the hand it was run on"
            )
        if list(result.tip_frames) != list(self.tip_frames):
            raise ViewerError(
                f"the result's fingertips {list(result.tip_frames)} are not the hand's "
                f"{list(self.tip_frames)}"
            )
        objects = result.objects
        if objects is not None:
            k, n = len(result.t), self.hand.n_fingers
            if objects.position.shape != (k, 3) or objects.contact_points.shape != (k, n, 3):
                raise ViewerError(
                    f"the result's object series has {len(objects.position)} samples and "
                    f"{objects.contact_points.shape[1:2]} contacts; the run has {k} samples "
                    f"and {n} fingertips: the file is damaged"
                )

    def prepare_object(self, result: SimulationResult) -> ObjectFrame | None:
        """Make sure the free object of ``result`` can be drawn; its first frame (None: no object).

        A run with a free object (``result.objects``) needs its shape: the
        object already added (:meth:`add_scenario`, :meth:`add_object`) or
        ``result.metadata["object"]`` (``ObjectSpec.description()``, stored by
        :meth:`Scenario.run`).

        Raises:
            ViewerError: If the run has a free object and nothing says its
                shape, or the viewer's object is free and the run has none.
        """
        objects = result.objects
        if objects is None:
            if self.object is not None and self.object.is_free:
                raise ViewerError(
                    "the viewer draws a free object but the result has no object series "
                    "(result.objects is None): play a run of the same scenario"
                )
            return None
        if self.object is None or not self.object.is_free:
            meta = result.metadata.get("object")
            if not (isinstance(meta, Mapping) and "shape" in meta):
                raise ViewerError(
                    "the result has a free object (result.objects) but no description of its "
                    "shape (result.metadata['object'] = ObjectSpec.description()): give its "
                    "scenario (multifinger view --scenario NAME; in Python "
                    "viewer.add_scenario(sc) or viewer.add_object(sc.object))"
                )
            self.add_object(meta)
        return ObjectFrame.at(objects, 0)

    def play(
        self,
        result: SimulationResult,
        *,
        fps: float = 30.0,
        speed: float = 1.0,
        autoplay: bool | None = None,
        force_scale: ForceScale | None = None,
        at: float | None = None,
    ) -> Animation:
        """Play a run back as a Meshcat animation (play / pause / reset / time slider / timeScale).

        Frames are taken every ``speed / fps`` seconds of simulated time and
        shown at ``fps``: ``speed`` 0.5 is slow motion. The static scene is left
        at the last frame, the camera frames the whole motion, and the force
        scale is chosen from the run's largest force (or ``force_scale``).

        Args:
            result: The run (of this hand).
            fps: Animation frame rate.
            speed: Simulated seconds per animation second.
            autoplay: Start playing when the page opens (default: unless ``at``).
            force_scale: Arrow scale (default from the largest force).
            at: Show the frame nearest this simulated time [s] as the still
                scene (default the last frame).

        Returns:
            The animation (also sent to the viewer).
        """
        self.check_result(result)
        free = self.prepare_object(result) is not None
        idx = self.frame_indices(result, fps, speed)
        q = np.asarray(result.q)[idx]
        tips = np.asarray(result.tip_positions)[idx]
        forces = np.asarray(result.contact_force)[idx]
        targets = np.asarray(result.tip_ref)[idx]
        frames: list[ObjectFrame | None] = [None] * len(idx)
        all_forces = np.asarray(result.contact_force)
        if free:
            assert result.objects is not None and self.object is not None
            frames = [ObjectFrame.at(result.objects, int(i)) for i in idx]
            self._extra_bounds.append(self.object.bounds_at(result.objects.position[idx]))
            all_forces = np.where(result.objects.contact_depth[..., None] > 0, all_forces, 0.0)
        self._extra_bounds.append(targets.reshape(-1, 3))
        sample = q[np.unique(np.linspace(0, len(q) - 1, min(len(q), 12)).astype(int))]
        self.frame_camera(list(sample))
        max_force = float(np.linalg.norm(all_forces, axis=2).max(initial=0.0))
        self._ensure_arrows(force_scale or ForceScale.for_max_force(max_force, 0.25 * self._size()))
        anim = Animation(default_framerate=fps)
        for k in range(len(idx)):
            with anim.at_frame(self.vis, k) as frame:
                self.draw_state(
                    q[k],
                    forces=forces[k],
                    targets=targets[k],
                    tips=tips[k],
                    target=frame,
                    object_frame=frames[k],
                )
        # The still scene (shown until play is pressed, and without JavaScript
        # animation): the last frame, or the one nearest ``at``.
        times = np.asarray(result.t)[idx]
        j = len(idx) - 1 if at is None else int(np.argmin(np.abs(times - at)))
        self.draw_state(
            q[j], forces=forces[j], targets=targets[j], tips=tips[j], object_frame=frames[j]
        )
        if autoplay is None:
            autoplay = at is None
        self.vis.set_animation(anim, play=autoplay, repetitions=1)
        self.animation = anim
        self.n_frames = len(idx)
        self.frame_times = times
        self.still_time = float(times[j])
        self._result_info = (float(result.t[-1] - result.t[0]), fps, speed)
        return anim

    # ------------------------------------------------------------------ camera
    def _size(self) -> float:
        return float(max(np.linalg.norm(2 * self._half_extent), 1e-3))

    def frame_camera(self, qs: Sequence[np.ndarray] | None = None) -> np.ndarray:
        """Centre the view on the hand (at ``qs``, plus object and targets) and place the camera.

        The bounding box of the hand's visual geometry at each configuration
        (and of the object and targets) is computed in the view frame (z up);
        the scene root is moved so that the box centre is at the origin (the
        orbit controls' target), and the camera is set back along the view
        direction just far enough for every corner of the box to project
        inside 90 % of Meshcat's 75° field of view (see :func:`_fit_distance`).

        Returns:
            The camera position relative to the hand centre, view frame [m].
        """
        qs = [self._q] if not qs else qs
        pts = geometry_bounds(self.hand.model, self.visual_model, qs)
        extra = [b for b in self._extra_bounds if b.size]
        if extra:
            pts = np.vstack([pts, *extra])
        pts = pts[np.isfinite(pts).all(axis=1)]
        view = pts @ self._view_rotation.T
        lo, hi = view.min(axis=0), view.max(axis=0)
        center = 0.5 * (lo + hi)
        half = 0.5 * (hi - lo)
        self._center_view, self._half_extent = center, half
        root = np.eye(4)
        root[:3, :3] = self._view_rotation
        root[:3, 3] = -center
        self.vis[ROOT].set_transform(root)
        radius = max(float(np.linalg.norm(half)), 0.01)
        direction = self._camera_direction(half)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        distance = _fit_distance(corners * half, direction)
        cam = direction * distance
        self.camera_position = cam
        # The camera lives in Meshcat's y-up "rotated" frame: (x, y, z) -> (x, z, -y).
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(cam[0]), float(cam[2]), float(-cam[1])]
        )
        # Grid: 40 cells over ~3 hand sizes, just under the hand; axes: the hand base frame.
        span = 3.0 * 2 * radius
        grid = np.diag([span / 20.0] * 3 + [1.0])
        grid[2, 3] = -half[2] - 1e-4
        self.vis["/Grid"].set_transform(grid)
        self.vis["/Grid/<object>"].set_property("color", [1.0, 1.0, 1.0, 0.35])  # fainter lines
        axes = np.eye(4)
        axes[:3, :3] = self._view_rotation * (0.25 * radius / 0.5)
        axes[:3, 3] = -center
        self.vis["/Axes"].set_transform(axes)
        if self.ground is not None:
            self._place_ground()
        return cam

    def _camera_direction(self, half: np.ndarray) -> np.ndarray:
        d = self.view_direction
        if d is None and self.hand.model.name.startswith("allegro_hand_"):
            if self.orientation == ALLEGRO_PALM_UP:
                d = np.array(ALLEGRO_VIEW_DIRECTION)
        if d is not None:
            return d / np.linalg.norm(d)
        # Look across the hand's thinner horizontal side, from 30 deg aside, 25 deg above.
        axis = 0 if half[0] < half[1] else 1
        base = np.zeros(3)
        base[axis] = -1.0
        az, el = math.radians(30.0), math.radians(25.0)
        c, s = math.cos(az), math.sin(az)
        horiz = np.array([c * base[0] - s * base[1], s * base[0] + c * base[1], 0.0])
        return np.array([horiz[0] * math.cos(el), horiz[1] * math.cos(el), math.sin(el)])

    # ------------------------------------------------------------------ live time
    def show_time(self, t: float) -> None:
        """Show the simulated time ``t`` [s] in a live view (the label ``t = 0.200 s``).

        Meshcat's live page takes scene commands only (no HTML overlay as a
        recorded page's ``#mf-time``), so the time is a text texture on a thin
        square in the scene, facing the camera placed by :meth:`frame_camera`:
        halfway between the camera and the hand, near the top of the view
        (at 80 % of the half field of view), a quarter of the view wide. Each
        call replaces it (one small message). Offline the recorded page's
        overlay shows the time, so this only keeps ``t`` (:attr:`shown_time`).
        """
        self.shown_time = float(t)
        if not self.live:
            return
        distance = float(np.linalg.norm(self.camera_position))
        if not distance > 0:  # not framed yet: as from the default camera
            distance, direction = 3.0 * self._size(), np.array([0.0, -1.0, 0.0])
        else:
            direction = self.camera_position / distance
        right = np.cross(-direction, [0.0, 0.0, 1.0])
        if np.linalg.norm(right) < 1e-9:  # looking straight down or up
            right = np.array([1.0, 0.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(direction, right)
        depth = 0.5 * distance  # from the camera
        half_height = depth * math.tan(math.radians(CAMERA_FOV_DEG / 2))
        pose = np.eye(4)
        pose[:3, :3] = np.column_stack([right, up, direction])  # the square's +z to the camera
        pose[:3, 3] = direction * (distance - depth) + up * (0.8 * half_height)
        width = 0.5 * half_height  # the text fills the square's width: ~1/4 of a 4:3 view
        text = {"type": "_text", "text": time_text(t), "font_size": 48, "font_face": "sans-serif"}
        node = self.vis[TIME_NODE]
        node.set_object(  # a thin square: its +z face carries the text
            mg.Box([width, width, 1e-3 * width]),
            # front faces only (three.js FrontSide; Meshcat's default is both): the
            # back face's text would show through, mirrored
            mg.MeshBasicMaterial(map=mg.GenericTexture(text), transparent=True, side=0),
        )
        node.set_transform(pose)

    # ------------------------------------------------------------------ output
    def _legend_html(self) -> str:
        head = f"<b>{_esc(self.title)}</b>"
        if self.animation is not None:
            dur, fps, speed = self._result_info
            head += f" &middot; playback of {dur:g} s: {self.n_frames} frames at {fps:g} fps" + (
                f", speed &times;{speed:g}" if speed != 1 else ""
            )
        items = []
        if self._targets_drawn:
            items.append(("#2ca02c", "fingertip targets"))
        if self.force_scale is not None:
            items.append(("#d62728", _esc(self.force_scale.label)))
            items.append(("#8b0000", "contact points"))
        if self.object is not None:
            items.append(
                ("#f2b134", _esc(self.object.label()))
                if self.object.is_free
                else ("#f2b134", "object")
                if self.object.kind == "sphere"
                else ("#9467bd", "object points (springs)")
            )
        if self.cones is not None:
            h = self.cone_height() * 1e3
            items.append(
                ("#9467bd", _esc(f"{self.cones.label}, drawn outside the object, {h:.3g} mm high"))
            )
        if self.ground is not None:
            items.append(("#8c8c8c", "ground"))
        swatches = " &nbsp; ".join(
            f'<span class="mf-swatch" style="background:{c}"></span>{t}' for c, t in items
        )
        tail = "drag: orbit &middot; scroll: zoom &middot; right-drag: pan"
        if self.animation is not None:
            tail = "time controls: Open Controls &rarr; Animations &middot; " + tail
        rows = [head] + ([swatches] if swatches else []) + [tail]
        legend = '<div id="mf-legend">' + "<br>".join(rows) + "</div>"
        if self.still_time is None:
            return legend
        return f'<div id="mf-time">{time_text(self.still_time)}</div>\n' + legend

    def _extra_js(self) -> str:
        """The simulated time of the frame shown, kept up to date in ``#mf-time``.

        Frame k of the animation is at animation time k / fps and shows the
        sample at ``frame_times[k]``. Until the animation is played or the time
        slider moved, the page shows the still scene and its time. (Meshcat's
        controls start closed so that they do not cover the hand: "Open
        Controls" -> Animations has the time controls.)
        """
        if self.still_time is None or self.animation is None:
            return ""
        _, fps, _ = self._result_info
        times = ",".join(f"{t:.6f}" for t in self.frame_times)
        return _TIME_JS.format(times=times, fps=f"{fps:g}", still=f"{self.still_time:.6f}")

    def to_html(self, *, content: bool = True) -> str:
        """One standalone HTML page of the scene (no network, no server needed).

        Args:
            content: False gives the same page with nothing drawn (camera,
                grid and background only), e.g. to compare screenshots.
        """
        from multifinger.viz._recorder import scene_html

        if self.recorder is None:  # live: ask Meshcat's server, add the legend
            page = self.vis.static_html()
            return page.replace("</body>", self._legend_html() + "\n</body>", 1)
        return scene_html(
            self.recorder.commands(content=content),
            title=self.title,
            overlay_html=self._legend_html() if content else "",
            extra_js=self._extra_js() if content else "",
        )

    def save_html(self, path: str | Path, *, content: bool = True) -> Path:
        """Write :meth:`to_html` to ``path`` (atomically: no partial page on failure)."""
        from multifinger.io_utils import atomic_write_text

        return atomic_write_text(path, self.to_html(content=content), "html")

    def close(self) -> None:
        """Stop the live server (a no-op offline)."""
        if not self.live:
            return
        window = self.vis.window
        proc = getattr(window, "server_proc", None)
        with contextlib.suppress(Exception):
            window.zmq_socket.close(linger=0)
        if proc is not None and proc.poll() is None:
            proc.kill()
            with contextlib.suppress(Exception):
                proc.wait(timeout=10)

    def __enter__(self) -> HandViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def time_text(t: float) -> str:
    """The time overlay's text: ``t = 0.200 s`` (simulated time)."""
    return f"t = {t:.3f} s"


#: Keeps ``#mf-time`` on the simulated time of the frame Meshcat shows.
_TIME_JS = """
(function () {{
  var times = [{times}];  // simulated time of each animation frame [s]
  var fps = {fps}, still = {still};
  var box = document.getElementById("mf-time");
  var animator = viewer.animator, started = false, last = animator.time;
  function tick() {{
    if (animator.playing || animator.time !== last) started = true;
    last = animator.time;
    var t = still;
    if (started) {{
      var k = Math.round(animator.time * fps);
      t = times[Math.min(times.length - 1, Math.max(0, k))];
    }}
    box.textContent = "t = " + t.toFixed(3) + " s";
    box.dataset.source = started ? "animation" : "still";  // set by this script only
    box.dataset.animatorTime = String(animator.time);  // the animator's clock [s] it read
    window.requestAnimationFrame(tick);
  }}
  tick();
}})();
"""


def _esc(text: str) -> str:
    import html

    return html.escape(text)
