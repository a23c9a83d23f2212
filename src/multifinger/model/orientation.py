"""The hand's orientation with respect to the earth, and the gravity it implies."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.spec.finger import rpy_to_matrix

#: Standard gravity [m/s^2].
STANDARD_GRAVITY = 9.81
#: Direction of gravity in the earth frame: the paper's y_e axis points up.
EARTH_DOWN = np.array([0.0, -1.0, 0.0])


@dataclass(frozen=True)
class Orientation:
    r"""Roll, pitch and yaw of the hand base frame with respect to the earth.

    The paper's eq. (1): :math:`R^{hb}_e = R_z(\varphi) R_y(\gamma) R_x(\alpha)`,
    rotations about the fixed earth axes. Gravity points along :math:`-y_e`, so
    at zero angles it is along -y of the hand base frame (the paper's fingers
    then lift against gravity when they flex).

    Args:
        roll: :math:`\alpha`, about x [rad].
        pitch: :math:`\gamma`, about y [rad].
        yaw: :math:`\varphi`, about z [rad].
    """

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("roll", "pitch", "yaw"):
            object.__setattr__(self, name, v.number(getattr(self, name), name, "rad"))

    def rotation(self) -> np.ndarray:
        """:math:`R^{hb}_e`: maps hand-base coordinates to earth coordinates."""
        return rpy_to_matrix(self.roll, self.pitch, self.yaw)

    def gravity_in_hand(self, gravity: float = STANDARD_GRAVITY) -> np.ndarray:
        """Gravity acceleration expressed in the hand base frame [m/s^2].

        Args:
            gravity: Magnitude [m/s^2]; 0 switches gravity off.
        """
        g = v.non_negative(gravity, "gravity", "m/s^2")
        return self.rotation().T @ (g * EARTH_DOWN)
