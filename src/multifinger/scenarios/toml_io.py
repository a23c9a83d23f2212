"""Scenario files: TOML in, :class:`Scenario` out, with located errors.

A scenario file (all keys in SI units; see ``docs/scenarios.md``)::

    name = "my-grasp"
    hand = "paper"              # preset, "allegro" or a hand TOML path
    duration = 3.0              # [s]

    [reference]
    type = "tip"                # sine | step | point_to_point | tip
    [[reference.targets]]
    tip = "f1_tip"
    position = [0.115, 0.1537, -0.025]

    [impedance]
    kf1 = 1.8089
    kf2 = 1.0
    kp = 1.0
    kv = 1.0

    [contact]
    model = "linear_spring"     # or "spring_damper"
    stiffness = 1.0
    anchors = { f1_tip = [0.118, 0.1527, -0.025] }
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from multifinger import validation as v
from multifinger.contact import CONTACT_LAWS
from multifinger.control import ImpedanceGains
from multifinger.exceptions import FieldPathError, SpecError
from multifinger.model import Orientation
from multifinger.objects.disturbance import Disturbance, RandomPushes
from multifinger.registry import Registry
from multifinger.scenarios.field_paths import set_path
from multifinger.scenarios.grasp_sections import GraspSpec, GroundSpec, ObjectSpec
from multifinger.scenarios.references import REFERENCE_TYPES
from multifinger.scenarios.scenario import (
    JointGainsSpec,
    LimitsSpec,
    MismatchSpec,
    NoiseSpec,
    Scenario,
)
from multifinger.scenarios.tuning_section import TuningSpec
from multifinger.simulation.sensors import SensorFaults
from multifinger.tomlio import (
    array_builder,
    construct,
    dataclass_builder,
    loads_document,
    read_document,
    table_kwargs,
)


def _dispatch(registry: Registry[type]):
    """A builder choosing the dataclass by the table's ``registry.key`` (e.g. ``type``).

    The chosen class builds its own nested fields (``toml_fields()``), so a
    kind added to the registry needs nothing here.
    """
    key = registry.key

    def build(data: Any, path: str) -> Any:
        if not isinstance(data, dict):
            raise SpecError(path, data, "must be a table")
        cls = registry.get(data.get(key), f"{path}.{key}")
        nested = cls.toml_fields() if hasattr(cls, "toml_fields") else None
        return construct(cls, table_kwargs(data, path, cls, nested), path)

    return build


def _q0(data: Any, path: str) -> tuple[float, ...]:
    if not isinstance(data, list):
        raise SpecError(path, data, "must be a list of joint angles [rad]")
    return tuple(v.number(x, f"{path}[{i}]", "rad") for i, x in enumerate(data))


_reference = _dispatch(REFERENCE_TYPES)
_contact = _dispatch(CONTACT_LAWS)
_NESTED = {
    "reference": _reference,
    "orientation": dataclass_builder(Orientation),
    "joint_gains": dataclass_builder(JointGainsSpec),
    "impedance": dataclass_builder(ImpedanceGains),
    "contact": _contact,
    "noise": dataclass_builder(NoiseSpec),
    "mismatch": dataclass_builder(MismatchSpec),
    "q0": _q0,
    "object": dataclass_builder(ObjectSpec),
    "ground": dataclass_builder(GroundSpec),
    "grasp": dataclass_builder(GraspSpec, GraspSpec.toml_fields()),
    "disturbance": array_builder(dataclass_builder(Disturbance)),
    "random_pushes": dataclass_builder(RandomPushes),
    "limits": dataclass_builder(LimitsSpec),
    "sensors": dataclass_builder(SensorFaults),
    "tuning": dataclass_builder(TuningSpec, TuningSpec.toml_fields()),
}
_WHAT = "a TOML scenario"
#: Builders of the tables and arrays of tables nested in a section (``grasp.waypoints``).
_SECTION_FIELDS = {"grasp": GraspSpec.toml_fields(), "tuning": TuningSpec.toml_fields()}


def _override_builder(key: str) -> Any:
    """How a table or array of tables given for ``key`` is built (None: no such table)."""
    if key in _NESTED:
        return _NESTED[key]
    section, _, name = key.partition(".")
    return _SECTION_FIELDS.get(section, {}).get(name)


def scenario_from_dict(data: dict[str, Any], base_dir: str | Path = ".") -> Scenario:
    """Build a :class:`Scenario` from a parsed TOML document.

    Args:
        data: The document.
        base_dir: Directory against which a relative ``hand`` path is resolved.

    Raises:
        SpecError: Naming the first invalid, unknown or missing field.
    """
    if isinstance(data, dict) and isinstance(data.get("hand"), dict):  # a URDF hand's table
        data = {**data, "hand": _urdf_hand(data["hand"])}
    data = _object_file_resolved(data, base_dir)
    grasp = data.get("grasp") if isinstance(data, dict) else None
    if isinstance(grasp, dict) and isinstance(data.get("object"), dict):
        given = [k for k in ("q0", "reference") if k in data]
        pins = [k for k in _GRASP_PINS if k in grasp]
        if not given:  # no joint angles: the grasp is synthesized (docs/synthesis.md)
            from multifinger.synthesis.scenario_grasp import synthesized_scenario

            return synthesized_scenario(data, base_dir)
        if pins:
            raise SpecError(
                f"grasp.{pins[0]}",
                grasp[pins[0]],
                f"pins a synthesized grasp, but the scenario gives {' and '.join(given)}: "
                "leave those out to synthesize the grasp, or remove the pin",
            )
    kwargs = table_kwargs(data, "", Scenario, _NESTED, exclude=("base_dir",))
    return construct(Scenario, {**kwargs, "base_dir": str(base_dir)}, "")


def _object_file_resolved(data: Any, base_dir: str | Path) -> Any:
    """``data`` with a relative ``[object].file`` (a mesh) taken from the scenario's folder."""
    obj = data.get("object") if isinstance(data, dict) else None
    file = obj.get("file") if isinstance(obj, dict) else None
    if not isinstance(file, str) or not file or Path(file).is_absolute():
        return data
    return {**data, "object": {**obj, "file": str(Path(base_dir) / file)}}  # type: ignore[dict-item]


