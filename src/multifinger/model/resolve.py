"""One way from a hand's name to its :class:`HandModel`: presets, named URDF hands, TOML files.

:func:`resolve_hand` is what the CLI, the scenarios (``hand = "..."``) and the
viewer call. The names it knows are the spec presets
(:data:`~multifinger.spec.PRESETS`) and the named URDF hands of
:data:`URDF_HANDS`; anything else must be a hand TOML file. Adding a named
URDF hand is one line::

    URDF_HANDS.register("my_hand")(NamedHand(my_hand, my_hand_urdf))
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from multifinger.exceptions import SpecError
from multifinger.model.allegro import allegro_hand, example_robot_data_file
from multifinger.model.hand_model import HandModel
from multifinger.model.orientation import STANDARD_GRAVITY, Orientation
from multifinger.model.reuse import reused, reusing
from multifinger.model.trifinger import trifinger, trifingerpro
from multifinger.registry import Registry
from multifinger.spec import PRESETS, HandSpec, load_spec, preset


@dataclass(frozen=True)
class NamedHand:
    """A hand known by name, loaded from a URDF file.

    Attributes:
        load: ``load(orientation=..., gravity=...)`` returns the hand's model.
        urdf: Returns the URDF file (the viewer draws its meshes), or None
            for a hand composed in memory (the viewer draws it from its model).
    """

    load: Callable[..., HandModel]
    urdf: Callable[[], Path | None]


def allegro_urdf(side: str = "right") -> Path:
    """The Allegro URDF shipped by example-robot-data."""
    return example_robot_data_file(f"allegro_hand_description/urdf/allegro_{side}_hand.urdf")


#: Named URDF hands: name -> :class:`NamedHand` (one ``register`` line per hand).
URDF_HANDS: Registry[NamedHand] = Registry("named URDF hand", key="hand")
URDF_HANDS.register("allegro")(NamedHand(allegro_hand, allegro_urdf))
URDF_HANDS.register("trifinger")(NamedHand(trifinger, lambda: None))
URDF_HANDS.register("trifingerpro")(NamedHand(trifingerpro, lambda: None))


#: Prefix of a hand given by its URDF file (a scenario's ``hand = { urdf = ..., tips = [...] }``):
#: ``urdf:`` then a JSON object ``{"urdf": PATH, "tips": [...], "tip_radius": R}``.
URDF_PREFIX = "urdf:"


def urdf_hand_name(urdf: str, tips: list[str], tip_radius: float | list[float] | None) -> str:
    """The name :func:`resolve_hand` loads as the URDF ``urdf`` with fingertip frames ``tips``."""
    import json

    return URDF_PREFIX + json.dumps({"urdf": urdf, "tips": tips, "tip_radius": tip_radius})


def parse_urdf_hand(name: str) -> tuple[str, list[str], float | list[float] | None]:
    """``(urdf, tips, tip_radius)`` of a name made by :func:`urdf_hand_name`."""
    import json

    d = json.loads(name.removeprefix(URDF_PREFIX))
    return str(d["urdf"]), [str(t) for t in d["tips"]], d.get("tip_radius")


def hand_names() -> list[str]:
    """Every hand name :func:`resolve_hand` knows: the presets, then the named URDF hands."""
    return [*PRESETS, *URDF_HANDS.names()]


def _valid_names() -> str:
    """The valid hand names, for messages."""
    return (
        f"must be a preset ({', '.join(PRESETS)}), a named hand "
        f"({', '.join(URDF_HANDS.names())}) or a hand TOML file"
    )


def resolve_hand(
    name: str | Path | HandSpec,
    *,
    base_dir: str | Path = ".",
    orientation: Orientation | None = None,
    gravity: float = STANDARD_GRAVITY,
    field: str = "hand",
) -> HandModel:
    """The :class:`HandModel` of a hand given by name, TOML path or specification.

    Args:
        name: A preset (``paper``, ``three``, ``five``), a named URDF hand
            (:data:`URDF_HANDS`, e.g. ``allegro``), a hand TOML file (``.toml``
            or an existing file), or a :class:`~multifinger.spec.HandSpec`.
        base_dir: Folder a relative TOML path is taken from (a scenario's folder).
        orientation: Hand orientation with respect to the earth (default upright).
        gravity: Gravity magnitude [m/s^2].
        field: Field or argument named in the error (``hand``, ``SPEC``, ...).

    Raises:
        SpecError: If ``name`` is none of these; the message lists the valid names.
        SpecFileError: If the TOML file cannot be read or parsed.
        ModelError: If a named hand cannot be loaded (e.g. its package is missing).

    Inside :func:`~multifinger.model.reuse.reusing_models` (a campaign's
    chunk of runs) a hand asked for again with the same arguments is the one
    built before.
    """
    if reusing():
        what = repr(name) if isinstance(name, HandSpec) else (type(name).__name__, str(name))
        key = ("resolve_hand", what, str(base_dir), repr(orientation), repr(gravity), field)
        return reused(
            key,
            lambda: _resolve_hand(
                name, base_dir=base_dir, orientation=orientation, gravity=gravity, field=field
            ),
        )
    return _resolve_hand(
        name, base_dir=base_dir, orientation=orientation, gravity=gravity, field=field
    )


def _resolve_hand(
    name: str | Path | HandSpec,
    *,
    base_dir: str | Path,
    orientation: Orientation | None,
    gravity: float,
    field: str,
) -> HandModel:
    if isinstance(name, HandSpec):
        return HandModel.from_spec(name, orientation=orientation, gravity=gravity)
    if not isinstance(name, (str, Path)) or not str(name):
        raise SpecError(field, name, _valid_names())
    text = str(name)
    if text in PRESETS:
        return HandModel.from_spec(preset(text), orientation=orientation, gravity=gravity)
    if text in URDF_HANDS:
        return URDF_HANDS.get(text).load(orientation=orientation, gravity=gravity)
    if text.startswith(URDF_PREFIX):
        urdf, tips, radius = parse_urdf_hand(text)
        file = Path(urdf) if Path(urdf).is_absolute() else Path(base_dir) / urdf
        radii = None if radius is None else np.broadcast_to(radius, (len(tips),)).tolist()
        return HandModel.from_urdf(
            file, tips, orientation=orientation, gravity=gravity, tip_radii=radii
        )
    path = Path(text)
    if not path.is_absolute():
        path = Path(base_dir) / path
    if path.suffix.lower() == ".toml" or path.is_file():
        return HandModel.from_spec(load_spec(path), orientation=orientation, gravity=gravity)
    raise SpecError(field, text, _valid_names())


__all__ = [
    "URDF_HANDS",
    "URDF_PREFIX",
    "NamedHand",
    "allegro_urdf",
    "hand_names",
    "parse_urdf_hand",
    "resolve_hand",
    "urdf_hand_name",
]
