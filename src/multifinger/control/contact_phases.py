r"""Contact switching with force hand-over: a grasp's fingers leave and join on a schedule.

A manipulation that changes its contacts is a sequence of phases
(:class:`ContactPhase`, the ``[[grasp.phases]]`` tables of a scenario); each
releases some fingers and/or lets others join, with a ramp time :math:`T`.
A phase starts at its ``time`` or when the phase before it is done,
whichever is later, and it is done when its ramp is (its exit condition).

A **release** never lets go of a loaded finger: over :math:`T` the finger's
normal-force bounds in the allocator go linearly from
:math:`[f_{\min}, F_0]` (:math:`F_0` its normal force when the ramp starts) to
:math:`[0, 0]`,

.. math::
    [\ell(s), u(s)] = (1 - s)\,[f_{\min}, F_0] + s\,[0, 0],\qquad s = (t - t_0)/T,

while the other fingers take the load (the allocation redistributes the
wrench every step); at :math:`s = 1` its force is zero and it leaves the
active set: it is excluded even while it still touches, and its joint
reference may take it away. A **join** is the same ramp the other way, from
:math:`[0, 0]` to :math:`[f_{\min}, U]` once the finger touches
(:math:`U` = ``max_normal_force``, or where that is infinite the largest
normal force of the grasp when the ramp starts; after the ramp the finger
has the ordinary bounds).

A **placing** release (``place = true``) hands the object to its support (a
cube set down on the floor) instead of to the other fingers: it may release
every finger; over :math:`T` the wrench the fingers exert is scaled by
:math:`1 - s` along with their bounds :math:`(1 - s)[f_{\min}, U]`, so each
step of the ramp is the start problem scaled (feasible when the start is),
and at :math:`s = 1` no finger carries anything. It is the caller's job to
put the object where something holds it first; a step that is infeasible
(the grasp has slipped while the cube sits on the floor) is not aborted:
the closest admissible forces within the ramp's bounds are applied (an
event ``"closest"``, logged once) and the ramp goes on.

Before a phase starts, the allocation checks its end state (the contact set
after it, with the end bounds) for the wrench the object needs now. Both
bounds move linearly, so for a fixed wrench every intermediate problem is a
convex combination of the start and end problems: a feasible end state (and
the feasible current one) make the whole ramp feasible. A phase whose end
state is infeasible, or would leave fewer than ``min_contacts`` touching
fingers, is **refused**: it waits and is tried again at the next step, each
refused step counted (:attr:`PhaseStats.refused`), the first reason logged
and kept. If the wrench changes during a ramp so that a step becomes
infeasible, the ramp is **aborted** (counted): the phase's fingers go back
to where they were (a releasing finger carries load again, a joining one
leaves) and the phase starts over; so does a join whose finger loses its
contact during the ramp (it waits until the finger touches again). The
object is never dropped for a schedule's sake.

The schedule's progress is part of the controller's state
(:meth:`ContactSchedule.state`): a run cut in chunks equals the whole run.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from multifinger import validation as v
from multifinger.exceptions import InfeasibleGraspError, SpecError
from multifinger.grasp import ForceAllocator

log = logging.getLogger(__name__)

#: Longest ramp accepted [s].
MAX_RAMP = 100.0
#: Events kept in :attr:`PhaseStats.events` (a phase aborted over and over adds one each time).
EVENTS_KEPT = 200


def _fingers(value: Any, name: str) -> tuple[int, ...]:
    """A list of distinct finger indices >= 0."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        value = [value]
    if not isinstance(value, (list, tuple)):
        raise SpecError(name, value, "must be a list of finger indices (integers >= 0)")
    out = []
    for j, k in enumerate(value):
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 0:
            raise SpecError(f"{name}[{j}]", k, "must be a finger index (an integer >= 0)")
        if int(k) in out:
            raise SpecError(f"{name}[{j}]", k, "is listed twice")
        out.append(int(k))
    return tuple(out)


