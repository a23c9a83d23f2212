"""One-shot contact-force allocation (builds a :class:`QPAllocator` per call)."""

from __future__ import annotations

import math

from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError
from multifinger.grasp import _validation as check
from multifinger.grasp.qp_allocator import QPAllocator


def allocate_forces(
    points: ArrayLike,
    normals: ArrayLike,
    wrench: ArrayLike,
    *,
    friction: ArrayLike,
    facets: int = 8,
    min_normal_force: float = 0.0,
    max_normal_force: float = math.inf,
    center: ArrayLike | None = None,
    solver: str | None = None,
    allow_outward_normals: bool = False,
) -> NDArray:
    """Minimum-norm contact forces inside inscribed friction pyramids, in one call.

    For a control loop build a :class:`QPAllocator` once instead: this
    function sets up a new solver every call.

    Args:
        points: (N, 3) contact points in the hand base frame [m].
        normals: (N, 3) contact normals pointing into the object (checked:
            see ``allow_outward_normals``).
        wrench: (6,) wrench the forces must exert on the object: force [N],
            torque about ``center`` [N m].
        friction: Coefficient of friction, scalar or (N,).
        facets: Facets of the inscribed friction pyramid (≥ 3).
        min_normal_force: Smallest normal force [N].
        max_normal_force: Largest normal force [N].
        center: Torque reference point [m]; None is the origin.
        solver: qpsolvers backend name; None is the default.
        allow_outward_normals: Skip the check that every normal points into
            a convex object: ``n_i . (center - p_i) > 0`` (with ``center``)
            and ``n_i . (centroid of the points - p_i) >= 0``. A normal
            pointing out of the object turns every "push" of the pyramid
            into a pull the fingertip cannot exert; set it only for a
            non-convex object or a ``center`` outside the object.

    Returns:
        (N, 3) forces the fingertips exert on the object [N].

    Raises:
        ArgumentError: Invalid arguments, or a normal pointing out of the
            object (naming ``normals[i]``).
        InfeasibleGraspError: No admissible forces; ``.constraint`` says why.
    """
    p = check.vectors(points, "points", unit=" [m]")
    n = p.shape[0]
    if not isinstance(allow_outward_normals, bool):
        raise ArgumentError("allow_outward_normals", allow_outward_normals, "True or False")
    if not allow_outward_normals:
        unit = check.unit_normals(normals, n)
        c = None if center is None else check.point(center)
        check.inward_normals(p, unit, c)
    allocator = QPAllocator(
        n,
        friction=friction,
        facets=facets,
        min_normal_force=min_normal_force,
        max_normal_force=max_normal_force,
        solver=solver,
    )
    return allocator.solve(points, normals, wrench, center=center)


__all__ = ["allocate_forces"]
