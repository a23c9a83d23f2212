"""Shared fixtures: hand models built once per session, seeded RNGs."""

from __future__ import annotations

import numpy as np
import pytest

from multifinger.model import HandModel, allegro_hand
from multifinger.spec import PRESETS, preset

PRESET_NAMES = tuple(PRESETS)


@pytest.fixture(scope="session")
def paper_model() -> HandModel:
    return HandModel.from_spec(preset("paper"))


@pytest.fixture(scope="session", params=PRESET_NAMES)
def preset_model(request: pytest.FixtureRequest) -> HandModel:
    return HandModel.from_spec(preset(request.param))


@pytest.fixture(scope="session", params=(*PRESET_NAMES, "allegro"))
def any_model(request: pytest.FixtureRequest) -> HandModel:
    if request.param == "allegro":
        return allegro_hand()
    return HandModel.from_spec(preset(request.param))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_state(model: HandModel, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Random (q, v, a) inside the joint limits, with O(1) rad/s velocities."""
    lo = model.model.lowerPositionLimit
    hi = model.model.upperPositionLimit
    q = rng.uniform(lo, hi)
    v = rng.uniform(-2.0, 2.0, model.nv)
    a = rng.uniform(-5.0, 5.0, model.nv)
    return q, v, a
