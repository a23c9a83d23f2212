r"""Torsional friction over a fingertip's contact patch (soft-finger contacts in the plant).

A fingertip pressed with normal force :math:`N` touches over a patch of
radius :math:`a` (a parameter, ``contact.patch_radius``), not at a point, so
friction also resists the object's spin about the contact normal. Slip
everywhere on the patch, with Coulomb's law point by point, gives the
largest torsional moment

.. math::

    M_{\max} = \mu \int_{\mathrm{patch}} \rho\, p(\rho)\, dA = c\, \mu N a, \qquad
    c = \tfrac{2}{3} \text{ (uniform pressure)}, \quad
    c = \tfrac{3\pi}{16} \text{ (Hertzian pressure } p \propto \sqrt{1 - \rho^2/a^2}\text{)},

so the torsional coefficient is :math:`\mu_t = c\,\mu\,a` [m] (the default
pressure is Hertzian: an elastic fingertip sphere). The patch radius is a
fixed parameter, not :math:`\sqrt{R\delta}` of the penalty contact's
penetration: the penalty depth depends on the chosen stiffness rather than
on the fingertip's material, and a fixed :math:`a` keeps the soft-finger
cone a cone (the moment limit proportional to :math:`N`), as the allocator
assumes.

The law (:func:`~multifinger.objects.kernels.soft_point`) is the stick-slip
spring of the point contact with a torsional spring beside it: the relative
spin :math:`s = (\omega_{tip} - \omega_{obj}) \cdot n` is integrated into an
angle :math:`\theta`, the trial moment is :math:`-k_\theta \theta - d_\theta s`,
and the tangential force and the moment are limited together by the
ellipsoidal limit surface (Howe and Cutkosky; Kao, Lynch and Burdick),

.. math::

    \left(\frac{\|f_t\|}{\mu N}\right)^2 + \left(\frac{m}{\mu_t N}\right)^2 \le 1,

both scaled back onto it when the trial leaves it (the springs reset to the
limited values, as the point law does). :math:`k_\theta = k_t a^2 / 2` and
:math:`d_\theta = d_t a^2 / 2` by default: a tangential stiffness spread
uniformly over the patch, twisted by :math:`\theta`, gives
:math:`\int (k_t/A)\,\rho^2\theta\, dA = k_t a^2 \theta / 2`.

What is not modelled: the fingertip's own spin (:math:`\omega_{tip} = 0`,
as the point law ignores the sphere's rotation), and the moment's reaction on
the finger (the hand's plant takes point forces only; the reaction is
:math:`-m\,n` on the fingertip link, a few mN m against joint torques of
tens to hundreds of mN m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from multifinger import validation as v
from multifinger.exceptions import SpecError

#: Patch pressure profiles and their constants c in M_max = c mu N a.
PRESSURE_CONSTANTS = {"hertz": 3.0 * math.pi / 16.0, "uniform": 2.0 / 3.0}

PatchPressure = Literal["hertz", "uniform"]


@dataclass(frozen=True)
class TorsionalPatch:
    """A fingertip's contact patch: its radius, pressure profile and torsional spring.

    Args:
        radius: Patch radius a [m], > 0.
        pressure: ``"hertz"`` (default) or ``"uniform"``: the constant c of
            the largest moment ``c mu N a``.
        stiffness: Torsional spring k_theta [N m/rad] (default: k_t a^2 / 2
            of the law it is used with).
        damping: Torsional damping [N m s/rad] (default: d_t a^2 / 2).

    Raises:
        SpecError: A field out of range (the message names it).
    """

    radius: float
    pressure: PatchPressure = "hertz"
    stiffness: float | None = None
    damping: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", v.in_range(self.radius, "patch_radius", 1e-6, 0.05, "m"))
        if self.pressure not in PRESSURE_CONSTANTS:
            raise SpecError("patch_pressure", self.pressure, "must be 'hertz' or 'uniform'")
        if self.stiffness is not None:
            v.positive(self.stiffness, "torsional_stiffness", "N m/rad")
        if self.damping is not None:
            v.non_negative(self.damping, "torsional_damping", "N m s/rad")

    @property
    def constant(self) -> float:
        """The constant c of ``M_max = c mu N a``: 3 pi / 16 (Hertz) or 2 / 3 (uniform)."""
        return PRESSURE_CONSTANTS[self.pressure]

    def torsional_friction(self, friction: float) -> float:
        """mu_t = c mu a [m]: the largest moment per newton of normal force."""
        return self.constant * float(friction) * self.radius

    def parameters(self, law: object) -> np.ndarray:
        """The kernel's packed ``(mu_t, k_theta, d_theta, 1)`` for a fingertip law (4,).

        Args:
            law: The :class:`~multifinger.contact.CoulombContact` it acts with
                (its friction, tangential stiffness and damping).
        """
        half_a2 = 0.5 * self.radius**2
        kt, dt_ = law.tangential_stiffness, law.tangential_damping  # type: ignore[attr-defined]
        k = self.stiffness if self.stiffness is not None else kt * half_a2
        d = self.damping if self.damping is not None else dt_ * half_a2
        return np.array([self.torsional_friction(law.friction), k, d, 1.0])  # type: ignore[attr-defined]


#: The packed parameters of point contacts (no patch): the kernel's torsion is off.
NO_PATCH = np.zeros(4)


__all__ = ["NO_PATCH", "PRESSURE_CONSTANTS", "PatchPressure", "TorsionalPatch"]
