r"""What the controller measures: force-sensor faults and joint-encoder noise.

The plant's true fingertip forces :math:`F_k` reach the controller through a
:class:`SensorFaults` pipeline, in this order, every control period :math:`k`:

1. **bias** :math:`b` (per axis, the same on every fingertip) and the
   additive white noise :math:`n_k` of :class:`~multifinger.simulation.ForceNoise`:
   :math:`r_k = F_k + b + n_k`;
2. **quantisation** to a step :math:`\Delta`: :math:`r_k \leftarrow \Delta\,
   \mathrm{round}(r_k/\Delta)`;
3. **dropout**: each fingertip's reading is lost with probability :math:`p`
   (independently per fingertip and period); a lost reading holds the last
   delivered one (zero before any);
4. **delay** of :math:`d` whole periods: the controller gets the reading of
   period :math:`k - d` (the first reading before that).

Joint encoders add white noise of standard deviations :math:`\sigma_q`,
:math:`\sigma_{\dot q}` to the measured joint positions and velocities. The
draws come from generators seeded by ``seed`` (one per quantity, see
:mod:`~multifinger.simulation.random_stream`), drawn block by block in step
order; their positions, the held and delayed readings are the pipeline's
:meth:`~ForceSensorPipeline.state`, so a run is reproducible and a run in
chunks, pickled or restored from a saved state equals the whole run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.simulation.random_stream import RandomStream


@dataclass(frozen=True)
class SensorFaults:
    """Faults of the fingertip force sensors and noise of the joint encoders.

    Args:
        force_bias: Constant bias per axis (3,) [N], hand base frame.
        force_delay: Delay in whole control periods, >= 0.
        force_dropout: Probability that a reading is lost, in [0, 1).
        force_quantization: Quantisation step [N], >= 0 (0: none).
        encoder_position_std: Joint-position noise [rad], >= 0.
        encoder_velocity_std: Joint-velocity noise [rad/s], >= 0.
        seed: Seed of the dropout and encoder draws, >= 0.
    """

    force_bias: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_delay: int = 0
    force_dropout: float = 0.0
    force_quantization: float = 0.0
    encoder_position_std: float = 0.0
    encoder_velocity_std: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "force_bias", v.vector(self.force_bias, "force_bias", 3, "N"))
        d = self.force_delay
        if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= 10_000:
            raise SpecError("force_delay", d, "must be an integer number of periods in [0, 10000]")
        p = v.number(self.force_dropout, "force_dropout")
        if not 0.0 <= p < 1.0:
            raise SpecError("force_dropout", p, "must be a probability in [0, 1)")
        object.__setattr__(self, "force_dropout", p)
        for name, unit in (
            ("force_quantization", "N"),
            ("encoder_position_std", "rad"),
            ("encoder_velocity_std", "rad/s"),
        ):
            object.__setattr__(self, name, v.non_negative(getattr(self, name), name, unit))
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise SpecError("seed", s, "must be an integer >= 0")

    @property
    def active(self) -> bool:
        """Whether any fault is on."""
        return bool(
            any(self.force_bias)
            or self.force_delay
            or self.force_dropout
            or self.force_quantization
            or self.encoder_position_std
            or self.encoder_velocity_std
        )

    @property
    def encoder_noise(self) -> bool:
        """Whether the joint encoders are noisy."""
        return bool(self.encoder_position_std or self.encoder_velocity_std)


class ForceSensorPipeline:
    """The stateful force-sensor chain of one closed loop (see the module docstring).

    Args:
        faults: The faults (None: only the additive noise, if any).
        n_fingers: Number of fingertips N.
        n_joints: Number of joints n (for the encoder draws).
    """

    def __init__(self, faults: SensorFaults | None, n_fingers: int, n_joints: int) -> None:
        self.faults = f = faults or SensorFaults()
        self.n_fingers, self.n_joints = n_fingers, n_joints
        # One generator per quantity (see multifinger.simulation.random_stream): the
        # dropouts draw from the seed itself, each encoder from a child of it.
        encoder_q, encoder_v = np.random.SeedSequence(f.seed).spawn(2)
        self.streams = {
            "dropout": RandomStream(
                f.seed, lambda rng, m: rng.random((m, n_fingers)) < f.force_dropout
            ),
            "encoder_q": RandomStream(
                encoder_q, lambda rng, m: rng.normal(0.0, f.encoder_position_std, (m, n_joints))
            ),
            "encoder_v": RandomStream(
                encoder_v, lambda rng, m: rng.normal(0.0, f.encoder_velocity_std, (m, n_joints))
            ),
        }
        d = f.force_delay
        self.history = np.zeros((d + 1, n_fingers, 3))  # ring of the last d + 1 readings
        self.count = 0  # readings delivered so far
        self.held = np.zeros((n_fingers, 3))  # the last reading that was not dropped
        self.bias = np.asarray(f.force_bias)
        self.dropped: np.ndarray | None = None
        self.encoder_q: np.ndarray | None = None
        self.encoder_v: np.ndarray | None = None

    def plan(self, m: int) -> None:
        """Draw the random parts of the next ``m`` periods (dropouts, encoder noise)."""
        f, streams = self.faults, self.streams
        self.dropped = streams["dropout"].plan(m) if f.force_dropout else None
        if f.encoder_noise:
            self.encoder_q = streams["encoder_q"].plan(m)
            self.encoder_v = streams["encoder_v"].plan(m)

    def state(self, used: int) -> dict[str, object]:
        """Everything the pipeline remembers, after ``used`` periods of the planned block.

        The readings held for the delay and the dropouts, the count of readings
        delivered and each random stream's position (copies).
        """
        f = self.faults
        active = {
            "dropout": bool(f.force_dropout),
            "encoder_q": f.encoder_noise,
            "encoder_v": f.encoder_noise,
        }
        return {
            "count": self.count,
            "history": self.history.copy(),
            "held": self.held.copy(),
            "streams": {k: s.state(used if active[k] else 0) for k, s in self.streams.items()},
        }

    def restore(self, state: dict[str, object]) -> None:
        """Continue from a :meth:`state` (the next :meth:`plan` draws from its position)."""
        self.count = int(state["count"])  # type: ignore[call-overload]
        self.history[:] = state["history"]
        self.held[:] = state["held"]
        for name, stream in self.streams.items():
            stream.restore(state["streams"][name])  # type: ignore[index]
        self.dropped = self.encoder_q = self.encoder_v = None

    def measure(self, i: int, force: np.ndarray, noise: np.ndarray | None, out: np.ndarray) -> None:
        """The reading delivered at period ``i`` of the planned block into ``out`` (N, 3).

        Args:
            i: Index in the block planned by :meth:`plan`.
            force: True fingertip forces (N, 3) [N].
            noise: Additive noise of this period (N, 3) [N], or None.
            out: Receives the controller's reading.
        """
        f = self.faults
        reading = force + self.bias
        if noise is not None:
            reading += noise
        if f.force_quantization:
            reading = f.force_quantization * np.round(reading / f.force_quantization)
        if self.dropped is not None:
            lost = self.dropped[i]
            if self.count == 0:
                reading[lost] = 0.0  # nothing delivered yet
            else:
                reading[lost] = self.held[lost]
            self.held[:] = reading
        d = f.force_delay
        if d == 0:
            out[:] = reading
        else:
            slot = self.count % (d + 1)
            if self.count == 0:
                self.history[:] = reading  # before d readings exist: the first one
            self.history[slot] = reading
            out[:] = (
                self.history[(self.count - d) % (d + 1)] if self.count >= d else self.history[0]
            )
        self.count += 1


__all__ = ["ForceSensorPipeline", "SensorFaults"]
