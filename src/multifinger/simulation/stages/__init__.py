"""What every plant gets from the closed loop, written once: the stages before the plant.

:class:`~multifinger.simulation.stages.limits.LimitStage` (torque saturation
and joint-stop springs) is applied by our simulator and by the MuJoCo
cross-check alike, so the two engines simulate the same hand.
"""

from multifinger.simulation.stages.limits import LimitStage

__all__ = ["LimitStage"]
