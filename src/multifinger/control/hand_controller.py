"""Computed torque + impedance: how the two loops of the paper's Figure 3 compose."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from multifinger.control.computed_torque import ComputedTorque
from multifinger.control.gains import NO_IMPEDANCE, PAPER_JOINT_GAINS, ImpedanceGains, JointPDGains
from multifinger.control.impedance import Impedance
from multifinger.model.hand_model import HandModel


class HandController:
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
        force_noise: np.ndarray | None = None,
    ) -> np.ndarray:
        r"""Precompute the parts of the control law that do not depend on the state.

        Args:
            q_d: Desired joint positions (K, n) [rad].
            v_d: Desired joint velocities (K, n) [rad/s].
            a_d: Desired joint accelerations (K, n) [rad/s^2].
            x_d: Desired fingertip positions (K, N, 3) [m].
            xdot_d: Desired fingertip velocities (K, N, 3) [m/s].
            force_noise: Noise added to the measured force (K, N, 3) [N]; it
                enters the law linearly, through :math:`c_F`.

        Returns:
            (K, n + 3 N): per row, :math:`\ddot q_d + K_v \dot q_d + K_p q_d`
            then :math:`K'_P X_D + K'_V \dot X_D + c_F n` (flattened).
        """
        joint = a_d + self._kv * v_d + self._kp * q_d
        task = self._kp_task * x_d + self._kv_task * xdot_d
        if force_noise is not None:
            task = task + self._force_coeff * force_noise
        return np.hstack([joint, task.reshape(len(x_d), -1)])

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

        Equal to :meth:`torque`. The simulator calls the same law through
        :meth:`torque_kernel`, bound once to its buffers.

        Args:
            row: Stacked state seen by the controller, [q; v; X; Xdot; F]
                (2 n + 9 N,): joint positions and velocities, fingertip
                positions and velocities, and the (noise-free) measured forces.
            q: ``row[:n]`` (a view, passed to avoid re-slicing).
            v: ``row[n:2n]``.
            reference: A row of :meth:`reference_terms` (n + 3 N,).
            jacobian_t: Transposed stacked fingertip Jacobian of the
                controller's model (n, 3 N).
            out: Optional (n,) array receiving the torques.

        Returns:
            Joint torques (n,) [N m] (``out`` when given).
        """
        return self.torque_kernel(row, q, v, jacobian_t)(reference, out)

    def torque_kernel(
        self, row: np.ndarray, q: np.ndarray, v: np.ndarray, jacobian_t: np.ndarray
    ) -> Callable[[np.ndarray, np.ndarray | None], np.ndarray]:
        """:meth:`torque_step` bound to fixed buffers: ``f(reference, out) -> tau``.

        Args:
            row: The stacked state buffer [q; v; X; Xdot; F] the controller reads.
            q: ``row[:n]``.
            v: ``row[n:2n]``.
            jacobian_t: The transposed Jacobian buffer of the controller's model.
        """
        gain, n = self._row_gain, len(q)
        model, data, rnea, add = self.model.model, self.model.data, pin.rnea, np.add

        def kernel(reference: np.ndarray, out: np.ndarray | None) -> np.ndarray:
            y = reference + gain @ row
            return add(rnea(model, data, q, v, y[:n]), jacobian_t @ y[n:], out=out)

        return kernel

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
