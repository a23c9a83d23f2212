"""The result of grasp synthesis: one grasp, ready to be approached and held."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multifinger.synthesis.ranking import GraspQuality


@dataclass(frozen=True, eq=False)
class Grasp:
    """A synthesized fingertip grasp (hand base frame, SI units).

    Attributes:
        fingers: Indices of the fingers used (0-based, the hand's finger order).
        tip_frames: Their fingertip frames.
        points: (N, 3) contact points on the object's surface [m].
        normals: (N, 3) unit contact normals pointing **into** the object
            (the convention of :mod:`multifinger.grasp`): minus the surface's
            outward normal at each point.
        q: Grasp configuration (nq,) [rad], inside the joint limits: each used
            fingertip sphere ``depth`` into the object; each unused finger
            parked off it (at a contact pose lifted to the stand-off
            ``clearance``, or at the start configuration if it reached none).
        q_pregrasp: Pre-grasp configuration (nq,) [rad]: the used fingertips
            backed off along the normals by :attr:`clearance`.
        clearance: How far the pre-grasp tips stand off the surface [m].
        quality: The quality figures (:class:`GraspQuality`).
        rank: 0 for the best grasp, 1 for the runner-up, ...
        runner_up: Why the next grasp in the ranking lost to this one ("" if none).
        rejected: Candidates rejected per requirement (``reach``,
            ``collision``, ``torque``, ``quality``), over the whole search.
        tip_radii: (N,) fingertip sphere radii of the used fingers [m].
        depth: How far each tip sphere presses into the object at ``q`` [m].
        friction: μ the forces were allocated with.
        object_position: The object's centre of mass [m].
        elapsed_s: Wall time of the search [s].
        parked: Fingertip frames of the open fingers that hold still while
            the object moves instead of following it
            (``synthesize(hold_open=True)``): the scenario's ``[grasp] parked``.
    """

    fingers: tuple[int, ...]
    tip_frames: tuple[str, ...]
    points: NDArray = field(repr=False)
    normals: NDArray = field(repr=False)
    q: NDArray = field(repr=False)
    q_pregrasp: NDArray = field(repr=False)
    clearance: float
    quality: GraspQuality
    rank: int = 0
    runner_up: str = ""
    rejected: dict[str, int] = field(default_factory=dict)
    tip_radii: NDArray = field(default_factory=lambda: np.zeros(0), repr=False)
    depth: float = 0.0
    friction: float = 0.0
    object_position: NDArray = field(default_factory=lambda: np.zeros(3), repr=False)
    elapsed_s: float = 0.0
    parked: tuple[str, ...] = ()

    @property
    def n_contacts(self) -> int:
        """Number of fingertip contacts."""
        return len(self.fingers)

    def summary(self) -> str:
        """One line: fingers, ε, σmin, friction margin, torque ratio."""
        qual = self.quality
        return (
            f"#{self.rank + 1}: fingers {', '.join(self.tip_frames)}  eps {qual.epsilon:.4f}  "
            f"sigma_min {qual.sigma_min:.4f}  friction margin {qual.friction_margin:.3f}  "
            f"torque {100 * qual.torque_ratio:.0f}% of limit"
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON form (lists of floats)."""
        qual = self.quality
        return {
            "rank": self.rank,
            "fingers": list(self.fingers),
            "tip_frames": list(self.tip_frames),
            "points": self.points.tolist(),
            "normals": self.normals.tolist(),
            "q": self.q.tolist(),
            "q_pregrasp": self.q_pregrasp.tolist(),
            "clearance_m": self.clearance,
            "epsilon": qual.epsilon,
            "sigma_min": qual.sigma_min,
            "friction_margin": qual.friction_margin,
            "torque_ratio": qual.torque_ratio,
            "forces_N": qual.forces.tolist(),
            "runner_up": self.runner_up,
            "rejected": dict(self.rejected),
            "elapsed_s": self.elapsed_s,
            "parked": list(self.parked),
        }


__all__ = ["Grasp"]