@dataclass(frozen=True)
class ContactPhase:
    """One change of the contact set: fingers released and/or joined over a ramp.

    Args:
        time: Earliest start of the phase [s] (it waits for the phase before
            it to be done).
        release: Fingers (indices in the hand's order) that hand their load
            over to the others and leave the active set.
        join: Fingers that enter the active set once they touch, their
            force ramped up from zero.
        ramp: Duration of the force ramps [s] (> 0).
        place: The released fingers hand the object over to its support
            (the floor) rather than to the other fingers: the phase may
            release every finger, the wrench the fingers exert ramps to zero
            with their bounds, and its start is not checked against
            ``min_contacts`` or the end state's allocation (there is none). Only
            with ``release`` and without ``join``.

    Raises:
        SpecError: Naming the field: a time outside [0, 1e5] s, a ramp
            outside (0, 100] s, a finger index that is not an integer >= 0
            or is listed twice, a finger both released and joined, or a
            phase that changes nothing.
    """

    time: float
    release: tuple[int, ...] = ()
    join: tuple[int, ...] = ()
    ramp: float = 0.3
    place: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", v.in_range(self.time, "time", 0.0, 1e5, "s"))
        ramp = v.positive(self.ramp, "ramp", "s")
        if ramp > MAX_RAMP:
            raise SpecError("ramp", self.ramp, f"must be in (0, {MAX_RAMP:g}] s")
        object.__setattr__(self, "ramp", ramp)
        object.__setattr__(self, "release", _fingers(self.release, "release"))
        object.__setattr__(self, "join", _fingers(self.join, "join"))
        both = sorted(set(self.release) & set(self.join))
        if both:
            raise SpecError("join", list(self.join), f"finger {both[0]} is also released")
        if not self.release and not self.join:
            raise SpecError("release", [], "a phase must release or join at least one finger")
        if not isinstance(self.place, bool):
            raise SpecError("place", self.place, "must be true or false")
        if self.place and (self.join or not self.release):
            raise SpecError(
                "place",
                self.place,
                "a placing phase releases fingers onto the object's support and joins none",
            )


@dataclass
class PhaseStats:
    """What the schedule did over a run.

    Attributes:
        completed: Phases done.
        refused: Steps at which a phase's start was refused (its end state
            infeasible, or too few contacts left).
        aborted: Ramps aborted because a step of them was infeasible.
        first_refusal: The reason of the first refusal, if any.
        events: ``(time [s], phase, what)`` with what in ``"start"``,
            ``"done"``, ``"refused"`` (the first refusal of each attempt) and
            ``"aborted"``; at most :data:`EVENTS_KEPT`.
    """

    completed: int = 0
    refused: int = 0
    aborted: int = 0
    first_refusal: str = ""
    events: list[tuple[float, int, str]] = field(default_factory=list)

    def note(self, t: float, phase: int, what: str) -> None:
        """Keep an event (up to :data:`EVENTS_KEPT`)."""
        if len(self.events) < EVENTS_KEPT:
            self.events.append((float(t), int(phase), what))


