r"""Force allocation as a quadratic program with inscribed friction pyramids.

For active contacts with frames :math:`R_i = (t_{1,i}, t_{2,i}, n_i)` and
forces :math:`f_i = R_i x_i`, :math:`x_i = (f_{t1}, f_{t2}, f_n)`:

.. math::

    \min_x \tfrac12 \sum_i \|x_i\|^2 \quad \text{s.t.} \quad
    G\,\mathrm{blockdiag}(R_i)\, x = w, \quad
    \cos\varphi_j f_{t1,i} + \sin\varphi_j f_{t2,i} \le \mu_i \cos(\pi/k) f_{n,i},
    \quad f_{\min} \le f_{n,i} \le f_{\max}.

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
from multifinger.grasp._diagnosis import diagnose
from multifinger.grasp._qp_backends import make_backend
from multifinger.grasp.allocator import ForceAllocator
from multifinger.grasp.force_check import DEFAULT_TOLERANCE

log = logging.getLogger(__name__)

#: Backend used when ``solver`` is None: the fastest in benchmarks/bench_allocation.py.
DEFAULT_SOLVER = "daqp"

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
    ) -> None:
        super().__init__(
            n_contacts,
            friction=friction,
            facets=facets,
            min_normal_force=min_normal_force,
            max_normal_force=max_normal_force,
            tolerance=tolerance,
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
        self._backend = make_backend(name, self._friction, self._facets, self._min, self._max)
        self._all = tuple(range(self._n))

    @property
    def solver(self) -> str:
        """Name of the QP backend."""
        return self._backend.name

    def solve(
        self,
        points: ArrayLike,
        normals: ArrayLike,
        wrench: ArrayLike,
        *,
        center: ArrayLike | None = None,
        active: ArrayLike | None = None,
    ) -> NDArray:
        """Minimum-norm admissible contact forces producing ``wrench``.

        See :meth:`ForceAllocator.solve`.
        """
        e, w, p, mask = self._read(points, normals, wrench, center, active)
        n = self._n
        if mask is None or mask.all():
            idx = self._all
            ea = e
            pa = p
        else:
            idx = tuple(int(i) for i in np.flatnonzero(mask))
            cols = np.array([3 * i + j for i in idx for j in range(3)], dtype=int)
            ea = e[:, cols]
            pa = p[list(idx)]
        forces = np.zeros((n, 3))
        if not idx:
            if np.abs(w).max() > self._tolerance:
                raise InfeasibleGraspError("wrench", "no contact is active, the wrench is not zero")
            return forces
        er, wr = self._reduce(ea, w, pa)
        x = self._backend.solve(er, wr, idx)
        if x is None or not self._valid(x, ea, w, idx):
            status = self._backend.last_status if x is None else "answer failed the checks"
            raise diagnose(
                ea,
                w,
                self._backend.pyramid_matrix(idx),
                self._min,
                self._max,
                self._friction[list(idx)],
                self._facets,
                self.solver,
                status,
                self._tolerance,
            )
        na = len(idx)
        f_active = (ea[:3].reshape(3, na, 3) * x.reshape(na, 3)).sum(axis=2).T
        if na == n:
            return f_active
        forces[list(idx)] = f_active
        return forces

    def _reduce(self, e: NDArray, w: NDArray, points: NDArray) -> tuple[NDArray, NDArray]:
        """Independent rows of ``E x = w`` when the active points are collinear.

        Two contacts, or any collinear set, give rank(E) = 5 (one point: 3):
        exact QP solvers reject dependent equality rows, so they are replaced
        by the ``rank`` rows ``U_r^T E x = U_r^T w``. The dropped part of the
        wrench is the one no contact forces produce; if it is not zero the
        wrench is infeasible.
        """
        if points.shape[0] > 2 and not _collinear(points):
            return e, w
        u, s, _ = np.linalg.svd(e, full_matrices=True)
        rank = int((s > _RANK_TOLERANCE * s[0]).sum())
        if rank == 6:
            return e, w
        ur = u[:, :rank]
        out_of_range = float(np.abs(u[:, rank:].T @ w).max())
        if out_of_range > self._tolerance * (1.0 + float(np.abs(w).max())):
            kind = "the line through them" if rank == 5 else "their common point"
            raise InfeasibleGraspError(
                "wrench",
                f"the wrench ({', '.join(f'{v:.6g}' for v in w)}) has a component "
                f"{out_of_range:.3g} outside the range of the grasp matrix (rank {rank}): the "
                f"active contacts are collinear and cannot produce a torque about {kind}",
            )
        return ur.T @ e, ur.T @ w

    def _valid(self, x: NDArray, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> bool:
        """Check an answer: finite, wrench residual, pyramid rows and normal bounds."""
        tol = self._tolerance
        if x.shape != (e.shape[1],) or not math.isfinite(float(x.sum())):
            return False
        if np.abs(e @ x - w).max() > tol * (1.0 + np.abs(w).max()):
            return False
        if (self._backend.pyramid_matrix(idx) @ x).max() > tol:
            return False
        fn = x[2::3]
        return bool(fn.min() >= self._min - tol and fn.max() <= self._max + tol)


def _collinear(points: NDArray) -> bool:
    """Do all points lie on one line (relative tolerance 1e-9)? Plain Python: N is small."""
    pts = points.tolist()
    x0, y0, z0 = pts[0]
    ds = [(x - x0, y - y0, z - z0) for x, y, z in pts[1:]]
    fx, fy, fz = max(ds, key=lambda d: d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    scale = fx * fx + fy * fy + fz * fz
    if scale == 0.0:
        return True
    for dx, dy, dz in ds:
        cx, cy, cz = fy * dz - fz * dy, fz * dx - fx * dz, fx * dy - fy * dx
        if cx * cx + cy * cy + cz * cz > 1e-18 * scale * scale:
            return False
    return True


__all__ = ["DEFAULT_SOLVER", "QPAllocator", "installed_solvers"]
