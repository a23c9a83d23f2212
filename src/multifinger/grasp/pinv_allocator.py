r"""The classical baseline: pseudo-inverse of the grasp matrix plus a squeeze.

.. math::

    f = G^+ w + (I - G^+ G)\, f_{\min} \nu, \qquad
    \nu = (n_1, \dots, n_N) \in \mathbb{R}^{3N},

over the active contacts: the minimum-norm forces that produce the wrench,
plus the part of "push every contact with ``min_normal_force`` (its own
lower bound under ``set_normal_bounds``) along its normal" that lies in the
null space of G (internal forces, which produce no wrench). For two opposed
contacts the squeeze is exactly ``min_normal_force`` along each normal; in
general its normal components are smaller than ``min_normal_force``.

It does not enforce friction or the normal-force bounds. By design it returns
its forces and lets the caller see the violation with :meth:`check` (or
:func:`~multifinger.grasp.friction_margin`): it is the baseline a QP is
measured against, and hiding its failures would hide what the QP buys. It
raises only when no forces at all produce the wrench (outside the range of G).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError, InfeasibleGraspError
from multifinger.grasp import _validation as check
from multifinger.grasp.allocator import ForceAllocator
from multifinger.grasp.grasp_matrix import grasp_matrix_of


class PinvAllocator(ForceAllocator):
    """``f = G⁺ w`` plus the null-space part of a ``min_normal_force`` squeeze.

    Same constructor as :class:`ForceAllocator`. ``friction``, ``facets`` and
    ``max_normal_force`` are only used by :meth:`check`.
    """

    name = "pinv"

    def __init__(self, n_contacts: int, **options: object) -> None:
        if options.get("torsional_friction") is not None:
            raise ArgumentError(
                "torsional_friction",
                options["torsional_friction"],
                "None: the pseudo-inverse baseline models point contacts only (use the 'qp' "
                "allocator for soft fingers)",
            )
        super().__init__(n_contacts, **options)  # type: ignore[arg-type]

    @property
    def solver(self) -> str:
        """Name of the numerical backend."""
        return "numpy.linalg.pinv"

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
        """Pseudo-inverse forces plus the internal squeeze; no cone enforcement.

        See :meth:`ForceAllocator.solve`. Raises
        :class:`~multifinger.exceptions.InfeasibleGraspError` (``"wrench"``)
        only when ``G f = wrench`` has no solution (its message costs nothing
        to build: ``diagnose`` changes nothing here).
        """
        e, w, p, mask = self._read(points, normals, wrench, center, active)
        n = self._n
        idx = np.arange(n) if mask is None else np.flatnonzero(mask)
        forces = np.zeros((n, 3))
        if idx.size == 0:
            if np.abs(w).max() > self._tolerance:
                raise InfeasibleGraspError("wrench", "no contact is active, the wrench is not zero")
            return forces
        na = idx.size
        g = grasp_matrix_of(p[idx], check.point(center))
        g_pinv = np.linalg.pinv(g, rcond=1e-10)
        f = g_pinv @ w
        residual = float(np.abs(g @ f - w).max())
        if residual > self._tolerance * (1.0 + float(np.abs(w).max())):
            raise InfeasibleGraspError(
                "wrench",
                f"the wrench ({', '.join(f'{v:.6g}' for v in w)}) is outside the range of the "
                f"grasp matrix (least-squares residual {residual:.3g})",
            )
        lo, _ = self._bounds(tuple(int(i) for i in idx))
        if np.any(np.asarray(lo) > 0.0):
            unit_normals = e[:3, 2::3].T[idx]  # column n_i of each contact frame
            if np.ndim(lo):  # per-contact bounds (set_normal_bounds)
                squeeze = (np.asarray(lo)[:, None] * unit_normals).ravel()
            else:
                squeeze = self._min * unit_normals.ravel()
            f += squeeze - g_pinv @ (g @ squeeze)
        forces[idx] = f.reshape(na, 3)
        return forces


__all__ = ["PinvAllocator"]
