"""The controller interface: what a simulator hands a controller, and what it gets back.

A simulator does not know how a controller computes its torques. Once per
block of control steps it gives the controller

* a :class:`ControlPlan`: the reference over the block (joint positions,
  velocities, accelerations, fingertip positions and velocities), and
* a :class:`ControlIO`: fixed sensor buffers that it refreshes before every
  step (the measured joint state, fingertip kinematics and Jacobian of the
  controller's model, and the measured contact forces);

and gets back a *kernel*, ``kernel(i, out) -> tau``: the commanded joint
torques at step ``i`` of the block, computed from the buffers as they are
now. Binding once per block lets a controller precompute whatever does not
depend on the state and keep the per-step work to a few small products (the
simulator's hot path).

The batched lockstep simulator uses the same interface over P runs through
:meth:`Controller.bind_batch`; a controller that cannot run batched raises
:class:`~multifinger.exceptions.NotBatchableError` there, so a tuning run
never silently evaluates a different control law.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from multifinger.exceptions import NotBatchableError
from multifinger.model.hand_model import HandModel

#: ``kernel(i, out) -> tau``: torques (n,) [N m] at step ``i`` of the bound block.
ControlKernel = Callable[[int, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class ControlPlan:
    """The reference over a block of K control steps (hand base frame, SI units).

    Attributes:
        t: Times of the block's steps (K,) [s].
        q_d: Desired joint positions (K, n) [rad].
        v_d: Desired joint velocities (K, n) [rad/s].
        a_d: Desired joint accelerations (K, n) [rad/s^2].
        x_d: Desired fingertip positions (K, N, 3) [m].
        xdot_d: Desired fingertip velocities (K, N, 3) [m/s].
    """

    t: np.ndarray
    q_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    x_d: np.ndarray
    xdot_d: np.ndarray

    @property
    def n_steps(self) -> int:
        """Number of steps K in the block."""
        return len(self.t)


@dataclass(frozen=True)
class ControlIO:
    """Sensor buffers of one closed loop, refreshed by the simulator before each step.

    Attributes:
        row: The stacked measurement ``[q; v; X; Xdot; F]`` (2 n + 9 N,):
            joint positions and velocities, the controller model's fingertip
            positions and velocities (N, 3 each, flattened) and the measured
            fingertip forces on the object (N, 3).
        q: View ``row[:n]`` [rad].
        v: View ``row[n:2n]`` [rad/s].
        tips: View of ``row[2n:]`` as (3, N, 3): positions [m], velocities
            [m/s], measured forces [N].
        jacobian_t: Transposed stacked fingertip Jacobian of the controller's
            model (n, 3 N), refreshed with the kinematics.
        grasp: Object and contact measurements for grasp-level controllers
            (:class:`~multifinger.control.grasp_controller.GraspIO`), or None
            when the scene has no free object.
    """

    row: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tips: np.ndarray
    jacobian_t: np.ndarray
    grasp: object | None = None

    @classmethod
    def allocate(cls, model: HandModel, grasp: object | None = None) -> ControlIO:
        """Fresh zeroed buffers for ``model``; the Jacobian is the model's own buffer."""
        n, nf = model.nq, model.n_fingers
        row = np.zeros(2 * n + 9 * nf)
        return cls(
            row=row,
            q=row[:n],
            v=row[n : 2 * n],
            tips=row[2 * n :].reshape(3, nf, 3),
            jacobian_t=model.tip_jacobian_transpose,
            grasp=grasp,
        )


@dataclass(frozen=True)
class BatchControlIO:
    """Sensor buffers of P lockstep runs of a hand of planar fingers.

    Attributes:
        q: Joint positions (P, n) [rad].
        v: Joint velocities (P, n) [rad/s].
        tips: Fingertip positions, velocities and measured forces (P, 3, N, 3).
        jacobian_blocks: Each finger's 3x3 Jacobian block (P, N, 3, 3)
            (rows: hand-frame axes; columns: the finger's three joints).
        pool: The :class:`pinocchio.ModelPool` of the P runs.
    """

    q: np.ndarray
    v: np.ndarray
    tips: np.ndarray
    jacobian_blocks: np.ndarray
    pool: object


