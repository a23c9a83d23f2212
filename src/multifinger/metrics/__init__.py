"""Metrics of the paper's controller tests, with explicit definitions.

The paper reports its results without defining its metrics; these modules fix
them. :mod:`~multifinger.metrics.step_response` covers Test 1 (joint step and
tracking: rise and settling time, overshoot, steady-state error) and
:mod:`~multifinger.metrics.grasp` Test 2 (fingertip approach: final position
error, contact time and speed, force overshoot, deviations). Units are SI;
a quantity that does not exist ("never reached") is ``math.inf``, never NaN
and never a stand-in number; :func:`json_safe` writes it as ``null``. The
step-response metrics are vectorised over leading axes (time last).
"""

from __future__ import annotations

from multifinger.metrics.grasp import (
    FORCE_ATOL,
    MIN_DISTANCE,
    contact_speed,
    contact_time,
    force_overshoot_pct,
    max_abs_error,
    max_deviation,
    position_error_pct,
    velocity_error_pct,
)
from multifinger.metrics.step_response import (
    DEFAULT_RISE_HIGH,
    DEFAULT_RISE_LOW,
    DEFAULT_SETTLING_BAND,
    DEFAULT_STEADY_STATE_WINDOW,
    StepMetrics,
    json_safe,
    overshoot_pct,
    rise_time,
    settling_time,
    steady_state_error,
    step_metrics,
    step_metrics_per_channel,
)

__all__ = [
    "DEFAULT_RISE_HIGH",
    "DEFAULT_RISE_LOW",
    "DEFAULT_SETTLING_BAND",
    "DEFAULT_STEADY_STATE_WINDOW",
    "FORCE_ATOL",
    "MIN_DISTANCE",
    "StepMetrics",
    "contact_speed",
    "contact_time",
    "force_overshoot_pct",
    "json_safe",
    "max_abs_error",
    "max_deviation",
    "overshoot_pct",
    "position_error_pct",
    "rise_time",
    "settling_time",
    "steady_state_error",
    "step_metrics",
    "step_metrics_per_channel",
    "velocity_error_pct",
]
