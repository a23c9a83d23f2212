"""A solid sphere."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from multifinger.objects.rigid_object import OBJECT_TYPES, ObjectKind, RigidObject, _length


@OBJECT_TYPES.register("sphere")
@dataclass(frozen=True)
class Sphere(RigidObject):
    r"""A sphere of radius :math:`r` centred on its COM.

    Default inertia (uniform solid): :math:`\tfrac{2}{5} m r^2` about every axis.
    Against a plane the sphere is exact: its single ground point is the centre,
    offset by the radius along the plane normal (the lowest point).

    Args:
        mass: Mass [kg].
        radius: Radius [m], in :data:`~multifinger.objects.rigid_object.LENGTH_RANGE`.
        inertia: Optional 3×3 inertia about the COM [kg m²] (keyword only).
    """

    radius: float
    kind: ClassVar[ObjectKind] = "sphere"

    def _validate_shape(self) -> None:
        object.__setattr__(self, "radius", _length(self.radius, "radius"))
        object.__setattr__(self, "_plane_offset", self.radius)  # the centre sits r above

    def _solid_inertia(self) -> np.ndarray:
        return np.eye(3) * (0.4 * self.mass * self.radius**2)

    def _closest_surface(self, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        dist = np.sqrt(np.einsum("ij,ij->i", centers, centers))
        if dist.min() > 1e-15:  # the usual case: no centre at the sphere's own centre
            normal = centers / dist[:, None]
            return dist - self.radius, self.radius * normal, normal
        safe = dist > 1e-15
        normal = np.where(
            safe[:, None], centers / np.where(safe, dist, 1.0)[:, None], (0.0, 0.0, 1.0)
        )
        return dist - self.radius, self.radius * normal, normal

    def ground_points(self) -> np.ndarray:
        """The centre, (1, 3) [m]; :meth:`plane_contact` offsets it by the radius."""
        return np.zeros((1, 3))

    @property
    def bounding_radius(self) -> float:
        """The radius [m]."""
        return self.radius

    @property
    def volume(self) -> float:
        r""":math:`\tfrac{4}{3}\pi r^3` [m³]."""
        return 4.0 / 3.0 * math.pi * self.radius**3


__all__ = ["Sphere"]
