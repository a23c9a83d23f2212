"""Computed torque + impedance: how the two loops of the paper's Figure 3 compose."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from multifinger.control.computed_torque import ComputedTorque
from multifinger.control.controller import (
    BatchComputedTorqueKernel,
    BatchControlIO,
    BatchControlKernel,
    ControlIO,
    ControlKernel,
    Controller,
    ControlPlan,
)
from multifinger.control.gains import (
    IMPEDANCE_GAIN_NAMES,
    NO_IMPEDANCE,
    PAPER_JOINT_GAINS,
    ImpedanceGains,
    JointPDGains,
)
from multifinger.control.impedance import Impedance
from multifinger.exceptions import ShapeError
from multifinger.jit import jit, jit_inline
from multifinger.model.hand_model import HandModel
from multifinger.model.planar_kernels import add_jt


@jit_inline
def impedance_terms(
    k: int,
    q: np.ndarray,
    vel: np.ndarray,
    tips: np.ndarray,
    joint_ref: np.ndarray,
    kp: float,
    kv: float,
    x_d: np.ndarray,
    xdot_d: np.ndarray,
    tip_coeff: np.ndarray,
    a_cmd: np.ndarray,
    wrench: np.ndarray,
) -> None:  # pragma: no cover - compiled
    r"""The state-dependent terms of eq. (34) + eq. (56) at step ``k`` for P runs (compiled).

    ``a_cmd = joint_ref[k] - K_p q - K_v v`` (the computed-torque
    acceleration) and per fingertip
    ``w = (K'_P X_D[k] + K'_V Xdot_D[k]) - K'_P X - K'_V Xdot + c_F F`` with the
    run's coefficients ``tip_coeff[p] = (-K'_P, -K'_V, c_F)`` (the reference
    part as :meth:`HandController.reference_terms` computes it).

    Args:
        k: Step index into the references.
        q: Joint positions (P, n) [rad].
        vel: Joint velocities (P, n) [rad/s].
        tips: Measured fingertip positions, velocities and forces (P, 3, N, 3).
        joint_ref: :math:`\ddot q_d + K_v \dot q_d + K_p q_d` (K, n).
        kp: Joint stiffness [1/s^2].
        kv: Joint damping [1/s].
        x_d: Desired fingertip positions (K, N, 3) [m].
        xdot_d: Desired fingertip velocities (K, N, 3) [m/s].
        tip_coeff: Coefficients of X, Xdot and F per run (P, 3).
        a_cmd: Output (P, n) [rad/s^2].
        wrench: Output task-space force per fingertip (P, N, 3) [N].
    """
    n_runs, n = q.shape
    n_fingers = tips.shape[2]
    for p in range(n_runs):
        for j in range(n):
            a_cmd[p, j] = (joint_ref[k, j] - kp * q[p, j]) - kv * vel[p, j]
        cx, cv, cf = tip_coeff[p, 0], tip_coeff[p, 1], tip_coeff[p, 2]
        kpt, kvt = -cx, -cv  # exact
        for f in range(n_fingers):
            for a in range(3):
                task = kpt * x_d[k, f, a] + kvt * xdot_d[k, f, a]
                state = cx * tips[p, 0, f, a] + cv * tips[p, 1, f, a] + cf * tips[p, 2, f, a]
                wrench[p, f, a] = task + state


@jit
def impedance_split(
    k: int,
    q: np.ndarray,
    vel: np.ndarray,
    tips: np.ndarray,
    joint_ref: np.ndarray,
    kp: float,
    kv: float,
    x_d: np.ndarray,
    xdot_d: np.ndarray,
    tip_coeff: np.ndarray,
    jac: np.ndarray,
    zero: np.ndarray,
    a_cmd: np.ndarray,
    wrench: np.ndarray,
    extra: np.ndarray,
) -> None:  # pragma: no cover - compiled
    """:func:`impedance_terms`, then ``extra = J^T w`` (``zero``: a zero (P, n) array): one call."""
    impedance_terms(k, q, vel, tips, joint_ref, kp, kv, x_d, xdot_d, tip_coeff, a_cmd, wrench)
    add_jt(zero, 1.0, wrench, jac, extra)


class HandController(Controller):
    r"""The paper's overall controller: eq. (34) plus eq. (56), summed as torques.

    .. math::
        \tau = \underbrace{\mathrm{RNEA}(q, \dot q, \ddot q_d + K_v\dot e + K_p e)
               + J^T F}_{\text{eq. (34)}}
             + \underbrace{J^T (K'_P \Delta X_D + K'_V \Delta\dot X_D)}_{\text{eq. (56)}}

    The joint loop (inner, Figure 4) tracks :math:`q_d`; the impedance loop
    (outer) adds a task-space force that yields to the measured contact force
    :math:`F` (through :math:`K_{F1}, K_{F2}`) and damps the fingertip
    (:math:`K'_V`). Summing torques is the composition eqs (34) and (56) both
    being torques implies, and with all impedance gains zero it reduces to the
    paper's "without impedance" controller. See ``docs/control.md``.

    Args:
        model: The controller's model of the hand.
        joint_gains: PD gains of eq. (33) (default the paper's 100, 20).
        impedance_gains: Gains of eqs (54)-(56) (default off).
        contact_stiffness: :math:`k_e` [N/m] for eq. (74)'s check (needed when
            the impedance loop is on).
        compensate_contact: Include eq. (34)'s :math:`J^T F` feed-forward.

    Raises:
        UnstableGainsError: If the gains violate Section 3's conditions.
    """

    def __init__(
        self,
        model: HandModel,
        joint_gains: JointPDGains = PAPER_JOINT_GAINS,
        impedance_gains: ImpedanceGains = NO_IMPEDANCE,
        *,
        contact_stiffness: float = 0.0,
        compensate_contact: bool = True,
    ) -> None:
        self.model = model
        self.joint = ComputedTorque(model, joint_gains, compensate_contact=compensate_contact)
        self.impedance = Impedance(impedance_gains, contact_stiffness)
        g = impedance_gains
        # Hot-path constants. Per fingertip the task-space force is
        #   w = (K'_P X_D + K'_V Xdot_D) - K'_P X - K'_V Xdot + c_F F,
        # with c_F = 1 (eq. 34's feed-forward) - K'_P K_F1 - K'_V K_F2, so that
        # tau = RNEA(q, v, qdd_d + K_v(v_d - v) + K_p(q_d - q)) + J^T w.
        self._force_coeff = float(compensate_contact) - g.kp * g.kf1 - g.kv * g.kf2
        self._kp_task, self._kv_task = g.kp, g.kv
        self._kp, self._kv = joint_gains.kp, joint_gains.kv
        n, nf = model.nq, model.n_fingers
        eye_n, eye_t = np.eye(n), np.eye(3 * nf)
        # The state-dependent part of [a; w] is one product with the stacked
        # state row [q; v; X; Xdot; F] (2 n + 9 N,): a = ref_a - K_p q - K_v v,
        # w = ref_w - K'_P X - K'_V Xdot + c_F F.
        zeros = np.zeros
        self._row_gain = np.block(
            [
                [-joint_gains.kp * eye_n, -joint_gains.kv * eye_n, zeros((n, 9 * nf))],
                [zeros((3 * nf, 2 * n)), -g.kp * eye_t, -g.kv * eye_t, self._force_coeff * eye_t],
            ]
        )

    @property
    def joint_gains(self) -> JointPDGains:
        """PD gains of the joint loop."""
        return self.joint.gains

    @property
    def impedance_gains(self) -> ImpedanceGains:
        """Gains of the impedance loop."""
        return self.impedance.gains

    def reference_terms(
        self,
        q_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
        x_d: np.ndarray,
        xdot_d: np.ndarray,
    ) -> np.ndarray:
        r"""Precompute the parts of the control law that do not depend on the state.

        Args:
            q_d: Desired joint positions (K, n) [rad].
            v_d: Desired joint velocities (K, n) [rad/s].
            a_d: Desired joint accelerations (K, n) [rad/s^2].
            x_d: Desired fingertip positions (K, N, 3) [m].
            xdot_d: Desired fingertip velocities (K, N, 3) [m/s].

        Returns:
            (K, n + 3 N): per row, :math:`\ddot q_d + K_v \dot q_d + K_p q_d`
            then :math:`K'_P X_D + K'_V \dot X_D` (flattened).
        """
        joint = a_d + self._kv * v_d + self._kp * q_d
        task = self._kp_task * x_d + self._kv_task * xdot_d
        return np.hstack([joint, task.reshape(len(x_d), -1)])

    def bind(self, plan: ControlPlan, io: ControlIO) -> ControlKernel:
        """Eq. (34) + eq. (56) as a kernel over ``plan``, reading ``io``.

        The state-independent terms are precomputed for the whole block
        (:meth:`reference_terms`); a step is then one product of the gain
        matrix with the measurement row, one RNEA call and one
        Jacobian-transpose product.
        """
        reference = self.reference_terms(plan.q_d, plan.v_d, plan.a_d, plan.x_d, plan.xdot_d)
        return self.torque_kernel(io.row, io.q, io.v, io.jacobian_t, reference)

    def torque_step(
        self,
        row: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        reference: np.ndarray,
        jacobian_t: np.ndarray,
        out: np.ndarray | None = None,
    ) -> np.ndarray:
        """The control law from precomputed terms, without argument checks.

        Equal to :meth:`torque`; the simulator calls the same law through
        :meth:`bind`.

        Args:
            row: Stacked state seen by the controller, [q; v; X; Xdot; F]
                (2 n + 9 N,): joint positions and velocities, fingertip
                positions and velocities, and the measured forces.
            q: ``row[:n]`` (a view, passed to avoid re-slicing).
            v: ``row[n:2n]``.
            reference: A row of :meth:`reference_terms` (n + 3 N,).
            jacobian_t: Transposed stacked fingertip Jacobian of the
                controller's model (n, 3 N).
            out: Optional (n,) array receiving the torques.

        Returns:
            Joint torques (n,) [N m] (``out`` when given).
        """
        return self.torque_kernel(row, q, v, jacobian_t, reference[None])(0, out)

    def torque_kernel(
        self,
        row: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        jacobian_t: np.ndarray,
        reference: np.ndarray,
    ) -> ControlKernel:
        """The law bound to fixed buffers and reference rows: ``f(i, out) -> tau``.

        Args:
            row: The stacked state buffer [q; v; X; Xdot; F] the controller reads.
            q: ``row[:n]``.
            v: ``row[n:2n]``.
            jacobian_t: The transposed Jacobian buffer of the controller's model.
            reference: Rows of :meth:`reference_terms` (K, n + 3 N).
        """
        gain, n = self._row_gain, len(q)
        model, data, rnea, add = self.model.model, self.model.data, pin.rnea, np.add

        def kernel(i: int, out: np.ndarray | None) -> np.ndarray:
            y = reference[i] + gain @ row
            return add(rnea(model, data, q, v, y[:n]), jacobian_t @ y[n:], out=out)

        return kernel

    def bind_batch(
        self, plan: ControlPlan, io: BatchControlIO, variants: np.ndarray
    ) -> BatchControlKernel:
        """The same law over P runs whose impedance gains are the rows of ``variants``.

        Args:
            plan: The shared reference.
            io: The lockstep buffers.
            variants: Impedance gains (P, 4) in the order ``kf1, kf2, kp, kv``
                (this controller's own impedance gains are replaced by them;
                its joint gains and contact compensation are kept).

        Returns:
            ``kernel(i, out)`` writing the torques (P, n).
        """
        q, vel, tips, joint_ref, x_d, xdot_d, tip_coeff = self._batch_terms(plan, io, variants)
        kp, kv, jac, pool = self._kp, self._kv, io.jacobian_blocks, io.pool
        batch, n, nf = len(q), self.model.nq, self.model.n_fingers
        a_cmd, rnea_out, wrench = (
            np.empty((batch, n)),
            np.empty((batch, n)),
            np.empty((batch, nf, 3)),
        )
        q_t, v_t, a_t, r_t = q.T, vel.T, a_cmd.T, rnea_out.T
        rnea_parallel = pin.rneaInParallel

        def kernel(i: int, out: np.ndarray) -> np.ndarray:
            impedance_terms(
                i, q, vel, tips, joint_ref, kp, kv, x_d, xdot_d, tip_coeff, a_cmd, wrench
            )
            rnea_parallel(1, pool, q_t, v_t, a_t, r_t)
            add_jt(rnea_out, 1.0, wrench, jac, out)  # + J^T w per finger
            return out

        return kernel

    def bind_batch_computed_torque(
        self, plan: ControlPlan, io: BatchControlIO, variants: np.ndarray
    ) -> BatchComputedTorqueKernel | None:
        """:meth:`bind_batch`'s law as ``RNEA(q, v, a_cmd) + J^T w``: ``kernel(i, a_cmd, J^T w)``.

        See :meth:`~multifinger.control.Controller.bind_batch_computed_torque`.
        None for a subclass that overrides :meth:`bind_batch`: its law is
        not this one, so the simulator must use its own.
        """
        if type(self).bind_batch is not HandController.bind_batch:
            return None
        q, vel, tips, joint_ref, x_d, xdot_d, tip_coeff = self._batch_terms(plan, io, variants)
        kp, kv, jac = self._kp, self._kv, io.jacobian_blocks
        batch, n, nf = len(q), self.model.nq, self.model.n_fingers
        zero, wrench = np.zeros((batch, n)), np.empty((batch, nf, 3))

        def kernel(i: int, accel: np.ndarray, extra: np.ndarray) -> None:
            impedance_split(
                i, q, vel, tips, joint_ref, kp, kv, x_d, xdot_d, tip_coeff, jac, zero, accel,
                wrench, extra,
            )  # fmt: skip

        return kernel

    def _batch_terms(
        self, plan: ControlPlan, io: BatchControlIO, variants: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """The arrays :func:`impedance_terms` reads, for P runs of ``variants``' gains.

        Returns:
            ``(q, v, tips, joint_ref, x_d, xdot_d, tip_coeff)``: the io's
            buffers, the shared references and the runs' coefficients.
        """
        g = np.asarray(variants, dtype=float)
        if g.ndim != 2 or g.shape[1] != len(IMPEDANCE_GAIN_NAMES):
            raise ShapeError("variants", g.shape, (len(g), len(IMPEDANCE_GAIN_NAMES)))
        batch, n = len(g), self.model.nq
        kp, kv = self._kp, self._kv
        joint_ref = plan.a_d + kv * plan.v_d + kp * plan.q_d  # (K, n), as reference_terms
        kf1, kf2, kpt, kvt = (g[:, i].reshape(batch, 1, 1) for i in range(4))
        force_coeff = float(self.joint.compensate_contact) - kpt * kf1 - kvt * kf2  # (P, 1, 1)
        tip_coeff = np.concatenate([-kpt, -kvt, force_coeff], axis=2).reshape(batch, 3)
        if io.q.shape != (batch, n):
            raise ShapeError("io.q", io.q.shape, (batch, n))
        x_d, xdot_d = np.ascontiguousarray(plan.x_d), np.ascontiguousarray(plan.xdot_d)
        return io.q, io.v, io.tips, joint_ref, x_d, xdot_d, tip_coeff

    def describe(self) -> dict[str, object]:
        """The gains of both loops."""
        return {
            "controller": type(self).__name__,
            "joint_gains": {"kp": self._kp, "kv": self._kv},
            "impedance": self.impedance_gains.as_dict(),
            "compensate_contact": self.joint.compensate_contact,
        }

    def torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_d: np.ndarray,
        v_d: np.ndarray,
        a_d: np.ndarray,
        x_d: np.ndarray,
        xdot_d: np.ndarray,
        force: np.ndarray,
    ) -> np.ndarray:
        """Joint torques of the composed controller, eq. (34) + eq. (56) [N m].

        Computes the controller model's fingertip kinematics itself.

        Args:
            q: Measured joint positions (n,) [rad].
            v: Measured joint velocities (n,) [rad/s].
            q_d: Desired joint positions (n,) [rad].
            v_d: Desired joint velocities (n,) [rad/s].
            a_d: Desired joint accelerations (n,) [rad/s^2].
            x_d: Desired fingertip positions (N, 3) [m].
            xdot_d: Desired fingertip velocities (N, 3) [m/s].
            force: Measured fingertip forces on the object (N, 3) [N].
        """
        x, xdot, jac = self.model.tip_kinematics(q, v)
        tau = self.joint.torque(q, v, q_d, v_d, a_d, jac, force)
        return tau + self.impedance.torque(jac, x, xdot, x_d, xdot_d, force)
