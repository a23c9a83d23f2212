"""Scenarios without joint angles: a ``[grasp]`` with no ``q0`` and no ``[reference]`` synthesizes.

A scenario file with an ``[object]`` and a ``[grasp]`` that gives neither
``q0`` nor a ``[reference]`` gets its grasp from :func:`synthesize` when it is
read (``docs/synthesis.md``, "Scenarios without joint angles"):

* the hand, its orientation, the object and its pose, the ground, the
  fingertip radius (``contact.tip_radius``) and the controller's friction,
  facets and normal-force bounds (``[grasp]``) are the scenario's own;
* the scenario's pushes (``[[disturbance]]``: force and torque at the centre
  of mass) are the wrench set the grasp must resist besides the weight, and
  its ``[[grasp.waypoints]]`` the displacements the tips must follow;
* ``[grasp]`` may pin the search: ``fingers`` (fingertip frames that must
  touch), ``clearance`` (pre-grasp stand-off [m]), ``approach_time`` [s],
  ``seed``.

Without a ground the object floats where the file puts it, so the hand starts
at the grasp (``q0`` = the grasp, a step reference to it). With a ground it
rests there: the hand starts at the pre-grasp and closes onto the grasp along
a minimum-jerk ``point_to_point`` reference over ``approach_time``.

The synthesized grasp is kept for the rest of the process, keyed by the
document, its folder and (for a hand given by a file) that file's size and
modification time: a scenario loaded again (the built-in grasp scenarios are
loaded by many tests and tools, each with its own overrides) costs no second
synthesis. Overrides are applied to the loaded scenario afterwards
(:func:`~multifinger.scenarios.toml_io.loads_scenario`), so they never change
the grasp.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from multifinger.exceptions import ArgumentError, SpecError
from multifinger.model.resolve import URDF_PREFIX, parse_urdf_hand

log = logging.getLogger(__name__)

#: The grasps synthesized in this process: cache key -> (q0, reference).
_SYNTHESIZED: dict[str, tuple[tuple[float, ...], Any]] = {}

#: ``[grasp]`` keys that pin the synthesis (they mean nothing with ``q0`` or a ``[reference]``).
PIN_KEYS = ("fingers", "clearance", "approach_time", "seed")


def _pins(table: dict[str, Any]) -> dict[str, Any]:
    pins = {k: table[k] for k in PIN_KEYS if k in table}
    fingers = pins.get("fingers")
    if fingers is not None and (
        not isinstance(fingers, list) or not all(isinstance(f, str) for f in fingers)
    ):
        raise SpecError("grasp.fingers", fingers, "must be a list of fingertip frame names")
    for key in ("clearance", "approach_time"):
        value = pins.get(key)
        if value is not None and (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not (value > 0 and math.isfinite(value))
        ):
            unit = "m" if key == "clearance" else "s"
            raise SpecError(f"grasp.{key}", value, f"must be a number > 0 [{unit}]")
    seed = pins.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise SpecError("grasp.seed", seed, "must be an integer >= 0")
    return pins


def synthesized_scenario(data: dict[str, Any], base_dir: str | Path = ".") -> Any:
    """The :class:`~multifinger.scenarios.Scenario` of ``data`` with its grasp synthesized.

    Args:
        data: A scenario document with ``[object]`` and ``[grasp]`` and no
            ``q0`` or ``[reference]``.
        base_dir: Folder of relative hand paths.

    Raises:
        SpecError: A pin of the wrong kind (naming ``grasp.KEY``), or any
            field the scenario itself refuses.
        GraspNotFoundError: No grasp meets every requirement.
    """
    from multifinger.scenarios.toml_io import scenario_from_dict

    table = dict(data["grasp"])
    pins = _pins(table)
    for key in PIN_KEYS:
        table.pop(key, None)
    placeholder = {"type": "step", "final": 0.0}  # replaced below
    sc = scenario_from_dict({**data, "grasp": table, "reference": placeholder}, base_dir)
    assert sc.object is not None and sc.grasp is not None
    key = _cache_key(data, sc)
    if key not in _SYNTHESIZED:
        _SYNTHESIZED[key] = _synthesized_start(sc, pins)
    else:
        log.debug("scenario %r: the grasp synthesized before in this process", sc.name)
    q0, reference = _SYNTHESIZED[key]
    return dataclasses.replace(sc, q0=q0, reference=reference)


def _cache_key(data: dict[str, Any], sc: Any) -> str:
    """The document, its folder and the hand file's identity, as one string."""
    hand_file: Any = None
    if sc.hand.startswith(URDF_PREFIX):
        path = Path(parse_urdf_hand(sc.hand)[0])
        hand_file = path if path.is_absolute() else Path(sc.base_dir) / path
    elif sc.hand.lower().endswith(".toml"):
        hand_file = Path(sc.hand) if Path(sc.hand).is_absolute() else Path(sc.base_dir) / sc.hand
    stamp = None
    if hand_file is not None and hand_file.exists():
        st = hand_file.stat()
        stamp = [str(hand_file.resolve()), st.st_size, st.st_mtime_ns]
    return json.dumps([data, str(sc.base_dir), stamp], sort_keys=True, default=repr)


