"""Controllers: the interface, computed torque (eq. 34), impedance (eqs 54-56), composed."""

from multifinger.control.computed_torque import ComputedTorque
from multifinger.control.controller import (
    BatchControlIO,
    ControlIO,
    Controller,
    ControlPlan,
)
from multifinger.control.gains import (
    IMPEDANCE_GAIN_NAMES,
    NO_IMPEDANCE,
    PAPER_IMPEDANCE_GAINS,
    PAPER_JOINT_GAINS,
    ImpedanceGains,
    JointPDGains,
)
from multifinger.control.hand_controller import HandController
from multifinger.control.impedance import Impedance
from multifinger.control.stability import check_impedance_gains, check_joint_gains

__all__ = [
    "IMPEDANCE_GAIN_NAMES",
    "NO_IMPEDANCE",
    "PAPER_IMPEDANCE_GAINS",
    "PAPER_JOINT_GAINS",
    "BatchControlIO",
    "ComputedTorque",
    "ControlIO",
    "ControlPlan",
    "Controller",
    "HandController",
    "Impedance",
    "ImpedanceGains",
    "JointPDGains",
    "check_impedance_gains",
    "check_joint_gains",
]
