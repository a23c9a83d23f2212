"""Seeded random draws taken in blocks, whose position is part of the simulation state.

A closed loop draws its noise a block of control periods at a time (one call
to numpy per block, not one per step). Where a run is paused (a chunk ends,
the simulator is pickled, a :class:`~multifinger.simulation.SimState` is
saved), the generator has already drawn the whole block, so its own state is
not the position of the run. :class:`RandomStream` keeps the generator's
state at the start of the block: the state of a stream is that plus the
number of periods consumed, and restoring it draws those periods again and
discards them. numpy's generators fill arrays element by element, so the
draws of any sequence of block sizes are the same numbers: a run recorded in
chunks, pickled or restored from a saved state continues with exactly the
draws of the whole run.

Each stream owns one generator: two quantities drawn from one generator in
blocks (dropouts, then encoder noise) would interleave differently for
different block sizes.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import numpy as np

from multifinger.exceptions import SimulationStateError

#: ``draw(generator, periods) -> array`` with one leading row per control period.
Draw = Callable[[np.random.Generator, int], np.ndarray]


class RandomStream:
    """One seeded stream of per-period draws, taken in blocks.

    Args:
        seed: An integer seed or a :class:`numpy.random.SeedSequence`.
        draw: ``draw(generator, m)``: the draws of ``m`` periods, an array of
            ``m`` rows.
    """

    def __init__(self, seed: int | np.random.SeedSequence, draw: Draw) -> None:
        self._rng = np.random.default_rng(seed)
        self._draw = draw
        self._start: dict[str, Any] = copy.deepcopy(self._rng.bit_generator.state)
        self._block_len = 0

    def plan(self, m: int) -> np.ndarray:
        """The draws of the next ``m`` periods (the next block).

        The periods of the previous block that were not consumed are skipped:
        call :meth:`plan` only at a block boundary, or after :meth:`restore`.
        """
        self._start = copy.deepcopy(self._rng.bit_generator.state)
        self._block_len = m
        return self._draw(self._rng, m)

    def state(self, used: int) -> dict[str, Any]:
        """The stream's position after ``used`` periods of the current block.

        Args:
            used: Periods of the block planned last that the run consumed
                (0 to its length).
        """
        if not 0 <= used <= self._block_len:
            raise SimulationStateError(
                f"a random stream consumed {used} periods of a block of {self._block_len}"
            )
        return {"generator": copy.deepcopy(self._start), "used": int(used)}

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from a position of :meth:`state`: the next :meth:`plan` draws from there."""
        self._rng.bit_generator.state = copy.deepcopy(state["generator"])
        used = int(state["used"])
        if used:
            self._draw(self._rng, used)  # drawn again and discarded: the same numbers
        self._start = copy.deepcopy(self._rng.bit_generator.state)
        self._block_len = 0


__all__ = ["Draw", "RandomStream"]
