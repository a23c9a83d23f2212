"""Robustness sets: a few faulted variants of a scenario the fitness is averaged over.

A :class:`Fault` is a named list of dotted-field overrides, applied with the
robustness campaigns' :func:`~multifinger.scenarios.set_path` (each
section's own checks run; a section the scenario lacks, such as
``[sensors]``, is added with its defaults first). With a robustness set, an
individual's fitness is the **mean** of its fitness on every variant
(penalties included), so gains that drop the object in one variant of five
score at least a fifth of the drop penalty.

The built-in sets (:data:`ROBUSTNESS_SETS`, ``--robustness-set NAME``):

=========  ================================================================
``faults``  ``nominal``, ``force-bias``, ``force-delay``, ``mass+50%``, ``mu-low``
``object``  ``nominal``, ``mass+50%``, ``mu-low``
``sensors`` ``nominal``, ``force-bias``, ``force-delay``
=========  ================================================================

* ``force-bias``: ``sensors.force_bias = (0.1, 0, 0)`` N on every fingertip's
  force reading, hand x axis;
* ``force-delay``: ``sensors.force_delay = 5`` control periods;
* ``mass+50%``: ``object.mass`` x 1.5 (its inertia with it), the controller
  keeping its belief (``grasp.object_mass`` and ``grasp.object_inertia`` set
  to the nominal values when the scenario leaves them to the true ones);
* ``mu-low``: the plant's ``contact.friction`` x 0.6, the controller's
  belief ``grasp.friction`` unchanged.

A fault whose field the scenario does not have (``mass+50%`` without an
``[object]``, ``mu-low`` on a contact without friction) is left out of that
scenario's set; the tuning result lists what was applied and what was left out.
Any other set is a list of override mappings (Python API), e.g.
``[{}, {"object.mass": 0.08}]``.
"""

from __future__ import annotations

import dataclasses
import logging
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from multifinger.exceptions import FieldPathError, SpecError
from multifinger.registry import Registry
from multifinger.scenarios import Scenario
from multifinger.scenarios.field_paths import parse_path, set_path

log = logging.getLogger(__name__)

#: Force bias of ``force-bias`` [N], hand base frame.
FORCE_BIAS = (0.1, 0.0, 0.0)
#: Delay of ``force-delay`` [control periods].
FORCE_DELAY = 5
#: Mass factor of ``mass+50%``.
MASS_FACTOR = 1.5
#: Friction factor of ``mu-low``.
FRICTION_FACTOR = 0.6


@dataclass(frozen=True)
class Fault:
    """One variant of a scenario: a name and its dotted-field overrides.

    Attributes:
        name: Shown in reports (``nominal`` for no override).
        overrides: ``(dotted path, value)`` pairs, applied in order.
    """

    name: str
    overrides: tuple[tuple[str, Any], ...] = ()

    def apply(self, scenario: Scenario) -> Scenario:
        """``scenario`` with the overrides set (a missing section is added with its defaults).

        Raises:
            SpecError: If a path names no field or a section refuses a value
                (its field named by the full path).
        """
        out = scenario
        for path, value in self.overrides:
            out = set_path(_with_section(out, path), path, value)
        return out

    def describe(self) -> dict[str, Any]:
        """JSON form: ``name`` and ``overrides`` path -> value."""
        return {
            "name": self.name,
            "overrides": {p: list(x) if isinstance(x, tuple) else x for p, x in self.overrides},
        }


def _with_section(scenario: Scenario, path: str) -> Scenario:
    """Add the top-level section of ``path`` with its defaults if the scenario lacks it."""
    top = parse_path(path)[0][0]
    if getattr(scenario, top, True) is not None:
        return scenario
    hint = typing.get_type_hints(Scenario).get(top)
    kinds = [a for a in typing.get_args(hint) if dataclasses.is_dataclass(a)]
    if len(kinds) != 1:
        return scenario  # set_path names the missing section
    try:
        section = kinds[0]()
    except TypeError:  # a section without defaults for every field (e.g. [object])
        return scenario
    return dataclasses.replace(scenario, **{top: section})


#: A fault's overrides for a scenario, or None if it has no field for them.
FaultMaker = Callable[[Scenario], "tuple[tuple[str, Any], ...] | None"]


def _nominal(sc: Scenario) -> tuple[tuple[str, Any], ...]:
    return ()


def _force_bias(sc: Scenario) -> tuple[tuple[str, Any], ...]:
    return (("sensors.force_bias", FORCE_BIAS),)


def _force_delay(sc: Scenario) -> tuple[tuple[str, Any], ...]:
    return (("sensors.force_delay", FORCE_DELAY),)


