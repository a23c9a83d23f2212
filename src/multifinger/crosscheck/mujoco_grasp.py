r"""The same grasp controller against MuJoCo's physics: a second engine for grasp verdicts.

:class:`MujocoGrasp` takes a scenario with a free object, builds its
controller exactly as :meth:`Scenario.build` does (for
``tripod-hold``: the :class:`~multifinger.control.GraspController`, through the
:class:`~multifinger.control.Controller` interface, unchanged), and closes the
loop around MuJoCo instead of our simulator:

* **The scene.** The hand's URDF (generated from its spec, or given) loaded
  by ``mujoco.MjSpec``; the hand base frame is MuJoCo's world frame and
  gravity is the hand's ``gravity_vector``. The URDF's own collision geoms
  are switched off (our plant has no link collisions), its joint damping and
  dry friction (``<dynamics>``, which our plant has not) and its joint limits
  dropped, and a URDF hand's moving bodies take Pinocchio's inertias (each
  joint's links merged): the same mass matrix in both engines. MuJoCo's hard
  limits are replaced by our plant's own stages, the torque saturation and
  joint-stop springs of the scenario's
  :class:`~multifinger.simulation.PlantLimits`
  (:class:`~multifinger.simulation.stages.LimitStage`, once per control
  period as in our simulator), and the scenario's sensor faults and encoder
  noise reach the controller as in our simulator. A
  sphere of the hand's fingertip radius is added on the body of each
  fingertip frame's parent joint, at the frame's placement (the sphere's
  centre is the fingertip point :math:`X_i`), and the object (sphere, box or
  cylinder, the same mass and inertia about its centre of mass, a free
  joint) at the scenario's initial pose. Only fingertip–object pairs collide,
  and, with the world's link contacts (``contact.links``, on by default),
  the same capsules as our plant's on the same link bodies against the
  object (each shrunk by the object's growth with point tips, so that the
  contact distance stays ours); the URDF's own shapes never collide.
* **The contact.** Elliptic friction cones, ``condim = 3`` (point contact
  with friction, no torsion: the allocator's model; soft fingers, a scenario
  ``contact.patch_radius``, are ``condim = 4`` with MuJoCo's torsional
  friction set to the patch's :math:`\mu_t = c\,\mu\,a`), the friction
  coefficient of both geoms equal to the plant's :math:`\mu`
  (``contact.friction``), ``impratio`` :math:`\ge` 10 (see
  :class:`MujocoContact`; the softness is a choice, documented there and in
  ``docs/crosscheck.md``).
* **The step.** The control period is the scenario's ``dt``; MuJoCo
  integrates it in ``substeps`` steps of ``dt / substeps`` with the torques
  held (``qfrc_applied``), like our simulator's zero-order hold.

Every control step the loop reads :math:`q, \dot q` from MuJoCo, computes the
fingertip kinematics :math:`X, \dot X, J` with our Pinocchio model of the
same hand (:meth:`HandModel.kinematics_kernel`), fills the object's pose and
twist from MuJoCo's free joint and the contact points, normals and depths
from the object geometry exactly as :class:`ObjectWorld` does
(:meth:`RigidObject.sphere_contact`), and the measured fingertip forces from
MuJoCo's fingertip–object contacts (the force each tip exerts on the object,
hand base frame, as solved over the last physics step), calls the bound
controller kernel and applies its torques.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from multifinger import validation as v
from multifinger.control.controller import Controller
from multifinger.control.grasp_controller import GraspController
from multifinger.control.object_trajectory import ObjectTrajectory
from multifinger.crosscheck.grasp_run import GraspRun, record_grasp_run
from multifinger.crosscheck.mujoco_plant import OBJECT_NAME, MujocoPlant
from multifinger.exceptions import ModelError, SpecError
from multifinger.model.hand_model import HandModel
from multifinger.objects import Box, Capsule, ConvexMesh, Cylinder, RigidObject, Sphere
from multifinger.simulation.object_world import ObjectWorld
from multifinger.simulation.simulator import Simulator
from multifinger.trajectory import JointTrajectory

if TYPE_CHECKING:
    from multifinger.scenarios.scenario import Scenario
from multifinger.urdf.generator import exact_urdf_string

log = logging.getLogger(__name__)

#: Collision bits: fingertip spheres collide with the object only, the object's
#: own-size geom with the ground plane only (the tips' geom may be grown).
_TIP_BIT, _OBJECT_BIT, _GROUND_BIT, _OBJECT_ON_GROUND_BIT = 2, 4, 8, 16
#: The finger links' capsules (``contact.links``) collide with the object only.
_LINK_BIT = 32
#: Radius of MuJoCo's fingertip spheres with ``tips = "point"`` [m].
POINT_TIP_RADIUS = 1e-5

#: How MuJoCo models a fingertip: ``"point"``, the contact force at the
#: fingertip centre as in our plant (the object grown by the tip radius), or
#: ``"sphere"``, a rigid sphere on the distal link (the friction force acts on
#: its surface, with a moment on the link, and the tip can roll).
TipShape = Literal["point", "sphere"]


def import_mujoco() -> Any:
    """The ``mujoco`` module.

    Raises:
        ModelError: If MuJoCo is not installed (with the command to install it).
    """
    try:
        import mujoco  # type: ignore[import-untyped]
    except ImportError:
        raise ModelError(
            "the MuJoCo cross-check needs MuJoCo: pip install mujoco "
            "(it is in the test extra: pip install 'multifinger[test]')"
        ) from None
    return mujoco


@dataclass(frozen=True)
class MujocoContact:
    r"""MuJoCo's fingertip–object contact and time step.

    MuJoCo's contacts are soft constraints: ``solref = (timeconst,
    dampratio)`` sets how fast a penetration is corrected (a critically
    damped spring of time constant ``timeconst``, whatever the masses) and
    ``solimp`` how much of the constraint force is applied at a given depth.
    The default ``timeconst`` of 10 ms is within MuJoCo's advice (at least 2
    physics steps; 40 at the ``tripod-hold`` step of 0.25 ms; MuJoCo's own
    default is 20 ms) and makes MuJoCo's contact about as compliant as our
    plant's: on ``tripod-hold`` a 0.50 N fingertip squeeze sinks 0.23 mm
    into the sphere, against 0.25 mm for our 2000 N/m penalty contact (5 ms
    gives 0.06 mm, 20 ms 0.59 mm; the verdicts do not change,
    ``docs/crosscheck.md``). ``solimp`` is MuJoCo's default.

    Args:
        timeconst: ``solref[0]`` [s], > 0.
        dampratio: ``solref[1]``, > 0 (1: critical damping).
        solimp: MuJoCo's five impedance parameters.
        impratio: Ratio of frictional to normal constraint impedance, >= 1;
            MuJoCo holds a fingertip grasp only with elliptic cones and
            ``impratio`` >= 10 (``docs/crosscheck.md``).
        substeps: MuJoCo steps per control period (default 4: 0.25 ms steps
            at a 1 kHz control rate resolve the 10 ms soft contact; our plant
            needs none, its hand step is implicit).
        tips: ``"point"`` (default): the friction force acts at the fingertip
            centre :math:`X_i`, as in our plant, which does not model the
            fingertip sphere's rotation; MuJoCo's tips are then points
            (:data:`POINT_TIP_RADIUS`) and the object grows by the tip
            radius, which keeps the contact distance of a sphere object
            exactly (and of box faces and cylinder sides and caps; their
            edges become sharp instead of rounded). ``"sphere"``: rigid
            spheres on the distal links; the friction force then acts on the
            sphere's surface, with a moment about :math:`X_i` on the link,
            and a tip can roll on the object (``docs/crosscheck.md``: with
            the soft joint loops of ``tripod-hold`` the fingertips roll and
            the object drops).

    Raises:
        SpecError: A value is out of range.
    """

    timeconst: float = 0.015  # [s]
    dampratio: float = 1.0
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    impratio: float = 10.0
    substeps: int | None = 4
    tips: TipShape = "point"

    def __post_init__(self) -> None:
        object.__setattr__(self, "timeconst", v.positive(self.timeconst, "timeconst", "s"))
        object.__setattr__(self, "dampratio", v.positive(self.dampratio, "dampratio"))
        object.__setattr__(self, "solimp", v.vector(self.solimp, "solimp", 5))
        object.__setattr__(self, "impratio", v.in_range(self.impratio, "impratio", 1.0, 1e6))
        s = self.substeps
        if s is not None and (isinstance(s, bool) or not isinstance(s, int) or s < 1):
            raise SpecError("substeps", s, "must be an integer >= 1, or None (the scenario's)")
        if self.tips not in ("point", "sphere"):
            raise SpecError("tips", self.tips, "must be 'point' or 'sphere'")


def _geom_of(mujoco: Any, obj: RigidObject, grow: float) -> tuple[Any, list[float]]:
    """MuJoCo geom type and size of an object grown by ``grow`` [m] (body frame = geom frame)."""
    if isinstance(obj, Sphere):
        return mujoco.mjtGeom.mjGEOM_SPHERE, [obj.radius + grow, 0.0, 0.0]
    if isinstance(obj, Box):
        return mujoco.mjtGeom.mjGEOM_BOX, [s / 2.0 + grow for s in obj.size]
    if isinstance(obj, Cylinder):
        return mujoco.mjtGeom.mjGEOM_CYLINDER, [obj.radius + grow, obj.length / 2.0 + grow, 0.0]
    if isinstance(obj, Capsule):  # MuJoCo's size: radius, half the segment (as ours)
        return mujoco.mjtGeom.mjGEOM_CAPSULE, [obj.radius + grow, obj.length / 2.0, 0.0]
    if isinstance(obj, ConvexMesh):
        return mujoco.mjtGeom.mjGEOM_MESH, [0.0, 0.0, 0.0]
    raise SpecError(
        "object.shape", obj.kind, "must be a sphere, box, cylinder, capsule or mesh for MuJoCo"
    )


def _geom(mujoco: Any, spec: Any, obj: RigidObject, grow: float, name: str) -> dict[str, Any]:
    """``add_geom`` keywords of an object grown by ``grow`` [m]; a mesh is added to ``spec``.

    A mesh grows as the box does: each face plane moves out by ``grow``
    (sharp corners, not the rounded Minkowski sum), the vertices being those
    planes' intersection (scipy's half-space intersection). MuJoCo moves a
    mesh to its own inertial frame and offsets the geom by the same, so the
    hull stays where it is in body axes.
    """
    kind, size = _geom_of(mujoco, obj, grow)
    if not isinstance(obj, ConvexMesh):
        return {"type": kind, "size": size}
    vertices = obj.hull_vertices
    if grow > 0.0:
        from scipy.spatial import HalfspaceIntersection

        normals, offsets = obj.face_planes
        halfspaces = np.column_stack([normals, -(offsets + grow)])  # n x - (d + g) <= 0
        vertices = HalfspaceIntersection(halfspaces, np.zeros(3)).intersections
    spec.add_mesh(name=name, uservert=np.asarray(vertices, dtype=float).ravel().tolist())
    return {"type": kind, "meshname": name}


def build_mujoco_model(
    plant: HandModel,
    world: ObjectWorld,
    *,
    dt: float,
    substeps: int,
    contact: MujocoContact,
    urdf: str | Path | None = None,
) -> Any:
    """The MuJoCo model of the hand, its fingertip spheres and the free object.

    Args:
        plant: The hand (its joints and fingertip frames name MuJoCo's).
        world: The object world of the scenario (object, radii, initial state, μ).
        dt: Control period [s].
        substeps: MuJoCo steps per control period.
        contact: Contact and solver settings.
        urdf: The hand's URDF file (default: generated from ``plant.spec``).

    Returns:
        The compiled ``mujoco.MjModel``.

    Raises:
        ModelError: If the hand has neither a spec nor a URDF, or MuJoCo
            refuses it.
    """
    mujoco = import_mujoco()
    if urdf is not None:
        spec = mujoco.MjSpec.from_file(str(urdf))
    elif plant.spec is not None:
        spec = mujoco.MjSpec.from_string(exact_urdf_string(plant.spec))
    elif plant.urdf_text is not None:  # a URDF hand: Pinocchio's inertias, no meshes
        spec = mujoco.MjSpec.from_string(_without_geometry(plant.urdf_text))
        _pinocchio_inertias(spec, plant)
    else:
        raise ModelError("the hand has no spec: pass its URDF file (urdf=...) to MuJoCo")
    opt = spec.option
    opt.timestep = dt / substeps
    opt.gravity = plant.gravity_vector
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = contact.impratio
    for geom in spec.geoms:  # the URDF's collision shapes: not in our plant
        geom.contype, geom.conaffinity = 0, 0
    _joints_as_ours(mujoco, spec, plant)
    mu = world.law.friction
    patch = getattr(world, "patch", None)
    common = {  # point contacts: condim 3; soft fingers: 4, MuJoCo's torsional friction
        "condim": 3 if patch is None else 4,
        "friction": [mu, 0.0 if patch is None else patch.torsional_friction(mu), 0.0],
        "solref": [contact.timeconst, contact.dampratio],
        "solimp": list(contact.solimp),
    }
    radii = world.tip_radius
    if contact.tips == "point":
        if np.ptp(radii) > 0.0:
            raise SpecError(
                "contact.tip_radius",
                radii.tolist(),
                'must be equal on every finger for MuJoCo point tips (tips = "point"); '
                'use tips = "sphere"',
            )
        # The object grows by the tip radius and the tips shrink to a point
        # sphere of radius POINT_TIP_RADIUS: the same contact distance, with
        # the force acting at the fingertip centre.
        grow = float(radii[0]) - POINT_TIP_RADIUS
        tip_size = np.full(len(radii), POINT_TIP_RADIUS)
    else:
        grow, tip_size = 0.0, radii
    joint_bodies = {j.name: j.parent for j in spec.joints}
    model = plant.model
    for k, fid in enumerate(plant.tip_frame_ids):
        frame = model.frames[fid]
        joint_name = model.names[frame.parentJoint]
        if joint_name not in joint_bodies:
            raise ModelError(
                f"MuJoCo's model of the URDF has no joint {joint_name!r} (fingertip "
                f"{plant.tip_frames[k]!r}); its joints: {sorted(joint_bodies)}"
            )
        joint_bodies[joint_name].add_geom(
            name=f"multifinger_tip_{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[float(tip_size[k]), 0.0, 0.0],
            pos=frame.placement.translation.tolist(),
            quat=[1.0, 0.0, 0.0, 0.0],
            contype=_TIP_BIT,
            conaffinity=_OBJECT_BIT,
            **common,
        )
    links = getattr(world, "links", None)
    if links is not None:
        for i, (capsule, joint) in enumerate(zip(links.capsules, links.table[:, 0])):
            joint_name = model.names[int(joint)]
            if joint_name not in joint_bodies:
                raise ModelError(
                    f"MuJoCo's model of the URDF has no joint {joint_name!r} (link "
                    f"{capsule.link!r}); its joints: {sorted(joint_bodies)}"
                )
            size = max(capsule.radius - grow, POINT_TIP_RADIUS)
            shape = (
                {"type": mujoco.mjtGeom.mjGEOM_SPHERE, "size": [size, 0.0, 0.0],
                 "pos": list(capsule.start)}
                if capsule.length < 1e-9
                else {"type": mujoco.mjtGeom.mjGEOM_CAPSULE, "size": [size, 0.0, 0.0],
                      "fromto": [*capsule.start, *capsule.end]}
            )  # fmt: skip
            joint_bodies[joint_name].add_geom(
                name=f"multifinger_link_{i}",
                **shape,
                contype=_LINK_BIT,
                conaffinity=_OBJECT_BIT,
                **common,
            )
    obj, initial = world.object, world.initial
    x, y, z, w = initial.quaternion
    body = spec.worldbody.add_body(name=OBJECT_NAME, pos=list(initial.position), quat=[w, x, y, z])
    body.add_freejoint(name=OBJECT_NAME)
    inertia = obj.inertia_body
    body.explicitinertial = True
    body.mass = obj.mass
    body.ipos = [0.0, 0.0, 0.0]
    body.fullinertia = [
        inertia[0, 0],
        inertia[1, 1],
        inertia[2, 2],
        inertia[0, 1],
        inertia[0, 2],
        inertia[1, 2],
    ]
    body.add_geom(
        name=OBJECT_NAME,
        **_geom(mujoco, spec, obj, grow, f"{OBJECT_NAME}_mesh"),
        contype=_OBJECT_BIT,
        conaffinity=_TIP_BIT,
        **common,
    )
    ground = world.scene.ground
    if ground is not None:  # the object (its own size) on the plane; the hand never touches it
        floor = {**common, "friction": [float(ground.friction), 0.0, 0.0]}
        body.add_geom(
            name=f"{OBJECT_NAME}_on_ground",
            **_geom(mujoco, spec, obj, 0.0, f"{OBJECT_NAME}_on_ground_mesh"),
            contype=_OBJECT_ON_GROUND_BIT,
            conaffinity=_GROUND_BIT,
            **floor,
        )
        spec.worldbody.add_geom(
            name="multifinger_ground",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 1.0],
            pos=list(ground.point),
            quat=_z_to(np.asarray(ground.normal, dtype=float)),
            contype=_GROUND_BIT,
            conaffinity=_OBJECT_ON_GROUND_BIT,
            **floor,
        )
    try:
        return spec.compile()
    except ValueError as e:
        raise ModelError(f"MuJoCo cannot compile the grasp scene: {e}") from None


def _joints_as_ours(mujoco: Any, spec: Any, plant: HandModel) -> None:
    """MuJoCo's hand joints with our plant's joint dynamics: no limits, damping or friction.

    Our plant's joints have no limits (the :class:`LimitStage` stops them), no
    viscous damping and no dry friction, and their armature is the Pinocchio
    model's. MuJoCo's URDF import reads ``<dynamics damping= friction=>`` as
    joint damping and ``frictionloss``: the Allegro URDF's 3-10 N m s/rad and
    5-12 N m, forty times the 0.25 N m the grasp controller commands, lock
    its joints in MuJoCo and nowhere else (``docs/crosscheck.md``). They are
    dropped here, and logged.
    """
    model = plant.model
    dropped = []
    for joint in spec.joints:  # our LimitStage stops them (see the module docstring)
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        if np.any(np.asarray(joint.damping) != 0.0) or joint.frictionloss != 0.0:
            dropped.append(
                f"{joint.name} (damping {np.asarray(joint.damping)[0]:g} N m s/rad, "
                f"friction {joint.frictionloss:g} N m)"
            )
        joint.damping = np.zeros_like(np.asarray(joint.damping, dtype=float))
        joint.frictionloss = 0.0
        joint.stiffness = np.zeros_like(np.asarray(joint.stiffness, dtype=float))
        if model.existJointName(joint.name):
            j = model.joints[model.getJointId(joint.name)]
            if j.nv == 1:
                joint.armature = float(model.armature[j.idx_v])
    if dropped:
        log.info(
            "MuJoCo: the URDF's joint damping and friction are not in our plant, dropped "
            "for the cross-check: %s",
            ", ".join(dropped),
        )


def _pinocchio_inertias(spec: Any, plant: HandModel) -> None:
    """Give MuJoCo's moving bodies Pinocchio's inertias, each joint's links merged.

    Pinocchio merges the links welded to a joint's link (a fingertip link on
    its distal link) into one body; MuJoCo's ``fusestatic`` does the same, but
    only after checking each link alone, and the Allegro URDF's distal links
    ``link_3.0`` ... ``link_15.0`` alone break MuJoCo's A + B >= C test (their
    merged bodies pass it). With ``balanceinertia`` MuJoCo would make them
    isotropic, 26 % off Pinocchio's mass matrix on the thumb's distal joint.
    Here each joint's body takes Pinocchio's merged inertia (mass, centre of
    mass, rotational inertia about it, joint frame = MuJoCo body frame, as for
    the fingertip geoms), and the welded links carry none.

    Raises:
        ModelError: If Pinocchio's merged inertia of a joint breaks the
            triangle inequality (MuJoCo would refuse or alter it).
    """
    model = plant.model
    moving: set[str] = set()
    for body in spec.bodies:
        joints = [j.name for j in body.joints]
        parent = body.parent
        if joints or (parent is not None and parent.name in moving):
            moving.add(body.name)
        if body.name not in moving:
            continue
        body.explicitinertial = True
        named = [n for n in joints if model.existJointName(n)]
        if not named:  # welded to a moving link: merged into its joint's body
            body.mass, body.ipos, body.inertia = 0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
            body.fullinertia = [np.nan, 0.0, 0.0, 0.0, 0.0, 0.0]  # MuJoCo's "unset"
            continue
        inertia = model.inertias[model.getJointId(named[0])]
        rot = np.asarray(inertia.inertia)
        moments = np.linalg.eigvalsh(rot)
        if moments[0] + moments[1] < moments[2] * (1.0 - 1e-9):
            raise ModelError(
                f"the inertia of joint {named[0]!r}'s links, principal moments "
                f"{moments.tolist()} kg m^2, breaks A + B >= C: MuJoCo cannot take it"
            )
        body.mass = float(inertia.mass)
        body.ipos = np.asarray(inertia.lever, dtype=float).tolist()
        body.fullinertia = [rot[0, 0], rot[1, 1], rot[2, 2], rot[0, 1], rot[0, 2], rot[1, 2]]


def _without_geometry(urdf_text: str) -> str:
    """The URDF without its visual and collision elements (MuJoCo needs no meshes here)."""
    from lxml import etree

    root = etree.fromstring(urdf_text.encode("utf-8"))
    for element in root.findall(".//visual") + root.findall(".//collision"):
        element.getparent().remove(element)
    return etree.tostring(root, encoding="unicode")


def _z_to(normal: np.ndarray) -> list[float]:
    """The quaternion (w, x, y, z) turning +z onto the unit ``normal`` (MuJoCo's plane axis)."""
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, normal)
    s, c = float(np.linalg.norm(axis)), float(z @ normal)
    if s < 1e-12:
        return [1.0, 0.0, 0.0, 0.0] if c > 0 else [0.0, 1.0, 0.0, 0.0]
    half = 0.5 * np.arctan2(s, c)
    return [float(np.cos(half)), *(np.sin(half) * axis / s).tolist()]


