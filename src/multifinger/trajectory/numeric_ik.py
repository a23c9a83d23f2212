"""Numerical inverse kinematics of all fingertips at once (any hand, URDF or generated)."""

from __future__ import annotations

import numpy as np

from multifinger.exceptions import ShapeError, UnreachableTargetError
from multifinger.model.hand_model import HandModel


def solve_fingertips(
    model: HandModel,
    q_start: np.ndarray,
    targets: np.ndarray,
    *,
    tolerance: float = 1e-9,
    iterations: int = 50,
    damping: float = 1e-8,
    strict: bool = True,
) -> np.ndarray:
    r"""Joint angles that put every fingertip on its target, by damped least squares.

    Iterates :math:`q \leftarrow q + J^T (J J^T + \lambda I)^{-1} (X^* - X(q))`
    on the stacked fingertip Jacobian from ``q_start`` (Gauss–Newton with a
    small Levenberg damping :math:`\lambda` for singular poses). Joint limits
    are not enforced.

    Args:
        model: The hand.
        q_start: Initial guess (nq,) [rad], e.g. the previous solution.
        targets: Fingertip positions (N, 3) [m], hand base frame.
        tolerance: Largest fingertip error accepted [m].
        iterations: Most iterations.
        damping: :math:`\lambda` [m^2].
        strict: Raise if the targets are not reached; otherwise return the
            least-squares best (e.g. a planar finger asked to leave its plane).

    Returns:
        The joint angles (nq,) [rad].

    Raises:
        UnreachableTargetError: If ``strict`` and the error stays above ``tolerance``.
    """
    q = np.array(q_start, dtype=float)
    goal = np.asarray(targets, dtype=float)
    if goal.shape != (model.n_fingers, 3):
        raise ShapeError("targets", goal.shape, (model.n_fingers, 3))
    eye = damping * np.eye(3 * model.n_fingers)
    error = np.inf
    for _ in range(iterations):
        residual = (goal - model.fingertip_positions(q)).reshape(-1)
        error = float(np.abs(residual).max())
        if error <= tolerance:
            return q
        jac = model.fingertip_jacobians(q).reshape(3 * model.n_fingers, model.nv)
        q += jac.T @ np.linalg.solve(jac @ jac.T + eye, residual)
    if not strict:
        return q
    raise UnreachableTargetError(
        goal.tolist(), f"the fingertips stay {error * 1e3:.3g} mm from it after {iterations} steps"
    )


__all__ = ["solve_fingertips"]
