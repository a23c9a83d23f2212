"""The search space: which impedance gains the GA tunes, within which bounds."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from multifinger.control import IMPEDANCE_GAIN_NAMES, ImpedanceGains
from multifinger.exceptions import SpecError

#: The paper's K_F1, K_F2 in [0, 50] (Section 3.3); K'_P, K'_V in [0, 50] is
#: our choice (the paper prints only the lower bounds, both 0).

DEFAULT_BOUNDS: dict[str, tuple[float, float]] = {
    "kf1": (0.0, 50.0),
    "kf2": (0.0, 50.0),
    "kp": (0.0, 50.0),
    "kv": (0.0, 50.0),
}

_VALID_NAMES = ", ".join(IMPEDANCE_GAIN_NAMES)


#: Largest upper bound a gain may have.
MAX_GAIN = 1e6


def _bound(name: str, value: object) -> tuple[float, float]:
    field = f"bounds.{name}"
    valid = f"must be (low, high): finite numbers with 0 <= low < high <= {MAX_GAIN:g}"
    try:
        low, high = value  # type: ignore[misc]
        low, high = float(low), float(high)
    except (TypeError, ValueError):
        raise SpecError(field, value, valid) from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise SpecError(field, value, valid)
    if low < 0.0:
        raise SpecError(field, value, f"{valid} (the gains are >= 0)")
    if not low < high:
        raise SpecError(field, value, f"{valid} (got low >= high)")
    if high > MAX_GAIN:
        raise SpecError(field, value, f"{valid} (larger gains only diverge at any useful dt)")
    return low, high


@dataclass(frozen=True)
class GainSpace:
    """Tuned gain names with their bounds; the other gains stay fixed.

    Attributes:
        names: Tuned gains, a subset of ``kf1, kf2, kp, kv`` in that order.
        lower: Lower bound per tuned gain.
        upper: Upper bound per tuned gain.
        fixed: All four gains of the scenario (the untuned ones are used).
    """

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    fixed: tuple[float, ...]

    @classmethod
    def create(
        cls,
        names: Iterable[str] | None = None,
        bounds: Mapping[str, object] | None = None,
        fixed: ImpedanceGains | None = None,
    ) -> GainSpace:
        """Validate a choice of gains and bounds.

        Args:
            names: Gains to tune (default all four).
            bounds: Name -> (low, high) overriding :data:`DEFAULT_BOUNDS`.
            fixed: Values of the gains not tuned (default all zero).

        Raises:
            SpecError: Naming ``gains`` (an unknown or repeated name, or none)
                or ``bounds.<name>`` (an unknown gain, a gain not tuned, or
                bounds that are not finite, negative, or with low >= high).
        """
        chosen = list(IMPEDANCE_GAIN_NAMES if names is None else names)
        if isinstance(names, str):
            chosen = [names]
        if not chosen:
            raise SpecError("gains", chosen, f"must name at least one of {_VALID_NAMES}")
        for name in chosen:
            if name not in IMPEDANCE_GAIN_NAMES:
                raise SpecError("gains", name, f"unknown gain; valid: {_VALID_NAMES}")
        if len(set(chosen)) != len(chosen):
            raise SpecError("gains", chosen, f"must not repeat a name; valid: {_VALID_NAMES}")
        ordered = tuple(n for n in IMPEDANCE_GAIN_NAMES if n in chosen)
        given = dict(bounds or {})
        for name in given:
            if name not in IMPEDANCE_GAIN_NAMES:
                raise SpecError(
                    f"bounds.{name}", given[name], f"unknown gain; valid: {_VALID_NAMES}"
                )
            if name not in ordered:
                raise SpecError(
                    f"bounds.{name}",
                    given[name],
                    f"is not tuned; tuned gains: {', '.join(ordered)}",
                )
        resolved = [_bound(n, given.get(n, DEFAULT_BOUNDS[n])) for n in ordered]
        base = fixed.as_dict() if fixed is not None else dict.fromkeys(IMPEDANCE_GAIN_NAMES, 0.0)
        return cls(
            names=ordered,
            lower=tuple(lo for lo, _ in resolved),
            upper=tuple(hi for _, hi in resolved),
            fixed=tuple(float(base[n]) for n in IMPEDANCE_GAIN_NAMES),
        )

    @property
    def n_var(self) -> int:
        """Number of tuned gains."""
        return len(self.names)

    @property
    def columns(self) -> list[int]:
        """Column of each tuned gain in the (P, 4) gains matrix."""
        return [IMPEDANCE_GAIN_NAMES.index(n) for n in self.names]

    def full(self, x: np.ndarray) -> np.ndarray:
        """(P, n_var) tuned values -> (P, 4) gains in IMPEDANCE_GAIN_NAMES order."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        out = np.tile(np.array(self.fixed), (len(x), 1))
        out[:, self.columns] = x
        return out

    def as_dict(self) -> dict[str, object]:
        """JSON form: tuned names with bounds, and the fixed values."""
        return {
            "tuned": {n: [lo, hi] for n, lo, hi in zip(self.names, self.lower, self.upper)},
            "fixed": {
                n: v for n, v in zip(IMPEDANCE_GAIN_NAMES, self.fixed) if n not in self.names
            },
        }


def gains_dict(row: np.ndarray) -> dict[str, float]:
    """(4,) gains -> name -> value."""
    return {n: float(x) for n, x in zip(IMPEDANCE_GAIN_NAMES, row)}


__all__ = ["DEFAULT_BOUNDS", "GainSpace", "gains_dict"]
