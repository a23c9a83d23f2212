"""Scenario sections of a grasp: ``[object]``, ``[ground]``, ``[grasp]``, ``[[disturbance]]``.

All in the hand base frame, SI units; see ``docs/scenarios.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from multifinger import validation as v
from multifinger.control.contact_phases import ContactPhase
from multifinger.control.grasp_controller import ObjectGains
from multifinger.control.object_trajectory import ObjectWaypoint
from multifinger.exceptions import SpecError
from multifinger.grasp import ALLOCATORS, installed_solvers
from multifinger.objects import OBJECT_TYPES, BodyState, Ground, RigidObject
from multifinger.tomlio import array_builder, dataclass_builder

#: Shape fields each object shape takes.
_SHAPE_FIELDS = {
    "sphere": ("radius",),
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "capsule": ("radius", "length"),
    "mesh": ("file",),
}
#: Optional shape fields, and the shapes that take them.
_OPTIONAL_FIELDS = {"scale": ("mesh",)}


@dataclass(frozen=True)
class ObjectSpec:
    """A free rigid object: its shape, mass and initial state.

    Args:
        shape: ``"sphere"``, ``"box"``, ``"cylinder"``, ``"capsule"`` or ``"mesh"``.
        mass: [kg].
        radius: Sphere, cylinder or capsule radius [m].
        size: Box full edge lengths (3,) [m].
        length: Cylinder length, or a capsule's segment (its cylindrical
            part), along its body z [m].
        file: A mesh's STL, OBJ, PLY or OFF file; in a scenario file, relative
            to the scenario's folder. The object is its convex hull (a
            non-convex mesh is convexified with a warning; an open one is
            refused), its body frame the mesh's moved to the centre of mass.
        scale: A mesh's file units to metres (default 1; 0.001 for millimetres).
        inertia: Inertia about the centre of mass in body axes (3 x 3)
            [kg m^2] (default: a uniform solid of the shape).
        position: Initial centre of mass [m].
        quaternion: Initial orientation (x, y, z, w).
        velocity: Initial velocity [m/s].
        angular_velocity: Initial angular velocity [rad/s].
    """

    shape: str
    mass: float
    radius: float | None = None
    size: tuple[float, float, float] | None = None
    length: float | None = None
    file: str | None = None
    scale: float | None = None
    inertia: tuple[tuple[float, float, float], ...] | None = None
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quaternion: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name, n, unit in (
            ("position", 3, "m"),
            ("quaternion", 4, ""),
            ("velocity", 3, "m/s"),
            ("angular_velocity", 3, "rad/s"),
        ):
            object.__setattr__(self, name, v.vector(getattr(self, name), name, n, unit))
        if self.size is not None:
            object.__setattr__(self, "size", v.vector(self.size, "size", 3, "m"))
        if self.inertia is not None:
            rows = self.inertia
            if not isinstance(rows, (list, tuple)) or len(rows) != 3:
                raise SpecError("inertia", rows, "must be a 3 x 3 matrix [kg m^2]")
            object.__setattr__(
                self,
                "inertia",
                tuple(v.vector(r, f"inertia[{i}]", 3, "kg m^2") for i, r in enumerate(rows)),
            )
        if self.file is not None and not isinstance(self.file, str):
            raise SpecError("file", self.file, "must be a mesh file path (a string)")
        object.__setattr__(self, "_body", None)
        object.__setattr__(self, "_body", self.body())  # a mesh is read once
        self.initial_state()

    def body(self) -> RigidObject:
        """The rigid object (shape, mass, inertia); a mesh's file is read once per spec."""
        cached = getattr(self, "_body", None)
        if cached is not None:
            return cached
        if self.shape not in OBJECT_TYPES:
            raise SpecError(
                "shape", self.shape, f"must be one of {', '.join(sorted(OBJECT_TYPES))}"
            )
        wanted = _SHAPE_FIELDS[self.shape]
        fields_: dict[str, Any] = {}
        for name in ("radius", "size", "length", "file", "scale"):
            value = getattr(self, name)
            takes = wanted + tuple(k for k, s in _OPTIONAL_FIELDS.items() if self.shape in s)
            if name in wanted and value is None:
                raise SpecError(name, "<missing>", f"a {self.shape} needs {', '.join(wanted)}")
            if name not in takes and value is not None:
                raise SpecError(
                    name, value, f"is not a field of a {self.shape} (it takes {', '.join(takes)})"
                )
            if value is not None:
                fields_[name] = value
        if self.shape == "mesh":
            from multifinger.objects import ConvexMesh

            return ConvexMesh.from_file(
                fields_["file"],
                self.mass,
                scale=fields_.get("scale", 1.0),
                inertia=self.inertia,
                field="file",
            )
        return OBJECT_TYPES[self.shape](mass=self.mass, inertia=self.inertia, **fields_)

    def initial_state(self) -> BodyState:
        """The state at t = 0."""
        return BodyState(self.position, self.quaternion, self.velocity, self.angular_velocity)

    def description(self) -> dict[str, Any]:
        """JSON form for results and views."""
        d: dict[str, Any] = {"shape": self.shape, "mass": self.mass}
        for name in ("radius", "size", "length", "file", "scale"):
            if getattr(self, name) is not None:
                value = getattr(self, name)
                d[name] = list(value) if isinstance(value, tuple) else value
        return d


