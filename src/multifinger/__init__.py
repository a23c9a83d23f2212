"""multifinger: model, control, tune and view multi-finger robot hands.

The top level re-exports the names most users need; the subpackages hold the
rest: :mod:`multifinger.spec` (hand specifications and presets),
:mod:`multifinger.urdf` (URDF generation), :mod:`multifinger.model`
(Pinocchio hand models), :mod:`multifinger.reference` (the paper's closed-form
model, for tests and docs).

The names that need Pinocchio are imported on first use (PEP 562), so that
``import multifinger.cli`` is fast and the command line can take Ctrl-C
before the heavy imports start.
"""

from __future__ import annotations

import importlib
import itertools
import os
import sys
from typing import TYPE_CHECKING, Any


def _started_as_the_command_line() -> bool:
    """Whether this process is ``multifinger ...`` or ``python -m multifinger ...``.

    Not a worker it started: a spawned child has its parent's ``sys.argv``.
    """
    import multiprocessing

    if multiprocessing.parent_process() is not None:
        return False
    if sys.argv and os.path.basename(sys.argv[0]) in ("multifinger", "multifinger.exe"):
        return True
    orig = getattr(sys, "orig_argv", [])
    return any(a == "-m" and b == "multifinger" for a, b in itertools.pairwise(orig))


if _started_as_the_command_line():  # Ctrl-C from the first import on: one line, exit 130
    from multifinger.lifecycle import exit_at_once

    _command = next((a for a in sys.argv[1:] if not a.startswith("-")), "")
    exit_at_once(f"multifinger {_command}".strip() + ": interrupted", install=True)

from multifinger.exceptions import (  # noqa: E402
    FrameNotFoundError,
    ModelError,
    MultifingerError,
    SpecError,
    SpecFileError,
    UnreachableTargetError,
)

if TYPE_CHECKING:
    from multifinger.model import HandModel, Orientation
    from multifinger.spec import HandSpec, load_spec, preset, save_spec
    from multifinger.urdf import urdf_string, write_urdf

__version__ = "0.1.0"

#: Re-exported name -> the module it comes from (imported on first access).
_LAZY = {
    "HandModel": "multifinger.model",
    "Orientation": "multifinger.model",
    "HandSpec": "multifinger.spec",
    "load_spec": "multifinger.spec",
    "preset": "multifinger.spec",
    "save_spec": "multifinger.spec",
    "urdf_string": "multifinger.urdf",
    "write_urdf": "multifinger.urdf",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if not name.startswith("__"):  # a subpackage not imported yet: multifinger.model
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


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
