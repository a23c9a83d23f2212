r"""The rigid-object family: mass, inertia and contact geometry of a free object.

Every object is described in its **body frame**: origin at the centre of mass,
axes along the shape's symmetry axes (a cylinder's axis is body :math:`z`). A
pose is a position :math:`p` (3,) [m] of the centre of mass and a rotation
:math:`R` (3, 3) mapping body to world (hand base) axes:
:math:`x_{world} = p + R\,x_{body}`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
import pinocchio as pin

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.registry import Registry

ObjectKind = Literal["box", "capsule", "cylinder", "mesh", "sphere"]

#: Accepted object masses [kg]: 1 mg to 100 kg (the hand's own range,
#: :data:`multifinger.validation.MASS_RANGE`).
MASS_RANGE = v.MASS_RANGE
#: Accepted object dimensions (radius, edge, length) [m]: 1 mm to 2 m
#: (:data:`multifinger.validation.LENGTH_RANGE`).
LENGTH_RANGE = v.LENGTH_RANGE
_MASS_VALID = "must be in [1 mg, 100 kg], the physical range of an object's mass [kg]"
_LENGTH_VALID = "must be in [1 mm, 2 m], the physical range of an object's dimensions [m]"
_REL_TOL = 1e-9  # relative tolerance of the inertia checks (symmetry, triangle inequality)


def _length(value: Any, name: str) -> float:
    """A dimension [m] within :data:`LENGTH_RANGE`."""
    x = v.number(value, name, "m")
    if not LENGTH_RANGE[0] <= x <= LENGTH_RANGE[1]:
        raise SpecError(name, value, _LENGTH_VALID)
    return x


def _inertia_matrix(value: Any) -> np.ndarray:
    """Validate a 3×3 inertia about the COM [kg m²] and return it as an array."""
    valid = (
        "must be a finite, symmetric, positive-definite 3x3 matrix [kg m^2] whose principal "
        "moments satisfy the triangle inequality I_a + I_b >= I_c"
    )
    try:
        inertia = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SpecError("inertia", value, valid) from None
    value = inertia.tolist()  # shown on one line in the messages
    if inertia.shape != (3, 3):
        raise SpecError("inertia", value, f"{valid}; got shape {inertia.shape}")
    if not np.all(np.isfinite(inertia)):
        raise SpecError("inertia", value, f"{valid}; it holds NaN or inf")
    scale = float(np.max(np.abs(inertia)))
    if scale == 0.0 or np.max(np.abs(inertia - inertia.T)) > _REL_TOL * scale:
        raise SpecError("inertia", value, f"{valid}; it is zero or not symmetric")
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if moments[0] <= 0.0:
        raise SpecError(
            "inertia", value, f"{valid}; its principal moments {moments.tolist()} are not all > 0"
        )
    if moments[0] + moments[1] < moments[2] * (1.0 - _REL_TOL):
        raise SpecError(
            "inertia",
            value,
            f"{valid}; principal moments {moments.tolist()} break it "
            f"({moments[0]:.4g} + {moments[1]:.4g} < {moments[2]:.4g})",
        )
    return 0.5 * (inertia + inertia.T)


#: Object classes by shape name (the ``shape`` key of a scenario's ``[object]``);
#: each shape registers itself in its own file.
OBJECT_TYPES: Registry[type] = Registry("object shape", key="shape")


@dataclass(frozen=True)
class RigidObject(ABC):
    """A free rigid body of one shape (sphere, box, cylinder, capsule or convex mesh).

    Args:
        mass: Mass [kg], in :data:`MASS_RANGE`.
        inertia: Inertia tensor about the centre of mass in body axes
            (3×3) [kg m²], keyword only. Default (None): the uniform solid of
            the shape. Must be symmetric, positive definite and satisfy the
            triangle inequality of its principal moments.

    Raises:
        SpecError: A field is out of range (``mass``, ``inertia``, ``radius``,
            ``size``, ``length``, ``vertices``).
    """

    mass: float
    inertia: tuple[tuple[float, float, float], ...] | None = field(default=None, kw_only=True)

    #: Shape name, one of ``"sphere"``, ``"box"``, ``"cylinder"``, ``"capsule"``, ``"mesh"``.
    kind: ClassVar[ObjectKind]

    def __post_init__(self) -> None:
        mass = v.number(self.mass, "mass", "kg")
        if not MASS_RANGE[0] <= mass <= MASS_RANGE[1]:
            raise SpecError("mass", self.mass, _MASS_VALID)
        object.__setattr__(self, "mass", mass)
        self._validate_shape()
        inertia = self._solid_inertia() if self.inertia is None else _inertia_matrix(self.inertia)
        if self.inertia is not None:
            object.__setattr__(self, "inertia", tuple(tuple(float(x) for x in r) for r in inertia))
        inertia.setflags(write=False)
        object.__setattr__(self, "_inertia_body", inertia)
        inverse = np.linalg.inv(inertia)
        inverse.setflags(write=False)
        object.__setattr__(self, "_inverse_inertia_body", inverse)
        points = np.ascontiguousarray(self.ground_points(), dtype=float)
        points.setflags(write=False)
        object.__setattr__(self, "_ground_points", points)

    # ------------------------------------------------------------ shape-specific parts
    @abstractmethod
    def _validate_shape(self) -> None:
        """Validate and normalise the shape fields (raise SpecError)."""

    @abstractmethod
    def _solid_inertia(self) -> np.ndarray:
        """Inertia of the uniform solid about its COM in body axes [kg m²]."""

    @abstractmethod
    def _closest_surface(self, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Signed distance, surface point and outward normal for body-frame points.

        Args:
            centers: Query points in body axes, (M, 3) [m].

        Returns:
            ``(distance (M,), point (M, 3), normal (M, 3))``: the signed
            distance from each query point to the surface (< 0 inside) [m],
            the nearest surface point [m] and the unit outward normal there,
            all in body axes.
        """

    @abstractmethod
    def ground_points(self) -> np.ndarray:
        """Body-frame points tested against a plane, (P, 3) [m]."""

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius of the smallest COM-centred sphere that holds the object [m]."""

    @property
    @abstractmethod
    def volume(self) -> float:
        """Volume of the shape [m³]."""

    #: Distance from each ground point to the surface along the plane normal [m]
    #: (a sphere's single ground point is its centre: offset = radius).
    _plane_offset: ClassVar[float] = 0.0

    # ------------------------------------------------------------ shared API
    @property
    def inertia_body(self) -> np.ndarray:
        """Inertia about the COM in body axes, (3, 3) [kg m²] (read-only)."""
        return self._inertia_body  # type: ignore[attr-defined]

    @property
    def inverse_inertia_body(self) -> np.ndarray:
        """Inverse of :attr:`inertia_body`, (3, 3) [1/(kg m²)] (read-only)."""
        return self._inverse_inertia_body  # type: ignore[attr-defined]

    def inertia_world(self, rotation: np.ndarray) -> np.ndarray:
        r"""Inertia about the COM in world axes, :math:`R I R^T` [kg m²].

        Args:
            rotation: Body-to-world rotation, (3, 3).
        """
        rotation = np.asarray(rotation, dtype=float)
        return rotation @ self._inertia_body @ rotation.T  # type: ignore[attr-defined]

    def sphere_contact(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        centers: np.ndarray,
        radius: float | np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contact of M query spheres (e.g. fingertips) with the object at a pose.

        Args:
            position: Object COM position in world, (3,) [m].
            rotation: Body-to-world rotation, (3, 3).
            centers: Sphere centres in world, (M, 3) [m].
            radius: Sphere radius [m], a scalar or (M,).

        Returns:
            ``(depth (M,), point (M, 3), normal (M, 3))`` in world: the
            penetration [m] (> 0 when the sphere presses into the object;
            radius minus the signed distance from the centre to the surface,
            so a centre inside the object gives depth > radius), the contact
            point on the object's surface [m], and the object's unit outward
            normal there, pointing from the object towards the sphere centre.
        """
        position = np.asarray(position, dtype=float)
        rotation = np.asarray(rotation, dtype=float)
        body = (np.asarray(centers, dtype=float) - position) @ rotation  # R^T (c - p), row-wise
        distance, point, normal = self._closest_surface(body)
        return radius - distance, point @ rotation.T + position, normal @ rotation.T

    def plane_contact(
        self,
        position: np.ndarray,
        rotation: np.ndarray,
        plane_point: np.ndarray,
        plane_normal: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Penetration of the object's ground points into a plane.

        Args:
            position: Object COM position in world, (3,) [m].
            rotation: Body-to-world rotation, (3, 3).
            plane_point: A point of the plane, (3,) [m].
            plane_normal: Unit normal of the plane, pointing out of the solid
                half-space, (3,).

        Returns:
            ``(depth (P,), point (P, 3))``: how far each ground point lies
            below the plane [m] (> 0: penetrating) and the object's point in
            world [m] (a box corner, a cylinder rim sample, the sphere's
            lowest point), which sits ``depth`` below the plane.
        """
        plane_normal = np.asarray(plane_normal, dtype=float)
        points = self._ground_points @ np.asarray(rotation, dtype=float).T  # type: ignore[attr-defined]
        points += position
        if self._plane_offset:
            points -= self._plane_offset * plane_normal
        depth = (np.asarray(plane_point, dtype=float) - points) @ plane_normal
        return depth, points

    def pinocchio_model(self, gravity: np.ndarray | None = None) -> pin.Model:
        """A Pinocchio model of the object: one free-flyer joint carrying this inertia.

        The joint frame is the body frame (origin at the COM), so Pinocchio's
        configuration is ``[position (3), quaternion (x, y, z, w)]`` and its
        velocity ``[R^T v, R^T ω]`` (body axes).

        Args:
            gravity: Gravity vector in world, (3,) [m/s²]. Default: zero (the
                caller passes gravity explicitly everywhere else).
        """
        model = pin.Model()
        model.name = self.kind
        joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "object")
        model.appendBodyToJoint(
            joint,
            pin.Inertia(self.mass, np.zeros(3), np.array(self._inertia_body)),  # type: ignore[attr-defined]
            pin.SE3.Identity(),
        )
        model.addBodyFrame("object", joint, pin.SE3.Identity(), 0)
        model.gravity.linear = np.zeros(3) if gravity is None else np.asarray(gravity, float)
        return model

    @property
    def min_apparent_mass(self) -> float:
        r"""Smallest mass a point contact on the surface can feel [kg].

        A force along :math:`n` at lever :math:`r` from the COM sees
        :math:`1/m_{app} = 1/m + (r \times n)^T I^{-1} (r \times n)`; with
        :math:`|r| \le` :attr:`bounding_radius` and the smallest principal
        moment :math:`I_{min}`, :math:`m_{app} \ge 1/(1/m + r_b^2/I_{min})`,
        the value returned. It is the mass of the stiffness and damping limits
        of explicit contact (a box rocking on its corners is much lighter
        than its mass).
        """
        moment = float(np.linalg.eigvalsh(self._inertia_body)[0])  # type: ignore[attr-defined]
        return 1.0 / (1.0 / self.mass + self.bounding_radius**2 / moment)

    @property
    def n_ground_points(self) -> int:
        """Number of points :meth:`plane_contact` returns."""
        return len(self._ground_points)  # type: ignore[attr-defined]


__all__ = ["LENGTH_RANGE", "MASS_RANGE", "OBJECT_TYPES", "ObjectKind", "RigidObject"]
