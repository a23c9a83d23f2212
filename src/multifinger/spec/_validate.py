"""Field validators shared by the specification dataclasses.

Each validator raises :class:`~multifinger.exceptions.SpecError` naming the
field, the value and the valid range, and returns the value as a ``float``.
"""

from __future__ import annotations

import math
from typing import Any

from multifinger.exceptions import SpecError


def number(value: Any, field: str, unit: str = "") -> float:
    """Return ``value`` as a float, rejecting non-numbers, booleans and NaN/inf."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            import numpy as np

            if isinstance(value, np.generic) and np.issubdtype(type(value), np.number):
                value = float(value)
            else:
                raise TypeError
        except TypeError:
            raise SpecError(field, value, f"must be a number{_unit(unit)}") from None
    try:
        value = float(value)
    except OverflowError:  # an int too large for a float, e.g. 10**400 in TOML
        raise SpecError(
            field, "<integer too large for a float>", f"must be a finite number{_unit(unit)}"
        ) from None
    if not math.isfinite(value):
        raise SpecError(field, value, f"must be a finite number{_unit(unit)}")
    return value


def positive(value: Any, field: str, unit: str = "") -> float:
    """Return ``value`` as a float that must be > 0."""
    x = number(value, field, unit)
    if x <= 0.0:
        raise SpecError(field, value, f"must be > 0{_unit(unit)}")
    return x


def non_negative(value: Any, field: str, unit: str = "") -> float:
    """Return ``value`` as a float that must be >= 0."""
    x = number(value, field, unit)
    if x < 0.0:
        raise SpecError(field, value, f"must be >= 0{_unit(unit)}")
    return x


def in_range(value: Any, field: str, low: float, high: float, unit: str = "") -> float:
    """Return ``value`` as a float in the closed interval [low, high]."""
    x = number(value, field, unit)
    if not low <= x <= high:
        raise SpecError(field, value, f"must be in [{low:g}, {high:g}]{_unit(unit)}")
    return x


def vector(value: Any, field: str, size: int, unit: str = "") -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``size`` finite floats."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != size:
        raise SpecError(field, value, f"must be a list of {size} numbers{_unit(unit)}")
    return tuple(number(v, f"{field}[{i}]", unit) for i, v in enumerate(value))


def name(value: Any, field: str) -> str:
    """Return ``value`` as an identifier-like string usable in URDF names."""
    if not isinstance(value, str) or not value or not value.replace("_", "a").isalnum():
        raise SpecError(
            field, value, "must be a non-empty string of letters, digits and underscores"
        )
    return value


#: Physical range of a hand's lengths (phalanges, palm extents) [m]: 1 mm to 2 m.
LENGTH_RANGE = (1e-3, 2.0)
#: Physical range of a hand's link masses (phalanges, palm) [kg]: 1 mg to 100 kg.
MASS_RANGE = (1e-6, 100.0)
#: Largest number of fingers of a hand: 100 (300 joints). Larger hands are
#: refused up front rather than exhausting memory while being built.
MAX_FINGERS = 100


def physical_length(value: Any, field: str) -> float:
    """Return ``value`` as a length > 0 inside :data:`LENGTH_RANGE` [m]."""
    x = positive(value, field, "m")
    low, high = LENGTH_RANGE
    if not low <= x <= high:
        raise SpecError(
            field, value, "must be in [1 mm, 2 m], the physical range of a hand's lengths [m]"
        )
    return x


def physical_mass(value: Any, field: str) -> float:
    """Return ``value`` as a mass > 0 inside :data:`MASS_RANGE` [kg]."""
    x = positive(value, field, "kg")
    low, high = MASS_RANGE
    if not low <= x <= high:
        raise SpecError(
            field, value, "must be in [1 mg, 100 kg], the physical range of a hand's masses [kg]"
        )
    return x


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""
