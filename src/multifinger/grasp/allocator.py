"""Contact-force allocation: the base class of every allocator and their registry.

An allocator is built once per grasp (number of contacts, friction, bounds)
and then called every control step with the current contact geometry and the
wrench the object needs. It returns the forces the fingertips must exert on
the object, or raises :class:`~multifinger.exceptions.InfeasibleGraspError`;
:meth:`ForceAllocator.closest_feasible` then gives the admissible forces whose
wrench is nearest the one asked for.

Contacts are point contacts (a force inside the friction cone) or, with
``torsional_friction``, soft-finger contacts (a force and a moment about the
normal inside the soft-finger cone, see
:mod:`multifinger.grasp.friction_pyramid`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import block_diag

from multifinger.exceptions import ArgumentError
from multifinger.grasp import _validation as check
from multifinger.grasp.closest_feasible import closest_feasible_solution, grasp_length
from multifinger.grasp.force_check import DEFAULT_TOLERANCE, ForceCheck, check_forces
from multifinger.grasp.friction_pyramid import cone_facets, moment_scale
from multifinger.grasp.kernels import frames_matrix
from multifinger.registry import Registry

_ORIGIN = np.zeros(3)


def kernel_point(point: NDArray) -> NDArray:
    """A checked (3,) float point as the compiled kernels take it: a read-only one copied.

    numba types a read-only array apart from a writable one: passing both
    would compile every kernel twice.
    """
    return point if point.flags.writeable else point.copy()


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
        torsional_friction: None for point contacts; else soft-finger
            contacts with this torsional coefficient mu_t [m] (scalar or one
            per contact, ≥ 0): the moment about the normal may reach
            ``mu_t * f_n`` (the linear soft-finger cone).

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
        torsional_friction: ArrayLike | None = None,
    ) -> None:
        self._n = check.count(n_contacts, "n_contacts")
        self._friction = check.friction(friction, self._n)
        self._friction.setflags(write=False)
        self._facets = check.facets(facets)
        self._min, self._max = check.normal_bounds(min_normal_force, max_normal_force)
        # per-contact bounds (set_normal_bounds); None while every contact has the scalars
        self._lower: NDArray | None = None
        self._upper: NDArray | None = None
        self._tolerance = check.positive(tolerance, "tolerance", "[N]")
        self._torsion: NDArray | None = None
        if torsional_friction is not None:
            self._torsion = check.friction(torsional_friction, self._n, "torsional_friction")
            self._torsion.setflags(write=False)
        #: Unknowns per contact: (f_t1, f_t2, f_n), and m for soft fingers.
        self._width = 3 if self._torsion is None else 4
        self._moments = np.zeros(self._n)
        # the unknown of a soft finger is m / scale (see friction_pyramid.moment_scale)
        self._scale = np.ones(self._n)
        if self._torsion is not None:
            self._scale = np.array(
                [moment_scale(float(m), float(t)) for m, t in zip(self._friction, self._torsion)]
            )
        self._cones: dict[tuple[int, ...], NDArray] = {}
        #: ``G f - w`` of the last :meth:`closest_feasible` answer (6,) [N, N m].
        self.last_residual = np.zeros(6)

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
    def normal_bounds(self) -> tuple[NDArray, NDArray]:
        """(N,) lower and (N,) upper normal-force bounds of the active contacts [N] (copies)."""
        if self._lower is None or self._upper is None:
            return np.full(self._n, self._min), np.full(self._n, self._max)
        return self._lower.copy(), self._upper.copy()

    @property
    def uniform_bounds(self) -> bool:
        """Whether every contact has the scalar bounds (no :meth:`set_normal_bounds` in force)."""
        return self._lower is None

    def set_normal_bounds(self, lower: ArrayLike, upper: ArrayLike) -> None:
        """Per-contact normal-force bounds for the next solves (they may change between solves).

        An active contact ``i`` must push with ``lower[i] <= f_n <= upper[i]``
        (an inactive contact still carries nothing). Bounds equal to the
        scalars ``min_normal_force``/``max_normal_force`` for every contact
        restore the scalar problem exactly (the same numbers, bit for bit).

        Args:
            lower: (N,) or a scalar, finite and >= 0 [N].
            upper: (N,) or a scalar, >= lower (inf: no limit) [N].

        Raises:
            ArgumentError: A bound is outside its range (the message names
                ``lower[i]`` or ``upper[i]``).
        """
        lo, hi = check.normal_bound_arrays(lower, upper, self._n)
        if bool((lo == self._min).all() and (hi == self._max).all()):
            if self._lower is None:
                return
            self._lower = self._upper = None
        else:
            if (
                self._lower is not None
                and self._upper is not None
                and np.array_equal(lo, self._lower)
                and np.array_equal(hi, self._upper)
            ):
                return
            lo.setflags(write=False)
            hi.setflags(write=False)
            self._lower, self._upper = lo, hi
        self._bounds_changed()

    def clear_normal_bounds(self) -> None:
        """Back to the scalar bounds for every contact."""
        self.set_normal_bounds(self._min, self._max)

    def _bounds_changed(self) -> None:
        """Hook: the per-contact bounds changed (a persistent backend updates its problem)."""
        return

    def _bounds(self, idx: tuple[int, ...]) -> tuple[Any, Any]:
        """The bounds of the contacts ``idx``: the scalars, or (na,) arrays if set per contact."""
        if self._lower is None or self._upper is None:
            return self._min, self._max
        sel = list(idx)
        return self._lower[sel], self._upper[sel]

    @property
    def tolerance(self) -> float:
        """Slack of the answer checks [N]."""
        return self._tolerance

    @property
    def torsional_friction(self) -> NDArray | None:
        """(N,) torsional coefficients mu_t [m] of soft fingers; None for point contacts."""
        return self._torsion

    @property
    def soft(self) -> bool:
        """Whether the contacts are soft fingers (a moment about each normal)."""
        return self._torsion is not None

    @property
    def moments(self) -> NDArray:
        """(N,) moments about the inward normals of the last answer [N m] (0 for point contacts).

        A fingertip does not command this moment: it is the torsional
        friction the patch must carry (a reaction to the object's tendency
        to spin), which the chosen normal forces keep inside the cone.
        """
        return self._moments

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
            (N, 3) forces the fingertips exert on the object [N], hand frame
            (soft fingers: their moments in :attr:`moments`).

        Raises:
            ArgumentError: Invalid shapes or values.
            InfeasibleGraspError: No admissible forces (or the backend failed);
                ``.constraint`` says which constraint binds.
        """

    def solve_every(
        self,
        points: NDArray,
        outward: NDArray,
        wrench: NDArray,
        center: NDArray,
        out: NDArray,
        *,
        diagnose: bool = True,
    ) -> None:
        """:meth:`solve` with every contact active, for a control loop: the forces into ``out``.

        The same forces and errors as ``out[:] = solve(points, -outward,
        wrench, center=center, diagnose=diagnose)`` (``out`` is left as it was
        when that raises); an allocator may do it with fewer checks and
        copies (:class:`~multifinger.grasp.qp_allocator.QPAllocator`).

        Args:
            points: (N, 3) contact points, hand base frame [m] (float, C order).
            outward: (N, 3) contact normals pointing **out of** the object.
            wrench: (6,) the wrench on the object [N, N m].
            center: (3,) the torque reference point [m] (writable).
            out: (N, 3) the forces on the object [N].
            diagnose: As :meth:`solve`.

        Raises:
            ArgumentError: As :meth:`solve`.
            InfeasibleGraspError: As :meth:`solve`.
        """
        out[:] = self.solve(points, -outward, wrench, center=center, diagnose=diagnose)

    def closest_feasible(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        wrench: ArrayLike,
        *,
        center: ArrayLike | None = None,
        active: ArrayLike | None = None,
    ) -> NDArray:
        r"""Admissible forces whose wrench is nearest ``wrench`` (for when :meth:`solve` fails).

        Solves, over the active contacts and in contact-frame coordinates,

        .. math::

            \min_x \tfrac12 \|W (E x - w)\|^2 + \tfrac{\varepsilon}{2} \|x\|^2
            \quad \text{s.t.} \quad D x \le 0,\ f_{\min} \le f_n \le f_{\max},

        the same cones and bounds as :meth:`solve` (per contact under
        :meth:`set_normal_bounds`), with
        :math:`W = \mathrm{diag}(1, 1, 1, 1/L, 1/L, 1/L)`: torques count as the
        forces that give them at the grasp's lever :math:`L` (the largest
        distance of an active contact from ``center``), so the residual is in
        newtons; :math:`\varepsilon` is
        :data:`~multifinger.grasp.closest_feasible.REGULARIZATION`. It never
        fails for want of feasibility: without any admissible wrench the
        answer is the nearest one. :attr:`last_residual` is ``G f - w``.

        Args:
            points: As :meth:`solve`.
            normals: As :meth:`solve`.
            wrench: As :meth:`solve`.
            center: As :meth:`solve`.
            active: As :meth:`solve`.

        Returns:
            (N, 3) forces on the object [N] (moments in :attr:`moments`).

        Raises:
            ArgumentError: Invalid shapes or values.
            InfeasibleGraspError: ``"solver"``: DAQP failed (not seen on these
                strictly convex problems; the caller may keep its last forces).
        """
        e, w, p, mask = self._read(points, normals, wrench, center, active)
        n, width = self._n, self._width
        idx = tuple(range(n)) if mask is None else tuple(int(i) for i in np.flatnonzero(mask))
        forces = np.zeros((n, 3))
        self._moments = np.zeros(n)
        if not idx:
            self.last_residual = -w
            return forces
        cols = np.array([width * i + j for i in idx for j in range(width)], dtype=int)
        ea = e[:, cols]
        c = np.zeros(3) if center is None else np.asarray(center, dtype=float)
        lo, hi = self._bounds(idx)
        x = closest_feasible_solution(
            ea, w, self.cone_matrix(idx), width, lo, hi,
            grasp_length(p[list(idx)], c),
        )  # fmt: skip
        self.last_residual = ea @ x - w
        self._store(x, ea, idx, forces)
        return forces

    def cone_matrix(self, idx: tuple[int, ...]) -> NDArray:
        """Block-diagonal cone rows ``D`` of the contacts ``idx``: ``D x <= 0`` (cached)."""
        d = self._cones.get(idx)
        if d is None:
            torsion = self._torsion
            blocks = [
                cone_facets(
                    float(self._friction[i]),
                    None if torsion is None else float(torsion[i]),
                    self._facets,
                )
                for i in idx
            ]
            d = block_diag(*blocks) if blocks else np.zeros((0, 0))
            self._cones[idx] = d
        return d

    def _store(self, x: NDArray, ea: NDArray, idx: tuple[int, ...], forces: NDArray) -> None:
        """Forces (hand frame) and moments of a contact-frame answer ``x`` into the outputs."""
        na, width = len(idx), self._width
        xs = x.reshape(na, width)
        frames = ea[:3].reshape(3, na, width)[:, :, :3]  # R_i columns (t1, t2, n)
        forces[list(idx)] = np.einsum("aib,ib->ia", frames, xs[:, :3])
        if width == 4:
            self._moments[list(idx)] = xs[:, 3] * self._scale[list(idx)]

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
        """Check forces against the wrench, the true cone and this allocator's bounds.

        Soft fingers are checked with the moments of the last answer
        (:attr:`moments`) against the linear soft-finger cone.
        """
        return check_forces(
            points,
            normals,
            forces,
            wrench,
            friction=self._friction,
            min_normal_force=self._min if self._lower is None else self._lower,
            max_normal_force=self._max if self._upper is None else self._upper,
            center=center,
            active=active,
            tolerance=self._tolerance,
            moments=None if self._torsion is None else self._moments,
            torsional_friction=self._torsion,
        )

    def _read(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        wrench: ArrayLike,
        center: ArrayLike | None,
        active: ArrayLike | None,
    ) -> tuple[NDArray, NDArray, NDArray, NDArray | None]:
        """Checked inputs: E = G blockdiag(R) (with torsion columns), wrench, points, mask.

        Costs a few microseconds: one conversion and shape test per array, the
        compiled grasp matrix (:func:`~multifinger.grasp.kernels.frames_matrix`)
        and a single finiteness test on the sum of every input value.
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
        try:
            c = _ORIGIN if center is None else np.asarray(center, dtype=float)
        except (TypeError, ValueError):  # not numbers: the checked path names the field
            c = check.point(center)
        if c.shape != (3,):
            check.point(center)
        c = kernel_point(c)
        mask = None if active is None else check.active_mask(active, n)
        soft = self._torsion is not None
        e = np.empty((6, (4 if soft else 3) * n))
        total, bad = frames_matrix(p, nr, c, soft, check.MIN_NORMAL_LENGTH, e)
        if bad >= 0:
            raise ArgumentError(
                f"normals[{bad}]",
                nr[bad].tolist(),
                f"a nonzero vector (length >= {check.MIN_NORMAL_LENGTH:g}) "
                "pointing into the object",
            )
        if soft:
            e[3:, 3::4] *= self._scale
        if not math.isfinite(total + float(w.sum())):
            check.vectors(p, "points", n, " [m]")
            check.vectors(nr, "normals", n)
            check.wrench(w)
            check.point(center)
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
