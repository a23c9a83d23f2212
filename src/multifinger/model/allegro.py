"""The Allegro hand shipped by example-robot-data, as a :class:`HandModel`."""

from __future__ import annotations

import functools
import importlib.metadata
import logging
from pathlib import Path
from typing import Literal

from multifinger.exceptions import ModelError
from multifinger.model.hand_model import HandModel
from multifinger.model.orientation import STANDARD_GRAVITY, Orientation
from multifinger.model.urdf_check import check_urdf_inertials

_LOG = logging.getLogger("multifinger.model")

#: Fingertip frames of the Allegro hand: index, middle, ring, thumb.
ALLEGRO_TIP_FRAMES = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")


@functools.lru_cache(maxsize=64)
def example_robot_data_file(relative: str) -> Path:
    """Locate a file installed by the ``example-robot-data`` package.

    The package ships no Python loader; its robots install under its cmeel
    prefix. The file is found from the installed distribution's file list,
    not from a hard-coded path. The answer is kept for the process (reading
    the file list costs about 24 ms; a synthesis on the Allegro asked twice).

    Args:
        relative: Path below ``share/example-robot-data/robots/``, e.g.
            ``allegro_hand_description/urdf/allegro_right_hand.urdf``.

    Raises:
        ModelError: If the package is not installed or has no such file.
    """
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        raise ModelError(
            "example-robot-data is not installed: pip install example-robot-data "
            "(a dependency of multifinger)"
        ) from None
    suffix = f"share/example-robot-data/robots/{relative}"
    for f in files:
        if str(f).replace("\\", "/").endswith(suffix):
            return Path(str(f.locate()))
    raise ModelError(f"example-robot-data has no file {suffix!r}")


def allegro_hand(
    side: Literal["right", "left"] = "right",
    *,
    orientation: Orientation | None = None,
    gravity: float = STANDARD_GRAVITY,
) -> HandModel:
    """The 16-joint Allegro hand with its four fingertip frames named.

    The URDF is used unchanged: it has no mimic joints, and its inertias load
    in Pinocchio as they are. Four of them (the distal links ``link_3.0``,
    ``link_7.0``, ``link_11.0`` and ``link_15.0``) break the triangle
    inequality (MuJoCo loads them only with ``balanceinertia``); this known
    deviation of the vendor file is accepted and logged at DEBUG level
    (:meth:`HandModel.from_urdf` logs such links as warnings).

    Args:
        side: ``"right"`` or ``"left"`` hand.
        orientation: Hand orientation with respect to the earth.
        gravity: Gravity magnitude [m/s^2].
    """
    if side not in ("right", "left"):
        raise ModelError(f"side = {side!r} is invalid: must be 'right' or 'left'")
    path = example_robot_data_file(f"allegro_hand_description/urdf/allegro_{side}_hand.urdf")
    for line in check_urdf_inertials(path, implausible_inertia="warn"):
        _LOG.debug("%s", line)
    return HandModel._from_checked_urdf(
        path, ALLEGRO_TIP_FRAMES, orientation=orientation, gravity=gravity
    )
