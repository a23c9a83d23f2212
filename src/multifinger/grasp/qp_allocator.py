r"""Force allocation as a quadratic program with inscribed friction pyramids.

For active contacts with frames :math:`R_i = (t_{1,i}, t_{2,i}, n_i)` and
forces :math:`f_i = R_i x_i`, :math:`x_i = (f_{t1}, f_{t2}, f_n)`:

.. math::

    \min_x \tfrac12 \sum_i \|x_i\|^2 \quad \text{s.t.} \quad
    G\,\mathrm{blockdiag}(R_i)\, x = w, \quad
    \cos\varphi_j f_{t1,i} + \sin\varphi_j f_{t2,i} \le \mu_i \cos(\pi/k) f_{n,i},
    \quad f_{\min} \le f_{n,i} \le f_{\max}.

Soft-finger contacts (``torsional_friction``) add the moment :math:`m_i`
about the normal to each :math:`x_i` and use the linearised soft-finger cone
(:func:`~multifinger.grasp.friction_pyramid.soft_finger_facets`).

Only the equality matrix depends on the geometry: the pyramid rows and the
bounds are constant in contact-frame coordinates, which is what lets the
persistent backends update a few numbers per control step.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError, InfeasibleGraspError
from multifinger.grasp._diagnosis import diagnose as explain
from multifinger.grasp._qp_backends import DAQPBackend, make_backend
from multifinger.grasp._validation import MIN_NORMAL_LENGTH
from multifinger.grasp.allocator import _ORIGIN, ForceAllocator, kernel_point
from multifinger.grasp.force_check import DEFAULT_TOLERANCE
from multifinger.grasp.kernels import (
    CHECKS_FAILED,
    NOT_SOLVED,
    SOLVED,
    UNBOUND,
    answer_ok,
    frame_forces,
    line_direction,
    line_null_row,
    qp_answer,
    qp_rows,
    qp_solve_every,
)

log = logging.getLogger(__name__)

#: Backend used when ``solver`` is None: the fastest in benchmarks/bench_allocation.py.
DEFAULT_SOLVER = "daqp"

#: The wrench rows without row k, for each k (the collinear reduction drops one).
_ROWS_WITHOUT = tuple(np.array([r for r in range(6) if r != k]) for k in range(6))

#: Singular values of E below this fraction of the largest count as zero.
_RANK_TOLERANCE = 1e-10


def installed_solvers() -> list[str]:
    """Names of the installed qpsolvers backends, sorted."""
    import qpsolvers

    return sorted(qpsolvers.available_solvers)


class QPAllocator(ForceAllocator):
    """Minimum-norm contact forces inside inscribed friction pyramids (a QP).

    One allocator holds one persistent solver: build it once, call
    :meth:`solve` every control step. Every answer is checked (wrench
    residual, pyramid and bound rows within ``tolerance``); a failed solve is
    diagnosed by linear programming and raised as
    :class:`~multifinger.exceptions.InfeasibleGraspError` whose
    ``constraint`` is ``"wrench"``, ``"friction"``, ``"min_normal_force"``,
    ``"max_normal_force"`` or several joined by ``+`` (see docs/grasp.md), or
    ``"solver"`` if the backend failed on a feasible problem.

    Args:
        n_contacts: Number of contacts N (≥ 1).
        friction: Coefficient of friction, scalar or one per contact (≥ 0).
        facets: Facets k of the inscribed pyramid (≥ 3); 8 loses at most
            7.6 % of the friction cone.
        min_normal_force: Smallest normal force of an active contact [N].
        max_normal_force: Largest normal force [N] (inf: no limit).
        solver: A qpsolvers backend name (``qpsolvers.available_solvers``);
            None is :data:`DEFAULT_SOLVER`. ``"daqp"``, ``"quadprog"``,
            ``"osqp"`` and ``"proxqp"`` are called directly (the last two as
            persistent warm-started problems), others via
            ``qpsolvers.solve_problem``.
        tolerance: Slack of the answer checks [N].
        torsional_friction: None (point contacts), or soft-finger contacts
            with this torsional coefficient mu_t [m] (see
            :class:`~multifinger.grasp.ForceAllocator`).

    Raises:
        ArgumentError: Invalid argument, or a solver that is not installed.
    """

    name = "qp"

    def __init__(
        self,
        n_contacts: int,
        *,
        friction: ArrayLike,
        facets: int = 8,
        min_normal_force: float = 0.0,
        max_normal_force: float = math.inf,
        solver: str | None = None,
        tolerance: float = DEFAULT_TOLERANCE,
        torsional_friction: ArrayLike | None = None,
    ) -> None:
        super().__init__(
            n_contacts,
            friction=friction,
            facets=facets,
            min_normal_force=min_normal_force,
            max_normal_force=max_normal_force,
            tolerance=tolerance,
            torsional_friction=torsional_friction,
        )
        name = DEFAULT_SOLVER if solver is None else solver
        installed = installed_solvers()
        if not isinstance(name, str) or name not in installed:
            raise ArgumentError(
                "solver",
                solver,
                "None or an installed qpsolvers backend: "
                + ", ".join(repr(s) for s in installed)
                + " (install more with pip install 'qpsolvers[open_source_solvers]')",
            )
        self._backend = make_backend(
            name, self._friction, self._facets, self._min, self._max, self._torsion
        )
        self._all = tuple(range(self._n))
        self._rows: dict[tuple[int, ...], tuple[NDArray, NDArray]] = {}
        self._index_cache: dict[tuple[int, ...], NDArray] = {}
        self._every = self._every_scratch()
        #: qp_solve_every's fixed arguments (_bind_every), None until bound
        self._every_bound: tuple | None = None

    @property
    def solver(self) -> str:
        """Name of the QP backend."""
        return self._backend.name

    def reset(self) -> None:
        """A cold solver: the next solve does not warm-start from earlier ones."""
        self._backend = make_backend(
            self._backend.name, self._friction, self._facets, self._min, self._max, self._torsion
        )
        if self._lower is not None:
            self._backend.set_bounds(self._lower, self._upper)  # type: ignore[arg-type]
        self._every_bound = None

    def _bounds_changed(self) -> None:
        """Hand the per-contact bounds to the backend; the answer checks' rows are rebuilt."""
        lower, upper = self.normal_bounds
        self._backend.set_bounds(lower, upper)
        self._rows.clear()
        self._every_bound = None

    def state(self) -> dict[str, object]:
        """The backend's warm start as data (DAQP's working sets; {} for the others)."""
        return {"backend": self._backend.name, "warm_start": self._backend.warm_start()}

    def restore(self, state: dict[str, object]) -> None:
        """Warm-start from a :meth:`state`; a backend whose warm start is not data starts cold."""
        if state == self.state():
            return  # already there (the simulator restores its parts at every block)
        self.reset()
        if state and state.get("backend") == self._backend.name:
            self._backend.restore_warm_start(state["warm_start"])  # type: ignore[arg-type]

    def __getstate__(self) -> dict[str, object]:
        """Pickle the problem, not the solver handle (it is set up again on load)."""
        state = dict(self.__dict__)
        state["_backend"] = self._backend.name
        state["_every_bound"] = None  # addresses in this process's solver
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self.__dict__.setdefault("_index_cache", {})
        self.__dict__.setdefault("_every", self._every_scratch())
        self._every_bound = None
        self._backend = make_backend(
            str(state["_backend"]),
            self._friction,
            self._facets,
            self._min,
            self._max,
            state.get("_torsion"),
        )
        if state.get("_lower") is not None:
            self._backend.set_bounds(self._lower, self._upper)  # type: ignore[arg-type]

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
        """Minimum-norm admissible contact forces producing ``wrench``.

        See :meth:`ForceAllocator.solve`.
        """
        e, w, p, mask = self._read(points, normals, wrench, center, active)
        n, width = self._n, self._width
        if width == 4:
            self._moments = np.zeros(n)
        if mask is None or mask.all():
            idx = self._all
            ea = e
            pa = p
        else:
            idx = tuple(int(i) for i in np.flatnonzero(mask))
            cols = np.array([width * i + j for i in idx for j in range(width)], dtype=int)
            ea = e.take(cols, axis=1)  # C order (e[:, cols] is F): one compiled variant
            pa = p[list(idx)]
        forces = np.zeros((n, 3))
        if not idx:
            if np.abs(w).max() > self._tolerance:
                raise InfeasibleGraspError("wrench", "no contact is active, the wrench is not zero")
            return forces
        er, wr = self._reduce(ea, w, pa, center)
        x = self._backend.solve(er, wr, idx)
        if x is None or not self._valid(x, ea, w, idx):
            raise self._failure(x is None, ea, w, idx, diagnose)
        if width == 4:
            self._store(x, ea, idx, forces)
            return forces
        frame_forces(ea, x, self._index_arrays(idx), forces)
        return forces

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
        """:meth:`ForceAllocator.solve_every`: with DAQP, one compiled call.

        Point contacts on DAQP, once this problem shape has been solved by
        :meth:`solve` (its workspace set up, its warm start kept): the rows
        are written into DAQP's problem in place, DAQP's C update and solve
        are called on the model's workspace and the answer is checked and
        taken, all in :func:`~multifinger.grasp.kernels.qp_solve_every`
        (:mod:`multifinger.grasp._daqp_direct`). Until that kernel has the
        workspace (the next step), or with another daqp version, the same
        through daqp's Python wrapper (:func:`~multifinger.grasp.kernels.qp_rows`,
        ``Model.update``/``solve``, :func:`~multifinger.grasp.kernels.qp_answer`).
        The arithmetic and the C calls are :meth:`solve`'s, so the forces,
        the warm starts and the errors are the same bit for bit. Anything else
        (soft fingers, another backend, collinear contacts, invalid input,
        the first solve) goes through :meth:`solve`.
        """
        fixed = self.every_arguments()
        if fixed is not None:  # DAQP's C update and solve from the kernel
            outcome, exitflag = qp_solve_every(points, outward, center, wrench, out, *fixed)
            if outcome != SOLVED:
                self.every_unsolved(
                    outcome, exitflag, points, outward, wrench, center, out, diagnose
                )
            return
        if self._wrapper_every(points, outward, wrench, center, out, diagnose):
            return
        out[:] = self.solve(points, -outward, wrench, center=center, diagnose=diagnose)

    def every_arguments(self) -> tuple | None:
        """:func:`~multifinger.grasp.kernels.qp_solve_every`'s arguments after ``out``, or None.

        None while :meth:`solve_every` takes daqp's wrapper or the checked
        path (see there); a lockstep batch calls the kernel itself with
        these, then :meth:`every_unsolved` for an outcome other than SOLVED.
        """
        return self._every_bound if self._every_bound is not None else self._bind_every()

    def every_unsolved(
        self,
        outcome: int,
        exitflag: int,
        points: NDArray,
        outward: NDArray,
        wrench: NDArray,
        center: NDArray,
        out: NDArray,
        diagnose: bool,
    ) -> None:
        """:meth:`solve_every` after its kernel's ``outcome`` other than SOLVED.

        Raises:
            InfeasibleGraspError: DAQP found no answer or it failed the checks.
        """
        if outcome == NOT_SOLVED:
            self._backend.last_status = f"daqp exitflag {exitflag}"
            raise self._failure(True, self._every[0], wrench, self._all, diagnose)
        if outcome == CHECKS_FAILED:
            raise self._failure(False, self._every[0], wrench, self._all, diagnose)
        if outcome == UNBOUND:  # the problem moved to other buffers: bind again
            self._every_bound = None
            if self._wrapper_every(points, outward, wrench, center, out, diagnose):
                return
        # collinear contacts or invalid input (or the wrapper declined): the checked path
        out[:] = self.solve(points, -outward, wrench, center=center, diagnose=diagnose)

    def _bind_every(self) -> tuple | None:
        """:func:`~multifinger.grasp.kernels.qp_solve_every`'s arguments after ``out``, or None.

        None until the backend is DAQP with point contacts, this shape's
        workspace is set up and its C workspace found (the wrapper's path
        does both). Kept until :meth:`reset` or new bounds.
        """
        backend = self._backend
        if self._width != 3 or not isinstance(backend, DAQPBackend):
            return None
        ready, direct = backend.persistent(self._all, 6), backend.direct(self._all, 6)
        if ready is None or direct is None:
            return None
        _, a, upper, lower, sense, flags = ready
        e, inward = self._every
        rows, bounds = self._inequalities(self._all)
        self._every_bound = (
            MIN_NORMAL_LENGTH, inward, e, a, upper, lower, sense, flags, *direct, rows, bounds,
            self._tolerance, self._index_arrays(self._all),
        )  # fmt: skip
        return self._every_bound

    def _wrapper_every(
        self,
        points: NDArray,
        outward: NDArray,
        wrench: NDArray,
        center: NDArray,
        out: NDArray,
        diagnose: bool,
    ) -> bool:
        """:meth:`solve_every` through daqp's Python wrapper (False: take the checked path).

        The rows written in place (:func:`~multifinger.grasp.kernels.qp_rows`),
        ``Model.update``/``solve`` (which points DAQP's problem at these
        buffers: the C workspace can then be found), the answer taken by
        :func:`~multifinger.grasp.kernels.qp_answer`.
        """
        backend = self._backend
        ready = None
        if self._width == 3 and isinstance(backend, DAQPBackend):
            ready = backend.persistent(self._all, 6)
        if ready is None:
            return False
        model, a, upper, lower, sense, flags = ready
        e, inward = self._every
        if qp_rows(points, outward, center, wrench, MIN_NORMAL_LENGTH, inward, e, a, upper, lower):
            return False
        model.update(A=a, bupper=upper, blower=lower, sense=flags)
        x, _, exitflag, info = model.solve()
        backend.bind_direct(self._all, 6)
        if exitflag != 1:
            backend.last_status = f"daqp exitflag {exitflag}"
            raise self._failure(True, e, wrench, self._all, diagnose)
        rows, bounds = self._inequalities(self._all)
        if not qp_answer(
            x, e, wrench, rows, bounds, self._tolerance, sense, info["lam"], backend.ACTIVE,
            backend.LOWER, flags, self._index_arrays(self._all), out,
        ):  # fmt: skip
            raise self._failure(False, e, wrench, self._all, diagnose)
        return True

    def _every_scratch(self) -> tuple[NDArray, NDArray]:
        """Scratch of :meth:`solve_every`: E (6, 3 N) and the inward normals (N, 3)."""
        return np.empty((6, 3 * self._n)), np.empty((self._n, 3))

    def _failure(
        self, unsolved: bool, ea: NDArray, w: NDArray, idx: tuple[int, ...], diagnose: bool
    ) -> InfeasibleGraspError:
        """The error of a failed solve: the backend's (``unsolved``) or the checks' failure.

        Diagnosed by linear programming (which constraint binds) unless
        ``diagnose`` is False.
        """
        status = self._backend.last_status if unsolved else "answer failed the checks"
        if not diagnose:
            return InfeasibleGraspError(
                "undiagnosed",
                f"backend {self.solver!r} found no admissible forces ({status}); which "
                "constraint binds was not diagnosed (diagnose=False)",
            )
        lo, hi = self._bounds(idx)
        return explain(
            ea,
            w,
            self._backend.pyramid_matrix(idx),
            lo,
            hi,
            self._friction[list(idx)],
            self._facets,
            self.solver,
            status,
            self._tolerance,
            self._width,
        )

    def _index_arrays(self, idx: tuple[int, ...]) -> NDArray:
        found = self._index_cache.get(idx)
        if found is None:
            found = self._index_cache[idx] = np.array(idx, dtype=np.int64)
        return found

    def _reduce(
        self, e: NDArray, w: NDArray, points: NDArray, center: ArrayLike | None
    ) -> tuple[NDArray, NDArray]:
        """Independent rows of ``E x = w`` when the active points are collinear.

        Two contacts, or any collinear set, give rank(E) = 5 (one point: 3):
        exact QP solvers reject dependent equality rows. For a line through
        ``p0`` along ``d`` the wrench direction no force produces is
        ``u = ((p0 - c) x d, d)`` (``u^T G = 0``); the row of E where ``|u|``
        is largest is a combination of the others and is dropped, after
        checking ``u . w = 0`` (else the wrench is infeasible). A single point
        is reduced by an SVD, and so is any collinear set of soft fingers
        (their moment columns may or may not fill the missing direction).
        """
        line = _line(points)
        if line is None:
            return e, w
        scale = self._tolerance * (1.0 + float(np.abs(w).max()))
        if line is _POINT or self._width == 4:
            u, s, _ = np.linalg.svd(e, full_matrices=True)
            rank = int((s > _RANK_TOLERANCE * s[0]).sum())
            if rank == e.shape[0]:  # soft fingers' moments fill the missing direction
                return e, w
            null, keep = u[:, rank:].T, u[:, :rank].T
            if np.abs(null @ w).max() > scale:
                kind = "their common point" if line is _POINT else "the line through them"
                raise self._out_of_range(w, float(np.abs(null @ w).max()), kind)
            return keep @ e, keep @ w
        dx, dy, dz = line
        c = _ORIGIN if center is None else kernel_point(np.asarray(center, dtype=float))
        drop, off = line_null_row(points, c, dx, dy, dz, w)
        if off > scale:
            raise self._out_of_range(w, off, "the line through them")
        rows = _ROWS_WITHOUT[drop]
        return e[rows], w[rows]

    @staticmethod
    def _out_of_range(w: NDArray, off: float, kind: str) -> InfeasibleGraspError:
        return InfeasibleGraspError(
            "wrench",
            f"the wrench ({', '.join(f'{v:.6g}' for v in w)}) has a component {off:.3g} outside "
            "the range of the grasp matrix: the active contacts are collinear and cannot "
            f"produce a torque about {kind}",
        )

    def _valid(self, x: NDArray, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> bool:
        """Check an answer: wrench residual, pyramid rows and normal bounds (NaN fails)."""
        rows, bounds = self._inequalities(idx)
        return bool(answer_ok(x, e, w, rows, bounds, self._tolerance))

    def _inequalities(self, idx: tuple[int, ...]) -> tuple[NDArray, NDArray]:
        """Stacked rows ``M x <= b``: pyramids, ``-f_n <= -min``, ``f_n <= max`` (cached).

        With per-contact bounds the ``f_n <= max`` rows are kept if any contact
        of ``idx`` has a finite upper bound (``x - inf <= tol`` holds for the others).
        """
        entry = self._rows.get(idx)
        if entry is None:
            d = self._backend.pyramid_matrix(idx)
            picks = np.eye(d.shape[1])[2 :: self._width]
            lo, hi = self._bounds(idx)
            lo_a, hi_a = np.broadcast_to(lo, len(idx)), np.broadcast_to(hi, len(idx))
            blocks, rhs = [d, -picks], [np.zeros(d.shape[0]), -lo_a]
            if np.isfinite(hi_a).any():
                blocks.append(picks)
                rhs.append(hi_a)
            entry = (np.vstack(blocks), np.concatenate(rhs))
            self._rows[idx] = entry
        return entry


class _Point:
    """Marker: the active contacts share one point."""


_POINT = _Point()


def _line(points: NDArray) -> tuple[float, float, float] | _Point | None:
    """Unit direction of the line through all points, _POINT if they coincide, else None.

    Relative tolerance 1e-9 (compiled: :func:`~multifinger.grasp.kernels.line_direction`).
    """
    kind, dx, dy, dz = line_direction(np.ascontiguousarray(points, dtype=float))
    if kind == 0:
        return None
    if kind == 2:
        return _POINT
    return dx, dy, dz


__all__ = ["DEFAULT_SOLVER", "QPAllocator", "installed_solvers"]
