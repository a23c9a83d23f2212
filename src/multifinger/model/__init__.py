"""Hand models on Pinocchio."""

from multifinger.model.allegro import ALLEGRO_TIP_FRAMES, allegro_hand, example_robot_data_file
from multifinger.model.hand_model import HandModel
from multifinger.model.orientation import STANDARD_GRAVITY, Orientation
from multifinger.model.trifinger import (
    TRIFINGER_TIP_FRAMES,
    TRIFINGER_UPRIGHT,
    trifinger,
    trifinger_urdf_string,
)

__all__ = [
    "ALLEGRO_TIP_FRAMES",
    "STANDARD_GRAVITY",
    "TRIFINGER_TIP_FRAMES",
    "TRIFINGER_UPRIGHT",
    "HandModel",
    "Orientation",
    "allegro_hand",
    "example_robot_data_file",
    "trifinger",
    "trifinger_urdf_string",
]