class ContactSchedule:
    """The runtime of a sequence of :class:`ContactPhase`: which fingers are in, their bounds.

    Args:
        phases: The phases, in order (times non-decreasing).
        n_fingers: Fingers of the hand.
        min_normal_force: The allocator's ``min_normal_force`` [N].
        max_normal_force: Its ``max_normal_force`` [N] (inf allowed).
        min_contacts: Fewest touching fingers the grasp allocates with; a
            phase leaving fewer is refused.

    Raises:
        SpecError: ``phases[i].time`` earlier than the phase before it, a
            finger index outside the hand, a release of a finger that is not
            in the grasp then, or a join of one that is.
    """

    def __init__(
        self,
        phases: Sequence[ContactPhase],
        n_fingers: int,
        *,
        min_normal_force: float,
        max_normal_force: float,
        min_contacts: int = 2,
    ) -> None:
        self.phases = tuple(phases)
        self.n = int(n_fingers)
        self.f_min, self.f_max = float(min_normal_force), float(max_normal_force)
        self.min_contacts = int(min_contacts)
        included = np.ones(self.n, dtype=bool)
        seen: set[int] = set()
        for i, ph in enumerate(self.phases):  # fingers that first join start outside
            for k in ph.release + ph.join:
                if k >= self.n:
                    kind = "release" if k in ph.release else "join"
                    raise SpecError(
                        f"phases[{i}].{kind}",
                        list(getattr(ph, kind)),
                        f"finger {k} is not in the hand: indices 0 .. {self.n - 1}",
                    )
                if k not in seen and k in ph.join:
                    included[k] = False
                seen.add(k)
        self._initial = included.copy()
        previous = 0.0
        for i, ph in enumerate(self.phases):
            if ph.time < previous:
                raise SpecError(
                    f"phases[{i}].time", ph.time, f"must be >= the phase before it ({previous:g} s)"
                )
            previous = ph.time
            for k in ph.release:
                if not included[k]:
                    raise SpecError(
                        f"phases[{i}].release", list(ph.release), f"finger {k} is not in the grasp"
                    )
                included[k] = False
            for k in ph.join:
                if included[k]:
                    raise SpecError(
                        f"phases[{i}].join", list(ph.join), f"finger {k} is already in the grasp"
                    )
                included[k] = True
        self.stats = PhaseStats()
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the start: no phase begun, the initial contact set, zero counts."""
        self.included = self._initial.copy()
        self.phase = 0
        self.ramping = False
        self.t0 = 0.0
        self.start = np.zeros((2, self.n))  # [lower; upper] of the phase's fingers at s = 0
        self.end = np.zeros((2, self.n))
        self._refusing = False
        self._placing_fallback = False
        self.stats = PhaseStats()

    def state(self) -> dict[str, object]:
        """The schedule's progress as data."""
        s = self.stats
        return {
            "included": self.included.tolist(),
            "phase": self.phase,
            "ramping": self.ramping,
            "t0": self.t0,
            "start": self.start.tolist(),
            "end": self.end.tolist(),
            "refusing": self._refusing,
            "placing_fallback": self._placing_fallback,
            "stats": {
                "completed": s.completed,
                "refused": s.refused,
                "aborted": s.aborted,
                "first_refusal": s.first_refusal,
                "events": [list(e) for e in s.events],
            },
        }

    def restore(self, state: dict[str, Any]) -> None:
        """Continue from a :meth:`state`."""
        self.included = np.array(state["included"], dtype=bool)
        self.phase = int(state["phase"])
        self.ramping = bool(state["ramping"])
        self.t0 = float(state["t0"])
        self.start = np.array(state["start"], dtype=float)
        self.end = np.array(state["end"], dtype=float)
        self._refusing = bool(state["refusing"])
        self._placing_fallback = bool(state.get("placing_fallback", False))
        st = state["stats"]
        self.stats = PhaseStats(
            int(st["completed"]),
            int(st["refused"]),
            int(st["aborted"]),
            str(st["first_refusal"]),
            [(float(t), int(p), str(w)) for t, p, w in st["events"]],
        )

    def summary(self) -> dict[str, object]:
        """Counts and events for a run's metadata."""
        s = self.stats
        return {
            "phases": len(self.phases),
            "completed": s.completed,
            "refused_steps": s.refused,
            "aborted": s.aborted,
            "first_refusal": s.first_refusal or None,
            "events": [list(e) for e in s.events],
        }

    # ------------------------------------------------------------------ the step
    def mask(self, touching: NDArray[np.bool_]) -> NDArray[np.bool_]:
        """The fingers the allocation may load: touching and in the grasp (a new array)."""
        return touching & self.included

    def solve(
        self,
        t: float,
        allocator: ForceAllocator,
        points: NDArray,
        inward: NDArray,
        wrench: NDArray,
        center: NDArray,
        touching: NDArray[np.bool_],
        active: NDArray[np.bool_],
        last_forces: NDArray,
        diagnose: bool,
    ) -> NDArray:
        """Advance the schedule to time ``t`` and allocate with its contact set and bounds.

        Args:
            t: Time of the step [s].
            allocator: The grasp's allocator (its bounds are set here).
            points: (N, 3) contact points [m].
            inward: (N, 3) normals into the object.
            wrench: (6,) wrench to allocate [N, N m] about ``center``.
            center: Torque reference point [m].
            touching: (N,) fingers in contact.
            active: (N,) :meth:`mask` of this step; updated in place when a
                phase changes the contact set at this step.
            last_forces: (N, 3) the forces of the last step [N] (a release
                ramps down from its normal force).
            diagnose: Passed to the allocator's solve.

        Returns:
            (N, 3) forces [N].

        Raises:
            InfeasibleGraspError: The allocation failed with the schedule's
                ordinary contact set (a ramp that failed was aborted first).
        """
        if not self.ramping and self.phase < len(self.phases):
            ph = self.phases[self.phase]
            if t >= ph.time - 1e-12:
                self._try_start(t, ph, allocator, points, inward, wrench, center, touching,
                                last_forces)  # fmt: skip
                active[:] = touching & self.included
        if not self.ramping:
            if not allocator.uniform_bounds:
                allocator.clear_normal_bounds()
            return allocator.solve(points, inward, wrench, center=center, active=active,
                                   diagnose=diagnose)  # fmt: skip
        ph = self.phases[self.phase]
        lost = [k for k in ph.join if not touching[k]]
        if lost:  # a joining finger lost its contact: the join waits for it again
            self._abort(t, ph, f"finger {lost[0]} lost contact", touching, active, allocator)
            return allocator.solve(points, inward, wrench, center=center, active=active,
                                   diagnose=diagnose)  # fmt: skip
        elapsed = t - self.t0
        # done within a nanosecond of the ramp's end (0.06 - 0.01 < 0.05 in floating point)
        s = 1.0 if elapsed >= ph.ramp - 1e-9 else min(max(elapsed / ph.ramp, 0.0), 1.0)
        lower, upper = self._ramp_bounds(s)
        allocator.set_normal_bounds(lower, upper)
        if ph.place:  # the support takes over: the fingers' share of the wrench ramps down
            wrench = (1.0 - s) * wrench
        try:
            if ph.place and s >= 1.0:  # every placed finger at [0, 0]: nothing to allocate
                forces = np.zeros_like(last_forces)
            else:
                forces = allocator.solve(points, inward, wrench, center=center, active=active,
                                         diagnose=False)  # fmt: skip
        except InfeasibleGraspError as e:
            if not ph.place:
                self._abort(t, ph, f"infeasible at s = {s:.3g}: {e}", touching, active, allocator)
                return allocator.solve(points, inward, wrench, center=center, active=active,
                                       diagnose=diagnose)  # fmt: skip
            # the support holds the object: the ramp goes on with the closest admissible
            # forces (within the ramp's bounds), never back to the full grasp
            if not self._placing_fallback:
                self._placing_fallback = True
                self.stats.note(t, self.phase, "closest")
                log.warning("contact phase %d (placing) at s = %.3g: %s; the closest forces "
                            "are applied", self.phase, s, e)  # fmt: skip
            try:
                forces = allocator.closest_feasible(points, inward, wrench, center=center,
                                                    active=active)  # fmt: skip
            except InfeasibleGraspError:
                forces = np.zeros_like(last_forces)
        if s >= 1.0:
            for k in ph.release:
                self.included[k] = False
                active[k] = False  # its force is zero: out of the active set from now on
                forces[k] = 0.0  # (the QP's answer for the bounds [0, 0]: zero to ~1e-30 N)
            self.ramping = False
            self.stats.completed += 1
            self.stats.note(t, self.phase, "done")
            log.info("contact phase %d done at %.4g s", self.phase, t)
            self.phase += 1
            allocator.clear_normal_bounds()
        return forces

    def _abort(
        self,
        t: float,
        ph: ContactPhase,
        reason: str,
        touching: NDArray[np.bool_],
        active: NDArray[np.bool_],
        allocator: ForceAllocator,
    ) -> None:
        """Undo a phase's ramp (counted): its fingers back where they were; it starts over."""
        self.stats.aborted += 1
        self.stats.note(t, self.phase, "aborted")
        log.warning("contact phase %d aborted at %.4g s: %s", self.phase, t, reason)
        for k in ph.join:
            self.included[k] = False
        self.ramping = False
        active[:] = touching & self.included
        allocator.clear_normal_bounds()

    def _ramp_bounds(self, s: float) -> tuple[NDArray, NDArray]:
        """The allocator's bounds at ramp fraction ``s``: the phase's fingers interpolated."""
        ph = self.phases[self.phase]
        lower, upper = np.full(self.n, self.f_min), np.full(self.n, self.f_max)
        moving = list(ph.release + ph.join)  # finite at both ends: no inf - inf
        b = (1.0 - s) * self.start[:, moving] + s * self.end[:, moving]
        lower[moving] = b[0]
        upper[moving] = np.maximum(b[1], b[0])
        return lower, upper

    def _try_start(
        self,
        t: float,
        ph: ContactPhase,
        allocator: ForceAllocator,
        points: NDArray,
        inward: NDArray,
        wrench: NDArray,
        center: NDArray,
        touching: NDArray[np.bool_],
        last_forces: NDArray,
    ) -> None:
        """Start phase ``ph`` if its end state is feasible now (else refuse it, counted)."""
        if not all(touching[k] for k in ph.join):
            return  # a joining finger is still on its way: wait (not a refusal)
        lower = np.full(self.n, self.f_min)
        upper = np.full(self.n, self.f_max)
        after = self.included.copy()
        after[list(ph.release)] = False
        after[list(ph.join)] = True
        end_active = touching & after
        reason = ""
        big = self.f_max
        if not math.isfinite(big):  # a join's cap: the grasp's largest normal force now
            fn = np.einsum("ij,ij->i", last_forces, inward)
            big = max(float(fn[touching & self.included].max(initial=0.0)), self.f_min)
        for k in ph.join:
            upper[k] = big
        n_left = int(np.count_nonzero(end_active))
        if ph.place:  # handed over to the support: no finger need stay, nothing to check
            pass
        elif n_left < self.min_contacts:
            reason = (
                f"it would leave {n_left} touching finger(s), fewer than min_contacts = "
                f"{self.min_contacts}"
            )
        else:
            allocator.set_normal_bounds(lower, upper)
            try:
                allocator.solve(points, inward, wrench, center=center, active=end_active,
                                diagnose=False)  # fmt: skip
            except InfeasibleGraspError as e:
                reason = f"its end state is infeasible ({e.constraint}): {e}"
            finally:
                allocator.clear_normal_bounds()
        if reason:
            self.stats.refused += 1
            if not self._refusing:
                self._refusing = True
                text = f"contact phase {self.phase} refused at {t:.4g} s: {reason}"
                self.stats.note(t, self.phase, "refused")
                if not self.stats.first_refusal:
                    self.stats.first_refusal = text
                log.warning("%s (postponed: tried again every step)", text)
            return
        self._refusing = False
        fn = np.einsum("ij,ij->i", last_forces, inward)
        self.start = np.stack([np.full(self.n, self.f_min), np.full(self.n, self.f_max)])
        self.end = self.start.copy()
        for k in ph.release:
            # a placing finger keeps its ordinary cap while the wrench shrinks with it
            cap = self.f_max if ph.place and math.isfinite(self.f_max) else float(fn[k])
            self.start[:, k] = (self.f_min, max(cap, self.f_min))
            self.end[:, k] = 0.0
        for k in ph.join:
            self.start[:, k] = 0.0
            self.end[:, k] = (self.f_min, upper[k])
            self.included[k] = True
        self.ramping = True
        self.t0 = float(t)
        self.stats.note(t, self.phase, "start")
        log.info("contact phase %d starts at %.4g s", self.phase, t)


__all__ = ["ContactPhase", "ContactSchedule", "PhaseStats"]
