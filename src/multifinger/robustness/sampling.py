r"""What a campaign varies and how each trial draws its values.

Trial ``i`` of a campaign with seed ``s`` draws from its own generator,
``numpy.random.default_rng([s, i, 0])`` for the varied values (uniform on
each ``[low, high]``, in the order the keys were given) and
``default_rng([s, i, 1])`` for the seeds of the scenario's own random parts
(one 31-bit integer per ``seed`` field, in path order). A trial's values
therefore depend on ``(s, i)`` only, never on how the trials are split among
workers or on which of them already ran before an interruption.

With ``grid``, trial ``i`` is the ``i``-th point of the full grid of ``n``
points per key (``numpy.linspace(low, high, n)``; the last key varies
fastest), so a grid of ``k`` keys has :math:`n^k` trials.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from multifinger.exceptions import SpecError

#: Largest seed given to a scenario's own random parts (2^31 - 1).
SEED_LIMIT = 2**31 - 1


@dataclass(frozen=True)
class Variation:
    """One varied field: ``key`` uniform on ``[low, high]``.

    Args:
        key: Dotted scenario field path (``contact.friction``).
        low: Smallest value.
        high: Largest value, > ``low``.
        integer: Round the draws (the field holds an integer).
    """

    key: str
    low: float
    high: float
    integer: bool = False

    def __post_init__(self) -> None:
        for name in ("low", "high"):
            x = getattr(self, name)
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise SpecError(f"--vary {self.key}", x, f"{name} must be a finite number")
        if not self.low < self.high:
            raise SpecError(
                f"--vary {self.key}",
                f"{self.low:g}:{self.high:g}",
                "needs LOW < HIGH, e.g. contact.friction=0.2:0.9",
            )

    @classmethod
    def parse(cls, text: str) -> Variation:
        """``"contact.friction=0.2:0.9"`` -> the variation (the key as written).

        Raises:
            SpecError: If the text is not ``KEY=LOW:HIGH`` with numbers.
        """
        key, sep, rng = text.partition("=")
        low, sep2, high = rng.partition(":")
        if not (sep and sep2 and key.strip()):
            raise SpecError("--vary", text, "must be KEY=LOW:HIGH, e.g. contact.friction=0.2:0.9")
        try:
            lo, hi = float(low), float(high)
        except ValueError:
            raise SpecError(
                f"--vary {key.strip()}", rng, "LOW and HIGH must be numbers, e.g. 0.2:0.9"
            ) from None
        return cls(key.strip(), lo, hi)

    def value(self, x: float) -> float | int:
        """The field value for a draw ``x``."""
        return round(float(x)) if self.integer else float(x)


def n_trials(trials: int, variations: Sequence[Variation], grid: bool) -> int:
    """Trials of a campaign: ``trials``, or ``trials ** len(variations)`` on a grid."""
    return trials ** len(variations) if grid and variations else trials


def trial_values(
    index: int, variations: Sequence[Variation], trials: int, seed: int, grid: bool
) -> dict[str, float | int]:
    """The varied values of trial ``index`` (see the module docstring)."""
    if grid:
        out: dict[str, float | int] = {}
        rest = index
        for var in reversed(variations):
            rest, k = divmod(rest, trials)
            out[var.key] = var.value(np.linspace(var.low, var.high, trials)[k])
        return {var.key: out[var.key] for var in variations}
    rng = np.random.default_rng([seed, index, 0])
    return {var.key: var.value(rng.uniform(var.low, var.high)) for var in variations}


def trial_seeds(index: int, paths: Sequence[str], seed: int) -> dict[str, int]:
    """Seeds of trial ``index`` for the scenario's own random parts at ``paths``."""
    if not paths:
        return {}
    draws = np.random.default_rng([seed, index, 1]).integers(0, SEED_LIMIT, size=len(paths))
    return {p: int(x) for p, x in zip(paths, draws)}


