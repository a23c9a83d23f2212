"""Controller gains: the joint PD of eq. (33) and the impedance gains of eqs (54)-(56)."""

from __future__ import annotations

from dataclasses import dataclass

from multifinger import validation as v


@dataclass(frozen=True)
class JointPDGains:
    r"""PD gains of the computed-torque joint loop, eq. (33).

    The closed-loop error obeys :math:`\ddot e + k_v \dot e + k_p e = 0`
    (eq. 35), stable for all :math:`k_p, k_v > 0`.

    Args:
        kp: Proportional gain :math:`k_p` [1/s^2], > 0.
        kv: Derivative gain :math:`k_v` [1/s], > 0.
    """

    kp: float
    kv: float

    def __post_init__(self) -> None:
        # Section 3.1: the error dynamics are stable for all positive gains.
        object.__setattr__(self, "kp", v.positive(self.kp, "kp", "1/s^2; Section 3.1"))
        object.__setattr__(self, "kv", v.positive(self.kv, "kv", "1/s; Section 3.1"))

    @classmethod
    def from_time_constant(
        cls, time_constant: float = 0.1, damping_ratio: float = 1.0
    ) -> JointPDGains:
        r"""Gains for a closed-loop time constant: :math:`\omega_n = 1/T`.

        :math:`k_p = \omega_n^2`, :math:`k_v = 2\zeta\omega_n`; the paper's
        T = 0.1 s, :math:`\zeta = 1` give :math:`k_p = 100`, :math:`k_v = 20`.

        Args:
            time_constant: T [s], > 0.
            damping_ratio: :math:`\zeta`, > 0 (1 is critically damped).
        """
        t = v.positive(time_constant, "time_constant", "s")
        z = v.positive(damping_ratio, "damping_ratio")
        wn = 1.0 / t
        return cls(kp=wn * wn, kv=2.0 * z * wn)

    @property
    def natural_frequency(self) -> float:
        r""":math:`\omega_n = \sqrt{k_p}` [rad/s]."""
        return self.kp**0.5

    @property
    def damping_ratio(self) -> float:
        r""":math:`\zeta = k_v / (2\omega_n)`."""
        return self.kv / (2.0 * self.kp**0.5)


#: The paper's joint gains (Section 3.1): k_p = 100, k_v = 20.
PAPER_JOINT_GAINS = JointPDGains(kp=100.0, kv=20.0)

#: Names of the impedance gains, in the paper's order (eqs 54-56).
IMPEDANCE_GAIN_NAMES = ("kf1", "kf2", "kp", "kv")


@dataclass(frozen=True)
class ImpedanceGains:
    r"""Gains of the impedance outer loop, eqs (54)-(56).

    :math:`\Delta X_D = X_D - X - K_{F1} F`,
    :math:`\Delta\dot X_D = \dot X_D - \dot X - K_{F2} F`,
    :math:`\tau_{imp} = J^T (K'_P \Delta X_D + K'_V \Delta\dot X_D)`.
    Each gain multiplies the 3x3 identity. The paper gives no units; ours are SI.
    All four zero switches the loop off (the paper's "without impedance" run).

    Args:
        kf1: :math:`K_{F1}`, force to position offset [m/N], >= 0.
        kf2: :math:`K_{F2}`, force to velocity offset [m/(N s)], >= 0.
        kp: :math:`K'_P`, task-space stiffness [N/m], >= 0.
        kv: :math:`K'_V`, task-space damping [N s/m], >= 0.
    """

    kf1: float
    kf2: float
    kp: float
    kv: float

    def __post_init__(self) -> None:
        units = {"kf1": "m/N", "kf2": "m/(N s)", "kp": "N/m", "kv": "N s/m"}
        for name in IMPEDANCE_GAIN_NAMES:
            object.__setattr__(self, name, v.non_negative(getattr(self, name), name, units[name]))

    @property
    def enabled(self) -> bool:
        """False when all four gains are zero (the loop is off)."""
        return any(getattr(self, n) != 0.0 for n in IMPEDANCE_GAIN_NAMES)

    def as_dict(self) -> dict[str, float]:
        """Gain name -> value."""
        return {n: getattr(self, n) for n in IMPEDANCE_GAIN_NAMES}


#: The paper's GA result (Section 4.2): K_F1 = 1.8089, K_F2 = K'_P = K'_V = 1.
PAPER_IMPEDANCE_GAINS = ImpedanceGains(kf1=1.8089, kf2=1.0, kp=1.0, kv=1.0)
#: The impedance loop switched off.
NO_IMPEDANCE = ImpedanceGains(kf1=0.0, kf2=0.0, kp=0.0, kv=0.0)
