"""Contact-force allocation: the base class of every allocator and their registry.

An allocator is built once per grasp (number of contacts, friction, bounds)
and then called every control step with the current contact geometry and the
wrench the object needs. It returns the forces the fingertips must exert on
the object, or raises :class:`~multifinger.exceptions.InfeasibleGraspError`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError
from multifinger.grasp import _validation as check
from multifinger.grasp.force_check import DEFAULT_TOLERANCE, ForceCheck, check_forces
from multifinger.grasp.grasp_matrix import grasp_matrix_in_frames
from multifinger.registry import Registry

#: Allocator classes by name (filled as the subclasses are defined).
ALLOCATORS: Registry[type[ForceAllocator]] = Registry("force allocator", key="allocation")


class ForceAllocator(ABC):
    """Base class: distributes a wrench over N contact forces.

    Args:
        n_contacts: Number of contacts N (≥ 1).
        friction: Coefficient of friction mu, a scalar or one per contact (≥ 0).
        facets: Facets of the inscribed friction pyramid (≥ 3).
        min_normal_force: Smallest normal force of an active contact [N] (≥ 0).
        max_normal_force: Largest normal force [N] (≥ min_normal_force; inf
            for no limit).
        tolerance: Slack of the checks of every answer [N]; the wrench
            residual may be ``tolerance * (1 + max|wrench|)``.

    Raises:
        ArgumentError: An argument is outside its valid range.
    """

    #: Registry name of the allocator (a key of :data:`ALLOCATORS`).
    name: ClassVar[str] = ""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("name"):
            ALLOCATORS.register(cls.name)(cls)

    def __init__(
        self,
        n_contacts: int,
        *,
        friction: ArrayLike,
        facets: int = 8,
        min_normal_force: float = 0.0,
        max_normal_force: float = math.inf,
        tolerance: float = DEFAULT_TOLERANCE,
    ) -> None:
        self._n = check.count(n_contacts, "n_contacts")
        self._friction = check.friction(friction, self._n)
        self._friction.setflags(write=False)
        self._facets = check.facets(facets)
        self._min, self._max = check.normal_bounds(min_normal_force, max_normal_force)
        self._tolerance = check.positive(tolerance, "tolerance", "[N]")

    @property
    def n_contacts(self) -> int:
        """Number of contacts N."""
        return self._n

    @property
    def friction(self) -> NDArray:
        """(N,) friction coefficients (read-only)."""
        return self._friction

    @property
    def facets(self) -> int:
        """Facets of the inscribed friction pyramid."""
        return self._facets

    @property
    def min_normal_force(self) -> float:
        """Smallest normal force of an active contact [N]."""
        return self._min

    @property
    def max_normal_force(self) -> float:
        """Largest normal force [N]."""
        return self._max

    @property
    def tolerance(self) -> float:
        """Slack of the answer checks [N]."""
        return self._tolerance

    def reset(self) -> None:
        """Forget what earlier solves left (a warm start); the default keeps nothing."""
        return

    def state(self) -> dict[str, object]:
        """What the next solve starts from (a warm start), as data; the default has none."""
        return {}

    def restore(self, state: dict[str, object]) -> None:
        """Start the next solve from a :meth:`state` (the default has nothing to restore)."""
        return

    @property
    @abstractmethod
    def solver(self) -> str:
        """Name of the numerical backend."""

    @abstractmethod
    def solve(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        wrench: ArrayLike,
        *,
        center: ArrayLike | None = None,
        active: ArrayLike | None = None,
        diagnose: bool = True,
    ) -> NDArray:
        """Contact forces that produce ``wrench`` on the object.

        Args:
            points: (N, 3) contact points in the hand base frame [m].
            normals: (N, 3) contact normals pointing into the object (any
                nonzero length).
            wrench: (6,) wrench the contact forces must exert on the object:
                force [N] and torque about ``center`` [N m].
            center: Torque reference point [m]; None is the origin.
            active: (N,) bool, the contacts allowed to carry force; inactive
                contacts get exactly zero. None is all.
            diagnose: On failure, find which constraint binds (linear programs,
                tens of milliseconds). False raises at once with
                ``constraint = "undiagnosed"`` and the backend's status: for a
                control loop that has already reported the first failure.

        Returns:
            (N, 3) forces the fingertips exert on the object [N], hand frame.

        Raises:
            ArgumentError: Invalid shapes or values.
            InfeasibleGraspError: No admissible forces (or the backend failed);
                ``.constraint`` says which constraint binds.
        """

    def check(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        forces: ArrayLike,
        wrench: ArrayLike,
        *,
        center: ArrayLike | None = None,
        active: ArrayLike | None = None,
    ) -> ForceCheck:
        """Check forces against the wrench, the true cone and this allocator's bounds."""
        return check_forces(
            points,
            normals,
            forces,
            wrench,
            friction=self._friction,
            min_normal_force=self._min,
            max_normal_force=self._max,
            center=center,
            active=active,
            tolerance=self._tolerance,
        )

    def _read(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        wrench: ArrayLike,
        center: ArrayLike | None,
        active: ArrayLike | None,
    ) -> tuple[NDArray, NDArray, NDArray, NDArray | None]:
        """Checked inputs: E = G blockdiag(R), wrench, points, active mask.

        Costs a few microseconds: one conversion and shape test per array and
        a single finiteness test on the sum of every input value.
        """
        n = self._n
        p = np.asarray(points, dtype=float)
        if p.shape != (n, 3):
            check.vectors(p, "points", n, " [m]")
        nr = np.asarray(normals, dtype=float)
        if nr.shape != (n, 3):
            check.vectors(nr, "normals", n)
        w = np.asarray(wrench, dtype=float)
        if w.shape != (6,):
            check.wrench(w)
        c = (0.0, 0.0, 0.0) if center is None else tuple(check.point(center).tolist())
        mask = None if active is None else check.active_mask(active, n)
        e, total = grasp_matrix_in_frames(p.tolist(), nr.tolist(), c)  # type: ignore[arg-type]
        if not math.isfinite(total + float(w.sum())):
            check.vectors(p, "points", n, " [m]")
            check.vectors(nr, "normals", n)
            check.wrench(w)
        return e, w, p, mask


def make_allocator(name: str, n_contacts: int, **options: Any) -> ForceAllocator:
    """Build a registered allocator by name.

    Args:
        name: A key of :data:`ALLOCATORS` (``"qp"``, ``"pinv"``).
        n_contacts: Number of contacts.
        **options: Keyword arguments of the allocator's constructor, e.g.
            ``friction=0.5, solver="daqp"``.

    Returns:
        The allocator.

    Raises:
        ArgumentError: Unknown name.
    """
    if name not in ALLOCATORS:
        raise ArgumentError(
            "name", name, "one of " + ", ".join(repr(k) for k in sorted(ALLOCATORS))
        )
    return ALLOCATORS[name](n_contacts, **options)


__all__ = ["ALLOCATORS", "ForceAllocator", "make_allocator"]
