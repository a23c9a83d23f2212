r"""Fingertip inverse kinematics within the joint limits, with pink on Pinocchio.

One :class:`TipIK` solves for every finger at once: each finger's fingertip
frame gets a position-only :class:`pink.tasks.FrameTask`, the joint limits are
pink's :class:`pink.limits.ConfigurationLimit` (a step never crosses a limit:
it moves at most half the remaining way towards it), and each iteration is one
quadratic program (daqp through qpsolvers). The fingers' joints are disjoint,
so one problem over all fingers is the same as one per finger, for one
Pinocchio pass and one QP per iteration.

Two phases, both plain differential IK:

* **seek**: fixed targets (a seed point on the object, backed off by the tip
  radius along its normal); the fingertip ends at the point of its reachable
  set nearest the target;
* **settle**: every iteration the target is moved to the point at
  ``offset`` along the outward normal from the object's surface point closest
  to the fingertip centre, so the tip slides onto the surface at the signed
  distance ``offset`` (the tip radius minus the contact depth). A planar finger
  can reach only points of its plane; settling lands it where its plane meets
  the offset surface.

A finger whose tip does not settle within ``tolerance`` of the offset
surface has no contact there within its limits.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from multifinger.model.hand_model import HandModel
from multifinger.synthesis.candidates import PosedObject

log = logging.getLogger(__name__)

#: How far inside its limits the start configuration is put [rad] (pink refuses
#: a configuration on or beyond a limit).
LIMIT_MARGIN = 1e-4
#: Levenberg–Marquardt damping of the fingertip tasks (pink's ``lm_damping``):
#: keeps steps short where a finger is stretched (singular).
LM_DAMPING = 1e-4
#: A fingertip that moved less than this in one step is stuck (at a limit or
#: the nearest reachable point) and is not moved again [m].
STUCK_DISTANCE = 1e-7
#: Tikhonov damping of every joint (pink's ``damping``).
DAMPING = 1e-8


def _pink():  # type: ignore[no-untyped-def]
    """The pink module, or an ImportError that says how to install it."""
    try:
        import pink
    except ModuleNotFoundError as e:  # pragma: no cover - a dependency
        raise ImportError(
            "grasp synthesis needs pink: pip install pin-pink (a dependency of multifinger)"
        ) from e
    return pink


def inside_limits(hand: HandModel, q: NDArray, margin: float = LIMIT_MARGIN) -> NDArray:
    """``q`` clipped to the joint limits shrunk by ``margin`` [rad]."""
    lo = hand.model.lowerPositionLimit + margin
    hi = hand.model.upperPositionLimit - margin
    mid = 0.5 * (hand.model.lowerPositionLimit + hand.model.upperPositionLimit)
    lo, hi = np.minimum(lo, mid), np.maximum(hi, mid)
    return np.clip(np.asarray(q, dtype=float), lo, hi)


class TipIK:
    """Differential IK of fingertip positions within the joint limits (pink).

    Args:
        hand: The hand.
        solver: qpsolvers backend of pink's QPs.
    """

    def __init__(self, hand: HandModel, solver: str = "daqp") -> None:
        pink = _pink()
        from pink.limits import ConfigurationLimit
        from pink.tasks import FrameTask

        self.hand = hand
        self.solver = solver
        self._pink = pink
        # pink caches its limits as attributes of the model: a copy keeps the hand's own clean
        self._model = pin.Model(hand.model)
        self._data = self._model.createData()
        self._tasks = [
            FrameTask(name, position_cost=1.0, orientation_cost=0.0, lm_damping=LM_DAMPING)
            for name in hand.tip_frames
        ]
        self._limits = [ConfigurationLimit(self._model, config_limit_gain=0.5)]
        #: Pink iterations run so far (for the benchmark).
        self.iterations = 0

    def tip_centers(self, q: NDArray) -> NDArray:
        """Fingertip frame positions at ``q``, (n_fingers, 3) [m]."""
        pin.framesForwardKinematics(self._model, self._data, q)
        return np.array([self._data.oMf[f].translation for f in self.hand.tip_frame_ids])

    def _configuration(self, q: NDArray):  # type: ignore[no-untyped-def]
        return self._pink.Configuration(
            self._model, self._data, inside_limits(self.hand, q), copy_data=False
        )

    def _tips(self, fingers: Sequence[int]) -> NDArray:
        return np.array([self._data.oMf[self.hand.tip_frame_ids[k]].translation for k in fingers])

    @staticmethod
    def _active(
        tips: NDArray, targets: NDArray, previous: NDArray | None, tolerance: float
    ) -> NDArray:
        """Fingers still to move: off target, and not stuck (moved in the last step)."""
        off = np.abs(tips - targets).max(axis=1) >= tolerance
        if previous is None:
            return off
        return off & (np.abs(tips - previous).max(axis=1) >= STUCK_DISTANCE)

    def _step(self, configuration, fingers: Sequence[int], targets: NDArray) -> float:  # type: ignore[no-untyped-def]
        tasks = []
        for k, target in zip(fingers, targets):
            task = self._tasks[k]
            task.set_target(pin.SE3(np.eye(3), np.asarray(target, dtype=float)))
            tasks.append(task)
        velocity = self._pink.solve_ik(
            configuration,
            tasks,
            1.0,
            solver=self.solver,
            damping=DAMPING,
            limits=self._limits,
            safety_break=False,
        )
        configuration.integrate_inplace(velocity, 1.0)
        self.iterations += 1
        return float(np.abs(velocity).max())

    def seek(
        self,
        q: NDArray,
        fingers: Sequence[int],
        targets: NDArray,
        *,
        iterations: int = 10,
        tolerance: float = 1e-6,
    ) -> NDArray:
        """Move the fingertips of ``fingers`` towards fixed ``targets``.

        Args:
            q: Start configuration (inside the limits) [rad].
            fingers: Finger indices.
            targets: (len(fingers), 3) fingertip-centre targets [m].
            iterations: At most this many IK steps.
            tolerance: Stop when every tip is this close to its target [m].

        Returns:
            The configuration reached (inside the joint limits) [rad].
        """
        configuration = self._configuration(q)
        targets = np.asarray(targets, dtype=float)
        idx = list(fingers)
        previous = None
        for _ in range(iterations):
            tips = self._tips(idx)
            active = self._active(tips, targets, previous, tolerance)
            if not active.any():
                break
            self._step(configuration, [k for k, a in zip(idx, active) if a], targets[active])
            previous = tips
        return np.array(configuration.q)

    def settle(
        self,
        q: NDArray,
        fingers: Sequence[int],
        obj: PosedObject,
        offset: NDArray,
        *,
        iterations: int = 12,
        tolerance: float = 2e-6,
    ) -> tuple[NDArray, NDArray]:
        """Slide the fingertips onto the surface at signed distance ``offset``.

        Args:
            q: Start configuration [rad].
            fingers: Finger indices.
            obj: The posed object.
            offset: (len(fingers),) signed distance of each tip centre from
                the surface to reach [m] (tip radius minus contact depth).
            iterations: At most this many IK steps.
            tolerance: Stop when every tip is this close to its target [m].

        Returns:
            ``(q, error)``: the configuration reached (inside the limits) and
            each finger's final ``|signed distance - offset|`` [m].
        """
        configuration = self._configuration(q)
        idx = list(fingers)
        offset = np.asarray(offset, dtype=float)
        previous = None
        for _ in range(iterations):
            tips = self._tips(idx)
            _, point, normal = obj.surface(tips)
            targets = point + offset[:, None] * normal
            active = self._active(tips, targets, previous, tolerance)
            if not active.any():
                break
            self._step(configuration, [k for k, a in zip(idx, active) if a], targets[active])
            previous = tips
        q_out = np.array(configuration.q)
        tips = self.tip_centers(q_out)[idx]
        distance = obj.surface(tips)[0]
        return q_out, np.abs(distance - offset)


__all__ = ["LIMIT_MARGIN", "TipIK", "inside_limits"]
