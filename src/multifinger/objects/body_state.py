"""The kinematic state of one free rigid body."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from multifinger import validation as v
from multifinger.exceptions import SpecError

#: A quaternion whose norm is within this of 1 is normalised; others are refused.
QUATERNION_TOLERANCE = 1e-3


def quaternion_to_rotation(quaternion: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(c) for c in quaternion)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def quaternions_to_rotations(quaternions: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) of unit quaternions (K, 4), x y z w, in one pass.

    Eigen's ``toRotationMatrix`` arithmetic, operation for operation, so each
    matrix is the one :func:`quaternion_to_rotation` gives (tested), without
    one Pinocchio call per sample (a 2 s run's 2 001 calls took 5 ms).
    """
    qs = np.asarray(quaternions, dtype=float)
    x, y, z, w = qs[:, 0], qs[:, 1], qs[:, 2], qs[:, 3]
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    out = np.empty((len(qs), 3, 3))
    out[:, 0, 0] = 1.0 - (tyy + tzz)
    out[:, 0, 1] = txy - twz
    out[:, 0, 2] = txz + twy
    out[:, 1, 0] = txy + twz
    out[:, 1, 1] = 1.0 - (txx + tzz)
    out[:, 1, 2] = tyz - twx
    out[:, 2, 0] = txz - twy
    out[:, 2, 1] = tyz + twx
    out[:, 2, 2] = 1.0 - (txx + tyy)
    return out


def rotation_to_quaternion(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix, with w >= 0."""
    q = pin.Quaternion(np.asarray(rotation, dtype=float)).coeffs().copy()
    q /= np.linalg.norm(q)
    return -q if q[3] < 0.0 else q


@dataclass(frozen=True)
class BodyState:
    """Pose and velocity of a free body, in world (hand base) axes.

    Args:
        position: COM position, (3,) [m].
        quaternion: Body-to-world orientation as a unit quaternion
            ``(x, y, z, w)``. A norm within :data:`QUATERNION_TOLERANCE` of 1
            is normalised; a zero or far-from-unit quaternion is refused.
        velocity: COM velocity, (3,) [m/s].
        angular_velocity: Angular velocity in world axes, (3,) [rad/s].

    Raises:
        SpecError: A value is not finite, or the quaternion is not a unit one.
    """

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", v.vector(self.position, "position", 3, "m"))
        object.__setattr__(self, "velocity", v.vector(self.velocity, "velocity", 3, "m/s"))
        object.__setattr__(
            self,
            "angular_velocity",
            v.vector(self.angular_velocity, "angular_velocity", 3, "rad/s"),
        )
        q = v.vector(self.quaternion, "quaternion", 4)
        norm = math.sqrt(sum(c * c for c in q))
        if norm == 0.0:
            raise SpecError(
                "quaternion", self.quaternion, "must be a unit quaternion (x, y, z, w), not zero"
            )
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise SpecError(
                "quaternion",
                self.quaternion,
                f"must be a unit quaternion (x, y, z, w); its norm is {norm:.6g}, "
                f"more than {QUATERNION_TOLERANCE:g} from 1",
            )
        object.__setattr__(self, "quaternion", tuple(c / norm for c in q))

    @classmethod
    def from_pose(
        cls,
        position: Any = (0.0, 0.0, 0.0),
        rotation: Any = None,
        velocity: Any = (0.0, 0.0, 0.0),
        angular_velocity: Any = (0.0, 0.0, 0.0),
    ) -> BodyState:
        """A state from a rotation matrix (3, 3) instead of a quaternion (None: identity)."""
        if rotation is None:
            quaternion: Any = (0.0, 0.0, 0.0, 1.0)
        else:
            matrix = np.asarray(rotation, dtype=float)
            if (
                matrix.shape != (3, 3)
                or not np.all(np.isfinite(matrix))
                or not np.allclose(matrix @ matrix.T, np.eye(3), atol=1e-6)
                or np.linalg.det(matrix) <= 0.0
            ):
                raise SpecError("rotation", matrix.tolist(), "must be a 3x3 rotation matrix")
            quaternion = tuple(rotation_to_quaternion(matrix).tolist())
        return cls(tuple(position), quaternion, tuple(velocity), tuple(angular_velocity))

    @property
    def rotation(self) -> np.ndarray:
        """Body-to-world rotation matrix, (3, 3) (a new array)."""
        return quaternion_to_rotation(np.array(self.quaternion))

    def as_array(self) -> np.ndarray:
        """``[position (3), quaternion xyzw (4), velocity (3), angular_velocity (3)]``, (13,)."""
        return np.array([*self.position, *self.quaternion, *self.velocity, *self.angular_velocity])

    @classmethod
    def from_array(cls, array: Any) -> BodyState:
        """The inverse of :meth:`as_array`."""
        a = np.asarray(array, dtype=float)
        if a.shape != (13,):
            raise SpecError("state", array, "must be 13 numbers: p (3), q xyzw (4), v (3), w (3)")
        return cls(tuple(a[:3]), tuple(a[3:7]), tuple(a[7:10]), tuple(a[10:13]))


__all__ = ["QUATERNION_TOLERANCE", "BodyState", "quaternion_to_rotation", "rotation_to_quaternion"]
