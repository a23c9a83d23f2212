r"""The GA's fitness, eq. (75) of Section 3.3, with every quantity defined.

.. math::
    \mathrm{Error}_{tracking} = w_X \overline{|\Delta X_D|}
        + w_{\dot X} \overline{|\Delta\dot X_D|}
        + \sum_{j=1}^{3} \left(w_r t_{r_j} + w_s t_{s_j} + w_o d_{o_j}\right)

with the paper's weights :math:`w_X = w_{\dot X} = 0.05`,
:math:`w_r = w_s = w_o = 0.1`. The paper names the quantities but defines none
of them; ``docs/tuning.md`` gives the definitions this module implements:

* :math:`\Delta X_D = X_D - X - K_{F1} F` and
  :math:`\Delta\dot X_D = \dot X_D - \dot X - K_{F2} F` (eq. 56) of the tuned
  fingertip, with :math:`F` the *measured* force; their terms are the time
  averages (arithmetic mean over the uniformly spaced samples) of the
  Euclidean norm, in **mm** and **mm/s**.
* The "error signals" j are the joints of the tuned finger; each is scored on
  its response :math:`q_j(t)` from its start :math:`q_{0,j}` to its goal
  :math:`q^*_j`: 10-90 % rise time and 2 % settling time [s] (as
  :mod:`multifinger.metrics.step_response` defines and computes them),
  overshoot [%]. A level never reached, or a signal still outside the band
  at the last sample, is ``inf`` there (the metrics' one convention); the
  fitness maps it explicitly to the run duration :math:`T = t_{K-1} - t_0`.
* A joint with no step (:math:`|q^*_j - q_{0,j}| \le` :data:`HOLD_TOLERANCE`,
  e.g. Test 2's DIP joint, whose goal is its start angle) must *hold*: its
  scale is the finger's largest joint step :math:`S`; its rise time is 0,
  its overshoot :math:`100 \max_k |q_j - q^*_j| / S` and its settling time
  the time after which :math:`|q_j - q^*_j| \le 0.02 S` holds.
* Runs that diverge or whose gains break eq. (74) score a finite penalty
  (:mod:`~multifinger.tuning.fitness.penalties`) above every ordinary score
  the GA meets in practice, never NaN and never an exception.

:func:`score_series` scores P runs at once from their arrays; it is what the
serial evaluator uses (with P = 1) and what a batched simulator can call
directly. Each row is reduced on its own, so a run's score does not depend
on which batch it was scored in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from multifinger.exceptions import SpecError
from multifinger.metrics.step_response import (
    DEFAULT_SETTLING_BAND,
    overshoot_pct,
    rise_time,
    settling_time,
)
from multifinger.tuning.fitness.eq75_kernel import eq75_rows
from multifinger.tuning.fitness.fitness_function import FitnessFunction, Weights
from multifinger.tuning.fitness.penalties import divergence_penalty

if TYPE_CHECKING:
    from multifinger.scenarios import Scenario
    from multifinger.simulation import BatchResult, SimulationResult

#: A joint whose goal is within this of its start [rad] is a "hold" joint.
HOLD_TOLERANCE = 1.0e-9


@dataclass(frozen=True)
class FitnessWeights(Weights):
    r"""Weights of eq. (75) (the paper's values by default).

    Args:
        position: :math:`w_X`, per mm of mean :math:`|\Delta X_D|`.
        velocity: :math:`w_{\dot X}`, per mm/s of mean :math:`|\Delta\dot X_D|`.
        rise: :math:`w_r`, per second of each joint's rise time.
        settling: :math:`w_s`, per second of each joint's settling time.
        overshoot: :math:`w_o`, per percent of each joint's overshoot.
    """

    position: float = 0.05
    velocity: float = 0.05
    rise: float = 0.1
    settling: float = 0.1
    overshoot: float = 0.1


def joint_terms(
    t: np.ndarray, y: np.ndarray, start: np.ndarray, goal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rise time, settling time [s] and overshoot [%] of each joint response.

    Args:
        t: Sample times (K,) [s].
        y: Joint responses (P, K, m) [rad].
        start: Start angles (m,) [rad].
        goal: Goal angles (m,) [rad].

    Returns:
        Three (P, m) arrays; a never reached level or an unsettled signal
        scores the duration ``t[-1] - t[0]`` (see the module docstring).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        return _joint_terms(t, y, start, goal)


def joint_sizes(start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which joints step, and the size each one's band and overshoot are fractions of.

    Args:
        start: Start angles (m,) [rad].
        goal: Goal angles (m,) [rad].

    Returns:
        ``(moving, size)``, each (m,): a moving joint's size is its step
        ``|goal - start|``, a hold joint's the largest step :math:`S` [rad].

    Raises:
        SpecError: If no joint steps (``goal`` is the start).
    """
    step = goal - start
    moving = np.abs(step) > HOLD_TOLERANCE
    scale = float(np.max(np.abs(step))) if moving.any() else 0.0
    if scale == 0.0:
        raise SpecError("goal", goal.tolist(), "must differ from the start in some joint")
    return moving, np.where(moving, np.abs(step), scale)


def _joint_terms(
    t: np.ndarray, y: np.ndarray, start: np.ndarray, goal: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p_runs, k, m = y.shape
    duration = float(t[-1] - t[0])
    moving, size = joint_sizes(start, goal)
    # rows = (run, joint) pairs, one signal each (time on the last axis)
    rows = np.ascontiguousarray(y.transpose(0, 2, 1)).reshape(p_runs * m, k)
    start_r, goal_r = np.tile(start, p_runs), np.tile(goal, p_runs)
    moving_r = np.tile(moving, p_runs)
    size_r = np.tile(size, p_runs)
    # moving joints: the shared step-response metrics (never reached = inf)
    rise = np.zeros(p_runs * m)
    over = np.empty(p_runs * m)
    mv = rows[moving_r]
    rise[moving_r] = rise_time(t, mv, start_r[moving_r], goal_r[moving_r])
    over[moving_r] = overshoot_pct(mv, start_r[moving_r], goal_r[moving_r])
    # hold joints: excursions either way, scaled by the largest step S
    hold = ~moving_r
    peak = np.abs(rows[hold] - goal_r[hold][:, None]).max(axis=1)
    over[hold] = 100.0 * peak / size_r[hold]
    settle = settling_time(t, rows, start_r, goal_r, DEFAULT_SETTLING_BAND, scale=size_r)
    # the fitness scores "never reached" / "not settled" (inf) as the run duration
    rise = np.where(np.isfinite(rise), rise, duration)
    settle = np.where(np.isfinite(settle), settle, duration)
    shape = (p_runs, m)
    return rise.reshape(shape), settle.reshape(shape), over.reshape(shape)


def _row_norm_mean(a: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """Mean over K of the Euclidean norm of ``scale`` times (P, K, 3) rows.

    The norms are elementwise (the same operations for every row); each
    row's mean is reduced on its own, so a row's value does not depend on
    the others in the batch.
    """
    b = a * scale
    b *= b
    norms = np.sqrt(b.sum(axis=2))
    return np.array([np.mean(row) for row in norms])


def score_series(
    t: np.ndarray,
    q: np.ndarray,
    q0: np.ndarray,
    q_goal: np.ndarray,
    finger_slice: slice,
    dX: np.ndarray,
    dXdot: np.ndarray,
    diverged: np.ndarray,
    weights: FitnessWeights | None = None,
    *,
    diverged_at: np.ndarray | None = None,
) -> np.ndarray:
    r"""Eq. (75) of P runs from their time series.

    Args:
        t: Sample times (K,) [s], uniformly spaced.
        q: Joint positions (P, K, n) [rad].
        q0: Start angles (n,) [rad].
        q_goal: Goal angles (n,) [rad] (the reference's final value).
        finger_slice: The tuned finger's joints in ``q`` (its 3 error signals).
        dX: :math:`\Delta X_D` of the tuned fingertip (P, K, 3) [m].
        dXdot: :math:`\Delta\dot X_D` (P, K, 3) [m/s].
        diverged: (P,) True for runs that diverged; their arrays are ignored.
        weights: Eq. (75)'s weights (default the paper's).
        diverged_at: Optional (P,) divergence times [s] for the penalty
            (unknown: the run counts as diverged at t[0]).

    Returns:
        (P,) fitness; diverged or non-finite rows get
        :func:`~multifinger.tuning.fitness.penalties.divergence_penalty` (a row
        with non-finite samples diverged at
        its first such sample).
    """
    w = weights if weights is not None else FitnessWeights()
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    d_x = np.asarray(dX, dtype=float)
    d_v = np.asarray(dXdot, dtype=float)
    p_runs = q.shape[0]
    bad = np.array(diverged, dtype=bool).reshape(p_runs).copy()
    when = (
        np.full(p_runs, np.nan)
        if diverged_at is None
        else np.array(diverged_at, dtype=float).reshape(p_runs)
    )
    finite_k = np.isfinite(q).all(axis=2) & np.isfinite(d_x).all(axis=2) & np.isfinite(d_v).all(2)
    nonfinite = ~finite_k.all(axis=1) & ~bad
    if nonfinite.any():
        first = (~finite_k[nonfinite]).argmax(axis=1)
        when[nonfinite] = t[first]
        bad |= nonfinite
    duration = float(t[-1] - t[0])
    out = np.empty(p_runs)
    if bad.any():
        out[bad] = divergence_penalty(when[bad], duration)
    good = ~bad
    if good.any():
        qf = q[:, :, finger_slice][good]
        start = np.asarray(q0, float)[finger_slice]
        goal = np.asarray(q_goal, float)[finger_slice]
        rise, settle, over = joint_terms(t, qf, start, goal)
        pos = _row_norm_mean(d_x[good], 1e3)
        vel = _row_norm_mean(d_v[good], 1e3)
        out[good] = (
            w.position * pos
            + w.velocity * vel
            + w.rise * rise.sum(axis=1)
            + w.settling * settle.sum(axis=1)
            + w.overshoot * over.sum(axis=1)
        )
    return out


def fitness_terms(
    t: np.ndarray,
    q: np.ndarray,
    q0: np.ndarray,
    q_goal: np.ndarray,
    finger_slice: slice,
    dX: np.ndarray,
    dXdot: np.ndarray,
) -> dict[str, object]:
    """The unweighted terms of eq. (75) for one run (K, n) / (K, 3), for reports.

    Returns:
        ``position_mm`` and ``velocity_mm_s`` (time-averaged norms), and per
        joint of the finger ``rise_s``, ``settling_s``, ``overshoot_pct``.
    """
    rise, settle, over = joint_terms(
        np.asarray(t, float),
        np.asarray(q, float)[None][:, :, finger_slice],
        np.asarray(q0, float)[finger_slice],
        np.asarray(q_goal, float)[finger_slice],
    )
    return {
        "position_mm": float(_row_norm_mean(np.asarray(dX, float)[None], 1e3)[0]),
        "velocity_mm_s": float(_row_norm_mean(np.asarray(dXdot, float)[None], 1e3)[0]),
        "rise_s": rise[0].tolist(),
        "settling_s": settle[0].tolist(),
        "overshoot_pct": over[0].tolist(),
    }


class Eq75Fitness(FitnessFunction):
    r"""The paper's eq. (75) as a registered fitness (``--fitness eq75``, the default).

    It scores a scenario's first fingertip target (:func:`~multifinger.tuning.tuning_target`)
    with :func:`score_series`; the gains :math:`K_{F1}, K_{F2}` that enter
    :math:`\Delta X_D, \Delta\dot X_D` are the scenario's impedance gains.

    Args:
        weights: :class:`FitnessWeights` (default the paper's) or a mapping.
    """

    name = "eq75"
    weights_type = FitnessWeights
    label = "fitness, eq. (75)"
    weights: FitnessWeights

    def check(self, scenario: Scenario) -> None:
        """Raise SpecError naming ``reference.type`` without a fingertip target."""
        from multifinger.tuning.evaluate import tuning_target

        tuning_target(scenario)

    def terms(self, scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
        """:func:`fitness_terms` of the run's tuned fingertip (unweighted)."""
        from multifinger.tuning.evaluate import cached_target, run_deviations

        tg = cached_target(scenario)
        d_x, d_v = run_deviations(result, scenario.impedance, tg)
        return fitness_terms(result.t, result.q, tg.q0, tg.q_goal, tg.finger_slice, d_x, d_v)

    def score(self, scenario: Scenario, result: SimulationResult) -> float:
        """Eq. (75) of one run (:func:`~multifinger.tuning.score_run`)."""
        from multifinger.tuning.evaluate import cached_target, score_run

        target = cached_target(scenario)
        return score_run(result, scenario.impedance, scenario, self.weights, target=target)

    def batchable(self, scenario: Scenario) -> bool:
        """True: eq. (75) scores lockstep runs from their arrays."""
        return True

    def score_batch(self, scenario: Scenario, batch: BatchResult, gains: np.ndarray) -> np.ndarray:
        """Eq. (75) of the lockstep runs in one compiled pass.

        (:func:`~multifinger.tuning.fitness.eq75_kernel.eq75_rows`.)

        The same numbers as :func:`score_series` of the runs' arrays (to
        rounding); diverged rows score :func:`~multifinger.tuning.fitness.divergence_penalty`.
        """
        from multifinger.tuning.evaluate import cached_target

        target = cached_target(scenario)
        tip, joints = target.tip_index, target.finger_slice
        start = np.asarray(target.q0, float)[joints]
        goal = np.asarray(target.q_goal, float)[joints]
        moving, size = joint_sizes(start, goal)
        w = self.weights
        weights = np.array([w.position, w.velocity, w.rise, w.settling, w.overshoot])
        p_runs = len(gains)
        out, bad_time = np.empty(p_runs), np.empty(p_runs)
        eq75_rows(
            batch.t,
            batch.q,
            joints.start,
            start,
            goal,
            moving,
            size,
            batch.tip_ref[:, tip],
            batch.tip_positions[:, :, tip],
            batch.tip_vel_ref[:, tip],
            batch.tip_velocities[:, :, tip],
            batch.measured_force[:, :, tip],
            np.ascontiguousarray(gains[:, :2], dtype=float),
            np.asarray(batch.diverged, dtype=bool),
            weights,
            out,
            bad_time,
        )
        # as score_series: diverged rows at an unknown time, non-finite ones at their first
        duration = float(batch.t[-1] - batch.t[0])
        diverged = np.asarray(batch.diverged, dtype=bool)
        out[diverged] = divergence_penalty(np.full(diverged.sum(), np.nan), duration)
        broken = ~np.isnan(bad_time)
        out[broken] = divergence_penalty(bad_time[broken], duration)
        return out


__all__ = [
    "HOLD_TOLERANCE",
    "Eq75Fitness",
    "FitnessWeights",
    "fitness_terms",
    "joint_sizes",
    "joint_terms",
    "score_series",
]
