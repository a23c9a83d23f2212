"""Hand models on Pinocchio."""

from multifinger.model.allegro import ALLEGRO_TIP_FRAMES, allegro_hand, example_robot_data_file
from multifinger.model.hand_model import HandModel
from multifinger.model.orientation import STANDARD_GRAVITY, Orientation
from multifinger.model.resolve import URDF_HANDS, NamedHand, hand_names, resolve_hand
from multifinger.model.trifinger import (
    TRIFINGER_TIP_FRAMES,
    TRIFINGER_UPRIGHT,
    TRIFINGERPRO_TIP_FRAMES,
    trifinger,
    trifinger_urdf_string,
    trifingerpro,
    trifingerpro_urdf_string,
)

__all__ = [
    "ALLEGRO_TIP_FRAMES",
    "STANDARD_GRAVITY",
    "TRIFINGERPRO_TIP_FRAMES",
    "TRIFINGER_TIP_FRAMES",
    "TRIFINGER_UPRIGHT",
    "URDF_HANDS",
    "HandModel",
    "NamedHand",
    "Orientation",
    "allegro_hand",
    "example_robot_data_file",
    "hand_names",
    "resolve_hand",
    "trifinger",
    "trifinger_urdf_string",
    "trifingerpro",
    "trifingerpro_urdf_string",
]
