r"""A contact-safety fitness: how softly the fingertips meet the object (``contact-safety``).

.. math::
    J = w_v \max_i v_i + w_o \max_i d_i + w_s \max_i T_i

over the scored fingertips :math:`i`, with (``docs/tuning.md`` gives every
definition and the choices behind them):

* the **gap** :math:`g_i(t)` [m], the fingertip's signed distance to the
  object's surface (> 0 apart, <= 0 touching), and the **closing speed**
  :math:`u_i(t) = -\dot g_i` [m/s] from the velocities (not differenced):

  - the paper's spring (``linear_spring``, which has no contact condition):
    the contact plane of ``docs/control.md``, through the object point
    :math:`o` with normal :math:`n = (x^* - o)/\lVert x^* - o\rVert` towards the
    fingertip's target :math:`x^*`: :math:`g = -(x - o)\cdot n`, :math:`u = \dot x\cdot n`;
  - a fixed sphere (``spring_damper``, centre :math:`c`, radii :math:`R + r`):
    :math:`g = \lVert x - c\rVert - (R + r)`, :math:`u = -\dot x\cdot\hat n`,
    :math:`\hat n = (x - c)/\lVert x - c\rVert`;
  - a free object: :math:`g = -\delta` (the penetration the simulation logs),
    :math:`u = -(\dot x - v_p)\cdot\hat n` with :math:`\hat n` the outward
    surface normal and :math:`v_p` the velocity of the object's surface point;

* the **first contact** :math:`t_c`: the first instant with :math:`g \le 0`,
  interpolated linearly between the last sample apart and the first touching
  one (:math:`t_0` if the run starts touching; the same instant as
  :func:`multifinger.metrics.contact_time` for the plane);
* the **impact speed** :math:`v_i = \max(0, u(t_c))` [mm/s], :math:`u`
  interpolated linearly at :math:`t_c`;
* the **settled force** :math:`f_s`: the mean of the contact-force magnitude
  :math:`\lVert f\rVert` over the last 5 % of the time from :math:`t_c` to
  the end; the **force overshoot** :math:`d_i = 100\max(0, \max_{t\ge t_c}
  \lVert f\rVert - f_s)/f_s` [%] (:func:`multifinger.metrics.force_overshoot_pct`);
* the **force settling time** :math:`T_i` [s], counted from the run's start
  :math:`t_0`: the first sample at or after :math:`t_c` plus the 2 % settling
  time (:func:`multifinger.metrics.settling_time`, band :math:`0.02 f_s`) of
  :math:`\lVert f\rVert` from that sample on; not settled by the end: the
  run duration :math:`T`.

A scored fingertip that never touches, or whose settled force is <=
:data:`~multifinger.metrics.FORCE_ATOL` (it let go), fails the task: the run
scores :func:`~multifinger.tuning.fitness.penalties.contact_penalty` of the
largest closest approach among such fingertips.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from multifinger.contact import LinearSpring, SpringDamper
from multifinger.exceptions import SpecError
from multifinger.metrics import (
    DEFAULT_SETTLING_BAND,
    DEFAULT_STEADY_STATE_WINDOW,
    FORCE_ATOL,
    force_overshoot_pct,
    json_safe,
    settling_time,
)
from multifinger.metrics.step_response import _first_crossing, _tail  # shared, as metrics.grasp
from multifinger.tuning.fitness.fitness_function import FitnessFunction, Weights
from multifinger.tuning.fitness.penalties import contact_penalty, divergence_penalty

if TYPE_CHECKING:
    from multifinger.scenarios import Scenario
    from multifinger.simulation import BatchResult, SimulationResult


@dataclass(frozen=True)
class ContactSafetyWeights(Weights):
    """Weights of the contact-safety fitness (each default makes one "unit of harm" 1).

    Args:
        impact_speed: :math:`w_v`, per mm/s of impact speed (10 mm/s -> 1).
        overshoot: :math:`w_o`, per percent of force overshoot (100 % -> 1).
        settling: :math:`w_s`, per second of force settling time (1 s -> 1).
    """

    impact_speed: float = 0.1
    overshoot: float = 0.01
    settling: float = 1.0


@dataclass(frozen=True)
class ContactTerms:
    r"""The contact-safety terms of one fingertip (``inf`` where a term does not exist).

    Attributes:
        contact_time_s: First contact :math:`t_c` [s] (absolute time; inf: never).
        impact_speed_mm_s: Closing speed at :math:`t_c`, >= 0 [mm/s].
        contact_speed_mm_s: Magnitude of the fingertip's velocity relative to
            the surface at :math:`t_c` [mm/s] (``docs/control.md``'s
            ``contact_speed_mm_s`` for the plane).
        settled_force_n: :math:`f_s` [N] (0 without contact).
        peak_force_n: Largest :math:`\lVert f\rVert` from :math:`t_c` on [N].
        overshoot_pct: Force overshoot [%].
        settling_s: Force settling time from the run's start [s] (inf: not settled).
        closest_gap_mm: Smallest gap over the run, clipped at 0 [mm].
    """

    contact_time_s: float
    impact_speed_mm_s: float
    contact_speed_mm_s: float
    settled_force_n: float
    peak_force_n: float
    overshoot_pct: float
    settling_s: float
    closest_gap_mm: float

    @property
    def held(self) -> bool:
        """The fingertip touched and still presses at the end (:math:`f_s` > FORCE_ATOL)."""
        return math.isfinite(self.contact_time_s) and self.settled_force_n > FORCE_ATOL

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (inf as None), with ``held``."""
        d = {k: json_safe(v) for k, v in dataclasses.asdict(self).items()}
        d["held"] = self.held
        return d


