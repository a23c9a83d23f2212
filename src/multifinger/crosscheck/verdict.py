r"""What happened to a grasped object: **hold**, **slip** or **drop**, with the evidence.

The verdict of a run compares the object's centre of mass :math:`p(t)` with
its target :math:`p_d(t)` (the grasp controller's
:class:`~multifinger.control.object_trajectory.ObjectTrajectory`) at every
control sample, and looks at the fingertip contacts:

* **drop**: the object falls more than :attr:`VerdictThresholds.drop_distance`
  below its target, along gravity, at any sample,
  :math:`\max_t\, (p - p_d)\cdot \hat g > d_{drop}`; or no fingertip touches
  it for :attr:`VerdictThresholds.lost_contact_time` in a row once the grasp
  is made, i.e. after the first :attr:`VerdictThresholds.grasp_time` of
  uninterrupted fingertip contact (before it the hand is approaching and may
  bounce off as it closes; a run whose grasp is never made counts its whole
  length);
* **hold**: otherwise, if it stays within
  :attr:`VerdictThresholds.hold_tolerance` of its target throughout,
  :math:`\max_t \lVert p - p_d\rVert \le e_{hold}`;
* **slip**: otherwise (it moved more than the tolerance but stayed in the hand);
* **diverged**: the engine's state blew up before the end of the run (our
  simulator's :class:`~multifinger.exceptions.SimulationDivergedError`,
  MuJoCo's unstable-acceleration reset) while the object was not yet
  dropped; the record stops at the last good sample and the numbers are
  over that part. An object dropped before the blow-up is a **drop** (the
  fingers often whip once they lose it).

The rules are tried in this order: drop, diverged, hold, slip. The same rule
judges every engine, from the same kind of record
(:class:`~multifinger.crosscheck.grasp_run.GraspRun`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from multifinger import validation as v


class Verdict(StrEnum):
    """The outcome of a grasp run."""

    HOLD = "hold"
    SLIP = "slip"
    DROP = "drop"
    DIVERGED = "diverged"


@dataclass(frozen=True)
class VerdictThresholds:
    """The limits of :class:`Verdict`.

    Args:
        hold_tolerance: Largest distance from the target that still counts
            as holding [m].
        drop_distance: Fall below the target, along gravity, that counts as
            dropped [m].
        lost_contact_time: Time without any fingertip contact that counts as
            dropped [s], once the grasp is made.
        grasp_time: Time of uninterrupted fingertip contact that makes the
            grasp [s]: contact lost before (the fingers closing on the
            object, bouncing off it) is the approach, not a drop.
    """

    hold_tolerance: float = 0.005  # [m]
    drop_distance: float = 0.03  # [m]
    lost_contact_time: float = 0.02  # [s]
    grasp_time: float = 0.1  # [s]

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "hold_tolerance", v.positive(self.hold_tolerance, "hold_tolerance", "m")
        )
        object.__setattr__(
            self, "drop_distance", v.positive(self.drop_distance, "drop_distance", "m")
        )
        object.__setattr__(
            self,
            "lost_contact_time",
            v.positive(self.lost_contact_time, "lost_contact_time", "s"),
        )
        object.__setattr__(self, "grasp_time", v.positive(self.grasp_time, "grasp_time", "s"))


@dataclass(frozen=True)
class GraspOutcome:
    """A verdict and the numbers it rests on.

    Attributes:
        verdict: hold, slip or drop.
        max_error: Largest distance of the object from its target [m].
        final_error: Distance at the last sample [m].
        max_descent: Largest fall below the target along gravity [m] (< 0:
            it stayed above).
        longest_no_contact: Longest time without any fingertip contact [s].
        diverged_at: When the engine diverged [s], or None.
        mean_normal_force: Mean over the samples of each fingertip's force
            along its contact normal, pressing the object [N] (N,).
    """

    verdict: Verdict
    max_error: float
    final_error: float
    max_descent: float
    longest_no_contact: float
    mean_normal_force: np.ndarray
    diverged_at: float | None = None

    def summary(self) -> str:
        """One line: the verdict and its numbers, in mm and N."""
        forces = ", ".join(f"{f:.3f}" for f in self.mean_normal_force)
        blew_up = "" if self.diverged_at is None else f" at {self.diverged_at:.3f} s"
        return (
            f"{self.verdict.value}{blew_up}: max error {1e3 * self.max_error:.2f} mm, final "
            f"{1e3 * self.final_error:.2f} mm, max descent {1e3 * self.max_descent:.2f} mm, "
            f"no contact {1e3 * self.longest_no_contact:.0f} ms, mean normal forces [{forces}] N"
        )


def longest_run(flags: np.ndarray | Sequence[bool]) -> int:
    """Length of the longest run of True in a 1-D boolean array."""
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def grasp_made(touching: np.ndarray, hold_time: float, dt: float) -> int:
    """The first sample after which a fingertip has touched for ``hold_time`` in a row (0: never).

    Args:
        touching: Whether any fingertip touches, per sample (K,).
        hold_time: How long the contact must last to count as a grasp [s].
        dt: Sample spacing [s].
    """
    need = max(1, math.ceil(hold_time / dt - 1e-9)) if dt > 0.0 else 1
    run = 0
    for k, flag in enumerate(touching):
        run = run + 1 if flag else 0
        if run >= need:
            return k - need + 1
    return 0


def judge(
    t: np.ndarray,
    position: np.ndarray,
    target: np.ndarray,
    depth: np.ndarray,
    normal_force: np.ndarray,
    gravity: np.ndarray,
    thresholds: VerdictThresholds | None = None,
    *,
    diverged_at: float | None = None,
) -> GraspOutcome:
    """The verdict of one run (see the module docstring).

    Args:
        t: Sample times (K,) [s], uniformly spaced.
        position: Object centre of mass (K, 3) [m].
        target: Its target (K, 3) [m].
        depth: Fingertip penetrations (K, N) [m] (> 0: touching).
        normal_force: Each fingertip's pressing force along its contact
            normal (K, N) [N].
        gravity: Gravity (3,) [m/s^2], hand base frame.
        thresholds: The limits (default :class:`VerdictThresholds`).
        diverged_at: When the engine diverged [s] (the record stops
            before), or None.

    Returns:
        The outcome.
    """
    th = thresholds or VerdictThresholds()
    offset = np.asarray(position, dtype=float).reshape(-1, 3) - np.asarray(target, dtype=float)
    error = np.linalg.norm(offset, axis=1)
    g = np.asarray(gravity, dtype=float)
    down = g / np.linalg.norm(g) if np.linalg.norm(g) > 0.0 else np.zeros(3)
    descent = offset @ down
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    touching = (np.asarray(depth) > 0.0).reshape(len(error), -1).any(axis=1)
    made = grasp_made(touching, th.grasp_time, dt)  # the approach is not a loss
    no_contact = longest_run(np.logical_not(touching[made:])) * dt
    n = len(error)
    max_error = float(error.max()) if n else math.nan
    max_descent = float(descent.max()) if n else math.nan
    if max_descent > th.drop_distance or no_contact >= th.lost_contact_time - 1e-12:
        verdict = Verdict.DROP
    elif diverged_at is not None:
        verdict = Verdict.DIVERGED
    elif max_error <= th.hold_tolerance:
        verdict = Verdict.HOLD
    else:
        verdict = Verdict.SLIP
    forces = np.asarray(normal_force, dtype=float)
    return GraspOutcome(
        verdict=verdict,
        max_error=max_error,
        final_error=float(error[-1]) if n else math.nan,
        max_descent=max_descent,
        longest_no_contact=no_contact,
        mean_normal_force=forces.mean(axis=0) if n else np.full(forces.shape[-1], math.nan),
        diverged_at=diverged_at,
    )


__all__ = ["GraspOutcome", "Verdict", "VerdictThresholds", "grasp_made", "judge", "longest_run"]