def _synthesized_start(sc: Any, pins: dict[str, Any]) -> tuple[tuple[float, ...], Any]:
    """``(q0, reference)`` of scenario ``sc`` from its synthesized grasp."""
    from multifinger.scenarios.references import PointToPointReference, StepReference
    from multifinger.synthesis.search import synthesize

    hand = sc.plant()
    body = sc.object.body()
    wrenches = [np.concatenate([d.force, d.torque]) for d in sc.disturbance]
    urdf = None
    if sc.hand.startswith(URDF_PREFIX):  # its collision shapes come from the file
        path = Path(parse_urdf_hand(sc.hand)[0])
        urdf = path if path.is_absolute() else Path(sc.base_dir) / path
    try:
        grasp = synthesize(
            hand,
            body,
            position=sc.object.position,
            quaternion=sc.object.quaternion,
            friction=sc.grasp.friction,
            min_normal_force=sc.grasp.min_normal_force,
            max_normal_force=sc.grasp.max_force,
            facets=sc.grasp.facets,
            fingers=pins.get("fingers"),
            wrenches=np.array(wrenches) if wrenches else None,
            seed=pins.get("seed", 0),
            clearance=pins.get("clearance", 0.015),
            tip_radius=getattr(sc.contact, "tip_radius", None),
            ground=sc.ground.ground() if sc.ground is not None else None,
            urdf=urdf,
            displacements=[np.asarray(w.position) - sc.object.position for w in sc.grasp.waypoints]
            or None,
        )
    except ArgumentError as e:  # a pin the hand refuses, e.g. an unknown fingertip
        raise SpecError(f"grasp.{e.name}", e.value, e.valid) from None
    if sc.ground is None and "approach_time" in pins:
        raise SpecError(
            "grasp.approach_time",
            pins["approach_time"],
            "needs a [ground]: without one the object floats and the hand starts at the grasp",
        )
    if sc.ground is not None:
        q0 = grasp.q_pregrasp
        reference: Any = PointToPointReference(
            final=_rounded(grasp.q), duration=pins.get("approach_time", 1.0)
        )
    else:
        q0 = grasp.q
        reference = StepReference(final=_rounded(grasp.q))
    log.info(
        "scenario %r: grasp synthesized (%s; epsilon %.4g) in %.3f s",
        sc.name,
        ", ".join(grasp.tip_frames),
        grasp.quality.epsilon,
        grasp.elapsed_s,
    )
    return _rounded(q0), reference


def _rounded(q: Any) -> tuple[float, ...]:
    """Joint angles to 1e-9 rad (as ``multifinger grasp`` writes them; no -0.0)."""
    return tuple(round(float(x), 9) + 0.0 for x in q)


__all__ = ["PIN_KEYS", "synthesized_scenario"]