def contact_terms(
    t: np.ndarray,
    gap: np.ndarray,
    closing_speed: np.ndarray,
    relative_velocity: np.ndarray,
    force: np.ndarray,
    *,
    band: float = DEFAULT_SETTLING_BAND,
    window: float = DEFAULT_STEADY_STATE_WINDOW,
) -> ContactTerms:
    r"""The contact-safety terms of one fingertip from its series (module docstring).

    Args:
        t: Sample times (K,) [s], strictly increasing.
        gap: Signed distance to the surface (K,) [m] (> 0 apart).
        closing_speed: :math:`u = -\dot g` (K,) [m/s].
        relative_velocity: Velocity relative to the surface (K, 3) [m/s].
        force: Contact-force magnitude (K,) [N].
        band: Settling band as a fraction of :math:`f_s`.
        window: Fraction of the post-contact time averaged for :math:`f_s`.

    Returns:
        The :class:`ContactTerms`.
    """
    t = np.asarray(t, dtype=float)
    gap = np.asarray(gap, dtype=float)
    closest = max(float(gap.min()), 0.0) * 1e3
    touching = gap <= 0.0
    if not touching.any():
        inf = math.inf
        return ContactTerms(inf, inf, inf, 0.0, 0.0, inf, inf, closest)
    k = int(touching.argmax())
    t_c = float(_first_crossing(t, -gap, 0.0))  # gap <= 0 first, interpolated
    u_c = float(np.interp(t_c, t, closing_speed))
    v_c = [float(np.interp(t_c, t, relative_velocity[:, j])) for j in range(3)]
    after_t, after_f = t[k:], np.abs(np.asarray(force, dtype=float)[k:])
    tail = _tail(after_t, window)
    settled = float(np.mean(after_f[tail]))
    peak = float(after_f.max())
    if len(after_t) > 1:
        overshoot = force_overshoot_pct(after_t, after_f, settled)
    else:  # one sample in contact: it is its own settled value
        overshoot = 0.0 if settled > FORCE_ATOL else math.inf
    if settled > FORCE_ATOL and len(after_t) > 1:
        settle = float(settling_time(after_t, after_f, 0.0, settled, band, scale=settled))
        settle += float(after_t[0] - t[0])
    elif settled > FORCE_ATOL:
        settle = float(after_t[0] - t[0])
    else:
        settle = math.inf
    return ContactTerms(
        contact_time_s=t_c,
        impact_speed_mm_s=u_c * 1e3 if u_c > 0.0 else 0.0,
        contact_speed_mm_s=float(np.linalg.norm(v_c)) * 1e3,
        settled_force_n=settled,
        peak_force_n=peak,
        overshoot_pct=float(overshoot),
        settling_s=settle,
        closest_gap_mm=0.0,
    )


