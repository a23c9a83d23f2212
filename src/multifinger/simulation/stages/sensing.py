"""What the controller measures of the plant: the sensing stage of the closed loop.

Every control period, after the plant's kinematics
(:meth:`~multifinger.simulation.plants.base.Plant.kinematics`), the driver
hands the controller the plant's state through this stage: the joint angles
and speeds (with encoder noise), the fingertips by the controller's own model
when it has one, and the fingertip forces through the force noise and the
sensor faults (:class:`~multifinger.simulation.sensors.ForceSensorPipeline`).
Written once, so every plant's controller measures the same way.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from multifinger.control.controller import ControlIO
from multifinger.model.hand_model import HandModel
from multifinger.simulation.noise import ForceNoise
from multifinger.simulation.random_stream import RandomStream
from multifinger.simulation.sensors import ForceSensorPipeline, SensorFaults


class SenseStage:
    """From the plant's row to the controller's measurements.

    Args:
        plant_row: The plant's ``[q; v; X; Ẋ; F]`` row (read).
        io: The controller's own buffers (written), when it does not read the
            plant's row directly.
        model: The controller's model when it differs from the plant (its
            kinematics then run on the measured angles), else None.
        n_fingers: Fingertips N.
        faults: Force-sensor faults and encoder noise, or None.
        noise: White noise on the measured forces, or None.
    """

    def __init__(
        self,
        plant_row: np.ndarray,
        io: ControlIO,
        model: HandModel | None,
        n_fingers: int,
        faults: SensorFaults | None,
        noise: ForceNoise | None,
    ) -> None:
        nf = n_fingers
        n = (len(plant_row) - 9 * nf) // 2
        self.sensor = ForceSensorPipeline(faults, nf, n) if faults is not None else None
        self.noise_stream = (
            RandomStream(noise.seed, lambda rng, m: noise.draw(rng, m, nf))
            if noise is not None
            else None
        )
        self.noise_block: np.ndarray | None = None
        self._row, self._io = plant_row, io
        self._x = plant_row[: 2 * n]
        self._true_force = plant_row[2 * n + 6 * nf :].reshape(nf, 3)
        self._own = model.kinematics_kernel(io.tips) if model is not None else None
        self._encoder = self.sensor is not None and self.sensor.faults.encoder_noise

    def parts(self) -> dict[str, Any]:
        """The stateful parts by their name in ``SimState.parts``."""
        found: dict[str, Any] = {}
        if self.sensor is not None:
            found["sensors"] = self.sensor
        if self.noise_stream is not None:
            found["noise"] = self.noise_stream
        return found

    def plan(self, m: int) -> None:
        """Draw the next ``m`` periods' noise and faults."""
        if self.noise_stream is not None:
            self.noise_block = self.noise_stream.plan(m)
        if self.sensor is not None:
            self.sensor.plan(m)

    def __call__(self, i: int, measured: np.ndarray) -> None:
        """Fill the controller's buffers for period ``i``; its force into ``measured``."""
        io, sensor, noise = self._io, self.sensor, self.noise_block
        ctrl_force = io.tips[2]
        if self._own is not None:  # its own model's fingertips, on the measured angles
            io.row[: len(self._x)] = self._x
            q, v = io.q, io.v
            if self._encoder:  # noisy encoders: its kinematics and its law run on other angles
                q += sensor.encoder_q[i]  # type: ignore[union-attr,index]
                v += sensor.encoder_v[i]  # type: ignore[union-attr,index]
            self._own(q, v)
            ctrl_force[:] = self._true_force
        else:  # the plant's, with a noisy force
            io.row[:] = self._row
        if sensor is not None:
            sensor.measure(i, self._true_force, None if noise is None else noise[i], ctrl_force)
        elif noise is not None:
            ctrl_force += noise[i]
        measured[:] = ctrl_force


__all__ = ["SenseStage"]
