r"""Free objects in the closed loop: the scene, the fingertip contacts and what they report.

An :class:`ObjectWorld` couples the hand to an
:class:`~multifinger.objects.ObjectScene` (one free object, an optional ground
plane, gravity). Every step, for the fingertip spheres (centres :math:`X_i`,
radius :math:`r_i`) against the object at its current pose, it computes

* the penetration :math:`\delta_i`, the contact point :math:`c_i` on the
  object's surface and the outward normal :math:`n_i` (object → fingertip),
  with :meth:`RigidObject.sphere_contact`;
* the relative velocity of the fingertip with respect to the object's
  material point :math:`c_i`: :math:`\dot X_i - (v + \omega \times (c_i - p))`
  (the fingertip sphere's own spin is not modelled: its centre's velocity
  stands for the velocity of its contact point);
* the contact force with the fingertip law
  (:class:`~multifinger.contact.CoulombContact`: compliant normal force and
  the stick-slip friction spring, one spring per fingertip, kept across
  steps);

and, with a contact patch (soft fingers,
:class:`~multifinger.objects.torsional_patch.TorsionalPatch`), the torsional
friction moment :math:`m_i` about the normal, applied to the object as
:math:`m_i n_i` (its reaction on the fingertip is not applied: the hand's
plant takes point forces; see that module); and applies the force equal and
opposite: :math:`F_i` (the fingertip's force on the
object, the simulator's ``contact_force``) to the object as the wrench
:math:`(\sum F_i, \sum (c_i - p)\times F_i)`, and :math:`-F_i` to the finger
through :math:`-J^T F`.

The world also exposes what a grasp controller measures (:class:`GraspIO`),
filled from the plant's true state (perfect sensing of the object pose and the
contacts; sensor faults act on the fingertip forces only).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from multifinger.contact.coulomb_contact import CoulombContact
from multifinger.contact.stiffness_limit import check_contact_stiffness
from multifinger.exceptions import ContactStiffnessError, SpecError
from multifinger.model.hand_model import HandModel
from multifinger.objects import BodyState, ObjectScene, kernels
from multifinger.objects.disturbance import Disturbance
from multifinger.objects.torsional_patch import NO_PATCH, TorsionalPatch
from multifinger.simulation.link_contacts import LinkBuffers, LinkContacts
from multifinger.simulation.stages.pushes import PushStage

#: Floats per object in the world row: position (3), rotation (9, row-major),
#: velocity (3), angular velocity (3).
OBJECT_WIDTH = 18
#: Floats per fingertip contact in the world row: point (3), outward normal
#: (3), penetration (1), sliding flag (1), relative tangential velocity (3).
CONTACT_WIDTH = 11


@dataclass(frozen=True)
class AdvanceParts:
    """What :meth:`ObjectWorld.advance_kernel`'s compiled call is made of, for a lockstep batch.

    ``world_advance(*before, wrench, *after)`` is the call, with ``wrench``
    the push acting at ``clock[0]`` (``pushes.wrench``) or zeros; then the
    clock and the scene's time move by ``h`` [s].
    """

    scene: ObjectScene
    clock: np.ndarray
    pushes: PushStage
    has_ground: bool
    h: float
    before: tuple
    after: tuple


@dataclass(frozen=True)
class GraspIO:
    """Object and contact measurements a grasp controller reads (views, refreshed per step).

    Attributes:
        position: Object centre of mass (3,) [m], hand base frame.
        rotation: Object orientation, body to hand base (3, 3).
        velocity: Velocity of the centre of mass (3,) [m/s].
        angular_velocity: Angular velocity (3,) [rad/s], hand base axes.
        contact_points: Contact point of each fingertip on the surface (N, 3) [m].
        contact_normals: Outward surface normal there (N, 3) (object → fingertip).
        depth: Penetration of each fingertip (N,) [m] (> 0: touching).
    """

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    depth: np.ndarray


class ObjectWorld:
    """One free object (with ground and gravity) touched by the fingertips.

    Args:
        scene: The object scene (exactly one object).
        law: Fingertip–object contact law (its ``friction`` is the plant's μ).
        tip_radius: Fingertip sphere radii (N,) [m], >= 0.
        initial: The object's initial state.
        disturbances: External pushes on the object (applied by the plant
            whether or not the controller knows them).
        patch: The fingertips' contact patch (soft fingers: torsional
            friction), or None for point contacts.
        coupled: Step the object with the hand, linearly implicit in their
            fingertip contacts (:mod:`~multifinger.simulation.plants.coupled`;
            default): the fingertip law is then stable at any stiffness and
            step for the object too. False: only the hand's side is implicit,
            the object's explicit (the law must suit the object's smallest
            apparent mass, :meth:`check_stiffness`).
        links: The finger links' capsules, pressed against the object with
            the fingertips' law
            (:class:`~multifinger.simulation.link_contacts.LinkContacts`), or
            None: only the fingertips touch it. Needs ``coupled`` and the
            compiled law.

    Raises:
        SpecError: If the scene has other than one object, or a radius is bad.
    """

    def __init__(
        self,
        scene: ObjectScene,
        law: CoulombContact,
        tip_radius: np.ndarray,
        initial: BodyState,
        disturbances: Sequence[Disturbance] = (),
        patch: TorsionalPatch | None = None,
        *,
        coupled: bool = True,
        links: LinkContacts | None = None,
    ) -> None:
        if scene.n_objects != 1:
            raise SpecError(
                "objects", scene.n_objects, "the hand simulator takes exactly one free object"
            )
        radius = np.asarray(tip_radius, dtype=float)
        if radius.ndim != 1 or not np.all(np.isfinite(radius)) or np.any(radius < 0):
            raise SpecError("tip_radius", radius.tolist(), "must be N finite radii >= 0 [m]")
        self.scene, self.law, self.initial = scene, law, initial
        self.disturbances = tuple(disturbances)
        if not isinstance(coupled, bool):
            raise SpecError("coupled", coupled, "must be true or false")
        self.coupled = coupled
        if links is not None and not isinstance(links, LinkContacts):
            raise SpecError("links", links, "must be a LinkContacts or None")
        self.links = links
        #: The link contacts' buffers (0 links without ``links``).
        self.link = LinkBuffers(
            0 if links is None else links.n_links, 0 if links is None else links.support.shape[1]
        )
        self.object = scene.objects[0]
        self.tip_radius = radius
        self.n_fingers = len(radius)
        nf = self.n_fingers
        self.row = np.zeros(OBJECT_WIDTH + CONTACT_WIDTH * nf)
        obj, block = self.row[:OBJECT_WIDTH], self.row[OBJECT_WIDTH:]
        self.points = block[: 3 * nf].reshape(nf, 3)
        self.normals = block[3 * nf : 6 * nf].reshape(nf, 3)
        self.depth = block[6 * nf : 7 * nf]
        self.sliding = block[7 * nf : 8 * nf]
        self.slip_velocity = block[8 * nf : 11 * nf].reshape(nf, 3)
        self.io = GraspIO(
            position=obj[0:3],
            rotation=obj[3:12].reshape(3, 3),
            velocity=obj[12:15],
            angular_velocity=obj[15:18],
            contact_points=self.points,
            contact_normals=self.normals,
            depth=self.depth,
        )
        self.slip = np.zeros((nf, 3))  # fingertip friction springs [m]
        self.patch = patch
        self.torsion = np.zeros(nf)  # fingertip torsion springs [rad] (soft fingers)
        #: Each fingertip's moment on the object about its outward normal [N m].
        self.tip_moment = np.zeros(nf)
        # read-only views of the scene's live state (it updates them in place)
        self._scene_state = (
            scene.positions,
            scene.rotations,
            scene.velocities,
            scene.angular_velocities,
        )
        self.clock = np.zeros(1)  # [s], advanced by advance_kernel
        # d(force on the object)/d(tip position) and d/d(tip velocity) (N, 3, 3)
        self.tip_stiffness = np.zeros((nf, 3, 3))
        self.tip_damping = np.zeros((nf, 3, 3))
        self.object_force = np.zeros((1, 3))
        self.object_torque = np.zeros((1, 3))
        self.reset()

    def __reduce__(self) -> tuple[object, ...]:
        """Pickle by rebuilding (the buffers are views of one row), then restoring the state."""
        return (
            _restored_world,
            (
                self.scene,
                self.law,
                self.tip_radius,
                self.initial,
                self.disturbances,
                self.state_row(),
                self.memory(),
                float(self.clock[0]),
                self.patch,
                self.torsion.copy(),
                self.coupled,
                self.links,
                self.link.slip.copy(),
            ),
        )

    # ------------------------------------------------------------------ state
    def reset(
        self,
        objects: np.ndarray | None = None,
        memory: np.ndarray | None = None,
        time: float = 0.0,
    ) -> None:
        """Put the object at its initial state, or at a saved one.

        Args:
            time: The simulation time of that state [s] (disturbances are
                scheduled on it).
            objects: A saved (1, 13) state row (position, quaternion x y z w,
                velocity, angular velocity), as in :class:`SimState`.
            memory: Saved contact memory (N + P, 3): fingertip springs then
                the ground points'.
        """
        if objects is None:
            self.scene.reset([self.initial])
        else:
            o = np.asarray(objects, dtype=float).reshape(-1)
            self.scene.reset(
                [BodyState(tuple(o[0:3]), tuple(o[3:7]), tuple(o[7:10]), tuple(o[10:13]))]
            )
        self.clock[0] = time
        self.slip[:] = 0.0
        self.torsion[:] = 0.0  # (a soft finger's twist is in exact_state, not the memory)
        self.tip_moment[:] = 0.0
        self.link.clear()  # (the links' springs are in exact_state, not the memory)
        if memory is not None:
            mem = np.asarray(memory, dtype=float)
            self.slip[:] = mem[: self.n_fingers]
            self.scene.set_slip_state(mem[self.n_fingers :])
        self._refresh_object()

    def state_row(self) -> np.ndarray:
        """The object's state as a (1, 13) row (see :class:`SimState`)."""
        s = self.scene.state(0)
        return np.array([[*s.position, *s.quaternion, *s.velocity, *s.angular_velocity]])

    def memory(self) -> np.ndarray:
        """Contact memory (N + P, 3): fingertip friction springs, then the ground points'."""
        return np.concatenate([self.slip, np.array(self.scene.slip_state)])

    def exact_state(self) -> dict[str, object]:
        """What :meth:`state_row` rounds: the rotation matrix, angular momentum and clock.

        The state row holds a quaternion, from which the rotation and the
        angular momentum are rebuilt to rounding; these are the integrator's
        own numbers, so a run restored with them continues bit for bit
        (``SimState.parts["object"]``).
        """
        scene = self.scene
        return {
            "rotation": np.array(scene.rotations[0]),
            "angular_momentum": np.array(scene.angular_momenta[0]),
            "clock": float(self.clock[0]),
            "scene_time": float(scene.time),
            "torsion": self.torsion.tolist(),
            "link_slip": self.link.slip.tolist(),
        }

    def restore_exact(self, state: dict[str, object]) -> None:
        """After :meth:`reset` to the same state row: the integrator's exact numbers."""
        scene = self.scene
        scene._r[0] = np.asarray(state["rotation"], dtype=float).reshape(3, 3)
        scene._l[0] = np.asarray(state["angular_momentum"], dtype=float).reshape(3)
        self.clock[0] = float(state["clock"])  # type: ignore[arg-type]
        scene.time = float(state["scene_time"])  # type: ignore[arg-type]
        if "torsion" in state:
            self.torsion[:] = state["torsion"]  # type: ignore[index]
        if "link_slip" in state and self.link.slip.size:
            self.link.slip[:] = np.asarray(state["link_slip"], dtype=float)
        self._refresh_object()

    def _refresh_object(self) -> None:
        p, r, v, w = self._scene_state
        io = self.io
        io.position[:], io.rotation[:], io.velocity[:], io.angular_velocity[:] = (
            p[0],
            r[0],
            v[0],
            w[0],
        )

    def check_stiffness(self, dt: float, substeps: int) -> None:
        """Refuse a fingertip law too stiff for the object's explicit step.

        The hand takes the contact implicitly (any stiffness is stable on the
        finger's side). With ``coupled`` (the default) so does the object, and
        nothing is refused; otherwise the object is integrated explicitly, so
        the law must be soft enough for the object's smallest apparent mass at
        its surface (:attr:`RigidObject.min_apparent_mass`).

        Args:
            dt: Control period [s].
            substeps: Plant substeps per period.
        """
        if self.coupled:  # implicit on both sides: no explicit limit on the fingertip law
            return
        mass = self.object.min_apparent_mass
        k = max(self.law.stiffness, float(self.law.tangential_stiffness))  # type: ignore[arg-type]
        field = "contact.stiffness" if k == self.law.stiffness else "contact.tangential_stiffness"
        if self.law.law == "linear":
            check_contact_stiffness(k, mass, dt, substeps, field)

    def check_step(self, dt: float, substeps: int) -> None:
        """Every explicit-contact check at the plant step ``dt / substeps``.

        The fingertip law (:meth:`check_stiffness`) and, with a ground, the
        object–ground law's stiffness and damping
        (:meth:`~multifinger.objects.ObjectScene.check_step`).

        Args:
            dt: Control period [s].
            substeps: Plant substeps per period.

        Raises:
            ContactStiffnessError: A contact is too stiff for the step.
            SpecError: The ground damping is too high for the step.
        """
        self.check_stiffness(dt, substeps)
        if self.scene.ground is not None:
            self.scene.check_step(dt, substeps)

    def stable_substeps(self, dt: float, max_substeps: int) -> int:
        """The smallest substeps in ``[1, max_substeps]`` that pass :meth:`check_step`.

        Args:
            dt: Control period [s].
            max_substeps: Largest number tried, >= 1.

        Raises:
            ContactStiffnessError: Even ``max_substeps`` is too few (the error
                of that check: the largest stable stiffness, the substeps needed).
            SpecError: The ground damping is too high even at ``max_substeps``.
        """
        for n in range(1, max_substeps):
            try:
                self.check_step(dt, n)
            except (ContactStiffnessError, SpecError):
                continue
            return n
        self.check_step(dt, max_substeps)
        return max_substeps

    # ------------------------------------------------------------------ kernels
    def contact_kernel(
        self, tip_positions: np.ndarray, tip_velocities: np.ndarray, force: np.ndarray, h: float
    ) -> Callable[[], None]:
        r"""``f()``: fingertip contacts at the current state into ``force`` (N, 3).

        ``force`` receives the fingertips' forces on the object; the
        derivatives of those forces with respect to the fingertip positions and
        velocities go to :attr:`tip_stiffness` and :attr:`tip_damping`
        (:math:`k\,nn^T + k_t (I - nn^T)` for a sticking contact, the normal part
        only for a sliding one, 0 apart), for the simulator's implicit hand
        step. The slip springs integrate over ``h`` [s] (one plant step).
        """
        if type(self.law).forces is not CoulombContact.forces:
            if self.links is not None:
                raise SpecError(
                    "contact.links",
                    True,
                    "needs the compiled Coulomb law (a law with its own forces() has no link "
                    "contacts); set contact.links = false",
                )
            if self.patch is not None:
                raise SpecError(
                    "contact.patch_radius",
                    self.patch.radius,
                    "needs the compiled Coulomb law (a law with its own forces() has no patch)",
                )
            return self._python_law_kernel(tip_positions, tip_velocities, force, h)
        shape, law = kernels.shape_parameters(self.object), kernels.law_parameters(self.law)
        patch = NO_PATCH if self.patch is None else self.patch.parameters(self.law)
        torsion, moment = self.torsion, self.tip_moment
        row, radius, slip = self.row, self.tip_radius, self.slip
        stiffness, damping, contacts = self.tip_stiffness, self.tip_damping, kernels.tip_contacts

        def kernel() -> None:
            contacts(
                shape,
                law,
                patch,
                row,
                tip_positions,
                tip_velocities,
                radius,
                slip,
                torsion,
                moment,
                h,
                force,
                stiffness,
                damping,
            )

        # the same call's arguments, for the lockstep batch (one compiled loop over P runs)
        kernel.batch_args = (  # type: ignore[attr-defined]
            shape, law, patch, row, tip_positions, tip_velocities, radius, slip, torsion, moment,
            h, force, stiffness, damping,
        )  # fmt: skip
        return kernel

    def _python_law_kernel(
        self, tip_positions: np.ndarray, tip_velocities: np.ndarray, force: np.ndarray, h: float
    ) -> Callable[[], None]:
        """:meth:`contact_kernel` for a law whose ``forces`` is its own (called from Python).

        The geometry is the compiled :func:`~multifinger.objects.kernels.sphere_contacts`;
        the derivatives are those of the :class:`CoulombContact` parameters.
        """
        law, radius, io = self.law, self.tip_radius, self.io
        shape = kernels.shape_parameters(self.object)
        p, rot, vel, omega = io.position, io.rotation, io.velocity, io.angular_velocity
        points, normals, depth, sliding = self.points, self.normals, self.depth, self.sliding
        slip_velocity, slip = self.slip_velocity, self.slip
        stiffness, damping = self.tip_stiffness, self.tip_damping
        k, kt = law.stiffness, float(law.tangential_stiffness)  # type: ignore[arg-type]
        d_n, d_t = law.damping, float(law.tangential_damping)  # type: ignore[arg-type]
        hunt, p_exp, eye = law.law == "hunt_crossley", law.exponent, np.eye(3)

        def kernel() -> None:
            kernels.sphere_contacts(shape, p, rot, tip_positions, radius, depth, points, normals)
            rel = tip_velocities - vel - np.cross(omega, points - p)
            slip_velocity[:] = rel - (rel * normals).sum(axis=1)[:, None] * normals
            on_tip, slides = law.forces(depth, normals, rel, slip, h)
            np.negative(on_tip, out=force)
            sliding[:] = slides
            touching = depth > 0.0
            nn = normals[:, :, None] * normals[:, None, :]
            depth_p = np.where(touching, depth, 0.0)
            if hunt:
                kn = np.where(touching, p_exp * k * depth_p ** (p_exp - 1.0), 0.0)
                dn = d_n * depth_p**p_exp
            else:
                kn, dn = k * touching, d_n * touching
            stick = (touching & ~slides).astype(float)
            tangent = eye - nn
            stiffness[:] = kn[:, None, None] * nn + (kt * stick)[:, None, None] * tangent
            damping[:] = dn[:, None, None] * nn + (d_t * stick)[:, None, None] * tangent

        return kernel

    def link_kernel(self, hand: HandModel, velocity: np.ndarray, h: float) -> Callable[[], None]:
        """``f()``: the links' contacts at the current state into :attr:`link` (see there).

        Call it after the hand's kinematics (``computeJointJacobians`` on
        ``hand.data``): it reads the joint placements and Jacobian there.

        Args:
            hand: The plant's hand.
            velocity: Its joint velocities (a view the plant updates) [rad/s].
            h: Plant step [s] (the slip springs integrate over it).

        Raises:
            SpecError: The world has no links.
        """
        if self.links is None:
            raise SpecError("links", None, "the world has no link contacts")
        law = kernels.law_parameters(self.law)
        return self.links.kernel(hand, self.object, law, self.row, velocity, h, self.link)

    def advance_kernel(self, h: float, tip_force: np.ndarray) -> Callable[[], None]:
        """``f()``: integrate the scene over ``h`` [s] under the fingertips' forces.

        Args:
            h: Step [s].
            tip_force: The fingertips' forces on the object over the step (N, 3)
                [N] (the simulator's buffer: the implicit hand step's estimate),
                applied at the contact points.

        A disturbance acting at the world's clock (the start of the step) is
        added to the wrench.
        """
        scene, row, clock = self.scene, self.row, self.clock
        moment = self.tip_moment
        buffers = scene.step_buffers()
        advance = kernels.world_advance
        has_ground = scene.ground is not None
        pushes = PushStage(self.disturbances)  # the driver's push stage, as MuJoCo's plant
        push, none = pushes.wrench, np.zeros(6)

        if not scene.compiled_law:  # the ground law is called from Python: ObjectScene.step
            return self._python_law_advance(h, tip_force, pushes)

        link_force, link_points = self.link.force, self.link.points

        def kernel() -> None:
            if has_ground and scene._checked_dt != h:  # the check ObjectScene.step makes
                scene._check_stiffness(h)
            advance(
                tip_force,
                moment,
                row,
                push if pushes(clock[0]) else none,
                link_force,
                link_points,
                *buffers,
                h,
            )
            clock[0] += h
            scene.time += h

        # what the lockstep batch needs to make the same call (its wrench in a buffer of its own)
        kernel.batch_parts = AdvanceParts(  # type: ignore[attr-defined]
            scene,
            clock,
            pushes,
            has_ground,
            h,
            (tip_force, moment, row),
            (link_force, link_points, *buffers, h),
        )
        return kernel

    def _python_law_advance(
        self, h: float, tip_force: np.ndarray, pushes: PushStage
    ) -> Callable[[], None]:
        """:meth:`advance_kernel` through :meth:`ObjectScene.step` (a ground law of its own)."""
        scene, row, clock = self.scene, self.row, self.clock
        points, position = self.points, self.io.position
        force, torque = self.object_force, self.object_torque
        push = pushes.wrench

        normals, moment = self.normals, self.tip_moment
        link_force, link_points = self.link.force, self.link.points

        def kernel() -> None:
            force[0] = tip_force.sum(axis=0)
            torque[0] = np.cross(points - position, tip_force).sum(axis=0)
            torque[0] += moment @ normals
            if len(link_force):
                force[0] += link_force.sum(axis=0)
                torque[0] += np.cross(link_points - position, link_force).sum(axis=0)
            if pushes(clock[0]):
                scene.step(h, force + push[:3], torque + push[3:])
            else:
                scene.step(h, force, torque)
            clock[0] += h
            row[:18] = scene.step_buffers()[0][0, :18]

        return kernel


def _restored_world(
    scene: ObjectScene,
    law: CoulombContact,
    radius: np.ndarray,
    initial: BodyState,
    disturbances: tuple[Disturbance, ...],
    objects: np.ndarray,
    memory: np.ndarray,
    time: float,
    patch: TorsionalPatch | None = None,
    torsion: np.ndarray | None = None,
    coupled: bool = True,
    links: LinkContacts | None = None,
    link_slip: np.ndarray | None = None,
) -> ObjectWorld:
    world = ObjectWorld(
        scene, law, radius, initial, disturbances, patch, coupled=coupled, links=links
    )
    world.reset(objects, memory, time)
    if torsion is not None:
        world.torsion[:] = torsion
    if link_slip is not None:
        world.link.slip[:] = link_slip
    return world


__all__ = ["CONTACT_WIDTH", "OBJECT_WIDTH", "GraspIO", "ObjectWorld"]
