"""One phalanx of a finger: a rigid link and the revolute joint that drives it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError

#: Relative tolerance of the triangle-inequality check on principal moments.
TRIANGLE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Inertia:
    r"""Rotational inertia tensor of a link about its centre of mass.

    Expressed in the phalanx frame: x along the phalanx (from its proximal joint
    to its distal end), z along the joint axis, y completing the right-handed
    frame (the flexion direction).

    Args:
        ixx: Moment about x [kg m^2].
        iyy: Moment about y [kg m^2].
        izz: Moment about z, the joint axis [kg m^2].
        ixy: Product of inertia [kg m^2].
        ixz: Product of inertia [kg m^2].
        iyz: Product of inertia [kg m^2].

    Raises:
        SpecError: If the tensor is not positive definite or its principal
            moments break the triangle inequality :math:`I_a + I_b \ge I_c`
            (no rigid body has such an inertia).
    """

    ixx: float
    iyy: float
    izz: float
    ixy: float = 0.0
    ixz: float = 0.0
    iyz: float = 0.0

    def __post_init__(self) -> None:
        for name in ("ixx", "iyy", "izz"):
            object.__setattr__(self, name, v.positive(getattr(self, name), name, "kg m^2"))
        for name in ("ixy", "ixz", "iyz"):
            object.__setattr__(self, name, v.number(getattr(self, name), name, "kg m^2"))
        principal = np.linalg.eigvalsh(self.matrix())
        if principal[0] <= 0.0:
            raise SpecError(
                "ixy/ixz/iyz",
                (self.ixy, self.ixz, self.iyz),
                f"the tensor must be positive definite (smallest principal moment "
                f"{principal[0]:.3g} kg m^2)",
            )
        a, b, c = principal
        if a + b < c * (1.0 - TRIANGLE_TOLERANCE):
            raise SpecError(
                "ixx/iyy/izz",
                (self.ixx, self.iyy, self.izz),
                f"principal moments {a:.4g}, {b:.4g}, {c:.4g} kg m^2 break the triangle "
                "inequality I_a + I_b >= I_c that every rigid body satisfies",
            )

    def matrix(self) -> np.ndarray:
        """Return the symmetric 3x3 tensor [kg m^2]."""
        return np.array(
            [
                [self.ixx, self.ixy, self.ixz],
                [self.ixy, self.iyy, self.iyz],
                [self.ixz, self.iyz, self.izz],
            ]
        )

    @classmethod
    def cylinder(cls, mass: float, length: float, radius: float) -> Inertia:
        r"""Inertia of a solid cylinder along x about its COM.

        :math:`I_{yy} = I_{zz} = m (3 r^2 + L^2) / 12`,
        :math:`I_{xx} = m r^2 / 2`: a real body, so the tensor is always valid.
        For a slender phalanx (r << L) this tends to the slender-rod value
        :math:`m L^2 / 12` that the paper's Table 1 uses.

        Args:
            mass: Link mass [kg].
            length: Link length [m].
            radius: Link radius [m].
        """
        izz = mass * (3.0 * radius**2 + length**2) / 12.0
        return cls(ixx=mass * radius**2 / 2.0, iyy=izz, izz=izz)


@dataclass(frozen=True)
class JointLimits:
    """Limits of a revolute joint, written to the URDF.

    Args:
        lower: Lowest joint angle [rad].
        upper: Highest joint angle [rad].
        effort: Largest joint torque [N m].
        velocity: Largest joint speed [rad/s].
    """

    lower: float = -math.pi / 2
    upper: float = math.pi / 2
    effort: float = 10.0
    velocity: float = 10.0

    def __post_init__(self) -> None:
        lower = v.in_range(self.lower, "lower", -2 * math.pi, 2 * math.pi, "rad")
        upper = v.in_range(self.upper, "upper", -2 * math.pi, 2 * math.pi, "rad")
        if upper <= lower:
            raise SpecError("upper", self.upper, f"must be > lower = {lower:g} [rad]")
        object.__setattr__(self, "lower", lower)
        object.__setattr__(self, "upper", upper)
        object.__setattr__(self, "effort", v.positive(self.effort, "effort", "N m"))
        object.__setattr__(self, "velocity", v.positive(self.velocity, "velocity", "rad/s"))


@dataclass(frozen=True)
class Phalanx:
    """A rigid phalanx and the revolute joint at its proximal end.

    Args:
        length: Distance from this phalanx's joint to the next joint (or to the
            fingertip contact point, for the distal phalanx) [m], in
            [1 mm, 2 m].
        mass: Link mass [kg], in [1 mg, 100 kg].
        com: Distance of the centre of mass from the proximal joint, along the
            phalanx [m]; in [0, length].
        inertia: Inertia tensor about the centre of mass, in the phalanx frame.
        radius: Radius of the cylinder drawn and used for collision [m], in
            [0.1 mm, 10 cm] (:data:`~multifinger.validation.RADIUS_RANGE`).
        joint: Limits of the joint at the proximal end.
    """

    length: float
    mass: float
    com: float
    inertia: Inertia
    radius: float = 0.005
    joint: JointLimits = field(default_factory=JointLimits)

    def __post_init__(self) -> None:
        length = v.physical_length(self.length, "length")
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "mass", v.physical_mass(self.mass, "mass"))
        object.__setattr__(self, "com", v.in_range(self.com, "com", 0.0, length, "m"))
        object.__setattr__(self, "radius", v.physical_radius(self.radius, "radius"))
        if not isinstance(self.inertia, Inertia):
            raise SpecError("inertia", self.inertia, "must be an Inertia")
        if not isinstance(self.joint, JointLimits):
            raise SpecError("joint", self.joint, "must be a JointLimits")
