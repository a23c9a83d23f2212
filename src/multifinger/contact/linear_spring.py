"""The paper's contact: a linear spring from each fingertip to an object point."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from multifinger import validation as v
from multifinger.contact.contact_model import CONTACT_LAWS, ContactModel
from multifinger.exceptions import SpecError
from multifinger.jit import jit

if TYPE_CHECKING:
    from multifinger.model.hand_model import HandModel

#: Default object stiffness [N/m]. The paper gives no value; see docs/control.md.
DEFAULT_OBJECT_STIFFNESS = 1.0


@jit
def _spring_forces(
    positions: np.ndarray, anchors: np.ndarray, gain: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover - compiled
    """``out = gain (positions - anchors)`` for (P, N, 3) positions (compiled)."""
    for p in range(positions.shape[0]):
        for i in range(positions.shape[1]):
            for a in range(3):
                out[p, i, a] = (positions[p, i, a] - anchors[i, a]) * gain[i]


@dataclass(frozen=True)
class LinearSpring(ContactModel):
    r"""Eqs (10)-(12): :math:`F_{tip_i} = k_{object}\,(X_{tip_i} - X_{object_i})`.

    A bilateral spring that acts at all times, as the paper writes it: the
    fingertip is tied to its object point, pulled towards it from afar and
    pushed back once past it. A fingertip whose anchor is None has no spring
    (the paper's Test 2 gives an object point for fingertip 1 only).

    Args:
        stiffness: :math:`k_{object}` [N/m], > 0.
        anchors: Object point of each fingertip [m], or None for no spring.
    """

    stiffness: float
    anchors: tuple[tuple[float, float, float] | None, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness", v.positive(self.stiffness, "stiffness", "N/m"))
        anchors = self.anchors
        if isinstance(anchors, np.ndarray):
            anchors = anchors.tolist()
        if not isinstance(anchors, Sequence) or len(anchors) < 1:
            raise SpecError("anchors", anchors, "must be a list of one 3-vector per fingertip")
        object.__setattr__(
            self,
            "anchors",
            tuple(
                None if a is None else v.vector(a, f"anchors[{i}]", 3, "m")
                for i, a in enumerate(anchors)
            ),
        )
        if all(a is None for a in self.anchors):
            raise SpecError("anchors", anchors, "at least one fingertip needs an object point")
        active = np.array([a is not None for a in self.anchors], dtype=float)[:, None]
        points = np.array([a if a is not None else (0.0, 0.0, 0.0) for a in self.anchors])
        object.__setattr__(self, "_anchor_array", points)
        object.__setattr__(self, "_gain", self.stiffness * active)  # k per tip, 0 if none

    @property
    def n_fingers(self) -> int:  # type: ignore[override]
        """Number of fingertips."""
        return len(self.anchors)

    @property
    def stiffness_scale(self) -> float:
        """:math:`k_{object}` [N/m]."""
        return self.stiffness

    def forces(self, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Eqs (10)-(12) for every fingertip [N]."""
        return self._gain * (positions - self._anchor_array)  # type: ignore[attr-defined]

    def forces_into(self, positions: np.ndarray, velocities: np.ndarray, out: np.ndarray) -> None:
        """Eqs (10)-(12) written into ``out``."""
        np.subtract(positions, self._anchor_array, out=out)  # type: ignore[attr-defined]
        out *= self._gain  # type: ignore[attr-defined]

    def forces_kernel(
        self, positions: np.ndarray, velocities: np.ndarray, out: np.ndarray
    ) -> Callable[[], None]:
        """Eqs (10)-(12) into ``out`` from the bound ``positions``: one compiled call.

        ``positions`` and ``out`` are (N, 3) or a batch (P, N, 3) (views into
        the simulators' buffers, possibly strided).
        """
        anchors, gain = self._anchor_array, self._gain[:, 0]  # type: ignore[attr-defined]
        pos3 = positions if positions.ndim == 3 else positions[None]
        out3 = out if out.ndim == 3 else out[None]

        def kernel() -> None:
            _spring_forces(pos3, anchors, gain, out3)

        return kernel

    def reference_points(self) -> np.ndarray:
        """The object points [m] (zeros for fingertips without a spring)."""
        return self._anchor_array.copy()  # type: ignore[attr-defined]


def _anchors(data: Any, path: str) -> dict[str, tuple[float, ...]]:
    if not isinstance(data, dict) or not data:
        raise SpecError(path, data, "must be a table of fingertip = [x, y, z] [m]")
    return {k: v.vector(x, f"{path}.{k}", 3, "m") for k, x in data.items()}


@CONTACT_LAWS.register("linear_spring")
@dataclass(frozen=True)
class LinearSpringSpec:
    """The paper's contact (eqs 10-12): a spring from each listed tip to its object point.

    Args:
        stiffness: k_object [N/m].
        anchors: Fingertip frame name -> object point in the hand base frame [m].
    """

    anchors: dict[str, tuple[float, float, float]]
    stiffness: float = DEFAULT_OBJECT_STIFFNESS
    model: Literal["linear_spring"] = "linear_spring"

    @staticmethod
    def toml_fields() -> dict[str, Callable[[Any, str], Any]]:
        """Builders of the nested TOML fields."""
        return {"anchors": _anchors}

    def object_description(self) -> dict[str, Any]:
        """The JSON form the viewer draws (stored in a result's ``metadata["object"]``)."""
        return {"model": "linear_spring", "anchors": {k: list(a) for k, a in self.anchors.items()}}

    def build(self, hand: HandModel) -> ContactModel:
        """The contact model for ``hand``'s fingertips."""
        if not isinstance(self.anchors, dict) or not self.anchors:
            raise SpecError("anchors", self.anchors, "must map fingertip names to object points")
        for name in self.anchors:
            if name not in hand.tip_frames:
                raise SpecError(
                    f"anchors.{name}",
                    self.anchors[name],
                    f"unknown fingertip; valid: {', '.join(hand.tip_frames)}",
                )
        points = [self.anchors.get(name) for name in hand.tip_frames]
        return LinearSpring(self.stiffness, points)
