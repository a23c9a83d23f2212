"""The validation layer: field and argument validators shared by the whole package.

Every validator names the field (or argument), the value and the valid range,
returns the value converted (a ``float``, a tuple, an array), and raises

* :class:`~multifinger.exceptions.SpecError` (the default) for the content of
  a specification, a scenario or a file: a dataclass field, a TOML key;
* :class:`~multifinger.exceptions.ArgumentError` when passed
  ``error=ArgumentError``: a public function called with a bad Python argument
  (API misuse), e.g. the metrics of :mod:`multifinger.metrics`;
* :class:`~multifinger.exceptions.ShapeError` for an array of the wrong shape
  where the shape is the whole story (:func:`finite_vector`).

``valid=`` replaces the default description of the valid values where a caller
has a more precise one. The physical ranges of a hand (:data:`LENGTH_RANGE`,
:data:`MASS_RANGE`, :data:`MAX_FINGERS`) live here too.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from multifinger.exceptions import ArgumentError, ShapeError, SpecError

#: The error classes a validator can raise: both take ``(field, value, valid)``.
ErrorClass = type[SpecError] | type[ArgumentError]


def number(
    value: Any,
    field: str,
    unit: str = "",
    *,
    valid: str | None = None,
    error: ErrorClass = SpecError,
) -> float:
    """Return ``value`` as a float, rejecting non-numbers, booleans and NaN/inf.

    Python and numpy numbers (and 0-d numeric arrays) are accepted; strings are not.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise error(field, value, valid or f"must be a number{_unit(unit)}")
    try:
        x = float(value)
    except OverflowError:  # an int too large for a float, e.g. 10**400 in TOML
        raise error(
            field,
            "<integer too large for a float>",
            valid or f"must be a finite number{_unit(unit)}",
        ) from None
    if not math.isfinite(x):
        raise error(field, value, valid or f"must be a finite number{_unit(unit)}")
    return x


def positive(
    value: Any,
    field: str,
    unit: str = "",
    *,
    valid: str | None = None,
    error: ErrorClass = SpecError,
) -> float:
    """Return ``value`` as a float that must be > 0."""
    x = number(value, field, unit, valid=valid, error=error)
    if x <= 0.0:
        raise error(field, value, valid or f"must be > 0{_unit(unit)}")
    return x


def non_negative(
    value: Any,
    field: str,
    unit: str = "",
    *,
    valid: str | None = None,
    error: ErrorClass = SpecError,
) -> float:
    """Return ``value`` as a float that must be >= 0."""
    x = number(value, field, unit, valid=valid, error=error)
    if x < 0.0:
        raise error(field, value, valid or f"must be >= 0{_unit(unit)}")
    return x


def in_range(
    value: Any,
    field: str,
    low: float,
    high: float,
    unit: str = "",
    *,
    valid: str | None = None,
    error: ErrorClass = SpecError,
) -> float:
    """Return ``value`` as a float in the closed interval [low, high]."""
    x = number(value, field, unit, valid=valid, error=error)
    if not low <= x <= high:
        raise error(field, value, valid or f"must be in [{low:g}, {high:g}]{_unit(unit)}")
    return x


def integer(
    value: Any,
    field: str,
    minimum: int | None = None,
    *,
    maximum: int | None = None,
    valid: str | None = None,
    error: ErrorClass = SpecError,
) -> int:
    """Return ``value`` as an int (not a bool, not a float) in [``minimum``, ``maximum``]."""
    if isinstance(value, np.integer):
        value = int(value)
    if (
        isinstance(value, bool)
        or not isinstance(value, int)
        or (minimum is not None and value < minimum)
        or (maximum is not None and value > maximum)
    ):
        if maximum is not None:
            bound = f" in [{minimum}, {maximum}]" if minimum is not None else f" <= {maximum}"
        else:
            bound = "" if minimum is None else f" >= {minimum}"
        raise error(field, value, valid or f"must be an integer{bound}")
    return value


