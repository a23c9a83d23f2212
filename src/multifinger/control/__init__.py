"""Controllers: computed torque (eq. 34), impedance (eqs 54-56), their composition."""

from multifinger.control.computed_torque import ComputedTorque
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
    "ComputedTorque",
    "HandController",
    "Impedance",
    "ImpedanceGains",
    "JointPDGains",
    "check_impedance_gains",
    "check_joint_gains",
]
