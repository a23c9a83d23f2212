r"""Momentum-conserving integration of free rigid bodies.

One step of length :math:`h` under a world force :math:`F` (at the COM) and a
world torque :math:`\tau` (about the COM), both held over the step:

.. math::

    v^+ &= v + h F / m \\
    L^+ &= L + h \tau \qquad (L = R I R^T \omega,\ \text{world angular momentum}) \\
    R^{1/2} &= \exp\!\big(\tfrac{h}{2}[\omega]_\times\big)\, R \\
    R^+ &= \exp\!\big(h\,[R^{1/2} I^{-1} R^{1/2\,T} L^+]_\times\big)\, R \\
    p^+ &= p + h v^+

The angular momentum :math:`L` is the stored state (the angular velocity is
recovered as :math:`\omega = R I^{-1} R^T L`), so with no torque :math:`L`
stays constant to rounding whatever the tumbling; the orientation moves on the
rotation group through the exponential map, so :math:`R` stays
orthonormal (Rodrigues' formula, :func:`~multifinger.objects.kernels.exp3`,
equal to ``pin.exp3`` to rounding), with the angular velocity of the midpoint
rotation (second order:
the kinetic energy of a tumbling box drifts 5e-7 in 10 s at 1 ms, against 3 %
with the start-of-step angular velocity). The position update uses the new
velocity (semi-implicit Euler, symplectic for contact springs). See
docs/objects.md for the measured drifts.
"""

from __future__ import annotations

import numpy as np

from multifinger.exceptions import ShapeError
from multifinger.objects.body_state import BodyState, rotation_to_quaternion
from multifinger.objects.kernels import integrate_arrays
from multifinger.objects.rigid_object import RigidObject


def integrate_free_bodies(
    positions: np.ndarray,
    rotations: np.ndarray,
    velocities: np.ndarray,
    angular_momenta: np.ndarray,
    angular_velocities: np.ndarray,
    inverse_mass: np.ndarray,
    inverse_inertia_body: np.ndarray,
    force: np.ndarray,
    torque: np.ndarray,
    dt: float,
) -> None:
    r"""Advance n free bodies by one step, in place (the module's scheme, compiled).

    Args:
        positions: COM positions, (n, 3) [m]; updated.
        rotations: Body-to-world rotations, (n, 3, 3); updated.
        velocities: COM velocities, (n, 3) [m/s]; updated.
        angular_momenta: World angular momenta about the COM, (n, 3)
            [kg m²/s]; updated.
        angular_velocities: World angular velocities, (n, 3) [rad/s]:
            :math:`R I^{-1} R^T L` on entry (used by the half-step predictor);
            on exit the same of the new state.
        inverse_mass: :math:`1/m`, (n, 1) [1/kg].
        inverse_inertia_body: :math:`I^{-1}` in body axes, (n, 3, 3).
        force: World force at the COM, gravity included, (n, 3) [N].
        torque: World torque about the COM, (n, 3) [N m].
        dt: Step [s].
    """
    integrate_arrays(
        positions,
        rotations,
        velocities,
        angular_momenta,
        angular_velocities,
        inverse_mass,
        inverse_inertia_body,
        force,
        torque,
        dt,
    )


class FreeBody:
    """One free rigid body integrated with :func:`integrate_free_bodies`.

    Args:
        obj: The body's mass and inertia.
        state: Initial state (default: at rest at the origin).
        gravity: Gravity vector in world, (3,) [m/s²]; :meth:`step` adds
            :math:`m g` to the applied force.
    """

    def __init__(
        self, obj: RigidObject, state: BodyState | None = None, gravity: np.ndarray = (0, 0, 0)
    ) -> None:
        self.object = obj
        self.gravity = np.array(gravity, dtype=float)
        if self.gravity.shape != (3,):
            raise ShapeError("gravity", self.gravity.shape, (3,))
        self._inverse_mass = np.array([[1.0 / obj.mass]])
        self._inverse_inertia_body = obj.inverse_inertia_body[None].copy()
        self._force = np.zeros((1, 3))
        self._torque = np.zeros((1, 3))
        self.reset(state if state is not None else BodyState())

    def reset(self, state: BodyState) -> None:
        """Set the state."""
        rotation = state.rotation
        self._p = np.array([state.position])
        self._r = rotation[None].copy()
        self._v = np.array([state.velocity])
        self._w = np.array([state.angular_velocity])
        self._l = (self.object.inertia_world(rotation) @ self._w[0])[None].copy()

    @property
    def state(self) -> BodyState:
        """The current state (a copy)."""
        return BodyState(
            tuple(self._p[0]),
            tuple(rotation_to_quaternion(self._r[0])),
            tuple(self._v[0]),
            tuple(self._w[0]),
        )

    @property
    def rotation(self) -> np.ndarray:
        """Body-to-world rotation, (3, 3) (a copy)."""
        return self._r[0].copy()

    @property
    def angular_momentum(self) -> np.ndarray:
        """World angular momentum about the COM, (3,) [kg m²/s] (a copy)."""
        return self._l[0].copy()

    @property
    def linear_momentum(self) -> np.ndarray:
        """World linear momentum, (3,) [kg m/s]."""
        return self.object.mass * self._v[0]

    @property
    def kinetic_energy(self) -> float:
        r""":math:`\tfrac12 m v^2 + \tfrac12 \omega \cdot L` [J]."""
        return float(
            0.5 * self.object.mass * self._v[0] @ self._v[0] + 0.5 * self._w[0] @ self._l[0]
        )

    def acceleration(
        self, force: np.ndarray = (0, 0, 0), torque: np.ndarray = (0, 0, 0)
    ) -> tuple[np.ndarray, np.ndarray]:
        r"""Instantaneous accelerations from Newton-Euler in world axes.

        :math:`a = F/m + g`, :math:`\dot\omega = I_w^{-1}(\tau - \omega \times I_w \omega)`.

        Returns:
            ``(linear (3,) [m/s²], angular (3,) [rad/s²])`` in world axes.
        """
        w, rotation, inverse = self._w[0], self._r[0], self.object.inverse_inertia_body
        return (
            np.asarray(force, float) / self.object.mass + self.gravity,
            rotation @ inverse @ rotation.T @ (np.asarray(torque, float) - np.cross(w, self._l[0])),
        )

    def step(
        self, dt: float, force: np.ndarray = (0, 0, 0), torque: np.ndarray = (0, 0, 0)
    ) -> None:
        """Advance by ``dt`` [s] under a world force [N] at the COM and torque [N m] about it."""
        self._force[0] = force
        self._force[0] += self.object.mass * self.gravity
        self._torque[0] = torque
        integrate_free_bodies(
            self._p,
            self._r,
            self._v,
            self._l,
            self._w,
            self._inverse_mass,
            self._inverse_inertia_body,
            self._force,
            self._torque,
            dt,
        )


__all__ = ["FreeBody", "integrate_free_bodies"]