@dataclass(frozen=True)
class Comparison:
    """Run every trial once per value of ``key`` (``--compare grasp.allocation=qp,pinv``).

    Several comparisons run every trial under each combination of their
    values (the cross product, the first key slowest).

    Args:
        key: Dotted scenario field path.
        values: The settings, at least one; parsed to the field's type (a
            whole section, e.g. an :class:`~multifinger.control.ImpedanceGains`,
            is a value too).
        labels: How each value is named in ``campaign.json``, the CSV and the
            tables (JSON scalars, distinct); default: the values themselves
            when they are numbers, text, booleans or None, else their
            :func:`label`. Always set after construction.
    """

    key: str
    values: tuple[Any, ...]
    labels: tuple[Any, ...] | None = None

    def __post_init__(self) -> None:
        if not self.values:
            raise SpecError(f"--compare {self.key}", "", "needs at least one value: KEY=A,B")
        if len(set(map(repr, self.values))) != len(self.values):
            raise SpecError(f"--compare {self.key}", list(self.values), "lists a value twice")
        labels = self.labels
        if labels is None:
            labels = tuple(label(x) for x in self.values)
        labels = tuple(labels)
        if len(labels) != len(self.values):
            raise SpecError(
                f"--compare {self.key}",
                list(labels),
                f"needs one label per value ({len(self.values)})",
            )
        if not all(_is_scalar(x) for x in labels) or len(set(map(repr, labels))) != len(labels):
            raise SpecError(
                f"--compare {self.key}", list(labels), "labels must be distinct JSON scalars"
            )
        object.__setattr__(self, "labels", labels)

    @staticmethod
    def split(text: str) -> tuple[str, list[str]]:
        """``"allocation=qp,pinv"`` -> ``("allocation", ["qp", "pinv"])``.

        Commas inside ``{...}`` or ``[...]`` do not split: a value may be a
        TOML inline table (``impedance={kf1 = 0, kf2 = 0, kp = 0, kv = 0},{...}``).

        Raises:
            SpecError: If the text is not ``KEY=A,B,...``.
        """
        key, sep, rest = text.partition("=")
        values, depth, start = [], 0, 0
        for i, ch in enumerate(rest):
            if ch in "{[":
                depth += 1
            elif ch in "}]":
                depth -= 1
            elif ch == "," and depth == 0:
                values.append(rest[start:i].strip())
                start = i + 1
        values.append(rest[start:].strip())
        if not (sep and key.strip()) or not all(values) or depth != 0:
            raise SpecError("--compare", text, "must be KEY=A,B,... e.g. allocation=qp,pinv")
        return key.strip(), values


def _is_scalar(x: Any) -> bool:
    return x is None or isinstance(x, (bool, int, float, str))


def label(value: Any) -> Any:
    """How a compare value is named: itself if a JSON scalar, else a compact text.

    A section (dataclass) is written as a TOML-like inline table of its
    fields, ``{kf1 = 0.005, kf2 = 0, kp = 100, kv = 1}``.
    """
    if _is_scalar(value):
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        inner = ", ".join(
            f"{f.name} = {_text(getattr(value, f.name))}" for f in dataclasses.fields(value)
        )
        return "{" + inner + "}"
    return _text(value)


def _text(x: Any) -> str:
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, float):
        return f"{x:g}"
    if isinstance(x, (tuple, list)):
        return "[" + ", ".join(_text(y) for y in x) + "]"
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return str(label(x))
    return repr(x) if isinstance(x, str) else str(x)


def settings_product(comparisons: Sequence[Comparison]) -> list[tuple[tuple[Any, Any], ...]]:
    """Every combination of the comparisons' values, as ``((value, label), ...)`` per setting.

    The first comparison varies slowest (``itertools.product`` order); no
    comparison gives one empty setting.
    """
    return list(
        itertools.product(*[tuple(zip(c.values, c.labels, strict=True)) for c in comparisons])
    )


__all__ = [
    "SEED_LIMIT",
    "Comparison",
    "Variation",
    "label",
    "n_trials",
    "settings_product",
    "trial_seeds",
    "trial_values",
]
