"""The joint-trajectory interface: desired q, q̇, q̈ as functions of time.

A :class:`JointTrajectory` is the reference a joint-space controller (such as
the paper's computed-torque law) tracks. :meth:`JointTrajectory.sample`
evaluates it at many times at once, without a Python loop over the samples;
:meth:`JointTrajectory.at` is the one-instant convenience.

The module also holds the two trajectory-specific validators the concrete
trajectories share (times, one value per joint), built on
:mod:`multifinger.validation`; they raise
:class:`~multifinger.exceptions.SpecError` naming the field, the value and
the valid range.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError


class JointTrajectory(ABC):
    """Desired joint positions, velocities and accelerations over time.

    Subclasses implement :attr:`n_joints` and :meth:`sample`; the derivatives
    they return are exact (analytic), not finite differences.
    """

    @property
    @abstractmethod
    def n_joints(self) -> int:
        """Number of joints n the trajectory drives."""

    @abstractmethod
    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the trajectory at K times.

        Args:
            t: 1-D array of K finite times [s] (any order, repeats allowed).

        Returns:
            ``(q_d, qd_d, qdd_d)``: desired positions [rad], velocities [rad/s]
            and accelerations [rad/s^2], each of shape (K, n).

        Raises:
            SpecError: If ``t`` is not a 1-D array of finite numbers.
        """

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Evaluate the trajectory at one instant.

        Args:
            t: Time [s].

        Returns:
            ``(q_d, qd_d, qdd_d)`` [rad, rad/s, rad/s^2], each of shape (n,).

        Raises:
            SpecError: If ``t`` is not a finite number.
        """
        time = v.number(t, "t", "s")
        q, qd, qdd = self.sample(np.array([time]))
        return q[0], qd[0], qdd[0]


def check_times(t: Any) -> np.ndarray:
    """Return ``t`` as a 1-D float array of finite times [s].

    Raises:
        SpecError: If ``t`` is not numeric, not 1-D, or holds NaN or inf.
    """
    a = v.array(t, "t", valid="must be a 1-D array of times [s]")
    if a.ndim != 1:
        raise SpecError(
            "t",
            f"<array of shape {a.shape}>",
            "must be a 1-D array of times [s] (use at() for a single time)",
        )
    if not np.all(np.isfinite(a)):
        bad = a[~np.isfinite(a)]
        raise SpecError("t", bad.tolist(), "times must be finite numbers [s] (no NaN or inf)")
    return a


def joint_vector(
    value: Any, field: str, n: int | None = None, unit: str = "rad"
) -> tuple[float, ...]:
    """Return ``value`` as a tuple of finite floats, one per joint.

    Args:
        value: A sequence or 1-D array of numbers.
        field: Field name for error messages.
        n: Required number of entries, or None for any positive number.
        unit: Unit shown in error messages.

    Raises:
        SpecError: If ``value`` is not a non-empty sequence of finite numbers
            of length ``n``.
    """
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            raise SpecError(field, value.tolist(), f"must be a 1-D list of numbers [{unit}]")
        value = value.tolist()
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise SpecError(field, value, f"must be a list of numbers [{unit}], one per joint")
    if len(value) == 0:
        raise SpecError(field, value, "must have at least one entry (one per joint)")
    size = len(value) if n is None else n
    valid = f"must have {size} entries (one per joint) [{unit}], got {len(value)}"
    return v.vector(value, field, size, unit, valid=valid)


__all__ = ["JointTrajectory", "check_times", "joint_vector"]