def contact_safety_score(
    terms: list[ContactTerms], duration: float, weights: ContactSafetyWeights
) -> float:
    """The fitness of one run from its fingertips' terms (module docstring).

    A settling time that is inf (not settled) counts as ``duration`` [s].
    """
    failed = [tm for tm in terms if not tm.held]
    if failed:
        return contact_penalty(max(tm.closest_gap_mm for tm in failed))
    speed = max(tm.impact_speed_mm_s for tm in terms)
    over = max(tm.overshoot_pct for tm in terms)
    settle = max(min(tm.settling_s, duration) for tm in terms)
    return weights.impact_speed * speed + weights.overshoot * over + weights.settling * settle


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class _Plane:
    """The contact plane of a fingertip tied to an object point (``linear_spring``)."""

    tip_index: int
    point: np.ndarray  # (3,) [m]
    normal: np.ndarray  # (3,), towards the target

    def series(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(gap, closing speed, relative velocity)`` of positions/velocities (K, 3)."""
        return -(x - self.point) @ self.normal, xd @ self.normal, xd


@dataclass(frozen=True)
class _Sphere:
    """A fixed sphere every fingertip can touch (``spring_damper``)."""

    tip_index: int
    center: np.ndarray  # (3,) [m]
    reach: float  # R + r [m]

    def series(self, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(gap, closing speed, relative velocity)`` of positions/velocities (K, 3)."""
        d = x - self.center
        dist = np.linalg.norm(d, axis=1)
        n = d / np.maximum(dist, 1e-15)[:, None]
        return dist - self.reach, -(xd * n).sum(axis=1), xd


_NO_GEOMETRY = (
    "contact-safety needs a contact it can measure: linear_spring (each tip with an object "
    "point needs a fingertip target), spring_damper, or a free [object]"
)


def _tip_targets(scenario: Scenario) -> dict[str, np.ndarray]:
    targets = getattr(scenario.reference, "targets", None) or ()
    return {tg.tip: np.array(tg.position, dtype=float) for tg in targets}


@lru_cache(maxsize=16)
def _fixed_geometry_cached(key: bytes) -> tuple[_Plane | _Sphere, ...]:
    scenario = pickle.loads(key)
    sim, _ = scenario.build()
    contact, frames = sim.contact, sim.plant.tip_frames
    if isinstance(contact, LinearSpring):
        targets = _tip_targets(scenario)
        planes = []
        for i, anchor in enumerate(contact.anchors):
            if anchor is None:
                continue
            if frames[i] not in targets:
                raise SpecError(
                    "reference.targets",
                    sorted(targets),
                    f"needs a target for {frames[i]} (it has an object point): the contact "
                    "plane's normal points from the object point to the target",
                )
            point = np.array(anchor, dtype=float)
            normal = targets[frames[i]] - point
            size = float(np.linalg.norm(normal))
            if size == 0.0:
                raise SpecError(
                    f"contact.anchors.{frames[i]}",
                    list(anchor),
                    "must differ from the fingertip's target (it sets the contact normal)",
                )
            planes.append(_Plane(i, point, normal / size))
        return tuple(planes)
    if isinstance(contact, SpringDamper):
        targets = _tip_targets(scenario)
        tips = [i for i, f in enumerate(frames) if not targets or f in targets]
        reach = contact.radius + contact.tip_radius
        return tuple(_Sphere(i, np.array(contact.center, dtype=float), reach) for i in tips)
    raise SpecError("contact.model", getattr(scenario.contact, "model", None), _NO_GEOMETRY)


def _fixed_geometry(scenario: Scenario) -> tuple[_Plane | _Sphere, ...]:
    """The scored fingertips of a fixed-object contact (built once per scenario and process)."""
    from multifinger.control import NO_IMPEDANCE

    # the geometry depends on neither the gains, the noise nor the sensors
    base = dataclasses.replace(scenario, impedance=NO_IMPEDANCE, noise=None, sensors=None)
    return _fixed_geometry_cached(pickle.dumps(base))


def _object_series(result: SimulationResult, i: int) -> tuple[np.ndarray, ...]:
    """``(gap, closing speed, relative velocity)`` of fingertip ``i`` on the free object."""
    o = result.objects
    assert o is not None
    n = o.contact_normals[:, i]
    lever = o.contact_points[:, i] - o.position
    surface = o.velocity + np.cross(o.angular_velocity, lever)
    rel = result.tip_velocities[:, i] - surface
    return -o.contact_depth[:, i], -(rel * n).sum(axis=1), rel


def run_contact_terms(scenario: Scenario, result: SimulationResult) -> dict[str, ContactTerms]:
    """Fingertip frame -> :class:`ContactTerms` of every scored fingertip of one run.

    Scored: every fingertip on a free object; the fingertips with a target
    (all without a fingertip reference) on a fixed sphere; the fingertips
    with an object point on the paper's spring.

    Raises:
        SpecError: If the scenario has no contact this fitness can measure.
    """
    force = np.linalg.norm(result.contact_force, axis=2)
    out: dict[str, ContactTerms] = {}
    if scenario.object is not None and result.objects is not None:
        for i, frame in enumerate(result.tip_frames):
            gap, closing, rel = _object_series(result, i)
            out[frame] = contact_terms(result.t, gap, closing, rel, force[:, i])
        return out
    for geo in _fixed_geometry(scenario):
        i = geo.tip_index
        gap, closing, rel = geo.series(result.tip_positions[:, i], result.tip_velocities[:, i])
        out[result.tip_frames[i]] = contact_terms(result.t, gap, closing, rel, force[:, i])
    return out


class ContactSafetyFitness(FitnessFunction):
    """Impact speed, force overshoot and force settling time (``--fitness contact-safety``).

    Args:
        weights: :class:`ContactSafetyWeights` or a mapping.
    """

    name = "contact-safety"
    weights_type = ContactSafetyWeights
    label = "fitness, contact safety"
    weights: ContactSafetyWeights

    def check(self, scenario: Scenario) -> None:
        """Raise SpecError naming ``contact.model`` without a measurable contact."""
        if scenario.object is not None:
            return
        if scenario.contact is None:
            raise SpecError("contact", None, _NO_GEOMETRY)
        _fixed_geometry(scenario)

    def terms(self, scenario: Scenario, result: SimulationResult) -> dict[str, Any]:
        """The worst fingertip's terms and every scored fingertip's :class:`ContactTerms`."""
        per_tip = run_contact_terms(scenario, result)
        values = list(per_tip.values())
        return {
            "held": all(tm.held for tm in values),
            "impact_speed_mm_s": json_safe(max(tm.impact_speed_mm_s for tm in values)),
            "contact_speed_mm_s": json_safe(max(tm.contact_speed_mm_s for tm in values)),
            "overshoot_pct": json_safe(max(tm.overshoot_pct for tm in values)),
            "settling_s": json_safe(max(tm.settling_s for tm in values)),
            "fingertips": {frame: tm.as_dict() for frame, tm in per_tip.items()},
        }

    def score(self, scenario: Scenario, result: SimulationResult) -> float:
        """The fitness of one run."""
        terms = list(run_contact_terms(scenario, result).values())
        return contact_safety_score(terms, float(result.t[-1] - result.t[0]), self.weights)

    def batchable(self, scenario: Scenario) -> bool:
        """True for a fixed object (the lockstep simulator has no free object)."""
        return scenario.object is None

    def score_batch(self, scenario: Scenario, batch: BatchResult, gains: np.ndarray) -> np.ndarray:
        """The fitness of each lockstep run (a fixed object; diverged rows are NaN)."""
        geometry = _fixed_geometry(scenario)
        duration = float(batch.t[-1] - batch.t[0])
        force = np.linalg.norm(batch.measured_force, axis=3)  # no noise, no sensor faults
        out = np.full(len(gains), np.nan)
        for p in np.flatnonzero(~np.asarray(batch.diverged, dtype=bool)):
            finite = np.isfinite(batch.tip_positions[p]).all(axis=(1, 2)) & np.isfinite(
                force[p]
            ).all(axis=1)
            if not finite.all():  # diverged without being flagged: at its first bad sample
                out[p] = divergence_penalty(float(batch.t[int((~finite).argmax())]), duration)
                continue
            terms = []
            for geo in geometry:
                i = geo.tip_index
                x, xd = batch.tip_positions[p, :, i], batch.tip_velocities[p, :, i]
                gap, closing, rel = geo.series(x, xd)
                terms.append(contact_terms(batch.t, gap, closing, rel, force[p, :, i]))
            out[p] = contact_safety_score(terms, duration, self.weights)
        return out


__all__ = [
    "ContactSafetyFitness",
    "ContactSafetyWeights",
    "ContactTerms",
    "contact_safety_score",
    "contact_terms",
    "run_contact_terms",
]