def vector(
    value: Any,
    field: str,
    size: int,
    unit: str = "",
    *,
    valid: str | None = None,
    error: ErrorClass = SpecError,
) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``size`` finite floats (entries named ``field[i]``)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != size:
        raise error(field, value, valid or f"must be a list of {size} numbers{_unit(unit)}")
    return tuple(number(x, f"{field}[{i}]", unit, error=error) for i, x in enumerate(value))


def array(
    value: ArrayLike, field: str, *, valid: str | None = None, error: ErrorClass = SpecError
) -> NDArray[np.float64]:
    """Return ``value`` as a float array (any shape), or raise if it is not numeric."""
    if isinstance(value, (str, bytes)):
        raise error(field, value, valid or "an array of real numbers")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise error(field, value, valid or "an array of real numbers") from None


def finite_entries(
    arr: NDArray[np.float64],
    field: str,
    *,
    valid: str = "finite samples (no NaN or infinity)",
    error: ErrorClass = SpecError,
) -> NDArray[np.float64]:
    """Return ``arr`` if all its entries are finite, else name the first bad one.

    The error's field is ``field[i, j, ...]`` (``field`` for a 0-d array) and
    its value the offending entry.
    """
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        index = tuple(int(i) for i in bad[0])
        name_ = f"{field}[{', '.join(map(str, index))}]" if index else field
        raise error(name_, float(arr[index]), valid)
    return arr


def finite_vector(
    value: ArrayLike,
    field: str,
    size: int,
    *,
    valid: str = "finite numbers (no NaN or infinity)",
    error: ErrorClass = SpecError,
) -> NDArray[np.float64]:
    """Return ``value`` as a finite float array of shape ``(size,)``.

    Raises:
        ShapeError: If the array does not have shape ``(size,)``.
        SpecError: (or ``error``) If it is not numeric or holds a NaN or an
            infinity; the field is the whole vector, the value its entries.
    """
    arr = array(value, field, valid=f"a sequence of {size} real numbers", error=error)
    if arr.shape != (size,):
        raise ShapeError(field, arr.shape, (size,))
    if not np.all(np.isfinite(arr)):
        raise error(field, arr.tolist(), valid)
    return arr


def sample_times(t: ArrayLike, field: str = "t", *, error: ErrorClass = SpecError) -> NDArray:
    """Return ``t`` as a non-empty, finite, strictly increasing 1-D array [s]."""
    arr = array(t, field, error=error)
    if arr.ndim != 1 or arr.size == 0:
        raise error(field, f"shape {arr.shape}", "a non-empty 1-D array of sample times [s]")
    finite_entries(arr, field, error=error)
    steps = np.diff(arr)
    if np.any(steps <= 0.0):
        i = int(np.flatnonzero(steps <= 0.0)[0]) + 1
        raise error(
            f"{field}[{i}]",
            float(arr[i]),
            f"strictly increasing sample times [s]; {field}[{i - 1}] = {float(arr[i - 1])!r}",
        )
    return arr


def name(value: Any, field: str, *, error: ErrorClass = SpecError) -> str:
    """Return ``value`` as an identifier-like string usable in URDF names."""
    if not isinstance(value, str) or not value or not value.replace("_", "a").isalnum():
        raise error(field, value, "must be a non-empty string of letters, digits and underscores")
    return value


#: Physical range of a hand's lengths (phalanges, palm extents) [m]: 1 mm to 2 m.
LENGTH_RANGE = (1e-3, 2.0)
#: Physical range of a hand's link masses (phalanges, palm) [kg]: 1 mg to 100 kg.
MASS_RANGE = (1e-6, 100.0)
#: Physical range of a hand's radii (fingertip spheres, phalanx cylinders) [m]:
#: 0.1 mm to 10 cm (a fingertip contact's ``tip_radius`` has the same ceiling).
RADIUS_RANGE = (1e-4, 0.1)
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


def physical_radius(value: Any, field: str) -> float:
    """Return ``value`` as a radius > 0 inside :data:`RADIUS_RANGE` [m]."""
    x = positive(value, field, "m")
    low, high = RADIUS_RANGE
    if not low <= x <= high:
        raise SpecError(
            field, value, "must be in [0.1 mm, 10 cm], the physical range of a hand's radii [m]"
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
