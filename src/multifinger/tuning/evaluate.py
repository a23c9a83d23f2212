"""The evaluator of impedance gains: gains in, fitness out (the seam with a batched simulator).

:func:`evaluate_population` is the eq. (75) evaluator the GA calls for the
impedance gains (through a runner, see :mod:`multifinger.tuning.runners`):
it runs the individuals in lockstep on the
:class:`~multifinger.simulation.BatchSimulator` where it applies, else one
closed-loop simulation each with the :class:`~multifinger.simulation.Simulator`,
and scores them with :func:`~multifinger.tuning.fitness.score_series`
(:func:`score_run` on one run). :func:`evaluate_impedance` is the same for
any registered fitness. The two paths return the same numbers
(``tests/test_tuning.py`` holds them equal).

Tuning runs are noise-free: a scenario's ``noise`` section is ignored (the
GA compares gains on the same clean plant, as the paper's GA does).
"""

from __future__ import annotations

import dataclasses
import logging
import pickle
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from multifinger.control import (
    IMPEDANCE_GAIN_NAMES,
    NO_IMPEDANCE,
    ImpedanceGains,
    check_impedance_gains,
)
from multifinger.exceptions import (
    ModelError,
    NotBatchableError,
    ShapeError,
    SimulationDivergedError,
    SpecError,
    UnstableGainsError,
)
from multifinger.scenarios import Scenario
from multifinger.simulation import BatchSimulator, ObjectDropped, SimulationResult, Simulator
from multifinger.simulation.simulator import contact_stiffness as simulation_contact_stiffness
from multifinger.tuning.fitness import (
    Eq75Fitness,
    FitnessFunction,
    FitnessWeights,
    divergence_penalty,
    score_series,
    unstable_penalty,
)

log = logging.getLogger(__name__)

GainsLike = ImpedanceGains | Mapping[str, float] | Sequence[float] | np.ndarray


@dataclass(frozen=True)
class TuningTarget:
    """What the fitness looks at in a scenario: one fingertip and its finger.

    Attributes:
        tip: Fingertip frame name (the scenario's first fingertip target).
        tip_index: Its index in the hand's fingertips.
        finger_slice: Its finger's joints in q (the error signals j = 1..3).
        q0: Start angles (n,) [rad].
        q_goal: Goal angles (n,) [rad] (the reference's final value).
        contact_stiffness: k_e [N/m] of eq. (74) (0 without contact).
    """

    tip: str
    tip_index: int
    finger_slice: slice
    q0: np.ndarray
    q_goal: np.ndarray
    contact_stiffness: float


def tuning_target(scenario: Scenario) -> TuningTarget:
    """The fingertip, finger, start and goal the fitness of ``scenario`` uses.

    Raises:
        SpecError: If the scenario has no fingertip reference (``type = "tip"``).
    """
    ref = scenario.reference
    if getattr(ref, "type", None) != "tip":
        raise SpecError(
            "reference.type",
            getattr(ref, "type", ref),
            'gain tuning needs a fingertip reference (type = "tip"): eq. (75) scores '
            "a fingertip's approach to its target",
        )
    sim, q0 = dataclasses.replace(scenario, impedance=NO_IMPEDANCE).build()
    tip = ref.targets[0].tip  # type: ignore[union-attr]
    index = sim.plant.tip_frames.index(tip)
    final = getattr(sim.reference, "final", None)  # Step and PointToPoint
    goal = np.array(final if final is not None else sim.reference.sample(np.array([1e9]))[0][0])
    return TuningTarget(
        tip=tip,
        tip_index=index,
        finger_slice=sim.plant.finger_slices[index],
        q0=np.array(q0, dtype=float),
        q_goal=goal.astype(float),
        contact_stiffness=simulation_contact_stiffness(sim.contact, sim.world),
    )


def gains_vector(gains: GainsLike) -> np.ndarray:
    """Gains as a (4,) array in :data:`IMPEDANCE_GAIN_NAMES` order."""
    if isinstance(gains, ImpedanceGains):
        return np.array([getattr(gains, n) for n in IMPEDANCE_GAIN_NAMES])
    if isinstance(gains, Mapping):
        return np.array([float(gains[n]) for n in IMPEDANCE_GAIN_NAMES])
    arr = np.asarray(gains, dtype=float)
    if arr.shape != (len(IMPEDANCE_GAIN_NAMES),):
        raise ShapeError("gains", arr.shape, (len(IMPEDANCE_GAIN_NAMES),))
    return arr


