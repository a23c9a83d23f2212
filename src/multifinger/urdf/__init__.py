"""URDF generation and validation for hand specifications."""

from multifinger.urdf.canonical import canonical_text, urdf_differences
from multifinger.urdf.generator import (
    ROOT_LINK,
    hand_to_urdf,
    urdf_string,
    validate_urdf,
    write_urdf,
)

__all__ = [
    "ROOT_LINK",
    "canonical_text",
    "hand_to_urdf",
    "urdf_differences",
    "urdf_string",
    "validate_urdf",
    "write_urdf",
]
