r"""The closest feasible allocation: admissible forces whose wrench is nearest the wanted one.

When no admissible forces produce the wrench (the allocation QP is
infeasible under the controller's belief), a controller that keeps its last
forces applies forces chosen for another wrench. This solves instead, over
the active contacts in contact-frame coordinates,

.. math::

    \min_x \tfrac12 \|W (E x - w)\|^2 + \tfrac{\varepsilon}{2} \|x\|^2
    \quad \text{s.t.} \quad D x \le 0,\quad f_{\min} \le f_n \le f_{\max},

a strictly convex QP that is always feasible (the cones and bounds alone
are), solved with DAQP. :math:`W = \mathrm{diag}(1, 1, 1, 1/L, 1/L, 1/L)`
expresses the torque residual as the force that gives it at the grasp's
lever :math:`L`, so force and torque errors are weighed in the same unit [N];
:math:`\varepsilon` (:data:`REGULARIZATION`, dimensionless) makes the answer
unique where the residual alone does not decide (internal forces).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from multifinger.exceptions import InfeasibleGraspError

#: Weight of the regularisation ``eps |x|^2`` against ``|W (E x - w)|^2`` (dimensionless).
REGULARIZATION = 1e-6
#: Smallest lever L [m] of the torque weighting (contacts at the centre).
MIN_LENGTH = 1e-3
#: Stand-in for infinity in DAQP's bounds.
_BIG = 1e20


def grasp_length(points: NDArray, center: NDArray) -> float:
    """The lever L [m]: the largest distance of a contact from the centre (>= MIN_LENGTH)."""
    if points.size == 0:
        return MIN_LENGTH
    return max(float(np.sqrt(((points - center) ** 2).sum(axis=1)).max()), MIN_LENGTH)


def weights(length: float) -> NDArray:
    """The diagonal of W: 1 for the force rows, 1/L for the torque rows (6,)."""
    return np.array([1.0, 1.0, 1.0, 1.0 / length, 1.0 / length, 1.0 / length])


def closest_feasible_solution(
    e: NDArray,
    w: NDArray,
    cones: NDArray,
    width: int,
    lo: float | NDArray,
    hi: float | NDArray,
    length: float,
    regularization: float = REGULARIZATION,
) -> NDArray:
    """Solve the closest-feasible QP of the module docstring.

    Args:
        e: (6, width * na) ``G blockdiag(R_i)`` of the active contacts.
        w: (6,) wanted wrench [N, N m].
        cones: (rows, width * na) cone rows ``D`` (``D x <= 0``).
        width: Unknowns per contact (3: point, 4: soft finger); the normal
            force is component 2.
        lo: Smallest normal force [N], a scalar or one per active contact (na,).
        hi: Largest normal force [N] (inf: none), a scalar or (na,).
        length: Lever L of the torque weighting [m].
        regularization: epsilon.

    Returns:
        x (width * na,) in contact-frame coordinates.

    Raises:
        InfeasibleGraspError: ``"solver"`` if DAQP does not report an optimum.
    """
    import daqp

    nv = e.shape[1]
    we = e * weights(length)[:, None]
    ww = w * weights(length)
    h = we.T @ we + regularization * np.eye(nv)
    f = -(we.T @ ww)
    upper = np.concatenate([np.full(nv, _BIG), np.zeros(cones.shape[0])])
    lower = np.concatenate([np.full(nv, -_BIG), np.full(cones.shape[0], -_BIG)])
    if np.ndim(lo) or np.ndim(hi):  # per-contact bounds (na,)
        upper[2:nv:width] = np.minimum(hi, _BIG)
        lower[2:nv:width] = lo
    else:
        upper[2:nv:width] = min(hi, _BIG) if math.isfinite(hi) else _BIG
        lower[2:nv:width] = lo
    sense = np.zeros(upper.size, dtype=np.intc)
    x, _, flag, _ = daqp.solve(h, f, cones, upper, lower, sense)
    if flag != 1:
        raise InfeasibleGraspError(
            "solver", f"DAQP found no closest feasible forces (exitflag {flag})"
        )
    return np.asarray(x)


__all__ = ["MIN_LENGTH", "REGULARIZATION", "closest_feasible_solution", "grasp_length", "weights"]
