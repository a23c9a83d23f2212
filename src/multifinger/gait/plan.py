r"""A finger-gaiting plan as data: the phases a user can read, edit and replay.

A plan (:class:`GaitPlan`) is one JSON document: the hand, the cube, the
controller's beliefs and bounds, the target yaw and a list of **phases**,
each with the contact set it leaves the grasp with and its **exit
condition**:

=============== ======================================= ==========================================
kind            what                                    exit condition
=============== ======================================= ==========================================
``turn``        every finger in the grasp; the cube's   ``time``: the min-jerk turn's ``duration``
                target turns from ``yaw_start`` to      plus ``settle`` [s]
                ``yaw_end`` about ``axis`` (the
                fingertips roll, docs/manipulation.md)
``release``     ``finger``'s normal-force bounds ramp   ``ramp done``: the allocation has ramped its
                to [0, 0] over ``ramp``; the others     force to zero (refused while the others
                take the load                           cannot carry the load: it waits, at most
                                                        ``timeout``)
``reposition``  ``finger`` (out of the grasp) follows   ``time``: the last knot's ``time``
                its ``knots`` (lift, transfer, approach,
                touch: minimum-jerk moves between joint
                configurations)
``join``        ``finger`` enters once it touches, its  ``touch and ramp done`` (at most
                bounds ramped up from [0, 0]            ``timeout`` after the reposition)
=============== ======================================= ==========================================

Every phase carries ``q`` (nq,), the planned joint configuration it starts
from, and ``pose``, the cube's planned pose during it (centre [m] and
quaternion x y z w, hand base frame), so a phase can be run alone from a
simulator state. Angles [rad], lengths [m], times [s], forces [N].
:func:`save_plan` writes 12 significant digits and sorted keys, so a plan
read back (:func:`load_plan`) replays the same run.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from multifinger.exceptions import GaitPlanningError

#: Plan format name and version written into every file.
PLAN_FORMAT = "multifinger-gait-plan"
PLAN_VERSION = 1
#: Phase kinds, in the order a gait cycle uses them.
PHASE_KINDS = ("turn", "release", "reposition", "join")
#: Significant digits written for every number of a plan file.
DIGITS = 12

PhaseKind = Literal["turn", "release", "reposition", "join"]


def _round(x: Any) -> Any:
    """Numbers to :data:`DIGITS` significant digits, recursively (lists, dicts)."""
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(f"{float(x):.{DIGITS}g}") + 0.0
    if isinstance(x, dict):
        return {k: _round(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_round(v) for v in x]
    raise GaitPlanningError("plan", repr(x), "numbers, strings, lists and tables only")


@dataclass(frozen=True)
class GaitPhase:
    """One phase of a gait (see the module docstring for the kinds).

    Args:
        kind: ``"turn"``, ``"release"``, ``"reposition"`` or ``"join"``.
        contacts: Fingers in the grasp when the phase is done (indices).
        exit: The exit condition, as text (``"time"``, ``"ramp done"``,
            ``"touch and ramp done"``).
        q: Planned joint configuration at the start (nq,) [rad].
        pose: The cube's planned pose: ``{"position": [m], "quaternion": [x, y, z, w]}``.
        finger: The finger released, moved or joined (-1 for a turn).
        duration: A turn's duration [s].
        yaw_start: A turn's start angle about the axis [rad].
        yaw_end: Its end angle [rad].
        settle: Time held after a turn [s].
        ramp: A release's or join's force-ramp time [s].
        timeout: Longest wait for a release or join to be done [s].
        knots: A reposition's knots: ``{"name", "time" [s], "q" (nq,) [rad]}``.
        check: What the planner verified (the allocation before a release,
            the contact chosen for a join), as data.
    """

    kind: PhaseKind
    contacts: tuple[int, ...]
    exit: str
    q: tuple[float, ...]
    pose: dict[str, list[float]]
    finger: int = -1
    duration: float = 0.0
    yaw_start: float = 0.0
    yaw_end: float = 0.0
    settle: float = 0.0
    ramp: float = 0.0
    timeout: float = 0.0
    knots: tuple[dict[str, Any], ...] = ()
    check: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """The phase as plain data (only the fields its kind uses)."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "contacts": list(self.contacts),
            "exit": self.exit,
            "q": list(self.q),
            "pose": self.pose,
        }
        if self.kind == "turn":
            out.update(
                duration=self.duration,
                yaw_start=self.yaw_start,
                yaw_end=self.yaw_end,
                settle=self.settle,
            )
        else:
            out["finger"] = self.finger
        if self.kind in ("release", "join"):
            out.update(ramp=self.ramp, timeout=self.timeout)
        if self.kind == "reposition":
            out["knots"] = [dict(k) for k in self.knots]
        if self.check:
            out["check"] = self.check
        return out


