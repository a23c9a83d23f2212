"""multifinger: model, control, tune and view multi-finger robot hands.

The top level re-exports the names most users need; the subpackages hold the
rest: :mod:`multifinger.spec` (hand specifications and presets),
:mod:`multifinger.urdf` (URDF generation), :mod:`multifinger.model`
(Pinocchio hand models), :mod:`multifinger.reference` (the paper's closed-form
model, for tests and docs).
"""

from multifinger.exceptions import (
    FrameNotFoundError,
    ModelError,
    MultifingerError,
    SpecError,
    SpecFileError,
    UnreachableTargetError,
)
from multifinger.model import HandModel, Orientation
from multifinger.spec import HandSpec, load_spec, preset, save_spec
from multifinger.urdf import urdf_string, write_urdf

__version__ = "0.1.0"

__all__ = [
    "FrameNotFoundError",
    "HandModel",
    "HandSpec",
    "ModelError",
    "MultifingerError",
    "Orientation",
    "SpecError",
    "SpecFileError",
    "UnreachableTargetError",
    "__version__",
    "load_spec",
    "preset",
    "save_spec",
    "urdf_string",
    "write_urdf",
]
