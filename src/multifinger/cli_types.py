"""Argument types shared by the ``multifinger`` subcommands.

Each parses one command-line value and raises ``argparse.ArgumentTypeError``
(one line, exit code 2 through the parser) for a bad one.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def positive_float(text: str) -> float:
    """A finite number > 0."""
    value = _number(text)
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive finite number")
    return value


def non_negative_float(text: str) -> float:
    """A finite number >= 0."""
    value = _number(text)
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number >= 0")
    return value


def count(low: int, high: int | None = None, why: str = "") -> Callable[[str], int]:
    """An integer >= ``low`` (and <= ``high``; ``why`` says why the bound)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= {low}")
        if high is not None and value > high:
            reason = f" ({why})" if why else ""
            raise argparse.ArgumentTypeError(f"{text!r} must be in [{low}, {high}]{reason}")
        return value

    return parse


def bounded_float(high: float, why: str = "") -> Callable[[str], float]:
    """A finite number in (0, ``high``] (``why`` says why the bound)."""

    def parse(text: str) -> float:
        value = positive_float(text)
        if value > high:
            reason = f" ({why})" if why else ""
            raise argparse.ArgumentTypeError(f"{text!r} must be in (0, {high:g}]{reason}")
        return value

    return parse
