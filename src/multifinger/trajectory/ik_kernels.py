r"""Compiled arithmetic of the fingertip IK: one Gauss–Newton step, block pseudo-inverses.

:func:`~multifinger.trajectory.solve_fingertips` fills the stacked fingertip
Jacobian and residual from Pinocchio (positions and Jacobians of one
kinematics pass); what is left per iteration, the error, the gradient
:math:`J^T r`, the damped step :math:`J^T (J J^T + \lambda I)^{-1} r` and its
bound, was a dozen small numpy calls whose fixed costs were most of the
iteration (about 30 of 40 µs at three fingers). A moving grasp runs this
every control step (``GraspController.follow``), with
:func:`block_pinv` for its joint rates.
"""

from __future__ import annotations

import numpy as np

from multifinger.jit import jit

#: :func:`gauss_newton_step`'s answers.
CONTINUE, REACHED, LEAST_SQUARES, STALLED = 0, 1, 2, 3


@jit
def gauss_newton_step(
    jac, residual, q, damping, max_step, gradient_tolerance, tolerance, step_tolerance
):  # pragma: no cover - compiled
    r"""One damped Gauss–Newton step of the fingertip IK, ``q`` updated in place.

    Args:
        jac: Stacked fingertip Jacobian (3 N, nv) [m/rad] at ``q``.
        residual: Target minus fingertip positions (3 N,) [m] at ``q``.
        q: Joint angles (nv,) [rad]; moved by the step unless the answer is
            ``REACHED`` or ``LEAST_SQUARES``.
        damping: :math:`\lambda` [m^2].
        max_step: Largest joint change of one step [rad] (a larger step is scaled down).
        gradient_tolerance: :math:`|J^T r|` [m^2/rad] at which the least squares is reached.
        tolerance: Largest fingertip error accepted [m].
        step_tolerance: A step no larger than this (every joint) [rad] stalls.

    Returns:
        (answer, error): ``REACHED`` (error within tolerance, ``q`` unchanged),
        ``LEAST_SQUARES`` (the gradient vanished, unchanged), ``STALLED`` (a step
        no larger than ``step_tolerance`` was taken) or ``CONTINUE``; the
        largest fingertip error [m] at ``q`` before the step.
    """
    error = np.max(np.abs(residual))
    if error <= tolerance:
        return REACHED, error
    gradient = jac.T @ residual
    if np.max(np.abs(gradient)) <= gradient_tolerance:
        return LEAST_SQUARES, error
    gram = jac @ jac.T
    for i in range(gram.shape[0]):
        gram[i, i] += damping
    step = jac.T @ np.linalg.solve(gram, residual)
    size = np.max(np.abs(step))
    if size > max_step:  # near a singular pose: a bounded step, not a leap
        step *= max_step / size
    q += step
    if size <= step_tolerance:
        return STALLED, error
    return CONTINUE, error


@jit
def block_pinv(jac, starts, stops, rcond, out):  # pragma: no cover - compiled
    r"""Pseudo-inverse of a block-diagonal fingertip Jacobian into ``out`` (nv, 3 N).

    Block ``k`` is rows ``3k:3k+3`` and columns ``starts[k]:stops[k]``; its
    pseudo-inverse is :math:`V \Sigma^+ U^T` from its SVD, singular values
    at or below ``rcond`` times the largest dropped (numpy's ``pinv`` rule).
    """
    out[:] = 0.0
    for k in range(starts.size):
        a, b = starts[k], stops[k]
        u, s, vt = np.linalg.svd(np.ascontiguousarray(jac[3 * k : 3 * k + 3, a:b]), False)
        cut = rcond * s[0]
        for i in range(s.size):
            if s[i] > cut:
                inv = 1.0 / s[i]
                for r in range(b - a):
                    for c in range(3):
                        out[a + r, 3 * k + c] += vt[i, r] * inv * u[c, i]
    return out


__all__ = ["CONTINUE", "LEAST_SQUARES", "REACHED", "STALLED", "block_pinv", "gauss_newton_step"]
