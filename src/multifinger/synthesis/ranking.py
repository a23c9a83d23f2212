r"""How good a grasp is: the quality figures and the ranking key.

Every figure comes from :mod:`multifinger.grasp` (nothing re-derived here),
taken about the object's centre of mass with the torque scaling of
:mod:`multifinger.grasp.quality` (``L`` = the largest contact distance):

* :math:`\sigma_{\min}(G)`: :func:`~multifinger.grasp.min_singular_value`;
* the Ferrari–Canny :math:`\varepsilon` (L1, inscribed pyramids of
  ``facets`` edges): :func:`~multifinger.grasp.ferrari_canny`;
* the **friction margin**: the contact forces that resist each load case
  (the object's weight, and the weight plus each wrench of the wrench set)
  are allocated by :class:`~multifinger.grasp.QPAllocator` (minimum norm,
  inside the pyramids, normal forces within the bounds, exactly what the
  grasp controller will ask for), and the margin is the smallest
  normalised :func:`~multifinger.grasp.friction_margin`,
  :math:`\sin(\arctan\mu - \theta)`, over the contacts and the cases
  (0: a force on the cone, 1: along the normal with ``μ`` huge);
* the **torque ratio**: the joint torques that hold those forces at rest,
  :math:`\tau = g(q) + J^T f` (Pinocchio's generalized gravity and fingertip
  Jacobians), divided by the effort limits; the largest ratio over the
  joints and the cases (> 1: beyond a motor's limit).

The ranking key (:meth:`GraspQuality.key`, larger is better) is
lexicographic: **ε first**, then the friction margin, then σmin. ε is the
GraspIt! ranking; the margin decides between grasps without force closure
(two fingers: ε = σmin = 0), σmin between the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multifinger.grasp import QPAllocator, ferrari_canny, friction_margin, min_singular_value
from multifinger.model.hand_model import HandModel

#: What :meth:`GraspQuality.key` sorts by, for reports.
RANK_KEY = "Ferrari-Canny epsilon, then friction margin, then sigma_min (larger is better)"
_KEY_NAMES = ("epsilon", "friction margin", "sigma_min")


@dataclass(frozen=True, eq=False)
class GraspQuality:
    """The quality figures of one grasp (see the module docstring).

    Attributes:
        sigma_min: Smallest singular value of the torque-scaled grasp matrix.
        epsilon: Ferrari–Canny ε (L1); NaN until computed (the shortlist only).
        friction_margin: Smallest normalised friction margin over contacts
            and load cases, in [-1, 1] (>= 0 here: the forces are in the pyramids).
        torque_ratio: Largest ``|τ_i| / effort_i`` over joints and load cases.
        forces: (N, 3) forces the fingertips exert on the object to hold its
            weight [N] (the first load case).
        torques: (nq,) joint torques holding them at rest [N m].
        load_cases: Number of load cases checked (1 + the wrench set).
    """

    sigma_min: float
    epsilon: float
    friction_margin: float
    torque_ratio: float
    forces: NDArray = field(repr=False)
    torques: NDArray = field(repr=False)
    load_cases: int = 1

    def key(self) -> tuple[float, float, float]:
        """The ranking key, larger is better: (ε, friction margin, σmin)."""
        eps = -math.inf if math.isnan(self.epsilon) else self.epsilon
        return (eps, self.friction_margin, self.sigma_min)


def why_lost(best: GraspQuality, other: GraspQuality) -> str:
    """Which entry of the key decided between two grasps, with both values."""
    a, b = best.key(), other.key()
    for name, x, y in zip(_KEY_NAMES, a, b):
        if x != y:
            return f"lower {name}: {y:.4g} < {x:.4g}"
    return "equal key (kept in candidate order)"


class LoadCheck:
    r"""Contact forces and joint torques for the load cases of one object.

    Args:
        hand: The hand.
        mass: Object mass [kg].
        center: Object centre of mass (the torque reference) [m].
        wrenches: (K, 6) external wrenches on the object besides gravity
            (force [N], torque about the centre of mass [N m]).
        friction: μ the forces may use.
        facets: Pyramid facets.
        min_normal_force: [N].
        max_normal_force: [N].
        load_margin: Fraction in [0, 1) of the friction and force budget held
            back: the load cases must be carried with
            :math:`\mu (1 - m)` and normal forces in
            :math:`[f_{min}, \max(f_{min}, f_{max} (1 - m))]`, so that the
            controller (which allocates with :math:`\mu` and
            :math:`f_{max}`) keeps slack when the contacts move; ε and the
            friction margin are still those of :math:`\mu`.
    """

    def __init__(
        self,
        hand: HandModel,
        *,
        mass: float,
        center: NDArray,
        wrenches: NDArray,
        friction: float,
        facets: int,
        min_normal_force: float,
        max_normal_force: float,
        load_margin: float = 0.0,
    ) -> None:
        self.hand = hand
        self.center = np.asarray(center, dtype=float)
        weight = np.zeros(6)
        weight[:3] = mass * hand.gravity_vector
        # the wrench the contacts must exert: minus every external one
        self.cases = np.vstack([-weight, -(weight + np.asarray(wrenches, dtype=float))])
        self.friction = float(friction)
        self.facets = int(facets)
        self.min_normal_force = float(min_normal_force)
        self.max_normal_force = float(max_normal_force)
        self.load_margin = float(load_margin)
        self._allocators: dict[int, QPAllocator] = {}
        self._data = hand.model.createData()
        self.effort = np.asarray(hand.model.effortLimit, dtype=float)

    def _allocator(self, n: int) -> QPAllocator:
        allocator = self._allocators.get(n)
        if allocator is None:
            keep = 1.0 - self.load_margin
            allocator = QPAllocator(
                n,
                friction=self.friction * keep,
                facets=self.facets,
                min_normal_force=self.min_normal_force,
                max_normal_force=max(self.min_normal_force, self.max_normal_force * keep),
            )
            self._allocators[n] = allocator
        return allocator

    def forces(self, points: NDArray, normals: NDArray) -> list[NDArray]:
        """The allocated forces of each load case.

        Raises:
            InfeasibleGraspError: If a case has no admissible forces (undiagnosed).
        """
        allocator = self._allocator(points.shape[0])
        # warm-started from the previous call: the QP is strictly convex, so its answer is
        # the same from any start (within the allocator's checked tolerance)
        return [
            allocator.solve(points, normals, w, center=self.center, diagnose=False)
            for w in self.cases
        ]

    def torques(self, q: NDArray, fingers: tuple[int, ...], forces: NDArray) -> NDArray:
        """Joint torques holding ``forces`` (on the object) at rest: g(q) + Jᵀ f [N m]."""
        model, data = self.hand.model, self._data
        tau = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for k, f in zip(fingers, forces):
            jac = pin.getFrameJacobian(
                model, data, self.hand.tip_frame_ids[k], pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )[:3]
            tau += jac.T @ f
        return tau

    def evaluate(
        self, q: NDArray, fingers: tuple[int, ...], points: NDArray, normals: NDArray
    ) -> GraspQuality:
        """Every figure but ε (left NaN: it is the expensive one).

        Raises:
            InfeasibleGraspError: If a load case has no admissible forces.
        """
        cases = self.forces(points, normals)
        margin = min(
            float(friction_margin(normals, f, self.friction, normalized=True).min()) for f in cases
        )
        torques = [self.torques(q, fingers, f) for f in cases]
        effort = np.where(self.effort > 0.0, self.effort, np.inf)
        ratio = max(float(np.max(np.abs(t) / effort)) for t in torques)
        return GraspQuality(
            sigma_min=min_singular_value(points, self.center),
            epsilon=math.nan,
            friction_margin=margin,
            torque_ratio=ratio,
            forces=cases[0],
            torques=torques[0],
            load_cases=len(cases),
        )

    def with_epsilon(
        self, quality: GraspQuality, points: NDArray, normals: NDArray
    ) -> GraspQuality:
        """``quality`` with its Ferrari–Canny ε filled in."""
        eps = ferrari_canny(points, normals, self.friction, facets=self.facets, center=self.center)
        return GraspQuality(
            sigma_min=quality.sigma_min,
            epsilon=eps,
            friction_margin=quality.friction_margin,
            torque_ratio=quality.torque_ratio,
            forces=quality.forces,
            torques=quality.torques,
            load_cases=quality.load_cases,
        )


__all__ = ["RANK_KEY", "GraspQuality", "LoadCheck", "why_lost"]
