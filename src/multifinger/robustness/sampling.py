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

    Args:
        key: Dotted scenario field path.
        values: The settings, at least one; parsed to the field's type.
    """

    key: str
    values: tuple[Any, ...]

    def __post_init__(self) -> None:
        if not self.values:
            raise SpecError(f"--compare {self.key}", "", "needs at least one value: KEY=A,B")
        if len(set(map(repr, self.values))) != len(self.values):
            raise SpecError(f"--compare {self.key}", list(self.values), "lists a value twice")

    @staticmethod
    def split(text: str) -> tuple[str, list[str]]:
        """``"allocation=qp,pinv"`` -> ``("allocation", ["qp", "pinv"])``.

        Raises:
            SpecError: If the text is not ``KEY=A,B,...``.
        """
        key, sep, rest = text.partition("=")
        values = [x.strip() for x in rest.split(",")]
        if not (sep and key.strip()) or not all(values):
            raise SpecError("--compare", text, "must be KEY=A,B,... e.g. allocation=qp,pinv")
        return key.strip(), values


__all__ = [
    "SEED_LIMIT",
    "Comparison",
    "Variation",
    "n_trials",
    "trial_seeds",
    "trial_values",
]
