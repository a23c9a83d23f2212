"""A three-phalanx finger and where it sits on the palm."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.spec.phalanx import Phalanx

#: Names of the three joints of a finger, proximal first (URDF suffixes).
JOINT_SUFFIXES = ("mcp", "pip", "dip")
#: Names of the three phalanges of a finger, proximal first (URDF link suffixes).
PHALANX_SUFFIXES = ("proximal", "intermediate", "distal")


@dataclass(frozen=True)
class FingerSpec:
    """A planar three-phalanx finger (MCP, PIP, DIP joints, all parallel).

    The finger's base frame sits at its MCP joint. In that frame the joint axes
    are z, the stretched finger (all angles 0) points along +x and positive
    angles flex it towards +y. The base frame is placed on the palm by
    ``base_position`` and ``base_rpy`` (fixed-axis roll, pitch, yaw, as in URDF).

    Args:
        base_position: MCP joint position in the hand base frame [m].
        base_rpy: Orientation of the finger base frame in the hand base frame,
            URDF roll-pitch-yaw [rad].
        phalanges: Proximal, intermediate and distal phalanx.
        tip_radius: Radius of the fingertip sphere, centred on the contact
            point at the distal end [m], in [0.1 mm, 10 cm]
            (:data:`~multifinger.validation.RADIUS_RANGE`).
    """

    base_position: tuple[float, float, float]
    base_rpy: tuple[float, float, float]
    phalanges: tuple[Phalanx, Phalanx, Phalanx]
    tip_radius: float = 0.005

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "base_position", v.vector(self.base_position, "base_position", 3, "m")
        )
        object.__setattr__(self, "base_rpy", v.vector(self.base_rpy, "base_rpy", 3, "rad"))
        phalanges = self.phalanges
        if isinstance(phalanges, (str, bytes)) or not hasattr(phalanges, "__len__"):
            raise SpecError("phalanges", phalanges, "must be a list of 3 phalanges")
        if len(phalanges) != 3:
            raise SpecError(
                "phalanges", f"<{len(phalanges)} phalanges>", "a finger has exactly 3 phalanges"
            )
        for i, p in enumerate(phalanges):
            if not isinstance(p, Phalanx):
                raise SpecError(f"phalanges[{i}]", p, "must be a Phalanx")
        object.__setattr__(self, "phalanges", tuple(phalanges))
        object.__setattr__(self, "tip_radius", v.physical_radius(self.tip_radius, "tip_radius"))

    @property
    def lengths(self) -> np.ndarray:
        """Phalanx lengths L1, L2, L3 [m]."""
        return np.array([p.length for p in self.phalanges])

    def base_rotation(self) -> np.ndarray:
        """Rotation matrix of the finger base frame in the hand base frame."""
        return rpy_to_matrix(*self.base_rpy)


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    r"""Rotation matrix of fixed-axis roll, pitch, yaw.

    :math:`R = R_z(\text{yaw})\,R_y(\text{pitch})\,R_x(\text{roll})`, the URDF
    convention and the paper's eq. (1).

    Args:
        roll: Rotation about x [rad].
        pitch: Rotation about y [rad].
        yaw: Rotation about z [rad].
    """
    ca, sa = np.cos(roll), np.sin(roll)
    cb, sb = np.cos(pitch), np.sin(pitch)
    cc, sc = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa],
            [sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa],
            [-sb, cb * sa, cb * ca],
        ]
    )
