"""Closed-loop simulation: Pinocchio forward dynamics, contact, control at a fixed rate."""

from __future__ import annotations

import logging
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from multifinger.contact.contact_model import ContactModel
from multifinger.control.hand_controller import HandController
from multifinger.exceptions import ShapeError, SimulationDivergedError, SpecError
from multifinger.model.hand_model import HandModel
from multifinger.simulation.noise import ForceNoise
from multifinger.simulation.result import SimulationResult
from multifinger.spec import _validate as v
from multifinger.trajectory import JointTrajectory, fingertip_reference

log = logging.getLogger(__name__)

#: Default control period [s] (the paper's controllers run at 1 kHz).
DEFAULT_DT = 1e-3
#: Joint speed above which a run counts as diverged [rad/s].
DEFAULT_VELOCITY_LIMIT = 1e3
#: How often the state is checked for divergence [steps].
CHECK_EVERY = 64


class Simulator:
    r"""Fixed-step closed-loop simulation of a hand, a controller and a contact.

    Every control period ``dt`` the simulator

    1. computes the plant's fingertip positions, velocities and Jacobian
       (one kinematics pass);
    2. evaluates the contact force :math:`F` (the fingertips' force on the
       object) and the measured force :math:`F + n` (optional noise);
    3. asks the controller for :math:`\tau` (sharing the plant's kinematics
       when the controller's model *is* the plant);
    4. integrates the plant :math:`M\ddot q + h + G = \tau - J^T F` with
       Pinocchio's ABA over ``substeps`` semi-implicit Euler steps
       (:math:`v \leftarrow v + \ddot q\,h`, :math:`q \leftarrow q + v\,h`),
       :math:`\tau` held (zero-order hold) and :math:`F` re-evaluated at each
       substep.

    Semi-implicit Euler is first-order accurate and symplectic: with no
    control and no gravity the energy error stays bounded instead of drifting
    (``docs/simulation.md`` reports the measured accuracy).

    Args:
        plant: The true hand.
        controller: The controller (its ``model`` may differ from ``plant``).
        reference: Joint reference :math:`q_d(t)`.
        contact: Contact model, or None for free motion.
        dt: Control period [s].
        substeps: Plant integration steps per control period.
        noise: Noise on the measured contact force, or None.
        velocity_limit: Joint speed that counts as divergence [rad/s].
    """

    def __init__(
        self,
        plant: HandModel,
        controller: HandController,
        reference: JointTrajectory,
        contact: ContactModel | None = None,
        *,
        dt: float = DEFAULT_DT,
        substeps: int = 1,
        noise: ForceNoise | None = None,
        velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
    ) -> None:
        self.plant = plant
        self.controller = controller
        self.reference = reference
        self.contact = contact
        self.dt = v.in_range(dt, "dt", 1e-6, 0.1, "s")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise SpecError("substeps", substeps, "must be an integer >= 1")
        self.substeps = substeps
        self.noise = noise
        self.velocity_limit = v.positive(velocity_limit, "velocity_limit", "rad/s")
        if reference.n_joints != plant.nq:
            raise SpecError(
                "reference", f"<{reference.n_joints} joints>", f"must have {plant.nq} joints"
            )
        if controller.model.nq != plant.nq or controller.model.n_fingers != plant.n_fingers:
            raise SpecError("controller", "<model>", "must model the plant's joints and tips")
        if contact is not None and contact.n_fingers != plant.n_fingers:
            raise SpecError(
                "contact",
                f"<{contact.n_fingers} fingertips>",
                f"must have one entry per fingertip ({plant.n_fingers})",
            )

    def run(
        self,
        duration: float,
        q0: np.ndarray | None = None,
        v0: np.ndarray | None = None,
        *,
        progress: Callable[[int, int], None] | None = None,
    ) -> SimulationResult:
        """Simulate from ``(q0, v0)`` for ``duration`` seconds.

        Args:
            duration: Simulated time [s]; ``round(duration/dt) + 1`` samples.
            q0: Initial joint positions (default the reference at t = 0).
            v0: Initial joint velocities (default zero).
            progress: Called as ``progress(step, n_steps)`` every 1000 steps.

        Returns:
            The recorded time series.

        Raises:
            SimulationDivergedError: If the state becomes non-finite or faster
                than ``velocity_limit``; names the first bad step.
        """
        duration = v.in_range(duration, "duration", 0.0, 1e5, "s")
        plant, ctrl = self.plant, self.controller
        n, nf, dt = plant.nq, plant.n_fingers, self.dt
        steps = round(duration / dt) + 1
        t = np.arange(steps) * dt
        q_d, v_d, a_d = self.reference.sample(t)
        x_d, xdot_d = fingertip_reference(ctrl.model, self.reference, t)
        joint_ref, task_ref = ctrl.reference_terms(q_d, v_d, a_d, x_d, xdot_d)

        q = np.array(q_d[0] if q0 is None else q0, dtype=float)
        vel = np.zeros(n) if v0 is None else np.array(v0, dtype=float)
        for name, arr in (("q0", q), ("v0", vel)):
            if arr.shape != (n,):
                raise ShapeError(name, arr.shape, (n,))
            if not np.all(np.isfinite(arr)):
                raise SpecError(name, arr.tolist(), "must be finite")

        # Preallocated logs.
        q_log = np.empty((steps, n))
        v_log = np.empty((steps, n))
        tau_log = np.empty((steps, n))
        pos_log = np.empty((steps, nf, 3))
        vel_log = np.empty((steps, nf, 3))
        f_log = np.zeros((steps, nf, 3))
        fm_log = np.zeros((steps, nf, 3))
        noise = self.noise.sample(steps, nf) if self.noise is not None else None

        shared = ctrl.model is plant
        contact = self.contact
        model, data = plant.model, plant.data
        h = dt / self.substeps
        zero_force = np.zeros((nf, 3))
        limit = self.velocity_limit
        check_from = 0
        with np.errstate(all="ignore"):  # divergence is detected and reported below
            for k in range(steps):
                pos, tipv, jac = plant.tip_kinematics(q, vel)
                pos_log[k] = pos
                vel_log[k] = tipv
                q_log[k] = q
                v_log[k] = vel
                if contact is not None:
                    force = contact.forces(pos, tipv)
                    f_log[k] = force
                else:
                    force = zero_force
                measured = force if noise is None else force + noise[k]
                fm_log[k] = measured
                if shared:
                    tau = ctrl.torque_step(
                        q, vel, joint_ref[k], task_ref[k], pos, tipv, jac, measured
                    )
                else:
                    cx, cxd, cj = ctrl.model.tip_kinematics(q, vel)
                    tau = ctrl.torque_step(q, vel, joint_ref[k], task_ref[k], cx, cxd, cj, measured)
                tau_log[k] = tau
                for s in range(self.substeps):
                    if s > 0 and contact is not None:
                        pos, tipv, jac = plant.tip_kinematics(q, vel)
                        force = contact.forces(pos, tipv)
                    plant_tau = tau - jac.T @ force.reshape(-1) if contact is not None else tau
                    acc = pin.aba(model, data, q, vel, plant_tau)
                    vel = vel + acc * h
                    q = q + vel * h
                if k - check_from >= CHECK_EVERY or k == steps - 1:
                    self._check(v_log, q_log, check_from, k + 1, t, limit, vel)
                    check_from = k + 1
                    if progress is not None and k % 1000 < CHECK_EVERY:
                        progress(k, steps)
        return SimulationResult(
            t=t,
            q=q_log,
            v=v_log,
            tau=tau_log,
            q_ref=q_d,
            v_ref=v_d,
            tip_positions=pos_log,
            tip_velocities=vel_log,
            tip_ref=x_d,
            tip_vel_ref=xdot_d,
            contact_force=f_log,
            measured_force=fm_log,
            joint_names=plant.joint_names,
            tip_frames=list(plant.tip_frames),
            metadata={"dt": dt, "substeps": self.substeps, "duration": duration},
        )

    @staticmethod
    def _check(
        v_log: np.ndarray,
        q_log: np.ndarray,
        start: int,
        stop: int,
        t: np.ndarray,
        limit: float,
        v_next: np.ndarray,
    ) -> None:
        block_v, block_q = v_log[start:stop], q_log[start:stop]
        ok = np.isfinite(block_q).all(axis=1) & (np.abs(block_v) < limit).all(axis=1)
        if ok.all() and np.all(np.abs(v_next) < limit):
            return
        bad = int(np.argmin(ok)) if not ok.all() else stop - start
        step = start + bad
        time = t[step] if step < len(t) else t[-1]
        if step < len(t) and not np.isfinite(block_q[min(bad, len(block_q) - 1)]).all():
            reason = "the joint state is not finite"
        else:
            reason = f"a joint speed exceeds {limit:g} rad/s"
        raise SimulationDivergedError(step, float(time), reason)


def simulate(
    plant: HandModel,
    controller: HandController,
    reference: JointTrajectory,
    duration: float,
    contact: ContactModel | None = None,
    **options: object,
) -> SimulationResult:
    """One-call form of :class:`Simulator`: build it and run it from the reference start.

    Args:
        plant: The true hand.
        controller: The controller.
        reference: Joint reference.
        duration: Simulated time [s].
        contact: Contact model or None.
        **options: ``dt``, ``substeps``, ``noise``, ``velocity_limit`` of
            :class:`Simulator`, and ``q0``, ``v0`` of :meth:`Simulator.run`.
    """
    run_keys = {"q0", "v0", "progress"}
    run_opts = {k: options.pop(k) for k in list(options) if k in run_keys}
    sim = Simulator(plant, controller, reference, contact, **options)  # type: ignore[arg-type]
    return sim.run(duration, **run_opts)  # type: ignore[arg-type]
