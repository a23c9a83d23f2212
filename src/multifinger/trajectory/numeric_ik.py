"""Numerical inverse kinematics of all fingertips at once (any hand, URDF or generated)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from multifinger.exceptions import ShapeError, UnreachableTargetError
from multifinger.model.hand_model import HandModel

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def solve_fingertips(
    model: HandModel,
    q_start: np.ndarray,
    targets: np.ndarray,
    *,
    tolerance: float = 1e-9,
    iterations: int = 50,
    damping: float = 1e-8,
    strict: bool = True,
    step_tolerance: float = 1e-13,
    jacobian_out: np.ndarray | None = None,
) -> np.ndarray:
    r"""Joint angles that put every fingertip on its target, by damped least squares.

    Iterates :math:`q \leftarrow q + J^T (J J^T + \lambda I)^{-1} (X^* - X(q))`
    on the stacked fingertip Jacobian from ``q_start`` (Gauss–Newton with a
    small Levenberg damping :math:`\lambda` for singular poses), one
    kinematics pass (positions and Jacobians) per iteration. It stops when
    every fingertip is within ``tolerance`` of its target, or when a step
    moves no joint by more than ``step_tolerance`` (the least-squares answer
    for targets out of reach: a planar finger asked to leave its plane stops
    there instead of running every iteration). Joint limits are not enforced.

    Args:
        model: The hand.
        q_start: Initial guess (nq,) [rad], e.g. the previous solution.
        targets: Fingertip positions (N, 3) [m], hand base frame.
        tolerance: Largest fingertip error accepted [m].
        iterations: Most iterations.
        damping: :math:`\lambda` [m^2].
        strict: Raise if the targets are not reached; otherwise return the
            least-squares best (e.g. a planar finger asked to leave its plane).
        step_tolerance: A step no larger than this (every joint) [rad] ends
            the iterations.
        jacobian_out: Receives the stacked fingertip Jacobian (3 N, nv) of the
            last iterate (at the answer, or one step of at most
            ``step_tolerance`` before it).

    Returns:
        The joint angles (nq,) [rad].

    Raises:
        UnreachableTargetError: If ``strict`` and the error stays above ``tolerance``.
    """
    q = np.array(q_start, dtype=float)
    goal = np.asarray(targets, dtype=float)
    if goal.shape != (model.n_fingers, 3):
        raise ShapeError("targets", goal.shape, (model.n_fingers, 3))
    nf = model.n_fingers
    eye = damping * np.eye(3 * nf)
    mdl, data, frames = model.model, model.data, model.tip_frame_ids
    jac = np.empty((3 * nf, model.nv)) if jacobian_out is None else jacobian_out
    residual = np.empty(3 * nf)
    error = np.inf
    for _ in range(iterations):
        pin.computeJointJacobians(mdl, data, q)
        pin.updateFramePlacements(mdl, data)
        for k, f in enumerate(frames):
            residual[3 * k : 3 * k + 3] = goal[k] - data.oMf[f].translation
            jac[3 * k : 3 * k + 3] = pin.getFrameJacobian(mdl, data, f, _WORLD_ALIGNED)[:3]
        error = float(np.abs(residual).max())
        if error <= tolerance:
            return q
        step = jac.T @ np.linalg.solve(jac @ jac.T + eye, residual)
        q += step
        if float(np.abs(step).max()) <= step_tolerance:
            break
    if not strict:
        return q
    raise UnreachableTargetError(
        goal.tolist(), f"the fingertips stay {error * 1e3:.3g} mm from it after {iterations} steps"
    )


__all__ = ["solve_fingertips"]
