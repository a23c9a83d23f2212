"""Hand specifications: typed, validated descriptions of N-finger hands."""

from multifinger.spec.finger import FingerSpec, rpy_to_matrix
from multifinger.spec.hand import HandSpec
from multifinger.spec.palm import PalmSpec
from multifinger.spec.phalanx import Inertia, JointLimits, Phalanx
from multifinger.spec.presets import (
    PRESETS,
    as_spec,
    five_finger_hand,
    paper_hand,
    preset,
    three_finger_hand,
)
from multifinger.spec.toml_io import dumps_spec, load_spec, loads_spec, save_spec

__all__ = [
    "PRESETS",
    "FingerSpec",
    "HandSpec",
    "Inertia",
    "JointLimits",
    "PalmSpec",
    "Phalanx",
    "as_spec",
    "dumps_spec",
    "five_finger_hand",
    "load_spec",
    "loads_spec",
    "paper_hand",
    "preset",
    "rpy_to_matrix",
    "save_spec",
    "three_finger_hand",
]
