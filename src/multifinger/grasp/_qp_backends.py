"""QP backends of :class:`~multifinger.grasp.qp_allocator.QPAllocator` (private).

Each backend solves, for the active contacts, in contact-frame coordinates
``x = (f_t1, f_t2, f_n)`` per contact,

    minimise 1/2 |x|^2  s.t.  E x = w,  D x <= 0 (pyramids),  lo <= f_n <= hi,

(soft fingers: ``x = (f_t1, f_t2, f_n, m)`` per contact and the soft-finger
cone's rows; ``width`` is the number of unknowns per contact),

and returns x, or None when it finds no solution (``last_status`` says why).
``E`` may have fewer than 6 rows (rank-reduced by the allocator). Only ``E``
and ``w`` change between calls, so the persistent backends update those in
place and warm-start from the previous answer.
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import block_diag

from multifinger.grasp._daqp_direct import RESULT_WORDS, handle
from multifinger.grasp.friction_pyramid import cone_facets
from multifinger.grasp.kernels import working_set

#: Stand-in for infinity where a backend wants a finite number.
BIG = 1e20


class Backend(ABC):
    """Solves the allocation QP for a fixed set of contact pyramids and bounds."""

    name: str = ""

    def __init__(
        self, friction: NDArray, facets: int, lo: float, hi: float, torsion: NDArray | None = None
    ) -> None:
        self.n = friction.size
        self.k = facets
        self.lo, self.hi = lo, hi
        #: (N,) per-contact bounds [N] (all lo, hi until set_bounds)
        self.lo_n, self.hi_n = np.full(self.n, lo), np.full(self.n, hi)
        self.width = 3 if torsion is None else 4
        self.pyramids = [
            cone_facets(float(m), None if torsion is None else float(torsion[i]), facets)
            for i, m in enumerate(friction)
        ]
        self.last_status = ""
        self._dense: dict[tuple[int, ...], NDArray] = {}

    def pyramid_matrix(self, idx: tuple[int, ...]) -> NDArray:
        """Block-diagonal (rows, width na) cone rows of the contacts ``idx`` (cached)."""
        d = self._dense.get(idx)
        if d is None:
            d = block_diag(*(self.pyramids[i] for i in idx)) if idx else np.zeros((0, 0))
            self._dense[idx] = d
        return d

    def set_bounds(self, lower: NDArray, upper: NDArray) -> None:
        """Per-contact normal-force bounds (N,) [N] for the next solves (checked by the caller)."""
        self.lo_n, self.hi_n = np.array(lower, dtype=float), np.array(upper, dtype=float)
        self._bounds_changed()

    def _bounds_changed(self) -> None:
        """Hook: update the stored problems after :meth:`set_bounds` (default: nothing)."""
        return

    @abstractmethod
    def solve(self, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> NDArray | None:
        """Solve for the contacts ``idx``: x (3 na,), or None if no answer."""

    def warm_start(self) -> list:
        """What the next solve starts from, as data (default: nothing, a cold start)."""
        return []

    def restore_warm_start(self, data: list) -> None:
        """Start the next solves from :meth:`warm_start`'s data (default: nothing to do)."""
        return


