"""Which TriFinger a move-cube trial runs on: the TriFingerPro (the task's robot) or the Edu.

The Real Robot Challenge 2020 ran on the TriFingerPro (trifinger_simulation's
``finger_type="trifingerpro"``): ``"pro"``, the project's ``trifingerpro``
hand (:func:`~multifinger.model.trifinger.trifingerpro`). ``"edu"`` is the
``trifinger`` hand (three example-robot-data FingerEdu fingers with the
platform's joint limits), on which the benchmark ran first; it keeps those
runs reproducible.
"""

from __future__ import annotations

from typing import Literal

from multifinger.exceptions import SpecError

#: A robot of the benchmark.
Robot = Literal["pro", "edu"]
#: The robots and the named hand (``multifinger.model.resolve.URDF_HANDS``) of each.
HANDS: dict[str, str] = {"pro": "trifingerpro", "edu": "trifinger"}
#: The task's own robot.
DEFAULT_ROBOT: Robot = "pro"
#: What each robot is, for messages and help texts.
DESCRIPTIONS: dict[str, str] = {
    "pro": "the TriFingerPro, the robot of the RRC 2020",
    "edu": "three FingerEdu fingers with the TriFingerPro's joint limits",
}


def check_robot(robot: object, field: str = "robot") -> Robot:
    """``robot`` if it is one of :data:`HANDS`.

    Raises:
        SpecError: Naming ``field``, the value and the valid robots.
    """
    if not isinstance(robot, str) or robot not in HANDS:
        valid = "; ".join(f"{k} ({v})" for k, v in DESCRIPTIONS.items())
        raise SpecError(field, robot, f"must be one of: {valid}")
    return robot  # type: ignore[return-value]


def hand_name(robot: str) -> str:
    """The named hand of ``robot`` (``"trifingerpro"`` or ``"trifinger"``)."""
    return HANDS[check_robot(robot)]


__all__ = ["DEFAULT_ROBOT", "DESCRIPTIONS", "HANDS", "Robot", "check_robot", "hand_name"]
