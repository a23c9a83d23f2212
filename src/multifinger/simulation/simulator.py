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
#: Most samples one run may hold (about 2 GB of log for a 5-finger hand).
MAX_STEPS = 10_000_000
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

    Semi-implicit Euler is first-order accurate (halving ``dt`` halves the
    error; measured against the closed-form closed loop in
    ``tests/test_simulation.py``). With a configuration-dependent mass matrix
    it is not exactly symplectic: in free motion without gravity the energy
    drifts by about 0.1 % per second at dt = 1 ms, also first order
    (``docs/simulation.md``).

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
        if steps > MAX_STEPS:
            raise SpecError(
                "duration",
                duration,
                f"must be <= {MAX_STEPS * dt:g} s at dt = {dt:g} s ({MAX_STEPS:.0e} samples "
                "at most; each holds the whole state)",
            )
        t = np.arange(steps) * dt
        q_d, v_d, a_d = self.reference.sample(t)
        x_d, xdot_d = fingertip_reference(ctrl.model, self.reference, t)
        noise = self.noise.sample(steps, nf) if self.noise is not None else None
        reference = ctrl.reference_terms(q_d, v_d, a_d, x_d, xdot_d, noise)

        q = np.array(q_d[0] if q0 is None else q0, dtype=float)
        vel = np.zeros(n) if v0 is None else np.array(v0, dtype=float)
        for name, arr in (("q0", q), ("v0", vel)):
            if arr.shape != (n,):
                raise ShapeError(name, arr.shape, (n,))
            if not np.all(np.isfinite(arr)):
                raise SpecError(name, arr.tolist(), "must be finite")

        # One row per sample: [q; v; X; Xdot; F] (2 n + 9 N). The step works in
        # a single row buffer (the kinematics, the contact and the controller
        # read and write fixed views of it) that is copied into the log once
        # per step; the state is integrated in place.
        width = 2 * n + 9 * nf
        log_ = np.zeros((steps + 1, width))
        row = np.zeros(width)
        row[:n], row[n : 2 * n] = q, vel
        x, q, vel = row[: 2 * n], row[:n], row[n : 2 * n]
        tip = row[2 * n :].reshape(3, nf, 3)
        force = row[2 * n + 6 * nf :]
        tau_log = np.empty((steps, n))
        shared = ctrl.model is plant
        contact = self.contact
        model, data, aba, add = plant.model, plant.data, pin.aba, np.add
        jac_t = plant.tip_jacobian_transpose
        kinematics = plant.kinematics_kernel(tip)
        contact_forces = contact.forces_kernel(tip[0], tip[1], tip[2]) if contact else None
        if shared:
            torque = ctrl.torque_kernel(row, q, vel, jac_t)
        else:  # the controller sees its own model's fingertips and the measured force
            ctrl_row = np.zeros(width)
            ctrl_tip = ctrl_row[2 * n :].reshape(3, nf, 3)
            ctrl_kinematics = ctrl.model.kinematics_kernel(ctrl_tip)
            torque = ctrl.torque_kernel(
                ctrl_row, ctrl_row[:n], ctrl_row[n : 2 * n], ctrl.model.tip_jacobian_transpose
            )
        substeps, h = self.substeps, dt / self.substeps
        # Semi-implicit Euler on the stacked state: x' = A x + B a, i.e.
        # v' = v + h a, q' = q + h v' = q + h v + h^2 a.
        eye = np.eye(n)
        step_a = np.block([[eye, h * eye], [np.zeros((n, n)), eye]])
        step_b = np.vstack([h * h * eye, h * eye])
        limit = self.velocity_limit
        check_from = 0
        with np.errstate(all="ignore"):  # divergence is detected and reported below
            for k in range(steps):
                kinematics(q, vel)
                if contact_forces is not None:
                    contact_forces()
                log_[k] = row
                if not shared:
                    ctrl_row[: 2 * n] = x
                    ctrl_kinematics(q, vel)
                    ctrl_tip[2] = tip[2]
                tau = torque(reference[k], tau_log[k])
                if substeps == 1:
                    plant_tau = tau - jac_t @ force if contact is not None else tau
                    add(step_a @ x, step_b @ aba(model, data, q, vel, plant_tau), out=x)
                else:
                    for s in range(substeps):
                        if s > 0 and contact is not None:
                            kinematics(q, vel)
                            contact_forces()
                        plant_tau = tau - jac_t @ force if contact is not None else tau
                        acc = aba(model, data, q, vel, plant_tau)
                        vel += acc * h
                        q += vel * h
                if k - check_from >= CHECK_EVERY or k == steps - 1:
                    log_[k + 1, : 2 * n] = x  # the new state, checked with its block
                    self._check(log_, n, check_from, k + 2, dt, limit)
                    check_from = k + 1
                    if progress is not None and k % 1000 < CHECK_EVERY:
                        progress(k, steps)
        q_log, v_log = log_[:steps, :n], log_[:steps, n : 2 * n]
        tip_log = log_[:steps, 2 * n :].reshape(steps, 3, nf, 3)
        f_log = tip_log[:, 2]
        fm_log = f_log if noise is None else f_log + noise
        return SimulationResult(
            t=t,
            q=q_log,
            v=v_log,
            tau=tau_log,
            q_ref=q_d,
            v_ref=v_d,
            tip_positions=tip_log[:, 0],
            tip_velocities=tip_log[:, 1],
            tip_ref=x_d,
            tip_vel_ref=xdot_d,
            contact_force=f_log,
            measured_force=fm_log,
            joint_names=plant.joint_names,
            tip_frames=list(plant.tip_frames),
            metadata={"dt": dt, "substeps": self.substeps, "duration": duration},
        )

    @staticmethod
    def _check(x_log: np.ndarray, n: int, start: int, stop: int, dt: float, limit: float) -> None:
        """Raise if any state in rows [start, stop) is non-finite or too fast."""
        block = x_log[start:stop, : 2 * n]
        ok = healthy(block[:, :n], block[:, n:], limit)
        if ok.all():
            return
        step = start + int(np.argmin(ok))
        time = step * dt  # the bad state may be the one after the last sample
        if not np.isfinite(x_log[step, : 2 * n]).all():
            reason = "the joint state is not finite"
        else:
            reason = f"a joint speed exceeds {limit:g} rad/s"
        raise SimulationDivergedError(step, time, reason)


def healthy(q: np.ndarray, v: np.ndarray, limit: float) -> np.ndarray:
    """The divergence rule: a state is healthy if finite and every joint speed < ``limit``.

    Args:
        q: Joint positions (..., n).
        v: Joint velocities (..., n).
        limit: Joint speed that counts as divergence [rad/s].

    Returns:
        Boolean array over the leading axes.
    """
    return (
        np.isfinite(q).all(axis=-1) & np.isfinite(v).all(axis=-1) & (np.abs(v) < limit).all(axis=-1)
    )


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