def _heavier(sc: Scenario) -> tuple[tuple[str, Any], ...] | None:
    if sc.object is None:
        return None
    overrides: list[tuple[str, Any]] = []
    if sc.grasp is not None:  # the controller keeps believing the nominal object
        body = sc.object.body()
        if sc.grasp.object_mass is None:
            overrides.append(("grasp.object_mass", sc.object.mass))
        if sc.grasp.object_inertia is None:
            inertia = tuple(tuple(float(x) for x in row) for row in body.inertia_body)
            overrides.append(("grasp.object_inertia", inertia))
    overrides.append(("object.mass", sc.object.mass * MASS_FACTOR))
    if sc.object.inertia is not None:
        scaled = tuple(tuple(x * MASS_FACTOR for x in row) for row in sc.object.inertia)
        overrides.append(("object.inertia", scaled))
    return tuple(overrides)


def _low_friction(sc: Scenario) -> tuple[tuple[str, Any], ...] | None:
    mu = getattr(sc.contact, "friction", None)
    if mu is None:
        return None
    return (("contact.friction", float(mu) * FRICTION_FACTOR),)


#: The built-in faults: name -> the maker of its overrides.
_FAULTS: dict[str, FaultMaker] = {
    "nominal": _nominal,
    "force-bias": _force_bias,
    "force-delay": _force_delay,
    "mass+50%": _heavier,
    "mu-low": _low_friction,
}

#: The built-in robustness sets: name -> the names of its faults (:data:`_FAULTS`).
ROBUSTNESS_SETS: Registry[tuple[str, ...]] = Registry("robustness set", key="robustness_set")
ROBUSTNESS_SETS.register("faults")(("nominal", "force-bias", "force-delay", "mass+50%", "mu-low"))
ROBUSTNESS_SETS.register("object")(("nominal", "mass+50%", "mu-low"))
ROBUSTNESS_SETS.register("sensors")(("nominal", "force-bias", "force-delay"))


@dataclass(frozen=True)
class RobustnessSet:
    """The faults one tuning averages over, resolved against its scenario.

    Attributes:
        name: The built-in set's name, ``"custom"``, or None (no set: the
            scenario alone).
        faults: The applied faults, in order (empty without a set).
        skipped: Names of the set's faults this scenario has no field for.
    """

    name: str | None = None
    faults: tuple[Fault, ...] = ()
    skipped: tuple[str, ...] = ()

    def variants(self, scenario: Scenario) -> list[Scenario]:
        """The scenarios an individual is evaluated on (``[scenario]`` without a set)."""
        return [f.apply(scenario) for f in self.faults] if self.faults else [scenario]

    def describe(self) -> dict[str, Any] | None:
        """JSON form (None without a set)."""
        if self.name is None:
            return None
        return {
            "name": self.name,
            "faults": [f.describe() for f in self.faults],
            "skipped": list(self.skipped),
        }


def robustness_set(
    spec: str | Sequence[Fault | Mapping[str, Any]] | RobustnessSet | None, scenario: Scenario
) -> RobustnessSet:
    """Resolve a robustness set against ``scenario`` and check every fault applies.

    Args:
        spec: A built-in name (:data:`ROBUSTNESS_SETS`), a list of
            :class:`Fault` or override mappings ``{dotted path: value}``
            (``{}`` is the nominal scenario), a resolved set, or None.
        scenario: The scenario tuned.

    Raises:
        SpecError: Naming ``robustness_set`` for an unknown name or an empty
            list, ``robustness[i].<path>`` for an override the scenario refuses.
    """
    if spec is None or isinstance(spec, RobustnessSet):
        return spec if spec is not None else RobustnessSet()
    if isinstance(spec, str):
        faults, skipped = [], []
        for fault_name in ROBUSTNESS_SETS.get(spec, "robustness_set"):
            overrides = _FAULTS[fault_name](scenario)
            if overrides is None:
                skipped.append(fault_name)
            else:
                faults.append(Fault(fault_name, overrides))
        if skipped:
            log.info("%s: robustness set %s leaves out %s", scenario.name, spec, skipped)
        name = spec
    else:
        if isinstance(spec, Mapping) or not list(spec):
            raise SpecError(
                "robustness_set",
                spec,
                f"must be a name ({', '.join(ROBUSTNESS_SETS.names())}) or a non-empty list of "
                "override mappings such as [{}, {'object.mass': 0.08}]",
            )
        faults = []
        for i, item in enumerate(spec):
            if isinstance(item, Fault):
                faults.append(item)
            elif isinstance(item, Mapping):
                label = "nominal" if not item else f"fault-{i}"
                faults.append(Fault(label, tuple(item.items())))
            else:
                raise SpecError(f"robustness[{i}]", item, "must be a Fault or a mapping")
        skipped, name = [], "custom"
    for i, fault in enumerate(faults):
        try:
            fault.apply(scenario)
        except FieldPathError as e:
            raise FieldPathError(f"robustness[{i}].{e.field}", e.reason, e.valid_fields) from None
        except SpecError as e:
            raise e.within(f"robustness[{i}]") from None
    return RobustnessSet(name, tuple(faults), tuple(skipped))


__all__ = [
    "FORCE_BIAS",
    "FORCE_DELAY",
    "FRICTION_FACTOR",
    "MASS_FACTOR",
    "ROBUSTNESS_SETS",
    "Fault",
    "RobustnessSet",
    "robustness_set",
]