def stability_deficit(gains: np.ndarray, stiffness: float) -> float:
    """How far gains (kf1, kf2, kp, kv) miss eq. (74)'s conditions (0 when they hold)."""
    kf1, kf2, kp, kv = (float(x) for x in gains)
    negative = sum(max(0.0, -g) for g in (kf1, kf2, kp, kv))
    bound = 2 * kp + 2 * kp * kf1 * stiffness + 2 * kv * kf2 * stiffness + 2 * stiffness
    return negative + max(0.0, -kv) + max(0.0, -bound)


def run_deviations(
    result: SimulationResult, gains: GainsLike, target: TuningTarget
) -> tuple[np.ndarray, np.ndarray]:
    r"""Eq. (56)'s :math:`\Delta X_D` [m] and :math:`\Delta\dot X_D` [m/s] (K, 3) of the tuned tip.

    With :math:`F` the measured force and ``gains``' :math:`K_{F1}, K_{F2}`.
    """
    g = gains_vector(gains)
    i = target.tip_index
    force = result.measured_force[:, i]
    d_x = result.tip_ref[:, i] - result.tip_positions[:, i] - g[0] * force
    d_v = result.tip_vel_ref[:, i] - result.tip_velocities[:, i] - g[1] * force
    return d_x, d_v


def score_run(
    result: SimulationResult,
    gains: GainsLike,
    scenario: Scenario,
    weights: FitnessWeights | None = None,
    *,
    target: TuningTarget | None = None,
) -> float:
    """Eq. (75) of one finished run, from the result's arrays only.

    Args:
        result: The run.
        gains: Its impedance gains (K_F1, K_F2 enter ΔX_D and ΔẊ_D).
        scenario: The scenario it ran (fixes the tuned fingertip and goal).
        weights: Eq. (75)'s weights (default the paper's).
        target: :func:`tuning_target` of ``scenario``, if already computed.
    """
    tg = target if target is not None else tuning_target(scenario)
    d_x, d_v = run_deviations(result, gains, tg)
    return float(
        score_series(
            result.t,
            result.q[None],
            tg.q0,
            tg.q_goal,
            tg.finger_slice,
            d_x[None],
            d_v[None],
            np.zeros(1, dtype=bool),
            weights,
        )[0]
    )


def contact_stiffness(sim: Simulator) -> float:
    """:math:`k_e` [N/m] of eq. (74) as the scenario's build uses it (0 without contact)."""
    return simulation_contact_stiffness(sim.contact, sim.world)


def _inadmissible_penalty(gains: np.ndarray, stiffness: float) -> float | None:
    """The penalty of gains that may not be simulated (eq. 74, invalid values), else None."""
    try:
        imp = ImpedanceGains(*(float(x) for x in gains))
        check_impedance_gains(imp, stiffness)
    except UnstableGainsError:
        return unstable_penalty(stability_deficit(gains, stiffness))
    except SpecError:
        if all(np.isfinite(gains)) and all(gains >= 0):
            raise  # not the gains' fault
        return unstable_penalty(stability_deficit(np.nan_to_num(gains, nan=-1e300), 0.0))
    return None


def run_scored(
    scenario: Scenario, fitness: FitnessFunction
) -> tuple[float, int, SimulationResult | None]:
    """Simulate ``scenario`` once (noise-free) and score it: ``(fitness, steps, result)``.

    A diverging run scores :func:`~multifinger.tuning.fitness.divergence_penalty`
    at its divergence time (and no result is returned). For a fitness whose
    score a drop settles (``stops_on_drop``), a run is stopped once it drops
    its object: the score is the same, the steps (and the result) fewer.
    """
    sim, q0 = dataclasses.replace(scenario, noise=None).build()
    stop = None
    if fitness.stops_on_drop and scenario.object is not None:
        stop = ObjectDropped(scenario.object_target())
    try:
        result = sim.run(scenario.duration, q0, stop_when=stop)
    except SimulationDivergedError as e:
        fitness_value = divergence_penalty(min(e.time, scenario.duration), scenario.duration)
        return float(fitness_value), int(e.step), None
    return float(fitness.score(scenario, result)), len(result.t), result


def _evaluate_one_run(
    scenario: Scenario, gains: np.ndarray, fitness: FitnessFunction, stiffness: float
) -> tuple[float, int]:
    """One individual of impedance ``gains`` with the single-run simulator."""
    g = np.asarray(gains, dtype=float)
    penalty = _inadmissible_penalty(g, stiffness)
    if penalty is not None:
        return penalty, 0
    imp = ImpedanceGains(*(float(x) for x in g))
    value, steps, _ = run_scored(dataclasses.replace(scenario, impedance=imp), fitness)
    return value, steps


