"""Per-step report of the object-ground contacts."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class GroundContacts(NamedTuple):
    """Object-ground contact points of one step, in world axes (fresh arrays each step).

    One row per ground point of every object (``ObjectScene.ground_owner``
    says which object), touching or not.

    Attributes:
        owner: Object index of each point, (P,).
        depth: Penetration, (P,) [m] (> 0: touching).
        points: The object's points (corners, rim samples, a sphere's lowest
            point), (P, 3) [m].
        normals: The ground normal (from the ground to the object), (P, 3).
        forces: Force of the ground on the object, (P, 3) [N] (zero when open).
        sliding: Whether each touching point slides, (P,) bool.
    """

    owner: np.ndarray
    depth: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    forces: np.ndarray
    sliding: np.ndarray

    @property
    def touching(self) -> np.ndarray:
        """Whether each point penetrates the ground, (P,) bool."""
        return self.depth > 0.0

    def total_force(self, n_objects: int) -> np.ndarray:
        """Resultant ground force on each object, (n_objects, 3) [N]."""
        out = np.zeros((n_objects, 3))
        np.add.at(out, self.owner, self.forces)
        return out


__all__ = ["GroundContacts"]
