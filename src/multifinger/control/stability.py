"""The stability conditions of Section 3, checked when a controller is built."""

from __future__ import annotations

from multifinger.control.gains import ImpedanceGains, JointPDGains
from multifinger.exceptions import UnstableGainsError


def check_joint_gains(gains: JointPDGains) -> None:
    """Section 3.1: the PD error dynamics (35) are stable iff k_p, k_v > 0.

    :class:`JointPDGains` already refuses non-positive gains; this re-checks a
    gains object built by other means (e.g. ``dataclasses.replace``).

    Raises:
        UnstableGainsError: Naming the gain and the condition.
    """
    for name in ("kp", "kv"):
        value = getattr(gains, name)
        if not value > 0.0:
            raise UnstableGainsError(name, value, f"{name} > 0 (Section 3.1, eq. 35)")


def check_impedance_gains(gains: ImpedanceGains, stiffness: float) -> None:
    r"""Eq. (74)'s bounds, for an environment of stiffness :math:`k_e`.

    With the loop on, the Lyapunov derivative (74) is negative when
    :math:`K'_V > 0` and
    :math:`2K'_P + 2K'_P K_{F1} k_e + 2K'_V K_{F2} k_e + 2k_e > 0`. All four
    gains zero is the loop switched off, which is allowed.

    Args:
        gains: The impedance gains.
        stiffness: :math:`k_e`, the contact stiffness [N/m].

    Raises:
        UnstableGainsError: Naming the gain and the violated condition.
    """
    if not gains.enabled:
        return
    for name, value in gains.as_dict().items():
        if value < 0.0:
            raise UnstableGainsError(name, value, f"{name} >= 0")
    if not gains.kv > 0.0:
        raise UnstableGainsError(
            "kv", gains.kv, "K'_V > 0 whenever the impedance loop is on (eq. 74)"
        )
    ke = stiffness
    bound = 2 * gains.kp + 2 * gains.kp * gains.kf1 * ke + 2 * gains.kv * gains.kf2 * ke + 2 * ke
    if not bound > 0.0:
        raise UnstableGainsError(
            "kp",
            gains.kp,
            f"2K'_P + 2K'_P K_F1 k_e + 2K'_V K_F2 k_e + 2k_e > 0 (eq. 74), got {bound:.4g} "
            f"with k_e = {ke:g} N/m",
        )