@dataclass(frozen=True)
class GroundSpec:
    """A ground plane the object can rest on.

    Args:
        point: A point of the plane [m].
        normal: Its normal, out of the ground (normalised).
        friction: Coulomb coefficient of object–ground contacts.
        stiffness: Contact stiffness [N/m] per ground point.
        damping: Contact damping [N s/m].
    """

    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    friction: float = 0.5
    stiffness: float = 5000.0
    damping: float = 10.0

    def __post_init__(self) -> None:
        self.ground()

    def ground(self) -> Ground:
        """The plane."""
        return Ground(self.point, self.normal, self.friction, self.stiffness, self.damping)


@dataclass(frozen=True)
class GraspSpec:
    """The object-level controller and its force allocation.

    Args:
        allocation: ``"qp"`` (default) or ``"pinv"``.
        friction: The controller's estimate of μ (may differ from the plant's
            ``contact.friction``).
        facets: Edges of the inscribed friction pyramid, >= 3.
        min_normal_force: Smallest normal force per touching fingertip [N].
        max_normal_force: Largest normal force [N] (``inf`` allowed as a string).
        solver: QP backend (any installed qpsolvers name; default by measurement).
        kp: Object position stiffness [1/s^2].
        kv: Object position damping [1/s].
        kr: Orientation stiffness [1/s^2].
        kw: Orientation damping [1/s].
        min_contacts: Fingertips that must touch before the allocator engages.
        object_mass: The controller's belief of the object's mass [kg]
            (default: the true one).
        object_inertia: Its belief of the inertia (3 x 3, body axes) [kg m^2]
            (default: the true one).
        waypoints: Later target poses of the object (after holding its start): a
            position, and optionally an ``orientation`` (quaternion x, y, z, w)
            or ``rpy`` [rad] (see :class:`~multifinger.control.ObjectWaypoint`).
        on_infeasible: ``"closest"`` (default): when no admissible forces
            produce the wanted wrench, apply the closest feasible ones;
            ``"keep"``: keep the last forces (the behaviour before).
        contact_type: ``"point"`` (default) or ``"soft"``: soft-finger
            contacts, whose patches also carry a moment about the normal (the
            linear soft-finger cone, qp allocation only).
        torsional_friction: The controller's torsional coefficient mu_t [m]
            of soft contacts (largest moment per newton of normal force);
            default: from the plant's patch, ``c * friction * contact.patch_radius``
            (c = 3 pi / 16 for a Hertzian patch, 2 / 3 for a uniform one).
        phases: Contact switching, the ``[[grasp.phases]]`` tables: fingers
            released and joined with a force hand-over
            (:class:`~multifinger.control.contact_phases.ContactPhase`, docs/manipulation.md).
        parked: Fingertip frames of fingers that are not part of the grasp
            and hold their joint reference while the object moves (default:
            none; every fingertip moves with the object, touching or not).
    """

    allocation: Literal["qp", "pinv"] = "qp"
    friction: float = 0.5
    facets: int = 8
    min_normal_force: float = 0.5
    max_normal_force: float | str = math.inf
    solver: str | None = None
    kp: float = 400.0
    kv: float = 40.0
    kr: float = 100.0
    kw: float = 20.0
    min_contacts: int = 2
    object_mass: float | None = None
    object_inertia: tuple[tuple[float, float, float], ...] | None = None
    waypoints: tuple[ObjectWaypoint, ...] = field(default_factory=tuple)
    on_infeasible: Literal["closest", "keep"] = "closest"
    contact_type: Literal["point", "soft"] = "point"
    torsional_friction: float | None = None
    phases: tuple[ContactPhase, ...] = field(default_factory=tuple)
    parked: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        parked = self.parked
        if isinstance(parked, str) or not isinstance(parked, (list, tuple)):
            raise SpecError("parked", parked, "must be a list of fingertip frame names")
        if not all(isinstance(x, str) and x for x in parked) or len(set(parked)) != len(parked):
            raise SpecError("parked", list(parked), "must be distinct fingertip frame names")
        object.__setattr__(self, "parked", tuple(parked))
        if self.on_infeasible not in ("closest", "keep"):
            raise SpecError("on_infeasible", self.on_infeasible, "must be 'closest' or 'keep'")
        if self.contact_type not in ("point", "soft"):
            raise SpecError("contact_type", self.contact_type, "must be 'point' or 'soft'")
        if self.torsional_friction is not None:
            v.non_negative(self.torsional_friction, "torsional_friction", "m")
            if self.contact_type != "soft":
                raise SpecError(
                    "torsional_friction",
                    self.torsional_friction,
                    "needs contact_type = 'soft' (point contacts carry no moment)",
                )
        if self.contact_type == "soft" and self.allocation != "qp":
            raise SpecError(
                "contact_type", "soft", "needs allocation = 'qp' (pinv models point contacts)"
            )
        if self.allocation not in ALLOCATORS:
            raise SpecError(
                "allocation", self.allocation, f"must be one of {', '.join(sorted(ALLOCATORS))}"
            )
        v.non_negative(self.friction, "friction")
        if isinstance(self.facets, bool) or not isinstance(self.facets, int) or self.facets < 3:
            raise SpecError("facets", self.facets, "must be an integer >= 3")
        lo = v.non_negative(self.min_normal_force, "min_normal_force", "N")
        hi = self.max_force
        if not hi >= lo:
            raise SpecError(
                "max_normal_force", self.max_normal_force, f"must be >= min_normal_force = {lo:g} N"
            )
        if self.object_mass is not None:
            v.positive(self.object_mass, "object_mass", "kg")
        if self.object_inertia is not None:
            rows = self.object_inertia
            matrix = (
                np.array(
                    [v.vector(r, f"object_inertia[{i}]", 3, "kg m^2") for i, r in enumerate(rows)]
                )
                if isinstance(rows, (list, tuple)) and len(rows) == 3
                else None
            )
            if (
                matrix is None
                or not np.allclose(matrix, matrix.T)
                or np.linalg.eigvalsh(matrix).min() <= 0
            ):
                raise SpecError(
                    "object_inertia", rows, "must be a symmetric positive definite 3 x 3 [kg m^2]"
                )
            object.__setattr__(self, "object_inertia", tuple(tuple(r) for r in matrix.tolist()))
        if self.solver is not None:
            installed = installed_solvers()
            if self.solver not in installed:
                raise SpecError(
                    "solver",
                    self.solver,
                    f"must be an installed QP backend: {', '.join(installed)} (or leave it out "
                    "for the default)",
                )
        self.object_gains()
        if isinstance(self.min_contacts, bool) or not isinstance(self.min_contacts, int):
            raise SpecError("min_contacts", self.min_contacts, "must be an integer >= 1")
        if self.min_contacts < 1:
            raise SpecError("min_contacts", self.min_contacts, "must be an integer >= 1")

    @property
    def max_force(self) -> float:
        """``max_normal_force`` as a float [N]."""
        value = self.max_normal_force
        if isinstance(value, str):
            if value.strip().lower() in ("inf", "+inf", "infinity"):
                return math.inf
            raise SpecError("max_normal_force", value, 'must be a number [N] or "inf"')
        x = float(value)
        if math.isnan(x) or x < 0:
            raise SpecError("max_normal_force", value, 'must be a number >= 0 [N] or "inf"')
        return x

    def object_gains(self) -> ObjectGains:
        """The object-level PD gains."""
        return ObjectGains(kp=self.kp, kv=self.kv, kr=self.kr, kw=self.kw)

    @staticmethod
    def toml_fields() -> dict[str, Any]:
        """Builders of the nested TOML fields."""
        return {
            "waypoints": array_builder(dataclass_builder(ObjectWaypoint)),
            "phases": array_builder(dataclass_builder(ContactPhase)),
        }

    def allocator_options(self, torsional_friction: float | None = None) -> dict[str, Any]:
        """Keyword arguments of :func:`multifinger.grasp.make_allocator`.

        Args:
            torsional_friction: mu_t [m] for soft contacts when the section
                gives none (the scenario derives it from the plant's patch).
        """
        options: dict[str, Any] = {
            "friction": self.friction,
            "facets": self.facets,
            "min_normal_force": self.min_normal_force,
            "max_normal_force": self.max_force,
        }
        if self.allocation == "qp" and self.solver is not None:
            options["solver"] = self.solver
        if self.contact_type == "soft":
            mu_t = self.torsional_friction
            options["torsional_friction"] = mu_t if mu_t is not None else torsional_friction
        return options


def rotation_of(quaternion: tuple[float, float, float, float]) -> np.ndarray:
    """Rotation matrix of an (x, y, z, w) quaternion."""
    return BodyState(quaternion=quaternion).rotation


__all__ = ["GraspSpec", "GroundSpec", "ObjectSpec", "rotation_of"]