def believed_controller(
    truth: Scenario, belief: Scenario | None, plant: HandModel, sim: Simulator
) -> tuple[Controller, JointTrajectory]:
    """The controller and reference of ``belief`` on the hand ``plant`` of ``truth``.

    Args:
        truth: The scenario the plant comes from.
        belief: What the controller believes, or None (the truth).
        plant: The hand model of ``truth``.
        sim: ``truth.build(plant)``'s simulator.

    Raises:
        SpecError: If ``belief`` is of another hand.
    """
    if belief is None:
        return sim.controller, sim.reference
    if belief.hand != truth.hand or belief.q0 != truth.q0:
        raise SpecError(
            "belief.hand",
            belief.hand,
            f"must be the truth's hand ({truth.hand!r}) with the same q0: the belief changes "
            "what the controller knows, not the hand",
        )
    believed, _ = belief.build(plant)
    return believed.controller, believed.reference


class MujocoGrasp:
    """A scenario's hand, object and controller, with MuJoCo as the plant.

    Args:
        scenario: A scenario with an ``[object]``: the truth (the plant's
            object, its contact friction is MuJoCo's μ). Its controller is
            built by :meth:`Scenario.build`.
        belief: What the controller believes instead, e.g. the same scenario
            with a lighter object or a larger ``grasp.friction``: the
            controller and its reference are built from it, on the same hand.
        contact: MuJoCo's contact and solver settings.
        urdf: The hand's URDF file, for hands without a spec.

    Raises:
        SpecError: If the scenario has no free object, or
            the belief is of another hand.
        ModelError: If MuJoCo is missing or refuses the scene.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        belief: Scenario | None = None,
        contact: MujocoContact | None = None,
        urdf: str | Path | None = None,
    ) -> None:
        self.mujoco = mujoco = import_mujoco()
        if scenario.object is None:
            raise SpecError("object", None, "the MuJoCo grasp cross-check needs an [object]")
        self.scenario, self.belief = scenario, belief
        self.plant = plant = scenario.plant()
        sim, q0 = scenario.build(plant)
        self.world: ObjectWorld = sim.world  # type: ignore[assignment]
        self.controller, self.reference = believed_controller(scenario, belief, plant, sim)
        self.q0 = q0
        # The stages our simulator puts between controller and plant, on MuJoCo's too:
        # the motors' saturation and the joint-stop springs, the sensors' faults.
        self.limits = sim.limits
        self.sensors = sim.sensors if sim.sensors is not None and sim.sensors.active else None
        self.dt = scenario.dt
        self.contact = contact or MujocoContact()
        self.substeps = self.contact.substeps or sim.substeps
        model = build_mujoco_model(
            plant, self.world, dt=self.dt, substeps=self.substeps, contact=self.contact, urdf=urdf
        )
        #: MuJoCo as the plant of the one closed-loop driver.
        self.physics = MujocoPlant(mujoco, model, plant, self.world)
        target = getattr(self.controller, "target", None)
        if not isinstance(target, ObjectTrajectory):  # a plain hand controller: hold the start
            initial = self.world.initial
            target = ObjectTrajectory(initial.position, initial.rotation)
        self.target = target

    @property
    def model(self) -> Any:
        """The MuJoCo model (``mujoco.MjModel``)."""
        return self.physics.model

    @property
    def data(self) -> Any:
        """The MuJoCo data (``mujoco.MjData``)."""
        return self.physics.data

    @property
    def tip_geoms(self) -> list[int]:
        """MuJoCo's geom ids of the fingertip spheres."""
        return self.physics.tip_geoms

    @property
    def object_body(self) -> int:
        """MuJoCo's body id of the object."""
        return self.physics.object_body

    @property
    def object_geom(self) -> int:
        """MuJoCo's geom id of the object."""
        return self.physics.object_geom

    def reset(self) -> None:
        """Hand at ``q0`` at rest, the object at its initial state; contacts solved once."""
        self.physics.reset(self.q0, np.zeros(self.plant.nq), self.dt / self.substeps)

    def simulator(self) -> Simulator:
        """The closed loop over MuJoCo: our driver, stages and controller, MuJoCo's physics."""
        return Simulator(
            self.plant,
            self.controller,
            self.reference,
            dt=self.dt,
            substeps=self.substeps,
            limits=self.limits,
            sensors=self.sensors,
            physics=self.physics,
        )

    # ------------------------------------------------------------------ run
    def run(self, duration: float | None = None) -> GraspRun:
        """Simulate from the scenario's start for ``duration`` (default the scenario's).

        Returns:
            The object trajectory, contacts and forces at every control
            sample (``round(duration / dt) + 1`` samples, as our simulator's
            :meth:`~multifinger.simulation.Simulator.run`); ``engine_depth`` is
            MuJoCo's own penetration of each fingertip. If MuJoCo finds the
            acceleration unstable (it then resets its state), the record stops
            at the last good sample and ``diverged_at`` is set.
        """
        duration = self.scenario.duration if duration is None else duration
        duration = v.in_range(duration, "duration", 0.0, 1e5, "s")
        gravity = self.plant.gravity_vector.copy()
        return record_grasp_run(self.simulator(), self.q0, duration, self.target, gravity)

    def describe(self) -> dict[str, Any]:
        """The MuJoCo settings of the run (JSON-serialisable)."""
        return {
            "engine": "mujoco",
            "version": self.mujoco.__version__,
            "timestep": self.model.opt.timestep,
            "substeps": self.substeps,
            "contact": dataclasses.asdict(self.contact),
            "controller": type(self.controller).__name__,
            "belief": None if self.belief is None else self.belief.name,
            "allocation": isinstance(self.controller, GraspController),
        }


__all__ = [
    "OBJECT_NAME",
    "POINT_TIP_RADIUS",
    "MujocoContact",
    "MujocoGrasp",
    "TipShape",
    "build_mujoco_model",
    "import_mujoco",
]
