"""A solid circular cylinder."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from multifinger.objects.rigid_object import OBJECT_TYPES, ObjectKind, RigidObject, _length

#: Samples on each rim circle used against a plane (2 rims: 2 × this many points).
CYLINDER_RIM_SAMPLES = 16


@OBJECT_TYPES.register("cylinder")
@dataclass(frozen=True)
class Cylinder(RigidObject):
    r"""A cylinder of radius :math:`r` and length :math:`\ell` along body z, centred on its COM.

    Default inertia (uniform solid): :math:`I_{zz} = \tfrac12 m r^2`,
    :math:`I_{xx} = I_{yy} = \tfrac{m}{12}(3r^2 + \ell^2)`.
    Against a plane it uses :data:`CYLINDER_RIM_SAMPLES` points on each rim
    (32 in all): standing on a cap it is exact; lying on its side it rests on
    a 16-gon, whose inscribed radius is :math:`r\cos(\pi/16) = 0.981\,r`.

    Args:
        mass: Mass [kg].
        radius: Radius [m].
        length: Length along body z [m].
        inertia: Optional 3×3 inertia about the COM [kg m²] (keyword only).
    """

    radius: float
    length: float
    kind: ClassVar[ObjectKind] = "cylinder"

    def _validate_shape(self) -> None:
        object.__setattr__(self, "radius", _length(self.radius, "radius"))
        object.__setattr__(self, "length", _length(self.length, "length"))

    def _solid_inertia(self) -> np.ndarray:
        r2, l2 = self.radius**2, self.length**2
        side = self.mass * (3.0 * r2 + l2) / 12.0
        return np.diag([side, side, 0.5 * self.mass * r2])

    def _closest_surface(self, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        radius, half = self.radius, 0.5 * self.length
        x, y, z = centers[:, 0], centers[:, 1], centers[:, 2]
        rho = np.hypot(x, y)
        on_axis = rho <= 1e-15
        safe_rho = np.where(on_axis, 1.0, rho)
        ex = np.where(on_axis, 1.0, x / safe_rho)  # radial unit vector (x on the axis)
        ey = np.where(on_axis, 0.0, y / safe_rho)
        zsign = np.where(z < 0.0, -1.0, 1.0)
        d_side = rho - radius  # > 0: outside the side surface
        d_cap = np.abs(z) - half  # > 0: beyond a cap
        # outside: nearest point of the solid
        rho_c = np.minimum(rho, radius)
        z_c = np.clip(z, -half, half)
        closest = np.stack([rho_c * ex, rho_c * ey, z_c], axis=1)
        diff = centers - closest
        outside_dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        outside = (d_side > 0.0) | (d_cap > 0.0)  # not outside_dist > 0: rounding in rho ex
        # inside: the nearer of the side and the cap
        to_side = d_side >= d_cap
        zero = np.zeros_like(x)
        in_normal = np.where(
            to_side[:, None],
            np.stack([ex, ey, zero], axis=1),
            np.stack([zero, zero, zsign], axis=1),
        )
        in_point = np.where(
            to_side[:, None],
            np.stack([radius * ex, radius * ey, z], axis=1),
            np.stack([x, y, zsign * half], axis=1),
        )
        safe = np.where(outside, outside_dist, 1.0)[:, None]
        normal = np.where(outside[:, None], diff / safe, in_normal)
        point = np.where(outside[:, None], closest, in_point)
        distance = np.where(outside, outside_dist, np.maximum(d_side, d_cap))
        return distance, point, normal

    def ground_points(self) -> np.ndarray:
        """:data:`CYLINDER_RIM_SAMPLES` points on each rim, (32, 3) [m]."""
        angle = np.arange(CYLINDER_RIM_SAMPLES) * (2.0 * math.pi / CYLINDER_RIM_SAMPLES)
        ring = np.stack([np.cos(angle), np.sin(angle)], axis=1) * self.radius
        half = 0.5 * self.length
        top = np.column_stack([ring, np.full(len(ring), half)])
        bottom = np.column_stack([ring, np.full(len(ring), -half)])
        return np.vstack([bottom, top])

    @property
    def bounding_radius(self) -> float:
        r""":math:`\sqrt{r^2 + (\ell/2)^2}` [m]."""
        return math.hypot(self.radius, 0.5 * self.length)

    @property
    def volume(self) -> float:
        r""":math:`\pi r^2 \ell` [m³]."""
        return math.pi * self.radius**2 * self.length


__all__ = ["CYLINDER_RIM_SAMPLES", "Cylinder"]
