"""A solid capsule: a cylinder closed by two hemispheres."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from multifinger.objects.rigid_object import OBJECT_TYPES, ObjectKind, RigidObject, _length


@OBJECT_TYPES.register("capsule")
@dataclass(frozen=True)
class Capsule(RigidObject):
    r"""The points within :math:`r` of a segment of length :math:`\ell` along body z.

    ``length`` is the segment's (the cylindrical part's) length, as in MuJoCo
    (``size = [r, ℓ/2]``) and coal (``Capsule(r, ℓ)``); the capsule's full
    extent along z is :math:`\ell + 2r`. The body origin is the segment's
    midpoint, the centre of mass.

    Default inertia (uniform solid, cylinder mass :math:`m_c = \rho\pi r^2\ell`,
    hemispheres together :math:`m_s = \rho\tfrac43\pi r^3`):
    :math:`I_{zz} = m_c\tfrac{r^2}{2} + m_s\tfrac{2r^2}{5}`,
    :math:`I_{xx} = I_{yy} = m_c(\tfrac{\ell^2}{12} + \tfrac{r^2}{4})
    + m_s(\tfrac{2r^2}{5} + \tfrac{\ell^2}{4} + \tfrac{3\ell r}{8})`.
    Against a plane it is exact, as the sphere: its two ground points are the
    segment's ends, offset by the radius along the plane normal.

    Args:
        mass: Mass [kg].
        radius: Radius [m], in :data:`~multifinger.objects.rigid_object.LENGTH_RANGE`.
        length: Length of the segment (the cylindrical part) along body z [m],
            in :data:`~multifinger.objects.rigid_object.LENGTH_RANGE`.
        inertia: Optional 3×3 inertia about the COM [kg m²] (keyword only).
    """

    radius: float
    length: float
    kind: ClassVar[ObjectKind] = "capsule"

    def _validate_shape(self) -> None:
        object.__setattr__(self, "radius", _length(self.radius, "radius"))
        object.__setattr__(self, "length", _length(self.length, "length"))
        object.__setattr__(self, "_plane_offset", self.radius)  # the ends sit r above

    def _solid_inertia(self) -> np.ndarray:
        r, ell = self.radius, self.length
        cylinder, spheres = math.pi * r * r * ell, 4.0 / 3.0 * math.pi * r**3
        density = self.mass / (cylinder + spheres)
        m_c, m_s = density * cylinder, density * spheres
        axial = m_c * r * r / 2.0 + m_s * 0.4 * r * r
        side = m_c * (ell * ell / 12.0 + r * r / 4.0) + m_s * (
            0.4 * r * r + ell * ell / 4.0 + 3.0 * ell * r / 8.0
        )
        return np.diag([side, side, axial])

    def _closest_surface(self, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        half = 0.5 * self.length
        axis = np.zeros_like(centers)
        axis[:, 2] = np.clip(centers[:, 2], -half, half)  # nearest point of the segment
        diff = centers - axis
        dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        safe = dist > 1e-15
        normal = np.where(
            safe[:, None], diff / np.where(safe, dist, 1.0)[:, None], (1.0, 0.0, 0.0)
        )  # on the segment itself: body x, as the cylinder's axis
        return dist - self.radius, axis + self.radius * normal, normal

    def ground_points(self) -> np.ndarray:
        """The segment's two ends, (2, 3) [m]; :meth:`plane_contact` offsets them by the radius."""
        half = 0.5 * self.length
        return np.array([[0.0, 0.0, -half], [0.0, 0.0, half]])

    @property
    def bounding_radius(self) -> float:
        r""":math:`\ell/2 + r` [m]."""
        return 0.5 * self.length + self.radius

    @property
    def volume(self) -> float:
        r""":math:`\pi r^2 \ell + \tfrac43\pi r^3` [m³]."""
        return math.pi * self.radius**2 * self.length + 4.0 / 3.0 * math.pi * self.radius**3


__all__ = ["Capsule"]