@dataclass(frozen=True)
class _Prepared:
    """What a process keeps per scenario: k_e [N/m] and the lockstep simulator."""

    stiffness: float
    lockstep: tuple[BatchSimulator, np.ndarray] | None


#: Per-process cache: scenario (pickled) -> what evaluating it needs, built once.
#: A GA calls the evaluator once per generation and worker with the same scenario.
_CACHE: dict[bytes, _Prepared] = {}
_TARGETS: dict[bytes, TuningTarget] = {}
_CACHE_SIZE = 8


def _remember(cache: dict[bytes, Any], key: bytes, make: Callable[[], Any]) -> Any:
    """``cache[key]``, made by ``make()`` the first time (the oldest entry dropped when full)."""
    if key not in cache:
        if len(cache) >= _CACHE_SIZE:
            cache.pop(next(iter(cache)))
        cache[key] = make()
    return cache[key]


def _prepared(scenario: Scenario, batched: bool) -> _Prepared:
    """The contact stiffness and lockstep simulator of a scenario, built once per process."""

    def make() -> _Prepared:
        sim, q0 = dataclasses.replace(scenario, impedance=NO_IMPEDANCE, noise=None).build()
        lockstep = _lockstep(scenario, sim, q0) if batched else None
        return _Prepared(contact_stiffness(sim), lockstep)

    return _remember(_CACHE, pickle.dumps((scenario, batched)), make)


def cached_stiffness(scenario: Scenario) -> float:
    """:math:`k_e` of eq. (74) for ``scenario`` (:func:`contact_stiffness`), once per process."""
    return _prepared(scenario, True).stiffness


def cached_target(scenario: Scenario) -> TuningTarget:
    """:func:`tuning_target` of ``scenario``, computed once per process.

    The target does not depend on the impedance gains or the noise, so the
    scenarios that differ only in those share one entry.
    """
    key = dataclasses.replace(scenario, impedance=NO_IMPEDANCE, noise=None)
    return _remember(_TARGETS, pickle.dumps(key), lambda: tuning_target(scenario))


def batch_simulator(scenario: Scenario) -> tuple[BatchSimulator, np.ndarray] | None:
    """The lockstep simulator of a scenario, or None where it does not apply.

    It applies to generated hands (planar fingers) with the controller's model
    equal to the plant (no mismatch), one plant step per control period and
    no force-sensor faults (the lockstep simulator does not model them).
    """
    sim, q0 = dataclasses.replace(scenario, impedance=NO_IMPEDANCE, noise=None).build()
    return _lockstep(scenario, sim, q0)


def _lockstep(
    scenario: Scenario, sim: Simulator, q0: np.ndarray
) -> tuple[BatchSimulator, np.ndarray] | None:
    """:func:`batch_simulator` from the scenario's built simulator (without impedance, noise)."""
    if sim.controller.model is not sim.plant or sim.substeps != 1:
        return None
    if sim.sensors is not None and sim.sensors.active:
        log.info("%s: evaluated run by run (force-sensor faults)", scenario.name)
        return None
    try:
        batch = BatchSimulator(
            sim.plant,
            sim.controller,
            sim.reference,
            sim.contact,
            dt=sim.dt,
            velocity_limit=sim.velocity_limit,
            limits=sim.limits,
        )
    except (ModelError, NotBatchableError) as e:
        log.info("%s: evaluated run by run (%s)", scenario.name, e)
        return None
    return batch, q0