def _urdf_hand(table: dict[str, Any]) -> str:
    """``hand = { urdf = "x.urdf", tips = [...], tip_radius = r }`` as a hand name.

    Raises:
        SpecError: Naming ``hand.KEY`` for an unknown or missing key or a bad value.
    """
    from multifinger.model.resolve import urdf_hand_name

    keys = ("urdf", "tips", "tip_radius")
    for key in table:
        if key not in keys:
            valid = f"unknown key; valid keys: {', '.join(keys)}"
            raise SpecError(f"hand.{key}", table[key], valid)
    urdf, tips, radius = table.get("urdf"), table.get("tips"), table.get("tip_radius")
    if not isinstance(urdf, str) or not urdf:
        valid = "must be the path of a URDF file (relative to the scenario's folder)"
        raise SpecError("hand.urdf", "<missing>" if urdf is None else urdf, valid)
    if not isinstance(tips, list) or not tips or not all(isinstance(t, str) for t in tips):
        valid = "must be a list of fingertip frame names, one per finger"
        raise SpecError("hand.tips", "<missing>" if tips is None else tips, valid)
    radii = radius if isinstance(radius, list) else [] if radius is None else [radius]
    good = all(
        isinstance(r, (int, float)) and not isinstance(r, bool) and 0 <= r <= 0.1 for r in radii
    )
    if radius is not None and (len(radii) not in (1, len(tips)) or not good):
        valid = "must be a radius in [0, 0.1] [m], or one per fingertip"
        raise SpecError("hand.tip_radius", radius, valid)
    return urdf_hand_name(urdf, list(tips), radius)


#: ``[grasp]`` keys that pin a synthesized grasp (multifinger.synthesis.scenario_grasp).
_GRASP_PINS = ("fingers", "contacts", "clearance", "approach_time", "seed")


def apply_overrides(sc: Scenario, overrides: dict[str, Any]) -> Scenario:
    """``sc`` with each ``path: value`` of ``overrides`` set, in order.

    A key is a field name (``duration``) or a dotted path (``object.mass``,
    ``disturbance[0].force``), set with :func:`~multifinger.scenarios.set_path`
    (each section's own checks run). A table or array of tables given for a
    whole section (``{"ground": {"point": [...], "normal": [...]}}``) is
    built as the scenario file's section would be, so its checks and
    defaults are those of the file.

    Raises:
        SpecError: Naming the override's field (``overrides: object.mass =
            ...``), an unknown path (listing the fields), or a refused value.
    """
    if not isinstance(overrides, dict):
        raise SpecError("overrides", overrides, "must be a dict of field paths to values")
    for key, value in overrides.items():
        try:
            if not isinstance(key, str):
                raise SpecError(str(key), value, "an override's key must be a field path string")
            builder = _override_builder(key)
            if isinstance(value, tuple) and any(isinstance(x, dict) for x in value):
                value = list(value)  # tables given as a tuple: built like a list of them
            if builder is not None and isinstance(value, (dict, list)):
                value = builder(value, key)
            elif isinstance(value, dict) or (
                isinstance(value, list) and any(isinstance(x, dict) for x in value)
            ):
                raise SpecError(
                    key,
                    value,
                    "a table is not a value here: set its fields by dotted path "
                    f"({key}.NAME = ...), or give a whole section",
                )
            sc = set_path(sc, key, value)
        except FieldPathError as e:
            names = f" (fields: {', '.join(e.valid_fields)})" if e.valid_fields else ""
            raise SpecError(key, value, f"{e.reason}{names}", source="overrides") from None
        except SpecError as e:
            if e.source is not None:
                raise
            raise e.located("overrides", None) from None
    return sc


