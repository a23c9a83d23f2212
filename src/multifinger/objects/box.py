"""A solid rectangular box."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.objects.rigid_object import LENGTH_RANGE, OBJECT_TYPES, ObjectKind, RigidObject


@OBJECT_TYPES.register("box")
@dataclass(frozen=True)
class Box(RigidObject):
    r"""A box with full edge lengths :math:`(a, b, c)` along body x, y, z, centred on its COM.

    Default inertia (uniform solid):
    :math:`\tfrac{m}{12}\,\mathrm{diag}(b^2 + c^2,\; a^2 + c^2,\; a^2 + b^2)`.
    Its ground points are the 8 corners.

    Args:
        mass: Mass [kg].
        size: Full edge lengths (3,) [m], each in
            :data:`~multifinger.objects.rigid_object.LENGTH_RANGE`.
        inertia: Optional 3×3 inertia about the COM [kg m²] (keyword only).
    """

    size: tuple[float, float, float]
    kind: ClassVar[ObjectKind] = "box"

    def _validate_shape(self) -> None:
        size = v.vector(self.size, "size", 3, "m")
        low, high = LENGTH_RANGE
        if not all(low <= s <= high for s in size):
            raise SpecError(
                "size",
                self.size,
                "every edge must be in [1 mm, 2 m], the physical range of an object's "
                "dimensions [m]",
            )
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "_half", np.array(size) / 2.0)

    def _solid_inertia(self) -> np.ndarray:
        a2, b2, c2 = (s * s for s in self.size)
        return np.diag([b2 + c2, a2 + c2, a2 + b2]) * (self.mass / 12.0)

    def _closest_surface(self, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        half = self._half  # type: ignore[attr-defined]
        closest = np.clip(centers, -half, half)
        diff = centers - closest
        outside_dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        # inside (or on the surface): the nearest face is the one with the largest q = |c| - h
        q = np.abs(centers) - half
        face = np.argmax(q, axis=1)
        rows = np.arange(len(centers))
        outside = q[rows, face] > 0.0
        sign = np.where(centers[rows, face] < 0.0, -1.0, 1.0)
        inside_normal = np.zeros_like(centers)
        inside_normal[rows, face] = sign
        inside_point = centers.copy()
        inside_point[rows, face] = sign * half[face]
        safe = np.where(outside, outside_dist, 1.0)[:, None]
        normal = np.where(outside[:, None], diff / safe, inside_normal)
        point = np.where(outside[:, None], closest, inside_point)
        distance = np.where(outside, outside_dist, q[rows, face])
        return distance, point, normal

    def ground_points(self) -> np.ndarray:
        """The 8 corners, (8, 3) [m]."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return signs * self._half  # type: ignore[attr-defined]

    @property
    def bounding_radius(self) -> float:
        """Half the space diagonal [m]."""
        return 0.5 * math.sqrt(sum(s * s for s in self.size))

    @property
    def volume(self) -> float:
        """:math:`abc` [m³]."""
        return self.size[0] * self.size[1] * self.size[2]


__all__ = ["Box"]
