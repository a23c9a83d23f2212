r"""Compliant normal contact with stick-slip Coulomb friction, vectorised over contact points.

Conventions, for M contact points between a surface owner A and a body B:

* ``normal`` (M, 3) is A's unit outward normal, pointing from A to B;
* ``depth`` (M,) [m] is the penetration, > 0 when touching;
* ``rel_velocity`` (M, 3) [m/s] is :math:`v_B - v_A` at the contact point;
* the returned force (M, 3) [N] acts on B; A receives its opposite.

Normal force, with :math:`\dot\delta = -n \cdot v_{rel}`:

* ``"linear"`` (Kelvin-Voigt): :math:`\lambda = k\delta + d\dot\delta`;
* ``"hunt_crossley"``: :math:`\lambda = k\delta^p + d\,\delta^p\dot\delta`
  (the damping vanishes with the penetration: no force jump at impact);

clipped at :math:`\lambda \ge 0` and 0 when :math:`\delta \le 0`.

Friction: a tangential spring per contact point whose elongation :math:`u`
integrates the tangential *relative slip velocity* at the contact point,

.. math::

    u \leftarrow P_t\,(u + v_t\,h), \qquad P_t = I - n n^T,

so it is not anchored to a world point and pure rolling (zero relative
velocity at the contact) is not resisted. The trial force is
:math:`f_t = -k_t u - d_t v_t`; if :math:`\lVert f_t\rVert > \mu\lambda` the
contact slides: :math:`f_t` is scaled onto the cone boundary and the spring
reset to match it, :math:`k_t u = -f_t`. The spring is zeroed when the contact
opens. Unlike a viscous regularisation (:math:`f_t \propto -v_t`), the spring
holds a load with zero velocity, so a sticking contact does not creep.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError

NormalLaw = Literal["hunt_crossley", "linear"]

_ONES = np.ones(3)


@dataclass(frozen=True)
class CoulombContact:
    r"""Spring-damper normal contact with a stick-slip Coulomb friction spring.

    Args:
        stiffness: Normal :math:`k` [N/m; N/m^p for Hunt-Crossley], > 0.
        damping: Normal :math:`d` [N s/m; N s/m^(p+1) for Hunt-Crossley], >= 0.
        friction: Coulomb coefficient :math:`\mu`, >= 0 (0: frictionless).
        tangential_stiffness: :math:`k_t` [N/m], > 0. Default (None): ``stiffness``.
        tangential_damping: :math:`d_t` [N s/m], >= 0. Default (None):
            :math:`d\sqrt{k_t/k}`, the normal direction's damping ratio for the
            same mass (equal to ``damping`` when :math:`k_t = k`). With
            Hunt-Crossley the normal numbers have other units: set both
            tangential parameters explicitly.
        law: ``"linear"`` or ``"hunt_crossley"``.
        exponent: Hunt-Crossley's :math:`p` (1.5: Hertz), > 0.

    Raises:
        SpecError: A parameter is out of range (the message names it).
    """

    stiffness: float
    damping: float
    friction: float
    tangential_stiffness: float | None = None
    tangential_damping: float | None = None
    law: NormalLaw = "linear"
    exponent: float = 1.5

    def __post_init__(self) -> None:
        k = v.positive(self.stiffness, "stiffness", "N/m")
        d = v.non_negative(self.damping, "damping", "N s/m")
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "damping", d)
        object.__setattr__(self, "friction", v.non_negative(self.friction, "friction"))
        kt = k if self.tangential_stiffness is None else self.tangential_stiffness
        kt = v.positive(kt, "tangential_stiffness", "N/m")
        object.__setattr__(self, "tangential_stiffness", kt)
        dt_ = d * (kt / k) ** 0.5 if self.tangential_damping is None else self.tangential_damping
        object.__setattr__(
            self, "tangential_damping", v.non_negative(dt_, "tangential_damping", "N s/m")
        )
        if self.law not in ("linear", "hunt_crossley"):
            raise SpecError("law", self.law, "must be 'linear' or 'hunt_crossley'")
        object.__setattr__(self, "exponent", v.positive(self.exponent, "exponent"))

    def normal_stiffness(self, load: float) -> float:
        r"""Normal :math:`d\lambda/d\delta` at a static load [N/m] (for the stiffness limit).

        For ``"linear"`` it is :math:`k`; for Hunt-Crossley
        :math:`p k \delta_s^{p-1}` at the static depth
        :math:`\delta_s = (\lambda/k)^{1/p}` under ``load`` [N].
        """
        if self.law == "linear":
            return self.stiffness
        depth = (max(load, 0.0) / self.stiffness) ** (1.0 / self.exponent)
        return self.exponent * self.stiffness * depth ** (self.exponent - 1.0)

    def forces(
        self,
        depth: np.ndarray,
        normal: np.ndarray,
        rel_velocity: np.ndarray,
        slip_state: np.ndarray,
        dt: float,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Contact forces on B for M points; updates the slip springs in place.

        Args:
            depth: Penetration, (M,) [m] (> 0: touching).
            normal: Unit normals from A to B, (M, 3).
            rel_velocity: :math:`v_B - v_A` at the contact points, (M, 3) [m/s].
            slip_state: Tangential spring elongations :math:`u`, (M, 3) [m];
                read and overwritten (keep one per contact point, zeros at first).
            dt: Time step [s] over which the slip velocity is integrated.

        Returns:
            ``(force (M, 3) [N], sliding (M,) bool)``: the force on B (normal
            plus friction) and whether each touching contact slides.
        """
        touching = depth > 0.0
        mask = touching[:, None]
        vn = (rel_velocity * normal).dot(_ONES)  # row-wise dot products (faster than einsum)
        if self.law == "linear":
            lam = depth * self.stiffness
            lam -= vn * self.damping
        else:
            lam = np.where(touching, depth, 0.0) ** self.exponent
            lam *= self.stiffness - self.damping * vn
        np.maximum(lam, 0.0, out=lam)
        lam *= touching
        tangential_velocity = rel_velocity - vn[:, None] * normal
        tangential_velocity *= mask  # open contacts: no friction, no spring
        u = slip_state
        u -= (u * normal).dot(_ONES)[:, None] * normal  # onto the current tangent plane
        u *= mask
        u += tangential_velocity * dt
        kt = self.tangential_stiffness
        trial = u * -kt  # type: ignore[operator]
        trial -= tangential_velocity * self.tangential_damping  # type: ignore[operator]
        magnitude2 = (trial * trial).dot(_ONES)
        limit = lam * self.friction
        sliding = magnitude2 > limit * limit  # only touching contacts have a nonzero trial
        if sliding.any():
            magnitude = np.sqrt(magnitude2[sliding])
            trial[sliding] *= (limit[sliding] / magnitude)[:, None]
            # on the cone boundary the spring carries the whole friction force: k_t u = -f_t
            u[sliding] = trial[sliding] * (-1.0 / kt)  # type: ignore[operator]
        trial += lam[:, None] * normal
        return trial, sliding


__all__ = ["CoulombContact", "NormalLaw"]
