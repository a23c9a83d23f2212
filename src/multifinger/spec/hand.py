"""A whole hand: a palm and N three-phalanx fingers."""

from __future__ import annotations

from dataclasses import dataclass

from multifinger import validation as v
from multifinger.exceptions import SpecError
from multifinger.spec.finger import JOINT_SUFFIXES, FingerSpec
from multifinger.spec.palm import PalmSpec


@dataclass(frozen=True)
class HandSpec:
    """A multi-finger hand: palm plus fingers, in SI units.

    Finger ``i`` (1-based) gets the URDF joints ``f{i}_mcp``, ``f{i}_pip``,
    ``f{i}_dip`` and the fingertip frame ``f{i}_tip``; the joint vector q is
    finger-major in that order.

    Args:
        name: Hand name, used as the URDF robot name.
        palm: The palm.
        fingers: One to :data:`~multifinger.validation.MAX_FINGERS` (100)
            fingers.
    """

    name: str
    palm: PalmSpec
    fingers: tuple[FingerSpec, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "name", v.name(self.name, "name"))
        if not isinstance(self.palm, PalmSpec):
            raise SpecError("palm", self.palm, "must be a PalmSpec")
        fingers = self.fingers
        if isinstance(fingers, (str, bytes)) or not hasattr(fingers, "__len__"):
            raise SpecError("fingers", fingers, "must be a list of fingers")
        if len(fingers) < 1:
            raise SpecError("fingers", "<0 fingers>", "a hand needs at least 1 finger")
        if len(fingers) > v.MAX_FINGERS:
            raise SpecError(
                "fingers",
                f"<{len(fingers)} fingers>",
                f"a hand has at most {v.MAX_FINGERS} fingers ({3 * v.MAX_FINGERS} joints)",
            )
        for i, f in enumerate(fingers):
            if not isinstance(f, FingerSpec):
                raise SpecError(f"fingers[{i}]", f, "must be a FingerSpec")
        object.__setattr__(self, "fingers", tuple(fingers))

    @property
    def n_fingers(self) -> int:
        """Number of fingers."""
        return len(self.fingers)

    @property
    def n_joints(self) -> int:
        """Number of joints (3 per finger)."""
        return 3 * len(self.fingers)

    def joint_names(self) -> list[str]:
        """Joint names in q order: ``f1_mcp, f1_pip, f1_dip, f2_mcp, ...``."""
        return [f"f{i}_{s}" for i in range(1, self.n_fingers + 1) for s in JOINT_SUFFIXES]

    def tip_frames(self) -> list[str]:
        """Fingertip frame names ``f1_tip ... fN_tip``."""
        return [f"f{i}_tip" for i in range(1, self.n_fingers + 1)]
