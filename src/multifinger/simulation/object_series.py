"""Time series of a free object and its fingertip contacts (part of a simulation result)."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from multifinger.objects.kernels import rotations_to_quaternions
from multifinger.simulation.object_world import OBJECT_WIDTH


@dataclass
class ObjectSeries:
    """The free object and the fingertip contacts, sampled with the hand (K samples).

    Everything is in the hand base frame, SI units. Row k is the state at
    ``t[k]``, before the step the forces of row k act over.

    Attributes:
        position: Centre of mass (K, 3) [m].
        quaternion: Orientation (K, 4), x y z w, w >= 0.
        velocity: Velocity of the centre of mass (K, 3) [m/s].
        angular_velocity: Angular velocity (K, 3) [rad/s].
        contact_points: Contact point of each fingertip on the surface (K, N, 3) [m].
        contact_normals: Outward surface normal at each contact (K, N, 3).
        contact_depth: Penetration of each fingertip (K, N) [m] (> 0: touching).
        contact_sliding: Whether each touching contact slides (K, N).
        slip_velocity: Tangential velocity of each fingertip relative to the
            object's surface point (K, N, 3) [m/s].
    """

    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    contact_points: np.ndarray
    contact_normals: np.ndarray
    contact_depth: np.ndarray
    contact_sliding: np.ndarray
    slip_velocity: np.ndarray

    #: npz key of each field: ``object_<field>`` for the object, the field
    #: name itself for the contacts.
    @staticmethod
    def npz_key(name: str) -> str:
        """The key a field is stored under in a result's ``.npz``."""
        return f"object_{name}" if not name.startswith(("contact_", "slip_")) else name

    @classmethod
    def from_world_log(cls, log: np.ndarray, n_fingers: int) -> ObjectSeries:
        """Unpack rows of :attr:`ObjectWorld.row` (K, width)."""
        k, nf = len(log), n_fingers
        quaternion = np.empty((k, 4))
        rotations_to_quaternions(np.ascontiguousarray(log[:, 3:12]).reshape(k, 3, 3), quaternion)
        block = log[:, OBJECT_WIDTH:]
        return cls(
            position=log[:, 0:3].copy(),
            quaternion=quaternion,
            velocity=log[:, 12:15].copy(),
            angular_velocity=log[:, 15:18].copy(),
            contact_points=block[:, : 3 * nf].reshape(k, nf, 3).copy(),
            contact_normals=block[:, 3 * nf : 6 * nf].reshape(k, nf, 3).copy(),
            contact_depth=block[:, 6 * nf : 7 * nf].copy(),
            contact_sliding=block[:, 7 * nf : 8 * nf] > 0.5,
            slip_velocity=block[:, 8 * nf : 11 * nf].reshape(k, nf, 3).copy(),
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Every series by its npz key."""
        return {self.npz_key(f.name): getattr(self, f.name) for f in fields(self)}

    @classmethod
    def from_arrays(cls, data: object) -> ObjectSeries | None:
        """The series stored in an ``.npz`` mapping, or None if it holds none."""
        keys = {f.name: cls.npz_key(f.name) for f in fields(cls)}
        if keys["position"] not in data:  # type: ignore[operator]
            return None
        return cls(**{name: np.asarray(data[key]) for name, key in keys.items()})  # type: ignore[index]

    @classmethod
    def concatenate(cls, parts: list[ObjectSeries]) -> ObjectSeries:
        """Consecutive records joined."""
        return cls(
            **{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(cls)}
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ObjectSeries):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )


__all__ = ["ObjectSeries"]
