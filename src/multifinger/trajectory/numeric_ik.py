"""Numerical inverse kinematics of all fingertips at once (any hand, URDF or generated)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from multifinger.exceptions import ShapeError, UnreachableTargetError
from multifinger.model.hand_model import HandModel
from multifinger.trajectory.ik_kernels import CONTINUE, REACHED, block_pinv, gauss_newton_step

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Largest joint change of one iteration [rad]: near a singular pose the
#: Gauss-Newton step can leap across the workspace; bounded, it converges.
_MAX_STEP = 0.2
#: |J^T r| [m^2/rad] below which the fingertip error is at its least squares (with
#: J ~ 0.1 m/rad: the reachable part of the error below 1e-13 m).
_GRADIENT = 1e-14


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
    every fingertip is within ``tolerance`` of its target, when the error's
    gradient :math:`J^T r` vanishes (below 1e-14 m²/rad: the least-squares
    answer for targets out of reach, e.g. a planar finger asked to leave its
    plane, instead of running every iteration), or when a step moves no joint
    by more than ``step_tolerance``. Joint limits are not enforced.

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
            last iterate: at the answer when it stops on ``tolerance`` or on
            the gradient, one step before it otherwise.

    Returns:
        The joint angles (nq,) [rad].

    Raises:
        UnreachableTargetError: If ``strict`` and the error stays above ``tolerance``.
    """
    q, answer, error = gauss_newton(
        model, q_start, targets, tolerance, iterations, damping, step_tolerance, jacobian_out
    )
    if answer == REACHED or not strict:
        return q
    raise UnreachableTargetError(
        np.asarray(targets, dtype=float).tolist(),
        f"the fingertips stay {error * 1e3:.3g} mm from it after {iterations} steps",
    )


def gauss_newton(
    model: HandModel,
    q_start: np.ndarray,
    targets: np.ndarray,
    tolerance: float,
    iterations: int,
    damping: float,
    step_tolerance: float,
    jacobian_out: np.ndarray | None,
) -> tuple[np.ndarray, int, float]:
    """:func:`solve_fingertips`' iterations: (q, how they ended, largest fingertip error [m]).

    How they ended is one of :mod:`~multifinger.trajectory.ik_kernels`' answers:
    ``REACHED`` or ``LEAST_SQUARES`` (``q`` is where the Jacobian and the error
    were evaluated last), ``STALLED`` or ``CONTINUE`` (the iterations ran out).
    """
    q = np.array(q_start, dtype=float)
    goal = np.asarray(targets, dtype=float)
    if goal.shape != (model.n_fingers, 3):
        raise ShapeError("targets", goal.shape, (model.n_fingers, 3))
    nf = model.n_fingers
    mdl, data = model.model, model.data
    jac = np.empty((3 * nf, model.nv)) if jacobian_out is None else jacobian_out
    residual = np.empty(3 * nf)
    joint_jacobians, placements = pin.computeJointJacobians, pin.updateFramePlacements
    frame_jacobian, subtract, step = pin.getFrameJacobian, np.subtract, gauss_newton_step
    # (goal, residual rows, Jacobian rows, frame, view of data.oMf[frame].translation)
    views = model.tip_translation_views
    tips = [
        (goal[k], residual[3 * k : 3 * k + 3], jac[3 * k : 3 * k + 3], f, views[k])
        for k, f in enumerate(model.tip_frame_ids)
    ]
    answer, error = CONTINUE, np.inf
    for _ in range(iterations):
        joint_jacobians(mdl, data, q)
        placements(mdl, data)
        for target, rows, jrows, f, position in tips:
            subtract(target, position, out=rows)
            jrows[...] = frame_jacobian(mdl, data, f, _WORLD_ALIGNED)[:3]
        answer, error = step(
            jac, residual, q, damping, _MAX_STEP, _GRADIENT, tolerance, step_tolerance
        )
        if answer != CONTINUE:
            break
    return q, answer, error


def fingertip_pinv(
    jacobian: np.ndarray, finger_slices: tuple[slice, ...], rcond: float = 1e-8
) -> np.ndarray:
    """Pseudo-inverse (nv, 3 N) of a stacked fingertip Jacobian, finger by finger.

    Each fingertip moves with its own finger's joints only
    (:attr:`HandModel.finger_slices`), so the Jacobian is block diagonal and
    its pseudo-inverse is the block diagonal of the blocks': one SVD of each
    3 x n_k block (compiled, :func:`~multifinger.trajectory.ik_kernels.block_pinv`)
    instead of one (3 N x nv) matrix. ``rcond`` applies per block.

    Args:
        jacobian: Stacked fingertip Jacobian (3 N, nv) [m/rad].
        finger_slices: Each finger's joint columns (a partition of range(nv)).
        rcond: Relative cut-off of small singular values.
    """
    nf = len(finger_slices)
    starts = np.array([s.start for s in finger_slices], dtype=np.int64)
    stops = np.array([s.stop for s in finger_slices], dtype=np.int64)
    out = np.empty((jacobian.shape[1], 3 * nf))
    return block_pinv(np.asarray(jacobian, dtype=float), starts, stops, rcond, out)


__all__ = ["fingertip_pinv", "gauss_newton", "solve_fingertips"]
