"""Free rigid objects (sphere, box, cylinder, capsule, convex mesh), their state and contacts.

Everything is in the hand base frame (the world of the objects), SI units;
quaternions are ``(x, y, z, w)``.
"""

from typing import Any

from multifinger.exceptions import SpecError
from multifinger.objects.body_state import BodyState
from multifinger.objects.box import Box
from multifinger.objects.capsule import Capsule
from multifinger.objects.convex_mesh import ConvexMesh, load_mesh_vertices
from multifinger.objects.cylinder import CYLINDER_RIM_SAMPLES, Cylinder
from multifinger.objects.free_body import FreeBody, integrate_free_bodies
from multifinger.objects.ground import Ground
from multifinger.objects.ground_contacts import GroundContacts
from multifinger.objects.object_scene import ObjectScene
from multifinger.objects.rigid_object import (
    LENGTH_RANGE,
    MASS_RANGE,
    OBJECT_TYPES,
    ObjectKind,
    RigidObject,
)
from multifinger.objects.sphere import Sphere
from multifinger.objects.wrench import point_wrench


def make_object(shape: str, **fields: Any) -> RigidObject:
    """Build an object from its shape name and fields.

    Example: ``make_object("sphere", mass=0.1, radius=0.03)``.

    Raises:
        SpecError: ``shape`` is unknown (the message lists the valid ones), or a field is invalid.
    """
    if shape not in OBJECT_TYPES:
        raise SpecError("shape", shape, f"must be one of {', '.join(sorted(OBJECT_TYPES))}")
    try:
        return OBJECT_TYPES[shape](**fields)
    except TypeError as error:  # missing or unknown field names
        raise SpecError("shape", shape, f"bad fields {sorted(fields)}: {error}") from None


__all__ = [
    "CYLINDER_RIM_SAMPLES",
    "LENGTH_RANGE",
    "MASS_RANGE",
    "OBJECT_TYPES",
    "BodyState",
    "Box",
    "Capsule",
    "ConvexMesh",
    "Cylinder",
    "FreeBody",
    "Ground",
    "GroundContacts",
    "ObjectKind",
    "ObjectScene",
    "RigidObject",
    "Sphere",
    "integrate_free_bodies",
    "load_mesh_vertices",
    "make_object",
    "point_wrench",
]
