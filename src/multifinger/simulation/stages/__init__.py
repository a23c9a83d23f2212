"""What every plant gets from the closed loop, written once: the stages around the plant.

* :class:`~multifinger.simulation.stages.sensing.SenseStage`: what the
  controller measures (encoder noise, force noise and sensor faults);
* :class:`~multifinger.simulation.stages.limits.LimitStage`: torque
  saturation and joint-stop springs between the controller and the plant;
* :class:`~multifinger.simulation.stages.pushes.PushStage`: external pushes on
  the object at each plant step.

Our simulator and the MuJoCo cross-check run the same stages, so the two
engines simulate the same hand.
"""

from multifinger.simulation.stages.limits import LimitStage
from multifinger.simulation.stages.pushes import PushStage
from multifinger.simulation.stages.sensing import SenseStage

__all__ = ["LimitStage", "PushStage", "SenseStage"]
