r"""What a real hand cannot do: motor torque limits and joint travel limits.

:class:`PlantLimits` makes the simulated plant respect them:

* **Torque saturation.** The controller's request :math:`\tau_{cmd}` is
  clipped to each joint's effort limit, :math:`\tau = \mathrm{clip}(\tau_{cmd},
  -\tau_{max}, \tau_{max})`; the result logs both (``tau`` is what the motors
  applied, ``tau_command`` what was asked) and the summary says how often it
  saturated.
* **Joint limits** act as a stiff one-sided spring-damper on each joint
  beyond its range: :math:`\tau_{lim} = -k_j\,(q - q_{max}) - d_j\,\dot q` above
  the upper limit (likewise below the lower one), zero inside. The default
  :math:`k_j = M_{jj}\,\omega^2`, :math:`d_j = 2 M_{jj}\,\omega` with
  :math:`\omega = 0.3/h` (``h`` the plant step): critically damped and as
  stiff as an explicit step allows, so a joint stops within a few steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from multifinger.exceptions import SpecError
from multifinger.model.hand_model import HandModel

#: The joint-limit spring's natural frequency times the plant step.
LIMIT_OMEGA_DT = 0.3


@dataclass(frozen=True, eq=False)
class PlantLimits:
    """Effort and travel limits of every joint, applied by the simulator.

    Attributes:
        effort: Largest torque magnitude per joint (n,) [N m] (``inf``: none).
        lower: Lower joint limits (n,) [rad].
        upper: Upper joint limits (n,) [rad].
        stiffness: Joint-limit spring per joint (n,) [N m/rad].
        damping: Joint-limit damping per joint (n,) [N m s/rad].
    """

    effort: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray

    @classmethod
    def from_model(
        cls,
        hand: HandModel,
        plant_step: float,
        *,
        effort: float | Sequence[float] | None = None,
        q: np.ndarray | None = None,
    ) -> PlantLimits:
        """The model's own limits (URDF ``effort`` and ``limit``), with an optional effort override.

        Args:
            hand: The plant.
            plant_step: The plant integration step ``dt / substeps`` [s].
            effort: Override of the effort limits [N m]: one number for every
                joint or one per joint, > 0.
            q: Configuration whose mass-matrix diagonal sizes the limit springs
                (default zero).

        Raises:
            SpecError: ``limits.effort`` not positive or of the wrong length.
        """
        n = hand.nq
        m = hand.model
        if effort is None:
            limit = np.array(m.effortLimit, dtype=float)
        else:
            values = np.atleast_1d(np.asarray(effort, dtype=float))
            if values.size == 1:
                values = np.full(n, float(values[0]))
            if values.shape != (n,) or not np.all(values > 0):
                raise SpecError(
                    "limits.effort",
                    np.asarray(effort).tolist(),
                    f"must be one number or {n} numbers > 0 [N m]",
                )
            limit = values
        limit = np.where(limit > 0, limit, np.inf)  # URDFs write 0 for "no limit"
        diag = np.diag(hand.mass_matrix(np.zeros(n) if q is None else np.asarray(q, float)))
        omega = LIMIT_OMEGA_DT / plant_step
        return cls(
            effort=limit,
            lower=np.array(m.lowerPositionLimit, dtype=float),
            upper=np.array(m.upperPositionLimit, dtype=float),
            stiffness=diag * omega**2,
            damping=2.0 * diag * omega,
        )

    def check_inside(self, q: np.ndarray, names: Sequence[str], field: str) -> None:
        """Refuse joint angles outside the limits, naming the joint, the value and the range.

        Args:
            q: Joint angles (..., n) [rad] (e.g. q0, or a reference's samples).
            names: Joint names.
            field: The scenario field the angles come from (``q0``, ``reference``).

        Raises:
            SpecError: On the first joint outside its range (1e-9 rad tolerance).
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        bad = (q < self.lower - 1e-9) | (q > self.upper + 1e-9)
        if not bad.any():
            return
        row, j = np.argwhere(bad)[0]
        raise SpecError(
            f"{field} ({names[j]})",
            float(q[row, j]),
            f"is outside the joint's range [{self.lower[j]:.6g}, {self.upper[j]:.6g}] rad "
            "(allow_out_of_limits = true lets a scenario start or move outside it)",
        )


__all__ = ["LIMIT_OMEGA_DT", "PlantLimits"]
