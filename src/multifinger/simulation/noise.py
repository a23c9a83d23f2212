"""White Gaussian noise on the measured contact force, set by an SNR like Simulink's AWGN."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError


@dataclass(frozen=True)
class ForceNoise:
    r"""Additive white Gaussian noise on each measured force component.

    As Simulink's AWGN Channel block in "SNR" mode, the noise variance is
    :math:`\sigma^2 = P_s / 10^{\mathrm{SNR}/10}` with :math:`P_s` the
    *given* input signal power (the block's "input signal power, referenced to
    1 ohm"), here in N^2 per force component. The samples are i.i.d. per
    component, fingertip and control step, drawn from a seeded generator, so a
    run is reproducible.

    Args:
        snr_db: Signal-to-noise ratio [dB].
        signal_power: :math:`P_s` [N^2], > 0. :meth:`signal_power_of` gives the
            mean-square of a recorded force.
        seed: Seed of the noise generator.
    """

    snr_db: float
    signal_power: float
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "snr_db", v.in_range(self.snr_db, "snr_db", -100, 300, "dB"))
        object.__setattr__(
            self, "signal_power", v.positive(self.signal_power, "signal_power", "N^2")
        )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SpecError("seed", self.seed, "must be an integer >= 0")

    @property
    def variance(self) -> float:
        """Noise variance per component [N^2]."""
        return self.signal_power / 10.0 ** (self.snr_db / 10.0)

    def sample(self, n_steps: int, n_fingers: int) -> np.ndarray:
        """Noise for a whole run, (n_steps, n_fingers, 3) [N]."""
        return self.draw(self.generator(), n_steps, n_fingers)

    def generator(self) -> np.random.Generator:
        """A fresh generator at the start of the seeded sequence."""
        return np.random.default_rng(self.seed)

    def draw(self, rng: np.random.Generator, n_steps: int, n_fingers: int) -> np.ndarray:
        """The next ``n_steps`` samples of ``rng`` (n_steps, n_fingers, 3) [N].

        Consecutive draws continue one sequence: blocks of 300 and 700 steps
        equal one draw of 1000 (the simulator plans in blocks).
        """
        return rng.normal(0.0, np.sqrt(self.variance), size=(n_steps, n_fingers, 3))

    @staticmethod
    def signal_power_of(forces: np.ndarray) -> float:
        """Mean-square of a force record per component [N^2] (a "measured" power)."""
        return float(np.mean(np.square(forces)))