def phase_from_dict(data: Any, where: str, nq: int, n_fingers: int) -> GaitPhase:
    """Read one phase of a plan file, checking every field.

    Raises:
        GaitPlanningError: Naming ``phases[i].<field>``: an unknown kind, a
            finger outside the hand, a configuration of the wrong length, a
            non-positive time.
    """
    if not isinstance(data, dict):
        raise GaitPlanningError(where, data, "must be a table")
    kind = data.get("kind")
    if kind not in PHASE_KINDS:
        raise GaitPlanningError(f"{where}.kind", kind, f"must be one of {', '.join(PHASE_KINDS)}")
    finger = int(data.get("finger", -1))
    if kind != "turn" and not 0 <= finger < n_fingers:
        raise GaitPlanningError(
            f"{where}.finger", data.get("finger"), f"a finger of the hand: 0 .. {n_fingers - 1}"
        )
    q = tuple(float(x) for x in data.get("q", ()))
    if len(q) != nq or not all(math.isfinite(x) for x in q):
        raise GaitPlanningError(f"{where}.q", list(q), f"{nq} finite joint angles [rad]")
    contacts = tuple(int(k) for k in data.get("contacts", ()))
    if any(not 0 <= k < n_fingers for k in contacts):
        raise GaitPlanningError(
            f"{where}.contacts", list(contacts), f"fingers 0 .. {n_fingers - 1}"
        )
    for name in ("duration", "ramp", "timeout", "settle"):
        value = float(data.get(name, 0.0))
        needed = (kind == "turn" and name == "duration") or (
            kind in ("release", "join") and name in ("ramp", "timeout")
        )
        if not math.isfinite(value) or value < 0 or (needed and value <= 0) or value > 1e3:
            raise GaitPlanningError(f"{where}.{name}", value, "a time in (0, 1000] s")
    knots = tuple(dict(k) for k in data.get("knots", ()))
    previous = 0.0
    for j, k in enumerate(knots):
        t = float(k.get("time", -1.0))
        if not t > previous:
            raise GaitPlanningError(
                f"{where}.knots[{j}].time", k.get("time"), f"must be > {previous:g} s (increasing)"
            )
        previous = t
        if len(k.get("q", ())) != nq:
            raise GaitPlanningError(f"{where}.knots[{j}].q", k.get("q"), f"{nq} joint angles [rad]")
    if kind == "reposition" and not knots:
        raise GaitPlanningError(f"{where}.knots", [], "a reposition needs at least one knot")
    pose = data.get("pose", {})
    if (
        not isinstance(pose, dict)
        or len(pose.get("position", ())) != 3
        or len(pose.get("quaternion", ())) != 4
    ):
        raise GaitPlanningError(
            f"{where}.pose", pose, "{position = [x, y, z], quaternion = [x, y, z, w]}"
        )
    return GaitPhase(
        kind=kind,
        contacts=contacts,
        exit=str(data.get("exit", "")),
        q=q,
        pose={
            "position": [float(x) for x in pose["position"]],
            "quaternion": [float(x) for x in pose["quaternion"]],
        },
        finger=finger,
        duration=float(data.get("duration", 0.0)),
        yaw_start=float(data.get("yaw_start", 0.0)),
        yaw_end=float(data.get("yaw_end", 0.0)),
        settle=float(data.get("settle", 0.0)),
        ramp=float(data.get("ramp", 0.0)),
        timeout=float(data.get("timeout", 0.0)),
        knots=knots,
        check=dict(data.get("check", {})),
    )


