"""Registries of pluggable kinds: lookups, messages, and a kind added from outside."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from multifinger.contact import CONTACT_LAWS, ContactModel, LinearSpring
from multifinger.exceptions import SpecError
from multifinger.registry import Registry
from multifinger.scenarios import loads_scenario
from multifinger.scenarios.references import REFERENCE_TYPES
from multifinger.viz.viewer import ViewObject


def test_lookup_lists_the_valid_names() -> None:
    reg: Registry[type] = Registry("widget", key="kind")
    reg.register("b")(int)
    reg.register("a")(float)
    assert reg.names() == ["a", "b"] and "a" in reg and len(reg) == 2
    assert reg.get("a") is float
    with pytest.raises(SpecError, match=r"kind = 'c' is invalid: must be a widget: one of a, b"):
        reg.get("c")
    with pytest.raises(SpecError, match=r"x.kind = '<missing>'"):
        reg.get(None, "x.kind")
    with pytest.raises(ValueError, match="registered twice"):
        reg.register("a")(str)


def test_builtin_kinds_are_registered() -> None:
    assert {"linear_spring", "spring_damper"} <= set(CONTACT_LAWS)
    assert {"sine", "step", "point_to_point", "tip"} <= set(REFERENCE_TYPES)


def test_a_contact_law_added_in_one_place_loads_from_toml_and_views() -> None:
    """A new kind: one registered class, nothing changed in the loader or the viewer."""

    @dataclass(frozen=True)
    class HalfSpring:
        anchors: dict[str, Any]
        stiffness: float = 2.0
        model: str = "half_spring"

        @staticmethod
        def toml_fields() -> dict[str, Any]:
            return {}

        def object_description(self) -> dict[str, Any]:
            return {"model": "linear_spring", "anchors": self.anchors}

        def build(self, hand) -> ContactModel:
            return LinearSpring(self.stiffness / 2, [self.anchors.get(t) for t in hand.tip_frames])

    CONTACT_LAWS.register("half_spring")(HalfSpring)
    try:
        sc = loads_scenario(
            """
name = "plugged"
hand = "paper"
duration = 0.1
[reference]
type = "step"
final = 0.1
[contact]
model = "half_spring"
anchors = { f1_tip = [0.118, 0.1527, -0.025] }
"""
        )
        sim, _ = sc.build()
        assert sim.contact.stiffness == 1.0
        view = ViewObject.from_any(sc.contact)
        assert view.kind == "points" and np.allclose(
            view.anchors["f1_tip"], [0.118, 0.1527, -0.025]
        )
    finally:
        CONTACT_LAWS._entries.pop("half_spring")
