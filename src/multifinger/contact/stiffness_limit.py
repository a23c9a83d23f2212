r"""The stiffness limit of explicit contact integration.

An undamped contact spring :math:`k` on the lightest body :math:`m` touching it
oscillates at :math:`\omega = \sqrt{k/m}`; the semi-implicit Euler plant step
:math:`h = dt/\mathrm{substeps}` resolves it only while
:math:`\omega h \le 0.3` (measured: at :math:`\omega h \approx 1` a resting
body bounces, above about 2 it diverges; see docs/friction.md). Hence

.. math::

    k_{max} = m\,(0.3/h)^2, \qquad
    \mathrm{substeps}_{needed} = \lceil \omega\,dt / 0.3 \rceil .
"""

from __future__ import annotations

import math

from multifinger import validation as v
from multifinger.exceptions import ContactStiffnessError, SpecError

#: Largest :math:`\omega h` accepted by :func:`check_contact_stiffness`.
STABLE_OMEGA_DT = 0.3


def max_contact_stiffness(mass: float, dt: float, substeps: int = 1) -> float:
    """Largest stable contact stiffness [N/m] for a body of ``mass`` [kg] at step ``dt`` [s]."""
    h = dt / substeps
    return mass * (STABLE_OMEGA_DT / h) ** 2


def check_contact_stiffness(
    stiffness: float,
    mass: float,
    dt: float,
    substeps: int = 1,
    field: str = "stiffness",
) -> float:
    r"""Refuse a contact stiffness the explicit step cannot resolve.

    Args:
        stiffness: Contact stiffness :math:`k` [N/m], > 0.
        mass: Mass of the lightest body the contact touches [kg], > 0.
        dt: Control (outer) time step [s], > 0.
        substeps: Plant substeps per ``dt``, >= 1.
        field: Name of the stiffness field, for the error.

    Returns:
        :math:`\omega h = \sqrt{k/m}\,dt/\mathrm{substeps}` (<= 0.3).

    Raises:
        ContactStiffnessError: :math:`\omega h > 0.3`; it gives the largest
            stable stiffness at these substeps and the substeps ``stiffness``
            needs.
        SpecError: An argument is not a positive number.
    """
    k = v.positive(stiffness, field, "N/m")
    m = v.positive(mass, "mass", "kg")
    step = v.positive(dt, "dt", "s")
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise SpecError("substeps", substeps, "must be an integer >= 1")
    omega_h = math.sqrt(k / m) * step / substeps
    if omega_h > STABLE_OMEGA_DT:
        needed = math.ceil(math.sqrt(k / m) * step / STABLE_OMEGA_DT)
        raise ContactStiffnessError(field, k, max_contact_stiffness(m, step, substeps), needed)
    return omega_h


__all__ = ["STABLE_OMEGA_DT", "check_contact_stiffness", "max_contact_stiffness"]
