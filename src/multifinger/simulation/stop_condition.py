r"""Ending a run early once its outcome is known (opt-in: ``Simulator.run(stop_when=...)``).

A :class:`StopCondition` is checked where the simulator already checks the
state for divergence: every ``CHECK_EVERY`` steps (64), over all the samples
logged since the last check. When one of them meets the condition, the run
ends at the end of that block: the result holds every sample that was
simulated, and no other (nothing is padded). Its metadata records the stop
(``result.metadata["stopped_early"]``):

* ``reason``: the condition's :attr:`StopCondition.reason` (``"dropped"``);
* ``detected_time``: the first sample that met the condition [s];
* ``time``: the last sample of the truncated result [s] (at most
  ``CHECK_EVERY`` steps later);
* ``requested_duration``: the duration the run was asked for [s].

The samples of a stopped run are bit-identical to the first samples of the
same run without the stop (the stop only ends the loop;
``tests/test_stop_condition.py`` checks it).

:class:`ObjectDropped` is the drop of ``object.dropped``
(:mod:`multifinger.metrics.object_hold`): the object farther than 3 cm from
its target at some sample. That verdict cannot be undone by later samples,
so a run stopped by it gets the same ``dropped`` verdict as the full run.
The other half of the verdict, no fingertip touching at the *end*, cannot be
known before the end and is not a stop condition.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from multifinger import validation as v
from multifinger.control.object_trajectory import DROP_DISTANCE, ObjectTrajectory


class StopCondition(ABC):
    """Something that ends a run early; checked on blocks of logged samples.

    Attributes:
        reason: One word for the result's ``stopped_early.reason``.
        needs_object: The condition reads the free object's rows (a
            simulator without an ``ObjectWorld`` refuses it).
    """

    reason: str = "stopped"
    needs_object: bool = False

    @abstractmethod
    def first(self, t: np.ndarray, objects: np.ndarray | None) -> int | None:
        """Index of the first sample of a block that meets the condition, or None.

        Args:
            t: Times of the block's samples (k,) [s].
            objects: The free object's rows of those samples
                (:attr:`~multifinger.simulation.object_world.ObjectWorld.row`,
                (k, width)), or None without a free object.
        """

    def describe(self) -> dict[str, object]:
        """The condition, for the result's metadata."""
        return {"reason": self.reason}


class ObjectDropped(StopCondition):
    """The object is farther than ``distance`` from its target at a sample.

    Args:
        target: The object's target motion (the scenario's
            :meth:`~multifinger.scenarios.Scenario.object_target`).
        distance: Drop distance [m], > 0 (default :data:`DROP_DISTANCE`).

    Raises:
        SpecError: If ``distance`` is not a positive number.
    """

    reason = "dropped"
    needs_object = True

    def __init__(self, target: ObjectTrajectory, distance: float = DROP_DISTANCE) -> None:
        self.target = target
        self.distance = v.positive(distance, "distance", "m")

    def first(self, t: np.ndarray, objects: np.ndarray | None) -> int | None:
        """The first sample whose centre of mass is beyond the drop distance."""
        if objects is None:
            return None
        beyond = target_distance(self.target, t, objects[:, 0:3]) > self.distance
        return int(np.argmax(beyond)) if beyond.any() else None

    def describe(self) -> dict[str, object]:
        """Reason and drop distance [m]."""
        return {"reason": self.reason, "distance_m": self.distance}


def target_distance(target: ObjectTrajectory, t: np.ndarray, positions: np.ndarray) -> np.ndarray:
    r"""The object's distance from its target, :math:`\lVert p_k - p_d(t_k)\rVert` [m].

    The one definition used by the drop verdict of ``object_summary`` and by
    :class:`ObjectDropped`, so that both decide on the same numbers.

    Args:
        target: The target motion.
        t: Times (K,) [s].
        positions: Centre of mass (K, 3) [m].

    Returns:
        (K,) [m].
    """
    p_d, _, _ = target.sample(t)
    return np.linalg.norm(positions - p_d, axis=1)


__all__ = ["DROP_DISTANCE", "ObjectDropped", "StopCondition", "target_distance"]
