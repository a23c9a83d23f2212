"""External pushes on the object as a stage: the wrench at a plant step's start time."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from multifinger.objects.disturbance import Disturbance, disturbance_wrench


class PushStage:
    """The summed wrench of the scenario's pushes at a time, cheap when none acts.

    Each push acts over its window ``[start, start + duration)`` (with the
    1e-12 s tolerance of :meth:`Disturbance.active`), evaluated at the start of
    each plant step, as the free-object world does.

    Args:
        pushes: The disturbances on the object.
    """

    def __init__(self, pushes: Sequence[Disturbance]) -> None:
        self.pushes = tuple(pushes)
        # each window's edges with the tolerance, computed once (the same numbers)
        self._edges = tuple((d.start - 1e-12, (d.start + d.duration) - 1e-12) for d in self.pushes)
        self.wrench = np.zeros(6)

    def __call__(self, t: float) -> bool:
        """Fill :attr:`wrench` (force, torque) [N, N m] at time ``t`` [s]; False if none acts."""
        for low, high in self._edges:  # called every plant step: a plain loop
            if low <= t < high:
                break
        else:
            return False
        force, torque = disturbance_wrench(self.pushes, np.array([t]))
        self.wrench[:3], self.wrench[3:] = force[0], torque[0]
        return True


__all__ = ["PushStage"]
