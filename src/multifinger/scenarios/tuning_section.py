"""The ``[tuning]`` section of a scenario: its declared gain set and tuning defaults.

::

    [tuning]
    fitness = "grasp"             # a registered fitness (default "eq75")
    robustness_set = "object"     # optional: average over a named set of faults
    duration = 1.5                # optional: simulated time per evaluation [s]
    [tuning.gains]                # dotted scenario fields = [low, high]
    grasp.kp = [50.0, 2000.0]     # [1/s^2]
    grasp.min_normal_force = [0.1, 3.0]   # [N]
    [tuning.weights]              # optional: weights of that fitness
    slip = 2.0

The section only holds the declaration; what the names mean (which fields
exist, which fitness and sets are registered) is checked against the
scenario when it is loaded (:func:`multifinger.tuning.check_tuning_section`).
See ``docs/tuning.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from multifinger import validation as v
from multifinger.exceptions import SpecError


def _flatten(table: Any, path: str, prefix: str = "") -> list[tuple[str, Any]]:
    """``{"grasp": {"kp": [1, 2]}, "impedance.kv": [0, 1]}`` -> dotted key, value pairs."""
    if not isinstance(table, dict):
        raise SpecError(path, table, "must be a table of dotted scenario fields = [low, high]")
    out: list[tuple[str, Any]] = []
    for key, value in table.items():
        dotted = f"{prefix}.{key}" if prefix else key
        if isinstance(value, dict):
            out.extend(_flatten(value, path, dotted))
        else:
            out.append((dotted, value))
    return out


def _bounds(key: str, value: Any, path: str) -> tuple[str, float, float]:
    field = f"{path}.{key}"
    valid = "must be [low, high]: two finite numbers with low < high"
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise SpecError(field, value, valid)
    low, high = (v.number(x, field) for x in value)
    if not (math.isfinite(low) and math.isfinite(high)) or not low < high:
        raise SpecError(field, list(value), valid)
    return key, low, high


def _gain_rows(table: Any, path: str) -> tuple[tuple[str, float, float], ...]:
    """``(dotted field, low, high)`` rows of a (possibly nested) table of bounds."""
    return tuple(_bounds(k, b, path) for k, b in _flatten(table, path))


def _weight_rows(data: Any, path: str) -> tuple[tuple[str, float], ...]:
    """``(name, value)`` rows of a table of weights, or of such pairs."""
    if isinstance(data, dict):
        items = list(data.items())
    elif isinstance(data, (list, tuple)) and all(
        isinstance(x, (list, tuple)) and len(x) == 2 for x in data
    ):
        items = list(data)
    else:
        raise SpecError(path, data, "must be a table of weight name = value")
    return tuple((str(k), v.number(w, f"{path}.{k}")) for k, w in items)


@dataclass(frozen=True)
class TuningSpec:
    """What ``multifinger tune`` tunes in this scenario, and how, unless told otherwise.

    Args:
        gains: The gain set: ``(dotted field, low, high)`` per tuned field, in
            declaration order (bounds in the field's unit).
        fitness: Name of a registered fitness (``eq75``, ``contact-safety``,
            ``grasp``).
        weights: ``(name, value)`` weights of that fitness (the others keep
            their defaults).
        robustness_set: Name of a built-in robustness set to average over, or None.
        duration: Simulated time per evaluation [s] (default the scenario's).
    """

    gains: tuple[tuple[str, float, float], ...] = ()
    fitness: str = "eq75"
    weights: tuple[tuple[str, float], ...] = ()
    robustness_set: str | None = None
    duration: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.gains, dict):  # {"grasp.kp": [lo, hi]} or nested tables
            rows = list(_gain_rows(self.gains, "gains"))
        else:
            rows = []
            for i, row in enumerate(self.gains):
                if not isinstance(row, (list, tuple)) or len(row) != 3:
                    raise SpecError(f"gains[{i}]", row, "must be (dotted field, low, high)")
                rows.append(_bounds(str(row[0]), row[1:], "gains"))
        object.__setattr__(self, "gains", tuple(rows))
        keys = [k for k, _, _ in self.gains]
        repeated = sorted({k for k in keys if keys.count(k) > 1})
        if repeated:
            raise SpecError(f"gains.{repeated[0]}", repeated[0], "is declared twice")
        if not isinstance(self.fitness, str) or not self.fitness:
            raise SpecError("fitness", self.fitness, "must be the name of a fitness, e.g. eq75")
        object.__setattr__(self, "weights", _weight_rows(self.weights, "weights"))
        if self.robustness_set is not None and not isinstance(self.robustness_set, str):
            raise SpecError(
                "robustness_set", self.robustness_set, "must be the name of a robustness set"
            )
        if self.duration is not None:
            object.__setattr__(
                self, "duration", v.in_range(self.duration, "duration", 0.0, 1e4, "s")
            )
            if self.duration <= 0.0:
                raise SpecError("duration", self.duration, "must be > 0 [s]")

    @staticmethod
    def toml_fields() -> dict[str, Any]:
        """Builders of the nested fields (``[tuning.gains]`` may nest: ``grasp.kp = [...]``)."""
        return {"gains": _gain_rows, "weights": _weight_rows}

    def bounds(self) -> dict[str, tuple[float, float]]:
        """Declared field -> (low, high)."""
        return {k: (lo, hi) for k, lo, hi in self.gains}


__all__ = ["TuningSpec"]
