"""What one tuning minimises: a gain set, a fitness, and the faults it is averaged over.

:class:`TuningObjective` is a picklable value (it travels to worker
processes and into checkpoints); :func:`evaluate_objective` is what every
runner calls per chunk of a generation. For each variant of the robustness
set (the scenario alone without one):

* a gain set of impedance gains only goes to the impedance evaluators,
  :func:`~multifinger.tuning.evaluate.evaluate_population` for eq. (75)
  (the batched seam, looked up at call time) and
  :func:`~multifinger.tuning.evaluate.evaluate_impedance` for the other
  fitness functions, in lockstep where the batched simulator applies;
* any other gain set runs each individual on its own: the values are set
  on the scenario (:meth:`~multifinger.tuning.gain_set.GainSet.apply`), the
  scenario is built and run noise-free, and the fitness scores the result.
  Values the scenario refuses score
  :data:`~multifinger.tuning.fitness.REFUSED_PENALTY`, impedance gains
  that break eq. (74) :func:`~multifinger.tuning.fitness.unstable_penalty`,
  a diverging run :func:`~multifinger.tuning.fitness.divergence_penalty`.

An individual's fitness is the mean over the variants.
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from multifinger.exceptions import (
    NotBatchableError,
    SimulationDivergedError,
    SpecError,
    UnreachableTargetError,
    UnstableGainsError,
)
from multifinger.model.reuse import reusing_models
from multifinger.scenarios import Scenario
from multifinger.simulation.lockstep import PreparedRun, prepare_run, run_prepared
from multifinger.tuning.faults import RobustnessSet, robustness_set
from multifinger.tuning.fitness import (
    REFUSED_PENALTY,
    Eq75Fitness,
    FitnessFunction,
    FitnessWeights,
    divergence_penalty,
    fitness_function,
    unstable_penalty,
)
from multifinger.tuning.gain_set import GainSet

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TuningObjective:
    """A gain set scored by a fitness, optionally averaged over a robustness set.

    Attributes:
        gains: The tuned fields and their bounds.
        fitness: The fitness function (with its weights).
        robustness: The faults averaged over (none: the scenario alone).
    """

    gains: GainSet
    fitness: FitnessFunction
    robustness: RobustnessSet = field(default_factory=RobustnessSet)

    def describe(self) -> dict[str, Any]:
        """JSON form of the fitness and the robustness set."""
        return {"fitness": self.fitness.describe(), "robustness": self.robustness.describe()}


def _evaluate_runs(
    scenario: Scenario, x: np.ndarray, objective: TuningObjective
) -> tuple[np.ndarray, int]:
    """One simulation per individual (any gain set), the grasps' in lockstep.

    Impedance gains that break eq. (74) are refused by the variant's build
    (:class:`~multifinger.exceptions.UnstableGainsError`, with the variant's
    own contact stiffness) before anything is simulated. The individuals of a
    grasp run as one lockstep batch (:mod:`multifinger.simulation.lockstep`:
    each run's result that of :func:`~multifinger.tuning.evaluate.run_scored`,
    so the same scores); what the batch refuses runs alone.
    """
    from multifinger.tuning import evaluate

    gains, fitness = objective.gains, objective.fitness
    out = np.empty(len(x))
    steps = 0
    prepared: list[tuple[int, Scenario, PreparedRun]] = []
    alone: list[tuple[int, Scenario]] = []
    for i, row in enumerate(x):
        try:
            variant = gains.apply(scenario, row)
            if len(x) < 2:
                raise NotBatchableError("a single run")
            quiet = dataclasses.replace(variant, noise=None)  # as run_scored builds it
            stop = fitness.stops_on_drop and variant.object is not None
            prepared.append((i, variant, prepare_run(quiet, stop, len(prepared))))
        except NotBatchableError:
            alone.append((i, variant))
        except Exception as e:  # as the run alone: a penalty, or raised
            out[i], n = _failed(scenario, row, e)
            steps += n
    if prepared:
        try:
            results = run_prepared([p for _, _, p in prepared], described=False)
        except NotBatchableError as e:
            log.debug("%s: individuals alone (%s)", scenario.name, e)
            alone = sorted(alone + [(i, v) for i, v, _ in prepared], key=lambda t: t[0])
            results = []
        for (i, variant, _), got in zip(prepared, results, strict=False):
            if isinstance(got, SimulationDivergedError):
                duration = variant.duration
                out[i] = float(divergence_penalty(min(got.time, duration), duration))
                n = int(got.step)
            elif isinstance(got, BaseException):
                out[i], n = _failed(scenario, x[i], got)
            else:
                out[i], n = float(fitness.score(variant, got)), len(got.t)
            steps += n
    for i, variant in alone:
        try:
            out[i], n, _ = evaluate.run_scored(variant, fitness)
        except Exception as e:
            out[i], n = _failed(scenario, x[i], e)
        steps += n
    return out, steps


def _failed(scenario: Scenario, row: np.ndarray, error: BaseException) -> tuple[float, int]:
    """An individual's penalty for what its build or run raised, or the error raised again."""
    if isinstance(error, UnstableGainsError):
        return unstable_penalty(0.0), 0
    if isinstance(error, (SpecError, UnreachableTargetError)):
        log.debug("%s: values %s refused (%s)", scenario.name, row.tolist(), error)
        return REFUSED_PENALTY, 0
    raise error


