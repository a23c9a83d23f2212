"""The palm: the hand's fixed base link."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multifinger import validation as v


@dataclass(frozen=True)
class PalmSpec:
    """A box palm, the root link of the hand.

    The box spans x in [-L0/2, L0/2], y in [0, h] and z in [-b, 0] of the hand
    base frame, as in the paper's Figure 1 (the fingers' MCP joints of the paper
    hand sit at (±L0/2, h, -b/2)).

    Args:
        length: L0, extent along x [m].
        height: h, extent along y [m].
        width: b, extent along z [m]. Each extent is in [1 mm, 2 m].
        mass: Palm mass [kg], in [1 mg, 100 kg]; the palm is fixed, so it only matters to engines
            that need every link to have an inertia.
    """

    length: float
    height: float
    width: float
    mass: float = 0.1

    def __post_init__(self) -> None:
        object.__setattr__(self, "length", v.physical_length(self.length, "length"))
        object.__setattr__(self, "height", v.physical_length(self.height, "height"))
        object.__setattr__(self, "width", v.physical_length(self.width, "width"))
        object.__setattr__(self, "mass", v.physical_mass(self.mass, "mass"))

    @property
    def size(self) -> np.ndarray:
        """Box extents (x, y, z) [m]."""
        return np.array([self.length, self.height, self.width])

    @property
    def center(self) -> np.ndarray:
        """Box centre in the hand base frame [m]."""
        return np.array([0.0, self.height / 2, -self.width / 2])

    def inertia_diagonal(self) -> np.ndarray:
        """Principal moments of the solid box about its centre [kg m^2]."""
        x, y, z = self.size
        return self.mass / 12.0 * np.array([y**2 + z**2, x**2 + z**2, x**2 + y**2])