#: ``kernel(i, out)`` writing the torques (P, n) of every run at step ``i``.
BatchControlKernel = Callable[[int, np.ndarray], np.ndarray]

#: ``kernel(i, accel, extra)`` writing the law of every run at step ``i`` in
#: computed-torque form: ``tau = ID(q, v, accel) + extra``, with ``ID`` the
#: controller model's inverse dynamics (accel [rad/s^2], extra [N m], both (P, n)).
BatchComputedTorqueKernel = Callable[[int, np.ndarray, np.ndarray], None]


class Controller(ABC):
    """A hand controller: binds to a plan and sensor buffers, returns a torque kernel.

    Subclasses implement :meth:`bind`; a new control law is one file.

    Attributes:
        model: The controller's model of the hand (may differ from the plant).
    """

    model: HandModel

    @abstractmethod
    def bind(self, plan: ControlPlan, io: ControlIO) -> ControlKernel:
        """A kernel computing the torques of step ``i`` of ``plan`` from ``io``.

        Args:
            plan: The reference over the block.
            io: The buffers the simulator refreshes before each step.

        Returns:
            ``kernel(i, out) -> tau`` writing (n,) torques [N m] into ``out``.
        """

    def bind_batch(
        self, plan: ControlPlan, io: BatchControlIO, variants: np.ndarray
    ) -> BatchControlKernel:
        """The same law over P lockstep runs that differ by ``variants`` (P, m).

        Raises:
            NotBatchableError: This controller has no batched form (default).
        """
        raise NotBatchableError(
            f"{type(self).__name__} has no batched form: use the single-run Simulator"
        )

    def bind_batch_computed_torque(
        self, plan: ControlPlan, io: BatchControlIO, variants: np.ndarray
    ) -> BatchComputedTorqueKernel | None:
        r"""The law of :meth:`bind_batch` as :math:`\tau = ID(q, \dot q, a) + \tau_e`, if it is one.

        A computed-torque law is the model's inverse dynamics at a commanded
        acceleration :math:`a` plus other torques :math:`\tau_e`. When the
        plant *is* the controller's model and the motors do not saturate, the
        closed loop's acceleration is then :math:`a + M^{-1}(\tau_e - J^T F)`
        exactly, which a simulator gets from one forward-dynamics call instead
        of an inverse plus a forward one.

        Returns:
            The kernel, or None (the default: the law has no such form, and
            the simulator uses :meth:`bind_batch`).
        """
        return None

    def reset(self) -> None:
        """Put the controller's memory at its start (the default has none).

        The simulator calls it whenever a run starts, so that nothing one run
        left (a warm-started solver, counters, a released grasp) changes the
        next one.
        """
        return

    def state(self, step_in_block: int) -> dict[str, object]:
        """The controller's memory after ``step_in_block`` steps of the plan bound last.

        Part of :class:`~multifinger.simulation.SimState` (``parts``): a run
        restored from it continues exactly as the run it was taken from. The
        default has no memory.
        """
        return {}

    def restore(self, state: dict[str, object]) -> None:
        """Continue from a :meth:`state` (the default has nothing to restore)."""
        return

    def tracked(self, plan: ControlPlan) -> ControlPlan:
        """The reference this controller actually tracks over a bound ``plan`` (logged as q_ref).

        The default is ``plan`` itself; a controller that adapts the hand's
        reference (a grasp moving with its object) returns its own.
        """
        return plan

    def describe(self) -> dict[str, object]:
        """JSON-serialisable description of the controller (stored with results)."""
        return {"controller": type(self).__name__}


__all__ = [
    "BatchComputedTorqueKernel",
    "BatchControlIO",
    "BatchControlKernel",
    "ControlIO",
    "ControlKernel",
    "ControlPlan",
    "Controller",
]
