"""A rigid ground plane with contact parameters."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.contact.coulomb_contact import CoulombContact
from multifinger.exceptions import SpecError


@dataclass(frozen=True)
class Ground:
    r"""An infinite fixed plane; the solid half-space lies against its normal.

    Args:
        point: Any point of the plane, (3,) [m].
        normal: Outward normal (from the ground into free space), (3,);
            normalised here. A tilted normal makes an inclined plane.
        friction: Coulomb coefficient :math:`\mu` against objects, >= 0.
        stiffness: Normal contact stiffness [N/m], > 0.
        damping: Normal contact damping [N s/m], >= 0.

    Raises:
        SpecError: A non-finite value, a zero normal, :math:`\mu < 0`, ...
    """

    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    friction: float
    stiffness: float
    damping: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", v.vector(self.point, "point", 3, "m"))
        n = v.vector(self.normal, "normal", 3)
        norm = math.sqrt(sum(c * c for c in n))
        if norm < 1e-12:
            raise SpecError("normal", self.normal, "must be a nonzero 3-vector (the plane normal)")
        object.__setattr__(self, "normal", tuple(c / norm for c in n))
        object.__setattr__(self, "friction", v.non_negative(self.friction, "friction"))
        object.__setattr__(self, "stiffness", v.positive(self.stiffness, "stiffness", "N/m"))
        object.__setattr__(self, "damping", v.non_negative(self.damping, "damping", "N s/m"))

    def contact_law(self) -> CoulombContact:
        """The ground's law: linear spring-damper with stick-slip friction, default tangents."""
        return CoulombContact(self.stiffness, self.damping, self.friction)

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of points (..., 3) [m] above the plane [m]."""
        return (np.asarray(points, dtype=float) - self.point) @ np.array(self.normal)


__all__ = ["Ground"]
