"""The physics the closed-loop driver steps: one :class:`Plant` protocol, several engines.

* :class:`PinocchioPlant`: the hand by Pinocchio, alone, against a fixed
  contact, or with a free object and ground (the default of
  :class:`~multifinger.simulation.Simulator`);
* :class:`~multifinger.crosscheck.mujoco_plant.MujocoPlant`: the same hand and
  object in MuJoCo (the cross-check's second engine; needs ``mujoco``);
* :class:`~multifinger.simulation.plants.batch_pinocchio.BatchPinocchioPlant`:
  P bound Pinocchio plants with free objects stepped in lockstep, each
  compiled kernel called once for all (the grasps' lockstep batch,
  :mod:`multifinger.simulation.lockstep`).
"""

from multifinger.simulation.plants.base import Plant
from multifinger.simulation.plants.pinocchio import PinocchioPlant

__all__ = ["PinocchioPlant", "Plant"]