def _checked_scenario(
    data: dict[str, Any], base_dir: str | Path, overrides: dict[str, Any] | None = None
) -> Scenario:
    """:func:`scenario_from_dict`, then build the scenario once.

    Values only the hand can check (fingertip names, contact parameters, gains,
    q0) then fail at load time, located to their line.
    """
    sc = scenario_from_dict(data, base_dir)
    if overrides:
        sc = apply_overrides(sc, overrides)
    sc.build()
    if sc.tuning is not None:  # its names mean something only against this scenario
        from multifinger.tuning.objective import check_tuning_section

        check_tuning_section(sc)
    return sc


def loads_scenario(
    text: str,
    source: str = "<string>",
    base_dir: str | Path = ".",
    overrides: dict[str, Any] | None = None,
) -> Scenario:
    """Parse scenario TOML text (errors carry ``source`` and the line).

    The scenario is built once (hand, contact, controller, reference), so an
    unknown fingertip, a bad contact parameter, unstable gains
    (:class:`~multifinger.exceptions.UnstableGainsError`) or an unreachable
    target (:class:`~multifinger.exceptions.UnreachableTargetError`) is
    reported when the file is loaded.
    """
    return loads_document(text, source, _WHAT, lambda d: _checked_scenario(d, base_dir, overrides))


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read a scenario file; a relative ``hand`` path is taken from the file's folder.

    Args:
        path: The file.
        overrides: Scenario fields replaced before the load-time check, by
            name or dotted path (e.g. ``{"allow_out_of_limits": True}``,
            ``{"duration": 0.5}``, ``{"object.mass": 0.1}``; see
            :func:`apply_overrides`).
    """
    p = Path(path)
    return loads_scenario(read_document(p), str(p), p.parent, overrides)


def named_scenarios() -> list[str]:
    """Names of the built-in scenarios (the paper's tests and examples)."""
    folder = resources.files("multifinger.scenarios") / "data"
    return sorted(
        f.name.removesuffix(".toml") for f in folder.iterdir() if f.name.endswith(".toml")
    )


def scenario(name_or_path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """A built-in scenario by name, or a scenario file by path.

    Args:
        name_or_path: A built-in name (:func:`named_scenarios`) or a TOML path.
        overrides: Scenario fields replaced before the load-time check, by
            name or dotted path (``{"object.mass": 0.1}``; see
            :func:`apply_overrides`).

    Raises:
        SpecError: If ``name_or_path`` is neither (listing the built-in names).
    """
    name = str(name_or_path)
    if name in named_scenarios():
        res = resources.files("multifinger.scenarios") / "data" / f"{name}.toml"
        return loads_scenario(
            res.read_text(encoding="utf-8"), f"<scenario {name}>", overrides=overrides
        )
    p = Path(name)
    if p.suffix.lower() == ".toml" or p.exists():
        return load_scenario(p, overrides)
    raise SpecError(
        "SCENARIO", name, f"must be a scenario file or one of {', '.join(named_scenarios())}"
    )


def section_from_toml(name: str, text: str) -> Any:
    """A top-level scenario section from a TOML inline table, as a scenario file would give it.

    ``section_from_toml("impedance", "{kf1 = 0.005, kf2 = 0, kp = 100, kv = 1}")``
    is the ``[impedance]`` table of a file holding those keys: the same
    builder, defaults and checks (a missing required key, an unknown key
    listing the valid ones, a value out of range).

    Args:
        name: A section of the scenario file (``impedance``, ``sensors``,
            ``mismatch``, ``random_pushes``, ``noise``, ...).
        text: The inline table, ``{key = value, ...}``.

    Raises:
        SpecError: Naming the section (and key) for an unknown section, text
            that is not an inline table, or a value the section refuses.
    """
    import tomllib

    builder = _NESTED.get(name)
    if builder is None or name in ("q0", "disturbance"):
        tables = sorted(k for k in _NESTED if k not in ("q0", "disturbance"))
        raise SpecError(name, text, f"is not a scenario section; sections: {', '.join(tables)}")
    try:
        table = tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError as e:
        raise SpecError(
            name, text, f"must be a TOML inline table such as {{key = 1.0, other = 2.0}} ({e})"
        ) from None
    if not isinstance(table, dict):
        raise SpecError(name, text, "must be a TOML inline table such as {key = 1.0}")
    return builder(table, name)
