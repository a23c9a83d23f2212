"""A unilateral spring-damper between spherical fingertips and a spherical object."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from multifinger import validation as v
from multifinger.contact.contact_model import CONTACT_LAWS, ContactModel
from multifinger.exceptions import SpecError

if TYPE_CHECKING:
    from multifinger.model.hand_model import HandModel

DampingLaw = Literal["linear", "hunt_crossley"]


@dataclass(frozen=True)
class SpringDamper(ContactModel):
    r"""Unilateral contact: pushes only while a fingertip presses into the object.

    The object is a fixed sphere (centre :math:`c`, radius :math:`R`), each
    fingertip a sphere of radius :math:`r`. With the outward normal
    :math:`n = (x - c)/\lVert x - c\rVert`, the penetration
    :math:`\delta = R + r - \lVert x - c\rVert` and its rate
    :math:`\dot\delta = -\dot x \cdot n`, the normal force is

    * ``linear`` (Kelvin-Voigt): :math:`\lambda = k\delta + d\dot\delta`;
    * ``hunt_crossley``: :math:`\lambda = k\delta^p + d\,\delta^p\dot\delta`
      (damping vanishes with the penetration, so no force jump at impact);

    clipped at 0 (no pulling) and 0 when :math:`\delta \le 0`. The fingertip
    pushes the object with :math:`F = -\lambda n`.

    Args:
        stiffness: :math:`k` [N/m, or N/m^p for Hunt-Crossley], > 0.
        damping: :math:`d` [N s/m, or N s/m^(p+1)], >= 0.
        center: Object centre in the hand base frame [m].
        radius: Object radius :math:`R` [m], >= 0 (0: a point).
        tip_radius: Fingertip radius :math:`r` [m], >= 0.
        n_fingers: Number of fingertips.
        law: ``"linear"`` or ``"hunt_crossley"``.
        exponent: :math:`p` of Hunt-Crossley (1.5 is Hertzian), > 0.
    """

    stiffness: float
    damping: float
    center: tuple[float, float, float]
    radius: float
    tip_radius: float
    n_fingers: int
    law: DampingLaw = "linear"
    exponent: float = 1.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", v.positive(self.stiffness, "stiffness", "N/m"))
        object.__setattr__(self, "damping", v.non_negative(self.damping, "damping", "N s/m"))
        object.__setattr__(self, "center", v.vector(self.center, "center", 3, "m"))
        object.__setattr__(self, "radius", v.non_negative(self.radius, "radius", "m"))
        object.__setattr__(self, "tip_radius", v.non_negative(self.tip_radius, "tip_radius", "m"))
        object.__setattr__(self, "exponent", v.positive(self.exponent, "exponent"))
        if self.law not in ("linear", "hunt_crossley"):
            raise SpecError("law", self.law, "must be 'linear' or 'hunt_crossley'")
        if (
            isinstance(self.n_fingers, bool)
            or not isinstance(self.n_fingers, int)
            or (self.n_fingers < 1)
        ):
            raise SpecError("n_fingers", self.n_fingers, "must be an integer >= 1")
        object.__setattr__(self, "_center", np.array(self.center))

    @property
    def stiffness_scale(self) -> float:
        """:math:`k` [N/m] (for Hunt-Crossley, the coefficient itself)."""
        return self.stiffness

    def forces(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Unilateral contact forces of every fingertip [N]."""
        d = positions - self._center  # type: ignore[attr-defined]
        dist = np.sqrt(np.sum(d * d, axis=-1))
        n = d / np.maximum(dist, 1e-12)[..., None]
        delta = self.radius + self.tip_radius - dist
        rate = -np.sum(velocities * n, axis=-1)
        pressing = delta > 0.0
        depth = np.where(pressing, delta, 0.0)
        if self.law == "linear":
            lam = self.stiffness * depth + self.damping * rate
        else:
            dp = depth**self.exponent
            lam = self.stiffness * dp + self.damping * dp * rate
        lam = np.where(pressing, np.maximum(lam, 0.0), 0.0)
        return -lam[..., None] * n

    def reference_points(self) -> np.ndarray:
        """The object centre for every fingertip [m]."""
        return np.tile(self._center, (self.n_fingers, 1))  # type: ignore[attr-defined]


@CONTACT_LAWS.register("spring_damper")
@dataclass(frozen=True)
class SpringDamperSpec:
    """A unilateral spring-damper against a spherical object (see :class:`SpringDamper`).

    Args:
        stiffness: k [N/m] (N/m^p for Hunt-Crossley).
        damping: d [N s/m].
        center: Object centre in the hand base frame [m].
        radius: Object radius [m].
        law: ``"linear"`` or ``"hunt_crossley"``.
        exponent: Hunt-Crossley exponent p.
    """

    center: tuple[float, float, float]
    radius: float
    stiffness: float = 500.0
    damping: float = 1.0
    law: Literal["linear", "hunt_crossley"] = "linear"
    exponent: float = 1.5
    model: Literal["spring_damper"] = "spring_damper"

    @staticmethod
    def toml_fields() -> dict[str, Any]:
        """Builders of the nested TOML fields (none)."""
        return {}

    def object_description(self) -> dict[str, Any]:
        """The JSON form the viewer draws (stored in a result's ``metadata["object"]``)."""
        return {"model": "spring_damper", "center": list(self.center), "radius": self.radius}

    def build(self, hand: HandModel) -> ContactModel:
        """The contact model; the fingertip radius comes from the hand spec (0 for URDFs)."""
        tip_radius = hand.spec.fingers[0].tip_radius if hand.spec is not None else 0.0
        return SpringDamper(
            stiffness=self.stiffness,
            damping=self.damping,
            center=self.center,
            radius=self.radius,
            tip_radius=tip_radius,
            n_fingers=hand.n_fingers,
            law=self.law,
            exponent=self.exponent,
        )
