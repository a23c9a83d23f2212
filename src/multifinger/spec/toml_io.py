"""Load and save hand specifications as TOML, with an exact round trip.

The file layout mirrors the dataclasses (SI units throughout)::

    name = "my_hand"

    [palm]
    length = 0.07   # L0 [m]
    height = 0.1    # h [m]
    width = 0.05    # b [m]

    [[fingers]]
    base_position = [0.035, 0.1, -0.025]   # MCP joint [m]
    base_rpy = [0.0, 0.0, 0.0]             # [rad]

    [[fingers.phalanges]]                  # proximal, then intermediate, distal
    length = 0.05
    mass = 0.034
    com = 0.025
    inertia = { ixx = 4.25e-07, iyy = 7.083e-06, izz = 7.083e-06 }

Errors name the field path (``fingers[1].phalanges[0].length``, 0-based
indices as in the file), the value, the valid range and the line.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import tomli_w

from multifinger.spec.finger import FingerSpec
from multifinger.spec.hand import HandSpec
from multifinger.spec.palm import PalmSpec
from multifinger.spec.phalanx import Inertia, JointLimits, Phalanx
from multifinger.tomlio import (
    array_builder,
    dataclass_builder,
    loads_document,
    locate_field,
    read_document,
)

HEADER = (
    "# multifinger hand specification (SI units: m, kg, kg m^2, rad).\n"
    "# Generate its URDF with: multifinger urdf THIS_FILE -o HAND.urdf\n\n"
)


# --------------------------------------------------------------------------- dict -> spec
_inertia = dataclass_builder(Inertia)
_joint = dataclass_builder(JointLimits)
_phalanx = dataclass_builder(Phalanx, {"inertia": _inertia, "joint": _joint})
_finger = dataclass_builder(FingerSpec, {"phalanges": array_builder(_phalanx)})
_palm = dataclass_builder(PalmSpec)
_hand = dataclass_builder(HandSpec, {"palm": _palm, "fingers": array_builder(_finger)})


def spec_from_dict(data: dict[str, Any]) -> HandSpec:
    """Build a :class:`HandSpec` from the nested dict of a parsed TOML file.

    Raises:
        SpecError: Naming the first invalid, unknown or missing field.
    """
    return _hand(data, "")


# --------------------------------------------------------------------------- spec -> dict
def spec_to_dict(spec: HandSpec | str) -> dict[str, Any]:
    """Return the nested dict that :func:`spec_from_dict` turns back into ``spec``.

    ``spec`` may be a preset name (``paper``, ``three``, ``five``).
    """
    from multifinger.spec.presets import as_spec

    def convert(obj: Any) -> Any:
        if dataclasses.is_dataclass(obj):
            return {f.name: convert(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        if isinstance(obj, tuple):
            return [convert(x) for x in obj]
        return obj

    return convert(as_spec(spec))


def dumps_spec(spec: HandSpec | str) -> str:
    """Serialise a hand specification (or preset) to TOML text (floats in shortest exact form)."""
    return HEADER + tomli_w.dumps(spec_to_dict(spec))


def save_spec(spec: HandSpec | str, path: str | Path) -> None:
    """Write a hand specification (or the preset of that name) to a TOML file."""
    from multifinger.io_utils import atomic_write_text

    atomic_write_text(path, dumps_spec(spec), "path")


# --------------------------------------------------------------------------- text -> spec
_WHAT = "a TOML hand specification"


def loads_spec(text: str, source: str = "<string>") -> HandSpec:
    """Parse TOML text into a :class:`HandSpec`.

    Args:
        text: TOML document.
        source: Name used in error messages (usually the file path).

    Raises:
        SpecFileError: Empty text or a TOML syntax error (with its line).
        SpecError: An invalid field, located to its line where possible.
    """
    return loads_document(text, source, _WHAT, spec_from_dict)


def load_spec(path: str | Path) -> HandSpec:
    """Read a hand specification from a TOML file.

    Raises:
        SpecFileError: The file is missing, unreadable, empty or not TOML.
        SpecError: An invalid field, with its line.
    """
    return loads_spec(read_document(path), str(path))


__all__ = [
    "dumps_spec",
    "load_spec",
    "loads_spec",
    "locate_field",
    "save_spec",
    "spec_from_dict",
    "spec_to_dict",
]
