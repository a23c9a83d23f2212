r"""Free objects on an optional ground plane, under gravity, with external wrenches.

The scene owns the state of every object, array-backed (world axes):

* ``positions`` (n, 3) [m]: COM positions;
* ``rotations`` (n, 3, 3): body-to-world rotations;
* ``velocities`` (n, 3) [m/s]: COM velocities;
* ``angular_momenta`` (n, 3) [kg m²/s]: world angular momenta about the COM
  (the integrated state, see :mod:`~multifinger.objects.free_body`);
* ``angular_velocities`` (n, 3) [rad/s]: :math:`R I^{-1} R^T L`;

and one slip spring (3,) per object-ground point (``slip_state``, (P, 3)).
A step computes the ground contacts with the scene's
:class:`~multifinger.contact.CoulombContact` law at every object's ground
points, adds gravity and the external force (at the COM) and torque (about the
COM) held over the step, and integrates every body with
:func:`~multifinger.objects.free_body.integrate_free_bodies`'s scheme, all
in one compiled call (:func:`~multifinger.objects.kernels.scene_step`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from multifinger import validation as v
from multifinger.contact.coulomb_contact import CoulombContact
from multifinger.contact.stiffness_limit import check_contact_stiffness
from multifinger.exceptions import ShapeError, SpecError
from multifinger.objects import kernels
from multifinger.objects.body_state import BodyState, rotation_to_quaternion
from multifinger.objects.ground import Ground
from multifinger.objects.ground_contacts import GroundContacts
from multifinger.objects.rigid_object import RigidObject

logger = logging.getLogger(__name__)

# (EPS . w)[i, j] = eps_ijk w_k, so rows @ (EPS . w) = cross(w, rows)
_EPS = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    _EPS[_i, _j, _k], _EPS[_i, _k, _j] = 1.0, -1.0


class ObjectScene:
    """Free rigid objects, an optional ground plane and gravity.

    Args:
        objects: The objects (at least one).
        ground: The ground plane, or None (free flight).
        gravity: Gravity vector in world, (3,) [m/s²].
        law: Object-ground contact law. Default (None): ``ground.contact_law()``.
            If given, its stiffness, damping and friction must equal the
            ground's (it adds the tangential parameters or Hunt-Crossley).
        start_tolerance: How far an object may start below the ground [m].
            Default (None): per object, the larger of 1 mm and the depth at
            which one contact point carries twice its weight (so a resting
            state, e.g. a saved one, can be restored).

    Raises:
        SpecError: No objects, a bad gravity, a law that disagrees with the ground.
    """

    def __init__(
        self,
        objects: Sequence[RigidObject],
        ground: Ground | None,
        gravity: Sequence[float] | np.ndarray,
        law: CoulombContact | None = None,
        *,
        start_tolerance: float | None = None,
    ) -> None:
        self.objects = tuple(objects)
        if not self.objects or not all(isinstance(o, RigidObject) for o in self.objects):
            raise SpecError("objects", objects, "must be a non-empty list of RigidObject")
        self.ground = ground
        self.gravity = np.array(v.vector(gravity, "gravity", 3, "m/s^2"))
        self.start_tolerance = (
            None
            if start_tolerance is None
            else v.non_negative(start_tolerance, "start_tolerance", "m")
        )
        self._law_field = "law"
        if ground is not None and law is None:
            law = ground.contact_law()
            self._law_field = "ground"
        elif ground is not None and law is not None:
            ours = (law.stiffness, law.damping, law.friction)
            theirs = (ground.stiffness, ground.damping, ground.friction)
            if ours != theirs:
                raise SpecError(
                    "law",
                    law,
                    f"stiffness, damping, friction {ours} must equal the ground's {theirs}; "
                    "or pass law=None to build it from the ground",
                )
        self.law = law
        n = len(self.objects)
        self.n_objects = n
        masses = np.array([o.mass for o in self.objects])
        self._inverse_mass = (1.0 / masses)[:, None]
        self._inverse_inertia = np.array([o.inverse_inertia_body for o in self.objects])
        self._weight = masses[:, None] * self.gravity
        # One packed state row per object (objects.kernels): position, rotation,
        # velocity, angular velocity, angular momentum; the names are views of it.
        self._state = np.zeros((n, kernels.STATE_WIDTH))
        self._p = self._state[:, 0:3]
        self._r = self._state[:, 3:12].reshape(n, 3, 3)  # a view: rows are 21 floats apart
        self._r[:] = np.eye(3)
        self._twist = self._state[:, 12:18]  # [v | w]
        self._v, self._w = self._state[:, 12:15], self._state[:, 15:18]
        self._l = self._state[:, 18:21]
        self._wrench = np.zeros((n, 6))  # [force | torque]
        self._force, self._torque = self._wrench[:, :3], self._wrench[:, 3:]
        self.time = 0.0
        self._checked_dt: float | None = None
        counts = [o.n_ground_points for o in self.objects] if ground is not None else [0] * n
        self.n_ground_points = int(sum(counts))
        self.ground_owner = np.repeat(np.arange(n), counts)
        self.ground_owner.setflags(write=False)
        P = self.n_ground_points
        self._slip = np.zeros((P, 3))
        self.last_contacts: GroundContacts | None = None
        # the compiled step's constants (objects.kernels.scene_step)
        self._body = np.zeros((n, kernels.BODY_WIDTH))
        self._body[:, 0] = self._inverse_mass[:, 0]
        self._body[:, 1:10] = self._inverse_inertia.reshape(n, 9)
        self._body[:, 10:13] = self._weight
        self._plane = np.zeros(4)
        self._law_parameters = np.zeros(7) if law is None else kernels.law_parameters(law)
        self._owner = np.array(self.ground_owner, dtype=np.int64)
        self._contacts = np.zeros((P, kernels.GROUND_WIDTH))
        if ground is not None:
            normal = np.array(ground.normal)
            self._plane[:3], self._plane[3] = normal, float(normal @ np.array(ground.point))
            self._normals = np.tile(normal, (P, 1))
            self._normals.setflags(write=False)
            self._body[:, 13] = [o._plane_offset for o in self.objects]
            self._ground_points = np.concatenate(
                [o._ground_points for o in self.objects]  # type: ignore[attr-defined]
            )
        else:
            self._ground_points = np.zeros((0, 3))
        self._tolerances = [self._start_tolerance(o) for o in self.objects]
        self.reset([BodyState() for _ in self.objects], _check_ground=False)

    def _start_tolerance(self, obj: RigidObject) -> float:
        """How far ``obj`` may start below the ground [m]."""
        if self.start_tolerance is not None:
            return self.start_tolerance
        if self.law is None:
            return 1e-3
        load = 2.0 * obj.mass * float(np.linalg.norm(self.gravity))
        exponent = 1.0 if self.law.law == "linear" else self.law.exponent
        return max(1e-3, (load / self.law.stiffness) ** (1.0 / exponent))

    # ------------------------------------------------------------ state
    def _views(self, array: np.ndarray) -> np.ndarray:
        view = array.view()
        view.setflags(write=False)
        return view

    @property
    def positions(self) -> np.ndarray:
        """COM positions, (n, 3) [m] (read-only view of the live state)."""
        return self._views(self._p)

    @property
    def rotations(self) -> np.ndarray:
        """Body-to-world rotations, (n, 3, 3) (read-only view)."""
        return self._views(self._r)

    @property
    def velocities(self) -> np.ndarray:
        """COM velocities, (n, 3) [m/s] (read-only view)."""
        return self._views(self._v)

    @property
    def angular_velocities(self) -> np.ndarray:
        """World angular velocities, (n, 3) [rad/s] (read-only view)."""
        return self._views(self._w)

    @property
    def angular_momenta(self) -> np.ndarray:
        """World angular momenta about the COMs, (n, 3) [kg m²/s] (read-only view)."""
        return self._views(self._l)

    @property
    def slip_state(self) -> np.ndarray:
        """Slip-spring elongations of the ground points, (P, 3) [m] (read-only view)."""
        return self._views(self._slip)

    def __reduce__(self) -> tuple[object, ...]:
        """Pickle by rebuilding (the buffers are views of each other), then restoring the state."""
        return (
            _restored_scene,
            (
                self.objects,
                self.ground,
                tuple(self.gravity),
                self.law,
                self.start_tolerance,
                self.states(),
                np.array(self._slip),
                self.time,
            ),
        )

    def set_slip_state(self, slip: np.ndarray) -> None:
        """Restore the ground points' slip springs (after :meth:`reset`, to resume a run).

        Args:
            slip: Elongations, (P, 3) [m], as read from :attr:`slip_state`.

        Raises:
            ShapeError: Wrong shape.
            SpecError: Non-finite values.
        """
        slip = np.asarray(slip, dtype=float)
        if slip.shape != self._slip.shape:
            raise ShapeError("slip", slip.shape, self._slip.shape)
        if not np.all(np.isfinite(slip)):
            raise SpecError("slip", slip.tolist(), "must be finite [m]")
        self._slip[:] = slip

    def reset(self, states: Sequence[BodyState], *, _check_ground: bool = True) -> None:
        """Set every object's state, clear the slip springs and the clock.

        Args:
            states: One :class:`BodyState` per object.

        Raises:
            SpecError: Wrong count, or an object starts more than
                ``start_tolerance`` below the ground.
        """
        if len(states) != self.n_objects or not all(isinstance(s, BodyState) for s in states):
            raise SpecError("states", states, f"must be {self.n_objects} BodyState")
        for i, (obj, state) in enumerate(zip(self.objects, states)):
            rotation = state.rotation
            if _check_ground and self.ground is not None:
                depth, _ = obj.plane_contact(
                    np.array(state.position), rotation, self.ground.point, self.ground.normal
                )
                deepest = float(depth.max())
                if deepest > self._tolerances[i]:
                    raise SpecError(
                        f"states[{i}].position",
                        state.position,
                        f"the {obj.kind} starts {deepest:.4g} m below the ground; it may start "
                        f"at most {self._tolerances[i]:.4g} m below (start_tolerance)",
                    )
            self._p[i] = state.position
            self._r[i] = rotation
            self._v[i] = state.velocity
            self._w[i] = state.angular_velocity
            self._l[i] = obj.inertia_world(rotation) @ self._w[i]
        self._slip[:] = 0.0
        self.time = 0.0
        self.last_contacts = None

    def state(self, index: int) -> BodyState:
        """State of object ``index`` (a copy)."""
        return BodyState(
            tuple(self._p[index]),
            tuple(rotation_to_quaternion(self._r[index])),
            tuple(self._v[index]),
            tuple(self._w[index]),
        )

    def states(self) -> list[BodyState]:
        """States of every object (copies)."""
        return [self.state(i) for i in range(self.n_objects)]

    def point_velocity(self, index: int, points: np.ndarray) -> np.ndarray:
        r"""World velocity of material points of an object: :math:`v + \omega \times (x - p)`.

        Args:
            index: Object index.
            points: World points, (M, 3) [m].

        Returns:
            (M, 3) [m/s].
        """
        lever = np.asarray(points, dtype=float) - self._p[index]
        return lever.dot(_EPS.dot(self._w[index])) + self._v[index]  # (EPS . w) = [w]x^T

    def kinetic_energy(self) -> np.ndarray:
        r"""Kinetic energy of each object, (n,) [J].

        :math:`\tfrac12 m v^2 + \tfrac12\omega\cdot L`.
        """
        return 0.5 * (
            np.einsum("ij,ij->i", self._v, self._v) / self._inverse_mass[:, 0]
            + np.einsum("ij,ij->i", self._w, self._l)
        )

    # ------------------------------------------------------------ stepping
    def check_step(self, dt: float, substeps: int = 1) -> None:
        """Refuse a ground contact the explicit step ``dt / substeps`` cannot resolve.

        The checks the first :meth:`step` at a new step runs (see there);
        nothing without a ground. Given the control period ``dt`` [s] and
        ``substeps`` steps per period, an error counts the substeps needed.

        Raises:
            ContactStiffnessError: The ground contact is too stiff for the step.
            SpecError: The ground contact damping is too high for the step.
        """
        if self.ground is not None:
            self._check_stiffness(dt, substeps)

    def _check_stiffness(self, dt: float, substeps: int = 1) -> None:
        r"""The explicit-contact limits at ``dt`` for the lightest apparent mass.

        Stiffness: :func:`~multifinger.contact.check_contact_stiffness` with
        the objects' smallest :attr:`~RigidObject.min_apparent_mass`. Damping:
        :math:`d\,dt/m_{app} \le 1` (explicit damping overshoots beyond it,
        and a box rocking on its corners locks into a period-2 oscillation).
        """
        law = self.law
        if law is None:  # pragma: no cover (only called with a ground, which sets a law)
            return
        light = min(self.objects, key=lambda o: o.min_apparent_mass)
        mass = light.min_apparent_mass
        load = light.mass * float(np.linalg.norm(self.gravity))
        k, name = law.normal_stiffness(load), "stiffness"
        if law.tangential_stiffness > k:  # type: ignore[operator]
            k, name = float(law.tangential_stiffness), "tangential_stiffness"  # type: ignore[arg-type]
        check_contact_stiffness(k, mass, dt, substeps, f"{self._law_field}.{name}")
        dt = dt / substeps  # the plant step, for the damping limit
        normal_damping = law.damping if law.law == "linear" else 0.0
        damping = max(normal_damping, float(law.tangential_damping))  # type: ignore[arg-type]
        if damping * dt > mass:
            name = "damping" if damping == normal_damping else "tangential_damping"
            raise SpecError(
                f"{self._law_field}.{name}",
                damping,
                f"must be <= {mass / dt:.4g} N s/m at dt = {dt:g} s (explicit damping needs "
                f"d dt <= m_app = {mass:.4g} kg, the apparent mass of the {light.kind}); "
                "lower it or the time step",
            )
        self._checked_dt = dt

    def step(
        self,
        dt: float,
        force: np.ndarray | None = None,
        torque: np.ndarray | None = None,
    ) -> GroundContacts | None:
        r"""Advance the scene by ``dt`` [s].

        Args:
            dt: Step [s]; the first step at each new ``dt`` checks the contact
                stiffness (:func:`~multifinger.contact.check_contact_stiffness`
                with the smallest :attr:`~RigidObject.min_apparent_mass`) and
                damping (:math:`d\,dt \le m_{app}`).
            force: External world forces at the COMs, (n, 3) [N] (e.g.
                fingertips, via :func:`~multifinger.objects.point_wrench`), or None.
            torque: External world torques about the COMs, (n, 3) [N m], or None.

        Returns:
            The ground contacts computed at the start of the step (also kept as
            :attr:`last_contacts`), or None without a ground.

        Raises:
            ContactStiffnessError: The ground contact is too stiff for ``dt``.
            SpecError: The ground contact damping is too high for ``dt``.
            ShapeError: ``force`` or ``torque`` has the wrong shape.
        """
        total_force, total_torque = self._force, self._torque
        n = self.n_objects
        if force is None:
            total_force[:] = 0.0
        else:
            if np.shape(force) != (n, 3):
                raise ShapeError("force", np.shape(force), (n, 3))
            total_force[:] = force
        if torque is None:
            total_torque[:] = 0.0
        else:
            if np.shape(torque) != (n, 3):
                raise ShapeError("torque", np.shape(torque), (n, 3))
            total_torque[:] = torque
        if self.ground is not None and dt != self._checked_dt:
            self._check_stiffness(dt)
        if self.compiled_law:
            kernels.scene_step(*self.step_buffers(), dt)  # gravity and the ground added there
        else:
            self._step_with_python_law(dt)
        self.time += dt
        if self.ground is None:
            return None
        c = self._contacts
        contacts = GroundContacts(
            self.ground_owner,
            c[:, 0].copy(),
            c[:, 1:4].copy(),
            self._normals,
            c[:, 4:7].copy(),
            c[:, 7] > 0.5,
        )
        self.last_contacts = contacts
        return contacts

    def _step_with_python_law(self, dt: float) -> None:
        """:meth:`step` with a law whose ``forces`` is its own (a subclass): called from Python."""
        state, wrench, owner, c = self._state, self._wrench, self._owner, self._contacts
        wrench[:, :3] += self._weight
        if self.ground is not None:
            normal = self._plane[:3]
            lever = np.einsum("pij,pj->pi", self._r[owner], self._ground_points)
            lever -= self._body[owner, 13][:, None] * normal
            velocity = self._v[owner] + np.cross(self._w[owner], lever)
            c[:, 1:4] = lever + self._p[owner]
            c[:, 0] = self._plane[3] - c[:, 1:4] @ normal
            forces, sliding = self.law.forces(  # type: ignore[union-attr]
                c[:, 0], self._normals, velocity, self._slip, dt
            )
            c[:, 4:7], c[:, 7] = forces, sliding
            np.add.at(wrench[:, :3], owner, forces)
            np.add.at(wrench[:, 3:], owner, np.cross(lever, forces))
        kernels.integrate_bodies(state, self._body, wrench, dt)

    @property
    def compiled_law(self) -> bool:
        """Whether the ground law runs compiled (``CoulombContact.forces`` not overridden).

        A subclass that overrides :meth:`CoulombContact.forces` (e.g. another
        friction model, for comparison) is called from Python instead.
        """
        return self.law is None or type(self.law).forces is CoulombContact.forces

    def step_buffers(self) -> tuple[np.ndarray, ...]:
        """The arguments of :func:`~multifinger.objects.kernels.scene_step` but ``h``.

        ``(state, body, wrench, ground_points, owner, plane, law, slip,
        contacts)``: the live buffers, for a caller that steps the scene with
        the compiled kernel directly (the closed loop's object world). The
        wrench is the external one (gravity excluded) on entry.
        """
        return (
            self._state,
            self._body,
            self._wrench,
            self._ground_points,
            self._owner,
            self._plane,
            self._law_parameters,
            self._slip,
            self._contacts,
        )


__all__ = ["ObjectScene"]


def _restored_scene(
    objects: tuple[RigidObject, ...],
    ground: Ground | None,
    gravity: tuple[float, float, float],
    law: CoulombContact | None,
    start_tolerance: float | None,
    states: list[BodyState],
    slip: np.ndarray,
    time: float,
) -> ObjectScene:
    scene = ObjectScene(objects, ground, gravity, law, start_tolerance=start_tolerance)
    scene.reset(states, _check_ground=False)
    scene.set_slip_state(slip)
    scene.time = time
    return scene