class DAQPBackend(Backend):
    """DAQP (dual active set, exact) called directly: one persistent workspace per active set.

    Each solve starts from the working set the last solve of the same problem
    shape ended with, passed explicitly as DAQP's constraint flags (active,
    and at the lower bound, from the sign of the multipliers). The flags are
    data (:meth:`warm_start`), so a run restored from a saved state solves
    from the same start as the run it continues: the same numbers, bit for
    bit, as DAQP's own implicit warm start (measured).
    """

    name = "daqp"

    #: DAQP's constraint flags (daqp's types.h): in the working set, at the lower bound.
    ACTIVE, LOWER = 1, 2

    def __init__(
        self, friction: NDArray, facets: int, lo: float, hi: float, torsion: NDArray | None = None
    ) -> None:
        super().__init__(friction, facets, lo, hi, torsion)
        import daqp

        self._daqp = daqp
        self._models: dict[tuple[tuple[int, ...], int], tuple] = {}
        self._flags: dict[tuple[tuple[int, ...], int], NDArray] = {}
        self._direct: dict[tuple[tuple[int, ...], int], tuple] = {}

    def warm_start(self) -> list:
        """The working set of every problem shape: ``[[contacts], rows, [flags]]`` each."""
        return [[list(idx), m, flags.tolist()] for (idx, m), flags in self._flags.items()]

    def restore_warm_start(self, data: list) -> None:
        """Start each shape's next solve from the flags of :meth:`warm_start`."""
        self._flags = {
            (tuple(int(i) for i in idx), int(m)): np.asarray(flags, dtype=np.intc)
            for idx, m, flags in data
        }

    def _model(self, idx: tuple[int, ...], m: int) -> tuple:
        key = (idx, m)
        entry = self._models.get(key)
        if entry is None:
            na = len(idx)
            d = self.pyramid_matrix(idx)
            nv, wd = self.width * na, self.width
            a = np.zeros((m + d.shape[0], nv))
            a[m:] = d
            upper = np.concatenate([np.full(nv, BIG), np.zeros(m), np.zeros(d.shape[0])])
            lower = np.concatenate([np.full(nv, -BIG), np.zeros(m), np.full(d.shape[0], -BIG)])
            sel = list(idx)
            upper[2:nv:wd] = np.minimum(self.hi_n[sel], BIG)
            lower[2:nv:wd] = self.lo_n[sel]
            sense = np.zeros(upper.size, dtype=np.intc)
            sense[nv : nv + m] = 5  # equality
            model = self._daqp.Model()
            entry = (model, a, upper, lower, sense, False)
            self._models[key] = entry
        return entry

    def _bounds_changed(self) -> None:
        """Rewrite the normal-force bounds of every stored workspace (the warm starts stay)."""
        for (idx, _), (_, _, upper, lower, _, _) in self._models.items():
            nv, wd, sel = self.width * len(idx), self.width, list(idx)
            upper[2:nv:wd] = np.minimum(self.hi_n[sel], BIG)
            lower[2:nv:wd] = self.lo_n[sel]

    def persistent(self, idx: tuple[int, ...], m: int) -> tuple | None:
        """The set-up workspace of a problem shape and its warm start, to update in place.

        ``(model, a, upper, lower, sense, flags)``: DAQP's model, the
        constraint matrix and bounds it was set up with (the first ``m`` rows
        of ``a`` and the entries ``nv .. nv + m - 1`` of the bounds are the
        equality rows), the constraints' kinds and the flags the next solve
        starts from (:func:`~multifinger.grasp.kernels.qp_answer` writes them).
        None until :meth:`solve` has solved this shape once.
        """
        key = (idx, m)
        entry = self._models.get(key)
        flags = self._flags.get(key)
        if entry is None or not entry[5] or flags is None or flags is entry[4]:
            return None
        return entry[0], entry[1], entry[2], entry[3], entry[4], flags

    def direct(self, idx: tuple[int, ...], m: int) -> tuple | None:
        """What :func:`~multifinger.grasp.kernels.qp_solve_every` needs to call DAQP's C solve.

        ``(problem, calls, result, result_ints, x, lam)``
        (:func:`~multifinger.grasp._daqp_direct.handle` and the result
        buffers), once :meth:`bind_direct` found the model's layout; else None.
        """
        return self._direct.get((idx, m)) or None

    def bind_direct(self, idx: tuple[int, ...], m: int) -> None:
        """After a Python ``update`` with this shape's buffers: find its C workspace (once)."""
        key = (idx, m)
        if key in self._direct:
            return
        ready = self.persistent(idx, m)
        found = None if ready is None else handle(ready[0], *ready[1:4], ready[5])
        if found is None:
            self._direct[key] = ()  # not this daqp, or not set up yet: the wrapper's path
            return
        result = np.zeros(RESULT_WORDS, dtype=np.uint64)
        x, lam = np.zeros(ready[1].shape[1]), np.zeros(ready[2].size)
        self._direct[key] = (*found, result, result.view(np.int32), x, lam)

    def solve(self, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> NDArray | None:
        m, nv = e.shape
        key = (idx, m)
        model, a, upper, lower, sense, ready = self._model(idx, m)
        a[:m] = e
        upper[nv : nv + m] = w
        lower[nv : nv + m] = w
        start = self._flags.get(key, sense)
        if ready:
            model.update(A=a, bupper=upper, blower=lower, sense=start)
        else:
            model.setup(np.eye(nv), np.zeros(nv), a, upper, lower, start)
            self._models[key] = (model, a, upper, lower, sense, True)
        x, _, flag, info = model.solve()
        if flag != 1:
            self.last_status = f"daqp exitflag {flag}"
            return None
        flags = self._flags.get(key)
        if flags is None or flags is sense:
            flags = self._flags[key] = np.empty_like(sense)
        working_set(sense, info["lam"], self.ACTIVE, self.LOWER, flags)
        return x


class QuadprogBackend(Backend):
    """quadprog (Goldfarb–Idnani, exact) called directly; stateless."""

    name = "quadprog"

    def __init__(
        self, friction: NDArray, facets: int, lo: float, hi: float, torsion: NDArray | None = None
    ) -> None:
        super().__init__(friction, facets, lo, hi, torsion)
        import quadprog

        self._solve_qp = quadprog.solve_qp
        self._cache: dict[tuple[tuple[int, ...], int], tuple] = {}

    def _bounds_changed(self) -> None:
        self._cache.clear()  # stateless: the next solve builds its rows again (microseconds)

    def solve(self, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> NDArray | None:
        m, nv = e.shape
        entry = self._cache.get((idx, m))
        if entry is None:
            d = self.pyramid_matrix(idx)
            picks = np.eye(nv)[:, 2 :: self.width]
            sel = list(idx)
            blocks = [np.zeros((nv, m)), -d.T, picks]
            rhs = [np.zeros(m), np.zeros(d.shape[0]), self.lo_n[sel]]
            if np.isfinite(self.hi_n[sel]).any():
                blocks.append(-picks)
                rhs.append(-np.minimum(self.hi_n[sel], BIG))
            entry = (np.eye(nv), np.zeros(nv), np.hstack(blocks), np.concatenate(rhs))
            self._cache[(idx, m)] = entry
        h, q, c, b = entry
        c[:, :m] = e.T
        b[:m] = w
        try:
            return self._solve_qp(h, q, c, b, m)[0]
        except ValueError as err:  # "constraints are inconsistent, no solution"
            self.last_status = f"quadprog: {err}"
            return None


class _FullSizeBackend(Backend):
    """Persistent solvers over all N contacts; inactive ones are pinned to zero.

    An inactive contact gets zero columns in E and normal bounds [0, 0], so the
    pyramid forces its tangential force to zero too; the sparsity pattern and
    the problem size never change, which keeps the factorisation and the warm
    start of the previous step.
    """

    def __init__(
        self, friction: NDArray, facets: int, lo: float, hi: float, torsion: NDArray | None = None
    ) -> None:
        super().__init__(friction, facets, lo, hi, torsion)
        n, wd = self.n, self.width
        self.d = self.pyramid_matrix(tuple(range(n)))
        self.rows = self.d.shape[0]  # cone rows of all N contacts
        self.c = np.vstack([self.d, np.eye(wd * n)[2::wd]])  # cone rows, then f_n rows
        self.l = np.concatenate([np.full(self.rows, -BIG), self.lo_n])
        self.u = np.concatenate([np.zeros(self.rows), np.minimum(self.hi_n, BIG)])
        self.e = np.zeros((6, wd * n))
        self.w = np.zeros(6)
        self._mask: tuple[int, ...] | None = tuple(range(n))

    def _bounds_changed(self) -> None:
        self._mask = None  # the next full() writes the bound rows again

    def full(self, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> None:
        """Scatter the active E, w into the fixed-size buffers and set the bounds."""
        m = e.shape[0]
        if len(idx) == self.n:
            self.e[:m] = e
        else:
            self.e[:] = 0.0
            wd = self.width
            cols = np.array([wd * i + j for i in idx for j in range(wd)], dtype=int)
            self.e[:m, cols] = e
        self.e[m:] = 0.0
        self.w[:m] = w
        self.w[m:] = 0.0
        if idx != self._mask:
            on = np.zeros(self.n, dtype=bool)
            on[list(idx)] = True
            rows = self.rows + np.arange(self.n)
            self.l[rows] = np.where(on, self.lo_n, 0.0)
            self.u[rows] = np.where(on, np.minimum(self.hi_n, BIG), 0.0)
            self._mask = idx

    def pick(self, x: NDArray, idx: tuple[int, ...]) -> NDArray:
        """The active part of a full-size solution."""
        if len(idx) == self.n:
            return x
        return x.reshape(self.n, self.width)[list(idx)].ravel()


class OSQPBackend(_FullSizeBackend):
    """One persistent ``osqp.OSQP`` problem with a fixed sparsity pattern.

    The constraint matrix is ``[E; D; picks of f_n]``: E is stored dense (all
    6 x 3N entries structural, built from a mask so that zeros are kept) and
    only its values are replaced with ``update(Ax=, Ax_idx=)``; the pyramid and
    bound rows never change. Tight tolerances and polishing give answers
    within ~1e-9 N of the exact QP.
    """

    name = "osqp"

    SETTINGS = dict(  # noqa: RUF012
        eps_abs=1e-9,
        eps_rel=1e-9,
        eps_prim_inf=1e-10,
        eps_dual_inf=1e-10,
        polishing=True,
        polish_refine_iter=5,
        warm_starting=True,
        max_iter=20000,
        verbose=False,
    )

    def __init__(
        self, friction: NDArray, facets: int, lo: float, hi: float, torsion: NDArray | None = None
    ) -> None:
        super().__init__(friction, facets, lo, hi, torsion)
        import osqp

        n = self.width * self.n  # unknowns
        structure = np.vstack([np.ones((6, n)), self.c != 0.0])
        rows, cols = np.nonzero(structure.T)  # column-major order, as CSC stores it
        cols, rows = rows, cols
        values = np.vstack([np.ones((6, n)), self.c])[rows, cols]
        a = sp.csc_matrix((values, (rows, cols)), shape=structure.shape)
        a.sort_indices()
        assert a.nnz == rows.size  # the pattern keeps every structural entry
        # positions in a.data of the E entries, in column-major order of E
        self._e_index = np.concatenate([a.indptr[j] + np.arange(6) for j in range(n)])
        self._osqp = osqp
        self._a = a
        self._solver = None  # set up at the first call, so OSQP scales the real data
        self._l_full = np.concatenate([np.zeros(6), self.l])
        self._u_full = np.concatenate([np.zeros(6), self.u])
        self._solved = osqp.SolverStatus.OSQP_SOLVED

    def _setup(self) -> None:
        n = self.width * self.n
        self._a.data[self._e_index] = self.e.ravel(order="F")
        p = sp.triu(sp.identity(n, format="csc"), format="csc")
        self._solver = self._osqp.OSQP()
        self._solver.setup(p, np.zeros(n), self._a, self._l_full, self._u_full, **self.SETTINGS)

    def solve(self, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> NDArray | None:
        self.full(e, w, idx)
        self._l_full[:6] = self.w
        self._u_full[:6] = self.w
        self._l_full[6:] = self.l
        self._u_full[6:] = self.u
        if self._solver is None:
            self._setup()
        self._solver.update(
            l=self._l_full, u=self._u_full, Ax=self.e.ravel(order="F"), Ax_idx=self._e_index
        )
        result = self._solver.solve(raise_error=False)
        if result.info.status_val != self._solved:
            self.last_status = f"osqp status {result.info.status!r}"
            return None
        return self.pick(result.x, idx)


class ProxQPBackend(_FullSizeBackend):
    """A persistent dense ProxQP problem, warm-started from the previous result.

    ``eps_primal_inf`` is 1e-12: ProxQP's default (1e-4) reports feasible grasp
    QPs as primal infeasible (docs/grasp.md).
    """

    name = "proxqp"

    def __init__(
        self, friction: NDArray, facets: int, lo: float, hi: float, torsion: NDArray | None = None
    ) -> None:
        super().__init__(friction, facets, lo, hi, torsion)
        from proxsuite import proxqp

        n = self.width * self.n
        self._proxqp = proxqp
        qp = proxqp.dense.QP(n, 6, self.c.shape[0])
        qp.settings.eps_abs = 1e-10
        qp.settings.eps_rel = 0.0
        qp.settings.eps_primal_inf = 1e-12
        qp.settings.eps_dual_inf = 1e-12
        # without the duality-gap test ProxQP stops on small residuals with the
        # complementarity still off (errors of ~1e-5 N were seen)
        qp.settings.check_duality_gap = True
        qp.settings.eps_duality_gap_abs = 1e-10
        qp.settings.eps_duality_gap_rel = 0.0
        qp.settings.max_iter = 10000
        qp.settings.verbose = False
        qp.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        qp.init(np.eye(n), np.zeros(n), self.e, self.w, self.c, self.l, self.u)
        self._qp = qp
        self._solved = proxqp.QPSolverOutput.PROXQP_SOLVED

    def solve(self, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> NDArray | None:
        self.full(e, w, idx)
        self._qp.update(A=self.e, b=self.w, l=self.l, u=self.u)
        self._qp.solve()
        status = self._qp.results.info.status
        if status != self._solved:
            self.last_status = f"proxqp status {status}"
            return None
        return self.pick(self._qp.results.x.copy(), idx)


class QPSolversBackend(Backend):
    """Any other qpsolvers backend through ``qpsolvers.solve_problem`` (``found`` checked)."""

    #: Tolerances for 1e-6 N answers, for the backends whose defaults are looser.
    OPTIONS: dict[str, dict[str, float]] = {  # noqa: RUF012
        "clarabel": {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11},
    }

    def __init__(
        self,
        friction: NDArray,
        facets: int,
        lo: float,
        hi: float,
        torsion: NDArray | None = None,
        *,
        solver: str,
    ) -> None:
        super().__init__(friction, facets, lo, hi, torsion)
        import qpsolvers

        self._qpsolvers = qpsolvers
        self.name = solver
        self._sparse = solver in qpsolvers.sparse_solvers and solver not in qpsolvers.dense_solvers

    def solve(self, e: NDArray, w: NDArray, idx: tuple[int, ...]) -> NDArray | None:
        nv = e.shape[1]
        lb = np.full(nv, -np.inf)
        ub = np.full(nv, np.inf)
        lb[2 :: self.width] = self.lo_n[list(idx)]
        ub[2 :: self.width] = self.hi_n[list(idx)]
        d = self.pyramid_matrix(idx)
        p = np.eye(nv)
        if self._sparse:  # hand sparse solvers CSC matrices (no conversion warning)
            p, d, e = sp.csc_matrix(p), sp.csc_matrix(d), sp.csc_matrix(e)
        problem = self._qpsolvers.Problem(p, np.zeros(nv), d, np.zeros(d.shape[0]), e, w, lb, ub)
        with warnings.catch_warnings():  # some backends warn on infeasibility; found says it
            warnings.simplefilter("ignore", UserWarning)
            solution = self._qpsolvers.solve_problem(
                problem, solver=self.name, **self.OPTIONS.get(self.name, {})
            )
        if not solution.found or solution.x is None:
            self.last_status = f"qpsolvers {self.name!r}: not found"
            return None
        return np.asarray(solution.x)


DIRECT: dict[str, type[Backend]] = {
    "daqp": DAQPBackend,
    "osqp": OSQPBackend,
    "proxqp": ProxQPBackend,
    "quadprog": QuadprogBackend,
}


def make_backend(
    solver: str,
    friction: NDArray,
    facets: int,
    lo: float,
    hi: float,
    torsion: NDArray | None = None,
) -> Backend:
    """The backend for a solver name (already checked to be installed)."""
    if solver in DIRECT:
        return DIRECT[solver](friction, facets, lo, hi, torsion)
    return QPSolversBackend(friction, facets, lo, hi, torsion, solver=solver)
