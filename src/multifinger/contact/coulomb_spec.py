"""Scenario section of the frictional fingertip–object contact (``model = "coulomb"``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from multifinger import validation as v
from multifinger.contact.contact_model import CONTACT_LAWS
from multifinger.contact.coulomb_contact import CoulombContact
from multifinger.exceptions import SpecError
from multifinger.objects.torsional_patch import TorsionalPatch


@CONTACT_LAWS.register("coulomb")
@dataclass(frozen=True)
class CoulombContactSpec:
    """Fingertip spheres against a free ``[object]``: spring-damper normal, stick-slip friction.

    Args:
        stiffness: Normal stiffness k [N/m] (N/m^p for Hunt-Crossley).
        damping: Normal damping d [N s/m].
        friction: The plant's true Coulomb coefficient μ (the controller's
            estimate is ``[grasp].friction``).
        tangential_stiffness: Friction spring k_t [N/m] (default: ``stiffness``).
        tangential_damping: Friction spring damping [N s/m] (default: see
            :class:`~multifinger.contact.CoulombContact`).
        law: ``"linear"`` or ``"hunt_crossley"``.
        exponent: Hunt-Crossley exponent p.
        tip_radius: Fingertip sphere radius [m] (default: the hand's own, 0
            for URDF hands without one).
        patch_radius: Radius of each fingertip's contact patch [m]; > 0 makes
            the contacts soft fingers with torsional friction (0, the
            default: point contacts). See
            :mod:`multifinger.objects.torsional_patch`.
        patch_pressure: ``"hertz"`` (default) or ``"uniform"``: the largest
            torsional moment is (3 pi / 16) mu N a or (2 / 3) mu N a.
        torsional_stiffness: The patch's torsional spring [N m/rad] (default:
            k_t a^2 / 2).
        links: The finger links against the object with the same law
            (:mod:`multifinger.simulation.link_contacts`): ``true`` (the
            default: every finger link's capsule), ``false`` (the fingertips
            only: a finger passes through the object), or a list of link
            names (only those).
    """

    stiffness: float = 1000.0
    damping: float = 1.0
    friction: float = 0.8
    tangential_stiffness: float | None = None
    tangential_damping: float | None = None
    law: Literal["linear", "hunt_crossley"] = "linear"
    exponent: float = 1.5
    tip_radius: float | None = None
    patch_radius: float = 0.0
    patch_pressure: Literal["hertz", "uniform"] = "hertz"
    torsional_stiffness: float | None = None
    links: bool | tuple[str, ...] = True
    model: Literal["coulomb"] = "coulomb"

    def __post_init__(self) -> None:
        self.contact_law()  # validates every field, naming it
        if self.tip_radius is not None:
            v.in_range(self.tip_radius, "tip_radius", 0.0, 0.1, "m")
        v.in_range(self.patch_radius, "patch_radius", 0.0, 0.05, "m")
        if self.patch_radius == 0.0 and self.torsional_stiffness is not None:
            raise SpecError(
                "torsional_stiffness",
                self.torsional_stiffness,
                "needs patch_radius > 0 (point contacts have no torsion)",
            )
        self.patch()
        links = self.links
        if isinstance(links, list):
            links = tuple(links)
            object.__setattr__(self, "links", links)
        if not isinstance(links, bool) and not (
            isinstance(links, tuple) and all(isinstance(x, str) and x for x in links)
        ):
            raise SpecError("links", links, "must be true, false or a list of finger link names")

    def patch(self) -> TorsionalPatch | None:
        """The fingertips' contact patch (soft fingers), or None for point contacts."""
        if self.patch_radius == 0.0:
            return None
        return TorsionalPatch(
            float(self.patch_radius), self.patch_pressure, self.torsional_stiffness
        )

    @staticmethod
    def toml_fields() -> dict[str, Any]:
        """Builders of the nested TOML fields (none)."""
        return {}

    #: This law acts between the fingertips and a free object (``[object]``).
    free_object = True

    def contact_law(self) -> CoulombContact:
        """The law the simulator applies."""
        return CoulombContact(
            stiffness=self.stiffness,
            damping=self.damping,
            friction=self.friction,
            tangential_stiffness=self.tangential_stiffness,
            tangential_damping=self.tangential_damping,
            law=self.law,
            exponent=self.exponent,
        )

    def object_description(self) -> dict[str, Any]:
        """Nothing fixed to draw: the free object draws itself."""
        return {"model": "coulomb"}

    def build(self, hand: object) -> None:
        """A free-object law has no fixed-object contact model.

        Raises:
            SpecError: Always: the scenario needs an ``[object]`` for it.
        """
        raise SpecError(
            "model", "coulomb", "acts between the fingertips and a free object: add an [object]"
        )


__all__ = ["CoulombContactSpec"]