@dataclass(frozen=True)
class GaitPlan:
    """A whole gait: where it starts, what it believes, and its phases.

    Args:
        hand: The hand (a preset name or an absolute hand TOML path).
        cube: ``{"edge" [m], "mass" [kg], "position" [m], "yaw" [rad]}``:
            the nominal cube and its start pose (yaw about ``axis``).
        axis: The vertical, up (unit, hand base frame).
        target_yaw: The turn asked for [rad] (signed, about ``axis``).
        controller: The grasp controller's settings: ``friction`` (its μ),
            ``facets``, ``min_normal_force``, ``max_normal_force`` [N],
            ``min_contacts``, ``mass`` [kg] (its belief of the mass).
        contact: The plant's contact: ``stiffness`` [N/m], ``damping``
            [N s/m], ``friction`` (the true μ, replaced per trial by a benchmark).
        phases: The phases, in order.
        planner: The planner's settings and what it measured (data only).
    """

    hand: str
    cube: dict[str, Any]
    axis: tuple[float, float, float]
    target_yaw: float
    controller: dict[str, Any]
    contact: dict[str, Any]
    phases: tuple[GaitPhase, ...]
    planner: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Nominal length of the gait (the turns, ramps and knots) [s]."""
        total = 0.0
        for ph in self.phases:
            if ph.kind == "turn":
                total += ph.duration + ph.settle
            elif ph.kind == "reposition":
                total += float(ph.knots[-1]["time"])
            else:
                total += ph.ramp
        return total

    def as_dict(self) -> dict[str, Any]:
        """The plan as plain data, rounded to :data:`DIGITS` digits."""
        return _round(
            {
                "format": PLAN_FORMAT,
                "version": PLAN_VERSION,
                "hand": self.hand,
                "cube": self.cube,
                "axis": list(self.axis),
                "target_yaw": self.target_yaw,
                "controller": self.controller,
                "contact": self.contact,
                "planner": self.planner,
                "phases": [ph.as_dict() for ph in self.phases],
            }
        )

    def rounded(self) -> GaitPlan:
        """The plan as a file holds it (every number at :data:`DIGITS` digits)."""
        return plan_from_dict(self.as_dict())


def plan_from_dict(data: Any, nq: int | None = None, n_fingers: int | None = None) -> GaitPlan:
    """Read a plan document (see :func:`load_plan`).

    Args:
        data: The parsed JSON document.
        nq: The hand's joints (None: taken from the first phase's ``q``).
        n_fingers: The hand's fingers (None: one more than the largest index named).

    Raises:
        GaitPlanningError: Naming the field of a wrong format, version or phase.
    """
    if not isinstance(data, dict) or data.get("format") != PLAN_FORMAT:
        raise GaitPlanningError(
            "format", data.get("format") if isinstance(data, dict) else data, f"{PLAN_FORMAT!r}"
        )
    if data.get("version") != PLAN_VERSION:
        raise GaitPlanningError("version", data.get("version"), f"{PLAN_VERSION}")
    phases = data.get("phases")
    if not isinstance(phases, list) or not phases:
        raise GaitPlanningError("phases", phases, "a non-empty list of phase tables")
    if nq is None:
        nq = len(phases[0].get("q", ())) if isinstance(phases[0], dict) else 0
    if n_fingers is None:
        named = [int(p.get("finger", -1)) for p in phases if isinstance(p, dict)]
        named += [int(k) for p in phases if isinstance(p, dict) for k in p.get("contacts", ())]
        n_fingers = max(named, default=0) + 1
    axis = tuple(float(x) for x in data.get("axis", ()))
    if len(axis) != 3 or not abs(math.hypot(*axis) - 1.0) < 1e-6:
        raise GaitPlanningError("axis", data.get("axis"), "a unit 3-vector (the vertical, up)")
    return GaitPlan(
        hand=str(data["hand"]),
        cube=dict(data["cube"]),
        axis=(axis[0], axis[1], axis[2]),
        target_yaw=float(data["target_yaw"]),
        controller=dict(data["controller"]),
        contact=dict(data["contact"]),
        phases=tuple(
            phase_from_dict(p, f"phases[{i}]", nq, n_fingers) for i, p in enumerate(phases)
        ),
        planner=dict(data.get("planner", {})),
    )


def save_plan(plan: GaitPlan, path: str | Path) -> Path:
    """Write ``plan`` as JSON (sorted keys, :data:`DIGITS` digits); returns the path."""
    out = Path(path)
    out.write_text(json.dumps(plan.as_dict(), indent=1, sort_keys=True) + "\n")
    return out


def load_plan(path: str | Path) -> GaitPlan:
    """Read a plan written by :func:`save_plan` (or by hand).

    A relative ``hand`` path ending in ``.toml`` is resolved against the
    plan file's folder (a plan and its hand can move together); a preset
    name stays a name.

    Raises:
        GaitPlanningError: A field of the wrong format (naming it).
    """
    text = Path(path).read_text()
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise GaitPlanningError(
            str(path), f"line {e.lineno}", f"a JSON document ({e.msg})"
        ) from None
    plan = plan_from_dict(data)
    if plan.hand.endswith(".toml") and not Path(plan.hand).is_absolute():
        plan = replace(plan, hand=str((Path(path).parent / plan.hand).resolve()))
    return plan


__all__ = [
    "PHASE_KINDS",
    "PLAN_FORMAT",
    "GaitPhase",
    "GaitPlan",
    "load_plan",
    "plan_from_dict",
    "save_plan",
]