def evaluate_objective(
    scenario: Scenario, x: np.ndarray, objective: TuningObjective
) -> tuple[np.ndarray, int]:
    """Fitness of P individuals (the mean over the robustness set) and the simulated steps.

    Args:
        scenario: The scenario tuned.
        x: (P, n_var) values of the gain set's fields, in its key order.
        objective: What to minimise.

    Returns:
        ``(fitness (P,), sim_steps)``: one score per row, in row order, and
        the control periods simulated over every variant.

    The runs are taken one after the other, so they share their hand models
    (:func:`~multifinger.model.reuse.reusing_models`: each hand built once
    per call, not once per run; the same numbers).
    """
    with reusing_models():
        return _evaluate_objective(scenario, x, objective)


def _evaluate_objective(
    scenario: Scenario, x: np.ndarray, objective: TuningObjective
) -> tuple[np.ndarray, int]:
    from multifinger.tuning import evaluate

    x = np.atleast_2d(np.asarray(x, dtype=float))
    gains, fitness = objective.gains, objective.fitness
    total = np.zeros(len(x))
    steps = 0
    variants = objective.robustness.variants(scenario)
    for variant in variants:
        if gains.impedance_only:
            rows = gains.impedance_rows(x, variant)
            if isinstance(fitness, Eq75Fitness):
                f, n = evaluate.evaluate_population(variant, rows, fitness.weights)
            else:
                f, n = evaluate.evaluate_impedance(variant, rows, fitness)
        else:
            f, n = _evaluate_runs(variant, x, objective)
        total += np.asarray(f, dtype=float)
        steps += int(n)
    return total / len(variants), steps


def simulated_rows(
    scenario: Scenario, x: np.ndarray, objective: FitnessWeights | TuningObjective
) -> np.ndarray:
    """Which rows of a generation will be simulated, for splitting it evenly over workers.

    Rows whose impedance gains break eq. (74) score a penalty without a
    simulation (:func:`~multifinger.tuning.evaluate.evaluate_impedance`), so
    they cost next to nothing; every other row costs one simulation per
    robustness variant. The screen uses the nominal scenario's contact
    stiffness: it is a cost hint only (a wrong guess makes the split
    uneven, never a result different).

    Args:
        scenario: The scenario tuned.
        x: (P, 4) impedance gains (with :class:`~multifinger.tuning.FitnessWeights`)
            or (P, n_var) values of ``objective``'s gain set.
        objective: Eq. (75)'s weights or a :class:`TuningObjective`.

    Returns:
        (P,) bool.
    """
    from multifinger.tuning import evaluate

    x = np.atleast_2d(np.asarray(x, dtype=float))
    if isinstance(objective, TuningObjective):
        if not objective.gains.tunes_impedance:
            return np.ones(len(x), dtype=bool)
        x = objective.gains.impedance_rows(x, scenario)
    stiffness = evaluate.cached_stiffness(scenario)
    return np.array([evaluate._inadmissible_penalty(row, stiffness) is None for row in x])


def run_terms(scenario: Scenario, values: np.ndarray, objective: TuningObjective) -> dict[str, Any]:
    """The fitness's unweighted terms of one individual on the nominal scenario (for reports).

    ``{"diverged": True, ...}`` instead when the run diverges, ``{"refused": reason}``
    when the scenario refuses the values.
    """
    from multifinger.exceptions import SimulationDivergedError

    try:
        sc = objective.gains.apply(scenario, values)
        sim, q0 = dataclasses.replace(sc, noise=None).build()
    except (SpecError, UnreachableTargetError, UnstableGainsError) as e:
        return {"refused": str(e)}
    try:
        result = sim.run(sc.duration, q0)
    except SimulationDivergedError as e:
        return {"diverged": True, "time_s": float(e.time)}
    return objective.fitness.terms(sc, result)


def check_tuning_section(scenario: Scenario) -> TuningObjective | None:
    """Check a scenario's ``[tuning]`` against the scenario; its objective, or None without one.

    Raises:
        SpecError: Naming the ``tuning.`` field: an unknown or non-real gain,
            bad bounds, an unknown fitness or weight, an unknown robustness
            set, or a fitness that cannot score this scenario.
    """
    spec = scenario.tuning
    if spec is None:
        return None
    gains = GainSet.create(scenario)  # names its errors tuning.gains.<key>
    try:
        fitness = fitness_function(spec.fitness, dict(spec.weights))
        faults = robustness_set(spec.robustness_set, scenario)
    except SpecError as e:
        raise e.within("tuning") from None
    try:
        fitness.check(scenario)
    except SpecError as e:
        raise SpecError(
            "tuning.fitness", spec.fitness, f"cannot score this scenario: {e}"
        ) from None
    return TuningObjective(gains, fitness, faults)


__all__ = [
    "TuningObjective",
    "check_tuning_section",
    "evaluate_objective",
    "run_terms",
    "simulated_rows",
]
