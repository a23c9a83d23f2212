r"""Eq. (75) of P lockstep runs in one compiled pass over their logs (the GA's scoring).

:func:`~multifinger.tuning.fitness.eq75.score_series` is the definition: numpy
over the step-response metrics of :mod:`multifinger.metrics.step_response`.
Scoring a GA chunk that way takes some twenty array passes over every run's
samples (about 1.5 ms per run of Test 2, 15 % of the GA's time);
:func:`eq75_rows` reads each sample once and keeps what the terms need: the
running sums of :math:`|\Delta X_D|`, :math:`|\Delta\dot X_D|`, the first
samples at or past 10 % and 90 % of each joint's step, its peak excursion
and its last sample outside the 2 % band. The interpolation rules are those
of the metrics module, operation for operation, so the two agree to
rounding (``tests/test_tuning.py`` holds them to 1e-12 on random series and
on simulated ones).
"""

from __future__ import annotations

import math

import numpy as np

from multifinger.jit import jit
from multifinger.metrics.step_response import (
    DEFAULT_RISE_HIGH,
    DEFAULT_RISE_LOW,
    DEFAULT_SETTLING_BAND,
)


@jit
def _crossing(t: np.ndarray, k: int, s0: float, s1: float, level: float) -> float:
    """Instant the progress crosses ``level`` between samples k-1 and k (``t[0]`` at k = 0)."""
    if k == 0:
        return t[0]
    fraction = (level - s0) / (s1 - s0)
    return t[k - 1] + fraction * (t[k] - t[k - 1])


@jit
def eq75_rows(
    t: np.ndarray,
    q: np.ndarray,
    j0: int,
    start: np.ndarray,
    goal: np.ndarray,
    moving: np.ndarray,
    size: np.ndarray,
    x_ref: np.ndarray,
    x: np.ndarray,
    v_ref: np.ndarray,
    xv: np.ndarray,
    force: np.ndarray,
    kf: np.ndarray,
    skip: np.ndarray,
    weights: np.ndarray,
    out: np.ndarray,
    bad_time: np.ndarray,
) -> None:  # pragma: no cover - compiled
    r"""Eq. (75) of each run from its samples, or the time of its first non-finite sample.

    Args:
        t: Sample times (K,) [s].
        q: Joint positions (P, K, n) [rad] (any strides).
        j0: First joint of the tuned finger in q; its m = ``len(start)``
            joints are the error signals.
        start: Their start angles (m,) [rad].
        goal: Their goals (m,) [rad].
        moving: Which joints step (m,); the others hold their goal.
        size: What each joint's band and overshoot are fractions of (m,)
            [rad]: its step if moving, the finger's largest step :math:`S`
            if holding.
        x_ref: Desired fingertip positions (K, 3) [m].
        x: Fingertip positions (P, K, 3) [m].
        v_ref: Desired fingertip velocities (K, 3) [m/s].
        xv: Fingertip velocities (P, K, 3) [m/s].
        force: Measured forces (P, K, 3) [N].
        kf: :math:`K_{F1}, K_{F2}` of each run (P, 2).
        skip: Runs not to score (P,) (diverged: scored by the caller).
        weights: :math:`w_X, w_{\dot X}, w_r, w_s, w_o` (5,).
        out: Eq. (75) of each scored run (P,), written.
        bad_time: Time of the first sample where q, :math:`\Delta X_D` or
            :math:`\Delta\dot X_D` is not finite (P,), NaN if none (then
            ``out`` is meaningful), written.
    """
    n_runs, k_count, n = q.shape
    m = start.shape[0]
    duration = t[k_count - 1] - t[0]
    step = goal - start
    hit_lo = np.empty(m, dtype=np.int64)
    hit_hi = np.empty(m, dtype=np.int64)
    last_out = np.empty(m, dtype=np.int64)
    peak = np.empty(m)
    for p in range(n_runs):
        out[p] = math.nan
        bad_time[p] = math.nan
        if skip[p]:
            continue
        k1, k2 = kf[p, 0], kf[p, 1]
        sum_x = 0.0
        sum_v = 0.0
        for j in range(m):
            hit_lo[j] = -1
            hit_hi[j] = -1
            last_out[j] = -1
            peak[j] = -math.inf
        for k in range(k_count):
            finite = True
            for i in range(n):
                if not math.isfinite(q[p, k, i]):
                    finite = False
            nx = 0.0
            nv = 0.0
            for c in range(3):
                dx = (x_ref[k, c] - x[p, k, c]) - k1 * force[p, k, c]
                dv = (v_ref[k, c] - xv[p, k, c]) - k2 * force[p, k, c]
                if not (math.isfinite(dx) and math.isfinite(dv)):
                    finite = False
                bx = dx * 1.0e3
                bv = dv * 1.0e3
                nx += bx * bx
                nv += bv * bv
            if not finite:
                bad_time[p] = t[k]
                break
            sum_x += math.sqrt(nx)
            sum_v += math.sqrt(nv)
            for j in range(m):
                y = q[p, k, j0 + j]
                if moving[j]:
                    progress = (y - start[j]) / step[j]
                    if hit_lo[j] < 0 and progress >= DEFAULT_RISE_LOW:
                        hit_lo[j] = k
                    if hit_hi[j] < 0 and progress >= DEFAULT_RISE_HIGH:
                        hit_hi[j] = k
                    excess = (y - goal[j]) * (1.0 if step[j] > 0.0 else -1.0)
                else:
                    excess = abs(y - goal[j])
                if excess > peak[j]:
                    peak[j] = excess
                if abs(y - goal[j]) > DEFAULT_SETTLING_BAND * size[j]:
                    last_out[j] = k
        if not math.isnan(bad_time[p]):
            continue
        rise_sum = 0.0
        settle_sum = 0.0
        over_sum = 0.0
        for j in range(m):
            rise = 0.0
            if moving[j]:
                if hit_hi[j] < 0:
                    rise = duration
                else:  # reaching 90 % means 10 % was reached too
                    lo, hi = hit_lo[j], hit_hi[j]
                    s = (q[p, lo - 1 if lo > 0 else 0, j0 + j] - start[j]) / step[j]
                    s1 = (q[p, lo, j0 + j] - start[j]) / step[j]
                    t_lo = _crossing(t, lo, s, s1, DEFAULT_RISE_LOW)
                    s = (q[p, hi - 1 if hi > 0 else 0, j0 + j] - start[j]) / step[j]
                    s1 = (q[p, hi, j0 + j] - start[j]) / step[j]
                    t_hi = _crossing(t, hi, s, s1, DEFAULT_RISE_HIGH)
                    rise = t_hi - t_lo
                over = 100.0 * max(peak[j], 0.0) / abs(step[j])
            else:
                over = 100.0 * peak[j] / size[j]
            last = last_out[j]
            if last < 0:
                settle = 0.0
            elif last == k_count - 1:
                settle = duration
            else:
                tol = DEFAULT_SETTLING_BAND * size[j]
                yj = q[p, last, j0 + j]
                yj1 = q[p, last + 1, j0 + j]
                edge = goal[j] + math.copysign(tol, yj - goal[j])
                fraction = (yj - edge) / (yj - yj1)
                settle = t[last] + fraction * (t[last + 1] - t[last]) - t[0]
            rise_sum += rise
            settle_sum += settle
            over_sum += over
        out[p] = (
            weights[0] * (sum_x / k_count)
            + weights[1] * (sum_v / k_count)
            + weights[2] * rise_sum
            + weights[3] * settle_sum
            + weights[4] * over_sum
        )


__all__ = ["eq75_rows"]