def evaluate_impedance(
    scenario: Scenario,
    gains: np.ndarray,
    fitness: FitnessFunction,
    *,
    batched: bool = True,
) -> tuple[np.ndarray, int]:
    """Fitness of P individuals of impedance gains and the simulated control steps.

    The admissible individuals run in lockstep on the
    :class:`~multifinger.simulation.BatchSimulator` when it applies and the
    fitness scores batches (:meth:`~multifinger.tuning.fitness.FitnessFunction.score_batch`);
    otherwise each runs on its own (same numbers; ``tests/test_tuning.py``
    holds them equal). Gains that break eq. (74) score
    :func:`~multifinger.tuning.fitness.unstable_penalty` without simulating,
    diverging runs :func:`~multifinger.tuning.fitness.divergence_penalty`.

    Args:
        scenario: The scenario (its impedance gains are replaced by each row's).
        gains: (P, 4) gains in :data:`~multifinger.control.IMPEDANCE_GAIN_NAMES`
            order (kf1, kf2, kp, kv).
        fitness: The fitness (e.g. :class:`~multifinger.tuning.fitness.Eq75Fitness`).
        batched: Use the lockstep simulator where it applies.

    Returns:
        ``(fitness (P,), sim_steps)``: one score per row, in row order, and
        the total number of control periods simulated (a diverged run counts
        up to its first bad step, an unstable one 0).
    """
    g = np.asarray(gains, dtype=float)
    if g.ndim != 2 or g.shape[1] != len(IMPEDANCE_GAIN_NAMES):
        raise ShapeError("gains", g.shape, (-1, len(IMPEDANCE_GAIN_NAMES)))
    prepared = _prepared(scenario, batched)
    out = np.empty(len(g))
    steps = 0
    admissible = []
    for i, row in enumerate(g):
        penalty = _inadmissible_penalty(row, prepared.stiffness)
        if penalty is None:
            admissible.append(i)
        else:
            out[i] = penalty
    if prepared.lockstep is None or not admissible or not fitness.batchable(scenario):
        for i in admissible:
            out[i], n = _evaluate_one_run(scenario, g[i], fitness, prepared.stiffness)
            steps += n
        return out, steps
    batch, q0 = prepared.lockstep
    rows = g[admissible]
    res = batch.run(rows, scenario.duration, q0, reuse_buffers=True)
    scores = fitness.score_batch(scenario, res, rows)
    dt = res.t[1] - res.t[0] if len(res.t) > 1 else 0.0
    for j, i in enumerate(admissible):
        if res.diverged[j]:
            step = int(res.diverged_step[j])
            time = float(res.t[step]) if step < len(res.t) else float(res.t[-1] + dt)
            out[i] = divergence_penalty(min(time, scenario.duration), scenario.duration)
            steps += step
        else:
            out[i] = scores[j]
            steps += res.steps
    return out, steps


def evaluate_population(
    scenario: Scenario,
    gains: np.ndarray,
    weights: FitnessWeights | None = None,
    *,
    batched: bool = True,
) -> tuple[np.ndarray, int]:
    """Eq. (75) fitness of P individuals and the simulated control steps they took.

    :func:`evaluate_impedance` with :class:`~multifinger.tuning.fitness.Eq75Fitness`:
    the admissible individuals run in lockstep on the
    :class:`~multifinger.simulation.BatchSimulator` (same numbers as one
    single-run simulation each, ``_evaluate_one_run``; ``tests/test_tuning.py``
    holds them equal);
    scenarios it does not cover fall back to the single-run loop.

    Args:
        scenario: The scenario (its duration, reference, contact; its
            impedance gains are replaced by each individual's).
        gains: (P, 4) gains in :data:`~multifinger.control.IMPEDANCE_GAIN_NAMES`
            order (kf1, kf2, kp, kv).
        weights: Eq. (75)'s weights (default the paper's).
        batched: Use the lockstep simulator where it applies.

    Returns:
        ``(fitness (P,), sim_steps)``: one score per row, in row order, and
        the total number of control periods simulated (a diverged run counts
        up to its first bad step, an unstable one 0).
    """
    cached_target(scenario)  # a scenario eq. (75) cannot score fails here
    return evaluate_impedance(scenario, gains, Eq75Fitness(weights), batched=batched)


def warm_up(scenario: Scenario, fitness: FitnessFunction | None = None) -> None:
    """Prepare ``scenario``'s lockstep evaluation in this process, before workers fork.

    Builds its lockstep simulator (the per-process cache) and loads its
    compiled kernels from numba's disk cache
    (:meth:`~multifinger.simulation.BatchSimulator.warm_up`), and those of
    ``fitness``'s batch scoring if it has one. Worker processes forked
    afterwards (the process runner's) inherit them instead of each spending
    ~0.5 s on them in the first generation.
    """
    prepared = _prepared(scenario, True)
    if prepared.lockstep is not None:
        batch, q0 = prepared.lockstep
        result = batch.warm_up(q0)
        if fitness is not None and fitness.batchable(scenario):
            runs = len(result.diverged)
            fitness.score_batch(scenario, result, np.zeros((runs, len(IMPEDANCE_GAIN_NAMES))))


__all__ = [
    "TuningTarget",
    "batch_simulator",
    "cached_stiffness",
    "cached_target",
    "contact_stiffness",
    "evaluate_impedance",
    "evaluate_population",
    "gains_vector",
    "run_deviations",
    "run_scored",
    "score_run",
    "stability_deficit",
    "tuning_target",
    "warm_up",
]
