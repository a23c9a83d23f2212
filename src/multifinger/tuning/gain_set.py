"""The gain set: which scenario fields the GA tunes, within which bounds.

A gain set names **dotted scenario fields** (``grasp.kp``,
``grasp.max_normal_force``, ``impedance.kv``, any real-valued field a
robustness campaign could vary, see :mod:`multifinger.scenarios.field_paths`)
with a ``(low, high)`` box each. The impedance gains may be written by
their short names ``kf1, kf2, kp, kv`` (so ``kp`` is always
``impedance.kp``, as in every earlier version of ``multifinger tune``); any
other name without a dot is an alias of the one field of that name
(``max_normal_force`` -> ``grasp.max_normal_force``).

Where a gain set comes from, first match wins: the ``gains`` argument
(``--gains``), the scenario's ``[tuning.gains]``, else the four impedance
gains. Bounds: the ``bounds`` argument (``--bound``), the scenario's
``[tuning.gains]``, :data:`~multifinger.tuning.space.DEFAULT_BOUNDS` for the
impedance gains; any other field must be given bounds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from multifinger.control import IMPEDANCE_GAIN_NAMES
from multifinger.exceptions import FieldPathError, SpecError
from multifinger.scenarios import Scenario
from multifinger.scenarios.field_paths import get_path, numeric_field, resolve_key, set_path
from multifinger.tuning.space import DEFAULT_BOUNDS, GainSpace, _bound

#: Prefix of the impedance gains' dotted paths.
IMPEDANCE = "impedance."
_SHORT = ", ".join(IMPEDANCE_GAIN_NAMES)


def canonical_key(scenario: Scenario, name: object, field: str) -> str:
    """The dotted path of a gain name (a short impedance name, a path or an alias).

    Raises:
        SpecError: Naming ``field`` for a name that is no real-valued field
            of the scenario (the message lists what is valid).
    """
    if not isinstance(name, str) or not name.strip():
        raise SpecError(field, name, "must be a gain name such as kp or grasp.kp")
    text = name.strip()
    if text in IMPEDANCE_GAIN_NAMES:
        return IMPEDANCE + text
    try:
        key = resolve_key(scenario, text)
    except FieldPathError as e:
        listed = f" ({', '.join(e.valid_fields[:12])}, ...)" if e.valid_fields else ""
        raise SpecError(
            field,
            text,
            f"{e.reason}{listed}: give {_SHORT} (the impedance gains) or a dotted scenario "
            "field such as grasp.kp",
        ) from None
    try:
        kind = numeric_field(scenario, key)
    except FieldPathError as e:
        raise SpecError(field, text, e.reason) from None
    if kind is not float:
        raise SpecError(
            field, text, f"{key} holds an integer: only real-valued fields can be tuned"
        )
    return key


def short_name(key: str) -> str:
    """``impedance.kp`` -> ``kp``; any other key as it is."""
    return key[len(IMPEDANCE) :] if key.startswith(IMPEDANCE) else key


@dataclass(frozen=True)
class GainSet:
    """Tuned scenario fields with their bounds; everything else stays at the scenario's values.

    Build it with :meth:`create`, which checks every name and bound against
    the scenario.

    Attributes:
        keys: Canonical dotted paths, in the order given (impedance gains as
            ``impedance.kf1`` ...).
        lower: Lower bound per key [the field's unit].
        upper: Upper bound per key.
    """

    keys: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @classmethod
    def create(
        cls,
        scenario: Scenario,
        gains: Iterable[str] | str | None = None,
        bounds: Mapping[str, Any] | None = None,
    ) -> GainSet:
        """Resolve and check a gain set against ``scenario`` (module docstring).

        Args:
            scenario: The scenario tuned (its ``[tuning.gains]``, if any, are
                the defaults).
            gains: Names to tune (short impedance names, dotted paths, aliases).
            bounds: Name -> ``(low, high)``, overriding the declared/default bounds.

        Raises:
            SpecError: Naming ``gains`` (an unknown, non-real or repeated
                name, or none), ``bounds.<name>`` (bounds of a gain not
                tuned, not finite, low >= high, or an end the scenario
                refuses) or ``tuning.gains.<name>`` (the same, declared in
                the scenario).
        """
        declared = scenario.tuning.bounds() if scenario.tuning is not None else {}
        declared_keys = {canonical_key(scenario, k, f"tuning.gains.{k}"): k for k in declared}
        if gains is None:
            names = list(declared) if declared else list(IMPEDANCE_GAIN_NAMES)
            source = "tuning.gains" if declared else "gains"
        else:
            names = [gains] if isinstance(gains, str) else list(gains)
            source = "gains"
        if not names:
            raise SpecError(
                "gains", names, f"must name at least one gain ({_SHORT}, grasp.kp, ...)"
            )
        keys = []
        for name in names:
            field = f"tuning.gains.{name}" if source == "tuning.gains" else "gains"
            keys.append(canonical_key(scenario, name, field))
        repeated = sorted({k for k in keys if keys.count(k) > 1})
        if repeated:
            raise SpecError("gains", names, f"must not name {repeated[0]} twice")
        given: dict[str, tuple[str, Any]] = {}
        for name, value in (bounds or {}).items():
            key = canonical_key(scenario, name, f"bounds.{name}")
            if key not in keys:
                raise SpecError(
                    f"bounds.{name}",
                    value,
                    f"is not tuned; tuned gains: {', '.join(short_name(k) for k in keys)}",
                )
            given[key] = (name, value)
        lower, upper = [], []
        for key in keys:
            if key in given:
                name, value = given[key]
                field = f"bounds.{name}"
            elif key in declared_keys:
                value = declared[declared_keys[key]]
                field = f"tuning.gains.{declared_keys[key]}"
            elif key.startswith(IMPEDANCE):
                value, field = DEFAULT_BOUNDS[short_name(key)], f"bounds.{short_name(key)}"
            else:
                raise SpecError(
                    f"bounds.{key}",
                    "<missing>",
                    f"{key} has no default bounds: give --bound {key}=LOW:HIGH (Python: "
                    f"bounds={{'{key}': (low, high)}}) or declare it in [tuning.gains]",
                )
            lo, hi = _check_bounds(scenario, key, value, field)
            lower.append(lo)
            upper.append(hi)
        return cls(tuple(keys), tuple(lower), tuple(upper))

    @property
    def n_var(self) -> int:
        """Number of tuned fields."""
        return len(self.keys)

    @property
    def names(self) -> tuple[str, ...]:
        """The keys with the impedance gains by their short names (as in reports)."""
        return tuple(short_name(k) for k in self.keys)

    @property
    def impedance_only(self) -> bool:
        """Whether every tuned field is an impedance gain (the lockstep simulator's case)."""
        return all(k.startswith(IMPEDANCE) for k in self.keys)

    @property
    def tunes_impedance(self) -> bool:
        """Whether some tuned field is an impedance gain."""
        return any(k.startswith(IMPEDANCE) for k in self.keys)

    def impedance_rows(self, x: np.ndarray, scenario: Scenario) -> np.ndarray:
        """(P, n_var) values -> (P, 4) impedance gains ``kf1, kf2, kp, kv`` they give ``scenario``.

        The impedance gains not tuned keep the scenario's values
        (:meth:`~multifinger.tuning.GainSpace.full`); the other tuned fields
        are ignored.

        Raises:
            SpecError: Naming ``gains`` if the set tunes no impedance gain.
        """
        x = np.atleast_2d(np.asarray(x, dtype=float))
        columns = {short_name(k): j for j, k in enumerate(self.keys) if k.startswith(IMPEDANCE)}
        space = GainSpace.create(list(columns), None, scenario.impedance)
        return space.full(x[:, [columns[n] for n in space.names]])

    def apply(self, scenario: Scenario, row: np.ndarray) -> Scenario:
        """``scenario`` with the tuned fields set to ``row`` (n_var,).

        Raises:
            SpecError: If a section refuses the values (its field named by the
                full path), e.g. ``grasp.max_normal_force`` below ``min_normal_force``.
        """
        out = scenario
        for key, value in zip(self.keys, np.asarray(row, dtype=float)):
            out = set_path(out, key, float(value))
        return out

    def values(self, scenario: Scenario) -> np.ndarray:
        """The scenario's own values of the tuned fields (n_var,)."""
        return np.array([float(get_path(scenario, k)) for k in self.keys])

    def report(self, row: np.ndarray, scenario: Scenario) -> dict[str, float]:
        """One individual's values as reported, name -> value.

        All four impedance gains by their short names when the set tunes any
        (the untuned ones at the scenario's values), then the other tuned
        fields by their dotted paths.
        """
        return self.report_rows(np.asarray(row, dtype=float)[None], scenario)[0]

    def report_rows(self, x: np.ndarray, scenario: Scenario) -> list[dict[str, float]]:
        """:meth:`report` of every row of (P, n_var) values (one gain-space lookup for all)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        full = self.impedance_rows(x, scenario) if self.tunes_impedance else None
        out = []
        for i, row in enumerate(x):
            entry: dict[str, float] = {}
            if full is not None:
                entry.update({n: float(v) for n, v in zip(IMPEDANCE_GAIN_NAMES, full[i])})
            for key, value in zip(self.keys, row):
                if not key.startswith(IMPEDANCE):
                    entry[key] = float(value)
            out.append(entry)
        return out

    def as_dict(self, scenario: Scenario) -> dict[str, Any]:
        """JSON form: ``tuned`` name -> [low, high]; ``fixed`` impedance gains, if any tuned."""
        d: dict[str, Any] = {
            "tuned": {n: [lo, hi] for n, lo, hi in zip(self.names, self.lower, self.upper)}
        }
        if self.tunes_impedance:
            d["fixed"] = {
                n: float(getattr(scenario.impedance, n))
                for n in IMPEDANCE_GAIN_NAMES
                if n not in self.names
            }
        return d

    def describe(self) -> str:
        """One line: ``name in [low, high]`` per key."""
        spans = zip(self.names, self.lower, self.upper)
        return ", ".join(f"{n} in [{lo:g}, {hi:g}]" for n, lo, hi in spans)


def _check_bounds(scenario: Scenario, key: str, value: Any, field: str) -> tuple[float, float]:
    """Validated ``(low, high)`` of ``key``; both ends must be values the scenario accepts."""
    if key.startswith(IMPEDANCE):  # the impedance gains' own rules (>= 0, <= MAX_GAIN)
        try:
            return _bound(short_name(key), value)
        except SpecError as e:
            raise SpecError(field, e.value, e.valid) from None
    valid = "must be (low, high): finite numbers with low < high"
    try:
        low, high = value  # type: ignore[misc]
        low, high = float(low), float(high)
    except (TypeError, ValueError):
        raise SpecError(field, value, valid) from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise SpecError(field, value, valid)
    if not low < high:
        raise SpecError(field, value, f"{valid} (got low >= high)")
    for end in (low, high):
        try:
            set_path(scenario, key, end)
        except SpecError as e:
            raise SpecError(field, value, f"{key} = {end:g} is refused: {e.valid}") from None
    return low, high


__all__ = ["IMPEDANCE", "GainSet", "canonical_key", "short_name"]
