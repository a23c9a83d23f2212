"""Metrics of the joint torques: the largest applied, and how often the motors saturated."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from multifinger.simulation.result import SimulationResult


def torque_summary(result: SimulationResult, effort: Sequence[float] | None) -> dict[str, Any]:
    """The ``torque`` entry of a run's summary.

    Args:
        result: The run.
        effort: The motors' effort limits (n,) [N m], or None without limits.

    Returns:
        ``max_abs_Nm``: the largest applied torque magnitude [N m];
        ``saturated_fraction``: the share of (sample, joint) pairs whose
        commanded torque exceeded its limit (so the motor gave less);
        ``max_command_Nm``: the largest commanded magnitude; ``limited``:
        whether the run had limits.
    """
    applied = np.abs(result.tau)
    command = np.abs(result.tau if result.tau_command is None else result.tau_command)
    if effort is None:
        saturated = 0.0
    else:
        saturated = float(np.mean(command > np.asarray(effort, dtype=float) * (1 + 1e-12)))
    return {
        "limited": effort is not None,
        "max_abs_Nm": float(applied.max()),
        "max_command_Nm": float(command.max()),
        "saturated_fraction": saturated,
    }


__all__ = ["torque_summary"]
